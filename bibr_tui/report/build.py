"""The report over data dirs: :func:`build_from_dirs` reads the session files one at a time and feeds
each record to a :class:`ReportBuilder`, whose :meth:`~ReportBuilder.result` is the
:class:`~bibr_tui.report.results.Report`. Memory: one record, plus the running sums of :mod:`.sums`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

from bibr_tui.records.read import SessionSource, SourceLog, SourcesSummary, gc_paused, iter_prepared
from bibr_tui.records.views import SessionRecord
from bibr_tui.report.compute import MALFORMED, SessionFigures, session_figures
from bibr_tui.report.family import with_holm
from bibr_tui.report.geometry import MapCell
from bibr_tui.report.levels import PersonValues, PilotPeople, factorial_values, pid_of
from bibr_tui.report.multilateral import IbrGame, MultilateralSums, multilateral_games
from bibr_tui.report.results import Exclusions, FactorialMap, Included, Participants, Report
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import Running, binomial, fisher
from bibr_tui.report.sums import FactorialSums, People, PilotSums, map_result, pilot_result


class Who(NamedTuple):
    """A session's participant, start and id: what the report counts of it beyond its figures."""

    participant_id: Any
    started_at: Any
    session_id: Any


class SessionPart(NamedTuple):
    """What one session adds to the report (:func:`session_part`), worked out whole."""

    who: Who
    figures: SessionFigures
    groups: tuple[IbrGame, ...]


def session_part(rec: dict[str, Any], *, motion: str, include_simulated: bool) -> SessionPart | str:
    """One checked record's :class:`SessionPart`, or why it is unreadable (``malformed: …``): a record
    that breaks half-way through adds nothing. Small, so that a worker process sends it back."""
    try:
        s = SessionRecord.of(rec)
        figures = session_figures(s, motion=motion, include_simulated=include_simulated)
        groups = multilateral_games(s, motion=motion, include_simulated=include_simulated)
    except MALFORMED as exc:
        return f"malformed: {exc!r}"
    return SessionPart(Who(s.participant_id, s.started_at, s.session_id), figures, groups)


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
        self.pilot = {m: PilotSums() for m in METHODS}
        self.factorial: dict[str, dict[str, FactorialSums]] = {}
        self.maps_rows: dict[str, tuple[str, ...]] = {}
        self.minutes = Running()
        self.people = People()
        #: the participant level (:mod:`.levels`): Table I per participant, Fig. 3-7 per map x method
        self.pilot_people = PilotPeople()
        self.factorial_people: dict[str, dict[str, PersonValues]] = {}
        self.multilateral = MultilateralSums()

    def add_unreadable(self, path: str, reason: str) -> None:
        self.unreadable.append((path, reason))

    def add_source(self, src: SessionSource) -> None:
        """A file as :func:`~bibr_tui.records.read.iter_session_sources` read it."""
        if src.record is None:
            self.add_unreadable(*src.skipped)
        else:
            self.add(src.record, str(src.path))

    def add(self, rec: dict[str, Any], path: str = "") -> None:
        """One session record, checked and in the current shape (as :mod:`bibr_tui.records.read` hands
        it out). A record that breaks half-way through is counted as unreadable and changes no figure:
        its :class:`~bibr_tui.report.compute.SessionFigures` are computed whole, then added."""
        self.add_part(session_part(rec, motion=self.motion, include_simulated=self.include_simulated),
                      path or str(rec.get("session_id", "?")))

    def add_part(self, part: SessionPart | str, path: str) -> None:
        """What :func:`session_part` made of the session file at ``path``."""
        if isinstance(part, str):
            self.add_unreadable(path, part)
            return
        s, figures, groups = part
        self.excluded.update(figures.excluded)
        self.counts.update(figures.counts)
        self.people.add(s, figures)
        self.multilateral.add(groups)
        for m in figures.pilot_subjects:
            self.pilot[m].subjects += 1
        pid = pid_of(s.participant_id)
        for pg in figures.pilot_games:
            self.pilot[pg.method].add(pg)
            self.pilot_people.add(pid, pg)
        if figures.minutes is not None:
            self.minutes.add(figures.minutes)
        for fg in figures.factorial_games:
            self.factorial.setdefault(fg.map, {}).setdefault(fg.method, FactorialSums()).add(fg, pid)
            self.maps_rows.setdefault(fg.map, fg.rows)
            person = self.factorial_people.setdefault(fg.map, {}).setdefault(fg.method, PersonValues())
            for fig, v in factorial_values(fg).items():
                person.add(pid, fig, v)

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
        factorial: dict[str, FactorialMap] = {}
        heat: dict[str, dict[str, dict[MapCell, float]]] = {}
        for map_name in sorted(self.factorial):
            factorial[map_name], heat[map_name] = map_result(self.factorial[map_name],
                                                             self.factorial_people.get(map_name))
        return with_holm(Report(
            included=Included(self.counts["within"], self.counts["between"], self.include_simulated, self.motion),
            excluded=Exclusions(unreadable=len(self.unreadable), **self.excluded),
            unreadable=tuple(self.unreadable), participants=self.participants(),
            pilot=pilot_result(self.pilot, self.pilot_people),
            factorial=factorial, sources=sources, heat=heat, maps=dict(self.maps_rows),
            multilateral=self.multilateral.result()))


def build_from_dirs(data_dirs: Sequence[Path], *, include_simulated: bool = False, motion: str = "pixels",
                    jobs: int = 1) -> Report:
    """The report over the sessions of one motion model (the others are counted as excluded: a step of
    2 px and a step of one cell do not average), reading the data dirs one session file at a time
    (memory: one record; with ``jobs`` > 1, one per worker process: :func:`~bibr_tui.records.read.iter_prepared`,
    the same report); the report's ``sources`` say what each dir held, the duplicates, the
    conflicts and what was skipped."""
    b = ReportBuilder(include_simulated=include_simulated, motion=motion)
    log = SourceLog(data_dirs)
    prepare = partial(session_part, motion=motion, include_simulated=include_simulated)
    with gc_paused():
        # every session is read (also simulated ones): the report counts what it leaves out
        for src in iter_prepared(data_dirs, prepare, jobs=jobs):
            log.add(src)
            if src.problem is not None:
                b.add_unreadable(*src.skipped)
            else:
                b.add_part(src.value, str(src.path))
            del src
    return b.result(log.summary())

