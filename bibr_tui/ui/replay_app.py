"""``bibr-tui replay``: a small app around the replay screens, for the command line.

With a game, a round and an episode it opens that episode's :class:`ReplayScreen` and ends when
it is closed; otherwise it lists the session's episodes (those of the given game / round only)
in an :class:`EpisodeListScreen`, from which each is replayed, and ends when the list is closed.
It writes nothing: a replay only reads the session file.
"""

from __future__ import annotations

from typing import Any

from textual.app import App

from bibr_tui.ui.screens.replay import EpisodeListScreen, ReplayScreen, check_selection


class ReplayApp(App[None]):
    TITLE = "bibr-tui replay"
    ENABLE_COMMAND_PALETTE = False

    def __init__(self, record: dict[str, Any], *, game: int | None = None, round: int | None = None,
                 episode: int | str | None = None, theme: str | None = None, manual_clock: bool = False):
        check_selection(record, game, round, episode)
        super().__init__()
        self.record = record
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
