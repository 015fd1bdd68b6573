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

import functools
import json
import os
import re
import secrets
import stat
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from bibr_tui import __version__
from bibr_tui.errors import BadId, BadRecord, BibrError, LockFailed, SessionBusy, SessionTooLarge, TooLarge, UnsafeInput

# the limits of what is read (bibr_tui/records/__init__.py), named here too (records.MAX_SESSION_BYTES); the
# reader itself (records.read) is imported where a data dir is listed, not at start-up
from bibr_tui.records import MAX_SESSION_BYTES as MAX_SESSION_BYTES
from bibr_tui.records import READABLE_SCHEMA_VERSIONS as READABLE_SCHEMA_VERSIONS
from bibr_tui.records import SESSIONS_FOLDER
from bibr_tui.safe_io import MAX_DEPTH, loads_json, read_regular, terminal_safe

#: 2: the motion model (pixels by default) in settings and games; positions in its units. The version
#: of every session whose games all have two blocks: they are written as before, byte for byte, and
#: older bibr-tui versions read them.
SCHEMA_VERSION = 2
#: 3: games of 2-4 blocks (``game.n_blocks``; per-block lists of that length). A session is written in
#: the lowest version that holds it (:func:`schema_version_for`): 3 only when a game has 3 or 4 blocks,
#: so that an older bibr-tui refuses it by its version rather than misreading its lists as pairs.
N_BLOCKS_SCHEMA_VERSION = 3
ENV_DATA_DIR = "BIBR_TUI_DATA_DIR"
# Every pattern that guards a file name is used with ``fullmatch``: ``re``'s ``$`` also matches before
# a trailing newline, so ``^…$`` with ``match`` let ``"p1\n"`` through (and a file ``p1\n_….json``).
PARTICIPANT_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}")
PARTICIPANT_RULE = "1-40 characters of A-Z a-z 0-9 _ -, starting with a letter or digit"
#: A session id is a file name in ``sessions/`` (and of its lock and owner file): never a path.
SESSION_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,119}")
SESSION_ID_RULE = "1-120 characters of A-Z a-z 0-9 _ -, starting with a letter or digit"
#: a session's condition: the paper's (``within``: each game has its own method), or teaching by groups of
#: one or two blocks (``ibr-k1``, ``ibr-k2``: schema version 3)
CONDITIONS = ("bibr", "joint", "within", "ibr-k1", "ibr-k2")
#: the conditions of schema version 2 (the paper's)
TWO_BLOCK_CONDITIONS = ("bibr", "joint", "within")
#: the game methods of schema version 2 (``ibr``, teaching by groups, is version 3's)
TWO_BLOCK_METHODS = ("bibr", "joint")
#: Why a session stopped before its end (``stopped_by``).
STOP_REASONS = ("quit", "SIGTERM", "SIGHUP", "SIGINT", "exit", "crash")


def n_blocks_of(game: Any) -> int:
    """How many blocks a game (a :class:`bibr_tui.study.game.Game`, or anything with a ``world``) has."""
    return getattr(getattr(game, "world", None), "n_blocks", 2)


def schema_version_for(games: list[Any], condition: str = "bibr") -> int:
    """The version a session of ``games`` is written in: :data:`SCHEMA_VERSION` (2) while every game has
    two blocks and the paper's method, :data:`N_BLOCKS_SCHEMA_VERSION` (3) once one has 3 or 4 blocks or
    teaches by groups (``ibr``, also on two blocks; an ``ibr-k*`` condition)."""
    new = (condition not in TWO_BLOCK_CONDITIONS
           or any(n_blocks_of(g) != 2 or getattr(g, "method", "bibr") not in TWO_BLOCK_METHODS for g in games))
    return N_BLOCKS_SCHEMA_VERSION if new else SCHEMA_VERSION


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
    if not isinstance(pid, str) or not PARTICIPANT_RE.fullmatch(pid):
        raise BadId(f"participant id {terminal_safe(repr(pid))[:80]} is not valid: use {PARTICIPANT_RULE}")
    return pid


def validate_session_id(sid: str) -> str:
    if not isinstance(sid, str) or not SESSION_ID_RE.fullmatch(sid):
        raise BadId(f"session id {terminal_safe(repr(sid))[:140]} cannot be a file name")
    return sid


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
            "schema_version": schema_version_for(self.games, self.condition),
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


