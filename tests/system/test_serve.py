"""``bibr-tui serve``: the command each browser connection runs, bad input, the page's origins, what a
closed tab or a stopped server does to the demonstration in progress, and junk on the websocket.

The served sessions here are ``bibr-tui play`` (no welcome screen: Enter twice, then a key starts a
demonstration), run through ``python -m bibr_tui.serve COMMAND`` — the same server as ``bibr-tui serve``
with another command.

The test of a server killed outright is marked ``realtime`` (the README's second phase, alone: beside
other tests its app once recorded ``crash``, not ``SIGHUP``); the others (bad input, the page, the probe
app's keys, sizes, frames, origins, places and memory, and the served apps held to leaving after a closed
tab, a stopped server or junk, whose one deadline is the server's 15 s ``--stop-wait``) only need processes
and run in the parallel phase."""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import urljoin, urlsplit

import pytest

aiohttp = pytest.importorskip("aiohttp", reason="the web extra (bibr-tui[web]) is not installed")
pytest.importorskip("textual_serve", reason="the web extra (bibr-tui[web]) is not installed")

from bibr_tui import serve
from bibr_tui.cli import build_parser, main
from bibr_tui.learning.forest import LEARNER_ENV
from bibr_tui.learning.learner import Learner
from pty_app import ANSI

ENV = {k: v for k, v in os.environ.items() if k != LEARNER_ENV} | {"PYTHONUNBUFFERED": "1"}
#: the module's one learner process, started for the first server that takes it (below)
_SHARED: list[Learner] = []


def server_env(own_learner: bool = False) -> dict[str, str]:
    """A server's environment. A server starts its own learner process, which imports scikit-learn at once
    (about 2 CPU s; 14 servers here), unless the environment names one, as ``bibr-tui serve`` allows
    (``serve.start_learner``): the servers share one, started for the first of them in this process. The
    two tests of the server's own learner (``own_learner``) go without it."""
    if own_learner:
        return ENV
    if not _SHARED:
        _SHARED.append(Learner())
    return {**ENV, LEARNER_ENV: _SHARED[0].path}


@pytest.fixture(scope="module", autouse=True)
def _shared_learner_stopped():
    yield
    while _SHARED:
        _SHARED.pop().stop()


# --- helpers -------------------------------------------------------------------------------------

