"""The report's statistics: summaries with the paper's ± and the tests between the methods.

The paper's ± throughout: 1.96 × SEM, SEM = sample standard deviation (ddof 1) / √n; a success
percentage's ± is the binomial 1.96 × √(p (1 − p) / n) (kept in the JSON as the paper's), shown with
its 95 % Wilson score interval (:func:`binomial`); Fig. 6: the 95 % t-interval. Tests: Fisher's exact
test (successes), Welch's t-test (means), Mann–Whitney U (survey ratings), the paired t-test (a
participant's two methods, Experiment 1), a linear mixed model with random intercepts for the participant
and for the participant's game, t with the paired test's degrees of freedom (:func:`mixed_model`,
statsmodels' MixedLM, imported only when Table I has episodes), and
Holm's step-down adjustment across the report's tests (:func:`holm`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

#: z of the paper's ± (Table I, Fig. 4, Fig. 5: "1.96× standard error of the mean")
Z95 = 1.96


@dataclass(frozen=True)
class Summary:
    """n, mean and SEM of a set of numbers (None where n is too small)."""

    n: int
    mean: float | None
    sem: float | None

    def to_json(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "sem": self.sem}


@dataclass(frozen=True)
class Estimate:
    """A mean ± half-width: ``interval`` "1.96sem" (the paper's ±) or "t95" (Fig. 6, 95 % t-interval)."""

    n: int
    mean: float | None
    sem: float | None
    half_width: float | None
    interval: str

    def to_json(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "sem": self.sem, "half_width": self.half_width,
                "interval": self.interval}


@dataclass(frozen=True)
class Proportion:
    """A success percentage with the paper's ±, 1.96 × √(p (1 − p) / n) (``half_width``), and its 95 %
    Wilson score interval (``low``, ``high``: what the text shows), all in percent."""

    n: int
    successes: int
    mean: float | None
    sem: float | None
    half_width: float | None
    low: float | None = None
    high: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"n": self.n, "successes": self.successes, "mean": self.mean, "sem": self.sem,
                "half_width": self.half_width, "interval": "1.96binomial",
                "wilson_low": self.low, "wilson_high": self.high}


@dataclass(frozen=True)
class MethodTest:
    """A test between the methods: its name, its statistics (name, value), p (None: not enough data) and
    p_holm, p adjusted by Holm's method across the report's tests (None until :func:`holm` set it)."""

    test: str
    p: float | None = None
    statistics: tuple[tuple[str, float | None], ...] = ()
    p_holm: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"test": self.test, **dict(self.statistics), "p": self.p, "p_holm": self.p_holm}


@dataclass(frozen=True)
class MixedEffect:
    """BIBR − joint from the linear mixed model value ~ 1 + bibr + (1 | participant) + (1 | participant:method),
    fitted by REML (statsmodels' MixedLM): the fixed effect, its 95 % interval and p by the t distribution
    with ``df`` degrees of freedom (:func:`mixed_model`). ``converged`` False: no
    estimate (``note`` says why; the report then shows the participant means' paired t-test alone);
    ``note`` also keeps the optimiser's warnings of a fit that converged."""

    n: int
    participants: int
    estimate: float | None
    low: float | None
    high: float | None
    p: float | None
    converged: bool
    note: str | None = None
    p_holm: float | None = None
    #: degrees of freedom of the t behind ``p``, ``low`` and ``high`` (participants with both methods − 1)
    df: int | None = None

    @property
    def reason(self) -> str | None:
        """Why there is no estimate, in a few words (``note`` without statsmodels' own messages)."""
        return None if self.converged or self.note is None else self.note.split(" (statsmodels: ")[0]

    def to_json(self) -> dict[str, Any]:
        return {"test": "mixed_lm", "n": self.n, "participants": self.participants,
                "bibr_minus_joint": self.estimate, "low": self.low, "high": self.high, "df": self.df, "p": self.p,
                "p_holm": self.p_holm, "converged": self.converged, "note": self.note}


