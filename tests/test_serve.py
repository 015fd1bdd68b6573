"""``bibr-tui serve``: the command each browser connection runs, bad input, the page's origins, what a
closed tab or a stopped server does to the demonstration in progress, and junk on the websocket.

The served sessions here are ``bibr-tui play`` (no welcome screen: Enter twice, then a key starts a
demonstration), run through ``python -m bibr_tui.serve COMMAND`` — the same server as ``bibr-tui serve``
with another command."""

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
from bibr_tui.cli import main

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


# --- helpers -------------------------------------------------------------------------------------

class Served:
    """A server process and its URL (read from its first line)."""

    def __init__(self, argv: list[str]):
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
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


def serve_play(data: Path, *extra: str) -> Served:
    cmd = shlex.join([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "joint", "--seed", "1",
                      "--data-dir", str(data), *extra])
    return Served([sys.executable, "-m", "bibr_tui.serve", cmd])


class Client:
    """A browser's side of textual-serve's websocket protocol: JSON ``[type, data]`` frames up,
    the terminal's bytes down."""

    def __init__(self, session, url: str, width: int = 100, height: int = 32):
        self.session, self.url, self.size = session, url, (width, height)
        self.received = 0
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

    async def __aexit__(self, *exc):
        await self.ws.close()
        await self._reader


def run(coro):
    return asyncio.run(coro)


async def start_demonstration(c: Client) -> None:
    """From the game's first card to a running demonstration (both blocks moving right)."""
    await c.send("resize", {"width": 100, "height": 32})
    await c.drawn()
    for _ in range(2):  # the game's card, the round's card
        await c.keys("\r")
        await asyncio.sleep(1.0)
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


def children(pid: int) -> list[int]:
    return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


# --- the command ---------------------------------------------------------------------------------

def _args(**kw) -> argparse.Namespace:
    base = {"protocol": "factorial", "condition": None, "tick_ms": None, "motion": None, "time_limit": None,
            "theme": None, "data_dir": "rel/data", "host": "127.0.0.1", "port": 8000}
    return argparse.Namespace(**{**base, **kw})


def test_the_served_command_runs_this_interpreter_with_the_study_flags_and_an_absolute_data_dir(tmp_path):
    proto = tmp_path / "my protocol's file.toml"
    argv = shlex.split(serve.served_command(_args(protocol=str(proto), condition="joint", tick_ms=25.0,
                                                  motion="cells", time_limit=30.0, theme="ansi-dark")))
    assert argv[:4] == [sys.executable, "-m", "bibr_tui", "study"]
    flags = dict(zip(argv[4::2], argv[5::2])) if "--kiosk" not in argv else None
    if flags is None:  # the kiosk build: --kiosk is a switch, --transport web follows it
        i = argv.index("--kiosk")
        assert argv[i + 1:i + 3] == ["--transport", "web"]
        rest = argv[4:i] + argv[i + 3:]
        flags = dict(zip(rest[::2], rest[1::2]))
    assert flags == {"--protocol": str(proto), "--condition": "joint", "--tick-ms": "25", "--motion": "cells",
                     "--time-limit": "30", "--theme": "ansi-dark", "--data-dir": str(Path("rel/data").resolve())}
    assert "--seed" not in argv and "--participant" not in argv  # every participant draws their own


def test_the_served_command_asks_for_kiosk_and_web_transport_when_the_study_has_them():
    argv = shlex.split(serve.served_command(_args()))
    assert ("--kiosk" in argv) == serve.study_supports("--kiosk")
    if serve.study_supports("--kiosk", "--transport"):
        assert argv[argv.index("--transport") + 1] == "web"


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
                # textual 8.2) is dropped; the rest reaches this participant's own app only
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
    assert "a connection sent 23 malformed websocket frames (ignored)" in err
    assert "Traceback" not in out + err
    assert sorted(statuses(r) for r in sessions(tmp_path)) == [[], ["abandoned"]]


def test_a_server_killed_outright_still_leaves_the_demonstration_abandoned_and_no_app_behind(tmp_path):
    s = serve_play(tmp_path)
    pids: list[int] = []

    async def go():
        async with aiohttp.ClientSession() as session, Client(session, s.url) as c:
            await start_demonstration(c)
            pids.extend(await asyncio.to_thread(children, s.proc.pid))
            s.proc.kill()  # no handler runs in the server: the kernel hangs the app up (PR_SET_PDEATHSIG)
            await asyncio.sleep(1.0)
    try:
        run(go())
    except (aiohttp.ClientError, ConnectionError):
        pass
    s.proc.wait(timeout=10)
    assert len(pids) == 1
    wait_for(lambda: all(not Path(f"/proc/{p}").exists() or "Z" in Path(f"/proc/{p}/stat").read_text().split()[2]
                         for p in pids), what="the app to leave")
    (rec,) = sessions(tmp_path)
    assert (rec["stopped_by"], statuses(rec)) == ("SIGHUP", ["abandoned"])
