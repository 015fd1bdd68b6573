"""Cards and dialogs shown over the game: round and result cards, help, quit."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Static

from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import World, as_world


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


def glide_text(world: World | GridMap, tick_ms: float) -> str:
    """How the blocks move, for the cards, the help and the instructions."""
    w = as_world(world)
    m = w.motion
    if w.pixels:
        cell_s = m.ticks_per_cell * tick_ms / 1000
        window_ms = m.turning_window * tick_ms
        return (f"The blocks glide at a constant speed (one cell in {cell_s:.1f} s) in the direction of their "
                "last key: you choose directions, not steps. A turn into a narrow corridor or doorway must be "
                f"timed: press the key while the block is lined up with the opening (a window of about "
                f"{window_ms:.0f} ms); too early or too late, it stops against the wall.")
    return (f"The blocks keep moving, one cell every {tick_ms:.0f} ms, in the direction of their last key: "
            "you choose directions, not steps.")


GLYPHS_TEXT = ("The left block is solid blue ███, its goal a square outline ┌──┐; the right block is "
               "shaded yellow ▓▓▓, its goal a rounded outline ╭──╮. Walls are solid grey.")


def help_text(world: World | GridMap, tick_ms: float) -> str:
    import textwrap

    def para(text: str) -> str:
        return textwrap.fill(text, width=64, initial_indent="  ", subsequent_indent="  ")

    return (
        "Keys\n"
        "  W A S D     steer the left block (solid blue ███)\n"
        "  arrow keys  steer the right block (shaded yellow ▓▓▓)\n"
        "  p           pause / resume (with a countdown)\n"
        "  r           restart the demonstration (kept as abandoned)\n"
        "  ? or F1     this help\n"
        "  Ctrl+Q      quit (what you completed is saved)\n\n"
        "How it works\n"
        + para("A demonstration starts with your first movement key. " + glide_text(world, tick_ms)
               + " It ends when your block(s) are inside their goals: the square outline ┌──┐ is the left "
               "block's, the rounded ╭──╮ the right block's.") + "\n"
        + para("After each round of demonstrations the computer learns one policy per block from what you "
               "did and plays it back: that is the rollout.")
    )


class HelpScreen(ModalScreen[None]):
    """The keys and the rules, for the world being played."""

    BINDINGS = [
        Binding("escape", "close", "Close"),
        Binding("question_mark", "close", "Close", show=False),
        Binding("f1", "close", "Close", show=False),
        Binding("enter", "close", "Close", show=False),
    ]

    def __init__(self, world: World | GridMap, tick_ms: float):
        super().__init__()
        self.text = help_text(world, tick_ms)

    def compose(self) -> ComposeResult:
        # scrolls when the terminal is too short for it (80 x 24 just fits)
        with VerticalScroll(id="card"):
            yield Static(Text("Help", style="bold"), id="card-title")
            yield Static(Text(self.text), id="card-body")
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
