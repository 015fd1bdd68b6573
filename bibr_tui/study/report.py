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

Scale: :func:`build_from_dir` and :func:`write_episode_csv` read the session files
one at a time and keep only what the figures need (:class:`ReportBuilder`), so the
memory does not grow with the number of sessions. :func:`load_sessions` (every
record in memory) stays for the callers that want the records themselves.
"""

from __future__ import annotations

import contextlib
import csv
import gc
import io
import json
import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from datetime import datetime
from functools import lru_cache
from importlib.resources import files
from operator import itemgetter
from pathlib import Path
from typing import Any, TextIO

from bibr_tui.study.records import MAX_SESSION_BYTES, READABLE_SCHEMA_VERSIONS, SessionStore
from bibr_tui.world.maps import MapError, parse_map

METHODS = ("bibr", "joint")
CSV_COLUMNS = ("session", "participant", "simulated", "condition", "protocol", "motion", "game", "map", "method",
               "practice",
               "round", "kind", "index", "status", "steps_0", "steps_1", "turns_0", "turns_1", "bumps_0", "bumps_1",
               "collisions_0", "collisions_1", "success", "success_rate")
#: z of the paper's ± (Table I, Fig. 4, Fig. 5: "1.96× standard error of the mean")
Z95 = 1.96
_MALFORMED = (KeyError, TypeError, IndexError, ValueError, AttributeError)


# --- loading ------------------------------------------------------------------------------------

@dataclass
class Loaded:
    sessions: list[dict[str, Any]] = field(default_factory=list)
    unreadable: list[tuple[str, str]] = field(default_factory=list)


def _check_record(rec: Any) -> str | None:
    """The first structural problem of a session record (None: usable)."""
    if not isinstance(rec, dict):
        return "not a JSON object"
    if rec.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        return (f"schema_version {rec.get('schema_version')!r}, this bibr-tui reads "
                f"{', '.join(map(str, READABLE_SCHEMA_VERSIONS))}")
    for key in ("session_id", "participant_id", "simulated", "protocol", "condition", "games", "finished_at"):
        if key not in rec:
            return f"missing {key!r}"
    if not isinstance(rec["games"], list):
        return "'games' is not a list"
    try:
        for g in rec["games"]:
            for key in ("label", "map", "map_rows", "method", "practice", "status", "rounds"):
                if key not in g:
                    return f"a game lacks {key!r}"
            for r in g["rounds"]:
                for ep in [*r["demonstrations"], *([r["rollout"]] if r.get("rollout") else [])]:
                    for key in ("kind", "status", "ticks", "final_positions", "metrics"):
                        if key not in ep:
                            return f"an episode lacks {key!r}"
                    for key in ("steps", "turns", "bumps", "collisions"):
                        v = ep["metrics"][key]
                        if not (isinstance(v, list) and len(v) == 2):
                            return f"metrics.{key} is not a pair"
    except (TypeError, KeyError, AttributeError) as exc:
        return f"malformed: {exc}"
    return None


def session_paths(data_dir: Path) -> list[Path]:
    """The candidate session files of a data dir (``*.json`` not starting with ``.``), sorted."""
    folder = SessionStore(data_dir).sessions_dir
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if not p.name.startswith(".") and p.suffix == ".json")


def read_session(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """One session file: ``(record, None)``, or ``(None, why it cannot be used)``. Never writes."""
    try:
        if not path.is_file():
            return None, "not a regular file"
        size = path.stat().st_size
        if size > MAX_SESSION_BYTES:
            return None, f"{size} bytes, over the {MAX_SESSION_BYTES // 2**20} MiB limit"
        rec = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        return None, "not UTF-8"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON ({exc.msg} at line {exc.lineno})"
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    problem = _check_record(rec)
    return (None, problem) if problem else (rec, None)


@contextlib.contextmanager
def _gc_paused():
    """Session records are trees (no reference cycles): reference counting frees each one. The
    cyclic collector would otherwise rescan every half-parsed record many times (json.loads of a
    1.6 MB pixel-world session: 2x slower with it)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def iter_sessions(data_dir: Path) -> Iterator[tuple[str, dict[str, Any] | None, str | None]]:
    """``(path, record, None)`` or ``(path, None, reason)`` per session file, one file in memory at a time."""
    for path in session_paths(data_dir):
        rec, problem = read_session(path)
        yield str(path), rec, problem


def load_sessions(data_dir: Path) -> Loaded:
    """Every session file of a data dir; unreadable ones are named with the reason, never touched."""
    out = Loaded()
    for path, rec, problem in iter_sessions(data_dir):
        if rec is None:
            out.unreadable.append((path, problem or "unreadable"))
        else:
            out.sessions.append(rec)
    return out