@functools.cache
def _schema_validator():
    """The compiled ``schema/session.schema.json`` (jsonschema-rs: a full pilot record in ~20 ms, where the
    pure-Python jsonschema took 4.7 s; its patterns follow ECMA-262, whose ``$`` admits no newline)."""
    from importlib.resources import files

    import jsonschema_rs

    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text(encoding="utf-8"))
    return jsonschema_rs.validator_for(schema)


def schema_problem(rec: Any) -> str | None:
    """The first place where ``rec`` breaks the record's JSON Schema, in one line (None: it conforms):
    ``games[0].rounds[1].rollout: … is not valid …``, shortened, safe to print on a terminal."""
    try:
        err = next(iter(_schema_validator().iter_errors(rec)), None)
    except UnicodeEncodeError:  # jsonschema-rs takes text as UTF-8: a lone surrogate cannot be handed over
        return f"{_surrogate_at(rec)}: a lone UTF-16 surrogate, which UTF-8 cannot hold"
    if err is None:
        return None
    err = _most_specific(err)
    where = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in err.instance_path).lstrip(".")
    msg = terminal_safe(err.message)
    msg = msg if len(msg) <= 160 else msg[:160] + "…"
    return f"{terminal_safe(where)[:160] or 'the record'}: {msg}"


def _surrogate_at(rec: Any) -> str:
    """Where the first text (a key or a value) holding a lone surrogate is, as ``schema_problem`` words
    places (iterative: the record's nesting is bounded already, but no recursion is needed)."""
    todo: list[tuple[str, Any]] = [("", rec)]
    while todo:
        where, value = todo.pop()
        items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
        children = []
        for k, v in items:
            here = f"{where}[{k}]" if isinstance(k, int) else f"{where}.{terminal_safe(k)}"
            if (isinstance(k, str) and _has_surrogate(k)) or (isinstance(v, str) and _has_surrogate(v)):
                return here.lstrip(".")[:160]
            children.append((here, v))
        todo.extend(reversed(children))
    return "the record"


def _has_surrogate(text: str) -> bool:
    return any("\ud800" <= ch <= "\udfff" for ch in text)


