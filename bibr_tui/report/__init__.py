"""``bibr-tui report``: the paper's tables and figures from the session files.

Definitions (docs/report.md sets each beside the paper's wording):

- which sessions: finished ones (``finished_at`` set), not simulated unless asked,
  not ``play``, of one motion model; practice games are left out. Everything left
  out is counted. *Within* sessions (condition ``within``, Experiment 1) feed
  Table I; *between* sessions (condition ``bibr`` or ``joint``, Experiment 2) feed
  Fig. 3–7.
- an episode's steps / turns / bumps: the mean over the agents the person drove
  (demonstrations: the demonstrated agent(s); rollouts: both agents);
- the paper's ± throughout: 1.96 × SEM, SEM = sample standard deviation (ddof 1) / √n;
  a success percentage's ± is the binomial 1.96 × √(p (1 − p) / n) (Table I's
  success column reproduces exactly); Fig. 6: the 95 % t-interval;
- Fig. 3: a subject's game succeeds *after the first full round* when a rollout
  of round ≤ 1 (joint) or ≤ 2 (BIBR: both agents taught once) succeeded, and
  *by the last round* when any of its rollouts succeeded; Fisher's exact test;
- Fig. 4/5: steps / turns of each succeeding game's last successful rollout;
  Welch's t-test; Fig. 6: survey difficulty; Mann–Whitney U;
- Fig. 7: coverage = the share of the allowable positions of one block (the
  motion model's positions: pixel positions or cells, ``World.all_positions``)
  visited by the demonstrated block(s) of the complete demonstrations (never the
  block the computer drives in BIBR), pooled over the subjects of a map × method;
  the heat map draws the same counts, summed per map cell;
- demonstration time: a demonstration's active time is its last tick's ``t_ms``
  (from the first movement key to the last move; ticks × tick_ms when no tick was
  late), per demonstration, per round, to the first full round and per game.

The report in three steps. **Select** (:func:`session_exclusion`, :func:`games_used`): what of
a session is used, and what is counted as left out. **Compute**: one session's contribution,
worked out whole (:func:`session_figures` → :class:`SessionFigures`), then added to running sums
(:class:`ReportBuilder`), whose :meth:`~ReportBuilder.result` is a :class:`Report` of frozen
results, each with ``to_json()``. **Render**: :func:`to_json`, :func:`print_text` (rich) and
:func:`paper_csv`, all from the report's JSON view; :func:`write_episode_csv`, the tidy rows.

Scale: :func:`build_from_dirs` and :func:`write_episode_csv` read the session files one at a time
(:func:`bibr_tui.records.read.iter_session_sources`, which also decides duplicates and conflicts
between data dirs) and keep only what the figures need, so the memory does not grow with the
number of sessions. :func:`build` takes records already in memory (:func:`load_sessions`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime
from functools import lru_cache
from importlib.resources import files
from operator import itemgetter
from pathlib import Path
from typing import Any, TextIO

from bibr_tui.records.read import Loaded, SessionSource, SourceLog, SourcesSummary, gc_paused, iter_session_sources

# records in memory, for the callers that want them (the one reader is records/read.py)
from bibr_tui.records.read import load_sessions as load_sessions
from bibr_tui.safe_io import terminal_safe
from bibr_tui.world.maps import MapError

METHODS = ("bibr", "joint")
CSV_COLUMNS = ("session", "participant", "simulated", "condition", "protocol", "motion", "game", "map", "method",
               "practice",
               "round", "kind", "index", "status", "steps_0", "steps_1", "turns_0", "turns_1", "bumps_0", "bumps_1",
               "collisions_0", "collisions_1", "success", "success_rate")
#: z of the paper's ± (Table I, Fig. 4, Fig. 5: "1.96× standard error of the mean")
Z95 = 1.96
_MALFORMED = (KeyError, TypeError, IndexError, ValueError, AttributeError)
Cell = tuple[int, int]


# --- statistics -------------------------------------------------------------------------------------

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


# --- episodes ------------------------------------------------------------------------------------------

def agent_mean(ep: dict[str, Any], metric: str, agents: Iterable[int]) -> float:
    vals = [ep["metrics"][metric][i] for i in agents]
    return sum(vals) / len(vals)


def session_motion(rec: dict[str, Any]) -> dict[str, Any]:
    """The motion model of a session (version-1 files: the cells model)."""
    st = rec.get("settings") or {}
    if "motion" not in st:
        return {"motion": "cells", "cell_px": 1, "block_px": 1}
    return st


def active_seconds(ep: dict[str, Any]) -> float:
    """A demonstration's active time: its last tick's ``t_ms`` (0 without ticks), in seconds."""
    ticks = ep["ticks"]
    return float(ticks[-1]["t_ms"]) / 1000.0 if ticks else 0.0


def first_full_round(method: str) -> int:
    """§V-C-1: "we consider the first round for BIBR to really be the second round"."""
    return 2 if method == "bibr" else 1


@dataclass(frozen=True)
class Geometry:
    """What coverage needs of a map under a motion model."""

    motion: str
    allowable: frozenset
    cell_of: Mapping[Any, Cell]
    positions_per_cell: Counter

    @property
    def units(self) -> str:
        return "cells" if self.motion == "cells" else "pixel positions"


def motion_key(motion: dict[str, Any]) -> tuple:
    """A recorded motion model (``settings`` or ``game.motion``) as a hashable key of :func:`geometry`."""
    name = motion.get("motion", "cells")
    if name == "cells":
        return ("cells",)
    return (name, motion.get("cell_px"), motion.get("step_px"), motion.get("block_px"))


@lru_cache(maxsize=64)
def geometry(rows: tuple[str, ...], key: tuple) -> Geometry | None:
    """The allowable positions of one block on a recorded map (``World.all_positions``); None if the
    map or the motion model cannot be built."""
    from bibr_tui.world.motion import (
        CELLS,
        PIXELS,
        Motion,
        MotionError,
        make_world,
        world_for_record,
    )

    try:
        if key[0] == "cells":
            motion = CELLS
        elif key == ("pixels", PIXELS.cell_px, PIXELS.step_px, PIXELS.block_px):
            motion = PIXELS
        else:
            name, cp, sp, bp = key
            motion = Motion(name, cell_px=int(cp), step_px=int(sp), block_px=int(bp), tick_ms=PIXELS.tick_ms,
                            position_axes=PIXELS.position_axes)
        world = make_world(world_for_record({"map_rows": list(rows)}).map, motion)
        positions = world.all_positions()
    except (MapError, MotionError, TypeError, ValueError):
        return None
    cell_of = {p: world.cell_of(p) for p in positions}
    return Geometry(key[0], frozenset(positions), cell_of, Counter(cell_of.values()))


_POSITIONS = itemgetter("positions")


def visited_positions(ep: dict[str, Any], agents: Iterable[int]) -> set[tuple[int, int]]:
    """The positions the given blocks held in an episode: every tick's (before its move) and the final."""
    out: set[tuple[int, int]] = set()
    ticks = ep["ticks"]
    for i in agents:  # C-level iteration: this is the report's inner loop (~10,000 ticks per session)
        out.update(map(tuple, map(itemgetter(i), map(_POSITIONS, ticks))))
        out.add(tuple(ep["final_positions"][i]))
    return out