# --- statistics -------------------------------------------------------------------------------------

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

    def summary(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "sem": self.sem}

    def ci(self, kind: str = "1.96sem") -> dict[str, Any]:
        """mean ± half-width: kind "1.96sem" (the paper's ±) or "t95" (Fig. 6, 95 % t-interval)."""
        d = self.summary()
        if d["sem"] is None:
            d["half_width"] = None
        elif kind == "1.96sem":
            d["half_width"] = Z95 * d["sem"]
        else:
            from scipy.stats import t

            d["half_width"] = float(t.ppf(0.975, d["n"] - 1)) * d["sem"]
        d["interval"] = kind
        return d


def mean_sem(xs: Iterable[float]) -> dict[str, Any]:
    return Running(xs).summary()


def with_ci(xs: Iterable[float], kind: str) -> dict[str, Any]:
    """mean ± half-width: kind "1.96sem" (Fig. 4/5) or "t95" (Fig. 6, 95 % t-interval)."""
    return Running(xs).ci(kind)


def binomial(successes: int, n: int) -> dict[str, Any]:
    """A success percentage with the paper's ±: 1.96 × √(p (1 − p) / n), in percent."""
    if n == 0:
        return {"n": 0, "successes": 0, "mean": None, "sem": None, "half_width": None, "interval": "1.96binomial"}
    p = successes / n
    se = math.sqrt(p * (1 - p) / n)
    return {"n": n, "successes": successes, "mean": 100 * p, "sem": 100 * se, "half_width": 100 * Z95 * se,
            "interval": "1.96binomial"}


def fisher(a_succ: int, a_n: int, b_succ: int, b_n: int) -> dict[str, Any]:
    if a_n == 0 or b_n == 0:
        return {"test": "fisher_exact", "p": None}
    from scipy.stats import fisher_exact

    res = fisher_exact([[a_succ, a_n - a_succ], [b_succ, b_n - b_succ]])
    return {"test": "fisher_exact", "odds_ratio": _num(res.statistic), "p": _num(res.pvalue)}


def welch(a: list[float] | Running, b: list[float] | Running) -> dict[str, Any]:
    """Welch's t-test, from the values or from two :class:`Running` summaries (the same test)."""
    a = a if isinstance(a, Running) else Running(a)
    b = b if isinstance(b, Running) else Running(b)
    if a.n < 2 or b.n < 2:
        return {"test": "welch_t", "p": None}
    if a.sd == 0 and b.sd == 0:
        return {"test": "welch_t", "t": None, "p": None}
    from scipy.stats import ttest_ind_from_stats

    res = ttest_ind_from_stats(a.mean, a.sd, a.n, b.mean, b.sd, b.n, equal_var=False)
    return {"test": "welch_t", "t": _num(res.statistic), "p": _num(res.pvalue)}


def mann_whitney(a: list[float], b: list[float]) -> dict[str, Any]:
    if not a or not b:
        return {"test": "mann_whitney_u", "p": None}
    from scipy.stats import mannwhitneyu

    res = mannwhitneyu(a, b, alternative="two-sided")
    return {"test": "mann_whitney_u", "u": _num(res.statistic), "p": _num(res.pvalue)}


def _num(x: Any) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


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


@dataclass
class Geometry:
    """What coverage needs of a map under a motion model."""

    motion: str
    allowable: frozenset
    cell_of: dict
    positions_per_cell: Counter

    @property
    def units(self) -> str:
        return "cells" if self.motion == "cells" else "pixel positions"


def _motion_key(motion: dict[str, Any]) -> tuple:
    name = motion.get("motion", "cells")
    if name == "cells":
        return ("cells",)
    return (name, motion.get("cell_px"), motion.get("step_px"), motion.get("block_px"))


@lru_cache(maxsize=64)
def geometry(rows: tuple[str, ...], motion_key: tuple) -> Geometry | None:
    """The allowable positions of one block on a map (``World.all_positions``); None if the map or
    the motion model cannot be built."""
    from bibr_tui.world.motion import PIXELS, Motion, MotionError, make_world

    try:
        grid = parse_map("name: x\n\n" + "\n".join(rows) + "\n")
        if motion_key[0] == "cells":
            motion: Any = "cells"
        elif motion_key == ("pixels", PIXELS.cell_px, PIXELS.step_px, PIXELS.block_px):
            motion = PIXELS
        else:
            name, cp, sp, bp = motion_key
            motion = Motion(name, cell_px=int(cp), step_px=int(sp), block_px=int(bp), tick_ms=PIXELS.tick_ms,
                            position_axes=PIXELS.position_axes)
        world = make_world(grid, motion)
        positions = world.all_positions()
    except (MapError, MotionError, TypeError, ValueError):
        return None
    cell_of = {p: world.cell_of(p) for p in positions}
    return Geometry(motion_key[0], frozenset(positions), cell_of, Counter(cell_of.values()))


