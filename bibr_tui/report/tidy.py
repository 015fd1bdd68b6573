"""The tidy episode CSV of ``report --format csv``: the export's ``episodes`` table
(:mod:`bibr_tui.export.tables`, columns and types in :mod:`bibr_tui.export.dictionary`, written as
:mod:`bibr_tui.export.writers` writes CSV), one row per episode of the finished sessions (simulated
ones only when asked; every motion model, with its ``motion`` column; practice games kept). The same
rows, byte for byte, as those sessions' rows of ``bibr-tui export``'s ``episodes.csv``; the session's
participant, condition and protocol and the game's map and method are in its ``sessions`` and
``games`` tables, joined on ``session_id`` and ``game``.

Written as each session file is read (memory: one record).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from bibr_tui.export.dictionary import TABLE_BY_NAME
from bibr_tui.export.tables import episode_rows
from bibr_tui.export.writers import csv_fields, prepare
from bibr_tui.records.read import SourceLog, SourcesSummary, gc_paused, iter_prepared
from bibr_tui.report.compute import MALFORMED

EPISODES = TABLE_BY_NAME["episodes"]


@dataclass(frozen=True)
class EpisodeCsv:
    """What :func:`write_episode_csv` wrote: rows, the files it could not use (with the reason) and
    what the data dirs held."""

    rows: int
    unreadable: tuple[tuple[str, str], ...]
    sources: SourcesSummary


def episode_csv_rows(rec: dict) -> list | str | None:
    """The CSV fields of a checked record's episodes; None for an unfinished session, or why it is
    unreadable (``malformed: …``)."""
    if not rec["finished_at"]:
        return None
    try:
        rows = prepare(EPISODES, episode_rows(rec))
    except MALFORMED as exc:
        return f"malformed: {exc!r}"
    return list(map(csv_fields, rows))


def write_episode_csv(data_dirs: Path | Sequence[Path], out: TextIO, *,
                      include_simulated: bool = False, jobs: int = 1) -> EpisodeCsv:
    """The export's episodes table of the finished sessions of ``data_dirs`` (simulated ones only with
    ``include_simulated``), as CSV, written as each session file is read (``jobs`` > 1: read in that
    many worker processes, :func:`~bibr_tui.records.read.iter_prepared`, the same rows)."""
    dirs = [Path(data_dirs)] if isinstance(data_dirs, (str, Path)) else [Path(d) for d in data_dirs]
    unreadable: list[tuple[str, str]] = []
    log = SourceLog(dirs)
    n = 0
    w = csv.writer(out, lineterminator="\n")
    w.writerow(EPISODES.names)
    with gc_paused():
        for src in iter_prepared(dirs, episode_csv_rows, include_simulated=include_simulated, jobs=jobs):
            log.add(src)
            rows = src.value
            if src.problem is not None:
                unreadable.append(src.skipped)
            elif isinstance(rows, str):
                unreadable.append((str(src.path), rows))
            elif rows is not None:
                w.writerows(rows)
                n += len(rows)
            del src, rows
    return EpisodeCsv(n, tuple(unreadable), log.summary())
