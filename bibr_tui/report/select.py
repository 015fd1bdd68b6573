"""Select: what of a session the figures use, and what is counted as left out.

A session is used whole or left out whole (:func:`session_exclusion`): another motion model,
simulated (unless asked), unfinished, or a ``play`` session. Of a used session, the figures take the
games that are neither practice nor still in progress (:func:`games_used`). Every thing left out is
counted under a key of :class:`~bibr_tui.report.results.Exclusions`.

The two experiments by their conditions: a ``within`` session is the pilot (Experiment 1, Table I);
a ``bibr`` or ``joint`` session is the factorial (Experiment 2, Fig. 3–7). In the code they are
*pilot* and *factorial* throughout; ``within`` and ``between`` appear only where the record or the
JSON names them.
"""

from __future__ import annotations

from dataclasses import dataclass

from bibr_tui.records.views import GameRecord, SessionRecord

#: the two methods, in the order of every table
METHODS = ("bibr", "joint")


@dataclass(frozen=True)
class LeftOut:
    """A session left out whole: one exclusion key, and the counts it still adds (an unfinished
    factorial session counts as started)."""

    excluded: str
    counts: tuple[str, ...] = ()


def session_exclusion(s: SessionRecord, *, motion: str, include_simulated: bool) -> LeftOut | None:
    """The session left out whole, with what that counts; None if it is used. (A version-1 file is
    the cells model: :func:`bibr_tui.records.read.upgrade` gave it its motion model.)"""
    if s.settings.motion.name != motion:
        return LeftOut("other_motion_sessions")
    if s.simulated and not include_simulated:
        return LeftOut("simulated_sessions")
    if not s.finished:
        started = s.protocol != "play" and s.condition in METHODS
        return LeftOut("unfinished_sessions", ("started_" + s.condition,) if started else ())
    if s.protocol == "play":
        return LeftOut("play_sessions")
    return None


def games_used(s: SessionRecord) -> tuple[list[GameRecord], tuple[str, ...]]:
    """The games of a used session that the figures take (not practice, not in progress), and one
    exclusion key per game left out."""
    games = []
    excluded = []
    for g in s.games:
        if g.practice:
            excluded.append("practice_games")
        elif g.status == "in_progress":
            excluded.append("games_not_finished")
        else:
            games.append(g)
    return games, tuple(excluded)
