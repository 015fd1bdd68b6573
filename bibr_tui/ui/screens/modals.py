"""Cards and dialogs shown over the game: round and result cards, help, quit."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Static


class CardScreen(ModalScreen[None]):
    """A card between phases: Enter or Space continues."""

    BINDINGS = [
        Binding("enter", "continue", "Continue"),
        Binding("space", "continue", "Continue", show=False),
    ]

    def __init__(self, title: str, body: Text | str, *, hint: str = "Press Enter to continue",
                 classes: str | None = None):
        super().__init__(classes=classes)
        self.card_title = title
        self.body = body if isinstance(body, Text) else Text(body)
        self.hint = hint

    def compose(self) -> ComposeResult:
        with Vertical(id="card"):
            yield Static(Text(self.card_title, style="bold"), id="card-title")
            yield Static(self.body, id="card-body")
            yield Static(Text(self.hint, style="italic"), id="card-hint")

    def on_mount(self) -> None:
        # autoplay (a demo on a lab screen, the benchmarks' load) turns the cards by itself
        auto = getattr(self.app, "auto_continue_s", None)
        if auto is not None:
            self.set_timer(auto, self.action_continue)

    def action_continue(self) -> None:
        if self.is_current:
            self.dismiss(None)


HELP_TEXT = """\
Keys while you demonstrate

  W A S D        steer the LEFT block (blue square): up, left, down, right
  arrow keys     steer the RIGHT block (yellow disc)
  p              pause / resume (a short countdown before the blocks move again)
  r              restart this demonstration (the partial one is kept as abandoned)
  ? or F1        this help
  Ctrl+Q         quit (everything you completed is already saved)

How it works

  A demonstration starts with your first movement key. From then on every
  block you steer keeps moving, one cell per tick, in the direction of its
  last key: you choose directions, not steps. It ends when your block(s)
  reach their goals: [ ] for the left block, ( ) for the right one.

  After each round of demonstrations the computer learns one policy per
  block from what you did and plays it back: that is the rollout.
"""


class HelpScreen(ModalScreen[None]):
    BINDINGS = [
        Binding("escape", "close", "Close"),
        Binding("question_mark", "close", "Close", show=False),
        Binding("f1", "close", "Close", show=False),
        Binding("enter", "close", "Close", show=False),
    ]

    def compose(self) -> ComposeResult:
        with Vertical(id="card"):
            yield Static(Text("Help", style="bold"), id="card-title")
            yield Static(Text(HELP_TEXT), id="card-body")
            yield Static(Text("Press Enter, ? or Esc to close", style="italic"), id="card-hint")

    def action_close(self) -> None:
        self.dismiss(None)


class QuitScreen(ModalScreen[bool]):
    """Confirm quitting. Answers True to quit."""

    BINDINGS = [
        Binding("y", "answer(True)", "Quit"),
        Binding("n", "answer(False)", "Stay"),
        Binding("escape", "answer(False)", "Stay", show=False),
        Binding("ctrl+q", "answer(True)", "Quit", show=False),
    ]

    def __init__(self, saved_path: str | None):
        super().__init__()
        self.saved_path = saved_path

    def compose(self) -> ComposeResult:
        where = f"Everything you completed is saved in\n{self.saved_path}" if self.saved_path else \
            "Nothing has been recorded yet."
        with Vertical(id="card"):
            yield Static(Text("Quit bibr-tui?", style="bold"), id="card-title")
            yield Static(Text(where), id="card-body")
            with Horizontal(id="card-buttons"):
                yield Button("Quit (y)", id="quit", variant="error")
                yield Button("Stay (n)", id="stay", variant="primary")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "quit")

    def action_answer(self, quit_: bool) -> None:
        self.dismiss(quit_)
