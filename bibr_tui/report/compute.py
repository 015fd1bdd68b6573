"""Compute: what one game and one session add to the report, worked out whole.

:func:`session_figures` turns a session record (as :func:`bibr_tui.records.read.read_session`
checked and upgraded it, through its typed views :class:`~bibr_tui.records.views.SessionRecord`) into
:class:`SessionFigures`: what it leaves out, what it counts, and per game what the
game adds: a :class:`PilotGame` (Experiment 1, Table I) or a :class:`FactorialGame` (Experiment 2,
Fig. 3–7), each with its :class:`GameTimes`. Nothing is added anywhere until the whole session is
worked out, so a record that breaks half-way changes no figure (:mod:`.build` adds them up).

- an episode's steps / turns / bumps: the mean over the agents the person drove (demonstrations:
  the demonstrated agent(s); rollouts: both agents);
- Fig. 3: a subject's game succeeds *after the first full round* when a rollout of round ≤ 1
  (joint) or ≤ 2 (BIBR: both agents taught once) succeeded, and *by the last round* when any of its
  rollouts succeeded;
- Fig. 4/5: steps / turns of each succeeding game's last successful rollout;
- Fig. 7: the allowable positions the demonstrated block(s) of the complete demonstrations visited
  (never the block the computer drives in BIBR);
- demonstration time: a demonstration's active time is its last tick's ``t_ms`` (from the first
  movement key to the last move), per demonstration, per round, to the first full round and per game.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime
from functools import cached_property
from typing import Any

from bibr_tui.records.views import EpisodeRecord, GameRecord, SessionRecord
from bibr_tui.report.geometry import Geometry, geometry, motion_key, recorded_world, visited_positions
from bibr_tui.report.select import METHODS, games_used, session_exclusion

#: what a record that breaks while its figures are computed raises
MALFORMED = (KeyError, TypeError, IndexError, ValueError, AttributeError)
#: per-episode metrics of Table I
EPISODE_METRICS = ("steps", "turns", "bumps")


def agent_mean(ep: EpisodeRecord, metric: str, agents: Iterable[int]) -> float:
    per_agent = getattr(ep.metrics, metric)
    vals = [per_agent[i] for i in agents]
    return sum(vals) / len(vals)


def active_seconds(ep: EpisodeRecord) -> float:
    """A demonstration's active time: its last tick's ``t_ms`` (0 without ticks), in seconds."""
    ms = ep.duration_ms
    return float(ms) / 1000.0 if ms is not None else 0.0


def first_full_round(method: str) -> int:
    """§V-C-1: "we consider the first round for BIBR to really be the second round"."""
    return 2 if method == "bibr" else 1


def _minutes(start: Any, end: Any) -> float | None:
    try:
        a = datetime.fromisoformat(str(start).replace("Z", "+00:00"))
        z = datetime.fromisoformat(str(end).replace("Z", "+00:00"))
        m = (z - a).total_seconds() / 60
    except (ValueError, TypeError):
        return None
    return m if m >= 0 else None


def _rating(s: SessionRecord, label: str) -> int | None:
    ratings = s.survey.ratings if s.survey is not None else None
    v = ratings.get(label) if isinstance(ratings, dict) else None
    return v if isinstance(v, int) and not isinstance(v, bool) else None


@dataclass(frozen=True)
class GameTimes:
    """Active seconds of a game: of each complete demonstration, of each round (every attempt, also
    abandoned and timed-out ones), up to the first full round (None if the game never learned that
    round), and of the whole game."""

    demonstrations: tuple[float, ...]
    rounds: tuple[float, ...]
    first_full_round: float | None
    total: float


def game_times(g: GameRecord, method: str) -> GameTimes:
    demos: list[float] = []
    rounds: list[float] = []
    total = first = 0.0
    reached = False
    full = first_full_round(method)
    for r in g.rounds:
        if r.index == full and r.rollout is not None:
            reached = True
        if not r.demonstrations:
            continue
        t_round = 0.0
        for d in r.demonstrations:
            s = active_seconds(d)
            t_round += s
            if d.status == "complete":
                demos.append(s)
        rounds.append(t_round)
        total += t_round
        if r.index <= full:
            first += t_round
    return GameTimes(tuple(demos), tuple(rounds), first if reached else None, total)


def bumps_per_hit(ep: EpisodeRecord, g: GameRecord) -> tuple[int, int]:
    """An episode's bumps per hit (:mod:`bibr_tui.world.episode`: a run of refused moves with one
    heading counts once): as recorded when it was counted per hit, else recounted from its per-tick
    flags by the game's own counting (a rollout that ended on a repeated state up to its horizon)."""
    if ep.bump_count == "hit":
        return ep.metrics.bumps
    from bibr_tui.world.episode import Tick, compute_metrics

    world = recorded_world(tuple(g.map_rows), motion_key(g.motion))
    if world is None:
        raise ValueError(f"game {g.number}: its map cannot be rebuilt to count its bumps per hit")
    ticks = [Tick.from_json(t) for t in ep.ticks]
    return compute_metrics(world, ticks, horizon=ep.horizon, loop_start=ep.loop_start, bump_count="hit").bumps


def _mean_bumps_per_hit(ep: EpisodeRecord, g: GameRecord, agents: Iterable[int]) -> float:
    per_agent = bumps_per_hit(ep, g)
    vals = [per_agent[i] for i in agents]
    return sum(vals) / len(vals)