class Running:
    """Count, mean and sample variance of a stream of numbers (Welford), in O(1) memory."""

    __slots__ = ("n", "total", "_mean", "_m2")

    def __init__(self, xs: Iterable[float] = ()):
        self.n = 0
        self.total = 0.0
        self._mean = 0.0
        self._m2 = 0.0
        for x in xs:
            self.add(x)

    def add(self, x: float) -> None:
        x = float(x)
        self.n += 1
        self.total += x
        d = x - self._mean
        self._mean += d / self.n
        self._m2 += d * (x - self._mean)

    @property
    def mean(self) -> float | None:
        return self.total / self.n if self.n else None

    @property
    def sd(self) -> float | None:
        return math.sqrt(max(0.0, self._m2) / (self.n - 1)) if self.n >= 2 else None

    @property
    def sem(self) -> float | None:
        sd = self.sd
        return None if sd is None else sd / math.sqrt(self.n)

    def summary(self) -> Summary:
        return Summary(self.n, self.mean, self.sem)

    def ci(self, kind: str = "1.96sem") -> Estimate:
        """mean ± half-width: kind "1.96sem" (the paper's ±) or "t95" (Fig. 6, 95 % t-interval)."""
        sem = self.sem
        if sem is None:
            half = None
        elif kind == "1.96sem":
            half = Z95 * sem
        else:
            from scipy.stats import t

            half = float(t.ppf(0.975, self.n - 1)) * sem
        return Estimate(self.n, self.mean, sem, half, kind)


def binomial(successes: int, n: int) -> Proportion:
    """A success percentage with the paper's ±, 1.96 × √(p (1 − p) / n), and the 95 % Wilson score
    interval (scipy's ``binomtest(...).proportion_ci(method="wilson")``; never 0 wide at 0 or 100 %)."""
    if n == 0:
        return Proportion(0, 0, None, None, None)
    from scipy.stats import binomtest

    p = successes / n
    se = math.sqrt(p * (1 - p) / n)
    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method="wilson")
    return Proportion(n, successes, 100 * p, 100 * se, 100 * Z95 * se, 100 * float(ci.low), 100 * float(ci.high))


def fisher(a_succ: int, a_n: int, b_succ: int, b_n: int) -> MethodTest:
    if a_n == 0 or b_n == 0:
        return MethodTest("fisher_exact")
    from scipy.stats import fisher_exact

    res = fisher_exact([[a_succ, a_n - a_succ], [b_succ, b_n - b_succ]])
    return MethodTest("fisher_exact", _num(res.pvalue), (("odds_ratio", _num(res.statistic)),))


def welch(a: list[float] | Running, b: list[float] | Running) -> MethodTest:
    """Welch's t-test, from the values or from two :class:`Running` summaries (the same test)."""
    a = a if isinstance(a, Running) else Running(a)
    b = b if isinstance(b, Running) else Running(b)
    if a.n < 2 or b.n < 2:
        return MethodTest("welch_t")
    if a.sd == 0 and b.sd == 0:
        return MethodTest("welch_t", None, (("t", None),))
    from scipy.stats import ttest_ind_from_stats

    res = ttest_ind_from_stats(a.mean, a.sd, a.n, b.mean, b.sd, b.n, equal_var=False)
    return MethodTest("welch_t", _num(res.pvalue), (("t", _num(res.statistic)),))


def paired_t(a: list[float], b: list[float]) -> MethodTest:
    """The paired t-test of ``a[i]`` against ``b[i]`` (one participant's two methods), scipy's ttest_rel."""
    if len(a) != len(b):
        raise ValueError("paired_t: the two lists pair up one to one")
    if len(a) < 2:
        return MethodTest("paired_t")
    if len({x - y for x, y in zip(a, b, strict=True)}) == 1:  # no spread of the differences: no t
        return MethodTest("paired_t", None, (("t", None),))
    from scipy.stats import ttest_rel

    res = ttest_rel(a, b)
    return MethodTest("paired_t", _num(res.pvalue), (("t", _num(res.statistic)),))


