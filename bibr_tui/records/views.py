"""Typed views of a session record: the readers' one way into it (docs/data-format.md).

A record as :func:`bibr_tui.records.read.read_session` (or ``iter_session_sources``) hands it out
is checked (:func:`~bibr_tui.records.read.check_record`) and upgraded to the current shape
(:func:`~bibr_tui.records.read.upgrade`: every session and every game has its motion model, also a
version-1 file), so nothing here, and no reader, knows about older versions. Wrap it once::

    from bibr_tui.records.views import SessionRecord

    s = SessionRecord.of(rec)                  # rec: the dict read_session returned
    s.session_id, s.condition, s.finished      # the session's fields, None where not recorded
    s.settings.motion.name                     # "pixels" | "cells", always there
    s.settings.tick_ms                         # None when the file does not say
    for g in s.games:                          # g.number: 1-based, in the order played
        g.motion.units, g.motion.xy(position)  # "px" | "cell"; (x, y) of a recorded position
        g.n_blocks, g.blocks                   # 2 (3 or 4 in schema 3), range(n_blocks): every per-block
                                               # list of the game (positions, metrics, …) has n_blocks values
        for r in g.rounds:
            for e in r.episodes:               # its demonstrations 1 … n, then its rollout n + 1
                e.kind, e.number, e.attempt, e.metrics.steps, e.ticks
                s.tick_ms(g, e)                # the one tick period (below)

Speed: the views are built for the session, its games, rounds and episodes (a few hundred small
objects for a factorial session), never per tick. A pixel-world episode has thousands of ticks and
the report reads hundreds of sessions, so an episode's ``ticks`` (and ``keys``, ``stalls``) stay
the record's own JSON lists, typed as :class:`TickJSON` (a ``TypedDict``: no object is made per
tick, and a tick reads as fast as the dict it is). Every value is the recorded one, never
converted (a ``t_ms`` of ``100`` stays an ``int``: the export writes what the file holds). The
views hold no references back up (an episode knows its game and round by number), so a record and
its views stay a tree that reference counting frees (:func:`~bibr_tui.records.read.gc_paused`).

The tick period of an episode (:meth:`SessionRecord.tick_ms`): its own ``tick_ms`` (demonstrations
record it), else the session's ``settings.tick_ms``, else the tick its game's motion model is meant
for (:attr:`bibr_tui.world.motion.Motion.tick_ms`: 20 ms pixels, 100 ms cells).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

from bibr_tui.world.motion import get_motion

Position = list[int]  # [x, y] (pixels) or [row, col] (cells), as recorded
Pair = list[Any]  # [agent 0, agent 1, …]: one value per block, in block order (2-4 blocks)


class TickJSON(TypedDict):
    """One tick of an episode, as recorded (docs/data-format.md, ``ticks``)."""

    t_ms: float
    positions: list[Position]
    actions: list[str | None]
    controllers: list[str]
    bumped: list[bool]
    blocked: list[bool]


class KeyJSON(TypedDict, total=False):
    """One key press of a demonstration's key log; ``outcome`` is missing in older logs, ``block`` (the
    block the key steered, or None) in two-block games, where the key map says it."""

    t_ms: float
    key: str
    outcome: str
    block: int | None


class StallJSON(TypedDict):
    t_ms: float
    length_ms: float


class TrainingJSON(TypedDict):
    agent: int
    random_state: int
    rows: int
    classes: list[str]


_UNITS = {"pixels": "px", "cells": "cell"}


@dataclass(frozen=True, slots=True)
class MotionRecord:
    """A recorded motion model (``settings`` or ``game.motion``): its name, constants and axes."""

    name: str
    cell_px: int
    step_px: int
    block_px: int
    #: what a recorded position's two numbers are: ``("x", "y")`` or ``("row", "col")``
    position_axes: tuple[str, ...]

    @classmethod
    def of(cls, m: dict[str, Any]) -> MotionRecord:
        return cls(m["motion"], m["cell_px"], m["step_px"], m["block_px"], tuple(m["position_axes"]))

    @property
    def units(self) -> str:
        """The positions' units as the export's tables name them: ``px`` or ``cell``."""
        return _UNITS.get(self.name, self.name)

    @property
    def model_tick_ms(self) -> float:
        """The tick period the motion model is meant for (a session may have recorded another)."""
        return get_motion(self.name).tick_ms

    def xy(self, position: Position | tuple[int, int]) -> tuple[int, int]:
        """``(x, y)`` of a recorded position: x to the right, y down (a cells ``[row, col]``: ``(col, row)``)."""
        if self.position_axes == ("row", "col"):
            return position[1], position[0]
        if self.position_axes == ("x", "y"):
            return position[0], position[1]
        raise ValueError(f"unknown position_axes {list(self.position_axes)!r}")


@dataclass(frozen=True, slots=True)
class SettingsRecord:
    """A session's ``settings``: the ones the readers use, None where the file does not say; ``raw``
    has them all (``noise``, ``bibr_first``, … as recorded)."""

    motion: MotionRecord
    tick_ms: float | None
    demos_per_round: int | None
    max_rounds: int | None
    n_estimators: int | None
    time_limit_s: float | None
    stop_on_success: bool | None
    aggregate_rounds: bool | None
    horizon_per_free_cell: int | None
    raw: dict[str, Any]

    @classmethod
    def of(cls, st: dict[str, Any]) -> SettingsRecord:
        g = st.get
        return cls(MotionRecord.of(st), g("tick_ms"), g("demos_per_round"), g("max_rounds"), g("n_estimators"),
                   g("time_limit_s"), g("stop_on_success"), g("aggregate_rounds"), g("horizon_per_free_cell"), st)


@dataclass(frozen=True, slots=True)
class MetricsRecord:
    """An episode's counters per agent (paper §V-A, Table I), as recorded: one per block, in block order."""

    steps: tuple[int, ...]
    turns: tuple[int, ...]
    bumps: tuple[int, ...]
    collisions: tuple[int, ...]

    @classmethod
    def of(cls, m: dict[str, list[int]]) -> MetricsRecord:
        return cls(tuple(m["steps"]), tuple(m["turns"]), tuple(m["bumps"]), tuple(m["collisions"]))


