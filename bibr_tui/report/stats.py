"""The report's statistics: summaries with the paper's ± and the tests between the methods.

The paper's ± throughout: 1.96 × SEM, SEM = sample standard deviation (ddof 1) / √n; a success
percentage's ± is the binomial 1.96 × √(p (1 − p) / n); Fig. 6: the 95 % t-interval. Tests:
Fisher's exact test (successes), Welch's t-test (means), Mann–Whitney U (survey ratings).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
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
    """A success percentage with the paper's ±: 1.96 × √(p (1 − p) / n), in percent."""

    n: int
    successes: int
    mean: float | None
    sem: float | None
    half_width: float | None

    def to_json(self) -> dict[str, Any]:
        return {"n": self.n, "successes": self.successes, "mean": self.mean, "sem": self.sem,
                "half_width": self.half_width, "interval": "1.96binomial"}


@dataclass(frozen=True)
class MethodTest:
    """A test between the methods: its name, its statistics (name, value) and p (None: not enough data)."""

    test: str
    p: float | None = None
    statistics: tuple[tuple[str, float | None], ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {"test": self.test, **dict(self.statistics), "p": self.p}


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
    """A success percentage with the paper's ±: 1.96 × √(p (1 − p) / n), in percent."""
    if n == 0:
        return Proportion(0, 0, None, None, None)
    p = successes / n
    se = math.sqrt(p * (1 - p) / n)
    return Proportion(n, successes, 100 * p, 100 * se, 100 * Z95 * se)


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

