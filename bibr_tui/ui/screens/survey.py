"""The exit survey (§V-C-3: difficulty 1–5, 5 the most difficult, and an explanation) and the thank-you screen."""

from __future__ import annotations

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Center, Vertical, VerticalScroll
from textual.screen import Screen
from textual.widgets import Button, DataTable, Input, RadioButton, RadioSet, Static

from bibr_tui.i18n import N_, _
from bibr_tui.study.run import GameSummary
from bibr_tui.ui.footer import Footer
from bibr_tui.ui.keyinput import keymap

RATING_LABELS = ("1", "2", "3", "4", "5")
#: the protocol's default question and comment (study/protocol.py), translated where shown; a protocol's own
#: are shown as it writes them
DEFAULT_QUESTION = N_("How difficult was it to give the demonstrations in the {label} game?")
DEFAULT_COMMENT = N_("Why? (optional)")


class SurveyScreen(Screen[tuple[dict[str, int], dict[str, str]]]):
    """The exit survey; dismisses with ``(ratings, comments)`` once every game is rated."""

    BINDINGS = [Binding("ctrl+s", "submit", N_("Submit"))]

    def __init__(self, labels: list[str], *, question: str = DEFAULT_QUESTION, comment: str = DEFAULT_COMMENT):
        super().__init__()
        self.labels = labels
        self.question = _(question)
        self.comment = _(comment)

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="survey", can_focus=False):
            yield Static(Text(_("Exit survey"), style="bold"), classes="heading")
            yield Static(Text(_("For each game choose 1 (very easy) to 5 (very difficult) with the keys 1-5 "
                                "or the buttons, and say why in a few words.")), classes="para")
            for k, label in enumerate(self.labels):
                with Vertical(classes="question", id=f"q{k}"):
                    yield Static(Text(self.question.replace("{label}", label), style="bold"))
                    # compact (no borders): two games' questions and Submit fit 80 x 24
                    with RadioSet(id=f"rating{k}", compact=True):
                        for text in RATING_LABELS:
                            yield RadioButton(text, compact=True)
                    yield Input(placeholder=self.comment, id=f"comment{k}", compact=True)
            yield Static(id="survey-error", markup=False)
            with Center(id="submit-row"):
                yield Button(_("Submit"), id="submit", variant="primary", compact=True)
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#rating0", RadioSet).focus()

    def _question_of_focus(self) -> int | None:
        node = self.focused
        while node is not None:
            if isinstance(node, Vertical) and node.has_class("question") and node.id:
                return int(node.id[1:])
            node = node.parent
        return None

    def on_key(self, event: events.Key) -> None:
        if event.key in "12345" and len(event.key) == 1 and not isinstance(self.focused, Input):
            k = self._question_of_focus()
            if k is None:
                k = next((i for i in range(len(self.labels)) if self.rating(i) is None), 0)
            buttons = list(self.query_one(f"#rating{k}", RadioSet).query(RadioButton))
            buttons[int(event.key) - 1].value = True
            event.stop()

    def on_radio_set_changed(self, event: RadioSet.Changed) -> None:
        """The chosen answer is marked in its label (✓), so it reads as chosen without colour too (the
        cursor of a question not yet answered is only underlined)."""
        for n, button in enumerate(event.radio_set.query(RadioButton)):
            button.label = f"{RATING_LABELS[n]} ✓" if button.value else RATING_LABELS[n]

    def rating(self, k: int) -> int | None:
        idx = self.query_one(f"#rating{k}", RadioSet).pressed_index
        return None if idx < 0 else idx + 1

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "submit":
            self.action_submit()

    def action_submit(self) -> None:
        ratings: dict[str, int] = {}
        comments: dict[str, str] = {}
        missing = []
        for k, label in enumerate(self.labels):
            r = self.rating(k)
            if r is None:
                missing.append(label)
            else:
                ratings[label] = r
            comments[label] = self.query_one(f"#comment{k}", Input).value
        if missing:
            self.query_one("#survey-error", Static).update(
                Text(_("Please rate every game (1-5). Missing: {games}.").format(games=", ".join(missing)),
                     style="bold red"))
            return
        if self.is_current:
            self.dismiss((ratings, comments))


def _pair(p: tuple[int, int] | None) -> str:
    return "-" if p is None else f"{p[0]} / {p[1]}"


def quits_with_q() -> bool:
    """q quits the thanks screen unless it is a movement key of the session's map (AZERTY's Left: a
    participant still at the keys must not end the app by it); then Escape does."""
    return "q" not in keymap().movement_keys


class ThanksScreen(Screen[None]):
    # q (Escape instead where q steers a block) quits at once (the screen says which); the footer shows the
    # app's ^q Quit only, not two Quits
    BINDINGS = [Binding("q", "quit_by_q", N_("Quit"), show=False), Binding("escape", "quit_by_escape", show=False),
                Binding("v", "replay", N_("Watch again"))]

    def __init__(self, summaries: list[GameSummary], path: str | None, *, title: str = N_("Thank you!"),
                 record: dict | None = None):
        super().__init__()
        self.summaries = summaries
        self.path = path
        self.title_text = _(title)
        #: the finished session's record: ``v`` lists its demonstrations and rollouts to watch again
        self.record = record

    async def action_quit_by_q(self) -> None:
        if quits_with_q():
            await self.app.action_quit()

    async def action_quit_by_escape(self) -> None:
        if not quits_with_q():  # (only where q steers a block: elsewhere Escape does nothing here, as before)
            await self.app.action_quit()

    def action_replay(self) -> None:
        if self.record is None:
            return
        from bibr_tui.ui.screens.replay import EpisodeListScreen

        self.app.push_screen(EpisodeListScreen(self.record))

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="thanks"):
            yield Static(Text(self.title_text, style="bold"), classes="heading")
            yield Static(Text(_("Your games (left / right block, final rollout):")), classes="para")
            yield DataTable(id="summary", show_cursor=False, zebra_stripes=True)
            if self.path is not None:  # (not in kiosk mode)
                yield Static(Text(_("Session file: {path}").format(path=self.path)), classes="para",
                             id="session-path")
            quit_key = "q" if quits_with_q() else _("Esc")
            yield Static(Text((_("Press v to watch a demonstration or rollout again, {quit} to quit.") if self.record
                               else _("Press {quit} to quit.")).format(quit=quit_key), style="italic"), classes="para")
        yield Footer()

    def on_mount(self) -> None:
        t = self.query_one(DataTable)
        t.add_columns(*(_(c) for c in (N_("game"), N_("method"), N_("rounds"), N_("success"), N_("steps"),
                                        N_("turns"), N_("bumps"))))
        for s in self.summaries:
            t.add_row(*(Text(x) for x in (
                s.label + (_(" (practice)") if s.practice else ""), s.method, str(s.rounds_used),
                _("yes") if s.success else _("no"), _pair(s.steps), _pair(s.turns), _pair(s.bumps))))
