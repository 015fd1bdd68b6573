"""``bibr-tui serve``: the study in a web browser, one app process per browser connection.

Built on textual-serve (the ``web`` extra). What this module changes of textual-serve's ``Server``,
and why (docs/serve.md):

- the command is built here (:func:`served_command`): ``python -m bibr_tui study --kiosk --transport web``
  with the serve command's study flags, the same interpreter (so the same virtual environment) and an
  absolute data dir, so every session of every connection lands in one data dir;
- the app is started without a shell, in its own session, and stopped with SIGHUP, the signal of a
  closed terminal: the app keeps the demonstration in progress as ``abandoned``, saves and leaves. It also
  gets SIGHUP from the kernel if the server dies (Linux: ``PR_SET_PDEATHSIG``), even by ``kill -9``.
  textual-serve's own stop sends a ``quit`` message, on which the app leaves without that last save;
- output for a browser that is gone is dropped, not raised: the app's output keeps being read, so the
  app never blocks on a full pipe while it saves;
- every websocket frame is checked before it is passed on: junk is counted and ignored, it neither
  ends the session nor reaches the app as a malformed resize;
- the page is our own template (``bibr_tui/web/templates``): relative URLs only, the font shipped in
  textual-serve's static folder, nothing from another origin;
- the socket is bound before the server starts (:func:`bind`), so a port in use or an address that
  cannot be bound is one line and exit 2, with no race between a check and the real bind.
"""

from __future__ import annotations

import argparse
import asyncio
import errno
import ipaddress
import json
import logging
import os
import re
import shlex
import signal
import socket
import sys
from pathlib import Path
from typing import Any

import aiohttp_jinja2
import jinja2
import textual_serve
from aiohttp import WSMsgType, web
from aiohttp.web_runner import GracefulExit
from textual_serve.app_service import AppService
from textual_serve.server import Server

from bibr_tui.errors import BibrError

log = logging.getLogger("bibr-tui.serve")

WEB_DIR = Path(__file__).resolve().parent / "web"
#: textual-serve's own static files (its client JavaScript, xterm's CSS, the Roboto Mono font), served
#: by this server under /static
TEXTUAL_SERVE_STATIC = Path(textual_serve.__file__).resolve().parent / "static"
#: a terminal larger than this (columns, rows) is an attack or a bug, not a screen
MAX_COLUMNS, MAX_ROWS = 500, 200
#: the longest text of one ``stdin`` frame passed on (a paste is cut, not refused)
MAX_STDIN_CHARS = 4096
#: seconds an app gets to save and leave after SIGHUP before it is killed
STOP_WAIT_S = 15.0
#: the largest websocket frame accepted (a browser's frames are tens of bytes)
MAX_FRAME_BYTES = 64 * 1024
#: Textual 8.2's input parser raises on a CSI sequence whose first number is beyond Unicode (``chr()`` in
#: ``_parse_extended_key``), and that ends the app's input thread: keys, resizes and focus changes no longer
#: reach the app. A browser's keyboard never sends one; a frame that holds one is dropped.
_DEADLY_CSI = re.compile(r"\x1b\[0*(\d{7,})")
#: study flags handed on to every served session: (attribute, flag)
STUDY_FLAGS = (("protocol", "--protocol"), ("condition", "--condition"), ("tick_ms", "--tick-ms"),
               ("motion", "--motion"), ("time_limit", "--time-limit"), ("theme", "--theme"))


class ServeError(BibrError):
    """``bibr-tui serve`` cannot start (a port in use, an address that cannot be bound)."""


def study_supports(*flags: str) -> bool:
    """Whether ``bibr-tui study`` of this installation accepts every one of ``flags``."""
    from bibr_tui.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    known = {o for a in sub.choices["study"]._actions for o in a.option_strings}
    return all(f in known for f in flags)