_POSITIONS = itemgetter("positions")


def visited_positions(ep: dict[str, Any], agents: Iterable[int]) -> set[tuple[int, int]]:
    """The positions the given blocks held in an episode: every tick's (before its move) and the final."""
    out: set[tuple[int, int]] = set()
    ticks = ep["ticks"]
    for i in agents:  # C-level iteration: this is the report's inner loop (~10,000 ticks per session)
        out.update(map(tuple, map(itemgetter(i), map(_POSITIONS, ticks))))
        out.add(tuple(ep["final_positions"][i]))
    return out


# --- the report: one session at a time ------------------------------------------------------------------


def _game_times(g: dict[str, Any], method: str) -> tuple[list[float], list[float], float | None, float]:
    """Active seconds of a game: of each complete demonstration, of each round (every attempt, also
    abandoned and timed-out ones), up to the first full round (None if the game never learned that
    round), and of the whole game."""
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
    return demos, rounds, (first if reached else None), total


class _Times:
    """Active demonstration time (seconds): per demonstration, per round, to the first full round, per game."""

    KEYS = ("per_demonstration", "per_round", "first_full_round", "per_game")

    def __init__(self) -> None:
        self.per_demonstration = Running()
        self.per_round = Running()
        self.first_full_round = Running()
        self.per_game = Running()

    def add(self, values: tuple[list[float], list[float], float | None, float]) -> None:
        demos, rounds, first, total = values
        for s in demos:
            self.per_demonstration.add(s)
        for s in rounds:
            self.per_round.add(s)
        if first is not None:
            self.first_full_round.add(first)
        self.per_game.add(total)

    def result(self) -> dict[str, Any]:
        return {k: getattr(self, k).ci("1.96sem") for k in self.KEYS}


class _Pilot:
    """One method of Experiment 1 (Table I)."""

    def __init__(self) -> None:
        self.subjects = 0
        self.demos = {k: Running() for k in ("steps", "turns", "bumps")}
        self.rollouts = {k: Running() for k in ("success_rate", "steps", "turns", "bumps")}
        self.successes = 0
        self.times = _Times()

    def result(self) -> dict[str, Any]:
        n = self.rollouts["success_rate"].n
        return {
            "subjects": self.subjects,
            "demonstrations": {"count": self.demos["steps"].n,
                               **{k: r.ci("1.96sem") for k, r in self.demos.items()}},
            "rollouts": {"count": n, "success_percent": binomial(self.successes, n),
                         **{k: r.ci("1.96sem") for k, r in self.rollouts.items()}},
            "time": self.times.result(),
        }


class _Cell:
    """One map × method of Experiment 2 (Fig. 3–7)."""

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

    def rating_values(self) -> list[float]:
        return [float(v) for v, k in sorted(self.ratings.items()) for _ in range(k)]

    def result(self, method: str) -> dict[str, Any]:
        n = self.subjects
        geo = self.geometry
        return {
            "subjects": n,
            "first_full_round": first_full_round(method),
            "first_full_round_success": (self.first / n) if n else None,
            "first_full_round_successes": self.first,
            "first_full_round_success_percent": binomial(self.first, n),
            "final_success": (self.final / n) if n else None,
            "final_successes": self.final,
            "final_success_percent": binomial(self.final, n),
            "steps": self.steps.ci("1.96sem"),
            "turns": self.turns.ci("1.96sem"),
            "difficulty": Running(self.rating_values()).ci("t95"),
            "coverage": {
                "pooled": (len(self.visits.keys() & geo.allowable) / len(geo.allowable))
                if geo and geo.allowable and n else None,
                "per_subject": self.per_subject.summary(),
                "visited_positions": len(self.visits),
                "allowable_positions": len(geo.allowable) if geo else None,
                "units": geo.units if geo else None,
                "demonstrations": self.demonstrations,
            },
            "time": self.times.result(),
        }


def _heat_cells(cell: _Cell) -> dict[tuple[int, int], float]:
    """The heat map's value per map cell, from the coverage counts: the mean, over the allowable
    positions whose block centre lies in the cell, of the complete demonstrations that visited the
    position (absent: no position of the cell visited, the cell adds nothing to coverage)."""
    geo = cell.geometry
    if geo is None:
        return {}
    sums: Counter = Counter()
    for pos, k in cell.visits.items():
        c = geo.cell_of.get(pos)  # None: a position of another grid recorded under the same map name
        if c is not None:
            sums[c] += k
    return {c: s / geo.positions_per_cell[c] for c, s in sums.items()}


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


