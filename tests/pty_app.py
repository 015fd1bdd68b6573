"""Run ``bibr-tui`` in a real pseudo-terminal (ptyprocess) for the tests of signals and stalls: its
output is read all the time (a full pty would block the app), keys are written as a terminal would."""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import ptyprocess

REPO = Path(__file__).resolve().parents[1]
ANSI = re.compile(rb"\x1b\[[0-9;?<>=]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[=>78]")


class PtyApp:
    def __init__(self, args: list[str], *, home: Path, size=(24, 80), prefix: list[str] = ()):
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST", "TEXTUAL"))}
        env.update(HOME=str(home), TERM="xterm-256color", COLUMNS=str(size[1]), LINES=str(size[0]))
        self.proc = ptyprocess.PtyProcess.spawn([*prefix, sys.executable, "-m", "bibr_tui", *args], env=env,
                                                cwd=str(REPO), dimensions=size)
        self.pid = self.proc.pid
        self._out = bytearray()
        self._lock = threading.Lock()
        self._stop_reading = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.exit_status: int | None = None
        self.exit_signal: int | None = None

    def _read(self) -> None:
        import select

        while not self._stop_reading:
            try:
                ready, _, _ = select.select([self.proc.fd], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(self.proc.fd, 65536)
            except (OSError, ValueError):
                return
            if not data:
                return
            with self._lock:
                self._out += data

    @property
    def output(self) -> bytes:
        with self._lock:
            return bytes(self._out)

    def text(self, since: int = 0) -> str:
        return ANSI.sub(b"", self.output[since:]).decode("utf-8", "replace")

    def wait_for(self, text: str, timeout: float, since: int = 0) -> int:
        """Wait until ``text`` is on screen (in the output since byte ``since``); returns the output's length.
        Runs of white space match any run of white space, so a text the app wrapped (a message after a long
        path: the tmp path of an xdist worker is longer) is found as well."""
        deadline = time.monotonic() + timeout
        words = " ".join(text.split())
        while time.monotonic() < deadline:
            if words in " ".join(self.text(since).split()):
                return len(self.output)
            if not self.alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"{text!r} did not appear in {timeout} s; screen text: {self.text(since)[-800:]!r}")

    def send(self, data: str) -> None:
        os.write(self.proc.fd, data.encode())

    def alive(self) -> bool:
        if self.exit_status is not None or self.exit_signal is not None:
            return False
        pid, status = os.waitpid(self.pid, os.WNOHANG)
        if pid == 0:
            return True
        self.exit_status = os.waitstatus_to_exitcode(status) if os.WIFEXITED(status) else None
        self.exit_signal = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
        return False

    def wait_exit(self, timeout: float) -> float:
        """Seconds until the process ended (AssertionError after ``timeout``)."""
        t0 = time.monotonic()
        while self.alive():
            if time.monotonic() - t0 > timeout:
                raise AssertionError(f"still running after {timeout} s")
            time.sleep(0.005)
        return time.monotonic() - t0

    def kill(self, sig: int) -> float:
        """Send ``sig``; seconds until the process ended."""
        os.kill(self.pid, sig)
        took = self.wait_exit(10)
        # the process is gone, but its last bytes may still be in the pty: let the reader drain them
        self._reader.join(timeout=3)
        return took

    def hang_up(self) -> float:
        """Close the terminal (the pty's master side), as a closed window or a dropped SSH link; the kernel
        sends SIGHUP to the app. Seconds until the process ended."""
        self._stop_reading = True
        self._reader.join()  # a read in progress would hold the terminal open
        t0 = time.monotonic()
        self._close_master()
        self.wait_exit(10)
        return time.monotonic() - t0

    @staticmethod
    def session_files(data: Path) -> list[Path]:
        return sorted((data / "sessions").glob("*.json"))

    def episodes(self, data: Path) -> list[dict]:
        out = []
        for p in self.session_files(data):
            try:
                rec = json.loads(p.read_text())
            except ValueError:
                continue
            for g in rec["games"]:
                for r in g["rounds"]:
                    out += r["demonstrations"]
                    if r["rollout"]:
                        out.append(r["rollout"])
        return out

    def close(self) -> None:
        if self.alive():
            os.kill(self.pid, signal.SIGKILL)
            self.wait_exit(10)
        self._stop_reading = True
        self._reader.join()
        self._close_master()

    def _close_master(self) -> None:
        # through ptyprocess's own file object, once: closing the fd behind its back would let the object
        # close it again when collected, by then perhaps another file's (an event loop's socket) number
        if not self.proc.closed:
            self.proc.fileobj.close()
            self.proc.closed = True