@dataclass(frozen=True, slots=True)
class EpisodeRecord:
    """A demonstration or a rollout. ``number``: its place in the round (demonstrations 1 … n, the
    rollout n + 1: how replay and the export's tables number episodes); ``attempt``: a
    demonstration's number, 1 for the rollout. The fields of the other kind are None (a rollout has
    no ``keys``, a demonstration no ``success``)."""

    game: int
    round: int
    number: int
    attempt: int
    kind: str
    status: str
    start_positions: list[Position]
    final_positions: list[Position]
    ticks: list[TickJSON]
    metrics: MetricsRecord
    stalls: list[StallJSON]
    tick_ms: float | None
    late_ticks: int | None
    loop_start: int | None
    transport: str | None
    # demonstrations only
    keys: list[KeyJSON] | None
    # rollouts only
    success: bool | None
    success_rate: float | None
    horizon: int | None
    end_reason: str | None
    raw: dict[str, Any]
    #: how ``metrics.bumps`` counts: "tick" or "hit" (bibr_tui.world.episode.BUMP_COUNTS)
    bump_count: str = "tick"

    @classmethod
    def of(cls, e: dict[str, Any], game: int, round: int, number: int, attempt: int) -> EpisodeRecord:
        g = e.get
        demo = e["kind"] == "demonstration"
        return cls(game, round, number, attempt, e["kind"], e["status"], e["start_positions"], e["final_positions"],
                   e["ticks"], MetricsRecord.of(e["metrics"]), g("stalls") or [], g("tick_ms"), g("late_ticks"),
                   g("loop_start"), g("transport"), e["keys"] if demo else None,
                   None if demo else g("success"), None if demo else g("success_rate"),
                   None if demo else g("horizon"), None if demo else g("end_reason"), e, g("bump_count") or "tick")

    @property
    def is_rollout(self) -> bool:
        return self.kind == "rollout"

    @property
    def duration_ms(self) -> float | None:
        """The last tick's recorded ``t_ms`` (None without ticks)."""
        return self.ticks[-1]["t_ms"] if self.ticks else None


