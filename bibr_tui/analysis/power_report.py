"""What ``bibr-tui power`` shows of a power curve: a table, a plot in the terminal (plotext), an image
(SVG by pygal; PNG through pygal when cairosvg is installed) and a preregistration block in Markdown."""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

from bibr_tui.analysis.power import Outcome, PowerPoint, smallest_n
from bibr_tui.errors import MissingExtra, UserError

#: the paper's Experiment 2: 90 started, 51 completed and were analysed (§V)
PAPER_STARTED, PAPER_COMPLETED = 90, 51


@dataclass(frozen=True)
class PowerRun:
    """A power curve with what it was computed from, for the outputs."""

    outcome: Outcome
    curve: tuple[PowerPoint, ...]
    test: str
    alpha: float
    target: float
    replications: int
    bibr: float
    joint: float
    pool: tuple[int, int]
    source: str

    @property
    def unit_scale(self) -> float:
        return 100.0 if self.outcome.kind == "binary" else 1.0


TEST_WORDS = {"fisher": "Fisher's exact test", "z": "the two-proportion z-test (pooled variance)",
              "welch": "Welch's t-test", "mann-whitney": "the Mann–Whitney U test"}


def effect_words(run: PowerRun) -> str:
    s = run.unit_scale
    unit = " percentage points" if run.outcome.kind == "binary" else ""
    pct = " %" if run.outcome.kind == "binary" else ""
    return (f"BIBR {s * run.bibr:.2f}{pct} vs joint {s * run.joint:.2f}{pct}: BIBR − joint "
            f"{s * (run.bibr - run.joint):+.2f}{unit}")


def header_lines(run: PowerRun, width: int = 80) -> list[str]:
    """What the curve is of, in lines of at most ``width`` characters (one clause a line, wrapped)."""
    clauses = [f"power of {TEST_WORDS[run.test]} (α = {run.alpha:g}, two-sided) on {run.outcome.figure} "
               f"({run.outcome.quantity})",
               f"pool: {run.source}; {run.pool[0]} BIBR and {run.pool[1]} joint participants",
               f"effect: {effect_words(run)}",
               f"{run.replications} resampled studies per n"]
    return [line for c in clauses for line in textwrap.wrap(c, width, subsequent_indent="  ",
                                                             break_on_hyphens=False)]


def table_text(run: PowerRun) -> str:
    """The curve as a plain table (n per method, power, its Monte Carlo SE, the normal approximation)."""
    lines = [*header_lines(run), f"{'n per method':>12}  {'power':>6}  {'± MC SE':>7}  {'normal approx.':>14}"]
    for pt in run.curve:
        approx = "" if pt.analytic is None else f"{pt.analytic:.3f}"
        lines.append(f"{pt.n:>12}  {pt.power:>6.3f}  {pt.se:>7.3f}  {approx:>14}")
    n = smallest_n(run.curve, run.target)
    lines.append(f"{run.target:.0%} power: " + (f"n = {n} per method" if n else
                                                 f"not reached by n = {run.curve[-1].n} per method"))
    return "\n".join(lines)


def csv_text(run: PowerRun) -> str:
    rows = ["n,power,mc_se,normal_approximation"]
    rows += [f"{p.n},{p.power:.4f},{p.se:.4f},{'' if p.analytic is None else f'{p.analytic:.4f}'}" for p in run.curve]
    return "\n".join(rows) + "\n"


#: the terminal plot's height: 11 rows inside its frame, 0.1 of power each, so a target on a tenth (0.8)
#: is drawn on its own row (at height 18 the rows were twelfths and 0.8 was drawn on the 0.83 row)
PLOT_HEIGHT = 16