class Served:
    """A server process and its URL (read from its first line)."""

    def __init__(self, argv: list[str], own_learner: bool = False):
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=server_env(own_learner))
        deadline = time.monotonic() + 30
        line = ""
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if "http://" in line or not line:
                break
        m = re.search(r"http://([^/\s]+)/", line)
        if not m:
            self.proc.kill()
            raise AssertionError(f"no URL from the server: {line!r} {self.proc.stderr.read()}")
        self.url = f"http://{m.group(1)}/"

    def stop(self, sig=signal.SIGTERM, timeout: float = 40) -> tuple[int, str, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        out, err = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, out, err


def serve_play(data: Path, *extra: str, own_learner: bool = False) -> Served:
    cmd = shlex.join([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "joint", "--seed", "1",
                      "--keys", "qwerty", "--data-dir", str(data), *extra])
    return Served([sys.executable, "-m", "bibr_tui.serve", cmd], own_learner=own_learner)


class Client:
    """A browser's side of textual-serve's websocket protocol: JSON ``[type, data]`` frames up,
    the terminal's bytes down."""

    def __init__(self, session, url: str, width: int = 100, height: int = 32):
        self.session, self.url, self.size = session, url, (width, height)
        self.received = 0
        self.output = bytearray()  # the terminal's bytes, as received
        self.closed = False

    async def __aenter__(self):
        ws_url = urljoin(self.url, f"ws?width={self.size[0]}&height={self.size[1]}")
        self.ws = await self.session.ws_connect(ws_url)
        self._reader = asyncio.create_task(self._read())
        return self

    async def _read(self):
        async for m in self.ws:
            if m.type == aiohttp.WSMsgType.BINARY:
                self.received += len(m.data)
                self.output += m.data
        self.closed = True

    async def send(self, *envelope):
        await self.ws.send_str(json.dumps(list(envelope)))

    async def keys(self, text: str):
        await self.send("stdin", text)

    async def drawn(self, more_than: int = 2000, timeout: float = 30) -> int:
        """Wait until more than ``more_than`` bytes have come since now (the app drew something)."""
        start = self.received
        deadline = time.monotonic() + timeout
        while self.received - start <= more_than:
            assert time.monotonic() < deadline, f"only {self.received - start} bytes in {timeout} s"
            assert not self.closed, "the connection was closed"
            await asyncio.sleep(0.05)
        return self.received - start

    async def shown(self, text: str, since: int, timeout: float = 30) -> int:
        """Wait until ``text`` is in the screen's text drawn since byte ``since`` (escape sequences left out,
        runs of white space matching any run, as tests/pty_app.py's ``wait_for``); returns the bytes so far."""
        words = " ".join(text.split())
        deadline = time.monotonic() + timeout
        while True:
            drawn = ANSI.sub(b"", bytes(self.output[since:])).decode("utf-8", "replace")
            if words in " ".join(drawn.split()):
                return len(self.output)
            assert time.monotonic() < deadline, f"{text!r} not drawn in {timeout} s: {drawn[-800:]!r}"
            assert not self.closed, "the connection was closed"
            await asyncio.sleep(0.05)

    async def __aexit__(self, *exc):
        await self.ws.close()
        await self._reader


def run(coro):
    return asyncio.run(coro)


async def start_demonstration(c: Client) -> None:
    """From the game's first card to a running demonstration (both blocks moving right). Each key is sent
    once the screen that takes it is drawn (they were sent 1 s apart: 2 s of each call's 2.5)."""
    await c.send("resize", {"width": 100, "height": 32})
    mark = await c.shown("Begin", 0)  # the game's card (the instructions' footer)
    await c.keys("\r")
    mark = await c.shown("round 1 of", mark)  # the round's card
    await c.keys("\r")
    await c.shown("to start", mark)  # the start prompt under the maze
    await c.keys("d")
    await c.keys("\x1b[C")
    await c.drawn(more_than=500, timeout=10)  # the blocks move
    await asyncio.sleep(0.5)


def sessions(data: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((data / "sessions").glob("*.json")) if not p.name.startswith(".")]


def statuses(rec: dict) -> list[str]:
    return [d["status"] for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]


def wait_for(pred, timeout: float = 30, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def children(pid: int, *, learner: bool = False) -> list[int]:
    """The server's app processes (``learner``: its shared forest fitter, bibr_tui.learning.learner)."""
    kids = [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    return [p for p in kids if _is_learner(p) == learner]


def _is_learner(pid: int) -> bool:
    try:
        return b"bibr_tui.learning.learner" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


# --- the command ---------------------------------------------------------------------------------

def _args(**kw) -> argparse.Namespace:
    base = {"protocol": "factorial", "condition": None, "tick_ms": None, "motion": None, "time_limit": None,
            "theme": None, "data_dir": "rel/data", "host": "127.0.0.1", "port": 8000}
    return argparse.Namespace(**{**base, **kw})


def test_the_served_command_runs_this_interpreter_with_the_study_flags_and_an_absolute_data_dir(tmp_path):
    proto = tmp_path / "my protocol's file.toml"
    argv = shlex.split(serve.served_command(_args(protocol=str(proto), condition="joint", tick_ms=25.0,
                                                  motion="cells", time_limit=30.0, theme="ansi-dark")))
    assert argv[:7] == [sys.executable, "-m", "bibr_tui", "study", "--kiosk", "--transport", "web"]
    flags = dict(zip(argv[7::2], argv[8::2]))
    assert flags == {"--protocol": str(proto), "--condition": "joint", "--tick-ms": "25", "--motion": "cells",
                     "--time-limit": "30", "--theme": "ansi-dark", "--data-dir": str(Path("rel/data").resolve())}
    assert "--seed" not in argv and "--participant" not in argv  # every participant draws their own


def test_the_served_command_is_one_that_bibr_tui_study_accepts():
    argv = shlex.split(serve.served_command(_args(condition="bibr", tick_ms=25.0, motion="cells", time_limit=30.0,
                                                  theme="ansi-dark")))
    args = build_parser().parse_args(argv[3:])
    assert (args.command, args.kiosk, args.transport) == ("study", True, "web")
    assert (args.condition, args.tick_ms, args.motion, args.time_limit) == ("bibr", 25.0, "cells", 30.0)
    assert args.data_dir == str(Path("rel/data").resolve())


@pytest.mark.parametrize("host", ["127.0.0.1", "127.3.4.5", "::1", "[::1]", "localhost"])
def test_loopback_hosts_get_no_warning(host):
    assert serve.exposure_warning(host) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "lab.example.org"])
def test_any_other_host_gets_a_warning_that_names_the_safe_ways(host):
    w = serve.exposure_warning(host)
    assert host in w and "SSH tunnel" in w and "reverse proxy with authentication" in w


# --- bad input: one line, exit 2 -----------------------------------------------------------------

def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("bibr-tui: error: ")
    return err[0]


def test_a_port_in_use_is_one_line_and_exit_2(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        assert main(["serve", "--port", str(port), "--data-dir", str(tmp_path)]) == 2
    line = _one_error_line(capsys)
    assert f"port {port} on 127.0.0.1 is in use" in line and "--port" in line


@pytest.mark.parametrize("host,says", [("192.0.2.1", "cannot listen on 192.0.2.1"),
                                       ("no-such-host.invalid", "cannot listen on 'no-such-host.invalid'")])
def test_an_address_that_cannot_be_bound_is_one_line_and_exit_2(tmp_path, capsys, host, says):
    assert main(["serve", "--host", host, "--port", "0", "--data-dir", str(tmp_path)]) == 2
    assert says in _one_error_line(capsys)


def test_a_bad_port_number_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["serve", "--port", "70000"])
    assert exc.value.code == 2
    assert "70000 is not a port number" in capsys.readouterr().err


def test_without_the_web_extra_serve_says_how_to_install_it(tmp_path):
    code = ("import sys; sys.modules['textual_serve'] = None; from bibr_tui.cli import main; "
            f"sys.exit(main(['serve', '--data-dir', {str(tmp_path)!r}]))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [("bibr-tui: error: 'serve' needs the web extra (textual_serve is not "
                                              "installed): python -m pip install 'bibr-tui[web]'")]


def test_a_bad_protocol_fails_before_serving(tmp_path, capsys):
    assert main(["serve", "--protocol", str(tmp_path / "none.toml"), "--port", "0"]) == 2
    _one_error_line(capsys)


# --- the served page -----------------------------------------------------------------------------

class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs: list[str] = []
        self.text = ""

    def handle_starttag(self, tag, attrs):
        self.refs += [v for k, v in attrs if k in ("src", "href", "action", "data-session-websocket-url") and v]

    def handle_data(self, data):
        self.text += data


def test_the_page_loads_nothing_from_another_origin_and_warns_off_loopback(tmp_path):
    s = Served([sys.executable, "-m", "bibr_tui", "serve", "--host", "0.0.0.0", "--port", "0",
                "--data-dir", str(tmp_path)])
    try:
        url = s.url.replace("0.0.0.0", "127.0.0.1")

        async def fetch():
            async with aiohttp.ClientSession() as session:
                async with session.get(url) as r:
                    assert r.status == 200
                    page = await r.text()
                p = _Refs()
                p.feed(page)
                refs = p.refs + re.findall(r"url\(\s*[\"']?([^\"')]+)", p.text)
                refs += re.findall(r"""@import\s+["']([^"']+)""", p.text)
                assert len(refs) >= 5, refs  # the stylesheet, two fonts, the script, the websocket
                for ref in refs:
                    parts = urlsplit(ref)
                    assert not parts.scheme and not parts.netloc and not ref.startswith("//"), ref
                    if ref != "ws":  # every file the page asks for is here
                        async with session.get(urljoin(url, ref)) as r:
                            assert r.status == 200, ref
                            body = await r.read()
                            assert b"fonts.googleapis" not in body and b"fonts.gstatic" not in body, ref
                # the script builds the websocket's URL from the page's own location
                assert 'new URL("ws", document.baseURI)' in page
                async with session.get(urljoin(url, "static/")) as r:
                    assert r.status in (403, 404)  # no directory listing
                return page

        run(fetch())
    finally:
        code, _out, err = s.stop()
    assert code == 0
    assert "warning: listening on 0.0.0.0" in err and "SSH tunnel" in err


# --- closed tabs, stopped servers, junk ----------------------------------------------------------

# not realtime (phase 1 since 2026-12-21, third round): its one deadline is the server's --stop-wait, 15 s
# for the app to leave after SIGHUP (it takes well under 1 s); its other waits are 10-40 s bounds on events
def test_closing_the_connection_keeps_the_demonstration_in_progress_as_abandoned(tmp_path):
    s = serve_play(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, s.url) as c:
                await start_demonstration(c)
                # the tab is closed: the app gets SIGHUP, saves, leaves
        run(go())
        wait_for(lambda: any(r.get("stopped_by") for r in sessions(tmp_path)), what="the last save")
        (rec,) = sessions(tmp_path)
        assert rec["stopped_by"] == "SIGHUP"
        assert statuses(rec) == ["abandoned"]
    finally:
        code, out, err = s.stop()
    assert code == 0
    assert "kept as abandoned" in out + err  # the app's own line, passed on to the server's console


# not realtime (phase 1 since 2026-12-21, third round): its one deadline is the server's --stop-wait, 15 s
# for the app to leave after SIGHUP (it takes well under 1 s); its other waits are 10-40 s bounds on events
def test_stopping_the_server_keeps_every_session_in_progress(tmp_path):
    s = serve_play(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, s.url) as a, Client(session, s.url) as b:
                await asyncio.gather(start_demonstration(a), start_demonstration(b))
                t = time.monotonic()
                s.proc.send_signal(signal.SIGTERM)
                while not (a.closed and b.closed):
                    assert time.monotonic() - t < 30
                    await asyncio.sleep(0.1)
        run(go())
        assert s.proc.wait(timeout=40) == 0
    finally:
        if s.proc.poll() is None:
            s.stop(signal.SIGKILL)
    recs = sessions(tmp_path)
    assert len(recs) == 2
    assert [(r["stopped_by"], statuses(r)) for r in recs] == [("SIGHUP", ["abandoned"])] * 2


JUNK_TEXT = ["not json", "{", "42", "null", "{}", "[]", "[1, 2]", '["stdin"]', '["stdin", 5]',
             '["stdin", "\\ud800\\udfff\\ud800"]', '["resize"]', '["resize", "big"]',
             '["resize", {"width": "x", "height": null}]', '["resize", {"width": 1000000000, "height": -1}]',
             '["resize", {"width": true, "height": 1e308}]', '["ping", {"a": 1}]', '["ping", "' + "x" * 500 + '"]',
             '["quit"]', '["exit"]', '["deliver_chunk_request", {"key": "x", "size": 1}]', '["focus", 1, 2, 3]',
             '[["stdin"], "x"]', '"' + "a" * 10000 + '"']
JUNK_BINARY = [b"\x00\xff" * 100, b"M\x00\x00\x00\x10{\"type\": \"quit\"}", b""]


# not realtime (phase 1 since 2026-12-21, third round): its one deadline is the server's --stop-wait, 15 s
# for the app to leave after SIGHUP (it takes well under 1 s); its other waits are 10-40 s bounds on events
def test_junk_on_the_websocket_ends_nothing_and_another_session_still_works(tmp_path):
    s = serve_play(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, s.url) as a:
                await a.send("resize", {"width": 100, "height": 32})
                await a.drawn()
                for frame in JUNK_TEXT:
                    await a.ws.send_str(frame)
                for frame in JUNK_BINARY:
                    await a.ws.send_bytes(frame)
                # the same session still answers: a resize redraws it
                await a.send("resize", {"width": 90, "height": 30})
                await a.drawn(more_than=1000)
                # terminal junk as keys: what would end the app's input (a key code beyond Unicode,
                # textual 8.2) is dropped, and so is every other sequence the game does not use
                await a.keys("\x1b[999999999999A")
                await a.keys("\x1b[1114112u")
                await a.keys("\x1b[<0;9999;-5M\x1b]52;c;!!\x07\x1bP\x1b[?1049l\x00\xff")
                await asyncio.sleep(1.0)
                await a.send("resize", {"width": 100, "height": 32})
                await a.drawn(more_than=1000)  # it still takes input
                async with Client(session, s.url) as b:  # a second session works from the start
                    await start_demonstration(b)
                assert not a.closed
        run(go())
        wait_for(lambda: len(sessions(tmp_path)) == 2 and all(r.get("stopped_by") for r in sessions(tmp_path)),
                 what="both sessions saved")
    finally:
        code, out, err = s.stop()
    assert code == 0
    assert "a connection sent 21 malformed websocket frames (ignored)" in err
    # (the two key frames that would end the app's input are dropped by the key whitelist, logged once)
    assert err.count("key input the study does not use was dropped") == 1
    assert "Traceback" not in out + err
    assert sorted(statuses(r) for r in sessions(tmp_path)) == [[], ["abandoned"]]


# not realtime (phase 1 since 2026-12-21): its waits are bounds on events (the learner listening, the autoplay
# session ending within 90 s), no deadline on the clock; passed three times in a row beside phase 1's workers
def test_served_apps_fit_their_forests_in_the_servers_one_learner_and_never_load_scikit_learn(tmp_path):
    """bibr_tui.learning.learner: a served app's round is learned by the server's learner process (its
    policies equal an in-process fit: tests/core/test_learner.py), so the app never maps scikit-learn's
    libraries; the round's rollout is recorded as usual."""
    s = serve_play(tmp_path, "--autoplay", "--exit-after", "--motion", "cells", "--demos-per-round", "1",
                   "--max-rounds", "1", own_learner=True)
    mapped: list[bool] = []
    apps: list[int] = []

    def watch_app() -> None:
        for pid in children(s.proc.pid):
            apps.append(pid) if pid not in apps else None
            try:
                mapped.append("/sklearn/" in Path(f"/proc/{pid}/maps").read_text())
            except OSError:
                pass

    async def go():
        async with aiohttp.ClientSession() as session, Client(session, s.url) as c:
            await c.send("resize", {"width": 100, "height": 32})
            deadline = time.monotonic() + 90
            while not c.closed and time.monotonic() < deadline:
                await asyncio.to_thread(watch_app)
                await asyncio.sleep(0.1)
            assert c.closed, "the autoplay session did not end"
    try:
        # (a child just forked still shows the server's command line: under load the learner was not yet
        # one when the URL came, and this unpacked an empty list)
        wait_for(lambda: children(s.proc.pid, learner=True), timeout=60, what="the server's learner process")
        (learner,) = children(s.proc.pid, learner=True)
        sock = Path(Path(f"/proc/{learner}/cmdline").read_bytes().split(b"\0")[3].decode())
        wait_for(sock.exists, timeout=60, what="the learner to listen")  # it imports scikit-learn first
        run(go())
        wait_for(lambda: sessions(tmp_path) and sessions(tmp_path)[0].get("finished_at"), what="the session saved")
    finally:
        code, out, err = s.stop()
    assert code == 0 and "Traceback" not in out + err
    (rec,) = sessions(tmp_path)
    (rnd,) = rec["games"][0]["rounds"]
    assert rnd["rollout"]["ticks"] and len(rnd["training"]) == 2
    assert len(apps) == 1 and mapped and not any(mapped)


@pytest.mark.realtime
def test_a_server_killed_outright_still_leaves_the_demonstration_abandoned_and_no_app_behind(tmp_path):
    s = serve_play(tmp_path, own_learner=True)
    pids: list[int] = []
    learners: list[int] = []

    async def go():
        async with aiohttp.ClientSession() as session, Client(session, s.url) as c:
            await start_demonstration(c)
            pids.extend(await asyncio.to_thread(children, s.proc.pid))
            learners.extend(await asyncio.to_thread(children, s.proc.pid, learner=True))
            s.proc.kill()  # no handler runs in the server: the kernel hangs the app up (PR_SET_PDEATHSIG)
            t = time.monotonic()  # up to 1 s as before, until the kernel has closed the dead server's socket
            while not c.closed and time.monotonic() - t < 1.0:
                await asyncio.sleep(0.05)
    try:
        run(go())
    except (aiohttp.ClientError, ConnectionError):
        pass
    s.proc.wait(timeout=10)
    assert len(pids) == 1 and len(learners) == 1
    wait_for(lambda: all(not Path(f"/proc/{p}").exists() or "Z" in Path(f"/proc/{p}/stat").read_text().split()[2]
                         for p in pids + learners), what="the app and the shared learner to leave")
    (rec,) = sessions(tmp_path)
    assert (rec["stopped_by"], statuses(rec)) == ("SIGHUP", ["abandoned"])


# --- kiosk means kiosk (issue 21): keys, resizes, frames, origins, places, memory, the watchdog --------

PROBE = Path(__file__).resolve().parents[1] / "served_probe.py"


class Probed:
    """A server of tests/served_probe.py, a Textual app that writes each key and terminal size it gets."""

    def __init__(self, tmp_path: Path, *options: str):
        self.log = tmp_path / "probe.jsonl"
        self.log.touch()
        cmd = shlex.join([sys.executable, str(PROBE), str(self.log)])
        self.served = Served([sys.executable, "-m", "bibr_tui.serve", cmd, *options])
        self.url = self.served.url

    def seen(self) -> list[dict]:
        return [json.loads(line) for line in self.log.read_text().splitlines()]

    def keys(self) -> list[str]:
        return [e["key"] for e in self.seen() if "key" in e]

    def sizes(self) -> list[list[int]]:
        return [e["size"] for e in self.seen() if "size" in e]

    async def wait_keys(self, *keys: str, timeout: float = 20) -> None:
        deadline = time.monotonic() + timeout
        while self.keys()[-len(keys):] != list(keys):
            assert time.monotonic() < deadline, f"the app got ...{self.keys()[-20:]}, not ...{list(keys)}"
            await asyncio.sleep(0.05)

    def stop(self) -> tuple[int, str, str]:
        return self.served.stop()


async def _connected(c: Client, p: Probed) -> None:
    await c.send("resize", {"width": 100, "height": 32})
    deadline = time.monotonic() + 30
    while not p.sizes():
        assert time.monotonic() < deadline, "the app did not start"
        await asyncio.sleep(0.05)


def test_an_in_band_resize_in_the_keys_never_reaches_the_app_and_every_size_is_capped(tmp_path):
    p = Probed(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, p.url) as c:
                await _connected(c, p)
                await c.keys("\x1b[48;10000;20000;0;0t")          # Textual's in-band resize (mode 2048)
                await c.keys("\x1b[200~\x1b[48;9000;9000;0;0t\x1b[201~")  # inside a bracketed paste
                await c.keys("\x1b")                              # an ESC, then the rest in the next frame
                await c.keys("[48;8000;8000;0;0t")
                await c.keys("x" * (serve.MAX_STDIN_CHARS - 3) + "\x1b[48;7000;7000;0;0t")  # cut inside it
                await c.keys(";7000;7000;0;0t")
                await c.send("resize", {"width": 10000, "height": 20000})  # the meta channel
                await c.keys("z")
                await p.wait_keys("z")
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0 and "Traceback" not in err
    assert p.sizes()[0] == [100, 32]
    assert max(w for w, _ in p.sizes()) <= serve.MAX_COLUMNS and max(h for _, h in p.sizes()) <= serve.MAX_ROWS, \
        p.sizes()
    assert p.sizes()[-1] == [serve.MAX_COLUMNS, serve.MAX_ROWS]
    assert "escape" in p.keys()  # the lone ESC is still the Escape key
    assert "key input the study does not use was dropped (logged once per session)" in err
    assert err.count("was dropped") == 1


def test_a_kitty_key_beyond_unicode_is_dropped_and_the_app_still_answers_keys(tmp_path):
    p = Probed(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, p.url) as c:
                await _connected(c, p)
                await c.keys("\x1b[97;1;99999999u")  # its text field is chr(99999999): Textual's input thread died
                await c.keys("\x1b[1114112u\x1b[999999999999A\x1b[<0;99999;5M\x1b[9999;9999R")
                await c.keys("a")
                await p.wait_keys("a")
                # every key the game needs, in the forms xterm.js sends, arrives as that key
                await c.keys("\x1b[A\x1bOB\x1b[1;2C\x1b[D\x1bOP\r\t\x1b[Z\x7f\x18W?\x1b[97;5u\x1b[27u")
                await p.wait_keys("up", "down", "shift+right", "left", "f1", "enter", "tab", "shift+tab",
                                  "backspace", "ctrl+x", "W", "question_mark", "ctrl+a", "escape")
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0 and "Traceback" not in err
    assert p.keys()[0] == "a", p.keys()  # nothing of the dropped sequences came through as keys


def test_the_key_whitelist_passes_each_key_the_game_needs_as_one_key_of_textual():
    from textual import events
    from textual._xterm_parser import XTermParser

    wanted = {"\x1b[A": "up", "\x1bOA": "up", "\x1b[1;5D": "ctrl+left", "\x1bOP": "f1", "\x1b[H": "home",
              "\x1b[F": "end", "\x1b[3~": "delete", "\x1b[5~": "pageup", "\x1b[Z": "shift+tab", "\r": "enter",
              "\t": "tab", "\x7f": "backspace", "\x08": "backspace", "\x13": "ctrl+s", "\x18": "ctrl+x",
              "\x1b": "escape", "\x1b[13u": "enter", "\x1b[120;5u": "ctrl+x", "d": "d", "é": "é", " ": "space"}
    for text, key in wanted.items():
        kept, dropped = serve.filter_keys(text)
        assert not dropped, (text, dropped)
        parser = XTermParser()
        got = [e.key for e in [*parser.feed(kept), *parser.tick()] if isinstance(e, events.Key)]
        assert got == [key], (text, got)
    for text in ["\x1b[48;10000;20000;0;0t", "\x1b[97;1;99999999u", "\x1b[1114112u", "\x1b[200~", "\x1b[I",
                 "\x1b]0;title\x07", "\x1bP", "\x1b[?1049l", "\x00", "\x03", "\x1b[9999;9999R", "\x1b[<0;9999;1M",
                 "\x1b[57399u", "\x1b[97;99u", "\x1ba", "\x1b[12", "\ud800"]:
        kept, dropped = serve.filter_keys(text)
        assert "\x1b" not in kept and dropped, (text, kept)


def test_a_frame_nested_deep_is_refused_before_parsing_and_the_session_goes_on(tmp_path):
    p = Probed(tmp_path)
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, p.url) as c:
                await _connected(c, p)
                await c.ws.send_str("[" * 10_000)  # json.loads raised RecursionError in the server
                await c.ws.send_str('["stdin", "' + "[" * 10_000 + '"]')  # brackets in a string are text
                await c.ws.send_str("{" * 60_000)
                await c.keys("q")
                await p.wait_keys("q")
                assert not c.closed
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0
    assert "Traceback" not in err and "RecursionError" not in err and "a connection failed" not in err
    assert "a connection sent 2 malformed websocket frames (ignored)" in err
    assert p.keys().count("left_square_bracket") == serve.MAX_STDIN_CHARS


