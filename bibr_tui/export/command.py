"""``bibr-tui export``: the session files of one or more data dirs as tidy tables or datasets.

The data dirs are read through :func:`bibr_tui.records.read.iter_session_sources` (one record in
memory at a time; duplicates across dirs used once, conflicts skipped and named), and each session
is written out before the next is read. Nothing is ever written into a data dir: the export folder
may not be one, nor lie inside one.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from bibr_tui.errors import BibrError, ExportRefused, UserError
from bibr_tui.safe_io import terminal_safe

PROG = "bibr-tui"
FORMATS = ("csv", "parquet", "minari", "npz")
TABLE_FORMATS = ("csv", "parquet")
MANIFEST = "manifest.json"
DEFAULT_MINARI_NAME = "bibr/study"
DEFAULT_NPZ_NAME = "demonstrations"
#: ``--name`` of ``--format npz``: a file name in the export folder, never a path out of it
NPZ_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
#: the exit code of an export that exported no session at all (every file skipped or left out, or none)
NOTHING_EXPORTED = 1
#: rows-building errors of a record that passed the loader's checks but holds something unexpected
_MALFORMED = (KeyError, TypeError, IndexError, ValueError, AttributeError)


def add_export_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``export`` on the sub-parsers of the ``bibr-tui`` command."""
    p = sub.add_parser(
        "export", help="the session files as tidy tables (CSV, Parquet) or imitation-learning datasets",
        description="Write the sessions of one or more data dirs as tidy tables for pandas and R: sessions, "
                    "games, rounds, episodes, episode_blocks (one row per block per episode: the table for "
                    "Table I and Fig. 4/5), ticks (one row per block per tick), keys (the raw key log), "
                    "survey, datadictionary.csv and datapackage.json (docs/export.md); or, with --format minari "
                    "/ npz, as demonstration datasets. Data dirs are only read; a session file that cannot be "
                    "used is named with the reason and skipped; when no session is exported the command exits 1.")
    p.add_argument("dir", metavar="DIR",
                   help="the folder to write (created; refused if it exists and is not empty, unless --force); "
                        "--format minari: the Minari datasets root")
    p.add_argument("--data-dir", metavar="D", action="append", dest="data_dirs",
                   help="a data dir to read; give it several times for several machines' copies (default: "
                        "$BIBR_TUI_DATA_DIR or the user data folder)")
    p.add_argument("--include-simulated", action="store_true",
                   help="also export simulated sessions (bibr-tui simulate); left out by default")
    p.add_argument("--include-paths", action="store_true",
                   help="csv / parquet: keep the data dirs' and protocol files' full paths in sessions.csv and "
                        "manifest.json (default: their names only; a path holds the user's name)")
    p.add_argument("--format", choices=FORMATS, default="csv",
                   help="csv (default) or parquet (needs the parquet extra): the tidy tables; minari: a Minari "
                        "dataset (needs the datasets extra); npz: the trajectories in the layout of imitation's "
                        "(numpy only)")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even if it is not empty: csv / parquet replace the export's own files "
                        "and leave other files alone; an existing Minari dataset or .npz file is never replaced")
    p.add_argument("--name", metavar="NAME",
                   help=f"--format minari: the datasets' name, [namespace/]name (default {DEFAULT_MINARI_NAME}: "
                        f"datasets {DEFAULT_MINARI_NAME}-demos-v0 and -rollouts-v0); --format npz: the file's name "
                        f"without .npz (default {DEFAULT_NPZ_NAME}: {DEFAULT_NPZ_NAME}.npz and "
                        f"{DEFAULT_NPZ_NAME}-rollouts.npz)")
    p.add_argument("--motion", choices=("pixels", "cells"), default=None,
                   help="--format minari / npz: export the episodes of this motion model only (needed when the "
                        "sessions mix both: their positions are in different units); the tables always hold both")
    p.add_argument("--blocks", type=int, choices=(2, 3, 4), default=None,
                   help="--format minari / npz: export the episodes of games of this many blocks only (needed when "
                        "the sessions mix maps of 2, 3 and 4 blocks: their spaces differ in shape); the tables "
                        "always hold every game")
    p.add_argument("--no-rollouts", action="store_true",
                   help="--format minari / npz: the demonstrations only, without the learned policies' rollouts")
    p.add_argument("--author", metavar="NAME", help="--format minari: the datasets' author")
    p.add_argument("--author-email", metavar="EMAIL", help="--format minari: the author's e-mail address")
    p.add_argument("--code-permalink", metavar="URL",
                   help="--format minari: a link to the code that made the data (e.g. the study's repository)")
    return p