@dataclass(frozen=True)
class PilotGame:
    """What a game of Experiment 1 adds to Table I: per complete demonstration the metrics of the
    demonstrated agent(s); per rollout (success, success rate, metrics of both agents). Bumps are as
    recorded; ``bump_count`` says how ("tick" when any of these episodes counted per tick, "hit" when
    all did, None without episodes), and ``demonstration_hits`` and ``rollout_hits`` are the same
    episodes' bumps per hit (:func:`bumps_per_hit`), for a report whose games mix the two."""

    method: str
    demonstrations: tuple[tuple[float, ...], ...]
    rollouts: tuple[tuple[bool, float, float, float, float], ...]
    times: GameTimes
    bump_count: str | None = None
    demonstration_hits: tuple[float, ...] = ()
    rollout_hits: tuple[float, ...] = ()


def pilot_game(g: GameRecord) -> PilotGame:
    demos, demo_hits = [], []
    rollouts, rollout_hits = [], []
    counts = set()
    for r in g.rounds:
        agents = r.demonstrated_agents
        for d in r.demonstrations:
            if d.status == "complete":
                demos.append(tuple(agent_mean(d, k, agents) for k in EPISODE_METRICS))
                demo_hits.append(_mean_bumps_per_hit(d, g, agents))
                counts.add(d.bump_count)
        ro = r.rollout
        if ro is not None:
            rollouts.append((bool(ro.success), float(ro.success_rate),
                             *(agent_mean(ro, k, (0, 1)) for k in EPISODE_METRICS)))
            rollout_hits.append(_mean_bumps_per_hit(ro, g, (0, 1)))
            counts.add(ro.bump_count)
    bump_count = "tick" if "tick" in counts else "hit" if counts else None
    return PilotGame(g.method, tuple(demos), tuple(rollouts), game_times(g, g.method), bump_count,
                     tuple(demo_hits), tuple(rollout_hits))


@dataclass(frozen=True)
class FactorialGame:
    """What a game of Experiment 2 adds to its map × method (Fig. 3–7)."""

    map: str
    rows: tuple[str, ...]
    method: str
    geometry: Geometry | None
    first_full_round_success: bool
    final_success: bool
    #: steps and turns of the last successful rollout (None: no rollout succeeded)
    steps: float | None
    turns: float | None
    rating: int | None
    #: per complete demonstration, the allowable positions its demonstrated block(s) visited
    visited: tuple[frozenset, ...]
    times: GameTimes

    @cached_property  # read twice per game (the pooled sums and the participant level): one union
    def coverage(self) -> float | None:
        """The share of the allowable positions this subject's demonstrations visited."""
        geo = self.geometry
        if not geo or not geo.allowable:
            return None
        return len(frozenset().union(*self.visited)) / len(geo.allowable)


def factorial_game(g: GameRecord, rating: int | None) -> FactorialGame:
    rows = tuple(g.map_rows)
    method = g.method
    geo = geometry(rows, motion_key(g.motion))
    succ = [r for r in g.rounds if r.rollout is not None and r.rollout.success]
    last = max(succ, key=lambda r: r.index).rollout if succ else None
    allowable = geo.allowable if geo else frozenset()
    # the demonstrated block(s) only: in BIBR the other block is the computer's
    visited = tuple(frozenset(visited_positions(d, r.demonstrated_agents) & allowable)
                    for r in g.rounds for d in r.demonstrations if d.status == "complete")
    return FactorialGame(
        map=g.map, rows=rows, method=method, geometry=geo,
        first_full_round_success=bool(succ) and min(r.index for r in succ) <= first_full_round(method),
        final_success=bool(succ),
        steps=agent_mean(last, "steps", (0, 1)) if last else None,
        turns=agent_mean(last, "turns", (0, 1)) if last else None,
        rating=rating, visited=visited, times=game_times(g, method))


@dataclass(frozen=True)
class SessionFigures:
    """What one session adds to the report, worked out whole before anything is counted (so that a
    record that breaks half-way changes no figure)."""

    #: keys of :class:`Exclusions`, once per thing left out
    excluded: tuple[str, ...] = ()
    #: "within", "between", "started_<method>", "completed_<method>", "subjects_<method>", "failed_<method>"
    counts: tuple[str, ...] = ()
    pilot_subjects: tuple[str, ...] = ()
    pilot_games: tuple[PilotGame, ...] = ()
    factorial_games: tuple[FactorialGame, ...] = ()
    #: the session's length (real between sessions)
    minutes: float | None = None


def session_figures(s: SessionRecord, *, motion: str, include_simulated: bool) -> SessionFigures:
    """What a session adds; raises on a record that breaks while its figures are computed."""
    left_out = session_exclusion(s, motion=motion, include_simulated=include_simulated)
    if left_out is not None:
        return SessionFigures(excluded=(left_out.excluded,), counts=left_out.counts)
    games, excluded = games_used(s)
    if s.condition == "within":
        return SessionFigures(
            excluded=excluded, counts=("within",),
            pilot_subjects=tuple(sorted({g.method for g in games} & set(METHODS))),
            pilot_games=tuple(pilot_game(g) for g in games if g.method in METHODS))
    if s.condition.startswith("ibr-"):  # teaching by groups: the multilateral section's (report/multilateral.py)
        return SessionFigures(excluded=excluded, counts=("multilateral",))
    played = tuple(factorial_game(g, _rating(s, g.label)) for g in games if g.method in METHODS)
    counts = ["between"]
    if s.condition in METHODS:
        counts += ["started_" + s.condition, "completed_" + s.condition]
    failed = not all(fg.final_success for fg in played)
    for m in sorted({fg.method for fg in played}):
        counts += ["subjects_" + m] + (["failed_" + m] if failed else [])
    minutes = None if s.simulated else _minutes(s.started_at, s.finished_at)
    return SessionFigures(excluded=excluded, counts=tuple(counts), factorial_games=played, minutes=minutes)
