"""Running sums over the sessions, one per result: :class:`TimesSums` → :class:`~.results.Times`,
:class:`PilotSums` → :class:`~.results.PilotMethod` (one method of Table I), :class:`FactorialSums`
→ :class:`~.results.FactorialMethod` (one map × method of Fig. 3–7), :class:`People` → the counts of
:class:`~.results.Participants`. Each keeps O(1) numbers per figure (Welford means and variances,
counts), the survey ratings' histogram and, for coverage, the positions visited with their counts
(bounded by the map), so nothing grows with the number of sessions.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping

from bibr_tui.records.views import SessionRecord
from bibr_tui.report.compute import (
    EPISODE_METRICS,
    FactorialGame,
    GameTimes,
    PilotGame,
    SessionFigures,
    first_full_round,
)
from bibr_tui.report.geometry import Geometry, MapCell
from bibr_tui.report.levels import PersonValues, PilotPeople
from bibr_tui.report.levels import factorial_result as factorial_people_result
from bibr_tui.report.results import BumpCount, Coverage, FactorialMap, FactorialMethod, Pilot, PilotMethod, Times
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import Running, binomial, fisher, mann_whitney, welch


class TimesSums:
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


class PilotSums:
    """Running sums of one method of Experiment 1 (Table I)."""

    ROLLOUT_METRICS = ("success_rate", *EPISODE_METRICS)

    def __init__(self) -> None:
        self.subjects = 0
        self.demos = {k: Running() for k in EPISODE_METRICS}
        self.rollouts = {k: Running() for k in self.ROLLOUT_METRICS}
        self.successes = 0
        self.times = TimesSums()
        #: bumps per hit of the same episodes, and the games by how they counted bumps (tick, hit)
        self.demo_hits = Running()
        self.rollout_hits = Running()
        self.bump_counts: Counter = Counter()

    def add(self, g: PilotGame) -> None:
        for vals in g.demonstrations:
            for k, v in zip(EPISODE_METRICS, vals, strict=True):
                self.demos[k].add(v)
        for ok, *vals in g.rollouts:
            self.successes += ok
            for k, v in zip(self.ROLLOUT_METRICS, vals, strict=True):
                self.rollouts[k].add(v)
        self.times.add(g.times)
        for v in g.demonstration_hits:
            self.demo_hits.add(v)
        for v in g.rollout_hits:
            self.rollout_hits.add(v)
        if g.bump_count is not None:
            self.bump_counts[g.bump_count] += 1

    def metric_sums(self, per_hit: bool) -> tuple[dict[str, Running], dict[str, Running]]:
        """The running sums of the demonstrations' and the rollouts' metrics, bumps per hit if ``per_hit``."""
        if not per_hit:
            return self.demos, self.rollouts
        return {**self.demos, "bumps": self.demo_hits}, {**self.rollouts, "bumps": self.rollout_hits}

    def result(self, per_hit: bool = False) -> PilotMethod:
        demos, rollouts = self.metric_sums(per_hit)
        n = rollouts["success_rate"].n
        return PilotMethod(
            subjects=self.subjects, demonstrations=demos["steps"].n,
            demonstration_metrics={k: r.ci("1.96sem") for k, r in demos.items()},
            rollouts=n, success_percent=binomial(self.successes, n),
            rollout_metrics={k: r.ci("1.96sem") for k, r in rollouts.items()},
            time=self.times.result())


def pilot_result(pilot: Mapping[str, PilotSums], people: PilotPeople | None = None) -> Pilot:
    """Table I (and at the participant level, from ``people``). Its bumps as the games recorded them when
    all counted alike; per hit for all when they mix (a mean of ticks and hits means neither; the per-tick
    flags give every game's hits)."""
    games = pilot["bibr"].bump_counts + pilot["joint"].bump_counts
    bump_count = BumpCount({"tick": games["tick"], "hit": games["hit"]})
    per_hit = bump_count.recounted > 0
    (bd, br), (jd, jr) = pilot["bibr"].metric_sums(per_hit), pilot["joint"].metric_sums(per_hit)
    pb, pj = pilot["bibr"], pilot["joint"]
    return Pilot(
        methods={m: pilot[m].result(per_hit) for m in METHODS},
        demonstration_tests={k: welch(bd[k], jd[k]) for k in bd},
        rollout_tests={"success_percent": fisher(pb.successes, br["success_rate"].n, pj.successes, jr["success_rate"].n),
                       **{k: welch(br[k], jr[k]) for k in br}},
        bump_count=bump_count, participant_level=(people or PilotPeople()).result(per_hit))


class FactorialSums:
    """Running sums of one map × method of Experiment 2 (Fig. 3–7)."""

    def __init__(self) -> None:
        self.subjects = 0
        self.first = 0
        self.final = 0
        #: the participants counted (a protocol may have two games on one map: one subject, not two)
        self.people: set[str] = set()
        self.steps = Running()
        self.turns = Running()
        self.ratings: Counter = Counter()
        self.visits: Counter = Counter()  # position -> complete demonstrations that visited it
        self.per_subject = Running()
        self.demonstrations = 0
        self.geometry: Geometry | None = None
        self.times = TimesSums()

    def add(self, g: FactorialGame, who: str | None = None) -> None:
        """``who``: the participant (:func:`~bibr_tui.report.levels.pid_of`); a participant is one subject
        of a map x method, their successes those of their first game there."""
        self.geometry = self.geometry or g.geometry
        if who is None or who not in self.people:
            self.subjects += 1
            self.first += g.first_full_round_success
            self.final += g.final_success
        if who is not None:
            self.people.add(who)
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

    def result(self, method: str, geo: Geometry | None) -> FactorialMethod:
        """``geo``: this map's geometry as this method recorded it, or as the other method did when this
        one has none."""
        n = self.subjects
        return FactorialMethod(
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

    def heat(self, geo: Geometry | None) -> dict[MapCell, float]:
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


def map_result(per: Mapping[str, FactorialSums], people: Mapping[str, PersonValues] | None = None,
               ) -> tuple[FactorialMap, dict[str, dict[MapCell, float]]]:
    """Fig. 3–7 of one map from the sums of its methods (a method nobody played: empty), at the participant
    level from ``people`` (per method), and its heat maps."""
    sums = {m: per.get(m) or FactorialSums() for m in METHODS}
    shared = next((f.geometry for f in sums.values() if f.geometry), None)
    geos = {m: f.geometry or shared for m, f in sums.items()}
    fb, fj = sums["bibr"], sums["joint"]
    tests = {
        "first_full_round_success": fisher(fb.first, fb.subjects, fj.first, fj.subjects),
        "final_success": fisher(fb.final, fb.subjects, fj.final, fj.subjects),
        "steps": welch(fb.steps, fj.steps),
        "turns": welch(fb.turns, fj.turns),
        "difficulty": mann_whitney(fb.rating_values(), fj.rating_values()),
        "coverage_per_subject": welch(fb.per_subject, fj.per_subject),
        "time_first_full_round": welch(fb.times.first_full_round, fj.times.first_full_round),
    }
    figures = FactorialMap({m: f.result(m, geos[m]) for m, f in sums.items()}, tests,
                           factorial_people_result(people or {}))
    return figures, {m: f.heat(geos[m]) for m, f in sums.items()}


#: a session left out whole for one of these is not a participant's (another motion model, simulated, play)
_NOT_A_PARTICIPANTS = frozenset({"other_motion_sessions", "simulated_sessions", "play_sessions"})


class People:
    """Participants by id (one participant, one condition): who started and who completed Experiment 2,
    each id counted once, by the condition of its first such session (oldest ``started_at``); and the ids
    with more than one session. Keeps per id its session ids and two conditions."""

    def __init__(self) -> None:
        self.sessions: dict[str, list[tuple[str, str]]] = {}  # id -> [(started_at, session id)]
        self.started: dict[str, tuple[tuple[str, str], str]] = {}  # id -> (first key, condition)
        self.completed: dict[str, tuple[tuple[str, str], str]] = {}

    def add(self, s: SessionRecord, figures: SessionFigures) -> None:
        if _NOT_A_PARTICIPANTS & set(figures.excluded):
            return
        # (letter case aside, as participants.same_id: P1 and p1 are one person)
        pid, key = str(s.participant_id).lower(), (str(s.started_at), str(s.session_id))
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