def served_command(args: argparse.Namespace) -> str:
    """The command that runs one browser connection's session: ``bibr-tui study --kiosk --transport web``
    with the study flags of ``args`` and its data dir (already resolved to an absolute path)."""
    argv = [sys.executable, "-m", "bibr_tui", "study"]
    if study_supports("--kiosk", "--transport"):
        argv += ["--kiosk", "--transport", "web"]
    for attr, flag in STUDY_FLAGS:
        value = getattr(args, attr, None)
        if value is not None:
            argv += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    argv += ["--data-dir", str(Path(args.data_dir).resolve())]
    return shlex.join(argv)


def is_loopback(host: str) -> bool:
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str) -> str | None:
    """The warning printed for a host other than loopback, or None."""
    if is_loopback(host):
        return None
    return (f"warning: listening on {host}: anyone who can reach this machine can start a session, and the "
            "page has no login. Safer: keep the default 127.0.0.1 and give participants an SSH tunnel "
            "(ssh -L 8000:127.0.0.1:8000 HOST), or put a reverse proxy with authentication and HTTPS in "
            "front (docs/serve.md).")


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host``:``port`` (0: a free port), or :class:`ServeError` in one line."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ServeError(f"cannot listen on {host!r}: {exc.strerror} (give an address of this machine, "
                         "e.g. --host 127.0.0.1)") from None
    family, kind, proto, _name, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        # as aiohttp does: a port in TIME_WAIT after a restart is free, one with a listener is not
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise ServeError(f"port {port} on {host} is in use (another server?); choose another with "
                             "--port") from None
        if exc.errno == errno.EACCES:
            raise ServeError(f"no permission to listen on port {port} of {host} (ports below 1024 need "
                             "root); choose another with --port") from None
        raise ServeError(f"cannot listen on {host} port {port}: {exc.strerror or exc}") from None
    sock.setblocking(False)
    return sock


def _hang_up_with_parent() -> None:
    """In the app process before it runs (Linux): SIGHUP when the server dies, even by ``kill -9``, so the app
    saves as for a closed terminal instead of finding its output pipe broken."""
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGHUP)