@pytest.mark.parametrize("frame,ok", [("[[1]]", True), ("[[[1]]]", False), ('["stdin", "[{"]', True), ('["resize", {"width": 80}]', True),
                                      ('["a", [], {}]', False), ('"\\"[[["', True), ("[" * 100_000, False)])
def test_parse_frame_counts_brackets_outside_strings(frame, ok):
    assert (serve.parse_frame(frame) is not None) is ok


def test_a_websocket_from_another_origin_is_refused_with_403_and_a_log_line(tmp_path):
    p = Probed(tmp_path, "--allow-origin", "https://Study.Example.org:443/")
    try:
        async def go():
            async with aiohttp.ClientSession() as session:
                for origin in ("http://evil.example", "null", "http://evil.example", p.url.replace("127.0.0.1",
                               "127.0.0.2").rstrip("/"), "https://study.example.org:8443"):
                    with pytest.raises(aiohttp.WSServerHandshakeError) as refused:
                        await session.ws_connect(urljoin(p.url, "ws"), headers={"Origin": origin})
                    assert refused.value.status == 403, origin
                assert len(children(p.served.proc.pid)) == 0, "no app was started"
                for origin, key in ((p.url.rstrip("/"), "o"), ("https://study.example.org", "p")):  # its own; allowed
                    ws = await session.ws_connect(urljoin(p.url, "ws"), headers={"Origin": origin})
                    await ws.send_str(json.dumps(["resize", {"width": 80, "height": 24}]))
                    await ws.send_str(json.dumps(["stdin", key]))
                    await p.wait_keys(key)
                    await ws.close()
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0
    assert "refused a websocket from Origin 'http://evil.example': not this page's host" in err
    assert err.count("'http://evil.example'") == 1  # once per Origin
    assert "refused a websocket from Origin 'null'" in err
    assert p.keys() == ["o", "p"]


