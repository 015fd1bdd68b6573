"""Power by simulation: how often a study of n participants per method finds BIBR − joint on one outcome.

``bibr-tui power --figure NAME --n 10:150:10`` estimates, for each n, the power of the paper's test of
one primary outcome of Experiment 2 (a figure of paper_figures.toml: Fig. 3's successes, Fig. 4/5's
steps and turns, Fig. 6's difficulty, Fig. 7's per-participant coverage, the time to the first full
round) at α = 0.05, two-sided, with n completers per method.

The design, chosen for its cost (a simulated participant costs about a second of CPU): a **pool** of
participants per method is recorded once — simulated (``--pool P`` per method, the protocol's
participants with their condition fixed) or read from a pilot data dir (``--from-data``) — and each of
``--replications`` studies at each n draws n participants per method from the pool with replacement
(the participant bootstrap). So the whole curve costs 2 P simulated participants, not
Σn × replications of them. What the curve estimates is the power under the pool's empirical
distribution: the pool's size bounds its precision (a pool of 200 per method puts the effect's own
standard error near 5 percentage points for a success rate near 50 %), and for n beyond the pool a
resample repeats participants, as any bootstrap does.

A participant's outcome is their game of the figure's task (the first of its maps that the data has):
success after the first full round or by the last round (Fisher's exact test, or ``test="z"``: the
two-proportion z-test with the pooled variance), the steps or turns of their last successful rollout
(Welch's t-test; participants without one are drawn and left out, as the report leaves them out), the
share of the allowable positions they visited (Welch), the time to the first full round (Welch), their
difficulty rating (Mann–Whitney U), or whether a game of theirs never completed (ultimate failure,
Fisher). For a binary outcome a resample's successes are drawn as Binomial(n, pool's share): the same
distribution as n draws with replacement, at no cost.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bibr_tui.errors import UserError

#: the report's metric (after ``factorial.``) of each outcome power knows, and its kind
KINDS = {"first_full_round_success": "binary", "final_success": "binary", "ultimate_failure": "binary",
         "steps": "continuous", "turns": "continuous", "coverage": "continuous",
         "time_first_full_round": "continuous", "difficulty": "ordinal"}
#: the tests of each kind (the first: the report's, the default)
TESTS = {"binary": ("fisher", "z"), "continuous": ("welch",), "ordinal": ("mann-whitney",)}
METHODS = ("bibr", "joint")


@dataclass(frozen=True)
class Outcome:
    """A primary outcome: a figure of the paper table that is a between-participants comparison."""

    figure: str
    quantity: str
    metric: str
    task: str | None
    kind: str
    paper: dict[str, Any]


def outcomes() -> dict[str, Outcome]:
    """Every figure of paper_figures.toml that power can take, by id."""
    from bibr_tui.report import paper_figures

    out = {}
    for f in paper_figures()["figures"]:
        metric = f["metric"].removeprefix("factorial.")
        if f["metric"].startswith("factorial.") and metric in KINDS:
            out[f["id"]] = Outcome(f["id"], f["quantity"], metric, f.get("task"), KINDS[metric],
                                   {m: dict(f.get(m) or {}) for m in METHODS})
    return out


def outcome(figure: str) -> Outcome:
    """The outcome of a figure id (a UserError naming the ids power takes)."""
    known = outcomes()
    if figure not in known:
        raise UserError(f"--figure {figure!r}: not an outcome of Experiment 2 in the paper table; one of: "
                        f"{', '.join(known)}")
    return known[figure]


def parse_ns(text: str) -> list[int]:
    """``A:B:S`` (A, A+S, … up to B inclusive), ``A,B,C`` or one number: participants per method, each ≥ 2."""
    try:
        if ":" in text:
            a, b, s = (int(x) for x in text.split(":"))
            if s <= 0 or b < a:
                raise ValueError
            ns = list(range(a, b + 1, s))
        else:
            ns = [int(x) for x in text.split(",")]
    except ValueError:
        raise UserError(f"--n {text!r}: give FROM:TO:STEP (e.g. 10:150:10) or N,N,…") from None
    if not ns or min(ns) < 2:
        raise UserError(f"--n {text!r}: every n must be at least 2 participants per method")
    return sorted(set(ns))


def _game_value(fg: Any, metric: str) -> float | None:
    if metric in ("first_full_round_success", "final_success"):
        return float(getattr(fg, metric))
    if metric == "time_first_full_round":
        return fg.times.first_full_round
    if metric == "difficulty":
        return None if fg.rating is None else float(fg.rating)
    return getattr(fg, metric)


def participant_values(data_dirs: Sequence[Path], oc: Outcome, *, include_simulated: bool,
                       motion: str = "pixels") -> dict[str, np.ndarray]:
    """Per method, one value per participant of Experiment 2 (NaN: the participant has none, e.g. no
    successful rollout for steps), read one session file at a time."""
    from bibr_tui.records.read import iter_session_sources
    from bibr_tui.records.views import SessionRecord
    from bibr_tui.report import paper_figures
    from bibr_tui.report.compute import MALFORMED, session_figures

    names = paper_figures().get("tasks", {}).get(oc.task, [oc.task]) if oc.task else []
    per_map: dict[str, dict[str, list[float]]] = {n: {m: [] for m in METHODS} for n in names}
    overall: dict[str, list[float]] = {m: [] for m in METHODS}
    for src in iter_session_sources(list(data_dirs), include_simulated=include_simulated):
        if src.record is None:
            continue
        try:
            figs = session_figures(SessionRecord.of(src.record), motion=motion, include_simulated=include_simulated)
        except MALFORMED:
            continue
        if oc.metric == "ultimate_failure":
            for m in METHODS:
                if "subjects_" + m in figs.counts:
                    overall[m].append(float("failed_" + m in figs.counts))
            continue
        for fg in figs.factorial_games:
            if fg.map in per_map and fg.method in METHODS:
                v = _game_value(fg, oc.metric)
                per_map[fg.map][fg.method].append(math.nan if v is None else float(v))
    if oc.metric != "ultimate_failure":
        overall = next((v for v in per_map.values() if any(v.values())), {m: [] for m in METHODS})
    return {m: np.asarray(overall[m], dtype=float) for m in METHODS}


def check_pool(values: dict[str, np.ndarray], source: str, figure: str) -> None:
    """At least 2 participants with a value of the figure per method (else a UserError, exit 2)."""
    have = {m: int(np.count_nonzero(~np.isnan(values[m]))) for m in METHODS}
    if min(have.values()) < 2:
        raise UserError(f"{source}: {have['bibr']} BIBR and {have['joint']} joint participants with a value of "
                        f"{figure}; power needs at least 2 of each")


# --- the tests --------------------------------------------------------------------------------------------


def fisher_p(a: int, n_a: int, b: int, n_b: int) -> float:
    """Fisher's exact test of a/n_a vs b/n_b, two-sided (scipy)."""
    from scipy.stats import fisher_exact

    return float(fisher_exact([[a, n_a - a], [b, n_b - b]], alternative="two-sided").pvalue)


