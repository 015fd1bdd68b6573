"""Session records: the data contract (``schema/session.schema.json``) and crash-safe storage.

One JSON file per session, ``<data dir>/sessions/<session_id>.json``, rewritten
atomically after every demonstration and every rollout: the new content goes to
a temporary file in the same folder (``.<session_id>.json.<random>.tmp``,
never matched by ``*.json``), is flushed and fsync'ed, and replaces the old file
with ``os.replace``; then the folder is fsync'ed so the rename itself survives a
power cut. A reader therefore sees either the previous or the new complete file.

Data dir: ``--data-dir`` > ``$BIBR_TUI_DATA_DIR`` > the platform's user data
dir for "bibr-tui" (platformdirs). It is created with mode 0700, files 0600.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from bibr_tui import __version__
from bibr_tui.errors import BibrError

# the limits of what is read are study/sources.py's, named here too (records.MAX_SESSION_BYTES)
from bibr_tui.study.sources import MAX_SESSION_BYTES as MAX_SESSION_BYTES
from bibr_tui.study.sources import READABLE_SCHEMA_VERSIONS as READABLE_SCHEMA_VERSIONS
from bibr_tui.study.sources import (
    SESSIONS_FOLDER,
    iter_session_sources,
    read_bounded,
    session_paths,
)

#: 2: the motion model (pixels by default) in settings and games; positions in its units.
SCHEMA_VERSION = 2
ENV_DATA_DIR = "BIBR_TUI_DATA_DIR"
PARTICIPANT_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,39}$")
PARTICIPANT_RULE = "1-40 characters of A-Z a-z 0-9 _ -, starting with a letter or digit"
CONDITIONS = ("bibr", "joint", "within")
#: Why a session stopped before its end (``stopped_by``).
STOP_REASONS = ("quit", "SIGTERM", "SIGHUP", "SIGINT", "exit", "crash")


class SessionBusy(BibrError, RuntimeError):
    """Another process holds the session (a state, not bad input: exit 1)."""

    exit_code = 1


def default_data_dir() -> Path:
    from platformdirs import user_data_dir

    return Path(user_data_dir("bibr-tui", appauthor=False))


def resolve_data_dir(cli_value: str | os.PathLike[str] | None = None) -> Path:
    if cli_value:
        return Path(cli_value).expanduser()
    env = os.environ.get(ENV_DATA_DIR)
    if env:
        return Path(env).expanduser()
    return default_data_dir()


def validate_participant_id(pid: str) -> str:
    if not PARTICIPANT_RE.match(pid):
        raise ValueError(f"participant id {pid!r} is not valid: use {PARTICIPANT_RULE}")
    return pid


def new_participant_id() -> str:
    """A pseudonymous id such as ``p-7k3q9x``."""
    alphabet = "abcdefghjkmnpqrstuvwxyz23456789"
    return "p-" + "".join(secrets.choice(alphabet) for _ in range(6))


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def new_session_id(participant_id: str, now: datetime | None = None) -> str:
    now = now or datetime.now(timezone.utc)
    return f"{participant_id}_{now.strftime('%Y%m%dT%H%M%SZ')}_{secrets.token_hex(3)}"


@dataclass
class Session:
    """A session in memory; ``games`` are :class:`bibr_tui.study.game.Game` objects."""

    session_id: str
    participant_id: str
    protocol: str
    condition: str
    seed: int
    settings: dict[str, Any]
    simulated: bool = False
    games: list[Any] = field(default_factory=list)
    survey: dict[str, Any] | None = None
    started_at: str = field(default_factory=utc_now)
    finished_at: str | None = None
    app_version: str = __version__
    #: where the protocol came from ("bundled" or a file path) and how the condition was assigned
    protocol_source: str = "bundled"
    assignment: str = "random"
    #: why the last run of this session ended before it finished: "quit" | "SIGTERM" | "SIGHUP" | "SIGINT" |
    #: "crash"; None while it runs (a file left with None and no live lock: killed hard, e.g. kill -9)
    stopped_by: str | None = None
    #: every such stop, kept across resumes: [{at, by}]
    stops: list[dict[str, Any]] = field(default_factory=list)
    #: the session file's moves to another data dir after a failed save: [{at, from, to, error}]
    moves: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        validate_participant_id(self.participant_id)
        if self.condition not in CONDITIONS:
            raise ValueError(f"unknown condition {self.condition!r} (known: {', '.join(CONDITIONS)})")

    def to_json(self) -> dict[str, Any]:
        return {**self._head(), "games": [g.to_json() for g in self.games]}

    def to_json_text(self) -> str:
        """``json.dumps(self.to_json())`` (compact) without re-serialising finished episodes:
        a pilot session at the 20 ms tick holds some 70 episodes of 200-300 ticks."""
        games = ",".join(g.to_json_text() for g in self.games)
        return json.dumps(self._head(), ensure_ascii=False, separators=(",", ":"))[:-1] + f',"games":[{games}]}}'

    def _head(self) -> dict[str, Any]:
        return {
            "schema_version": SCHEMA_VERSION,
            "session_id": self.session_id,
            "participant_id": self.participant_id,
            "simulated": self.simulated,
            "protocol": self.protocol,
            "condition": self.condition,
            "seed": self.seed,
            "app_version": self.app_version,
            "started_at": self.started_at,
            "finished_at": self.finished_at,
            "protocol_source": self.protocol_source,
            "assignment": self.assignment,
            "settings": dict(self.settings),
            "survey": self.survey,
            "stopped_by": self.stopped_by,
            "stops": [dict(x) for x in self.stops],
            "moves": [dict(x) for x in self.moves],
        }


def atomic_write_text(path: Path, text: str, mode: int = 0o600) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old or the new file, never a mix."""
    folder = path.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