def test_dns_rebinding_a_foreign_host_on_loopback_is_refused(tmp_path):
    """Found in review: a page of evil.example whose name is rebound to 127.0.0.1 sends Host and Origin both of
    evil.example:PORT; the Origin check alone matched them and started a session."""
    p = Probed(tmp_path)
    port = urlsplit(p.url).port
    try:
        async def go():
            async with aiohttp.ClientSession() as session:
                for name in ("evil.example", "192.168.1.9"):
                    hostport = f"{name}:{port}"
                    with pytest.raises(aiohttp.WSServerHandshakeError) as refused:
                        await session.ws_connect(urljoin(p.url, "ws"),
                                                 headers={"Origin": f"http://{hostport}", "Host": hostport})
                    assert refused.value.status == 403, name
                assert len(children(p.served.proc.pid)) == 0, "no app was started"
                ws = await session.ws_connect(urljoin(p.url, "ws"), headers={"Origin": f"http://localhost:{port}",
                                                                             "Host": f"localhost:{port}"})
                await ws.send_str(json.dumps(["resize", {"width": 80, "height": 24}]))
                await ws.send_str(json.dumps(["stdin", "q"]))
                await p.wait_keys("q")
                await ws.close()
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0
    assert "(Host evil.example:" in err
    assert p.keys() == ["q"]


