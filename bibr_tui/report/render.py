"""Render: the report as JSON, as the paper's CSV and as rich text (tables and heat maps), each from
the typed :class:`~bibr_tui.report.results.Report` and, for the paper, its
:func:`~bibr_tui.report.paper.paper_rows`. Every name read from a file is printed as text, never as
markup, and through :func:`~bibr_tui.safe_io.terminal_safe`.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Sequence
from typing import Any

from bibr_tui.records.read import SourcesSummary
from bibr_tui.report.geometry import MapCell
from bibr_tui.report.paper import PaperRow, Side, bump_count_note, is_table1_bumps, paper_rows
from bibr_tui.report.results import FactorialMap, Participants, Report, Times
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import Estimate, MethodTest, Proportion
from bibr_tui.safe_io import terminal_safe

PAPER_CSV_COLUMNS = ("id", "where", "quantity", "map", "unit", "interval",
                     "paper_bibr", "paper_bibr_pm", "paper_bibr_n", "ours_bibr", "ours_bibr_pm", "ours_bibr_n",
                     "paper_joint", "paper_joint_pm", "paper_joint_n", "ours_joint", "ours_joint_pm", "ours_joint_n",
                     "paper_total", "ours_total", "ours_total_n", "paper_direction", "ours_direction", "agrees", "p",
                     "paper_conflicts")
HEAT_SHADES = " ░▒▓█"
#: columns of the text report when it does not go to a terminal
REPORT_WIDTH = 160


# --- JSON and CSV ----------------------------------------------------------------------------------------

def report_json(report: Report) -> dict[str, Any]:
    """The JSON output as a dict: the report's figures, then ``paper`` (every row of
    :func:`~bibr_tui.report.paper.paper_rows`), then ``sources``."""
    out = report.to_json()
    sources = out.pop("sources", None)
    out["paper"] = [r.to_json() for r in paper_rows(report)]
    if sources is not None:
        out["sources"] = sources
    return out


def to_json(report: Report) -> str:
    return json.dumps(report_json(report), indent=2)


def _paper_csv_row(r: PaperRow) -> dict[str, Any]:
    row = {"id": r.id, "where": r.where, "quantity": r.quantity, "map": r.map, "unit": r.unit,
           "interval": r.interval, "ours_direction": r.ours_direction, "agrees": r.agrees, "p": r.p}
    row["paper_direction"] = " or ".join(r.paper_direction or [])
    conflicts = []
    for side in ("bibr", "joint", "total"):
        pv, ov = r.paper.get(side) or {}, r.ours.get(side) or {}
        row[f"paper_{side}"] = pv.get("value")
        row[f"ours_{side}"] = ov.get("value")
        row[f"ours_{side}_n"] = ov.get("n")
        if side != "total":
            row[f"paper_{side}_pm"] = pv.get("pm")
            row[f"paper_{side}_n"] = pv.get("n")
            row[f"ours_{side}_pm"] = ov.get("pm")
        conflicts += [f"{side} {c['value']} ({'implied by ' + c['implied'] + '; ' if c.get('implied') else ''}"
                      f"{c['where']})" for c in pv.get("conflicts", [])]
    row["paper_conflicts"] = "; ".join(conflicts)
    return {k: "" if v is None else v for k, v in row.items()}


def paper_csv(report: Report) -> str:
    """The table of ``--paper`` as CSV, one row per figure."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PAPER_CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in paper_rows(report):
        w.writerow(_paper_csv_row(r))
    return buf.getvalue()


# --- text: the pieces ------------------------------------------------------------------------------------

def _fmt(est: Estimate | Proportion | None, n: bool = False) -> str:
    if est is None or est.mean is None:
        return "no data"
    spread = est.half_width
    out = f"{est.mean:.2f}" + (f" ± {spread:.2f}" if spread is not None else "")
    return out + (f" (n={est.n})" if n else "")


def _count(n: int, things: str) -> str:
    """``n`` and a plural phrase, singular for one: "1 play session", "2 play sessions"."""
    if n == 1:
        things = things.replace("sessions", "session").replace("games", "game").replace("demonstrations",
                                                                                          "demonstration")
    return f"{n} {things}"


