"""The participant level: every figure with each participant's mean first, then compared between methods.

The paper pools episodes (Table I: 210 demonstrations and 42 rollouts of 7 people) and games; the unit of
randomisation is the participant. Beside each pooled figure the report gives:

- per method, the mean over participants of each participant's own mean (n = participants), with the
  95 % t-interval (n − 1 degrees of freedom); a success share that is 0 or 100 % for every participant
  (one game each) is a count of participants, with its Wilson interval;
- the test between the methods on the participant means: Experiment 1 (each person played both) the
  paired t-test over the participants with both methods; Experiment 2 (each person one method) the
  pooled figure's test on the participant means (Welch; Mann–Whitney for the ratings; Fisher's exact
  test for a success share that is 0 or 100 % for every participant, else Welch);
- for Table I's pooled rows, a linear mixed model of every episode's value with random intercepts of the
  participant and of the participant's game (participant × method), t on the paired test's degrees of
  freedom (:func:`~bibr_tui.report.stats.mixed_model`).

A participant is an id (letter case aside, as :class:`~bibr_tui.report.sums.People`); an id with several
sessions contributes one mean over all of them. Memory: per participant a few running sums, and for the
mixed models Table I's episode values (one number and its participant per episode of the pilot games).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from bibr_tui.report.compute import FactorialGame, PilotGame
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import (
    Estimate,
    MethodTest,
    MixedEffect,
    Proportion,
    Running,
    binomial,
    fisher,
    mann_whitney,
    mixed_model,
    paired_t,
    welch,
)

#: Table I's figures at the participant level (``demonstrations.`` / ``rollouts.`` + the metric)
PILOT_FIGURES = ("demonstrations.steps", "demonstrations.turns", "demonstrations.bumps", "rollouts.success_percent",
                 "rollouts.success_rate", "rollouts.steps", "rollouts.turns", "rollouts.bumps")
#: Fig. 3-7's figures at the participant level (the keys of ``factorial.<map>.tests``, and time per demonstration)
FACTORIAL_FIGURES = ("first_full_round_success", "final_success", "steps", "turns", "difficulty", "coverage",
                     "time_first_full_round", "time_per_demonstration")
#: figures that are percentages of 0/100 values (a success share)
SHARES = ("rollouts.success_percent", "first_full_round_success", "final_success")


@dataclass(frozen=True)
class ParticipantFigure:
    """One figure at the participant level: per method the participants' means summarised, the test
    between the methods on them, and for Table I's rows the mixed model."""

    methods: Mapping[str, Estimate | Proportion]
    test: MethodTest
    mixed: MixedEffect | None = None

    def to_json(self) -> dict[str, Any]:
        out = {**{m: est.to_json() for m, est in self.methods.items()}, "test": self.test.to_json()}
        if self.mixed is not None:
            out["mixed_model"] = self.mixed.to_json()
        return out


def _json(figures: Mapping[str, ParticipantFigure]) -> dict[str, Any]:
    return {k: v.to_json() for k, v in figures.items()}


def participants_json(figures: Mapping[str, ParticipantFigure]) -> dict[str, Any]:
    """``participant_level`` of the JSON: the unit named, then each figure."""
    return {"unit": "participant", **_json(figures)}


class PersonValues:
    """Per participant id, per figure, the running mean of that participant's values."""

    def __init__(self) -> None:
        self.ids: dict[str, dict[str, Running]] = {}

    def add(self, pid: str, figure: str, value: float) -> None:
        self.ids.setdefault(pid, {}).setdefault(figure, Running()).add(value)

    def means(self, figure: str) -> dict[str, float]:
        return {pid: figs[figure].mean for pid, figs in self.ids.items() if figure in figs}


def _is_share(figure: str, values: Iterable[float]) -> bool:
    return figure in SHARES and all(v in (0.0, 100.0) for v in values)