def test_host_allowed_off_loopback_and_through_an_allowed_origin():
    allowed = frozenset({"https://study.example.org"})
    assert serve.host_allowed("study.example.org", "127.0.0.1", allowed)
    assert serve.host_allowed("[::1]:8000", "::1")
    assert not serve.host_allowed("evil.example:8000", "127.0.0.1", allowed)
    assert serve.host_allowed("evil.example:8000", "0.0.0.0"), "off loopback: the exposure warning's case"


def test_over_max_sessions_the_page_and_the_websocket_say_the_study_is_full(tmp_path):
    p = Probed(tmp_path, "--max-sessions", "1")
    try:
        async def go():
            async with aiohttp.ClientSession() as session:
                async with session.get(p.url) as r:
                    assert r.status == 200 and "static/js/textual.js" in await r.text()
                async with Client(session, p.url) as c:
                    await _connected(c, p)
                    async with session.get(p.url) as r:
                        page = await r.text()
                        assert r.status == 503 and serve.FULL_TEXT in page and "textual.js" not in page
                    ws = await session.ws_connect(urljoin(p.url, "ws"))
                    first = await asyncio.wait_for(ws.receive(), 10)
                    assert first.type == aiohttp.WSMsgType.BINARY and b"The study is full" in first.data
                    closing = await asyncio.wait_for(ws.receive(), 10)
                    assert closing.type == aiohttp.WSMsgType.CLOSE and ws.close_code == serve.FULL_CLOSE_CODE
                    await c.keys("k")
                    await p.wait_keys("k")  # the session in progress is not disturbed
                # its place is free again once its app has left
                deadline = time.monotonic() + 30
                while True:
                    async with session.get(p.url) as r:
                        if r.status == 200:
                            break
                    assert time.monotonic() < deadline, "the place did not come free"
                    await asyncio.sleep(0.2)
                async with Client(session, p.url) as c:
                    await c.keys("m")
                    await p.wait_keys("m")
        run(go())
    finally:
        code, _out, err = p.stop()
    assert code == 0 and "Traceback" not in err
    assert "a connection was told the study is full (--max-sessions 1)" in err