def holm(ps: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjustment of the p-values ``ps`` (None: no test, left out of the family and
    kept None): the i-th smallest of m becomes max over j <= i of min(1, (m − j + 1) · p_(j))."""
    order = sorted((p, i) for i, p in enumerate(ps) if p is not None)
    m = len(order)
    out: list[float | None] = [None] * len(ps)
    running = 0.0
    for rank, (p, i) in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out


def mixed_model(values: Sequence[float], participants: Sequence[str], bibr: Sequence[bool]) -> MixedEffect:
    """BIBR − joint by a linear mixed model of every episode's value (:class:`MixedEffect`): a random
    intercept per participant and one per participant × method (the participant's game), REML. The
    second term is what a test of the method needs: without it the method's effect is taken to be the
    same for every participant and each of a game's 30 demonstrations counts as independent evidence of it
    (a p of 1e-20 where the paired t-test of the same 7 people gives 1e-4). The estimate's p and 95 %
    interval use the t distribution with (participants with both methods − 1) degrees of freedom, the
    paired t-test's, not statsmodels' normal Wald z (far too narrow with 7 participants); in a balanced
    design the test is then the paired t-test of the participants' means. Not fitted (``converged``
    False, ``note`` why) with fewer than 2 participants with both methods, a method without values, no
    spread, a singular fit, or an optimiser that does not converge."""
    n, groups = len(values), len(set(participants))
    paired = len({p for p, b in zip(participants, bibr, strict=True) if b}
                 & {p for p, b in zip(participants, bibr, strict=True) if not b})
    if groups < 2 or all(bibr) or not any(bibr) or paired < 2 or len(set(values)) < 2:
        why = "fewer than 2 participants" if groups < 2 else "one method only" if all(bibr) or not any(bibr) \
            else "fewer than 2 participants with both methods" if paired < 2 else "no spread in the values"
        return MixedEffect(n, groups, None, None, None, None, False, why)
    import warnings

    import numpy as np

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fit = _mixed_fit(np.asarray(values, dtype=float), list(participants), np.asarray(bibr, dtype=float))
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
            return MixedEffect(n, groups, None, None, None, None, False, f"not fitted (statsmodels: {exc})", df=paired - 1)
    said = "; ".join(sorted({str(w.message).splitlines()[0] for w in caught})) or None
    est, se = _num(fit.fe_params[1]), _num(fit.bse_fe[1])
    if not fit.converged or est is None or not se:
        return MixedEffect(n, groups, None, None, None, None, False,
                           "did not converge" + (f" (statsmodels: {said})" if said else ""), df=paired - 1)
    from scipy.stats import t

    df = paired - 1
    half = float(t.ppf(0.975, df)) * se
    p = float(2 * t.sf(abs(est / se), df))
    return MixedEffect(n, groups, est, est - half, est + half, p, True, said, df=df)


def _mixed_fit(y, participants: list[str], bibr):
    """statsmodels' MixedLM of y ~ 1 + bibr, groups = participant, a random intercept (exog_re) and a
    variance component of the participant's two games (an indicator column per method, one variance),
    the same model as ``smf.mixedlm("y ~ bibr", data, groups="participant", re_formula="1",
    vc_formula={"game": "0 + C(bibr)"})``; fitted by Nelder–Mead first (statsmodels' default BFGS stops
    short of the REML optimum on these data, e.g. Table I's bumps of 7 simulated participants), then L-BFGS."""
    import numpy as np
    from statsmodels.regression.mixed_linear_model import MixedLM, VCSpec

    n = len(y)
    rows: dict[str, list[int]] = {}
    for i, pid in enumerate(participants):
        rows.setdefault(pid, []).append(i)
    games = np.column_stack([bibr, 1.0 - bibr])
    order = sorted(rows)  # VCSpec: the groups in sorted order, each its rows in the data's order
    vc = VCSpec(["game"], [[["bibr", "joint"]] * len(order)], [[games[rows[pid]] for pid in order]])
    exog = np.column_stack([np.ones(n), bibr])
    model = MixedLM(y, exog, groups=participants, exog_re=np.ones((n, 1)), exog_vc=vc)
    return model.fit(reml=True, method=["nm", "lbfgs"])


def mann_whitney(a: list[float], b: list[float]) -> MethodTest:
    if not a or not b:
        return MethodTest("mann_whitney_u")
    from scipy.stats import mannwhitneyu

    res = mannwhitneyu(a, b, alternative="two-sided")
    return MethodTest("mann_whitney_u", _num(res.pvalue), (("u", _num(res.statistic)),))


def _num(x: Any) -> float | None:
    """A statistic for the JSON: None when it is not a finite number (RFC 8259 has no NaN or infinity;
    Fisher's odds ratio is infinite whenever one off-diagonal cell of the table is 0)."""
    x = float(x)
    return x if math.isfinite(x) else None