class ReportBuilder:
    """The report's figures, fed one session at a time (:meth:`add`); :meth:`result` gives the report.

    Keeps per figure only running sums and counts, the survey ratings' histogram and, for coverage,
    the positions visited per map × method with their counts (bounded by the maps): nothing grows
    with the number of sessions but the list of unreadable files."""

    def __init__(self, *, include_simulated: bool = False, motion: str = "pixels"):
        self.include_simulated = include_simulated
        self.motion = motion
        self.unreadable: list[tuple[str, str]] = []
        self.excluded = {"simulated_sessions": 0, "unfinished_sessions": 0, "play_sessions": 0,
                         "other_motion_sessions": 0, "practice_games": 0, "games_not_finished": 0}
        self.counts: Counter = Counter()  # within, between; started_/completed_/subjects_/failed_<method>
        self.pilot = {m: _Pilot() for m in METHODS}
        self.cells: dict[str, dict[str, _Cell]] = {}
        self.maps_rows: dict[str, list[str]] = {}
        self.minutes = Running()

    def add_unreadable(self, path: str, reason: str) -> None:
        self.unreadable.append((path, reason))

    def add(self, rec: dict[str, Any], path: str = "") -> None:
        """One session record (as :func:`read_session` checked it). A record that breaks half-way
        through is counted as unreadable and changes no figure: everything is computed first, then
        applied."""
        try:
            ops = self._stage(rec)
        except _MALFORMED as exc:
            self.add_unreadable(path or str(rec.get("session_id", "?")), f"malformed: {exc!r}")
            return
        for op in ops:
            op()

    # --- one session, staged -------------------------------------------------------------------------
    def _stage(self, s: dict[str, Any]) -> list:
        ops: list = []
        count = self.counts

        def bump(counter: Counter | dict, key: str) -> None:
            ops.append(lambda: counter.__setitem__(key, counter[key] + 1))

        ex = self.excluded
        if session_motion(s)["motion"] != self.motion:
            bump(ex, "other_motion_sessions")
            return ops
        if s["simulated"] and not self.include_simulated:
            bump(ex, "simulated_sessions")
            return ops
        if not s["finished_at"]:
            bump(ex, "unfinished_sessions")
            if s["protocol"] != "play" and s["condition"] in METHODS:
                bump(count, "started_" + s["condition"])
            return ops
        if s["protocol"] == "play":
            bump(ex, "play_sessions")
            return ops
        games = []
        for g in s["games"]:
            if g["practice"]:
                bump(ex, "practice_games")
            elif g["status"] == "in_progress":
                bump(ex, "games_not_finished")
            else:
                games.append(g)
        if s["condition"] == "within":
            bump(count, "within")
            for m in sorted({g["method"] for g in games} & set(METHODS)):
                ops.append(lambda m=m: setattr(self.pilot[m], "subjects", self.pilot[m].subjects + 1))
            for g in games:
                if g["method"] in METHODS:
                    ops.append(self._stage_pilot_game(g))
            return ops
        bump(count, "between")
        if s["condition"] in METHODS:
            bump(count, "started_" + s["condition"])
            bump(count, "completed_" + s["condition"])
        if not s["simulated"]:
            minutes = _minutes(s.get("started_at"), s.get("finished_at"))
            if minutes is not None:
                ops.append(lambda: self.minutes.add(minutes))
        failed = False
        methods = set()
        session_key = _motion_key(session_motion(s))
        for g in games:
            m = g["method"]
            if m not in METHODS:
                continue
            methods.add(m)
            key = _motion_key(g["motion"]) if isinstance(g.get("motion"), dict) else session_key
            op, succeeded = self._stage_factorial_game(g, m, key, _rating(s, g["label"]))
            ops.append(op)
            failed |= not succeeded
        for m in sorted(methods):
            bump(count, "subjects_" + m)
            if failed:
                bump(count, "failed_" + m)
        return ops

    def _stage_pilot_game(self, g: dict[str, Any]):
        acc = self.pilot[g["method"]]
        demo_vals = []
        roll_vals = []
        for r in g["rounds"]:
            agents = r["demonstrated_agents"]
            for d in r["demonstrations"]:
                if d["status"] == "complete":
                    demo_vals.append(tuple(agent_mean(d, k, agents) for k in ("steps", "turns", "bumps")))
            ro = r.get("rollout")
            if ro:
                roll_vals.append((bool(ro["success"]), float(ro["success_rate"]),
                                  *(agent_mean(ro, k, (0, 1)) for k in ("steps", "turns", "bumps"))))
        times = _game_times(g, g["method"])

        def apply() -> None:
            for vals in demo_vals:
                for k, v in zip(("steps", "turns", "bumps"), vals):
                    acc.demos[k].add(v)
            for ok, *vals in roll_vals:
                acc.successes += ok
                for k, v in zip(("success_rate", "steps", "turns", "bumps"), vals):
                    acc.rollouts[k].add(v)
            acc.times.add(times)
        return apply

    def _stage_factorial_game(self, g: dict[str, Any], m: str, motion_key: tuple, rating: int | None):
        map_name = g["map"]
        rows = tuple(g["map_rows"])
        geo = geometry(rows, motion_key)
        succ = [r for r in g["rounds"] if r.get("rollout") and r["rollout"]["success"]]
        first = bool(succ) and min(r["index"] for r in succ) <= first_full_round(m)
        last = max(succ, key=lambda r: r["index"])["rollout"] if succ else None
        steps = agent_mean(last, "steps", (0, 1)) if last else None
        turns = agent_mean(last, "turns", (0, 1)) if last else None
        allowable = geo.allowable if geo else frozenset()
        # the demonstrated block(s) only: in BIBR the other block is the computer's
        visited = [visited_positions(d, r["demonstrated_agents"]) & allowable
                   for r in g["rounds"] for d in r["demonstrations"] if d["status"] == "complete"]
        mine = set().union(*visited)
        times = _game_times(g, m)

        def apply() -> None:
            c = self.cells.setdefault(map_name, {}).setdefault(m, _Cell())
            self.maps_rows.setdefault(map_name, list(rows))
            c.geometry = c.geometry or geo
            c.subjects += 1
            c.first += first
            c.final += bool(succ)
            if last is not None:
                c.steps.add(steps)
                c.turns.add(turns)
            if rating is not None:
                c.ratings[rating] += 1
            c.demonstrations += len(visited)
            for v in visited:
                c.visits.update(v)
            if allowable:
                c.per_subject.add(len(mine) / len(allowable))
            c.times.add(times)
        return apply, bool(succ)

    # --- the report ------------------------------------------------------------------------------------
    def result(self) -> dict[str, Any]:
        pilot: dict[str, Any] = {m: self.pilot[m].result() for m in METHODS}
        pb, pj = self.pilot["bibr"], self.pilot["joint"]
        pilot["tests"] = {
            "demonstrations": {k: welch(pb.demos[k], pj.demos[k]) for k in pb.demos},
            "rollouts": {"success_percent": fisher(pb.successes, pb.rollouts["success_rate"].n,
                                                   pj.successes, pj.rollouts["success_rate"].n),
                         **{k: welch(pb.rollouts[k], pj.rollouts[k]) for k in pb.rollouts}},
        }
        factorial: dict[str, Any] = {}
        heat: dict[str, dict[str, dict[tuple[int, int], float]]] = {}
        for map_name in sorted(self.cells):
            per = self.cells[map_name]
            for m in METHODS:
                per.setdefault(m, _Cell())
            geo = next((c.geometry for c in per.values() if c.geometry), None)
            for c in per.values():
                c.geometry = c.geometry or geo
            factorial[map_name] = {m: per[m].result(m) for m in METHODS}
            fb, fj = per["bibr"], per["joint"]
            factorial[map_name]["tests"] = {
                "first_full_round_success": fisher(fb.first, fb.subjects, fj.first, fj.subjects),
                "final_success": fisher(fb.final, fb.subjects, fj.final, fj.subjects),
                "steps": welch(fb.steps, fj.steps),
                "turns": welch(fb.turns, fj.turns),
                "difficulty": mann_whitney(fb.rating_values(), fj.rating_values()),
                "coverage_per_subject": welch(fb.per_subject, fj.per_subject),
                "time_first_full_round": welch(fb.times.first_full_round, fj.times.first_full_round),
            }
            heat[map_name] = {m: _heat_cells(per[m]) for m in METHODS}
        c = self.counts
        rep = {
            "included": {"within_sessions": c["within"], "between_sessions": c["between"],
                         "simulated_included": self.include_simulated, "motion": self.motion},
            "excluded": {"unreadable": len(self.unreadable), **self.excluded},
            "unreadable": [{"path": p, "reason": why} for p, why in self.unreadable],
            "participants": {
                "pilot": {m: self.pilot[m].subjects for m in METHODS},
                "started": {m: c["started_" + m] for m in METHODS},
                "completed": {m: c["completed_" + m] for m in METHODS},
                "ultimate_failure": {m: binomial(c["failed_" + m], c["subjects_" + m]) for m in METHODS},
                "ultimate_failure_test": fisher(c["failed_bibr"], c["subjects_bibr"],
                                                c["failed_joint"], c["subjects_joint"]),
                "minutes": self.minutes.ci("1.96sem"),
            },
            "pilot": pilot,
            "factorial": factorial,
            "_heat": heat,
            "_maps": dict(self.maps_rows),
        }
        rep["paper"] = paper_rows(rep)
        return rep


