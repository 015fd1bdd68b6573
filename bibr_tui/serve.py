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
  cannot be bound is one line and exit 2, with no race between a check and the real bind;
- kiosk means kiosk (issue 21): a websocket from another web page's Origin is refused (403); at most
  ``max_sessions`` apps at once, over which the page says the study is full; every app process has a
  memory limit (``RLIMIT_AS``); a frame's nesting is bounded before it is parsed; keys are a whitelist of
  what the game needs (:func:`filter_keys`), which also keeps in-band resizes from the app; an app that does
  not leave after SIGHUP gets SIGTERM and more time before it is killed; the app's stderr reaches the
  server's console line by line as it comes (textual-serve keeps it until the app has ended).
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import aiohttp_jinja2
import jinja2
import textual_serve
from aiohttp import WSMsgType, web
from aiohttp.web_runner import GracefulExit
from textual_serve.app_service import AppService
from textual_serve.server import Server

from bibr_tui.errors import ServeError
from bibr_tui.learning.forest import LEARNER_ENV
from bibr_tui.learning.learner import Learner

log = logging.getLogger("bibr-tui.serve")

WEB_DIR = Path(__file__).resolve().parent / "web"
#: textual-serve's own static files (its client JavaScript, xterm's CSS, the Roboto Mono font), served
#: by this server under /static
TEXTUAL_SERVE_STATIC = Path(textual_serve.__file__).resolve().parent / "static"
#: a terminal larger than this (columns, rows) is an attack or a bug, not a screen
MAX_COLUMNS, MAX_ROWS = 500, 200
#: the longest text of one ``stdin`` frame passed on (a paste is cut, not refused)
MAX_STDIN_CHARS = 4096
#: seconds an app gets to save and leave after SIGHUP; then it gets SIGTERM (and SIGCONT, should it be
#: stopped) and ``TERM_WAIT_S`` more before it is killed (an app busy learning on a loaded machine, or
#: one whose event loop is held up, saves when it gets to the signal: killing it at once lost that save)
STOP_WAIT_S = 15.0
TERM_WAIT_S = 60.0
#: the largest websocket frame accepted (a browser's frames are tens of bytes; a 4,096-character paste
#: of JSON escapes stays under it)
MAX_FRAME_BYTES = 64 * 1024
#: a frame of textual-serve's protocol nests two deep at most (``["resize", {...}]``): one with more
#: brackets outside its strings is refused before ``json.loads``, whose C scanner recurses per level
#: (a 10 KB frame of ``[`` raised RecursionError in the server)
MAX_FRAME_BRACKETS = 2
_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"')
#: the memory an app process may map (MB, ``RLIMIT_AS``): measured (VmPeak), one app's address space peaks
#: at 513 MB (154 MB resident) through a whole joint game in a 120x34 browser terminal, and at 554 MB
#: (196 MB resident) in the largest terminal served, 500x200; the limit leaves room for more threads (each
#: reserves a stack and a malloc arena). A runaway app gets MemoryError (and saves through its crash path)
#: instead of taking the machine's memory
DEFAULT_APP_MEMORY_MB = 1536
#: below this an app may not start: at 350 MB one hung in OpenBLAS's start (in C, deaf to signals)
MIN_APP_MEMORY_MB = 768
#: sessions at once per CPU core by default: measured (docs/serve.md, "Load"), 4 participants moving at
#: once on 2 cores keep the tick as well as one alone; 8 keep every tick but 12 % of them come late
SESSIONS_PER_CORE = 2
#: study flags handed on to every served session: (attribute, flag)
STUDY_FLAGS = (("protocol", "--protocol"), ("condition", "--condition"), ("tick_ms", "--tick-ms"),
               ("motion", "--motion"), ("time_limit", "--time-limit"), ("theme", "--theme"), ("keys", "--keys"),
               ("lang", "--lang"))


def served_command(args: argparse.Namespace) -> str:
    """The command that runs one browser connection's session: ``bibr-tui study --kiosk --transport web``
    with the study flags of ``args`` and its data dir (already resolved to an absolute path)."""
    argv = [sys.executable, "-m", "bibr_tui", "study", "--kiosk", "--transport", "web"]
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


# --- keys: a whitelist ---------------------------------------------------------------------------

