"""Reading session files: the one place that lists, size-checks, parses and validates them.

A *data dir* keeps its sessions as ``<data dir>/sessions/<session_id>.json`` (docs/data-format.md);
names starting with ``.`` (the temporary files of a save, locks, owner files) are never sessions.
Everything here only reads: nothing is ever written into a data dir, a file that cannot be used is
named with the reason and left as it is.

Several data dirs (a lab's laptops copied into one folder tree) are read as one set of sessions by
:func:`iter_session_sources`. A session id found in more than one of them is decided from the
listing (the file name carries the id) before any record is read:

- the copies are byte-identical (same SHA-256): a *duplicate*, used once, from the first data dir
  given; the other copies are named in ``duplicate_of``;
- they differ: a *conflict*. Every copy is skipped, each with a problem naming all the copies.
  Picking one would be a guess — a copy may be an earlier, shorter state of the same session (a
  laptop copied mid-study, or a session moved to another data dir after a failed save, see
  ``moves``), or two sessions may share an id by mistake — so the person who knows the machines
  decides (pass only the data dir that holds the copy to use).

One record is in memory at a time; the listing (paths only) and the set of session ids read so far
are all that grows with the number of sessions.

This module imports nothing of the project but the constants of the data contract, so that both the
writer (:mod:`bibr_tui.study.records`) and the readers (the report, the export) stand on it.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

#: Versions this bibr-tui reads (version 1 = the cells model at 100 ms, before motion models).
READABLE_SCHEMA_VERSIONS = (1, 2)
#: Session files larger than this are refused rather than loaded.
MAX_SESSION_BYTES = 64 * 2**20
#: The folder of a data dir that holds the session files.
SESSIONS_FOLDER = "sessions"
#: How the problem of a file in conflict begins (:attr:`SessionSource.conflict`).
CONFLICT = "conflict: "

_SESSION_KEYS = ("session_id", "participant_id", "simulated", "protocol", "condition", "games", "finished_at")
_GAME_KEYS = ("label", "map", "map_rows", "method", "practice", "status", "rounds")
_EPISODE_KEYS = ("kind", "status", "ticks", "final_positions", "metrics")


class SessionTooLarge(ValueError):
    """A session file over :data:`MAX_SESSION_BYTES`: refused, not loaded."""

    def __init__(self, path: Path, size: int):
        super().__init__(f"{path}: larger than {MAX_SESSION_BYTES // 2**20} MiB; not loaded")
        self.path = path
        self.size = size


@dataclass(frozen=True)
class SessionSource:
    """One session file as read: ``record`` is the parsed, validated JSON, or None when ``problem``
    says why the file is not used (unreadable, too large, fails validation, or a conflict).
    ``duplicate_of``: the byte-identical copies of this file in other data dirs (not read again)."""

    path: Path
    data_dir: Path
    session_id: str
    record: dict | None
    problem: str | None
    duplicate_of: tuple[Path, ...] = ()

    def __post_init__(self) -> None:
        if (self.record is None) == (self.problem is None):
            raise ValueError("a session source has either a record or a problem")

    @property
    def skipped(self) -> tuple[str, str]:
        """``(path, problem)`` of a file that is not used (its record is None)."""
        return str(self.path), str(self.problem)

    @property
    def conflict(self) -> bool:
        """Skipped because another data dir holds a different file for the same session id."""
        return self.problem is not None and self.problem.startswith(CONFLICT)


def sessions_folder(data_dir: Path) -> Path:
    return Path(data_dir) / SESSIONS_FOLDER


def session_paths(data_dir: Path) -> list[Path]:
    """The candidate session files of a data dir (``*.json`` not starting with ``.``), sorted.
    Directories and other non-files named ``*.json`` are listed too, so that they are named."""
    folder = sessions_folder(data_dir)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if not p.name.startswith(".") and p.suffix == ".json")


def read_bounded(path: Path) -> bytes:
    """The bytes of a session file; :class:`SessionTooLarge` over :data:`MAX_SESSION_BYTES` (the one
    size check of every reader). A file over the limit is refused from its size, before any of it is
    read; one that grew past the limit while being read is refused too."""
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size > MAX_SESSION_BYTES:
            raise SessionTooLarge(Path(path), size)
        data = f.read()
    if len(data) > MAX_SESSION_BYTES:
        raise SessionTooLarge(Path(path), len(data))
    return data


def check_record(rec: Any) -> str | None:
    """The first structural problem of a session record (None: usable). Checks what every reader
    relies on (docs/data-format.md); the full contract is ``schema/session.schema.json``."""
    if not isinstance(rec, dict):
        return "not a JSON object"
    if rec.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        return (f"schema_version {rec.get('schema_version')!r}, this bibr-tui reads "
                f"{', '.join(map(str, READABLE_SCHEMA_VERSIONS))}")
    for key in _SESSION_KEYS:
        if key not in rec:
            return f"missing {key!r}"
    if not isinstance(rec["session_id"], str):
        return "'session_id' is not a string"
    if not isinstance(rec["games"], list):
        return "'games' is not a list"
    try:
        for g in rec["games"]:
            problem = _check_game(g)
            if problem:
                return problem
    except (TypeError, KeyError, AttributeError) as exc:
        return f"malformed: {exc}"
    return None


def _check_game(g: dict[str, Any]) -> str | None:
    for key in _GAME_KEYS:
        if key not in g:
            return f"a game lacks {key!r}"
    for r in g["rounds"]:
        for ep in [*r["demonstrations"], *([r["rollout"]] if r.get("rollout") else [])]:
            for key in _EPISODE_KEYS:
                if key not in ep:
                    return f"an episode lacks {key!r}"
            for key in ("steps", "turns", "bumps", "collisions"):
                v = ep["metrics"][key]
                if not (isinstance(v, list) and len(v) == 2):
                    return f"metrics.{key} is not a pair"
    return None


def read_session(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """One session file: ``(record, None)``, or ``(None, why it cannot be used)``. Never writes."""
    try:
        if not path.is_file():
            return None, "not a regular file"
        rec = json.loads(read_bounded(path).decode("utf-8"))
    except SessionTooLarge as exc:
        return None, f"{exc.size} bytes, over the {MAX_SESSION_BYTES // 2**20} MiB limit"
    except UnicodeDecodeError:
        return None, "not UTF-8"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON ({exc.msg} at line {exc.lineno})"
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    problem = check_record(rec)
    return (None, problem) if problem else (rec, None)


def file_sha256(path: Path) -> str | None:
    """The SHA-256 of a file, read in chunks (None: not a readable regular file)."""
    try:
        if not path.is_file():
            return None
        with open(path, "rb") as f:
            return hashlib.file_digest(f, "sha256").hexdigest()
    except OSError:
        return None


def _size(path: Path) -> int | None:
    try:
        return path.stat().st_size
    except OSError:
        return None


@contextlib.contextmanager
def gc_paused():
    """Session records are trees (no reference cycles): reference counting frees each one. The
    cyclic collector would otherwise rescan every half-parsed record many times (json.loads of a
    1.6 MB pixel-world session: 2x slower with it)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def distinct_data_dirs(data_dirs: Sequence[Path]) -> list[Path]:
    """The data dirs in the order given, a dir given twice (by any spelling) kept once."""
    seen: set[str] = set()
    out = []
    for d in data_dirs:
        key = os.path.realpath(d)
        if key not in seen:
            seen.add(key)
            out.append(Path(d))
    return out