class SessionStore:
    """The sessions folder of a data dir."""

    def __init__(self, data_dir: Path):
        self.data_dir = Path(data_dir)
        self.sessions_dir = self.data_dir / SESSIONS_FOLDER

    def ensure(self) -> None:
        for d in (self.data_dir, self.sessions_dir):
            d.mkdir(mode=0o700, parents=True, exist_ok=True)

    def path_for(self, session_id: str) -> Path:
        if "/" in session_id or "\\" in session_id or session_id.startswith("."):
            raise ValueError(f"session id {session_id!r} cannot be a file name")
        return self.sessions_dir / f"{session_id}.json"

    def save(self, session: Session) -> Path:
        self.ensure()
        path = self.path_for(session.session_id)
        atomic_write_text(path, session.to_json_text())
        return path

    def lock(self, session_id: str):
        """Hold ``sessions/.<session_id>.lock`` (filelock: an OS lock, gone with the process), so two
        bibr-tui instances never write the same session file. Raises SessionBusy.

        Beside it, ``.<session_id>.owner`` names the holder (pid, host, since). A process that died
        holding the lock (kill -9, a power cut) leaves its owner file behind; the next holder takes
        over and says so in ``lock.note``."""
        from filelock import FileLock, Timeout

        self.ensure()
        lock = FileLock(str(self.sessions_dir / f".{session_id}.lock"), timeout=0)
        try:
            lock.acquire()
        except Timeout:
            raise SessionBusy(f"session {session_id} is open in another bibr-tui; it is never written "
                              "by two at once") from None
        owner = self.sessions_dir / f".{session_id}.owner"
        note = None
        try:
            old = json.loads(owner.read_text(encoding="utf-8"))
            if old.get("pid") != os.getpid() or old.get("host") != _host():
                note = (f"took over session {session_id} from process {old.get('pid')} on {old.get('host')} "
                        f"(holding it since {old.get('since')}), which is no longer running")
        except (OSError, ValueError, AttributeError):
            pass
        try:
            atomic_write_text(owner, json.dumps({"pid": os.getpid(), "host": _host(), "since": utc_now()}))
        except OSError:
            pass  # the owner file is a courtesy; the OS lock is what protects the session
        lock.note = note  # type: ignore[attr-defined]
        lock.owner_path = owner  # type: ignore[attr-defined]
        return lock

    def load(self, session_id: str) -> dict[str, Any]:
        path = self.path_for(session_id)
        if not path.is_file():
            raise FileNotFoundError(f"no session {session_id!r} in {self.sessions_dir}")
        return json.loads(read_bounded(path).decode("utf-8"))  # over the limit: SessionTooLarge (ValueError)

    def session_files(self) -> list[Path]:
        return session_paths(self.data_dir)


def _host() -> str:
    import socket

    return socket.gethostname()


#: A temporary file of :func:`atomic_write_text` (``.<name>.<random>.tmp``) left by a killed writer.
LEFTOVER_PATTERN = re.compile(r"^\..+\.json\.[A-Za-z0-9_]+\.tmp$")


@dataclass(frozen=True)
class Leftover:
    path: Path
    size: int
    age_s: float

    def describe(self) -> str:
        return f"{self.path} ({self.size} bytes, {_age(self.age_s)} old)"


def _age(seconds: float) -> str:
    for unit, n in (("d", 86400), ("h", 3600), ("min", 60)):
        if seconds >= n:
            return f"{seconds / n:.0f} {unit}"
    return f"{seconds:.0f} s"


def find_leftovers(data_dir: Path) -> list[Leftover]:
    """Temporary files of interrupted writes (a kill -9 during a save) in the data dir's
    ``sessions/`` and ``assignment/``: never read as data, never removed automatically."""
    import time

    out = []
    now = time.time()
    for folder in (Path(data_dir) / "sessions", Path(data_dir) / "assignment"):
        if not folder.is_dir():
            continue
        for p in sorted(folder.iterdir()):
            if LEFTOVER_PATTERN.match(p.name) and p.is_file():
                try:
                    st = p.stat()
                except OSError:
                    continue
                out.append(Leftover(p, st.st_size, max(0.0, now - st.st_mtime)))
    return out


def scan_sessions(store: SessionStore) -> tuple[list[dict[str, Any]], list[tuple[str, str]]]:
    """Unfinished sessions a participant could resume (not simulated, not ``play``), and the files
    of the sessions folder that cannot be read, each with the reason (they are never touched)."""
    unfinished: list[dict[str, Any]] = []
    unreadable: list[tuple[str, str]] = []
    for src in iter_session_sources([store.data_dir], include_simulated=False):
        r = src.record
        if r is None:
            unreadable.append(src.skipped)
        elif not r["finished_at"] and r["protocol"] != "play" and r["games"]:
            unfinished.append({"session_id": r["session_id"], "participant_id": r["participant_id"],
                               "protocol": r["protocol"], "started_at": r.get("started_at", "?")})
    return unfinished, unreadable


def release_lock(lock) -> None:
    """Release a session lock and remove its owner file; best effort (the folder may be gone)."""
    if lock is None:
        return
    try:
        if not lock.is_locked:
            return
    except OSError:
        pass
    owner = getattr(lock, "owner_path", None)
    if owner is not None:
        try:
            owner.unlink()
        except OSError:
            pass
    try:
        lock.release(force=True)
    except OSError:
        pass
