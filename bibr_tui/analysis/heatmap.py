"""A sweep's results: the summary table (one row per parameter values x map x replication: each
method's first-full-round success, BIBR - joint and Fisher's p, from the report's figures of each cell's
data dir) and the heat map of BIBR - joint over the two swept parameters, per map, pooled over the
replications, in the terminal and as an SVG image.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from bibr_tui.analysis.sweep import Cell, Grid, OutDir, number_text, write_atomic
from bibr_tui.report.stats import fisher

#: the summary's columns after the swept parameters' own
COLUMNS = ("map", "replication", "bibr_participants", "bibr_successes", "bibr_percent", "joint_participants",
           "joint_successes", "joint_percent", "bibr_minus_joint_pp", "fisher_p")


@dataclass(frozen=True)
class Success:
    """First-full-round success of one cell (§V-C-1: BIBR's round 2, joint's round 1)."""

    participants: int
    successes: int

    @property
    def percent(self) -> float | None:
        return 100 * self.successes / self.participants if self.participants else None


def cell_success(od: OutDir, cell: Cell) -> Success:
    """The report's Fig. 3 figure for the cell's map and method, over the cell's data dir (the summary
    adds up the same figure from the tasks' markers: :meth:`~.sweep.OutDir.success`)."""
    from bibr_tui.report.build import build_from_dirs

    motion = od.grid.motion or od.grid.map_protocol(cell.map).settings.motion
    rep = build_from_dirs([od.cell_dir(cell)], include_simulated=True, motion=motion)
    fm = rep.factorial.get(cell.map)
    m = fm.methods.get(cell.method) if fm else None
    return Success(m.subjects, m.first_full_round_successes) if m else Success(0, 0)


def _diff(b: Success, j: Success) -> float | None:
    return None if b.percent is None or j.percent is None else b.percent - j.percent


def summary_rows(od: OutDir) -> list[dict]:
    """One row per parameter values x map x replication, in the grid's order (from the tasks' markers)."""
    grid, rows = od.grid, []
    seen: dict[tuple, dict[str, Success]] = {}
    for cell in grid.cells():
        seen.setdefault((cell.values, cell.map, cell.replication), {})[cell.method] = Success(*od.success(cell))
    for (values, map_name, r), by in seen.items():
        b, j = by["bibr"], by["joint"]
        row: dict = {n: v for n, v in values}
        row.update(map=map_name, replication=r, bibr_participants=b.participants, bibr_successes=b.successes,
                   bibr_percent=b.percent, joint_participants=j.participants, joint_successes=j.successes,
                   joint_percent=j.percent, bibr_minus_joint_pp=_diff(b, j),
                   fisher_p=fisher(b.successes, b.participants, j.successes, j.participants).p)
        rows.append(row)
    return rows


def columns(grid: Grid) -> tuple[str, ...]:
    return (*(n for n, _ in grid.axes), *COLUMNS)


def import_ahead() -> None:
    """The summary's heavy imports (scipy.stats for its tests, pyarrow for the Parquet file), done while
    the workers simulate: after the last task they were a serial second of the sweep's wall time."""
    import scipy.stats  # noqa: F401

    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        pass


