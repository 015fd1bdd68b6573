"""Render: the report as JSON, as the paper's CSV and as rich text (tables and heat maps), each from
the typed :class:`~bibr_tui.report.results.Report` and, for the paper, its
:func:`~bibr_tui.report.paper.paper_rows`. Every name read from a file is printed as text, never as
markup, and through :func:`~bibr_tui.safe_io.terminal_safe`.
"""

from __future__ import annotations

import csv
import io
import json
from collections import Counter
from collections.abc import Sequence
from typing import Any

from bibr_tui.records.read import SourcesSummary
from bibr_tui.report.family import family_of, report_tests
from bibr_tui.report.geometry import MapCell
from bibr_tui.report.multilateral import print_multilateral
from bibr_tui.report.paper import PaperRow, Side, bump_count_note, is_table1_bumps, paper_claim, paper_rows
from bibr_tui.report.results import Participants, Report
from bibr_tui.report.select import METHODS
from bibr_tui.report.tables import claim_lines, factorial_table, p_text, table_1, table_1_participants, times_table
from bibr_tui.safe_io import terminal_safe

PAPER_CSV_COLUMNS = ("id", "where", "quantity", "map", "unit", "interval",
                     "paper_bibr", "paper_bibr_pm", "paper_bibr_n", "ours_bibr", "ours_bibr_pm", "ours_bibr_n",
                     "paper_joint", "paper_joint_pm", "paper_joint_n", "ours_joint", "ours_joint_pm", "ours_joint_n",
                     "paper_total", "ours_total", "ours_total_n", "paper_direction", "ours_direction", "agrees", "p",
                     "paper_conflicts",
                     # added with the participant level (docs/report.md): Wilson intervals, Holm, per participant
                     "ours_bibr_low", "ours_bibr_high", "ours_joint_low", "ours_joint_high", "p_holm",
                     "participant_bibr", "participant_bibr_pm", "participant_bibr_low", "participant_bibr_high",
                     "participant_bibr_n", "participant_joint", "participant_joint_pm", "participant_joint_low",
                     "participant_joint_high", "participant_joint_n", "participant_p", "participant_p_holm",
                     "mixed_bibr_minus_joint", "mixed_low", "mixed_high", "mixed_p", "mixed_p_holm", "mixed_converged")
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
    out["paper_claim"] = paper_claim(report)
    if report.multilateral is not None:
        out["multilateral"] = report.multilateral.to_json()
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
    row.update(_added_csv_fields(r))
    return {k: "" if v is None else v for k, v in row.items()}


def _added_csv_fields(r: PaperRow) -> dict[str, Any]:
    """The paper CSV's columns of the participant level, the Wilson intervals and Holm's p."""
    row: dict[str, Any] = {"p_holm": r.p_holm, "participant_p": r.participant_p,
                           "participant_p_holm": r.participant_p_holm}
    for side in METHODS:
        ov, pv = r.ours.get(side) or {}, (r.participant or {}).get(side) or {}
        row[f"ours_{side}_low"], row[f"ours_{side}_high"] = ov.get("low"), ov.get("high")
        for k, key in (("", "value"), ("_pm", "pm"), ("_low", "low"), ("_high", "high"), ("_n", "n")):
            row[f"participant_{side}{k}"] = pv.get(key)
    mixed = r.mixed_model or {}
    for k, key in (("bibr_minus_joint", "bibr_minus_joint"), ("low", "low"), ("high", "high"), ("p", "p"),
                   ("p_holm", "p_holm"), ("converged", "converged")):
        row[f"mixed_{k}"] = mixed.get(key)
    if isinstance(row["mixed_converged"], bool):  # as the export's CSV writes a boolean
        row["mixed_converged"] = "true" if row["mixed_converged"] else "false"
    return row


def paper_csv(report: Report) -> str:
    """The table of ``--paper`` as CSV, one row per figure."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PAPER_CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in paper_rows(report):
        w.writerow(_paper_csv_row(r))
    return buf.getvalue()


# --- text: the pieces ------------------------------------------------------------------------------------

def _count(n: int, things: str) -> str:
    """``n`` and a plural phrase, singular for one: "1 play session", "2 play sessions"."""
    if n == 1:
        things = things.replace("sessions", "session").replace("games", "game").replace("demonstrations",
                                                                                          "demonstration")
    return f"{n} {things}"


def _frac(x: float | None) -> str:
    return "no data" if x is None else f"{100 * x:.2f} %"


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
    elif ours and side.get("low") is not None:  # a percentage: its 95 % Wilson interval, not the paper's ±
        text = f"{v:.2f} % [{side['low']:.2f}, {side['high']:.2f}]"
    else:
        text = f"{v:.2f}" + (" %" if unit == "%" else "")
        if side.get("pm") is not None:
            text = f"{v:.2f} ± {side['pm']:.2f}" + (" %" if unit == "%" else "")
    if n is not None and unit not in _COUNT_UNITS:
        text += f" (n={n})"
    if side.get("conflicts"):
        text += " ‡"
    return text


def _paper_cells(r: PaperRow) -> tuple[str, str]:
    """The BIBR and the joint cell of ``--paper``: the paper's value, ours, ours per participant (one a line)."""
    unit = r.unit
    if "total" in r.paper and "bibr" not in r.paper:
        return (f"paper, both: {_paper_value(r.paper['total'], unit)}\n"
                f"here, both: {_paper_value(r.ours.get('total'), unit, ours=True)}", "")
    cells = []
    for m in METHODS:
        if r.paper:
            lines = [f"paper: {_paper_value(r.paper.get(m), unit)}"]
        else:
            lines = [f"paper, both: {r.claim}"] if r.claim and m == "bibr" else []
        lines.append(f"here: {_paper_value(r.ours.get(m), unit, ours=True)}")
        if r.participant:
            lines.append(f"per participant: {_paper_value(r.participant.get(m), unit, ours=True)}")
        cells.append("\n".join(lines))
    return cells[0], cells[1]