#: one token of terminal input: a complete CSI sequence, SS3 and one character, ESC and one character
#: (or ESC alone), or any single other character
_TOKEN = re.compile(r"\x1b\[[\x30-\x3f]*[\x20-\x2f]*[\x40-\x7e]|\x1bO[\x20-\x7e]|\x1b[\x20-\x7e]?|[\s\S]", re.S)
_MOD = r"(?:[1-9]|1[0-6])"  # a modifier parameter: 1 + shift, alt, ctrl, super bits
#: the escape sequences the study needs, in the forms xterm.js sends them (and Textual reads them as
#: one key each, tests/system/test_serve.py): arrows, Home, End, Shift+Tab (with modifiers), F1, Insert, Delete,
#: Page Up/Down; kitty-style CSI u for Tab, Enter, Escape, Backspace and printable ASCII (with modifiers,
#: never a text field); SGR mouse reports within 3 digits (the welcome screen's buttons); the terminal's
#: answer to the app's synchronized-output query. Nothing else: no in-band resize (``ESC [ 48 ; … t``),
#: no bracketed paste, no focus report, no key code beyond what is listed.
_ALLOWED_SEQUENCE = re.compile("|".join((
    rf"\x1b\[(?:1;{_MOD})?[ABCDHFZ]",
    r"\x1bO[ABCDHFP]",
    rf"\x1b\[1;{_MOD}P",
    rf"\x1b\[[1-6](?:;{_MOD})?~",
    rf"\x1b\[(?:9|13|27|127|3[2-9]|[4-9][0-9]|1[01][0-9]|12[0-6])(?:;{_MOD})?u",
    r"\x1b\[<[0-9]{1,3};[0-9]{1,3};[0-9]{1,3}[Mm]",
    r"\x1b\[\?2026;[0-4]\$y",
)))
#: control characters the study uses: Enter, Tab, Backspace (both forms), Ctrl+S (start, submit),
#: Ctrl+X (the served app's quit), Ctrl+Q
_ALLOWED_CONTROLS = frozenset("\r\t\x7f\x08\x13\x18\x11")
#: Escape on its own, sent so that no later frame can complete it into a sequence (Textual waits a moment
#: for what follows an ESC: ``ESC`` then a frame ``[48;9999;9999;0;0t`` would be an in-band resize)
ESCAPE_KEY = "\x1b[27u"


def filter_keys(text: str) -> tuple[str, list[str]]:
    """The part of a ``stdin`` frame passed on to the app, and the tokens dropped. Every token passed on is
    complete (a frame cut inside a sequence loses that sequence), so the app's parser is idle between frames."""
    kept: list[str] = []
    dropped: list[str] = []
    for m in _TOKEN.finditer(text):
        token = m.group()
        if token == "\x1b":
            kept.append(ESCAPE_KEY)
        elif len(token) == 1 and (token in _ALLOWED_CONTROLS or token.isprintable()):
            kept.append(token)
        elif token.startswith("\x1b") and _ALLOWED_SEQUENCE.fullmatch(token):
            kept.append(token)
        else:
            dropped.append(token)
    return "".join(kept), dropped


# --- frames and origins -------------------------------------------------------------------------

def parse_frame(text: str) -> object | None:
    """A websocket text frame as JSON, or None if it is not JSON or nests deeper than the protocol does."""
    outside = _JSON_STRING.sub("", text)
    if outside.count("[") + outside.count("{") > MAX_FRAME_BRACKETS:
        return None
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        return None


def _host_port(netloc: str, scheme: str) -> tuple[str, int] | None:
    try:
        parts = urlsplit(f"{scheme}://{netloc}")
        port = parts.port
    except ValueError:
        return None
    if not parts.hostname:
        return None
    return parts.hostname.lower(), port or (443 if scheme in ("https", "wss") else 80)


def normal_origin(origin: str) -> str | None:
    """``scheme://host[:port]`` as a browser's Origin header writes it (lower case, no default port), or
    None if ``origin`` is not one (a path, a query, another scheme, ``null``)."""
    parts = urlsplit(origin.strip())
    if parts.scheme not in ("http", "https") or parts.path not in ("", "/") or parts.query or parts.fragment \
            or parts.username or parts.password:
        return None
    hp = _host_port(parts.netloc, parts.scheme)
    if hp is None:
        return None
    host, port = hp
    shown = f"[{host}]" if ":" in host else host
    return f"{parts.scheme}://{shown}" + ("" if port == (443 if parts.scheme == "https" else 80) else f":{port}")


