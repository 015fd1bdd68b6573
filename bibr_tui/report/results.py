"""The report's results: frozen dataclasses, each with ``to_json()`` for the JSON output.

:class:`Report` holds them all: :class:`Included` and :class:`Exclusions` (what was read and what
left out), :class:`Participants` (§V-B), :class:`Pilot` (Table I: a :class:`PilotMethod` per method)
and per map a :class:`FactorialMap` (Fig. 3–7: a :class:`FactorialMethod` per method), each method
with its demonstration :class:`Times`. The paper's figures beside them are not part of the report:
:func:`bibr_tui.report.paper.paper_rows` computes them from it, and the renderers take both.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from bibr_tui.records.read import SourcesSummary
from bibr_tui.report.geometry import MapCell
from bibr_tui.report.stats import Estimate, MethodTest, Proportion, Summary, binomial

if TYPE_CHECKING:
    from bibr_tui.report.levels import ParticipantFigure


def _json_map(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v.to_json() for k, v in d.items()}


@dataclass(frozen=True)
class Times:
    """Active demonstration time (seconds): per demonstration, per round, to the first full round, per game."""

    per_demonstration: Estimate
    per_round: Estimate
    first_full_round: Estimate
    per_game: Estimate

    KEYS = ("per_demonstration", "per_round", "first_full_round", "per_game")

    def to_json(self) -> dict[str, Any]:
        return {k: getattr(self, k).to_json() for k in self.KEYS}


@dataclass(frozen=True)
class PilotMethod:
    """One method of Table I: complete demonstrations and rollouts, each metric mean ± 1.96 SEM."""

    subjects: int
    demonstrations: int
    demonstration_metrics: Mapping[str, Estimate]
    rollouts: int
    success_percent: Proportion
    rollout_metrics: Mapping[str, Estimate]
    time: Times

    def to_json(self) -> dict[str, Any]:
        return {
            "subjects": self.subjects,
            "demonstrations": {"count": self.demonstrations, **_json_map(self.demonstration_metrics)},
            "rollouts": {"count": self.rollouts, "success_percent": self.success_percent.to_json(),
                         **_json_map(self.rollout_metrics)},
            "time": self.time.to_json(),
        }


@dataclass(frozen=True)
class BumpCount:
    """How Table I's bumps are counted. ``games``: the games with episodes in Table I by how they were
    recorded, "tick" (every tick a block pushes on a wall: a game with any episode counted so) and
    "hit" (a run of refused moves with one heading counts once, the paper's "when the agents hit the
    wall"). ``used``: their count when all games share it; "hit" when they mix, the games recorded
    per tick recounted per hit from their per-tick flags (``recounted``); None without games."""

    games: Mapping[str, int]

    @property
    def used(self) -> str | None:
        if self.games["hit"]:
            return "hit"
        return "tick" if self.games["tick"] else None

    @property
    def recounted(self) -> int:
        """Games recorded per tick whose bumps the report gives per hit."""
        return self.games["tick"] if self.used == "hit" else 0

    def to_json(self) -> dict[str, Any]:
        return {"used": self.used, "games": dict(self.games), "recounted_per_hit": self.recounted}


@dataclass(frozen=True)
class Pilot:
    """Table I: both methods and the tests between them, and how its bumps are counted."""

    methods: Mapping[str, PilotMethod]
    demonstration_tests: Mapping[str, MethodTest]
    rollout_tests: Mapping[str, MethodTest]
    bump_count: BumpCount
    #: Table I at the participant level (:mod:`.levels`: ``demonstrations.steps``, ``rollouts.success_percent``, ...)
    participant_level: Mapping[str, ParticipantFigure] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        from bibr_tui.report.levels import participants_json

        return {**_json_map(self.methods),
                "tests": {"demonstrations": _json_map(self.demonstration_tests),
                          "rollouts": _json_map(self.rollout_tests)},
                "bump_count": self.bump_count.to_json(),
                "participant_level": participants_json(self.participant_level)}


@dataclass(frozen=True)
class Coverage:
    """Fig. 7: the share of the allowable positions visited, pooled (and per subject)."""

    pooled: float | None
    per_subject: Summary
    visited_positions: int
    allowable_positions: int | None
    units: str | None
    demonstrations: int

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "per_subject": self.per_subject.to_json()}


@dataclass(frozen=True)
class FactorialMethod:
    """One map × method of Experiment 2 (Fig. 3–7)."""

    subjects: int
    first_full_round: int
    first_full_round_successes: int
    final_successes: int
    steps: Estimate
    turns: Estimate
    difficulty: Estimate
    coverage: Coverage
    time: Times

    @property
    def first_full_round_success_percent(self) -> Proportion:
        """Fig. 3: the subjects whose policy succeeded after the first full round, in percent."""
        return binomial(self.first_full_round_successes, self.subjects)

    @property
    def final_success_percent(self) -> Proportion:
        """Fig. 3: the subjects whose policy succeeded by the last round, in percent."""
        return binomial(self.final_successes, self.subjects)

    def to_json(self) -> dict[str, Any]:
        n = self.subjects
        return {
            "subjects": n,
            "first_full_round": self.first_full_round,
            "first_full_round_success": (self.first_full_round_successes / n) if n else None,
            "first_full_round_successes": self.first_full_round_successes,
            "first_full_round_success_percent": self.first_full_round_success_percent.to_json(),
            "final_success": (self.final_successes / n) if n else None,
            "final_successes": self.final_successes,
            "final_success_percent": self.final_success_percent.to_json(),
            "steps": self.steps.to_json(),
            "turns": self.turns.to_json(),
            "difficulty": self.difficulty.to_json(),
            "coverage": self.coverage.to_json(),
            "time": self.time.to_json(),
        }


@dataclass(frozen=True)
class FactorialMap:
    """Fig. 3–7 of one map: both methods and the tests between them."""

    methods: Mapping[str, FactorialMethod]
    tests: Mapping[str, MethodTest]
    #: Fig. 3-7 at the participant level (:mod:`.levels`: the keys of ``tests`` and ``time_per_demonstration``)
    participant_level: Mapping[str, ParticipantFigure] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        from bibr_tui.report.levels import participants_json

        return {**_json_map(self.methods), "tests": _json_map(self.tests),
                "participant_level": participants_json(self.participant_level)}


@dataclass(frozen=True)
class Participants:
    """Who took part (§V-B), the ultimate failure rate (§V-C-1) and the session length."""

    pilot: Mapping[str, int]
    started: Mapping[str, int]
    completed: Mapping[str, int]
    ultimate_failure: Mapping[str, Proportion]
    ultimate_failure_test: MethodTest
    minutes: Estimate
    #: participant ids with more than one session, each with its session ids (oldest first)
    repeated: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def to_json(self) -> dict[str, Any]:
        out = {"pilot": dict(self.pilot), "started": dict(self.started), "completed": dict(self.completed),
               "ultimate_failure": _json_map(self.ultimate_failure),
               "ultimate_failure_test": self.ultimate_failure_test.to_json(),
               "minutes": self.minutes.to_json()}
        if self.repeated:  # (only then: the report of a data dir without repeats is as it was)
            out["repeated"] = [{"participant_id": pid, "sessions": list(sids)} for pid, sids in self.repeated]
        return out


@dataclass(frozen=True)
class Included:
    """What the figures were computed from: the sessions of each experiment, of one motion model."""

    within_sessions: int
    between_sessions: int
    simulated_included: bool
    motion: str

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Exclusions:
    """What was left out, counted."""

    unreadable: int = 0
    simulated_sessions: int = 0
    unfinished_sessions: int = 0
    play_sessions: int = 0
    other_motion_sessions: int = 0
    practice_games: int = 0
    games_not_finished: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    def counts(self) -> list[tuple[str, int]]:
        """``(key, count)`` of every kind of thing left out, in the order of the fields."""
        return list(asdict(self).items())


@dataclass(frozen=True)
class Report:
    """The whole report. ``heat`` (per map × method: map cell → heat) and ``maps`` (the rows of each
    map) are what the text's heat maps draw; they are not part of the JSON."""

    included: Included
    excluded: Exclusions
    unreadable: tuple[tuple[str, str], ...]
    participants: Participants
    pilot: Pilot
    factorial: Mapping[str, FactorialMap]
    sources: SourcesSummary | None = None
    heat: Mapping[str, Mapping[str, Mapping[MapCell, float]]] = field(default_factory=dict)
    maps: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: the games taught by groups (report/multilateral.py; None without any: not in the JSON then)
    multilateral: Any = None

    def to_json(self) -> dict[str, Any]:
        out = {
            "included": self.included.to_json(),
            "excluded": self.excluded.to_json(),
            "unreadable": [{"path": p, "reason": why} for p, why in self.unreadable],
            "participants": self.participants.to_json(),
            "pilot": self.pilot.to_json(),
            "factorial": _json_map(self.factorial),
        }
        if self.sources is not None:
            out["sources"] = self.sources.to_json()
        return out