def run(args: argparse.Namespace, *, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """The ``export`` command; returns its exit code. A :class:`BibrError` ends it with one line."""
    from bibr_tui.records.store import resolve_data_dir

    out = out or sys.stdout
    warn = _warner(err)
    data_dirs = [resolve_data_dir(d) for d in (args.data_dirs or [None])]
    try:
        _check_flags(args)
        _check_data_dirs(data_dirs)
        if args.format in TABLE_FORMATS:
            result = export_tables(data_dirs, Path(args.dir), fmt=args.format, include_simulated=args.include_simulated,
                                   force=args.force, progress=_progress_factory(err or sys.stderr), warn=warn,
                                   include_paths=args.include_paths)
        else:
            minari = {"author": args.author, "author_email": args.author_email, "code_permalink": args.code_permalink}
            result = export_dataset(data_dirs, Path(args.dir), fmt=args.format, name=args.name, motion=args.motion,
                                    blocks=getattr(args, "blocks", None),
                                    include_simulated=args.include_simulated, include_rollouts=not args.no_rollouts,
                                    force=args.force, progress=_progress_factory(err or sys.stderr), warn=warn,
                                    minari=minari if args.format == "minari" else None)
    except BibrError as exc:
        print(f"{PROG}: error: {terminal_safe(exc)}", file=err or sys.stderr)
        return exc.exit_code
    for line in result.lines():
        print(terminal_safe(line), file=out)
    if not result.reading.sessions:
        print(f"{PROG}: error: nothing was exported: {result.reading.why_none()}", file=err or sys.stderr)
        return NOTHING_EXPORTED
    return 0


def _check_data_dirs(data_dirs: Sequence[Path]) -> None:
    """At least one of the data dirs named is a folder (UserError, exit 2, before anything is written);
    each missing one is the reason it is not read (a warning, for the others are read)."""
    if not any(d.is_dir() for d in data_dirs):
        raise UserError("no data dir to read (" + ", ".join(str(d) for d in data_dirs) + " not found)"
                        if len(data_dirs) > 1 else f"no data dir {data_dirs[0]}")


def _check_flags(args: argparse.Namespace) -> None:
    """The flags that belong to other formats are refused (exit 2), never silently ignored."""
    if args.format in TABLE_FORMATS and (args.motion or args.no_rollouts or args.name):
        raise BibrError(f"--name, --motion and --no-rollouts apply to --format minari and npz; the "
                        f"{args.format} tables hold every episode of both motion models (filter on their "
                        "motion column)")
    if args.format in TABLE_FORMATS and getattr(args, "blocks", None) is not None:
        raise BibrError(f"--blocks applies to --format minari and npz; the {args.format} tables hold every game "
                        "(filter on games.n_blocks)")
    given = [f for f, v in (("--author", args.author), ("--author-email", args.author_email),
                            ("--code-permalink", args.code_permalink)) if v is not None]
    if given and args.format != "minari":
        raise BibrError(f"{', '.join(given)} apply to --format minari only (a Minari dataset's metadata)")
    if args.include_paths and args.format not in TABLE_FORMATS:
        raise BibrError("--include-paths applies to --format csv and parquet (the datasets hold no paths)")


def _warner(err: TextIO | None) -> Callable[[str], None]:
    """Messages on ``err``, or on ``sys.stderr`` as it is when they come (the progress bar redirects it
    so that they print above the bar)."""
    def warn(message: str) -> None:  # paths and ids from the data dirs never drive the terminal
        print(f"{PROG}: {terminal_safe(message)}", file=err or sys.stderr)
    return warn


# --- the export folder ----------------------------------------------------------------------------------


def check_target(target: Path, data_dirs: Sequence[Path], *, force: bool) -> None:
    """Refuse a target that is (inside) a data dir, is not a folder, or is a non-empty folder without
    ``force``. Creates it when missing."""
    real = Path(os.path.realpath(target))
    for d in data_dirs:
        rd = Path(os.path.realpath(d))
        if real.is_relative_to(rd):
            raise ExportRefused(f"{target} is inside the data dir {d}; nothing is written into a data dir, "
                                "choose another folder")
    if (real / "sessions").is_dir():
        raise ExportRefused(f"{target} holds a sessions/ folder: it is a data dir; nothing is written into a "
                            "data dir, choose another folder")
    if target.exists() and not target.is_dir():
        raise ExportRefused(f"{target} exists and is not a folder")
    if target.is_dir():
        try:
            entries = [e for e in target.iterdir()]
        except OSError as exc:
            raise ExportRefused(f"cannot read {target}: {exc.strerror or exc}") from None
        if entries and not force:
            raise ExportRefused(f"{target} exists and is not empty ({len(entries)} entries); choose a new folder "
                                "or add --force to replace the export's files in it")
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportRefused(f"cannot create {target}: {exc.strerror or exc}") from None


# --- reading ----------------------------------------------------------------------------------------------


@dataclass
class Reading:
    """What was read of the data dirs: the counts, and every file skipped with the reason."""

    data_dirs: list[Path]
    files: int = 0
    sessions: int = 0
    duplicates: list[tuple[str, list[str]]] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    #: simulated session files left out (no --include-simulated)
    simulated: int = 0

    def describe(self) -> str:
        """"exported 3 sessions (6 files in 2 data dirs; 2 skipped, 1 duplicate)", and "12 simulated left
        out without --include-simulated" when there were any."""
        sim = f"{self.simulated} simulated left out without --include-simulated, " if self.simulated else ""
        return (f"exported {_n(self.sessions, 'session')} ({_n(self.files, 'file')} in "
                f"{_n(len(self.data_dirs), 'data dir')}; {sim}{len(self.skipped)} skipped, "
                f"{_n(len(self.duplicates), 'duplicate')})")

    def why_none(self) -> str:
        """Why no session was exported, for the error line."""
        if not self.files:
            return f"no session files in {', '.join(map(str, self.data_dirs))}"
        parts = []
        if self.simulated:
            parts.append(f"{_n(self.simulated, 'simulated session file')} left out (add --include-simulated)")
        if self.skipped:
            parts.append(f"{len(self.skipped)} skipped (named above)")
        return "; ".join(parts) or f"{_n(self.files, 'file')} read, none usable"

    def to_json(self, include_paths: bool = True) -> dict[str, Any]:
        show = (lambda p: str(p)) if include_paths else (lambda p: shown_path(p, self.data_dirs))
        return {"data_dirs": [show(d) for d in self.data_dirs], "files": self.files, "sessions": self.sessions,
                "simulated_left_out": self.simulated,
                "duplicates": [{"session_id": s, "copies": [show(x) for x in c]} for s, c in self.duplicates],
                "skipped": [{"path": show(p), "reason": why if include_paths else self._no_dirs(why)}
                            for p, why in self.skipped]}

    def _no_dirs(self, text: str) -> str:
        """``text`` with the folders above each data dir taken out of the paths in it (a reason names files)."""
        for d in sorted(self.data_dirs, key=lambda d: -len(str(d))):
            text = text.replace(str(d.parent).rstrip(os.sep) + os.sep + d.name, d.name)
        return text


def shown_path(path: str | Path, data_dirs: Sequence[Path]) -> str:
    """A path without the folders above its data dir: ``lab-a/sessions/p-1.json`` for
    ``/home/alice/lab-a/sessions/p-1.json``; a data dir is its folder's name."""
    p = Path(path)
    for d in data_dirs:
        if p == d:
            return d.name or str(d)
        if p.is_relative_to(d):
            return str(Path(d.name) / p.relative_to(d))
    return p.name or str(p)


def _distinct(data_dirs: Sequence[Path]) -> list[Path]:
    from bibr_tui.records.read import distinct_data_dirs

    return distinct_data_dirs([Path(d) for d in data_dirs])


def _n(count: int, word: str) -> str:
    return f"{count} {word}{'s' if count != 1 else ''}"


def _records(data_dirs: Sequence[Path], reading: Reading, *, include_simulated: bool,
             warn: Callable[[str], None], advance: Callable[[int], None] = lambda n: None,
             ) -> Iterator[tuple[Any, dict[str, Any]]]:
    """``(source, record)`` of every usable session, naming each skipped file and each duplicate on
    ``warn`` as it comes."""
    from bibr_tui.records.read import gc_paused, iter_session_sources, sessions_folder

    for d in data_dirs:
        if not sessions_folder(d).is_dir():
            warn(f"no sessions/ folder in {d}: nothing read from it (is it a data dir?)")
    with gc_paused():
        for src in iter_session_sources(list(data_dirs), include_simulated=True):
            n_files = 1 + len(src.duplicate_of)
            reading.files += n_files
            advance(n_files)
            if src.record is not None and src.record["simulated"] and not include_simulated:
                reading.simulated += n_files
                continue
            if src.duplicate_of:
                copies = [str(src.path), *map(str, src.duplicate_of)]
                reading.duplicates.append((src.session_id, copies))
                warn(f"duplicate: session {src.session_id} is identical in {len(copies)} data dirs "
                     f"({', '.join(copies)}); exported once, from {src.path}")
            if src.record is None:
                reading.skipped.append(src.skipped)
                warn(f"skipped {src.path}: {src.problem}")
                continue
            yield src, src.record
            del src


def count_files(data_dirs: Sequence[Path]) -> int:
    from bibr_tui.records.read import session_paths

    return sum(len(session_paths(d)) for d in _distinct(data_dirs))


# --- tables ----------------------------------------------------------------------------------------------


@dataclass
class Exported:
    target: Path
    fmt: str
    reading: Reading
    counts: dict[str, int]
    files: list[Path]

    def lines(self) -> list[str]:
        if not self.files:
            return [f"{self.reading.describe()}: nothing written to {self.target}"]
        head = f"{self.reading.describe()} to {self.target} as {self.fmt}:"
        width = max(map(len, self.counts))
        return [head, *(f"  {name:<{width}}  {n:>10,} rows" for name, n in self.counts.items())]


def export_tables(data_dirs: Sequence[Path], target: Path, *, fmt: str = "csv", include_simulated: bool = False,
                  force: bool = False, progress: Callable[[int], Any] | None = None,
                  warn: Callable[[str], None] = lambda m: None, include_paths: bool = False) -> Exported:
    """Write the tidy tables of every usable session of ``data_dirs`` into ``target`` (module
    docstrings of :mod:`.tables` and :mod:`.writers`), with ``datapackage.json``. ``progress(total)``
    gives a context manager whose value is called with the number of files read so far, as they are
    read. Without ``include_paths`` the data dirs and files are named without the folders above them
    (:func:`shown_path`)."""
    from contextlib import nullcontext

    from bibr_tui import __version__
    from bibr_tui.export.datapackage import DATAPACKAGE, datapackage
    from bibr_tui.export.dictionary import TABLE_BY_NAME
    from bibr_tui.export.tables import session_rows
    from bibr_tui.export.writers import SINKS, import_pyarrow, prepare
    from bibr_tui.records.store import utc_now

    if fmt == "parquet":
        import_pyarrow()  # the missing extra is said before anything is written
    data_dirs = _distinct(data_dirs)
    check_target(target, data_dirs, force=force)
    reading = Reading(data_dirs)
    try:
        sink = SINKS[fmt](target)  # a sink that cannot open its files removes those it made
    except OSError as exc:
        raise _write_failed(target, exc) from None
    try:
        with (progress(count_files(data_dirs)) if progress else nullcontext(lambda n: None)) as advance:
            for src, rec in _records(data_dirs, reading, include_simulated=include_simulated, warn=warn,
                                     advance=advance):
                try:
                    where = str(src.data_dir) if include_paths else shown_path(src.data_dir, data_dirs)
                    rows = session_rows(rec, data_dir=where, copies=1 + len(src.duplicate_of),
                                        include_paths=include_paths)
                    prepared = {name: prepare(TABLE_BY_NAME[name], rs) for name, rs in rows.items()}
                except _MALFORMED as exc:
                    reading.skipped.append((str(src.path), f"malformed: {type(exc).__name__}: {exc}"))
                    warn(f"skipped {src.path}: {reading.skipped[-1][1]}")
                    continue
                sink.add(prepared)
                reading.sessions += 1
                del src, rec, rows, prepared  # one record in memory at a time
        if not reading.sessions:  # nothing to export: no empty tables (the command exits NOTHING_EXPORTED)
            sink.abort()
            return Exported(target, fmt, reading, dict(sink.counts), [])
        sink.finish()
        _write_json(sink, DATAPACKAGE, datapackage(fmt, sink.counts))
        manifest = {"app_version": __version__, "exported_at": utc_now(), "format": fmt,
                    "include_simulated": include_simulated, "include_paths": include_paths,
                    **reading.to_json(include_paths), "rows": dict(sink.counts), "files": sink.names()}
        _write_json(sink, MANIFEST, manifest)  # the last partial file: the tables get their names only after it
        files = sink.commit()
    except BaseException as exc:
        sink.abort()
        if isinstance(exc, OSError):  # a full disk, a folder gone: the export is incomplete, nothing is left of it
            raise _write_failed(target, exc) from None
        raise
    return Exported(target, fmt, reading, dict(sink.counts), files)


def _write_json(sink: Any, name: str, value: dict[str, Any]) -> None:
    """``manifest.json`` or ``datapackage.json`` as one more partial file of ``sink`` (named by its
    commit). Lone surrogates (a file name that is not UTF-8) are written as JSON's ``\\udcXX`` escapes."""
    part = sink.partial(name)
    text = json.dumps(value, indent=1, ensure_ascii=False) + "\n"
    with open(part, "wb") as f:  # files get the umask's permissions, like any file the person writes
        f.write(text.encode("utf-8", "backslashreplace"))
        f.flush()
        os.fsync(f.fileno())


def _write_failed(target: Path, exc: OSError) -> BibrError:
    """The one line of an export that could not be written (exit 1): nothing of it is left."""
    return BibrError(f"cannot write in {target}: {os_words(exc)}; the export was not completed and its "
                     "partial files were removed", exit_code=1)


def os_words(exc: OSError) -> str:
    """What went wrong, as the OS says it: ``No space left on device``. pyarrow's errors carry no
    errno of their own, only ``… Detail: [errno 28] No space left on device`` in their text."""
    m = re.search(r"\[errno (\d+)\]", f"{exc.strerror} {exc}")
    if m and int(m.group(1)) in errno.errorcode:
        return os.strerror(int(m.group(1)))
    if exc.strerror:
        return exc.strerror
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


# --- datasets ----------------------------------------------------------------------------------------------


@dataclass
class DatasetExported:
    fmt: str
    reading: Reading
    summary: dict[str, Any]

    def lines(self) -> list[str]:
        r = self.reading
        s = self.summary
        parts = s.get("datasets") or s.get("files") or {}
        blocks = f", {s['blocks']} blocks" if s.get("blocks") not in (None, 2) else ""
        out = [f"{r.describe()} as {self.fmt}, motion model {s.get('motion') or '-'}{blocks}:"]
        for part, d in parts.items():
            if not d.get("episodes"):
                out.append(f"  {part:<8}  no episodes, not written")
                continue
            name = f"{d['id']} in {d['path']}" if d.get("id") else d["path"]
            out.append(f"  {part:<8}  {d['episodes']:>6,} episodes  {d['steps']:>10,} steps  {name}")
        return out


def export_dataset(data_dirs: Sequence[Path], target: Path, *, fmt: str, name: str | None = None,
                   motion: str | None = None, blocks: int | None = None, include_simulated: bool = False,
                   include_rollouts: bool = True,
                   force: bool = False, progress: Callable[[int], Any] | None = None,
                   warn: Callable[[str], None] = lambda m: None,
                   minari: dict[str, str | None] | None = None) -> DatasetExported:
    """``--format minari`` / ``npz``: the sessions handed, one at a time, to the exporters of
    :mod:`bibr_tui.export.datasets` (docs/datasets.md). Minari's datasets root is ``target``; the
    ``.npz`` files are ``target/<name>.npz`` and ``target/<name>-rollouts.npz``. Neither ever writes
    over an existing dataset or file. ``minari``: the Minari datasets' ``author``, ``author_email`` and
    ``code_permalink``."""
    from contextlib import nullcontext

    from bibr_tui.export import datasets
    from bibr_tui.records.episodes import recorded_problem
    from bibr_tui.records.views import SessionRecord

    data_dirs = _distinct(data_dirs)
    if fmt == "minari":
        datasets.dataset_ids(name or DEFAULT_MINARI_NAME)  # a bad name is said before anything is read
    elif name is not None and not NPZ_NAME_RE.fullmatch(name):
        raise BibrError(f"bad file name {name!r} for --format npz: 1-100 of letters, digits, '_', '.', '-', starting "
                        "with a letter or digit (no folder: the files go into DIR)")
    check_target(target, data_dirs, force=force)
    reading = Reading(data_dirs)
    with (progress(count_files(data_dirs)) if progress else nullcontext(lambda n: None)) as advance:
        def sessions() -> Iterator[dict[str, Any]]:
            for src, rec in _records(data_dirs, reading, include_simulated=include_simulated, warn=warn,
                                     advance=advance):
                problem = recorded_problem(SessionRecord.of(rec))  # a session that cannot be stepped through is named
                if problem is not None:
                    reading.skipped.append((str(src.path), problem))
                    warn(f"skipped {src.path}: {problem}")
                    continue
                reading.sessions += 1
                yield rec

        try:
            if fmt == "npz":
                summary = datasets.export_npz(sessions(), target / f"{name or DEFAULT_NPZ_NAME}.npz",
                                              include_rollouts=include_rollouts, motion=motion, blocks=blocks)
            else:
                summary = datasets.export_minari(sessions(), name or DEFAULT_MINARI_NAME, root=target,
                                                 include_rollouts=include_rollouts, motion=motion, blocks=blocks,
                                                 **(minari or {}))
        except OSError as exc:  # a full disk: the datasets wrote all or nothing (datasets._write_new, _all_or_nothing)
            raise _write_failed(target, exc) from None
    by_reason: dict[str, list[str]] = {}
    for sk in summary.get("skipped") or []:
        by_reason.setdefault(sk["reason"], []).append(sk["session"])
    for reason, sids in by_reason.items():
        named = list(dict.fromkeys(sids))
        warn(f"{len(sids)} episode{'s' if len(sids) != 1 else ''} left out ({reason}) of {len(named)} "
             f"session{'s' if len(named) != 1 else ''}: {', '.join(named[:3])}{', …' if len(named) > 3 else ''}")
    return DatasetExported(fmt, reading, summary)


# --- progress ------------------------------------------------------------------------------------------------


def _progress_factory(err: TextIO):
    """A rich progress bar on ``err``, only when it is a terminal (never in logs or pipes)."""
    if not (hasattr(err, "isatty") and err.isatty()):
        return None
    from contextlib import contextmanager

    @contextmanager
    def bar(total: int):
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        with Progress(TextColumn("exporting"), BarColumn(), MofNCompleteColumn(), TextColumn("session files"),
                      TimeElapsedColumn(), console=Console(file=err), transient=True) as p:
            task = p.add_task("export", total=total)
            yield lambda n: p.advance(task, n)
            p.update(task, completed=total)

    return bar