def _minutes(start: Any, end: Any) -> float | None:
    try:
        a = datetime.fromisoformat(str(start).replace("Z", "+00:00"))
        z = datetime.fromisoformat(str(end).replace("Z", "+00:00"))
        m = (z - a).total_seconds() / 60
    except (ValueError, TypeError):
        return None
    return m if m >= 0 else None


def _rating(s: dict[str, Any], label: str) -> int | None:
    survey = s.get("survey")
    ratings = survey.get("ratings") if isinstance(survey, dict) else None
    v = ratings.get(label) if isinstance(ratings, dict) else None
    return v if isinstance(v, int) and not isinstance(v, bool) else None


# --- compute: one game, one session ----------------------------------------------------------------------

@dataclass(frozen=True)
class GameTimes:
    """Active seconds of a game: of each complete demonstration, of each round (every attempt, also
    abandoned and timed-out ones), up to the first full round (None if the game never learned that
    round), and of the whole game."""

    demonstrations: tuple[float, ...]
    rounds: tuple[float, ...]
    first_full_round: float | None
    total: float


def game_times(g: dict[str, Any], method: str) -> GameTimes:
    demos: list[float] = []
    rounds: list[float] = []
    total = first = 0.0
    reached = False
    full = first_full_round(method)
    for r in g["rounds"]:
        if r["index"] == full and r.get("rollout"):
            reached = True
        if not r["demonstrations"]:
            continue
        t_round = 0.0
        for d in r["demonstrations"]:
            s = active_seconds(d)
            t_round += s
            if d["status"] == "complete":
                demos.append(s)
        rounds.append(t_round)
        total += t_round
        if r["index"] <= full:
            first += t_round
    return GameTimes(tuple(demos), tuple(rounds), first if reached else None, total)


#: per-episode metrics of Table I
EPISODE_METRICS = ("steps", "turns", "bumps")


@dataclass(frozen=True)
class PilotGame:
    """What a game of Experiment 1 adds to Table I: per complete demonstration the metrics of the
    demonstrated agent(s); per rollout (success, success rate, metrics of both agents)."""

    method: str
    demonstrations: tuple[tuple[float, ...], ...]
    rollouts: tuple[tuple[bool, float, float, float, float], ...]
    times: GameTimes


def pilot_game(g: dict[str, Any]) -> PilotGame:
    demos = []
    rollouts = []
    for r in g["rounds"]:
        agents = r["demonstrated_agents"]
        for d in r["demonstrations"]:
            if d["status"] == "complete":
                demos.append(tuple(agent_mean(d, k, agents) for k in EPISODE_METRICS))
        ro = r.get("rollout")
        if ro:
            rollouts.append((bool(ro["success"]), float(ro["success_rate"]),
                             *(agent_mean(ro, k, (0, 1)) for k in EPISODE_METRICS)))
    return PilotGame(g["method"], tuple(demos), tuple(rollouts), game_times(g, g["method"]))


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

    @property
    def coverage(self) -> float | None:
        """The share of the allowable positions this subject's demonstrations visited."""
        geo = self.geometry
        if not geo or not geo.allowable:
            return None
        return len(frozenset().union(*self.visited)) / len(geo.allowable)