def _frac(x: float | None) -> str:
    return "no data" if x is None else f"{100 * x:.2f} %"


def _p(t: MethodTest) -> str:
    return "–" if t.p is None else f"p = {t.p:.3g}"


def heat_map(rows: list[str], visits: dict[MapCell, float]):
    """Walls ``##``; each free cell by its heat (:meth:`~bibr_tui.report.sums.FactorialSums.heat`):
    ``··`` no position of the cell visited, then ``░ ▒ ▓ █`` in quarters of the hottest cell."""
    from rich.text import Text

    top = max(visits.values(), default=0)
    out = Text()
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch == "#":
                out.append("##", style="grey42")
                continue
            v = visits.get((r, c), 0)
            if v <= 0:
                out.append("··", style="grey50")
            else:
                k = 1 + min(3, int(4 * v / top)) if top else 1
                out.append(HEAT_SHADES[min(4, k)] * 2, style="bold orange1")
        out.append("\n")
    return out


_COUNT_UNITS = ("subjects", "participants", "demonstrations", "rollouts", "positions")


def _paper_value(side: Side | None, unit: str | None, *, ours: bool = False) -> str:
    if side is None:
        return ""
    v = side.get("value")
    n = side.get("n")
    if v is None:
        if ours:
            return "no data" + (f" (n={n})" if n else "")
        return (side.get("claim") or "not given") + (f" (n={n})" if n else "")
    if unit in _COUNT_UNITS:
        text = f"{v:,.0f}"
    else:
        text = f"{v:.2f}" + (" %" if unit == "%" else "")
        if side.get("pm") is not None:
            text = f"{v:.2f} ± {side['pm']:.2f}" + (" %" if unit == "%" else "")
    if n is not None and unit not in _COUNT_UNITS:
        text += f" (n={n})"
    if side.get("conflicts"):
        text += " ‡"
    return text


def _paper_cells(r: PaperRow) -> tuple[str, str, str, str]:
    """BIBR paper, BIBR here, joint paper, joint here."""
    unit = r.unit
    if "total" in r.paper and "bibr" not in r.paper:
        return ("both: " + _paper_value(r.paper["total"], unit),
                "both: " + _paper_value(r.ours.get("total"), unit, ours=True), "", "")
    if not r.paper and r.claim:
        return (r.claim, _paper_value(r.ours.get("bibr"), unit, ours=True),
                "", _paper_value(r.ours.get("joint"), unit, ours=True))
    return (_paper_value(r.paper.get("bibr"), unit), _paper_value(r.ours.get("bibr"), unit, ours=True),
            _paper_value(r.paper.get("joint"), unit), _paper_value(r.ours.get("joint"), unit, ours=True))


def print_paper(rows: Sequence[PaperRow], console) -> None:
    """The table of ``--paper``."""
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text("The paper (Chen et al., CASE 2017) beside this data dir — the paper's ± on both sides: "
                         "1.96 SEM (Table I, Fig. 4, 5, time), 1.96 binomial SE (success %), 95 % CI (Fig. 6)"),
              show_lines=False)
    t.add_column(Text("where"), max_width=18)
    t.add_column(Text("quantity"), max_width=30)
    for col in ("BIBR paper", "BIBR here", "joint paper", "joint here"):
        t.add_column(Text(col))
    t.add_column(Text("agrees"))
    t.add_column(Text("p here"))
    footnotes = []
    bump_note = None
    for r in rows:
        q = r.quantity + (f" — {r.map}" if r.map else "")
        where = r.where
        if is_table1_bumps(r.metric) and r.note:
            where, bump_note = where + " †", r.note
        p = "–" if r.p is None else f"{r.p:.2g}"
        t.add_row(*(Text(x) for x in (where, q, *_paper_cells(r), r.agrees, p)))
        for side in ("bibr", "joint", "total"):
            for c in (r.paper.get(side) or {}).get("conflicts", []):
                said = f"implies {c['value']} ({c['implied']})" if c.get("implied") else f"prints {c['value']}"
                footnotes.append(f"‡ {r.id} ({side}): the paper also {said} — {c['where']}")
    console.print(t)
    if bump_note:
        console.print(Text(f"† {bump_note}."))
    for f in footnotes:
        console.print(Text(f))
    console.print(Text("'agrees': the direction of BIBR vs joint is the paper's (yes / no); 'n.s.': the paper "
                       "claims no significant difference, ours at p ≥ 0.05; '–': the paper gives no direction. "
                       "Where the paper contradicts itself: docs/report.md."))