def summarise(figure: str, values: list[float]) -> Estimate | Proportion:
    """The participants' means of one method: a count with its Wilson interval when every participant's
    share is 0 or 100 %, else mean ± the 95 % t-interval over participants."""
    if _is_share(figure, values):
        return binomial(sum(v == 100.0 for v in values), len(values))
    return Running(values).ci("t95")


def pid_of(participant_id: Any) -> str:
    """A participant's key (letter case aside: P1 and p1 are one person, as participants.same_id)."""
    return str(participant_id).lower()


class PilotPeople:
    """Experiment 1 per participant and method, and every episode's value with its participant (for
    the mixed models); bumps both as recorded and per hit (``bumps_hit``), as Table I chooses."""

    def __init__(self) -> None:
        self.people = {m: PersonValues() for m in METHODS}
        self.episodes: dict[str, list[tuple[str, bool, float]]] = {}

    def _add(self, pid: str, method: str, figure: str, value: float) -> None:
        self.people[method].add(pid, figure, value)
        self.episodes.setdefault(figure, []).append((pid, method == "bibr", float(value)))

    def add(self, pid: str, g: PilotGame) -> None:
        m = g.method
        for steps, turns, bumps in g.demonstrations:
            for k, v in (("steps", steps), ("turns", turns), ("bumps", bumps)):
                self._add(pid, m, "demonstrations." + k, v)
        for v in g.demonstration_hits:
            self._add(pid, m, "demonstrations.bumps_hit", v)
        for ok, rate, steps, turns, bumps in g.rollouts:
            for k, v in (("success_percent", 100.0 * ok), ("success_rate", rate), ("steps", steps),
                         ("turns", turns), ("bumps", bumps)):
                self._add(pid, m, "rollouts." + k, v)
        for v in g.rollout_hits:
            self._add(pid, m, "rollouts.bumps_hit", v)

    def result(self, per_hit: bool) -> dict[str, ParticipantFigure]:
        out = {}
        for fig in PILOT_FIGURES:
            src = fig + "_hit" if per_hit and fig.endswith(".bumps") else fig
            b, j = self.people["bibr"].means(src), self.people["joint"].means(src)
            both = sorted(b.keys() & j.keys())
            eps = self.episodes.get(src, [])
            mixed = mixed_model([v for *_, v in eps], [p for p, *_ in eps], [x for _, x, _ in eps])
            out[fig] = ParticipantFigure({"bibr": Running(b.values()).ci("t95"), "joint": Running(j.values()).ci("t95")},
                                         paired_t([b[p] for p in both], [j[p] for p in both]), mixed)
        return out


def factorial_values(g: FactorialGame) -> dict[str, float]:
    """What one game adds to each figure of Fig. 3-7 (a figure the game has no value for is absent)."""
    vals = {"first_full_round_success": 100.0 * g.first_full_round_success, "final_success": 100.0 * g.final_success,
            "steps": g.steps, "turns": g.turns, "difficulty": g.rating,
            "coverage": None if g.coverage is None else 100.0 * g.coverage,
            "time_first_full_round": g.times.first_full_round,
            "time_per_demonstration": (sum(g.times.demonstrations) / len(g.times.demonstrations)
                                       if g.times.demonstrations else None)}
    return {k: float(v) for k, v in vals.items() if v is not None}


def _between_test(figure: str, b: list[float], j: list[float]) -> MethodTest:
    if figure == "difficulty":
        return mann_whitney(b, j)
    if _is_share(figure, b + j):
        return fisher(sum(v == 100.0 for v in b), len(b), sum(v == 100.0 for v in j), len(j))
    return welch(b, j)


def factorial_result(people: Mapping[str, PersonValues]) -> dict[str, ParticipantFigure]:
    """Fig. 3-7 of one map at the participant level (``people``: per method, a method nobody played absent)."""
    out = {}
    for fig in FACTORIAL_FIGURES:
        means = {m: list((people[m].means(fig) if m in people else {}).values()) for m in METHODS}
        out[fig] = ParticipantFigure({m: summarise(fig, means[m]) for m in METHODS},
                                     _between_test(fig, means["bibr"], means["joint"]))
    return out