def test_the_default_session_limit_is_two_per_core_and_bad_flags_are_one_line(tmp_path, capsys):
    assert serve.default_max_sessions() == 2 * len(os.sched_getaffinity(0))
    assert serve.limits_from(argparse.Namespace()).max_sessions == serve.default_max_sessions()
    assert main(["serve", "--port", "0", "--allow-origin", "https://x.org/path", "--data-dir", str(tmp_path)]) == 2
    assert "--allow-origin 'https://x.org/path' is not an origin" in _one_error_line(capsys)
    assert main(["serve", "--port", "0", "--max-app-memory", "500", "--data-dir", str(tmp_path)]) == 2
    assert "--max-app-memory 500 is too little for an app (at least 768 MB" in _one_error_line(capsys)
    for flag in ("--max-sessions", "--max-app-memory"):
        with pytest.raises(SystemExit):
            main(["serve", flag, "0"])
        assert "must be positive" in capsys.readouterr().err


def test_every_app_runs_under_the_memory_limit(tmp_path):
    p = Probed(tmp_path, "--max-app-memory", "800")
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, p.url) as c:
                await _connected(c, p)
                (pid,) = await asyncio.to_thread(children, p.served.proc.pid)
                limits = Path(f"/proc/{pid}/limits").read_text()
                (line,) = [x for x in limits.splitlines() if x.startswith("Max address space")]
                assert line.split()[3:5] == [str(800 * 1024 * 1024)] * 2, line
        run(go())
    finally:
        p.stop()
    served = serve_play(tmp_path / "data")  # the real app, at the default limit, in the largest terminal
    try:
        async def real():
            async with aiohttp.ClientSession() as session, Client(session, served.url) as c:
                await c.send("resize", {"width": serve.MAX_COLUMNS, "height": serve.MAX_ROWS})
                await c.drawn()
                (pid,) = await asyncio.to_thread(children, served.proc.pid)
                limits = Path(f"/proc/{pid}/limits").read_text()
                assert str(serve.DEFAULT_APP_MEMORY_MB * 1024 * 1024) in limits
                await c.keys("\r")
                await c.drawn(more_than=1000)
        run(real())
    finally:
        code, _out, err = served.stop()
    assert code == 0 and "MemoryError" not in err and "Traceback" not in err