@dataclass(frozen=True, slots=True)
class RoundRecord:
    game: int
    index: int
    demonstrated_agents: tuple[int, ...]
    demonstrations: tuple[EpisodeRecord, ...]
    rollout: EpisodeRecord | None
    training: tuple[TrainingJSON, ...]
    raw: dict[str, Any]

    @classmethod
    def of(cls, r: dict[str, Any], game: int) -> RoundRecord:
        idx = r["index"]
        demos = tuple(EpisodeRecord.of(d, game, idx, k, k) for k, d in enumerate(r["demonstrations"], 1))
        ro = r["rollout"]
        rollout = EpisodeRecord.of(ro, game, idx, len(demos) + 1, 1) if ro else None
        return cls(game, idx, tuple(r["demonstrated_agents"]), demos, rollout, tuple(r.get("training") or ()), r)

    @property
    def episodes(self) -> tuple[EpisodeRecord, ...]:
        """Its demonstrations in order, then its rollout (if it has one yet)."""
        return self.demonstrations if self.rollout is None else (*self.demonstrations, self.rollout)


@dataclass(frozen=True, slots=True)
class GameRecord:
    number: int  # 1-based, in the order played
    label: str
    map: str
    map_sha256: str
    map_rows: list[str]
    method: str
    practice: bool
    status: str
    motion: MotionRecord
    rounds: tuple[RoundRecord, ...]
    first_agent: int | None
    untrained: str | None
    raw: dict[str, Any]
    #: the game's blocks: 2, or 3 or 4 (schema version 3's ``n_blocks``; absent: 2)
    n_blocks: int = 2

    @classmethod
    def of(cls, g: dict[str, Any], number: int) -> GameRecord:
        return cls(number, g["label"], g["map"], g["map_sha256"], g["map_rows"], g["method"], g["practice"],
                   g["status"], MotionRecord.of(g["motion"]), tuple(RoundRecord.of(r, number) for r in g["rounds"]),
                   g.get("first_agent"), g.get("untrained"), g, g.get("n_blocks", 2))

    @property
    def blocks(self) -> range:
        """The blocks' numbers, ``range(n_blocks)``."""
        return range(self.n_blocks)

    def episodes(self) -> list[EpisodeRecord]:
        return [e for r in self.rounds for e in r.episodes]


@dataclass(frozen=True, slots=True)
class SurveyRecord:
    ratings: dict[str, int]
    comments: dict[str, str]


@dataclass(frozen=True, slots=True)
class SessionRecord:
    """A whole session record (module docstring). ``schema_version`` is the file's own (1 for a
    file written before motion models, read in the current shape)."""

    schema_version: int
    session_id: str
    participant_id: str
    simulated: bool
    protocol: str
    condition: str
    seed: int | None
    app_version: str | None
    started_at: str | None
    finished_at: str | None
    protocol_source: Any
    assignment: Any
    settings: SettingsRecord
    games: tuple[GameRecord, ...]
    survey: SurveyRecord | None
    stopped_by: str | None
    stops: list[dict[str, str]]
    moves: list[dict[str, str]]
    raw: dict[str, Any]

    @classmethod
    def of(cls, rec: dict[str, Any]) -> SessionRecord:
        """The views of a record as the readers of :mod:`bibr_tui.records.read` hand it out (checked
        and upgraded); a record that is not raises ``KeyError``."""
        g = rec.get
        sv = rec["survey"] if isinstance(rec.get("survey"), dict) else None
        survey = SurveyRecord(sv.get("ratings") or {}, sv.get("comments") or {}) if sv is not None else None
        return cls(rec["schema_version"], rec["session_id"], rec["participant_id"], rec["simulated"], rec["protocol"],
                   rec["condition"], g("seed"), g("app_version"), g("started_at"), g("finished_at"),
                   g("protocol_source"), g("assignment"), SettingsRecord.of(rec["settings"]),
                   tuple(GameRecord.of(game, k) for k, game in enumerate(rec["games"], 1)), survey,
                   g("stopped_by"), g("stops") or [], g("moves") or [], rec)

    @property
    def finished(self) -> bool:
        return bool(self.finished_at)

    def tick_ms(self, game: GameRecord | None = None, episode: EpisodeRecord | None = None) -> float:
        """The tick period (ms) of ``episode`` of ``game`` (module docstring): the episode's own, else
        the session's, else that of the game's motion model (no game: the session's)."""
        if episode is not None and episode.tick_ms is not None:
            return float(episode.tick_ms)
        if self.settings.tick_ms is not None:
            return float(self.settings.tick_ms)
        return (game.motion if game is not None else self.settings.motion).model_tick_ms

    def episodes(self) -> list[EpisodeRecord]:
        """Every episode, in the order recorded (per game, per round: demonstrations, then the rollout)."""
        return [e for g in self.games for e in g.episodes()]