def origin_allowed(origin: str, host_header: str, allowed: frozenset[str] = frozenset()) -> bool:
    """A websocket's ``Origin`` is this page's own (its host and port are the request's ``Host``) or one
    of ``allowed`` (normalised with :func:`normal_origin`)."""
    normal = normal_origin(origin)
    if normal is None:
        return False
    if normal in allowed:
        return True
    scheme = urlsplit(normal).scheme
    return _host_port(urlsplit(normal).netloc, scheme) == _host_port(host_header, scheme)


def host_allowed(host_header: str, bound_host: str, allowed: frozenset[str] = frozenset()) -> bool:
    """A request's ``Host`` fits a server bound to ``bound_host``: on loopback only a loopback name or
    address (or the host of an ``allowed`` origin, as a reverse proxy may pass on). DNS rebinding: a page
    of ``evil.example`` whose name then resolves to 127.0.0.1 sends ``Host`` and ``Origin`` both of
    ``evil.example``, which the Origin check alone lets through. Off loopback any name of the machine may
    be used: that exposure is the warning's (:func:`exposure_warning`)."""
    if not is_loopback(bound_host):
        return True
    hp = _host_port(host_header, "http")
    if hp is None:
        return False
    return is_loopback(hp[0]) or any(_host_port(urlsplit(o).netloc, urlsplit(o).scheme)[0] == hp[0]
                                     for o in allowed)


def default_max_sessions() -> int:
    """``SESSIONS_PER_CORE`` per CPU core this process may use (4 on 2 cores)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, SESSIONS_PER_CORE * cores)


def _console(text: str) -> str:
    """A line for the server's console: control characters (an escape sequence) shown escaped, cut at 2,000."""
    text = re.sub(r"[\x00-\x08\x0a-\x1f\x7f-\x9f]", lambda m: f"\\x{ord(m.group()):02x}", text)
    return text[:2000]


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


def _app_preexec(memory_mb: int | None) -> Any:
    """What runs in the app process before it starts: SIGHUP when the server dies (Linux
    ``PR_SET_PDEATHSIG``, even by ``kill -9``), so the app saves as for a closed terminal instead of finding
    its output pipe broken; and its address space limited to ``memory_mb`` (``RLIMIT_AS``)."""
    def preexec() -> None:
        if sys.platform.startswith("linux"):
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGHUP)
        if memory_mb is not None:
            import resource

            limit = memory_mb * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return preexec


async def _relay_stderr(stream: asyncio.StreamReader, pid: int) -> None:
    """The app's stderr on the server's, line by line as it comes (a kiosk app's messages for the
    researcher: a failed save, where a stopped session is), each line marked with the app's pid."""
    pending = b""
    while chunk := await stream.read(4096):
        *lines, pending = (pending + chunk).split(b"\n")
        if len(pending) > 4096:
            lines, pending = [*lines, pending], b""
        for line in lines:
            print(f"bibr-tui serve: app {pid}: {_console(line.decode('utf-8', 'replace'))}", file=sys.stderr,
                  flush=True)
    if pending:
        print(f"bibr-tui serve: app {pid}: {_console(pending.decode('utf-8', 'replace'))}", file=sys.stderr,
              flush=True)