def z_p(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """The two-proportion z-test with the pooled variance, two-sided, for success counts ``a`` and ``b``
    of n each (vectorised; p = 1 where both shares are 0 or 1)."""
    from scipy.stats import norm

    pooled = (a + b) / (2 * n)
    se = np.sqrt(pooled * (1 - pooled) * 2 / n)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(se > 0, (a - b) / n / np.where(se > 0, se, 1), 0.0)
    return 2 * norm.sf(np.abs(z))


def _binary_power(q: tuple[float, float], n: int, reps: int, test: str, alpha: float,
                  rng: np.random.Generator) -> float:
    a = rng.binomial(n, q[0], size=reps)
    b = rng.binomial(n, q[1], size=reps)
    if test == "z":
        return float(np.mean(z_p(a, b, n) < alpha))
    cache: dict[tuple[int, int], float] = {}
    hits = 0
    for x, y in zip(a.tolist(), b.tolist()):
        p = cache.get((x, y))
        if p is None:
            p = cache[(x, y)] = fisher_p(x, n, y, n)
        hits += p < alpha
    return hits / reps


def _sample_p(xb: np.ndarray, xj: np.ndarray, test: str) -> float:
    from scipy.stats import mannwhitneyu, ttest_ind

    if len(xb) < 2 or len(xj) < 2:
        return 1.0  # the report has no test without two values a side: not a finding
    if np.ptp(xb) == 0 and np.ptp(xj) == 0:  # no spread on either side: equal is no finding, apart is one
        return 1.0 if xb[0] == xj[0] else 0.0
    if test == "mann-whitney":
        return float(mannwhitneyu(xb, xj, alternative="two-sided").pvalue)
    return float(ttest_ind(xb, xj, equal_var=False).pvalue)


def _resampled_power(values: dict[str, np.ndarray], n: int, reps: int, test: str, alpha: float,
                     rng: np.random.Generator) -> float:
    vb, vj = values["bibr"], values["joint"]
    draws = [(vb[rng.integers(0, len(vb), n)], vj[rng.integers(0, len(vj), n)]) for _ in range(reps)]
    if test == "welch":
        return float(np.mean(welch_hits(draws, alpha)))
    return sum(_sample_p(xb[~np.isnan(xb)], xj[~np.isnan(xj)], test) < alpha for xb, xj in draws) / reps


def welch_hits(draws: Sequence[tuple[np.ndarray, np.ndarray]], alpha: float) -> np.ndarray:
    """Whether each resampled study's Welch test gives p < alpha, as :func:`_sample_p` decides it one study
    at a time (NaN: a participant without a value, left out), for all studies at once: Welch's t and
    Satterthwaite's df from each row's count, mean and variance, p from Student's t (two sides without
    spread and apart: t infinite, p 0). A p that is NaN (a side of fewer than 2 values, or two sides without
    spread and equal: ``_sample_p``'s p of 1) is no hit; one within 1e-9 of alpha, where the vectorised sums
    could round apart from scipy's, is decided by ``_sample_p`` itself, so the decisions, and the power,
    are the same (tests/core/test_power.py)."""
    from scipy.special import stdtr

    xb = np.array([d[0] for d in draws], dtype=float)
    xj = np.array([d[1] for d in draws], dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # rows of fewer than 2 values: NaN, no hit
        (nb, mb, vb), (nj, mj, vj) = ((np.sum(~np.isnan(x), axis=1), np.nanmean(x, axis=1),
                                      np.nanvar(x, axis=1, ddof=1)) for x in (xb, xj))
        sb, sj = vb / nb, vj / nj
        t = (mb - mj) / np.sqrt(sb + sj)
        df = (sb + sj) ** 2 / (sb ** 2 / (nb - 1) + sj ** 2 / (nj - 1))
        p = 2 * stdtr(np.where(np.isnan(df), 1.0, df), -np.abs(t))
    for i in np.flatnonzero(np.abs(p - alpha) < 1e-9):
        b, j = draws[i]
        p[i] = _sample_p(b[~np.isnan(b)], j[~np.isnan(j)], "welch")
    return p < alpha


@dataclass(frozen=True)
class PowerPoint:
    """The power at n participants per method: the share of ``replications`` resampled studies whose test
    gave p < alpha, its Monte Carlo standard error, and the normal approximation's (binary outcomes:
    statsmodels' NormalIndPower at Cohen's h of the pool's shares; None otherwise or without statsmodels)."""

    n: int
    power: float
    se: float
    analytic: float | None


def effect(values: dict[str, np.ndarray]) -> tuple[float, float]:
    """The pool's BIBR and joint means (shares for a binary outcome), participants without a value left out."""
    return float(np.nanmean(values["bibr"])), float(np.nanmean(values["joint"]))


def analytic_power(q: tuple[float, float], ns: Sequence[int], alpha: float = 0.05) -> list[float] | None:
    """statsmodels' normal approximation for two proportions (arcsine effect size; None: not installed)."""
    try:
        from statsmodels.stats.power import NormalIndPower
        from statsmodels.stats.proportion import proportion_effectsize
    except ImportError:
        return None
    h = abs(float(proportion_effectsize(q[0], q[1])))
    return [float(NormalIndPower().power(effect_size=h, nobs1=n, alpha=alpha, ratio=1.0,
                                         alternative="two-sided")) for n in ns]


def power_curve(values: dict[str, np.ndarray], ns: Sequence[int], *, kind: str, test: str | None = None,
                replications: int = 500, alpha: float = 0.05, seed: int = 0) -> list[PowerPoint]:
    """The power at each n (module docstring); ``seed`` makes the resamples reproducible."""
    test = test or TESTS[kind][0]
    if test not in TESTS[kind]:
        raise UserError(f"--test {test}: not a test of a {kind} outcome (one of: {', '.join(TESTS[kind])})")
    rng = np.random.default_rng(seed)
    q = effect(values)
    analytic = analytic_power(q, ns, alpha) if kind == "binary" else None
    out = []
    for i, n in enumerate(ns):
        if kind == "binary":
            pw = _binary_power(q, n, replications, test, alpha, rng)
        else:
            pw = _resampled_power(values, n, replications, test, alpha, rng)
        out.append(PowerPoint(n, pw, math.sqrt(pw * (1 - pw) / replications), analytic[i] if analytic else None))
    return out


def smallest_n(curve: Sequence[PowerPoint], target: float) -> int | None:
    """The smallest n of the curve whose power reaches ``target`` (None: none does)."""
    return next((pt.n for pt in curve if pt.power >= target), None)


# --- the pool -----------------------------------------------------------------------------------------------

#: the plan file's kind of a simulated pool
POOL_KIND = "bibr-tui power pool"


def pool_plan(per_method: int, protocol: str, seed: int, model: int, participant_model: dict[str, Any]) -> dict:
    return {"kind": POOL_KIND, "version": 1, "per_method": per_method, "protocol": protocol, "seed": seed,
            "model": model, "participant_model": participant_model}


def pool_batches(plan: dict[str, Any], protocol: Any) -> list:
    """One batch per method: ``per_method`` participants of the protocol in that condition, with the seed
    ``derive(seed, "pool", 1)`` (BIBR) and ``derive(seed, "pool", 2)`` (joint)."""
    from bibr_tui.analysis.replicate import Batch, Run
    from bibr_tui.study.seeds import derive

    missing = [m for m in METHODS if m not in protocol.conditions]
    if missing:
        raise UserError(f"--protocol {plan['protocol']}: has no condition {missing[0]!r} (power compares bibr "
                        "and joint)")
    return [Batch(f"pool-{m}", derive(plan["seed"], "pool", i), (Run(protocol, plan["per_method"], m),))
            for i, m in enumerate(METHODS, 1)]


def simulate_pool(out: Path, plan: dict[str, Any], protocol: Any, noise: Any, *, jobs: int = 1,
                  progress: Any = None) -> list[Path]:
    """The pool's data dirs under ``out``, simulated where not complete (resumable, as replications are)."""
    from bibr_tui.analysis.replicate import prepare_out_dir, run_batches

    prepare_out_dir(out, plan, grows=None)
    batches = pool_batches(plan, protocol)
    run_batches(out, batches, noise, jobs=jobs, progress=progress)
    return [out / b.name for b in batches]


def data_dirs_of(path: Path) -> tuple[list[Path], bool]:
    """The data dirs of ``--from-data PATH`` and whether they are simulated: a replicate out dir (its
    complete replications), a pool dir of power (its two methods), else the dir itself (people)."""
    from bibr_tui.analysis.replicate import KIND, PLAN_FILE, completed, replication_dirs

    if not path.is_dir():
        raise UserError(f"--from-data {path}: no such directory")
    plan_file = path / PLAN_FILE
    if plan_file.exists():
        import json

        try:
            kind = json.loads(plan_file.read_text(encoding="utf-8")).get("kind")
        except (OSError, ValueError, AttributeError):
            kind = None
        if kind == KIND:
            return replication_dirs(path), True
        if kind == POOL_KIND:
            return [path / f"pool-{m}" for m in METHODS if completed(path, f"pool-{m}") is not None], True
    return [path], False


def paper_pool(oc: Outcome) -> dict[str, np.ndarray]:
    """The paper's own participants of a binary figure as the pool: round(value × n / 100) successes of n
    per method, from the percentages and n it prints (a UserError where it prints no such pair)."""
    if oc.kind != "binary":
        raise UserError(f"--from-paper: {oc.figure} is not a share of participants (the paper prints no "
                        "participant's value of it)")
    out = {}
    for m in METHODS:
        side = oc.paper.get(m) or {}
        value, n = side.get("value"), side.get("n")
        if not isinstance(value, (int, float)) or not isinstance(n, int) or n < 2:
            raise UserError(f"--from-paper: the paper prints no {m} share with its n for {oc.figure}")
        k = round(value * n / 100)
        out[m] = np.array([1.0] * k + [0.0] * (n - k))
    return out
