"""The text report's tables, one figure a row and the methods in columns, so they read at 80 columns:
Table I (pooled, then at the participant level with the mixed models), Fig. 3-7 per map (each figure
pooled and, below it, per participant), the demonstration times, and the paper's claim. Every cell
folds (wraps) rather than being cut short with "…"; a name read from a file is printed as text.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from bibr_tui.report.levels import ParticipantFigure
from bibr_tui.report.results import FactorialMap, Report, Times
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import Estimate, MethodTest, MixedEffect, Proportion
from bibr_tui.safe_io import terminal_safe

#: the short names of the tests in the p column
TEST_NAMES = {"fisher_exact": "Fisher", "welch_t": "Welch", "mann_whitney_u": "Mann–Whitney", "paired_t": "paired t",
              "mixed_lm": "mixed model"}
PER_PARTICIPANT = "  per participant"


def fmt(est: Estimate | Proportion | None, n: bool = False) -> str:
    """A mean ± its half-width, or a percentage with its 95 % Wilson interval: "62.50 % [38.64, 81.52]"."""
    if est is None or est.mean is None:
        return "no data"
    if isinstance(est, Proportion):
        out = f"{est.mean:.2f} %" + (f" [{est.low:.2f}, {est.high:.2f}]" if est.low is not None else "")
        return out + (f" ({est.successes} of {est.n})" if n else "")
    spread = est.half_width
    out = f"{est.mean:.2f}" + (f" ± {spread:.2f}" if spread is not None else "")
    return out + (f" (n={est.n})" if n else "")


def fmt_p(t: MethodTest | MixedEffect | None, *, name: bool = True) -> str:
    """A test's p and its Holm-adjusted p: "Welch 0.115 (Holm 1)"; "–" without a p."""
    if t is None or t.p is None:
        return "–"
    test = TEST_NAMES.get(getattr(t, "test", "mixed_lm"), "") + " " if name else ""
    holm = "" if t.p_holm is None else f" (Holm {p_text(t.p_holm)})"
    return f"{test}{p_text(t.p)}{holm}"


def p_text(p: float) -> str:
    """A p to 3 significant digits; one that underflowed to 0 as "< 1e-300" (it is not 0)."""
    return "< 1e-300" if p == 0 else f"{p:.3g}"


def table(title: str, columns: Iterable[str]):
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(title))
    for col in columns:
        t.add_column(Text(col), overflow="fold")
    return t


def row(t, *cells: str) -> None:
    from rich.text import Text

    t.add_row(*(Text(terminal_safe(x)) for x in cells))  # map names come from files


# --- Table I ------------------------------------------------------------------------------------------

_PILOT_ROWS = (("demonstrations", "steps", "demonstrations: time steps"),
               ("demonstrations", "turns", "demonstrations: turns"),
               ("demonstrations", "bumps", "demonstrations: bumps"),
               ("rollouts", "success_percent", "learned: successes %"),
               ("rollouts", "success_rate", "learned: success rate"),
               ("rollouts", "steps", "learned: time steps"),
               ("rollouts", "turns", "learned: turns"),
               ("rollouts", "bumps", "learned: bumps"))


def table_1(report: Report):
    """Table I pooled, the paper's way: every episode one observation."""
    t = table("Table I — pilot (Experiment 1), pooled over episodes as the paper: mean ± 1.96 SEM; successes % "
              "[95 % Wilson interval]; p raw (Holm-adjusted) treating every episode as independent (the unit of "
              "randomisation is the participant: its tests below)", ("figure", "BIBR", "joint", "p (Holm)"))
    pilot = report.pilot
    methods = pilot.methods
    row(t, "demonstrations: trials", *(str(methods[m].demonstrations) for m in METHODS), "")
    row(t, "learned rollouts: trials", *(str(methods[m].rollouts) for m in METHODS), "")
    for kind, key, label in _PILOT_ROWS:
        if kind == "demonstrations":
            ests = [methods[m].demonstration_metrics[key] for m in METHODS]
            test = pilot.demonstration_tests[key]
        else:
            ests = [methods[m].success_percent if key == "success_percent" else methods[m].rollout_metrics[key]
                    for m in METHODS]
            test = pilot.rollout_tests[key]
        row(t, label, *(fmt(e) for e in ests), fmt_p(test))
    return t


def table_1_participants(report: Report):
    """Table I at the participant level: each participant's mean first, the paired t-test, the mixed model."""
    t = table("Table I per participant (the unit of randomisation): each participant's mean first, then mean "
              "± 95 % t-interval over participants (n); paired t-test; mixed model: BIBR − joint [95 % CI] "
              "over every episode, random intercepts of participant and participant × method, t on participants − 1 df",
              ("figure", "BIBR", "joint", "p (Holm)"))
    for kind, key, label in _PILOT_ROWS:
        pf = report.pilot.participant_level[f"{kind}.{key}"]
        row(t, label, *(fmt(pf.methods[m], n=True) for m in METHODS), fmt_p(pf.test))
        row(t, "  mixed model", mixed_cell(pf.mixed), "", fmt_p(pf.mixed))
    return t