def terminal_plot(run: PowerRun, width: int = 72, height: int = PLOT_HEIGHT, *, color: bool = False) -> str:
    """The curve drawn with plotext (a MissingExtra without it); ``color``: ANSI colours (for a terminal).
    The two curves have their own markers (• simulated, + the normal approximation), readable without colour;
    the target is the horizontal line, named in the title."""
    try:
        import plotext as plt
    except ImportError:
        raise MissingExtra("the terminal plot needs plotext: pip install 'bibr-tui[power]'") from None
    plt.clear_figure()
    plt.plotsize(width, height)
    xs = [p.n for p in run.curve]
    plt.plot(xs, [p.power for p in run.curve], label="simulated", marker="•")
    if all(p.analytic is not None for p in run.curve):
        plt.plot(xs, [p.analytic for p in run.curve], label="normal approx.", marker="+")
    plt.hline(run.target)
    plt.ylim(0, 1)
    plt.yticks([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    plt.xticks(xs[::math.ceil(len(xs) / 8)])
    row = math.floor(run.target * 10 + 0.5) / 10
    where = "" if math.isclose(row, run.target) else f" (row {row:.1f})"  # the title must fit the width
    plt.xlabel("participants per method")
    plt.title(f"power: {run.outcome.figure}; line: {run.target:.0%} power{where}")
    plt.theme("clear")
    text = plt.build()
    return text if color else plt.uncolorize(text)


def write_image(run: PowerRun, path: Path) -> None:
    """The curve as SVG (or PNG) by pygal, chosen by the file's suffix."""
    suffix = path.suffix.lower()
    if suffix not in (".svg", ".png"):
        raise UserError(f"--plot {path}: give a .svg or .png file")
    try:
        import pygal
    except ImportError:
        raise MissingExtra("the image needs pygal: pip install 'bibr-tui[power]'") from None
    chart = pygal.XY(title=f"power: {run.outcome.figure} ({TEST_WORDS[run.test]}, α = {run.alpha:g})",
                     x_title="participants per method", y_title="power", range=(0, 1), show_dots=True,
                     dots_size=2, legend_at_bottom=True)
    chart.add("simulated", [(p.n, p.power) for p in run.curve])
    if all(p.analytic is not None for p in run.curve):
        chart.add("normal approximation", [(p.n, p.analytic) for p in run.curve])
    chart.add(f"target: {run.target:.0%} power", [(run.curve[0].n, run.target), (run.curve[-1].n, run.target)],
              show_dots=False)
    if suffix == ".svg":
        path.write_bytes(chart.render())
        return
    try:
        chart.render_to_png(str(path))
    except ImportError:
        raise MissingExtra("a PNG needs cairosvg (pip install cairosvg); or give --plot FILE.svg") from None


def prereg_markdown(run: PowerRun) -> str:
    """The sampling plan as a preregistration block (hypothesis, primary outcome and test, n and its
    justification, stopping rule, exclusions)."""
    oc, n = run.outcome, smallest_n(run.curve, run.target)
    direction = "higher" if run.bibr > run.joint else "lower"
    justification = (f"the smallest n of the curve ({', '.join(str(p.n) for p in run.curve)}) whose simulated power "
                     f"reaches {run.target:.0%}" if n else
                     f"no n up to {run.curve[-1].n} reaches {run.target:.0%} power: the study is not planned at "
                     "this effect")
    n_text = f"{n} completers per method ({2 * n} in all)" if n else "not determined"
    starters = f"about {math.ceil(2 * n * PAPER_STARTED / PAPER_COMPLETED)} starters" if n else "—"
    power_at = next((p for p in run.curve if p.n == n), None)
    return "\n".join([
        f"## Preregistration: {oc.quantity} ({oc.figure}), BIBR vs joint",
        "",
        f"- **Hypothesis.** {oc.quantity} differs between participants taught by BIBR and by joint "
        f"demonstration (two-sided); the expected direction: BIBR {direction} ({effect_words(run)}, "
        f"from {run.source}).",
        f"- **Primary outcome and test.** {oc.quantity}, one value per participant (their game of the "
        f"{oc.task or 'study'} task; docs/report.md), compared with {TEST_WORDS[run.test]} at α = {run.alpha:g}, "
        "two-sided. Every other figure is secondary, reported with Holm-adjusted p.",
        f"- **Sample size.** {n_text}. Justification: {justification}"
        + (f" (power {power_at.power:.3f} ± {power_at.se:.3f} Monte Carlo SE, {run.replications} resampled "
           f"studies per n, pools of {run.pool[0]} and {run.pool[1]} participants; bibr-tui power)." if power_at
           else "."),
        "- **Stopping rule.** Recruit until the planned number of completers per method is reached, then stop; "
        "no interim analysis, no optional stopping, no data looked at by condition before the end.",
        f"- **Exclusions.** Only sessions that were completed are analysed (the paper analysed "
        f"{PAPER_COMPLETED} of the {PAPER_STARTED} participants who started, {PAPER_COMPLETED / PAPER_STARTED:.0%}); "
        f"at that completion rate the plan needs {starters}. Practice games are left out; the numbers who "
        "started and who completed are reported per method.",
        ""])