def build(loaded: Loaded, *, include_simulated: bool = False, motion: str = "pixels") -> dict[str, Any]:
    """The report over the sessions of one motion model (the others are counted as excluded: a step
    of 2 px and a step of one cell do not average)."""
    b = ReportBuilder(include_simulated=include_simulated, motion=motion)
    for path, why in loaded.unreadable:
        b.add_unreadable(path, why)
    for s in loaded.sessions:
        b.add(s)
    return b.result()


def build_from_dir(data_dir: Path, *, include_simulated: bool = False, motion: str = "pixels") -> dict[str, Any]:
    """:func:`build` reading the data dir one session file at a time (memory: one record)."""
    b = ReportBuilder(include_simulated=include_simulated, motion=motion)
    with _gc_paused():
        for path, rec, problem in iter_sessions(data_dir):
            if rec is None:
                b.add_unreadable(path, problem or "unreadable")
            else:
                b.add(rec, path)
            del rec
    return b.result()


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


def episode_rows(loaded: Loaded, *, include_simulated: bool = False) -> list[dict[str, Any]]:
    """Tidy rows, one per episode, of the sessions the figures use (practice kept, flagged)."""
    return [row for s in loaded.sessions if _rows_wanted(s, include_simulated) for row in session_episode_rows(s)]