def write_summary(od: OutDir, rows: list[dict]) -> list[Path]:
    """``summary.csv`` and, with pyarrow installed, ``summary.parquet``; the paths written."""
    cols = columns(od.grid)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r[c] is None else (f"{r[c]:.6g}" if isinstance(r[c], float) else r[c]) for c in cols])
    write_atomic(od.root / "summary.csv", buf.getvalue())
    out = [od.root / "summary.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return out
    types = {"map": pa.string(), "replication": pa.int64(), "bibr_participants": pa.int64(),
             "bibr_successes": pa.int64(), "joint_participants": pa.int64(), "joint_successes": pa.int64()}
    schema = pa.schema([(c, types.get(c, pa.float64())) for c in cols])
    table = pa.Table.from_pylist([{c: r[c] for c in cols} for r in rows], schema=schema)
    pq.write_table(table, od.root / "summary.parquet")
    return [*out, od.root / "summary.parquet"]


# --- the heat map ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HeatMap:
    """BIBR - joint (percentage points) per map: rows the first swept parameter's values, columns the
    second's (one column when one parameter is swept), pooled over the replications."""

    row_name: str
    rows: tuple[float, ...]
    col_name: str | None
    cols: tuple[float | None, ...]
    values: dict[str, list[list[float | None]]]  # map -> [row][col]


def heat_map(grid: Grid, rows: Sequence[dict]) -> HeatMap:
    (rname, rvals), *rest = grid.axes
    cname, cvals = rest[0] if rest else (None, (None,))
    pooled: dict[tuple, list[int]] = {}
    for r in rows:
        key = (r["map"], r[rname], r[cname] if cname else None)
        acc = pooled.setdefault(key, [0, 0, 0, 0])
        for k, c in enumerate(("bibr_successes", "bibr_participants", "joint_successes", "joint_participants")):
            acc[k] += r[c]
    values = {}
    for m in grid.maps:
        values[m] = [[_diff(Success(*_pair(pooled[(m, rv, cv)], 0)), Success(*_pair(pooled[(m, rv, cv)], 2)))
                      for cv in cvals] for rv in rvals]
    return HeatMap(rname, rvals, cname, cvals, values)


def _pair(acc: list[int], k: int) -> tuple[int, int]:
    return acc[k + 1], acc[k]  # (participants, successes)


def _colour(v: float | None) -> tuple[int, int, int]:
    """A diverging scale: blue where joint wins, red where BIBR wins, white at 0 (±50 pp saturates)."""
    if v is None:
        return (200, 200, 200)
    t = max(-1.0, min(1.0, v / 50))
    fade = int(255 * (1 - abs(t)))
    return (255, fade, fade) if t > 0 else (fade, fade, 255)


def terminal_tables(hm: HeatMap) -> list:
    """One rich Table per map (cells coloured as in the image)."""
    from rich.table import Table
    from rich.text import Text

    tables = []
    for m, grid_vals in hm.values.items():
        t = Table(title=f"BIBR - joint, first-full-round success (pp): {m}")
        t.add_column(f"{hm.row_name} \\ {hm.col_name}" if hm.col_name else hm.row_name, justify="right")
        for cv in hm.cols:
            t.add_column(number_text(cv) if cv is not None else "", justify="right")
        for rv, line in zip(hm.rows, grid_vals):
            cells = []
            for v in line:
                r, g, b = _colour(v)
                cells.append(Text("—" if v is None else f"{v:+.1f}", style=f"black on rgb({r},{g},{b})"))
            t.add_row(number_text(rv), *cells)
        tables.append(t)
    return tables


def heat_svg(hm: HeatMap, title: str) -> str:
    """The heat maps side by side, one per map, as an SVG document (values written in the cells)."""
    cw, ch, left, top = 64, 32, 120, 70
    ncols, nrows = len(hm.cols), len(hm.rows)
    panel = left + cw * ncols + 30
    width, height = panel * len(hm.values), top + ch * nrows + 50
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<text x="10" y="18" font-size="14">{escape(title)}</text>']
    for k, (m, grid_vals) in enumerate(hm.values.items()):
        x0 = k * panel
        out.append(f'<text x="{x0 + left}" y="42">{escape(m)}</text>')
        out.append(f'<text x="{x0 + 10}" y="{top - 8}">{escape(hm.row_name)}</text>')
        if hm.col_name:
            out.append(f'<text x="{x0 + left}" y="{top + ch * nrows + 36}">{escape(hm.col_name)}</text>')
        for j, cv in enumerate(hm.cols):
            label = number_text(cv) if cv is not None else ""
            out.append(f'<text x="{x0 + left + j * cw + cw / 2}" y="{top + ch * nrows + 16}" '
                       f'text-anchor="middle">{label}</text>')
        for i, (rv, line) in enumerate(zip(hm.rows, grid_vals)):
            y = top + i * ch
            out.append(f'<text x="{x0 + left - 6}" y="{y + ch / 2 + 4}" text-anchor="end">{number_text(rv)}</text>')
            for j, v in enumerate(line):
                r, g, b = _colour(v)
                x = x0 + left + j * cw
                out.append(f'<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="rgb({r},{g},{b})" '
                           'stroke="white"/>')
                out.append(f'<text x="{x + cw / 2}" y="{y + ch / 2 + 4}" text-anchor="middle">'
                           f'{"—" if v is None else f"{v:+.1f}"}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write_results(od: OutDir) -> tuple[list[Path], HeatMap]:
    """The summary table and the heat map image of a finished sweep; the paths written and the map."""
    rows = summary_rows(od)
    paths = write_summary(od, rows)
    hm = heat_map(od.grid, rows)
    write_atomic(od.root / "heatmap.svg",
                 heat_svg(hm, "BIBR - joint, first-full-round success (percentage points), pooled over "
                              f"{od.grid.replications} replication(s)"))
    return [*paths, od.root / "heatmap.svg"], hm