# not realtime (phase 1 since 2026-12-21, third round): the app is stopped on purpose, so its 2 s --stop-wait
# runs out by construction; after SIGCONT it has --term-wait 40 s to save
def test_an_app_that_does_not_leave_after_sighup_is_asked_again_and_saves_before_it_ends(tmp_path):
    """A real app whose loop cannot get to its SIGHUP in time (stopped here: SIGSTOP): the server waits
    ``--stop-wait``, then sends SIGTERM and SIGCONT and waits again; the app saves the demonstration in
    progress as abandoned. (It was killed after the first wait, and that save was lost.)"""
    cmd = shlex.join([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "joint", "--seed", "1",
                      "--keys", "qwerty", "--data-dir", str(tmp_path)])
    s = Served([sys.executable, "-m", "bibr_tui.serve", cmd, "--stop-wait", "2", "--term-wait", "40"])
    try:
        async def go():
            async with aiohttp.ClientSession() as session, Client(session, s.url) as c:
                await start_demonstration(c)
                (pid,) = await asyncio.to_thread(children, s.proc.pid)
                os.kill(pid, signal.SIGSTOP)
            # the tab is closed: SIGHUP to a process that cannot act on it yet
        run(go())
        wait_for(lambda: any(r.get("stopped_by") for r in sessions(tmp_path)), timeout=40, what="the last save")
    finally:
        code, _out, err = s.stop()
    assert code == 0
    (rec,) = sessions(tmp_path)
    # (of the two signals waiting for it, the app acts on the first it gets to and leaves)
    assert rec["stopped_by"] in ("SIGHUP", "SIGTERM") and statuses(rec) == ["abandoned"]
    assert "has not left 2 s after SIGHUP: SIGTERM, waiting 40 s more for its save" in err
    assert "killed" not in err