def mixed_cell(mixed: MixedEffect | None) -> str:
    """The mixed model's BIBR − joint [95 % CI], or why there is none (the paired t-test is then the test)."""
    if mixed is None:
        return "–"
    if not mixed.converged:
        return f"not fitted ({mixed.reason}); the paired t-test stands"
    return f"BIBR − joint {mixed.estimate:.2f} [{mixed.low:.2f}, {mixed.high:.2f}]"


# --- Fig. 3-7 -----------------------------------------------------------------------------------------

def _factorial_rows(fac: FactorialMap) -> list[tuple[str, list[Any], str]]:
    """(figure, its pooled estimate per method, its key in ``tests`` and ``participant_level``)."""
    ms = [fac.methods[m] for m in METHODS]
    return [
        ("success after the first full round (round 2 BIBR, 1 joint)",
         [d.first_full_round_success_percent for d in ms], "first_full_round_success"),
        ("success by the last round", [d.final_success_percent for d in ms], "final_success"),
        ("steps of the final successful rollout (± 1.96 SEM)", [d.steps for d in ms], "steps"),
        ("turns of the final successful rollout (± 1.96 SEM)", [d.turns for d in ms], "turns"),
        ("difficulty 1–5 (± 95 % t)", [d.difficulty for d in ms], "difficulty"),
        ("coverage: pooled over subjects; per participant: own coverage", [d.coverage for d in ms], "coverage"),
        ("demonstration time to the first full round, s (± 1.96 SEM)", [d.time.first_full_round for d in ms],
         "time_first_full_round"),
        ("demonstration time per demonstration, s (± 1.96 SEM)", [d.time.per_demonstration for d in ms],
         "time_per_demonstration"),
    ]


def _pooled_cell(est: Any) -> str:
    if hasattr(est, "pooled"):  # coverage
        return "no data" if est.pooled is None else f"{100 * est.pooled:.2f} %"
    return fmt(est, n=True)


def factorial_table(map_name: str, fac: FactorialMap):
    """Fig. 3-7 of one map: each figure pooled (the paper's way) and, below it, per participant."""
    t = table(f"Fig. 3–7 — {terminal_safe(map_name)} (Experiment 2): each figure pooled as the paper, then per "
              "participant (each participant's mean first; ± 95 % t over participants); successes % [95 % "
              "Wilson interval]; p raw (Holm-adjusted)", ("figure", "BIBR", "joint", "p (Holm)"))
    row(t, "subjects", *(str(fac.methods[m].subjects) for m in METHODS), "")
    levels: Mapping[str, ParticipantFigure] = fac.participant_level
    for label, ests, key in _factorial_rows(fac):
        row(t, label, *(_pooled_cell(e) for e in ests), fmt_p(fac.tests.get(key)))
        pf = levels.get(key)
        if pf is not None:
            row(t, PER_PARTICIPANT, *(fmt(pf.methods[m], n=True) for m in METHODS), fmt_p(pf.test))
    return t


# --- time and the claim ---------------------------------------------------------------------------------

_TIME_LABELS = {"per_demonstration": "per demonstration", "per_round": "per round",
                "first_full_round": "to the first full round", "per_game": "per game"}


def times_table(report: Report):
    t = table("Demonstration time — seconds of active time (first movement key to last tick), mean ± 1.96 SEM (n)",
              ("games", "figure", "BIBR", "joint"))

    def add(games: str, times: Mapping[str, Times]) -> None:
        for i, k in enumerate(Times.KEYS):
            row(t, games if i == 0 else "", _TIME_LABELS[k], *(fmt(getattr(times[m], k), n=True) for m in METHODS))

    if report.included.within_sessions:
        add("pilot (Table I)", {m: report.pilot.methods[m].time for m in METHODS})
    for map_name, per in report.factorial.items():
        add(map_name, {m: per.methods[m].time for m in METHODS})
    return t


def claim_lines(claim: Mapping[str, Any]) -> list[str]:
    """The test of the paper's claim, in words: at the paper's own counts and here."""
    p = claim["paper"]
    out = [f"The paper's claim ({claim['where']}): {claim['claim']}. Fisher's exact test, two-sided, at the "
           f"paper's counts ({p['bibr']['successes']} of {p['bibr']['n']} vs {p['joint']['successes']} of "
           f"{p['joint']['n']}): p = {p['p']:.3g}."]
    alone = len(claim["here"]) == 1
    for h in claim["here"]:
        got = "no data" if h["p"] is None else f"p = {h['p']:.3g}" + (
            " (the confirmatory test, alone: not adjusted for the report's other tests)" if alone
            else f" (Holm over the task's {len(claim['here'])} maps {h['p_holm']:.3g})")
        out.append(f"  here, {terminal_safe(h['map'])}: {h['bibr']['successes']} of {h['bibr']['n']} vs "
                   f"{h['joint']['successes']} of {h['joint']['n']}: {got}.")
    if not claim["here"]:
        out.append("  here: no game on the asymmetric task.")
    return out