def _listing(data_dirs: Sequence[Path]) -> dict[str, list[tuple[Path, Path]]]:
    """session id (the file name) -> [(data dir, path)], in the order of the dirs, then of the names."""
    by_id: dict[str, list[tuple[Path, Path]]] = {}
    for d in data_dirs:
        for p in session_paths(d):
            by_id.setdefault(p.stem, []).append((d, p))
    return by_id


def _read_one(data_dir: Path, path: Path, duplicate_of: tuple[Path, ...] = ()) -> SessionSource:
    rec, problem = read_session(path)
    return SessionSource(path, data_dir, path.stem, rec, problem, duplicate_of)


def _read_copies(sid: str, copies: list[tuple[Path, Path]]) -> list[SessionSource]:
    """Several files for one session id: one source if they are byte-identical, else a conflict."""
    same_size = len({_size(p) for _, p in copies}) == 1
    hashes = [file_sha256(p) for _, p in copies] if same_size else [None]
    if None not in hashes and len(set(hashes)) == 1:
        (d, first), *rest = copies
        return [_read_one(d, first, tuple(p for _, p in rest))]
    paths = [p for _, p in copies]
    problem = (f"{CONFLICT}session {sid} is in {len(paths)} data dirs with different content "
               f"({', '.join(map(str, paths))}); every copy skipped")
    return [SessionSource(p, d, sid, None, problem) for d, p in copies]


def iter_session_sources(data_dirs: Sequence[Path], *, include_simulated: bool = True) -> Iterator[SessionSource]:
    """Every session file of the data dirs, one record in memory at a time (module docstring: how
    duplicates and conflicts are decided). Files come in the order of the dirs given, then of their
    names; a session found in several dirs comes where it is first found. ``include_simulated``
    False: simulated sessions are not yielded (files with a problem always are). A record whose
    ``session_id`` was already read from another file (a renamed copy) is skipped with a problem, so
    that no session counts twice."""
    dirs = distinct_data_dirs(data_dirs)
    seen: dict[str, Path] = {}  # session id in the record -> the file it was read from
    for sid, copies in _listing(dirs).items():
        sources = [_read_one(*copies[0])] if len(copies) == 1 else _read_copies(sid, copies)
        while sources:
            src = _once(sources.pop(0), seen)
            if src.record is None or include_simulated or not src.record["simulated"]:
                yield src
            del src