def test_the_apps_stderr_reaches_the_servers_console_while_the_app_runs(tmp_path):
    """A served kiosk app tells the researcher of a failed save on its stderr (tests/app/test_kiosk.py): the line
    is on the server's console at once, marked with the app's pid, control characters made visible
    (textual-serve kept an app's stderr until the app had ended, then printed it on stdout)."""
    log = tmp_path / "probe.jsonl"
    console = tmp_path / "console.txt"
    cmd = shlex.join([sys.executable, str(PROBE), str(log)])
    with console.open("w") as sink:
        proc = subprocess.Popen([sys.executable, "-m", "bibr_tui.serve", cmd], stdout=subprocess.PIPE, stderr=sink,
                                text=True, env=server_env())
    try:
        url = re.search(r"http://\S+/", proc.stdout.readline()).group(0)

        async def go():
            async with aiohttp.ClientSession() as session, Client(session, url) as c:
                await c.send("resize", {"width": 80, "height": 24})
                await c.drawn(more_than=100)
                await c.keys("!")
                deadline = time.monotonic() + 20
                while "probe: a line on stderr" not in console.read_text():
                    assert time.monotonic() < deadline, console.read_text()
                    await asyncio.sleep(0.05)
                (pid,) = await asyncio.to_thread(children, proc.pid)
                assert not c.closed
                return pid
        pid = run(go())
    finally:
        proc.terminate()
        proc.communicate(timeout=40)
    assert f"bibr-tui serve: app {pid}: probe: a line on stderr \\x1b[2J while the app runs" in console.read_text()
