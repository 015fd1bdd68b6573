"""``bibr-tui replay``: a small app around the replay screens, for the command line.

With a game, a round and an episode it opens that episode's :class:`ReplayScreen` and ends when
it is closed; otherwise it lists the session's episodes (those of the given game / round only)
in an :class:`EpisodeListScreen`, from which each is replayed, and ends when the list is closed.
It writes nothing: a replay only reads the session file.
"""

from __future__ import annotations

from typing import Any

from textual.app import App

from bibr_tui.records.episodes import recorded_problem
from bibr_tui.records.views import SessionRecord
from bibr_tui.safe_io import terminal_safe
from bibr_tui.ui.screens.replay import EpisodeListScreen, ReplayError, ReplayScreen, check_selection


def check_replayable(record: dict[str, Any]) -> None:
    """That every episode of a record (as :func:`~bibr_tui.records.read.read_session` hands it out)
    can be drawn (:func:`bibr_tui.records.episodes.recorded_problem`: each game's recorded map valid,
    every position one a block can take on it), else one :class:`ReplayError` line naming the first
    that is not, before any screen opens (a bad episode chosen later in the list stopped the app)."""
    problem = recorded_problem(SessionRecord.of(record))
    if problem is not None:
        raise ReplayError(f"session {terminal_safe(record['session_id'])} cannot be replayed: {terminal_safe(problem)}"
                          "; the record was changed")


def shown_record(record: dict[str, Any]) -> dict[str, Any]:
    """The record with every text the screens show from it (participant id, game labels and maps)
    made terminal-safe (:func:`~bibr_tui.safe_io.terminal_safe`): a control character in a file
    never reaches the terminal. Shallow copies; the episodes are shared, not copied."""
    games = [{**g, "label": terminal_safe(g["label"]), "map": terminal_safe(g["map"])} for g in record["games"]]
    return {**record, "participant_id": terminal_safe(record["participant_id"]),
            "session_id": terminal_safe(record["session_id"]), "games": games}


class ReplayApp(App[None]):
    TITLE = "bibr-tui replay"
    ENABLE_COMMAND_PALETTE = False

    def __init__(self, record: dict[str, Any], *, game: int | None = None, round: int | None = None,
                 episode: int | str | None = None, theme: str | None = None, manual_clock: bool = False):
        check_selection(record, game, round, episode)
        check_replayable(record)
        super().__init__()
        self.record = shown_record(record)
        self.selection = (game, round, episode)
        self.manual_clock = manual_clock
        if theme:
            self.theme = theme

    def on_mount(self) -> None:
        game, round, episode = self.selection
        if game is not None and round is not None and episode is not None:
            screen = ReplayScreen(self.record, game, round, episode, manual_clock=self.manual_clock)
        else:
            screen = EpisodeListScreen(self.record, game=game, round=round, episode=episode,
                                       manual_clock=self.manual_clock)
        self.push_screen(screen, lambda _: self.exit())