def _once(src: SessionSource, seen: dict[str, Path]) -> SessionSource:
    """``src``, or a problem if its record's session was already read from another file."""
    if src.record is None:
        return src
    inner = src.record["session_id"]
    if inner in seen:
        return replace(src, record=None,
                       problem=f"holds session {inner}, already read from {seen[inner]}; skipped")
    seen[inner] = src.path
    return src


# --- what was read, for the reports ---------------------------------------------------------------


@dataclass(frozen=True)
class SourcesSummary:
    """What the data dirs held: per dir its session files; the sessions found in several dirs
    (duplicates: counted once; conflicts: skipped); every file skipped, with the reason."""

    data_dirs: tuple[tuple[str, int], ...]
    files: int
    sessions_read: int
    duplicates: tuple[tuple[str, tuple[str, ...]], ...]
    conflicts: tuple[tuple[str, tuple[str, ...]], ...]
    skipped: tuple[tuple[str, str], ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "data_dirs": [{"path": p, "files": n} for p, n in self.data_dirs],
            "files": self.files,
            "sessions_read": self.sessions_read,
            "duplicates": [{"session_id": sid, "used": paths[0], "copies": list(paths[1:])}
                           for sid, paths in self.duplicates],
            "conflicts": [{"session_id": sid, "paths": list(paths)} for sid, paths in self.conflicts],
            "skipped": [{"path": p, "reason": why} for p, why in self.skipped],
        }


@dataclass
class SourceLog:
    """Tallies the :class:`SessionSource` s of one read (:meth:`add` each), for
    :meth:`summary`. Keeps counts, and only the duplicates, conflicts and skipped files by name."""

    data_dirs: Sequence[Path]
    _files: dict[Path, int] = field(default_factory=dict)
    _used: int = 0
    _duplicates: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)
    _conflicts: dict[str, list[str]] = field(default_factory=dict)
    _skipped: list[tuple[str, str]] = field(default_factory=list)

    def add(self, src: SessionSource) -> None:
        for p in (src.path, *src.duplicate_of):
            d = p.parent.parent
            self._files[d] = self._files.get(d, 0) + 1
        if src.duplicate_of:
            self._duplicates.append((src.session_id, tuple(map(str, (src.path, *src.duplicate_of)))))
        if src.problem is not None:
            self._skipped.append((str(src.path), src.problem))
            if src.conflict:
                self._conflicts.setdefault(src.session_id, []).append(str(src.path))
        else:
            self._used += 1

    def summary(self) -> SourcesSummary:
        dirs = distinct_data_dirs(self.data_dirs)
        return SourcesSummary(
            data_dirs=tuple((str(d), self._files.get(d, 0)) for d in dirs),
            files=sum(self._files.values()),
            sessions_read=self._used,
            duplicates=tuple(self._duplicates),
            conflicts=tuple((sid, tuple(paths)) for sid, paths in self._conflicts.items()),
            skipped=tuple(self._skipped),
        )


# --- the records in memory (callers that want them all) --------------------------------------------


@dataclass
class Loaded:
    """Session records in memory, the files that could not be used, and what the data dirs held."""

    sessions: list[dict[str, Any]] = field(default_factory=list)
    unreadable: list[tuple[str, str]] = field(default_factory=list)
    sources: SourcesSummary | None = None


def iter_sessions(data_dir: Path) -> Iterator[tuple[str, dict[str, Any] | None, str | None]]:
    """``(path, record, None)`` or ``(path, None, reason)`` per session file of one data dir, one
    file in memory at a time (:func:`iter_session_sources` for several)."""
    for src in iter_session_sources([Path(data_dir)]):
        yield str(src.path), src.record, src.problem


def load_sessions(data_dir: Path | Sequence[Path]) -> Loaded:
    """Every session record of a data dir (or several) in memory; the files that cannot be used are
    named with the reason, never touched."""
    dirs = [Path(data_dir)] if isinstance(data_dir, (str, os.PathLike)) else [Path(d) for d in data_dir]
    out = Loaded()
    log = SourceLog(dirs)
    for src in iter_session_sources(dirs):
        log.add(src)
        if src.record is None:
            out.unreadable.append(src.skipped)
        else:
            out.sessions.append(src.record)
    out.sources = log.summary()
    return out
