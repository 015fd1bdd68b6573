"""The paper's figures over replications: per figure the distribution of BIBR − joint and a verdict.

``bibr-tui report --paper --replications DIR`` reads the complete replications of an out dir of
``bibr-tui replicate`` one data dir at a time: each is reported whole (:func:`bibr_tui.report.build_from_dirs`,
:func:`bibr_tui.report.paper_rows`, the rows of ``report --paper``), and of its report only three numbers
per figure are kept (BIBR − joint, its direction, the test's p); the report is dropped before the next
replication is read. Definitions (docs/report.md, "Over replications"):

- the figure: BIBR − joint of the row's figures (a "% fewer" row of the abstract: its own figure,
  100 (joint − BIBR) / joint); rows of counts (participants, positions, trials) have none and are left out;
- its distribution over the replications that have it: the median and the 95 % interval, the 2.5th and
  97.5th percentiles (numpy's linear interpolation);
- direction agrees: the share of replications whose BIBR − joint has the paper's sign (0 never agrees);
- significant: the share whose test (the report's: Fisher, Welch, Mann–Whitney) gives p < 0.05, at the
  replications' own n (the paper's n when they were run with ``--participants 51`` and 7 pilot subjects);
- the verdict, for a figure whose direction the paper gives: *agrees* when the 95 % interval lies wholly
  on the paper's side of 0, *contradicts* when it lies wholly on the other side, *inconclusive* when it
  holds 0; for a figure the paper calls "no significant difference": *agrees* when at most 20 % of the
  replications are significant, *contradicts* when at least 80 % are (a study like the paper's would
  have found a difference with 80 % power), else *inconclusive*; "–" where the paper prints no figure
  to compare (its direction unknown), "paper inconsistent" where it prints two that disagree, "no data"
  where no replication has the figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: rows of the paper table that count things (no BIBR − joint to compare): their metric starts or ends so
COUNT_METRICS = ("participants.", "positions.", ".count")
#: the significance level of "significant"
ALPHA = 0.05
#: a "no significant difference" figure: agrees at most this share significant, contradicts at least 1 − it
NS_SHARE = 0.2


@dataclass
class FigureSamples:
    """One figure of the paper table over the replications: what the paper says, and per replication the
    numbers kept (BIBR − joint or None, the test's p or None)."""

    id: str
    where: str
    quantity: str
    map: str | None
    kind: str  # "difference" (BIBR − joint) or "percent fewer" (the row's own figure)
    unit: str | None
    paper_value: float | None
    paper_direction: tuple[str, ...]
    no_difference_claim: bool
    values: list[float | None] = field(default_factory=list)
    ps: list[float | None] = field(default_factory=list)


def _number(side: Any) -> float | None:
    v = (side or {}).get("value")
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def row_value(sides: Any) -> tuple[str, float | None]:
    """(kind, value) of a row's sides: BIBR − joint when it has both, else a "% fewer" row's own figure."""
    if "bibr" in sides and "joint" in sides:
        b, j = _number(sides["bibr"]), _number(sides["joint"])
        return "difference", (b - j if b is not None and j is not None else None)
    return "percent fewer", _number(sides.get("total"))


def _counts(metric: str) -> bool:
    return any(metric.startswith(x) or metric.endswith(x) for x in COUNT_METRICS)


def _new_samples(row: Any) -> FigureSamples:
    kind = row_value(row.ours)[0]  # ours has both sides where the figure is a difference, also when the paper's don't
    value = row_value(row.paper)[1] if kind == "difference" or "total" in row.paper else None
    return FigureSamples(
        id=row.id, where=row.where, quantity=row.quantity, map=row.map, kind=kind, unit=row.unit,
        paper_value=value, paper_direction=tuple(row.paper_direction or ()),
        no_difference_claim=bool(row.claim and row.claim.startswith("no significant difference")))


def add_replication(figures: dict[tuple[str, str | None], FigureSamples], rows: Iterable[Any]) -> None:
    """One replication's paper rows into the samples (a figure first met here gets empty samples for the
    replications before: its values are None there)."""
    before = max((len(f.values) for f in figures.values()), default=0)
    seen = set()
    for row in rows:
        if _counts(row.metric):
            continue
        key = (row.id, row.map)
        f = figures.get(key)
        if f is None:
            f = figures[key] = _new_samples(row)
            f.values += [None] * before
            f.ps += [None] * before
        if key in seen:
            continue
        seen.add(key)
        f.values.append(row_value(row.ours)[1])
        f.ps.append(row.p if isinstance(row.p, (int, float)) and math.isfinite(row.p) else None)
    for key, f in figures.items():
        if key not in seen:
            f.values.append(None)
            f.ps.append(None)


def collect(data_dirs: Sequence[Path], *, motion: str = "pixels",
            progress: Callable[[Path], None] | None = None) -> list[FigureSamples]:
    """The samples of every figure over the replications' data dirs, read one dir at a time."""
    from bibr_tui.report import build_from_dirs, paper_rows

    figures: dict[tuple[str, str | None], FigureSamples] = {}
    for d in data_dirs:
        rep = build_from_dirs([d], include_simulated=True, motion=motion)
        add_replication(figures, paper_rows(rep))
        del rep
        if progress:
            progress(d)
    return list(figures.values())


@dataclass(frozen=True)
class FigureVerdict:
    """One figure over the replications (module docstring: the definitions)."""

    id: str
    where: str
    quantity: str
    map: str | None
    kind: str
    unit: str | None
    paper_value: float | None
    paper_direction: tuple[str, ...]
    replications: int
    median: float | None
    low: float | None
    high: float | None
    direction_agrees: float | None
    significant: float | None
    verdict: str

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["paper_direction"] = list(self.paper_direction) or None
        return out


def paper_sign(kind: str, direction: str) -> int:
    """+1 when the paper's direction is a positive figure of this kind, −1 when negative (0: bibr=joint)."""
    if direction == "bibr=joint":
        return 0
    positive = "bibr>joint" if kind == "difference" else "bibr<joint"
    return 1 if direction == positive else -1


def verdict(values: Sequence[float], ps: Sequence[float], *, sign: int | None, no_difference: bool) -> str:
    """The verdict of a figure from its replications' values and ps (module docstring). ``sign``: the
    paper's side of 0 (+1, −1), None when the paper gives no direction; ``no_difference``: the paper says
    "no significant difference"."""
    import numpy as np

    if no_difference:
        if not ps:
            return "no data"
        share = sum(p < ALPHA for p in ps) / len(ps)
        return "agrees" if share <= NS_SHARE else "contradicts" if share >= 1 - NS_SHARE else "inconclusive"
    if not values:
        return "no data"
    if sign is None:
        return "–"
    if sign == 0:
        return "inconclusive"
    low, high = (float(x) for x in np.percentile(values, [2.5, 97.5]))
    if sign * low > 0 and sign * high > 0:
        return "agrees"
    if sign * low < 0 and sign * high < 0:
        return "contradicts"
    return "inconclusive"


def summarise(f: FigureSamples) -> FigureVerdict:
    """The distribution, the shares and the verdict of one figure."""
    import numpy as np

    values = [v for v in f.values if v is not None]
    ps = [p for p in f.ps if p is not None]
    dirs = f.paper_direction
    sign = paper_sign(f.kind, dirs[0]) if len(dirs) == 1 else None
    if len(dirs) > 1 and not f.no_difference_claim:
        word = "paper inconsistent" if values else "no data"
    else:
        word = verdict(values, ps, sign=sign, no_difference=f.no_difference_claim)
    med = low = high = None
    if values:
        low, med, high = (float(x) for x in np.percentile(values, [2.5, 50, 97.5]))
    agrees = (sum(sign * v > 0 for v in values) / len(values)) if values and sign else None
    return FigureVerdict(
        id=f.id, where=f.where, quantity=f.quantity, map=f.map, kind=f.kind, unit=f.unit,
        paper_value=f.paper_value, paper_direction=dirs, replications=len(values), median=med, low=low,
        high=high, direction_agrees=agrees, significant=(sum(p < ALPHA for p in ps) / len(ps)) if ps else None,
        verdict=word)


def verdicts(data_dirs: Sequence[Path], *, motion: str = "pixels",
             progress: Callable[[Path], None] | None = None) -> list[FigureVerdict]:
    return [summarise(f) for f in collect(data_dirs, motion=motion, progress=progress)]


# --- output -----------------------------------------------------------------------------------------------

#: the CSV's columns (one row per figure)
CSV_COLUMNS = ("id", "where", "quantity", "map", "kind", "unit", "paper_value", "paper_direction", "replications",
               "median", "low", "high", "direction_agrees", "significant", "verdict")


def _fmt(x: float | None, digits: int = 2) -> str:
    return "" if x is None else f"{x:.{digits}f}"


def to_csv(rows: Sequence[FigureVerdict]) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for v in rows:
        w.writerow([v.id, v.where, v.quantity, v.map or "", v.kind, v.unit or "", _fmt(v.paper_value),
                    " ".join(v.paper_direction), v.replications, _fmt(v.median), _fmt(v.low), _fmt(v.high),
                    _fmt(v.direction_agrees, 3), _fmt(v.significant, 3), v.verdict])
    return buf.getvalue()


def to_json(rows: Sequence[FigureVerdict], header: dict[str, Any]) -> str:
    import json

    return json.dumps({**header, "figures": [v.to_json() for v in rows]}, indent=2)


def _share(x: float | None) -> str:
    return "" if x is None else f"{100 * x:.0f} %"


#: the wide table's columns; all but ``where`` and ``quantity`` are kept whole (never wrapped)
TABLE_COLUMNS = ("where", "quantity", "map", "paper", "median", "95 % interval", "direction agrees", "p < 0.05",
                 "verdict")
#: the wide table only when ``where`` and ``quantity`` keep at least this many columns of text each
TEXT_MIN = 28


def _cells(v: FigureVerdict) -> tuple[str, ...]:
    """A figure's cells of the wide table (one per column of :data:`TABLE_COLUMNS`)."""
    interval = "" if v.low is None else f"{v.low:.2f} … {v.high:.2f}"
    label = v.quantity + (" (% fewer)" if v.kind == "percent fewer" else "")
    return (v.where, label, v.map or "", _fmt(v.paper_value), _fmt(v.median), interval, _share(v.direction_agrees),
            _share(v.significant), v.verdict)


def table_fits(rows: Sequence[FigureVerdict], width: int) -> bool:
    """Whether the wide table reads at ``width`` columns: its numbers, map names and verdicts whole on one line
    (each column as wide as its widest cell or heading), and ``where`` and ``quantity`` each with at least
    :data:`TEXT_MIN` columns of text, or its widest cell when that is narrower (rich shares what is left
    between the two, wrapping them at spaces). Each column takes 3 more (its padding and a border), the table
    1 (its last border)."""
    from rich.cells import cell_len

    from bibr_tui.safe_io import terminal_safe

    cells = [_cells(v) for v in rows]
    natural = [max([cell_len(col)] + [cell_len(terminal_safe(c[k])) for c in cells]) + 3
               for k, col in enumerate(TABLE_COLUMNS)]
    return width >= sum(natural[2:]) + sum(min(n, TEXT_MIN + 3) for n in natural[:2]) + 1


def _print_table(rows: Sequence[FigureVerdict], console: Any) -> None:
    """A figure a row, nine columns (where :func:`table_fits`: 160 columns for the paper table, as piped)."""
    from rich.table import Table
    from rich.text import Text

    from bibr_tui.safe_io import terminal_safe

    t = Table(show_lines=False)
    for k, col in enumerate(TABLE_COLUMNS):
        t.add_column(col, overflow="fold", no_wrap=k >= 2)
    for v in rows:
        t.add_row(*(Text(terminal_safe(c)) for c in _cells(v)))
    console.print(t)


def _dash(x: str) -> str:
    return x or "–"


def _lines(fields: Sequence[str], width: int) -> list[str]:
    """``fields`` three spaces apart, as many to a line as fit in ``width`` (a field is never split; one wider
    than the line is a line of its own, which the console wraps)."""
    lines: list[str] = []
    for f in fields:
        if lines and len(lines[-1]) + 3 + len(f) <= width:
            lines[-1] += "   " + f
        else:
            lines.append(f)
    return lines


def _print_blocks(rows: Sequence[FigureVerdict], console: Any) -> None:
    """A block per figure, for a terminal too narrow for the table: the figure (where it is in the paper, the
    quantity, the map), then its numbers, indented by 2, the interval and the shares each on a line of their
    own when a line has no room for them."""
    from rich.text import Text

    from bibr_tui.safe_io import terminal_safe

    for v in rows:
        where, label, map_name, paper, median, interval, agrees, significant, word = _cells(v)
        console.print(Text(terminal_safe(f"{where}: {label}" + (f" — {map_name}" if map_name else "")),
                           style="bold"))
        for fields in ((f"paper {_dash(paper)}", f"median {_dash(median)}", f"95 % interval {_dash(interval)}"),
                       (f"direction agrees {_dash(agrees)}", f"p < 0.05 {_dash(significant)}", f"verdict: {word}")):
            for line in _lines(fields, console.width - 2):
                console.print(Text("  " + line))


def print_text(rows: Sequence[FigureVerdict], header: dict[str, Any], console: Any = None) -> None:
    """The verdicts after a line of what was read: a table, a figure a row, where it fits (:func:`table_fits`;
    piped, 160 columns, as the report's tables, bibr_tui/report/render.py), else a block per figure."""
    import os
    import sys

    from rich.console import Console
    from rich.text import Text

    from bibr_tui.safe_io import terminal_safe

    # piped or redirected: 160 columns, as the report's tables (bibr_tui/report/render.py)
    wide = not sys.stdout.isatty() and not os.environ.get("COLUMNS")
    console = console or Console(highlight=False, width=160 if wide else None)
    console.print(Text(f"{header['replications']} replications in {terminal_safe(str(header['out']))}: "
                       f"{header['participants']} participants and {header['pilot']} pilot subjects each, model "
                       f"{header['model']}, seed {header['seed']} (BIBR − joint per replication; docs/report.md)"))
    if header.get("note"):
        console.print(Text(header["note"]))
    if table_fits(rows, console.width):
        _print_table(rows, console)
    else:
        _print_blocks(rows, console)