def _p_cell(r: PaperRow) -> str:
    """Our p, pooled and per participant (and the mixed model's for Table I), each with Holm's p."""
    def line(label: str, p: float | None, q: float | None) -> str:
        return f"{label}{p_text(p)}" + ("" if q is None else f" (Holm {p_text(q)})")

    if r.p is None and r.participant_p is None:
        return "p: –"
    out = [line("p ", r.p, r.p_holm)] if r.p is not None else ["p: –"]
    if r.participant_p is not None:
        out.append(line("per participant ", r.participant_p, r.participant_p_holm))
    mixed = r.mixed_model or {}
    if mixed.get("p") is not None:
        out.append(line("mixed model ", mixed["p"], mixed.get("p_holm")))
    return "\n".join(out)


def print_paper(rows: Sequence[PaperRow], console) -> None:
    """The table of ``--paper``: a figure a row, BIBR and joint each the paper's value, ours and ours per
    participant, one a line; then the footnotes."""
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text("The paper (Chen et al., CASE 2017) beside this data dir: the paper's ± (1.96 SEM: Table "
                         "I, Fig. 4, 5, time; 95 % CI: Fig. 6); ours likewise, our percentages [95 % Wilson "
                         "interval]; per participant: each participant's mean first (± 95 % t); p (Holm-adjusted)"),
              show_lines=True)
    t.add_column(Text("figure"), overflow="fold", min_width=16, max_width=40)  # (a map name on one line)
    for col in ("BIBR", "joint", "agrees; p here"):
        t.add_column(Text(col), overflow="fold")
    footnotes = []
    bump_note = None
    for r in rows:
        figure = f"{r.where}: {r.quantity}" + (f" — {r.map}" if r.map else "")
        if is_table1_bumps(r.metric) and r.note:
            figure, bump_note = figure + " †", r.note
        t.add_row(*(Text("\n".join(terminal_safe(line) for line in x.split("\n")))  # (names come from files)
                    for x in (figure, *_paper_cells(r), f"agrees: {r.agrees}\n{_p_cell(r)}")))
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
    simulated = dict(report.excluded.counts()).get("simulated_sessions", 0)
    if simulated and not inc.simulated_included and not inc.within_sessions and not inc.between_sessions:
        # nothing to report, and all of it was left out for being simulated: say how to include it
        console.print(Text(f"Every session read is simulated: add --include-simulated to report the {simulated}.",
                           style="yellow"))
    for path, reason in report.unreadable:
        console.print(Text(terminal_safe(f"  unreadable: {path}: {reason}"), style="yellow"))
    _print_repeated(report.participants, console)
    _print_sources(report.sources, console)
    if paper:
        print_paper(paper_rows(report), console)
        _print_claim(report, console)
        return
    if inc.within_sessions:
        console.print(table_1(report))
        note = bump_count_note(report.pilot.bump_count)
        if note:
            console.print(Text(f"Table I: {note}."))
        console.print(table_1_participants(report))
    else:
        console.print(Text("Table I: no within-subject (Experiment 1, pilot) sessions."))
    times = times_table(report)
    if not report.factorial:
        if inc.within_sessions:
            console.print(times)
        console.print(Text("Fig. 3-7: no between-subject (Experiment 2, factorial) sessions."))
        _print_claim(report, console)
        _print_family(report, console)
        print_multilateral(report.multilateral, console)
        return
    for map_name, fac in report.factorial.items():
        console.print(factorial_table(map_name, fac))
    _print_claim(report, console)
    console.print(times)
    _print_family(report, console)
    _print_heat_maps(report, console)
    print_multilateral(report.multilateral, console)


def _print_claim(report: Report, console) -> None:
    from rich.text import Text

    for line in claim_lines(paper_claim(report)):
        console.print(Text(line))


def _print_family(report: Report, console) -> None:
    """How many tests Holm's adjustment took together (docs/report.md: the family)."""
    from rich.text import Text

    tested = Counter(family_of(path) for path, t in report_tests(report) if t.p is not None)
    claim = f", the paper's claim alone ({tested['claim']} {'test' if tested['claim'] == 1 else 'tests'})" \
        if tested["claim"] else ""
    mixed = f"; Table I's {tested[None]} mixed models in none (each asks its paired t-test's question)" \
        if tested[None] else ""
    console.print(Text(f"p (Holm): each p beside its Holm-adjusted value, within its family: the {tested['pooled']} "
                       f"pooled tests, the {tested['participant']} participant-level tests{claim}{mixed} "
                       "(docs/report.md)."))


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