def _console():
    import os
    import sys

    from rich.console import Console

    # piped or redirected: rich's 80 columns would wrap every table cell; a terminal keeps its width
    wide = not sys.stdout.isatty() and not os.environ.get("COLUMNS")
    return Console(highlight=False, width=REPORT_WIDTH if wide else None)


def _table(title: str, columns: Iterable[str]):
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(title))
    for col in columns:
        t.add_column(Text(col))
    return t


def _row(table, *cells: str) -> None:
    from rich.text import Text

    table.add_row(*(Text(terminal_safe(x)) for x in cells))  # map names come from files


# --- text: the report ------------------------------------------------------------------------------------

def print_text(report: Report, console=None, *, paper: bool = False) -> None:
    """The report as rich tables; with ``paper``, the head and the table of ``--paper``."""
    from rich.text import Text

    console = console or _console()
    inc = report.included
    console.print(Text("bibr-tui report", style="bold"))
    console.print(Text(f"Sessions used ({inc.motion} motion model): {inc.within_sessions} within "
                       f"(Experiment 1), {inc.between_sessions} between (Experiment 2); simulated sessions "
                       f"{'included' if inc.simulated_included else 'excluded'}."))
    console.print(Text("Left out: " + ", ".join(_count(v, k.replace("_", " ")) for k, v in report.excluded.counts())))
    for path, reason in report.unreadable:
        console.print(Text(terminal_safe(f"  unreadable: {path}: {reason}"), style="yellow"))
    _print_repeated(report.participants, console)
    _print_sources(report.sources, console)
    if paper:
        print_paper(paper_rows(report), console)
        return
    if inc.within_sessions:
        console.print(_table_1(report))
        note = bump_count_note(report.pilot.bump_count)
        if note:
            console.print(Text(f"Table I: {note}."))
    else:
        console.print(Text("Table I: no within-subject (Experiment 1, pilot) sessions."))
    times = _times_table(report)
    if not report.factorial:
        if inc.within_sessions:
            console.print(times)
        console.print(Text("Fig. 3-7: no between-subject (Experiment 2, factorial) sessions."))
        return
    for t in _factorial_tables(report.factorial):
        console.print(t)
    console.print(times)
    _print_heat_maps(report, console)


def _print_repeated(participants: Participants, console) -> None:
    """The participant ids with more than one session (each is counted once, by its first session)."""
    from rich.text import Text

    repeated = participants.repeated
    if not repeated:
        return
    console.print(Text(f"Participant ids with more than one session: {len(repeated)} (each counted once as a "
                       "participant, by its first session; their figures count every session):", style="yellow"))
    for pid, sessions in repeated:
        console.print(Text(terminal_safe(f"  {pid}: {len(sessions)} sessions: " + ", ".join(sessions)),
                           style="yellow"))


def _print_sources(sources: SourcesSummary | None, console) -> None:
    """The data dirs, when there are several or a session was found in more than one."""
    from rich.text import Text

    if sources is None or (len(sources.data_dirs) < 2 and not sources.duplicates and not sources.conflicts):
        return
    console.print(Text(terminal_safe(f"Data dirs ({sources.files} session files, {sources.sessions_read} sessions "
                                     "read): " + ", ".join(f"{p} ({n} files)" for p, n in sources.data_dirs))))
    for sid, paths in sources.duplicates:
        console.print(Text(terminal_safe(f"  duplicate: session {sid} is identical in {', '.join(paths)}; counted "
                                         f"once, from {paths[0]}")))
    for sid, paths in sources.conflicts:
        console.print(Text(terminal_safe(f"  conflict: session {sid} differs between {', '.join(paths)}; every copy "
                                         "skipped (pass only the data dir whose copy is right)"), style="yellow"))