class StudyAppService(AppService):
    """One browser connection's app process (see the module docstring for what differs)."""

    def __init__(self, *args: Any, memory_mb: int | None = None, stop_wait_s: float = STOP_WAIT_S,
                 term_wait_s: float = TERM_WAIT_S, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.memory_mb = memory_mb
        self.stop_wait_s, self.term_wait_s = stop_wait_s, term_wait_s
        self._announced_exit = False
        self._stopping: asyncio.Task[None] | None = None
        self._relay: asyncio.Task[None] | None = None
        #: key tokens dropped by the whitelist, and whether that was logged (once per app)
        self.dropped_keys = 0

    async def _open_app_process(self, width: int = 80, height: int = 24):
        environment = self._build_environment(width=width, height=height)
        self._process = process = await asyncio.create_subprocess_exec(
            *shlex.split(self.command), stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE, env=environment, start_new_session=True,
            preexec_fn=_app_preexec(self.memory_mb))
        self._stdin = process.stdin
        assert process.stderr is not None
        self._relay = asyncio.create_task(_relay_stderr(process.stderr, process.pid))
        return process

    async def run(self) -> None:
        """textual-serve's loop over the app's packets (its own, less the stderr it keeps until the app
        ends: :func:`_relay_stderr` passes that on as it comes)."""
        process = self._process
        assert process is not None and process.stdout is not None
        stdout = process.stdout
        try:
            for _ in range(10):  # the prelude of a Textual app
                line = await stdout.readline()
                if not line or line == b"__GANGLION__\n":
                    break
            if not line:
                log.error("app process %s ended before it started (its messages are above)", process.pid)
            while True:
                kind = await stdout.readexactly(1)
                payload = await stdout.readexactly(int.from_bytes(await stdout.readexactly(4), "big"))
                if kind == b"D":
                    await self.on_data(payload)
                elif kind == b"M":
                    await self.on_meta(payload)
                elif kind == b"P":
                    await self.on_packed(payload)
        except (asyncio.IncompleteReadError, ConnectionResetError, ValueError, asyncio.CancelledError):
            pass

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    async def send_keys(self, text: str) -> None:
        """A ``stdin`` frame's text, through the whitelist (:func:`filter_keys`); what is dropped is
        counted, and logged once for this app."""
        kept, dropped = filter_keys(text[:MAX_STDIN_CHARS])
        if dropped:
            if not self.dropped_keys:
                log.warning("app %s: key input the study does not use was dropped (logged once per session), "
                            "e.g. %s", self.pid, _console(ascii(dropped[0])[:80]))
            self.dropped_keys += len(dropped)
        if kept:
            await self.send_bytes(kept.encode("utf-8", "replace"))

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
        except (ConnectionError, RuntimeError, ValueError, AttributeError):
            pass

    async def stop(self) -> None:
        """SIGHUP (the app keeps a demonstration in progress as abandoned and saves), then wait for the
        process; if it has not left after ``stop_wait_s``, SIGTERM and SIGCONT and ``term_wait_s`` more; SIGKILL
        only then. Safe to call more than once."""
        if self._task is None:
            return
        if self._stopping is None:
            self._stopping = asyncio.ensure_future(self._stop())
        await asyncio.shield(self._stopping)

    async def _left(self, process: asyncio.subprocess.Process, timeout: float) -> bool:
        try:
            await asyncio.wait_for(asyncio.shield(process.wait()), timeout)
        except TimeoutError:
            return False
        return True

    async def _stop(self) -> None:
        await self._download_manager.cancel_app_downloads(app_service_id=self.app_service_id)
        process = self._process
        assert process is not None and self._task is not None
        if process.returncode is None and not self._announced_exit:
            _signal(process, signal.SIGHUP)
        if not await self._left(process, self.stop_wait_s):
            # not a kill yet: an app whose loop is held up (learning on a loaded machine, a stopped process)
            # saves when it gets to the signal; SIGTERM is a second signal, after which it just leaves
            log.warning("app process %s has not left %.0f s after SIGHUP: SIGTERM, waiting %.0f s more for its save",
                        process.pid, self.stop_wait_s, self.term_wait_s)
            _signal(process, signal.SIGTERM)
            _signal(process, signal.SIGCONT)
            if not await self._left(process, self.term_wait_s):
                log.error("app process %s did not leave %.0f s after SIGHUP and SIGTERM; killed (what it had not "
                          "saved is lost)", process.pid, self.stop_wait_s + self.term_wait_s)
                _signal(process, signal.SIGKILL)
                await process.wait()
        for task in (self._task, self._relay):
            if task is not None:
                try:
                    await asyncio.wait_for(task, 5)
                except (TimeoutError, asyncio.CancelledError):
                    task.cancel()
        self._task = None


def _signal(process: asyncio.subprocess.Process, sig: int) -> None:
    try:
        process.send_signal(sig)
    except ProcessLookupError:
        pass


def _graceful_exit() -> None:
    raise GracefulExit()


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


@dataclass(frozen=True)
class Limits:
    """What a server allows (``bibr-tui serve``'s flags; ``None``: no limit)."""

    #: apps at once; a connection over it is told the study is full
    max_sessions: int | None = None
    #: websocket Origins accepted besides the page's own (normalised, :func:`normal_origin`)
    allow_origins: frozenset[str] = frozenset()
    #: each app's address space, MB
    app_memory_mb: int | None = DEFAULT_APP_MEMORY_MB
    stop_wait_s: float = STOP_WAIT_S
    term_wait_s: float = TERM_WAIT_S


#: the close code of a websocket refused because the study is full ("try again later", RFC 6455)
FULL_CLOSE_CODE = 1013
FULL_TEXT = ("The study is full at the moment: every place is taken. Please tell the researcher, or try again "
             "in a few minutes (reload this page).")


class StudyServer(Server):
    """textual-serve's server with bibr-tui's template, process handling and input checks."""

    def __init__(self, command: str, *, sock: socket.socket, title: str = "bibr-tui study",
                 banner: str | None = None, limits: Limits | None = None) -> None:
        host, port = sock.getsockname()[:2]
        super().__init__(command, host=host, port=port, title=title,
                         statics_path=TEXTUAL_SERVE_STATIC, templates_path=WEB_DIR / "templates")
        self.sock = sock
        self.banner = banner
        self.limits = limits or Limits()
        #: the live app services, for a clean shutdown and for the load benchmark
        self.services: set[StudyAppService] = set()
        #: connections holding a place (counted before the first await, so two at once cannot both pass)
        self.places = 0
        #: websocket frames ignored as malformed, key tokens dropped, over every connection
        self.bad_frames = 0
        self.dropped_keys = 0
        self.sessions_started = 0
        self.refused_full = 0
        self.refused_origins: dict[str, int] = {}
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

    @property
    def full(self) -> bool:
        return self.limits.max_sessions is not None and self.places >= self.limits.max_sessions

    async def handle_index(self, request: web.Request) -> web.Response:
        font_size = _dimension(request.query.get("fontsize", "16"), 16, 64)
        context = {"font_size": max(8, font_size), "title": self.title, "full": self.full, "full_text": FULL_TEXT,
                   "full_code": FULL_CLOSE_CODE}
        return aiohttp_jinja2.render_template("app_index.html", request, context,
                                              status=503 if self.full else 200)

    def _refuse_origin(self, origin: str) -> web.Response:
        shown = _console(ascii(origin)[:200])
        seen = self.refused_origins.get(shown, 0)
        self.refused_origins[shown] = seen + 1
        if not seen and len(self.refused_origins) <= 100:
            log.warning("refused a websocket from Origin %s: not this page's host (--allow-origin adds one; logged "
                        "once per Origin)", shown)
        return web.Response(status=403, text="This study's page is served from its own address only.\n")

    async def _refuse_full(self, request: web.Request) -> web.WebSocketResponse:
        """The first and only message of a websocket over the limit: the study is full (as terminal text, which
        textual-serve's page shows), then close code 1013, on which the page says so."""
        self.refused_full += 1
        log.warning("a connection was told the study is full (--max-sessions %d)",
                    self.limits.max_sessions)
        websocket = web.WebSocketResponse(max_msg_size=MAX_FRAME_BYTES)
        await websocket.prepare(request)
        await websocket.send_bytes(f"\r\n  {FULL_TEXT}\r\n".encode())
        await websocket.close(code=FULL_CLOSE_CODE, message=b"the study is full")
        return websocket

    async def handle_websocket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin")
        # (no Origin: not a browser, e.g. the load benchmark's clients; what a browser opens from another
        # web page always carries that page's Origin, which is what this check is for)
        if origin is not None and not origin_allowed(origin, request.host, self.limits.allow_origins):
            return self._refuse_origin(origin)
        if not host_allowed(request.host, self.sock.getsockname()[0], self.limits.allow_origins):
            return self._refuse_origin(f"{origin} (Host {request.host})")
        if self.full:
            return await self._refuse_full(request)
        self.places += 1
        try:
            return await self._session(request)
        finally:
            self.places -= 1

    async def _session(self, request: web.Request) -> web.WebSocketResponse:
        websocket = web.WebSocketResponse(heartbeat=15, max_msg_size=MAX_FRAME_BYTES)
        width = _dimension(request.query.get("width", "80"), 80, MAX_COLUMNS)
        height = _dimension(request.query.get("height", "24"), 24, MAX_ROWS)
        service: StudyAppService | None = None
        lim = self.limits
        try:
            await websocket.prepare(request)
            service = StudyAppService(self.command, write_bytes=websocket.send_bytes, write_str=websocket.send_str,
                                      close=websocket.close, download_manager=self.download_manager,
                                      debug=self.debug, memory_mb=lim.app_memory_mb, stop_wait_s=lim.stop_wait_s,
                                      term_wait_s=lim.term_wait_s)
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
                self.dropped_keys += service.dropped_keys
            if not websocket.closed:
                await websocket.close()
        return websocket

    async def _process_messages(self, websocket: web.WebSocketResponse, app_service: StudyAppService) -> None:
        """The browser's frames (textual-serve's protocol: JSON arrays ``[type, data]``), each checked:
        anything else is ignored and counted, never passed on."""
        bad = 0
        async for message in websocket:
            envelope = parse_frame(message.data) if message.type == WSMsgType.TEXT else None
            if not (isinstance(envelope, list) and envelope and isinstance(envelope[0], str)):
                bad += 1
                continue
            kind, data = envelope[0], (envelope[1] if len(envelope) > 1 else None)
            if kind == "stdin" and isinstance(data, str):
                await app_service.send_keys(data)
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
        learner = start_learner()
        try:
            web.run_app(self._make_app(), sock=self.sock, handle_signals=False, loop=loop,
                        print=lambda *args: None, access_log=None,
                        shutdown_timeout=self.limits.stop_wait_s + self.limits.term_wait_s + 10)
        finally:
            if learner is not None:
                learner.stop()
                os.environ.pop(LEARNER_ENV, None)


def start_learner() -> Learner | None:
    """The one process that fits every app's forests (bibr_tui.learning.learner: an app then holds no
    scikit-learn, about 90 MB less each), its socket put in the environment the apps inherit. Not
    waited for: an app whose round ends before the learner listens (it imports scikit-learn first), or
    after it has died, fits its own forests, with the same result. None when one is given from outside."""
    if os.environ.get(LEARNER_ENV):
        return None
    learner = Learner()
    os.environ[LEARNER_ENV] = learner.path
    return learner


def limits_from(args: argparse.Namespace) -> Limits:
    """The serve command's ``--max-sessions``, ``--allow-origin`` and ``--max-app-memory``, checked."""
    origins = set()
    for origin in getattr(args, "allow_origin", None) or ():
        normal = normal_origin(origin)
        if normal is None:
            raise ServeError(f"--allow-origin {origin!r} is not an origin: give scheme://host[:port], e.g. "
                             "https://study.example.org (no path)")
        origins.add(normal)
    sessions = getattr(args, "max_sessions", None)
    memory = getattr(args, "max_app_memory", None)
    if memory is not None and memory < MIN_APP_MEMORY_MB:
        raise ServeError(f"--max-app-memory {memory} is too little for an app (at least {MIN_APP_MEMORY_MB} MB; "
                         f"one peaks at about 550, the default is {DEFAULT_APP_MEMORY_MB})")
    return Limits(max_sessions=sessions if sessions is not None else default_max_sessions(),
                  allow_origins=frozenset(origins),
                  app_memory_mb=memory if memory is not None else DEFAULT_APP_MEMORY_MB)


def run(args: argparse.Namespace) -> int:
    """``bibr-tui serve`` once the CLI has checked the protocol and made the data dir."""
    limits = limits_from(args)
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
    banner = (f"bibr-tui serve: http://{shown}:{port}/ (one session per browser tab, at most {limits.max_sessions} "
              f"at once; sessions saved in {Path(args.data_dir).resolve()}). Ctrl+C stops: sessions in progress "
              "are kept as abandoned.")
    StudyServer(command, sock=sock, banner=banner, limits=limits).serve()
    return 0


def _main(argv: list[str]) -> None:
    """``python -m bibr_tui.serve COMMAND [PORT] [options]``: serve any command (the tests and the load
    benchmark serve ``bibr-tui play --autoplay``) on 127.0.0.1; no session limit unless ``--max-sessions``."""
    p = argparse.ArgumentParser(prog="python -m bibr_tui.serve")
    p.add_argument("command")
    p.add_argument("port", nargs="?", type=int, default=0)
    p.add_argument("--max-sessions", type=int)
    p.add_argument("--allow-origin", action="append", default=[])
    p.add_argument("--max-app-memory", type=int, default=DEFAULT_APP_MEMORY_MB)
    p.add_argument("--stop-wait", type=float, default=STOP_WAIT_S)
    p.add_argument("--term-wait", type=float, default=TERM_WAIT_S)
    a = p.parse_args(argv)
    limits = Limits(max_sessions=a.max_sessions, allow_origins=frozenset(filter(None, map(normal_origin,
                    a.allow_origin))), app_memory_mb=a.max_app_memory, stop_wait_s=a.stop_wait,
                    term_wait_s=a.term_wait)
    sock = bind("127.0.0.1", a.port)
    host, port = sock.getsockname()[:2]
    StudyServer(a.command, sock=sock, banner=f"bibr-tui serve: http://{host}:{port}/", limits=limits).serve()


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    _main(sys.argv[1:])