def factorial_game(g: dict[str, Any], method: str, key: tuple, rating: int | None) -> FactorialGame:
    rows = tuple(g["map_rows"])
    geo = geometry(rows, key)
    succ = [r for r in g["rounds"] if r.get("rollout") and r["rollout"]["success"]]
    last = max(succ, key=lambda r: r["index"])["rollout"] if succ else None
    allowable = geo.allowable if geo else frozenset()
    # the demonstrated block(s) only: in BIBR the other block is the computer's
    visited = tuple(frozenset(visited_positions(d, r["demonstrated_agents"]) & allowable)
                    for r in g["rounds"] for d in r["demonstrations"] if d["status"] == "complete")
    return FactorialGame(
        map=g["map"], rows=rows, method=method, geometry=geo,
        first_full_round_success=bool(succ) and min(r["index"] for r in succ) <= first_full_round(method),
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


def session_exclusion(s: dict[str, Any], *, motion: str, include_simulated: bool) -> SessionFigures | None:
    """Select: the session left out whole, with what that counts; None if it is used."""
    if session_motion(s)["motion"] != motion:
        return SessionFigures(excluded=("other_motion_sessions",))
    if s["simulated"] and not include_simulated:
        return SessionFigures(excluded=("simulated_sessions",))
    if not s["finished_at"]:
        started = s["protocol"] != "play" and s["condition"] in METHODS
        return SessionFigures(excluded=("unfinished_sessions",),
                              counts=("started_" + s["condition"],) if started else ())
    if s["protocol"] == "play":
        return SessionFigures(excluded=("play_sessions",))
    return None


def games_used(s: dict[str, Any]) -> tuple[list[dict[str, Any]], tuple[str, ...]]:
    """Select: the games of a used session that the figures take (not practice, not in progress),
    and one exclusion key per game left out."""
    games = []
    excluded = []
    for g in s["games"]:
        if g["practice"]:
            excluded.append("practice_games")
        elif g["status"] == "in_progress":
            excluded.append("games_not_finished")
        else:
            games.append(g)
    return games, tuple(excluded)


def session_figures(s: dict[str, Any], *, motion: str, include_simulated: bool) -> SessionFigures:
    """Compute what a session record (as :func:`~bibr_tui.records.read.read_session` checked it)
    adds; raises on a record that breaks while its figures are computed."""
    left_out = session_exclusion(s, motion=motion, include_simulated=include_simulated)
    if left_out is not None:
        return left_out
    games, excluded = games_used(s)
    if s["condition"] == "within":
        return SessionFigures(
            excluded=excluded, counts=("within",),
            pilot_subjects=tuple(sorted({g["method"] for g in games} & set(METHODS))),
            pilot_games=tuple(pilot_game(g) for g in games if g["method"] in METHODS))
    session_key = motion_key(session_motion(s))
    played = tuple(
        factorial_game(g, g["method"], motion_key(g["motion"]) if isinstance(g.get("motion"), dict) else session_key,
                       _rating(s, g["label"]))
        for g in games if g["method"] in METHODS)
    counts = ["between"]
    if s["condition"] in METHODS:
        counts += ["started_" + s["condition"], "completed_" + s["condition"]]
    failed = not all(fg.final_success for fg in played)
    for m in sorted({fg.method for fg in played}):
        counts += ["subjects_" + m] + (["failed_" + m] if failed else [])
    minutes = None if s["simulated"] else _minutes(s.get("started_at"), s.get("finished_at"))
    return SessionFigures(excluded=excluded, counts=tuple(counts), factorial_games=played, minutes=minutes)


# --- results ---------------------------------------------------------------------------------------------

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
class Pilot:
    """Table I: both methods and the tests between them."""

    methods: Mapping[str, PilotMethod]
    demonstration_tests: Mapping[str, MethodTest]
    rollout_tests: Mapping[str, MethodTest]

    def to_json(self) -> dict[str, Any]:
        return {**_json_map(self.methods),
                "tests": {"demonstrations": _json_map(self.demonstration_tests),
                          "rollouts": _json_map(self.rollout_tests)}}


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
class MethodFigures:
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

    def to_json(self) -> dict[str, Any]:
        n = self.subjects
        return {
            "subjects": n,
            "first_full_round": self.first_full_round,
            "first_full_round_success": (self.first_full_round_successes / n) if n else None,
            "first_full_round_successes": self.first_full_round_successes,
            "first_full_round_success_percent": binomial(self.first_full_round_successes, n).to_json(),
            "final_success": (self.final_successes / n) if n else None,
            "final_successes": self.final_successes,
            "final_success_percent": binomial(self.final_successes, n).to_json(),
            "steps": self.steps.to_json(),
            "turns": self.turns.to_json(),
            "difficulty": self.difficulty.to_json(),
            "coverage": self.coverage.to_json(),
            "time": self.time.to_json(),
        }


@dataclass(frozen=True)
class MapFigures:
    """Fig. 3–7 of one map: both methods and the tests between them."""

    methods: Mapping[str, MethodFigures]
    tests: Mapping[str, MethodTest]

    def to_json(self) -> dict[str, Any]:
        return {**_json_map(self.methods), "tests": _json_map(self.tests)}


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


@dataclass(frozen=True)
class Report:
    """The whole report. ``heat`` (per map × method: map cell → heat) and ``maps`` (the rows of each
    map) are what the text's heat maps draw; they are not part of the JSON."""

    included: Included
    excluded: Exclusions
    unreadable: tuple[tuple[str, str], ...]
    participants: Participants
    pilot: Pilot
    factorial: Mapping[str, MapFigures]
    paper: tuple[PaperRow, ...] = ()
    sources: SourcesSummary | None = None
    heat: Mapping[str, Mapping[str, Mapping[Cell, float]]] = field(default_factory=dict)
    maps: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out = {
            "included": self.included.to_json(),
            "excluded": self.excluded.to_json(),
            "unreadable": [{"path": p, "reason": why} for p, why in self.unreadable],
            "participants": self.participants.to_json(),
            "pilot": self.pilot.to_json(),
            "factorial": _json_map(self.factorial),
            "paper": [r.to_json() for r in self.paper],
        }
        if self.sources is not None:
            out["sources"] = self.sources.to_json()
        return out


# --- compute: running sums over the sessions ---------------------------------------------------------------

class _Times:
    """Running sums of :class:`GameTimes`."""

    def __init__(self) -> None:
        self.per_demonstration = Running()
        self.per_round = Running()
        self.first_full_round = Running()
        self.per_game = Running()

    def add(self, t: GameTimes) -> None:
        for s in t.demonstrations:
            self.per_demonstration.add(s)
        for s in t.rounds:
            self.per_round.add(s)
        if t.first_full_round is not None:
            self.first_full_round.add(t.first_full_round)
        self.per_game.add(t.total)

    def result(self) -> Times:
        return Times(*(getattr(self, k).ci("1.96sem") for k in Times.KEYS))


class _Pilot:
    """Running sums of one method of Experiment 1 (Table I)."""

    ROLLOUT_METRICS = ("success_rate", *EPISODE_METRICS)

    def __init__(self) -> None:
        self.subjects = 0
        self.demos = {k: Running() for k in EPISODE_METRICS}
        self.rollouts = {k: Running() for k in self.ROLLOUT_METRICS}
        self.successes = 0
        self.times = _Times()

    def add(self, g: PilotGame) -> None:
        for vals in g.demonstrations:
            for k, v in zip(EPISODE_METRICS, vals, strict=True):
                self.demos[k].add(v)
        for ok, *vals in g.rollouts:
            self.successes += ok
            for k, v in zip(self.ROLLOUT_METRICS, vals, strict=True):
                self.rollouts[k].add(v)
        self.times.add(g.times)

    def result(self) -> PilotMethod:
        n = self.rollouts["success_rate"].n
        return PilotMethod(
            subjects=self.subjects, demonstrations=self.demos["steps"].n,
            demonstration_metrics={k: r.ci("1.96sem") for k, r in self.demos.items()},
            rollouts=n, success_percent=binomial(self.successes, n),
            rollout_metrics={k: r.ci("1.96sem") for k, r in self.rollouts.items()},
            time=self.times.result())


def pilot_result(pilot: Mapping[str, _Pilot]) -> Pilot:
    pb, pj = pilot["bibr"], pilot["joint"]
    return Pilot(
        methods={m: pilot[m].result() for m in METHODS},
        demonstration_tests={k: welch(pb.demos[k], pj.demos[k]) for k in pb.demos},
        rollout_tests={"success_percent": fisher(pb.successes, pb.rollouts["success_rate"].n,
                                                 pj.successes, pj.rollouts["success_rate"].n),
                       **{k: welch(pb.rollouts[k], pj.rollouts[k]) for k in pb.rollouts}})


class _Cell:
    """Running sums of one map × method of Experiment 2 (Fig. 3–7)."""

    def __init__(self) -> None:
        self.subjects = 0
        self.first = 0
        self.final = 0
        self.steps = Running()
        self.turns = Running()
        self.ratings: Counter = Counter()
        self.visits: Counter = Counter()  # position -> complete demonstrations that visited it
        self.per_subject = Running()
        self.demonstrations = 0
        self.geometry: Geometry | None = None
        self.times = _Times()

    def add(self, g: FactorialGame) -> None:
        self.geometry = self.geometry or g.geometry
        self.subjects += 1
        self.first += g.first_full_round_success
        self.final += g.final_success
        if g.steps is not None:
            self.steps.add(g.steps)
            self.turns.add(g.turns)
        if g.rating is not None:
            self.ratings[g.rating] += 1
        self.demonstrations += len(g.visited)
        for v in g.visited:
            self.visits.update(v)
        coverage = g.coverage
        if coverage is not None:
            self.per_subject.add(coverage)
        self.times.add(g.times)

    def rating_values(self) -> list[float]:
        return [float(v) for v, k in sorted(self.ratings.items()) for _ in range(k)]

    def result(self, method: str, geo: Geometry | None) -> MethodFigures:
        """``geo``: this cell's map geometry, or the other method's when this one has none."""
        n = self.subjects
        return MethodFigures(
            subjects=n, first_full_round=first_full_round(method),
            first_full_round_successes=self.first, final_successes=self.final,
            steps=self.steps.ci("1.96sem"), turns=self.turns.ci("1.96sem"),
            difficulty=Running(self.rating_values()).ci("t95"),
            coverage=Coverage(
                pooled=(len(self.visits.keys() & geo.allowable) / len(geo.allowable))
                if geo and geo.allowable and n else None,
                per_subject=self.per_subject.summary(), visited_positions=len(self.visits),
                allowable_positions=len(geo.allowable) if geo else None, units=geo.units if geo else None,
                demonstrations=self.demonstrations),
            time=self.times.result())

    def heat(self, geo: Geometry | None) -> dict[Cell, float]:
        """The heat map's value per map cell, from the coverage counts: the mean, over the allowable
        positions whose block centre lies in the cell, of the complete demonstrations that visited
        the position (absent: no position of the cell visited, the cell adds nothing to coverage)."""
        if geo is None:
            return {}
        sums: Counter = Counter()
        for pos, k in self.visits.items():
            c = geo.cell_of.get(pos)  # None: a position of another grid recorded under the same map name
            if c is not None:
                sums[c] += k
        return {c: s / geo.positions_per_cell[c] for c, s in sums.items()}


def map_result(per: Mapping[str, _Cell]) -> tuple[MapFigures, dict[str, dict[Cell, float]]]:
    """Fig. 3–7 of one map from its cells (a method nobody played: empty), and its heat maps."""
    cells = {m: per.get(m) or _Cell() for m in METHODS}
    shared = next((c.geometry for c in cells.values() if c.geometry), None)
    geos = {m: c.geometry or shared for m, c in cells.items()}
    fb, fj = cells["bibr"], cells["joint"]
    tests = {
        "first_full_round_success": fisher(fb.first, fb.subjects, fj.first, fj.subjects),
        "final_success": fisher(fb.final, fb.subjects, fj.final, fj.subjects),
        "steps": welch(fb.steps, fj.steps),
        "turns": welch(fb.turns, fj.turns),
        "difficulty": mann_whitney(fb.rating_values(), fj.rating_values()),
        "coverage_per_subject": welch(fb.per_subject, fj.per_subject),
        "time_first_full_round": welch(fb.times.first_full_round, fj.times.first_full_round),
    }
    figures = MapFigures({m: c.result(m, geos[m]) for m, c in cells.items()}, tests)
    return figures, {m: c.heat(geos[m]) for m, c in cells.items()}


#: a session left out whole for one of these is not a participant's (another motion model, simulated, play)
_NOT_A_PARTICIPANTS = frozenset({"other_motion_sessions", "simulated_sessions", "play_sessions"})


class _People:
    """Participants by id (one participant, one condition): who started and who completed Experiment 2,
    each id counted once, by the condition of its first such session (oldest ``started_at``); and the ids
    with more than one session. Keeps per id its session ids and two conditions."""

    def __init__(self) -> None:
        self.sessions: dict[str, list[tuple[str, str]]] = {}  # id -> [(started_at, session id)]
        self.started: dict[str, tuple[tuple[str, str], str]] = {}  # id -> (first key, condition)
        self.completed: dict[str, tuple[tuple[str, str], str]] = {}

    def add(self, rec: dict[str, Any], figures: SessionFigures) -> None:
        if _NOT_A_PARTICIPANTS & set(figures.excluded):
            return
        # (letter case aside, as participants.same_id: P1 and p1 are one person)
        pid, key = str(rec["participant_id"]).lower(), (str(rec.get("started_at")), str(rec["session_id"]))
        self.sessions.setdefault(pid, []).append(key)
        for kind, table in (("started_", self.started), ("completed_", self.completed)):
            cond = next((c[len(kind):] for c in figures.counts if c.startswith(kind)), None)
            if cond is not None and (pid not in table or key < table[pid][0]):
                table[pid] = (key, cond)

    def count(self, kind: str) -> dict[str, int]:
        table = self.started if kind == "started" else self.completed
        got = Counter(cond for _, cond in table.values())
        return {m: got[m] for m in METHODS}

    def repeated(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        return tuple((pid, tuple(sid for _, sid in sorted(keys)))
                     for pid, keys in sorted(self.sessions.items()) if len(keys) > 1)


class ReportBuilder:
    """The report's figures, fed one session at a time (:meth:`add`); :meth:`result` gives the report.

    Keeps per figure only running sums and counts, the survey ratings' histogram and, for coverage,
    the positions visited per map × method with their counts (bounded by the maps): nothing grows
    with the number of sessions but the lists of unreadable files and of duplicates."""

    def __init__(self, *, include_simulated: bool = False, motion: str = "pixels"):
        self.include_simulated = include_simulated
        self.motion = motion
        self.unreadable: list[tuple[str, str]] = []
        self.excluded: Counter = Counter()
        self.counts: Counter = Counter()  # see SessionFigures.counts
        self.pilot = {m: _Pilot() for m in METHODS}
        self.cells: dict[str, dict[str, _Cell]] = {}
        self.maps_rows: dict[str, tuple[str, ...]] = {}
        self.minutes = Running()
        self.people = _People()

    def add_unreadable(self, path: str, reason: str) -> None:
        self.unreadable.append((path, reason))

    def add_source(self, src: SessionSource) -> None:
        """A file as :func:`~bibr_tui.records.read.iter_session_sources` read it."""
        if src.record is None:
            self.add_unreadable(*src.skipped)
        else:
            self.add(src.record, str(src.path))

    def add(self, rec: dict[str, Any], path: str = "") -> None:
        """One session record. A record that breaks half-way through is counted as unreadable and
        changes no figure: its :class:`SessionFigures` are computed whole, then added."""
        try:
            figures = session_figures(rec, motion=self.motion, include_simulated=self.include_simulated)
        except _MALFORMED as exc:
            self.add_unreadable(path or str(rec.get("session_id", "?")), f"malformed: {exc!r}")
            return
        self.excluded.update(figures.excluded)
        self.counts.update(figures.counts)
        self.people.add(rec, figures)
        for m in figures.pilot_subjects:
            self.pilot[m].subjects += 1
        for pg in figures.pilot_games:
            self.pilot[pg.method].add(pg)
        if figures.minutes is not None:
            self.minutes.add(figures.minutes)
        for fg in figures.factorial_games:
            self.cells.setdefault(fg.map, {}).setdefault(fg.method, _Cell()).add(fg)
            self.maps_rows.setdefault(fg.map, fg.rows)

    def participants(self) -> Participants:
        c = self.counts
        return Participants(
            pilot={m: self.pilot[m].subjects for m in METHODS},
            started=self.people.count("started"),
            completed=self.people.count("completed"),
            ultimate_failure={m: binomial(c["failed_" + m], c["subjects_" + m]) for m in METHODS},
            ultimate_failure_test=fisher(c["failed_bibr"], c["subjects_bibr"], c["failed_joint"], c["subjects_joint"]),
            minutes=self.minutes.ci("1.96sem"), repeated=self.people.repeated())

    def result(self, sources: SourcesSummary | None = None) -> Report:
        factorial: dict[str, MapFigures] = {}
        heat: dict[str, dict[str, dict[Cell, float]]] = {}
        for map_name in sorted(self.cells):
            factorial[map_name], heat[map_name] = map_result(self.cells[map_name])
        rep = Report(
            included=Included(self.counts["within"], self.counts["between"], self.include_simulated, self.motion),
            excluded=Exclusions(unreadable=len(self.unreadable), **self.excluded),
            unreadable=tuple(self.unreadable), participants=self.participants(), pilot=pilot_result(self.pilot),
            factorial=factorial, sources=sources, heat=heat, maps=dict(self.maps_rows))
        return replace(rep, paper=paper_rows(rep.to_json()))


def build(loaded: Loaded, *, include_simulated: bool = False, motion: str = "pixels") -> Report:
    """The report over the sessions of one motion model (the others are counted as excluded: a step
    of 2 px and a step of one cell do not average), from records in memory."""
    b = ReportBuilder(include_simulated=include_simulated, motion=motion)
    for path, why in loaded.unreadable:
        b.add_unreadable(path, why)
    for s in loaded.sessions:
        b.add(s)
    return b.result(loaded.sources)


def build_from_dirs(data_dirs: Sequence[Path], *, include_simulated: bool = False, motion: str = "pixels") -> Report:
    """:func:`build` reading the data dirs one session file at a time (memory: one record); the
    report's ``sources`` say what each dir held, the duplicates, the conflicts and what was skipped."""
    b = ReportBuilder(include_simulated=include_simulated, motion=motion)
    log = SourceLog(data_dirs)
    with gc_paused():
        # every session is read (also simulated ones): the report counts what it leaves out
        for src in iter_session_sources(data_dirs):
            log.add(src)
            b.add_source(src)
            del src
    return b.result(log.summary())


def build_from_dir(data_dir: Path, *, include_simulated: bool = False, motion: str = "pixels") -> Report:
    """:func:`build_from_dirs` of one data dir."""
    return build_from_dirs([Path(data_dir)], include_simulated=include_simulated, motion=motion)


# --- tidy rows -------------------------------------------------------------------------------------------

def session_episode_rows(s: dict[str, Any]) -> list[dict[str, Any]]:
    """One tidy row per episode of a session (practice kept, flagged)."""
    rows = []
    motion = session_motion(s)["motion"]
    for g in s["games"]:
        for r in g["rounds"]:
            eps = [(k, d) for k, d in enumerate(r["demonstrations"], 1)]
            if r.get("rollout"):
                eps.append((1, r["rollout"]))
            for k, ep in eps:
                m = ep["metrics"]
                rows.append({
                    "session": s["session_id"], "participant": s["participant_id"], "simulated": s["simulated"],
                    "condition": s["condition"], "protocol": s["protocol"],
                    "motion": motion, "game": g["label"], "map": g["map"],
                    "method": g["method"], "practice": g["practice"], "round": r["index"], "kind": ep["kind"],
                    "index": k, "status": ep["status"],
                    **{f"{name}_{i}": m[name][i] for name in ("steps", "turns", "bumps", "collisions") for i in (0, 1)},
                    "success": ep.get("success", ""), "success_rate": ep.get("success_rate", ""),
                })
    return rows


def _rows_wanted(s: dict[str, Any], include_simulated: bool) -> bool:
    return not (s["simulated"] and not include_simulated) and bool(s["finished_at"])


@dataclass(frozen=True)
class EpisodeCsv:
    """What :func:`write_episode_csv` wrote: rows, the files it could not use (with the reason) and
    what the data dirs held."""

    rows: int
    unreadable: tuple[tuple[str, str], ...]
    sources: SourcesSummary


def write_episode_csv(data_dirs: Path | Sequence[Path], out: TextIO, *,
                      include_simulated: bool = False) -> EpisodeCsv:
    """The tidy CSV, one row per episode (:func:`session_episode_rows`) of the finished sessions (simulated
    ones only with ``include_simulated``), written as each session file is read (memory: one record)."""
    dirs = [Path(data_dirs)] if isinstance(data_dirs, (str, Path)) else [Path(d) for d in data_dirs]
    unreadable: list[tuple[str, str]] = []
    log = SourceLog(dirs)
    n = 0
    w = csv.DictWriter(out, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    with gc_paused():
        for src in iter_session_sources(dirs, include_simulated=include_simulated):
            log.add(src)
            rec = src.record
            if rec is None:
                unreadable.append(src.skipped)
                continue
            if not _rows_wanted(rec, include_simulated):
                continue
            try:
                rows = session_episode_rows(rec)
            except _MALFORMED as exc:
                unreadable.append((str(src.path), f"malformed: {exc!r}"))
                continue
            w.writerows(rows)
            n += len(rows)
            del src, rec, rows
    return EpisodeCsv(n, tuple(unreadable), log.summary())


# --- the paper's figures ---------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def paper_figures() -> dict[str, Any]:
    """bibr_tui/report/paper_figures.toml: every number the paper publishes, with where it is printed."""
    import tomllib

    return tomllib.loads(files("bibr_tui.report").joinpath("paper_figures.toml").read_text(encoding="utf-8"))


#: metrics whose BIBR-vs-joint direction means nothing (counts of people, trials, positions)
_NO_DIRECTION = ("participants.", "positions.", ".count")
#: our ± for each metric, in the paper's convention
_OURS_INTERVAL = {"pilot.rollouts.success_percent": "1.96 binomial SE",
                  "factorial.first_full_round_success": "1.96 binomial SE",
                  "factorial.final_success": "1.96 binomial SE",
                  "factorial.ultimate_failure": "1.96 binomial SE",
                  "factorial.difficulty": "95 % CI (t)"}


def _side(value: Any = None, pm: Any = None, n: Any = None) -> dict[str, Any]:
    return {"value": value, "pm": pm, "n": n}


def _from_ci(d: dict[str, Any] | None) -> dict[str, Any]:
    if not d or not d.get("n"):
        return _side(None, None, 0)
    return _side(d["mean"], d.get("half_width"), d["n"])


def _positions_of(rep: dict[str, Any], map_name: str) -> int | None:
    fac = rep["factorial"].get(map_name)
    if fac:
        for m in METHODS:
            n = fac[m]["coverage"]["allowable_positions"]
            if n:
                return n
    from bibr_tui.world import maps

    try:
        grid = maps.resolve_map(map_name)
    except (MapError, FileNotFoundError, OSError):
        return None
    from bibr_tui.world.motion import get_motion

    geo = geometry(tuple(grid.rows), motion_key(get_motion(rep["included"]["motion"]).to_json()))
    return len(geo.allowable) if geo else None


def _ours(rep: dict[str, Any], metric: str, map_name: str | None) -> tuple[dict[str, Any], Any, str | None]:
    """Our figure for a paper metric, looked up in the report's JSON by the metric's path:
    ({bibr, joint, total}: side), p, direction (None: from the sides)."""
    if metric.startswith(("participants.", "positions.")):
        return _ours_participants(rep, metric, map_name), None, None
    if metric.startswith("pilot."):
        _, kind, key = metric.split(".")
        if key == "count":
            return {m: _side(rep["pilot"][m][kind]["count"]) for m in METHODS}, None, None
        return {m: _from_ci(rep["pilot"][m][kind][key]) for m in METHODS}, rep["pilot"]["tests"][kind][key]["p"], None
    if metric == "factorial.ultimate_failure":
        part = rep["participants"]
        return {m: _from_ci(part["ultimate_failure"][m]) for m in METHODS}, part["ultimate_failure_test"]["p"], None
    if metric.startswith("factorial."):
        key = metric.split(".", 1)[1]
        fac = rep["factorial"].get(map_name or "")
        if key in ("steps_fewer", "turns_fewer"):
            return _ours_fewer(fac, key.split("_")[0])
        if fac is None:
            return {m: _side(None, None, 0) for m in METHODS}, None, None
        test_key = {"coverage": "coverage_per_subject"}.get(key, key)
        return {m: _ours_factorial(fac[m], key) for m in METHODS}, fac["tests"][test_key]["p"], None
    raise KeyError(f"paper_figures.toml: unknown metric {metric!r}")


def _ours_participants(rep: dict[str, Any], metric: str, map_name: str | None) -> dict[str, Any]:
    part = rep["participants"]
    if metric in ("participants.pilot", "participants.started", "participants.completed"):
        d = part[metric.split(".")[1]]
        sides = {m: _side(d[m]) for m in METHODS}
        if metric != "participants.pilot":
            sides["total"] = _side(sum(d.values()))
        return sides
    if metric == "participants.minutes":
        return {"total": _from_ci(part["minutes"])}
    if metric == "positions.per_block":
        return {"total": _side(_positions_of(rep, map_name) if map_name else None)}
    raise KeyError(f"paper_figures.toml: unknown metric {metric!r}")


def _ours_fewer(fac: dict[str, Any] | None, base: str) -> tuple[dict[str, Any], Any, str | None]:
    """§V-C-2's "x % fewer steps / turns" of BIBR than joint: 100 (joint − bibr) / joint."""
    b = fac["bibr"][base]["mean"] if fac else None
    j = fac["joint"][base]["mean"] if fac else None
    value = 100 * (j - b) / j if b is not None and j else None
    direction = None if value is None else ("bibr<joint" if value > 0 else "bibr>joint" if value < 0 else "bibr=joint")
    return {"total": _side(value, None, None)}, (fac["tests"][base]["p"] if fac else None), direction


def _ours_factorial(f: dict[str, Any], key: str) -> dict[str, Any]:
    """One method's side of a Fig. 3–7 metric."""
    if key in ("first_full_round_success", "final_success"):
        return _from_ci(f[key + "_percent"])
    if key == "coverage":
        pooled = f["coverage"]["pooled"]
        return _side(None if pooled is None else 100 * pooled, None, f["subjects"])
    if key == "time_first_full_round":
        return _from_ci(f["time"]["first_full_round"])
    return _from_ci(f[key])


def _direction(b: Any, j: Any) -> str | None:
    if b is None or j is None:
        return None
    return "bibr>joint" if b > j else "bibr<joint" if b < j else "bibr=joint"


def _paper_directions(f: dict[str, Any]) -> list[str]:
    if f.get("direction"):
        return [f["direction"]]
    b, j = f.get("bibr") or {}, f.get("joint") or {}
    if b.get("value") is None or j.get("value") is None:
        return []
    bs = [b["value"], *(c["value"] for c in b.get("conflicts", []))]
    js = [j["value"], *(c["value"] for c in j.get("conflicts", []))]
    return sorted({_direction(x, y) for x in bs for y in js})


@dataclass(frozen=True)
class PaperRow:
    """One figure of paper_figures.toml beside ours (for one map of the data dir, when it has a task)."""

    id: str
    where: str
    quantity: str
    task: str | None
    map: str | None
    metric: str
    unit: str | None
    interval: str | None
    ours_interval: str
    claim: str | None
    note: str | None
    paper: Mapping[str, Any]
    ours: Mapping[str, Any]
    paper_direction: tuple[str, ...] | None
    ours_direction: str | None
    agrees: str
    p: float | None

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["paper_direction"] = list(self.paper_direction) if self.paper_direction else None
        return out


def _agreement(f: dict[str, Any], p: Any, paper_dirs: list[str], ours_dir: str | None) -> str:
    """Whether our BIBR-vs-joint direction is the paper's (the 'agrees' column)."""
    claim = f.get("claim", "")
    if claim.startswith("no significant difference"):
        return "no data" if p is None else ("n.s.: yes" if p >= 0.05 else "n.s.: no")
    if not paper_dirs:
        return "–"
    if ours_dir is None:
        return "no data"
    if len(paper_dirs) > 1:
        return "paper inconsistent"
    return "yes" if ours_dir == paper_dirs[0] else "no"


def _paper_row(rep: dict[str, Any], f: dict[str, Any], map_name: str | None) -> PaperRow:
    ours, p, ours_dir = _ours(rep, f["metric"], map_name)
    if ours_dir is None and "bibr" in ours and "joint" in ours:
        ours_dir = _direction(ours["bibr"]["value"], ours["joint"]["value"])
    paper_dirs = _paper_directions(f)
    if any(f["metric"].startswith(x) or f["metric"].endswith(x) for x in _NO_DIRECTION):
        agrees, paper_dirs, ours_dir = "–", [], None
    else:
        agrees = _agreement(f, p, paper_dirs, ours_dir)
    return PaperRow(
        id=f["id"], where=f["where"], quantity=f["quantity"], task=f.get("task"), map=map_name,
        metric=f["metric"], unit=f.get("unit"), interval=f.get("interval"),
        ours_interval=_OURS_INTERVAL.get(f["metric"], "1.96 SEM"), claim=f.get("claim", "") or None,
        note=f.get("note"), paper={k: dict(f[k]) for k in ("bibr", "joint", "total") if k in f}, ours=ours,
        paper_direction=tuple(paper_dirs) or None, ours_direction=ours_dir, agrees=agrees, p=p)


def paper_rows(rep: dict[str, Any]) -> tuple[PaperRow, ...]:
    """Every figure of paper_figures.toml beside ours (one row per matching map of the data dir),
    from the report's JSON (the figures' ``metric`` is a path into it)."""
    figs = paper_figures()
    tasks = figs.get("tasks", {})
    out = []
    for f in figs["figures"]:
        task = f.get("task")
        if task:
            names = tasks.get(task, [task])
            maps = [m for m in names if m in rep["factorial"]] or [names[0]]
        else:
            maps = [None]
        out += [_paper_row(rep, f, map_name) for map_name in maps]
    return tuple(out)


# --- render ----------------------------------------------------------------------------------------------

def to_json(report: Report) -> str:
    return json.dumps(report.to_json(), indent=2)


PAPER_CSV_COLUMNS = ("id", "where", "quantity", "map", "unit", "interval",
                     "paper_bibr", "paper_bibr_pm", "paper_bibr_n", "ours_bibr", "ours_bibr_pm", "ours_bibr_n",
                     "paper_joint", "paper_joint_pm", "paper_joint_n", "ours_joint", "ours_joint_pm", "ours_joint_n",
                     "paper_total", "ours_total", "ours_total_n", "paper_direction", "ours_direction", "agrees", "p",
                     "paper_conflicts")


def _paper_csv_row(r: dict[str, Any]) -> dict[str, Any]:
    row = {k: r.get(k) for k in ("id", "where", "quantity", "map", "unit", "interval", "ours_direction",
                                 "agrees", "p")}
    row["paper_direction"] = " or ".join(r["paper_direction"] or [])
    conflicts = []
    for side in ("bibr", "joint", "total"):
        pv, ov = r["paper"].get(side) or {}, r["ours"].get(side) or {}
        row[f"paper_{side}"] = pv.get("value")
        row[f"ours_{side}"] = ov.get("value")
        row[f"ours_{side}_n"] = ov.get("n")
        if side != "total":
            row[f"paper_{side}_pm"] = pv.get("pm")
            row[f"paper_{side}_n"] = pv.get("n")
            row[f"ours_{side}_pm"] = ov.get("pm")
        conflicts += [f"{side} {c['value']} ({c['where']})" for c in pv.get("conflicts", [])]
    row["paper_conflicts"] = "; ".join(conflicts)
    return {k: "" if v is None else v for k, v in row.items()}


def paper_csv(report: Report) -> str:
    """The table of ``--paper`` as CSV, one row per figure."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PAPER_CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in report.to_json()["paper"]:
        w.writerow(_paper_csv_row(r))
    return buf.getvalue()


def _fmt(d: dict[str, Any] | None, key: str = "half_width", digits: int = 2, n: bool = False) -> str:
    if not d or d.get("mean") is None:
        return "no data"
    spread = d.get(key)
    out = f"{d['mean']:.{digits}f}" + (f" ± {spread:.{digits}f}" if spread is not None else "")
    return out + (f" (n={d['n']})" if n else "")


def _count(n: int, things: str) -> str:
    """``n`` and a plural phrase, singular for one: "1 play session", "2 play sessions"."""
    if n == 1:
        things = things.replace("sessions", "session").replace("games", "game").replace("demonstrations",
                                                                                          "demonstration")
    return f"{n} {things}"


def _frac(x: float | None) -> str:
    return "no data" if x is None else f"{100 * x:.2f} %"


def _p(t: dict[str, Any]) -> str:
    return "–" if t.get("p") is None else f"p = {t['p']:.3g}"


HEAT_SHADES = " ░▒▓█"
#: columns of the text report when it does not go to a terminal
REPORT_WIDTH = 160


def heat_map(rows: list[str], visits: dict[tuple[int, int], float]):
    """Walls ``##``; each free cell by its heat (:func:`_heat_cells`): ``··`` no position of the cell
    visited, then ``░ ▒ ▓ █`` in quarters of the hottest cell."""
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


def _paper_value(side: dict[str, Any] | None, unit: str | None, *, ours: bool = False) -> str:
    if side is None:
        return ""
    v = side.get("value")
    n = side.get("n")
    if v is None:
        if ours:
            return "no data" + (f" (n={n})" if n else "")
        return (side.get("claim") or "not given") + (f" (n={n})" if n else "")
    if unit in ("subjects", "participants", "demonstrations", "rollouts", "positions"):
        text = f"{v:,.0f}"
    else:
        text = f"{v:.2f}" + (" %" if unit == "%" else "")
        if side.get("pm") is not None:
            text = f"{v:.2f} ± {side['pm']:.2f}" + (" %" if unit == "%" else "")
    if n is not None and unit not in ("subjects", "participants", "demonstrations", "rollouts", "positions"):
        text += f" (n={n})"
    if side.get("conflicts"):
        text += " ‡"
    return text


def print_paper(data: dict[str, Any], console) -> None:
    """The table of ``--paper``, from the report's JSON view."""
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text("The paper (Chen et al., CASE 2017) beside this data dir — the paper's ± on both sides: "
                         "1.96 SEM (Table I, Fig. 4, 5, time), 1.96 binomial SE (success %), 95 % CI (Fig. 6)"),
              show_lines=False)
    t.add_column(Text("where"), max_width=18)
    t.add_column(Text("quantity"), max_width=30)
    for col in ("BIBR paper", "BIBR here", "joint paper", "joint here"):
        t.add_column(Text(col))
    t.add_column(Text("agrees"))
    t.add_column(Text("p here"))
    footnotes = []
    for r in data["paper"]:
        q = r["quantity"] + (f" — {r['map']}" if r["map"] else "")
        unit = r["unit"]
        if "total" in r["paper"] and "bibr" not in r["paper"]:
            cells = ("both: " + _paper_value(r["paper"]["total"], unit),
                     "both: " + _paper_value(r["ours"].get("total"), unit, ours=True), "", "")
        elif not r["paper"] and r["claim"]:
            cells = (r["claim"], _paper_value(r["ours"].get("bibr"), unit, ours=True),
                     "", _paper_value(r["ours"].get("joint"), unit, ours=True))
        else:
            cells = (_paper_value(r["paper"].get("bibr"), unit), _paper_value(r["ours"].get("bibr"), unit, ours=True),
                     _paper_value(r["paper"].get("joint"), unit), _paper_value(r["ours"].get("joint"), unit, ours=True))
        p = "–" if r["p"] is None else f"{r['p']:.2g}"
        t.add_row(*(Text(x) for x in (r["where"], q, *cells, r["agrees"], p)))
        for side in ("bibr", "joint", "total"):
            for c in (r["paper"].get(side) or {}).get("conflicts", []):
                footnotes.append(f"‡ {r['id']} ({side}): the paper also prints {c['value']} — {c['where']}")
    console.print(t)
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


def _table(title: str, columns: Iterable[str]):
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(title))
    for col in columns:
        t.add_column(Text(col))
    return t


def _row(table, *cells: str) -> None:
    from rich.text import Text

    table.add_row(*(Text(terminal_safe(x)) for x in cells))  # map names come from files


def print_text(report: Report, console=None, *, paper: bool = False) -> None:
    """The report as rich tables (names from the files are printed as text, never as markup)."""
    from rich.text import Text

    console = console or _console()
    data = report.to_json()
    inc, exc = data["included"], data["excluded"]
    console.print(Text("bibr-tui report", style="bold"))
    console.print(Text(f"Sessions used ({inc['motion']} motion model): {inc['within_sessions']} within "
                       f"(Experiment 1), {inc['between_sessions']} between (Experiment 2); simulated sessions "
                       f"{'included' if inc['simulated_included'] else 'excluded'}."))
    console.print(Text("Left out: " + ", ".join(_count(v, k.replace("_", " ")) for k, v in exc.items())))
    for u in data["unreadable"]:
        console.print(Text(terminal_safe(f"  unreadable: {u['path']}: {u['reason']}"), style="yellow"))
    _print_repeated(data["participants"].get("repeated", []), console)
    _print_sources(report.sources, console)
    if paper:
        print_paper(data, console)
        return
    if inc["within_sessions"]:
        console.print(_table_1(data))
    else:
        console.print(Text("Table I: no within-subject (Experiment 1, pilot) sessions."))
    times = _times_table(data)
    if not data["factorial"]:
        if inc["within_sessions"]:
            console.print(times)
        console.print(Text("Fig. 3-7: no between-subject (Experiment 2, factorial) sessions."))
        return
    for t in _factorial_tables(data["factorial"]):
        console.print(t)
    console.print(times)
    _print_heat_maps(report, data["factorial"], console)


def _print_repeated(repeated: list[dict[str, Any]], console) -> None:
    """The participant ids with more than one session (each is counted once, by its first session)."""
    from rich.text import Text

    from bibr_tui.safe_io import terminal_safe

    if not repeated:
        return
    console.print(Text(f"Participant ids with more than one session: {len(repeated)} (each counted once as a "
                       "participant, by its first session; their figures count every session):", style="yellow"))
    for r in repeated:
        console.print(Text(terminal_safe(f"  {r['participant_id']}: {len(r['sessions'])} sessions: "
                                         + ", ".join(r["sessions"])), style="yellow"))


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


def _table_1(data: dict[str, Any]):
    t = _table("Table I — pilot (Experiment 1): demonstrations and learned rollouts, mean ± 1.96 SEM "
               "(successes: ± 1.96 binomial SE)",
               ("", "method", "trials", "successes %", "success rate", "time steps", "turns", "bumps"))
    for kind in ("demonstrations", "rollouts"):
        for m in METHODS:
            d = data["pilot"][m][kind]
            _row(t, "demos" if kind == "demonstrations" else "learned", m, str(d["count"]),
                 _fmt(d.get("success_percent")) if kind == "rollouts" else "n/a",
                 _fmt(d.get("success_rate")) if kind == "rollouts" else "n/a",
                 _fmt(d["steps"]), _fmt(d["turns"]), _fmt(d["bumps"]))
    return t


def _times_table(data: dict[str, Any]):
    t = _table("Demonstration time — seconds of active time (first movement key to last tick), "
               "mean ± 1.96 SEM (n)",
               ("experiment", "map", "method", "per demonstration", "per round", "to the first full round",
                "per game"))
    if data["included"]["within_sessions"]:
        for m in METHODS:
            tm = data["pilot"][m]["time"]
            _row(t, "1 (Table I)", "pilot games", m, *(_fmt(tm[k], n=True) for k in Times.KEYS))
    for map_name, per in data["factorial"].items():
        for m in METHODS:
            tm = per[m]["time"]
            _row(t, "2", map_name, m, *(_fmt(tm[k], n=True) for k in Times.KEYS))
    return t


def _factorial_tables(fac: dict[str, Any]) -> tuple:
    """Fig. 3, Fig. 4–7 and the tests between the methods."""
    t3 = _table("Fig. 3 — factorial (Experiment 2): subjects whose learned policy succeeded "
                "(± 1.96 binomial SE)", ("map", "method", "subjects", "after first full round", "by the last round"))
    t45 = _table("Fig. 4–7 — final successful rollout (mean ± 1.96 SEM), difficulty (mean ± 95 % CI), "
                 "coverage of the allowable positions",
                 ("map", "method", "n", "steps", "turns", "difficulty (1–5)", "coverage"))
    tests = _table("Tests between methods (bibr vs joint)",
                   ("map", "first full round (Fisher)", "last round (Fisher)", "steps (Welch)", "turns (Welch)",
                    "difficulty (Mann–Whitney)", "coverage per subject (Welch)"))
    for map_name, per in fac.items():
        for m in METHODS:
            d = per[m]
            ff, fl = d["first_full_round_success_percent"], d["final_success_percent"]
            _row(t3, map_name, m, str(d["subjects"]),
                 f"{_fmt(ff)} % (round {d['first_full_round']})" if ff["n"] else "no data",
                 f"{_fmt(fl)} %" if fl["n"] else "no data")
            _row(t45, map_name, m, str(d["steps"]["n"]), _fmt(d["steps"]), _fmt(d["turns"]), _fmt(d["difficulty"]),
                 _frac(d["coverage"]["pooled"]))
        ts = per["tests"]
        _row(tests, map_name, _p(ts["first_full_round_success"]), _p(ts["final_success"]), _p(ts["steps"]),
             _p(ts["turns"]), _p(ts["difficulty"]), _p(ts["coverage_per_subject"]))
    return t3, t45, tests


def _print_heat_maps(report: Report, fac: dict[str, Any], console) -> None:
    from rich.text import Text

    for map_name in fac:
        for m in METHODS:
            cov = fac[map_name][m]["coverage"]
            share = ("no data: the recorded map cannot be rebuilt, so its allowable positions are unknown"
                     if cov["allowable_positions"] is None else
                     f"{_frac(cov['pooled'])} of {cov['allowable_positions']} allowable {cov['units'] or 'positions'}")
            shown = terminal_safe(map_name)
            console.print(Text(f"Fig. 7 — coverage by the demonstrated block(s): {shown}, {m}: {share} "
                               f"({_count(cov['demonstrations'], 'complete demonstrations')}; "
                               "## wall, ·· no position visited, ░▒▓█ more demonstrations per position)",
                               style="bold"))
            console.print(heat_map(list(report.maps[map_name]), report.heat[map_name][m]))