class StudyAppService(AppService):
    """One browser connection's app process (see the module docstring for what differs)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._announced_exit = False
        self._stopping: asyncio.Task[None] | None = None

    async def _open_app_process(self, width: int = 80, height: int = 24):
        environment = self._build_environment(width=width, height=height)
        self._process = process = await asyncio.create_subprocess_exec(
            *shlex.split(self.command), stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE, env=environment, start_new_session=True,
            preexec_fn=_hang_up_with_parent)
        self._stdin = process.stdin
        return process

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    async def on_data(self, payload: bytes) -> None:
        try:
            await self.remote_write_bytes(payload)
        except (ConnectionError, RuntimeError):
            pass  # the browser is gone: keep reading, so the app never blocks on a full pipe

    async def on_meta(self, data: bytes) -> None:
        try:
            if json.loads(data).get("type") == "exit":
                self._announced_exit = True
            await super().on_meta(data)
        except (ConnectionError, RuntimeError):
            pass

    async def stop(self) -> None:
        """SIGHUP (the app keeps a demonstration in progress as abandoned and saves), then wait for the
        process; SIGKILL only if it has not left after ``STOP_WAIT_S``. Safe to call more than once."""
        if self._task is None:
            return
        if self._stopping is None:
            self._stopping = asyncio.ensure_future(self._stop())
        await asyncio.shield(self._stopping)

    async def _stop(self) -> None:
        await self._download_manager.cancel_app_downloads(app_service_id=self.app_service_id)
        process = self._process
        assert process is not None and self._task is not None
        if process.returncode is None and not self._announced_exit:
            try:
                process.send_signal(signal.SIGHUP)
            except ProcessLookupError:
                pass
        try:
            await asyncio.wait_for(asyncio.shield(self._task), STOP_WAIT_S)
            await asyncio.wait_for(process.wait(), STOP_WAIT_S)
        except TimeoutError:
            log.error("app process %s did not leave %.0f s after SIGHUP; killed", process.pid, STOP_WAIT_S)
            try:
                process.kill()
            except ProcessLookupError:
                pass
            await process.wait()
        self._task = None


def _graceful_exit() -> None:
    raise GracefulExit()


def _harmless_keys(text: str) -> bool:
    return all(int(m.group(1)) <= 0x10FFFF for m in _DEADLY_CSI.finditer(text))


def _dimension(value: object, default: int, top: int) -> int:
    """A terminal width or height from the browser, kept within 1…top."""
    if isinstance(value, str):
        try:
            value = int(value)
        except ValueError:
            return default
    if not isinstance(value, int) or isinstance(value, bool):
        return default
    return max(1, min(top, value))


class StudyServer(Server):
    """textual-serve's server with bibr-tui's template, process handling and input checks."""

    def __init__(self, command: str, *, sock: socket.socket, title: str = "bibr-tui study",
                 banner: str | None = None) -> None:
        host, port = sock.getsockname()[:2]
        super().__init__(command, host=host, port=port, title=title,
                         statics_path=TEXTUAL_SERVE_STATIC, templates_path=WEB_DIR / "templates")
        self.sock = sock
        self.banner = banner
        #: the live app services, for a clean shutdown and for the load benchmark
        self.services: set[StudyAppService] = set()
        #: websocket frames ignored as malformed, over every connection
        self.bad_frames = 0
        self.sessions_started = 0
        self._exiting = False

    async def _make_app(self) -> web.Application:
        app = web.Application()
        aiohttp_jinja2.setup(app, loader=jinja2.FileSystemLoader(self.templates_path), autoescape=True)
        app.add_routes([
            web.get("/", self.handle_index, name="index"),
            web.get("/ws", self.handle_websocket, name="websocket"),
            web.static("/static", self.statics_path, show_index=False, name="static"),
        ])
        app.on_startup.append(self.on_startup)
        app.on_shutdown.append(self.on_shutdown)
        return app

    async def on_startup(self, app: web.Application) -> None:
        if self.banner:
            print(self.banner, flush=True)

    async def on_shutdown(self, app: web.Application) -> None:
        """Ctrl+C, SIGTERM or SIGHUP of the server: every app saves as for a closed terminal."""
        await asyncio.gather(*(s.stop() for s in list(self.services)), return_exceptions=True)

    @aiohttp_jinja2.template("app_index.html")
    async def handle_index(self, request: web.Request) -> dict[str, Any]:
        font_size = _dimension(request.query.get("fontsize", "16"), 16, 64)
        return {"font_size": max(8, font_size), "title": self.title}

    async def handle_websocket(self, request: web.Request) -> web.WebSocketResponse:
        websocket = web.WebSocketResponse(heartbeat=15, max_msg_size=MAX_FRAME_BYTES)
        width = _dimension(request.query.get("width", "80"), 80, MAX_COLUMNS)
        height = _dimension(request.query.get("height", "24"), 24, MAX_ROWS)
        service: StudyAppService | None = None
        try:
            await websocket.prepare(request)
            service = StudyAppService(self.command, write_bytes=websocket.send_bytes, write_str=websocket.send_str,
                                      close=websocket.close, download_manager=self.download_manager,
                                      debug=self.debug)
            self.services.add(service)
            self.sessions_started += 1
            await service.start(width, height)
            await self._process_messages(websocket, service)
        except asyncio.CancelledError:
            pass
        except Exception:  # one connection's failure must not end the server
            log.exception("a connection failed")
        finally:
            if service is not None:
                await service.stop()
                self.services.discard(service)
            if not websocket.closed:
                await websocket.close()
        return websocket

    async def _process_messages(self, websocket: web.WebSocketResponse, app_service: AppService) -> None:
        """The browser's frames (textual-serve's protocol: JSON arrays ``[type, data]``), each checked:
        anything else is ignored and counted, never passed on."""
        bad = 0
        async for message in websocket:
            if message.type != WSMsgType.TEXT:
                bad += 1
                continue
            try:
                envelope = json.loads(message.data)
            except ValueError:
                envelope = None
            if not (isinstance(envelope, list) and envelope and isinstance(envelope[0], str)):
                bad += 1
                continue
            kind, data = envelope[0], (envelope[1] if len(envelope) > 1 else None)
            if kind == "stdin" and isinstance(data, str) and _harmless_keys(data):
                await app_service.send_bytes(data[:MAX_STDIN_CHARS].encode("utf-8", "replace"))
            elif kind == "resize" and isinstance(data, dict):
                await app_service.set_terminal_size(_dimension(data.get("width"), 80, MAX_COLUMNS),
                                                    _dimension(data.get("height"), 24, MAX_ROWS))
            elif kind == "ping" and isinstance(data, str) and len(data) <= 64:
                await websocket.send_json(["pong", data])
            elif kind == "blur":
                await app_service.blur()
            elif kind == "focus":
                await app_service.focus()
            else:
                bad += 1
        if bad:
            self.bad_frames += bad
            log.warning("a connection sent %d malformed websocket frame%s (ignored)", bad, "" if bad == 1 else "s")

    def request_exit(self) -> None:
        """Ctrl+C, SIGTERM or SIGHUP: stop every session (each saves as for a closed tab), wait for them, then
        stop the server. textual-serve raises GracefulExit at once, which cancels that wait; another signal
        while the sessions save is ignored."""
        if self._exiting:
            return
        self._exiting = True
        asyncio.ensure_future(self._exit_after_sessions())

    async def _exit_after_sessions(self) -> None:
        await asyncio.gather(*(s.stop() for s in list(self.services)), return_exceptions=True)
        asyncio.get_running_loop().call_soon(_graceful_exit)  # raised from a callback: it ends the loop

    def serve(self, debug: bool = False) -> None:
        self.debug = debug
        logging.basicConfig(level=logging.WARNING, format="bibr-tui serve: %(message)s")
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, self.request_exit)
        web.run_app(self._make_app(), sock=self.sock, handle_signals=False, loop=loop,
                    print=lambda *args: None, access_log=None, shutdown_timeout=STOP_WAIT_S + 5)


def run(args: argparse.Namespace) -> int:
    """``bibr-tui serve`` once the CLI has checked the protocol and made the data dir."""
    sock = bind(args.host, args.port)
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    warning = exposure_warning(args.host)
    if warning:
        print(f"bibr-tui serve: {warning}", file=sys.stderr, flush=True)
    command = served_command(args)
    kiosk = "--kiosk" in shlex.split(command)
    if not kiosk:
        print("bibr-tui serve: warning: this bibr-tui's study has no --kiosk mode: a participant sees the data "
              "path and the unfinished sessions", file=sys.stderr, flush=True)
    banner = (f"bibr-tui serve: http://{shown}:{port}/ (one session per browser tab; sessions saved in "
              f"{Path(args.data_dir).resolve()}). Ctrl+C stops: sessions in progress are kept as abandoned.")
    StudyServer(command, sock=sock, banner=banner).serve()
    return 0


def serve_command_for_tests(command: str, host: str = "127.0.0.1", port: int = 0) -> None:
    """Serve any ``command`` (the tests and the load benchmark serve ``bibr-tui play --autoplay``)."""
    sock = bind(host, port)
    host, port = sock.getsockname()[:2]
    StudyServer(command, sock=sock, banner=f"bibr-tui serve: http://{host}:{port}/").serve()


if __name__ == "__main__":  # python -m bibr_tui.serve COMMAND [PORT]: serve any command (tests, benchmarks)
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    serve_command_for_tests(sys.argv[1], port=int(sys.argv[2]) if len(sys.argv) > 2 else 0)