def _most_specific(err):
    """For "not valid under any of the schemas" (``oneOf``/``anyOf``, e.g. a rollout: null or an episode),
    the error of the branch that got furthest into the value: what is actually wrong in it."""
    for _ in range(MAX_DEPTH):
        branches = [b for b in (getattr(err.kind, "context", None) or []) if b]
        if not branches:
            break
        err = max((b[0] for b in branches), key=lambda e: len(e.instance_path))
    return err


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
        """``sessions/<session_id>.json``; :class:`BadId` for an id that is not a plain name."""
        return self._inside(f"{validate_session_id(session_id)}.json")

    def _inside(self, name: str) -> Path:
        """``sessions/<name>``, checked to stay in the sessions folder (the ids' rule already keeps it
        there; this is the guard should that rule ever loosen)."""
        path = self.sessions_dir / name
        if os.path.dirname(os.path.normpath(path)) != os.path.normpath(self.sessions_dir):
            raise BadId(f"{terminal_safe(name)[:140]} is not a file name in {self.sessions_dir}")
        return path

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
        from filelock import Timeout

        validate_session_id(session_id)
        path = self._inside(f".{session_id}.lock")
        self.ensure()
        # mode: the lock file is made 0600 (filelock's default is 0644 under the usual umask); filelock
        # opens it with O_NOFOLLOW, so a symbolic link put there is refused (ELOOP), never followed;
        # thread_local=False: the lock is the process's (filelock's default keeps its state per thread, so
        # a lock taken in one thread looked unlocked from another, and its owner file stayed at release)
        lock = _session_lock_class()(str(path), timeout=0, mode=0o600, thread_local=False)
        try:
            lock.acquire()
        except Timeout:
            raise SessionBusy(f"session {session_id} is open in another bibr-tui; it is never written "
                              "by two at once") from None
        except OSError as exc:
            raise _lock_failed(session_id, path, exc) from None
        _make_private(path)
        owner = self._inside(f".{session_id}.owner")
        note = None
        old = read_owner(owner)
        if old is not None and (old.get("pid") != os.getpid() or old.get("host") != _host()):
            note = (f"took over session {session_id} from process {old.get('pid')} on {old.get('host')} "
                    f"(holding it since {old.get('since')}), which is no longer running")
        try:
            atomic_write_text(owner, json.dumps({"pid": os.getpid(), "host": _host(), "since": utc_now()}))
        except OSError:
            pass  # the owner file is a courtesy; the OS lock is what protects the session
        lock.note = note  # type: ignore[attr-defined]
        lock.owner_path = owner  # type: ignore[attr-defined]
        lock.owner_pid = os.getpid()  # type: ignore[attr-defined]  (a forked child's copy is not the holder)
        _HELD.add(lock)
        return lock

    def load(self, session_id: str) -> Any:
        """The parsed JSON of ``sessions/<session_id>.json``, read within the bounds of
        :mod:`bibr_tui.safe_io` (a regular file, size, nesting, integer digits). FileNotFoundError,
        SessionTooLarge, or :class:`BadRecord` naming the file and the reason."""
        path = self.path_for(session_id)
        if not os.path.lexists(path):
            raise FileNotFoundError(f"no session {session_id!r} in {self.sessions_dir}")
        try:
            return loads_json(read_regular(path, MAX_SESSION_BYTES))
        except TooLarge as exc:
            raise SessionTooLarge(path, exc.size, MAX_SESSION_BYTES) from None
        except UnsafeInput as exc:
            raise BadRecord(f"{path}: {exc}") from None
        except UnicodeDecodeError:
            raise BadRecord(f"{path}: not UTF-8") from None
        except json.JSONDecodeError as exc:
            raise BadRecord(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        except OSError as exc:
            raise BadRecord(f"{path}: cannot read: {exc.strerror or exc}") from None

    def session_files(self) -> list[Path]:
        from bibr_tui.records.read import session_paths

        return session_paths(self.data_dir)


def _host() -> str:
    import socket

    return socket.gethostname()


def _lock_failed(session_id: str, path: Path, exc: OSError) -> LockFailed:
    import errno

    if exc.errno == errno.ELOOP:
        why = ("is a symbolic link; bibr-tui never follows one there (remove it, once no bibr-tui has "
               "this session open)")
    else:
        why = f"cannot be opened: {exc.strerror or exc}"
    return LockFailed(f"cannot open session {session_id}: its lock file {path} {why}; nothing was written", exc)


def _make_private(path: Path) -> None:
    """A lock file made by an older bibr-tui (0644) becomes 0600 too; best effort."""
    try:
        st = os.stat(path, follow_symlinks=False)
        if stat.S_ISREG(st.st_mode) and st.st_mode & 0o077:
            os.chmod(path, 0o600)
    except OSError:
        pass


#: A temporary file of :func:`atomic_write_text` (``.<name>.<random>.tmp``) left by a killed writer
#: (used with ``fullmatch``; group 1: the file it was to replace, without ``.json``).
LEFTOVER_PATTERN = re.compile(r"\.(.+)\.json\.[A-Za-z0-9_]+\.tmp")
#: A temporary file modified less than this long ago (or this far in the future) may be a save in
#: progress: a save writes its file and renames it within a second or so (docs/data-format.md: a full
#: pilot session in 27 ms). It is not a leftover yet.
LIVE_WRITE_S = 60.0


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
    ``sessions/`` and ``assignment/``: never read as data, never removed automatically.

    A temporary file that may belong to a save in progress is not a leftover: one modified within
    :data:`LIVE_WRITE_S`, or one of a session whose owner file names a process still running on
    this host (it holds the session's lock, and its save may just be slow). Both rules err towards
    keeping a file: a real leftover is listed a minute later, or once its process has ended."""
    out = []
    now = time.time()
    for folder in (Path(data_dir) / "sessions", Path(data_dir) / "assignment"):
        if not folder.is_dir():
            continue
        for p in sorted(folder.iterdir()):
            m = LEFTOVER_PATTERN.fullmatch(p.name)
            if not m:
                continue
            try:
                st = p.lstat()
            except OSError:
                continue
            if not stat.S_ISREG(st.st_mode) or abs(now - st.st_mtime) < LIVE_WRITE_S:
                continue
            if folder.name == SESSIONS_FOLDER and _held_by_a_live_process(folder / f".{m.group(1)}.owner"):
                continue
            out.append(Leftover(p, st.st_size, max(0.0, now - st.st_mtime)))
    return out


#: An owner file is three short fields; anything larger is not one.
MAX_OWNER_BYTES = 4096


def read_owner(owner: Path) -> dict[str, Any] | None:
    """The owner file beside a session lock (pid, host, since), read within bounds (a regular file of
    at most :data:`MAX_OWNER_BYTES`); None when it is missing or not an owner file."""
    try:
        old = loads_json(read_regular(owner, MAX_OWNER_BYTES))
    except (OSError, ValueError, BibrError):
        return None
    return old if isinstance(old, dict) else None


def _held_by_a_live_process(owner: Path) -> bool:
    """The owner file names a process of this host that is still running (a pid reused since only
    makes a leftover wait: the safe side)."""
    old = read_owner(owner)
    pid = old.get("pid") if old is not None and old.get("host") == _host() else None
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def scan_sessions(store: SessionStore) -> tuple[list[dict[str, Any]], list[tuple[str, str]]]:
    """Unfinished sessions a participant could resume (not simulated, not ``play``), and the files
    of the sessions folder that cannot be read, each with the reason (they are never touched)."""
    from bibr_tui.records.read import iter_session_sources

    unfinished: list[dict[str, Any]] = []
    unreadable: list[tuple[str, str]] = []
    for src in iter_session_sources([store.data_dir], include_simulated=False):
        r = src.record
        if r is None:
            unreadable.append(src.skipped)
        elif r["session_id"] != src.session_id:  # a renamed copy: resume refuses it, so it is not offered
            unreadable.append((str(src.path), misnamed_problem(src.path, r["session_id"])))
        elif not r["finished_at"] and r["protocol"] != "play" and r["games"]:
            unfinished.append({"session_id": r["session_id"], "participant_id": r["participant_id"],
                               "protocol": r["protocol"], "started_at": r.get("started_at", "?")})
    return unfinished, unreadable


def misnamed_problem(path: Path, inner: str) -> str:
    """Why a session file whose record holds another session id is not resumed, and what to do."""
    inner_safe = terminal_safe(inner)[:140]
    own = Path(path).with_name(f"{inner}.json") if SESSION_ID_RE.fullmatch(inner) else None
    if own is None:
        return f"{path} holds session {inner_safe!r}, which is not a valid session id; it is not resumed"
    if os.path.lexists(own):
        return (f"{path} holds session {inner}, whose own file {own.name} is there too (this one is a copy); "
                f"resume {inner}")
    return f"{path} holds session {inner}; rename it back to {own.name}, then resume {inner}"


#: the session locks this process holds (weakly): released with their owner files when it exits
_HELD: weakref.WeakSet = weakref.WeakSet()


@functools.cache
def _session_lock_class():
    """filelock's FileLock, whose owner file (``lock.owner_path``) goes with it however it is let go. filelock
    releases a lock itself when its last reference goes (a :class:`~bibr_tui.study.run.StudyRun` never
    closed: ``study --resume ID --theme nope`` took the lock, then refused the theme) and at the process's
    exit; before, the owner file stayed there naming a process that had let the session go, and the next
    resume said it "took over" from it. Registered after filelock's own exit handler, so it runs first."""
    import atexit

    from filelock import FileLock

    class SessionLock(FileLock):
        def __del__(self, _getpid=os.getpid) -> None:
            owner_pid = self.__dict__.get("owner_pid")
            if owner_pid is not None and owner_pid != _getpid():
                # a forked child's copy of the parent's lock: filelock 3.x's own __del__ would unlock the
                # open file the child shares with the parent (4.x checks this itself)
                return
            if owner_pid is not None:
                _drop_owner(self)
            super().__del__()

    atexit.register(_release_held)
    return SessionLock


def _drop_owner(lock) -> None:
    """Remove a lock's owner file while the lock is still held (best effort: the folder may be gone)."""
    owner = lock.__dict__.get("owner_path")
    try:
        if owner is not None and lock.is_locked:
            owner.unlink()
    except Exception:  # noqa: BLE001 (from a finalizer or at exit: nothing to report to)
        pass


def _release_held() -> None:
    for lock in list(_HELD):
        if lock.__dict__.get("owner_pid") == os.getpid():  # never a forked child's copy of the parent's
            release_lock(lock)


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