def _table_1(report: Report):
    t = _table("Table I — pilot (Experiment 1): demonstrations and learned rollouts, mean ± 1.96 SEM "
               "(successes: ± 1.96 binomial SE)",
               ("", "method", "trials", "successes %", "success rate", "time steps", "turns", "bumps"))
    methods = report.pilot.methods
    for m in METHODS:
        d = methods[m].demonstration_metrics
        _row(t, "demos", m, str(methods[m].demonstrations), "n/a", "n/a",
             _fmt(d["steps"]), _fmt(d["turns"]), _fmt(d["bumps"]))
    for m in METHODS:
        ro = methods[m].rollout_metrics
        _row(t, "learned", m, str(methods[m].rollouts), _fmt(methods[m].success_percent), _fmt(ro["success_rate"]),
             _fmt(ro["steps"]), _fmt(ro["turns"]), _fmt(ro["bumps"]))
    return t


def _times_table(report: Report):
    t = _table("Demonstration time — seconds of active time (first movement key to last tick), "
               "mean ± 1.96 SEM (n)",
               ("experiment", "map", "method", "per demonstration", "per round", "to the first full round",
                "per game"))

    def fmt(times: Times) -> list[str]:
        return [_fmt(getattr(times, k), n=True) for k in Times.KEYS]

    if report.included.within_sessions:
        for m in METHODS:
            _row(t, "1 (Table I)", "pilot games", m, *fmt(report.pilot.methods[m].time))
    for map_name, per in report.factorial.items():
        for m in METHODS:
            _row(t, "2", map_name, m, *fmt(per.methods[m].time))
    return t


def _factorial_tables(factorial: dict[str, FactorialMap]) -> tuple:
    """Fig. 3, Fig. 4–7 and the tests between the methods."""
    t3 = _table("Fig. 3 — factorial (Experiment 2): subjects whose learned policy succeeded "
                "(± 1.96 binomial SE)", ("map", "method", "subjects", "after first full round", "by the last round"))
    t45 = _table("Fig. 4–7 — final successful rollout (mean ± 1.96 SEM), difficulty (mean ± 95 % CI), "
                 "coverage of the allowable positions",
                 ("map", "method", "n", "steps", "turns", "difficulty (1–5)", "coverage"))
    tests = _table("Tests between methods (bibr vs joint)",
                   ("map", "first full round (Fisher)", "last round (Fisher)", "steps (Welch)", "turns (Welch)",
                    "difficulty (Mann–Whitney)", "coverage per subject (Welch)"))
    for map_name, per in factorial.items():
        for m in METHODS:
            d = per.methods[m]
            ff, fl = d.first_full_round_success_percent, d.final_success_percent
            _row(t3, map_name, m, str(d.subjects),
                 f"{_fmt(ff)} % (round {d.first_full_round})" if ff.n else "no data",
                 f"{_fmt(fl)} %" if fl.n else "no data")
            _row(t45, map_name, m, str(d.steps.n), _fmt(d.steps), _fmt(d.turns), _fmt(d.difficulty),
                 _frac(d.coverage.pooled))
        ts = per.tests
        _row(tests, map_name, _p(ts["first_full_round_success"]), _p(ts["final_success"]), _p(ts["steps"]),
             _p(ts["turns"]), _p(ts["difficulty"]), _p(ts["coverage_per_subject"]))
    return t3, t45, tests


def _print_heat_maps(report: Report, console) -> None:
    from rich.text import Text

    for map_name, per in report.factorial.items():
        for m in METHODS:
            cov = per.methods[m].coverage
            share = ("no data: the recorded map cannot be rebuilt, so its allowable positions are unknown"
                     if cov.allowable_positions is None else
                     f"{_frac(cov.pooled)} of {cov.allowable_positions} allowable {cov.units or 'positions'}")
            shown = terminal_safe(map_name)
            console.print(Text(f"Fig. 7 — coverage by the demonstrated block(s): {shown}, {m}: {share} "
                               f"({_count(cov.demonstrations, 'complete demonstrations')}; "
                               "## wall, ·· no position visited, ░▒▓█ more demonstrations per position)",
                               style="bold"))
            console.print(heat_map(list(report.maps[map_name]), report.heat[map_name][m]))