def write_episode_csv(data_dir: Path, out: TextIO, *, include_simulated: bool = False) -> list[tuple[str, str]]:
    """:func:`to_csv` of :func:`episode_rows`, written as each session file is read (memory: one
    record); returns the unreadable files with the reason."""
    unreadable: list[tuple[str, str]] = []
    w = csv.DictWriter(out, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    with _gc_paused():
        for path, rec, problem in iter_sessions(data_dir):
            if rec is None:
                unreadable.append((path, problem or "unreadable"))
                continue
            if not _rows_wanted(rec, include_simulated):
                continue
            try:
                rows = session_episode_rows(rec)
            except _MALFORMED as exc:
                unreadable.append((path, f"malformed: {exc!r}"))
                continue
            w.writerows(rows)
            del rec, rows
    return unreadable


# --- the paper's figures ---------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def paper_figures() -> dict[str, Any]:
    """bibr_tui/study/paper_figures.toml: every number the paper publishes, with where it is printed."""
    import tomllib

    return tomllib.loads(files("bibr_tui.study").joinpath("paper_figures.toml").read_text(encoding="utf-8"))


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
    key = ("cells",) if rep["included"]["motion"] == "cells" else ("pixels", 30, 2, 18)
    geo = geometry(tuple(grid.rows), key)
    return len(geo.allowable) if geo else None


def _ours(rep: dict[str, Any], metric: str, map_name: str | None) -> tuple[dict[str, Any], Any, str | None]:
    """Our figure for a paper metric: ({bibr, joint, total}: side), p, direction (None: from the sides)."""
    part = rep["participants"]
    sides: dict[str, Any] = {}
    p = None
    direction = None
    if metric in ("participants.pilot", "participants.started", "participants.completed"):
        d = part[metric.split(".")[1]]
        sides = {m: _side(d[m]) for m in METHODS}
        if metric != "participants.pilot":
            sides["total"] = _side(sum(d.values()))
    elif metric == "participants.minutes":
        sides = {"total": _from_ci(part["minutes"])}
    elif metric == "positions.per_block":
        sides = {"total": _side(_positions_of(rep, map_name) if map_name else None)}
    elif metric.startswith("pilot."):
        _, kind, key = metric.split(".")
        if key == "count":
            sides = {m: _side(rep["pilot"][m][kind]["count"]) for m in METHODS}
        else:
            sides = {m: _from_ci(rep["pilot"][m][kind][key]) for m in METHODS}
            p = rep["pilot"]["tests"][kind][key]["p"]
    elif metric == "factorial.ultimate_failure":
        sides = {m: _from_ci(part["ultimate_failure"][m]) for m in METHODS}
        p = part["ultimate_failure_test"]["p"]
    elif metric.startswith("factorial."):
        key = metric.split(".", 1)[1]
        fac = rep["factorial"].get(map_name or "")
        if key in ("steps_fewer", "turns_fewer"):
            base = key.split("_")[0]
            b = fac["bibr"][base]["mean"] if fac else None
            j = fac["joint"][base]["mean"] if fac else None
            value = 100 * (j - b) / j if b is not None and j else None
            sides = {"total": _side(value, None, None)}
            direction = None if value is None else ("bibr<joint" if value > 0 else
                                                    "bibr>joint" if value < 0 else "bibr=joint")
            p = fac["tests"][base]["p"] if fac else None
        elif fac is None:
            sides = {m: _side(None, None, 0) for m in METHODS}
        else:
            test_key = {"coverage": "coverage_per_subject", "time_first_full_round": "time_first_full_round"}
            for m in METHODS:
                f = fac[m]
                if key in ("first_full_round_success", "final_success"):
                    sides[m] = _from_ci(f[key + "_percent"])
                elif key == "coverage":
                    pooled = f["coverage"]["pooled"]
                    sides[m] = _side(None if pooled is None else 100 * pooled, None, f["subjects"])
                elif key == "time_first_full_round":
                    sides[m] = _from_ci(f["time"]["first_full_round"])
                else:
                    sides[m] = _from_ci(f[key])
            p = fac["tests"][test_key.get(key, key)]["p"]
    else:
        raise KeyError(f"paper_figures.toml: unknown metric {metric!r}")
    return sides, p, direction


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


def paper_rows(rep: dict[str, Any]) -> list[dict[str, Any]]:
    """Every figure of paper_figures.toml beside ours (one row per matching map of the data dir)."""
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
        for map_name in maps:
            ours, p, ours_dir = _ours(rep, f["metric"], map_name)
            if ours_dir is None and "bibr" in ours and "joint" in ours:
                ours_dir = _direction(ours["bibr"]["value"], ours["joint"]["value"])
            paper_dirs = _paper_directions(f)
            claim = f.get("claim", "")
            if any(f["metric"].startswith(x) or f["metric"].endswith(x) for x in _NO_DIRECTION):
                agrees, paper_dirs, ours_dir = "–", [], None
            elif claim.startswith("no significant difference"):
                agrees = "no data" if p is None else ("n.s.: yes" if p >= 0.05 else "n.s.: no")
            elif not paper_dirs:
                agrees = "–"
            elif ours_dir is None:
                agrees = "no data"
            elif len(paper_dirs) > 1:
                agrees = "paper inconsistent"
            else:
                agrees = "yes" if ours_dir == paper_dirs[0] else "no"
            paper = {k: dict(f[k]) for k in ("bibr", "joint", "total") if k in f}
            out.append({
                "id": f["id"], "where": f["where"], "quantity": f["quantity"], "task": task, "map": map_name,
                "metric": f["metric"], "unit": f.get("unit"), "interval": f.get("interval"),
                "ours_interval": _OURS_INTERVAL.get(f["metric"], "1.96 SEM"),
                "claim": claim or None, "note": f.get("note"),
                "paper": paper, "ours": ours,
                "paper_direction": paper_dirs or None, "ours_direction": ours_dir, "agrees": agrees, "p": p,
            })
    return out


PAPER_CSV_COLUMNS = ("id", "where", "quantity", "map", "unit", "interval",
                     "paper_bibr", "paper_bibr_pm", "paper_bibr_n", "ours_bibr", "ours_bibr_pm", "ours_bibr_n",
                     "paper_joint", "paper_joint_pm", "paper_joint_n", "ours_joint", "ours_joint_pm", "ours_joint_n",
                     "paper_total", "ours_total", "ours_total_n", "paper_direction", "ours_direction", "agrees", "p",
                     "paper_conflicts")


def paper_csv(rep: dict[str, Any]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PAPER_CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rep["paper"]:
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
        w.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


# --- output --------------------------------------------------------------------------------------------

def public(report: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in report.items() if not k.startswith("_")}


def to_json(report: dict[str, Any]) -> str:
    return json.dumps(public(report), indent=2)


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def _fmt(d: dict[str, Any] | None, key: str = "half_width", digits: int = 2, n: bool = False) -> str:
    if not d or d.get("mean") is None:
        return "no data"
    spread = d.get(key)
    out = f"{d['mean']:.{digits}f}" + (f" ± {spread:.{digits}f}" if spread is not None else "")
    return out + (f" (n={d['n']})" if n else "")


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


def print_paper(report: dict[str, Any], console) -> None:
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
    for r in report["paper"]:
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


def print_text(report: dict[str, Any], console=None, *, paper: bool = False) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    if console is None:
        import os
        import sys

        # piped or redirected: rich's 80 columns would wrap every table cell; a terminal keeps its width
        wide = not sys.stdout.isatty() and not os.environ.get("COLUMNS")
        console = Console(highlight=False, width=REPORT_WIDTH if wide else None)
    inc, exc = report["included"], report["excluded"]
    console.print(Text("bibr-tui report", style="bold"))
    console.print(Text(f"Sessions used ({inc['motion']} motion model): {inc['within_sessions']} within "
                       f"(Experiment 1), {inc['between_sessions']} between (Experiment 2); simulated sessions "
                       f"{'included' if inc['simulated_included'] else 'excluded'}."))
    console.print(Text("Left out: " + ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in exc.items())))
    for u in report["unreadable"]:
        console.print(Text(f"  unreadable: {u['path']}: {u['reason']}", style="yellow"))
    if paper:
        print_paper(report, console)
        return

    if not inc["within_sessions"]:
        console.print(Text("Table I: no within-subject (Experiment 1, pilot) sessions."))
    t = Table(title=Text("Table I — pilot (Experiment 1): demonstrations and learned rollouts, mean ± 1.96 SEM "
                         "(successes: ± 1.96 binomial SE)"))
    for col in ("", "method", "trials", "successes %", "success rate", "time steps", "turns", "bumps"):
        t.add_column(Text(col))
    for kind in ("demonstrations", "rollouts"):
        for m in METHODS:
            d = report["pilot"][m][kind]
            t.add_row(*(Text(x) for x in (
                "demos" if kind == "demonstrations" else "learned", m, str(d["count"]),
                _fmt(d.get("success_percent")) if kind == "rollouts" else "n/a",
                _fmt(d.get("success_rate")) if kind == "rollouts" else "n/a",
                _fmt(d["steps"]), _fmt(d["turns"]), _fmt(d["bumps"]))))
    if inc["within_sessions"]:
        console.print(t)

    fac = report["factorial"]
    times = Table(title=Text("Demonstration time — seconds of active time (first movement key to last tick), "
                             "mean ± 1.96 SEM (n)"))
    for col in ("experiment", "map", "method", "per demonstration", "per round", "to the first full round",
                "per game"):
        times.add_column(Text(col))
    if inc["within_sessions"]:
        for m in METHODS:
            tm = report["pilot"][m]["time"]
            times.add_row(*(Text(x) for x in ("1 (Table I)", "pilot games", m,
                                              *(_fmt(tm[k], n=True) for k in _Times.KEYS))))
    for map_name, per in fac.items():
        for m in METHODS:
            tm = per[m]["time"]
            times.add_row(*(Text(x) for x in ("2", map_name, m, *(_fmt(tm[k], n=True) for k in _Times.KEYS))))
    if not fac:
        if inc["within_sessions"]:
            console.print(times)
        console.print(Text("Fig. 3-7: no between-subject (Experiment 2, factorial) sessions."))
        return
    t3 = Table(title=Text("Fig. 3 — factorial (Experiment 2): subjects whose learned policy succeeded "
                          "(± 1.96 binomial SE)"))
    for col in ("map", "method", "subjects", "after first full round", "by the last round"):
        t3.add_column(Text(col))
    t45 = Table(title=Text("Fig. 4–7 — final successful rollout (mean ± 1.96 SEM), difficulty (mean ± 95 % CI), "
                           "coverage of the allowable positions"))
    for col in ("map", "method", "n", "steps", "turns", "difficulty (1–5)", "coverage"):
        t45.add_column(Text(col))
    tests = Table(title=Text("Tests between methods (bibr vs joint)"))
    for col in ("map", "first full round (Fisher)", "last round (Fisher)", "steps (Welch)", "turns (Welch)",
                "difficulty (Mann–Whitney)", "coverage per subject (Welch)"):
        tests.add_column(Text(col))
    for map_name, per in fac.items():
        for m in METHODS:
            d = per[m]
            ff, fl = d["first_full_round_success_percent"], d["final_success_percent"]
            t3.add_row(*(Text(x) for x in (map_name, m, str(d["subjects"]),
                                           f"{_fmt(ff)} % (round {d['first_full_round']})" if ff["n"] else "no data",
                                           f"{_fmt(fl)} %" if fl["n"] else "no data")))
            t45.add_row(*(Text(x) for x in (map_name, m, str(d["steps"]["n"]), _fmt(d["steps"]),
                                            _fmt(d["turns"]), _fmt(d["difficulty"]),
                                            _frac(d["coverage"]["pooled"]))))
        ts = per["tests"]
        tests.add_row(*(Text(x) for x in (map_name, _p(ts["first_full_round_success"]), _p(ts["final_success"]),
                                          _p(ts["steps"]), _p(ts["turns"]), _p(ts["difficulty"]),
                                          _p(ts["coverage_per_subject"]))))
    console.print(t3)
    console.print(t45)
    console.print(tests)
    console.print(times)
    for map_name in fac:
        for m in METHODS:
            cov = fac[map_name][m]["coverage"]
            console.print(Text(f"Fig. 7 — coverage by the demonstrated block(s): {map_name}, {m}: "
                               f"{_frac(cov['pooled'])} of {cov['allowable_positions']} allowable "
                               f"{cov['units'] or 'positions'} ({cov['demonstrations']} complete demonstrations; "
                               "## wall, ·· no position visited, ░▒▓█ more demonstrations per position)",
                               style="bold"))
            console.print(heat_map(report["_maps"][map_name], report["_heat"][map_name][m]))
