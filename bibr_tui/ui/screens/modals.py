"""Cards and dialogs shown over the game: round and result cards, help, quit."""

from __future__ import annotations

from rich.style import Style
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Static

from bibr_tui.i18n import N_, _, decimal
from bibr_tui.ui.keyinput import hand_keys_text
from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import World, as_world


class CardScreen(ModalScreen[None]):
    """A card between phases: Enter or Space continues. A card with ``peek`` (the rollout's result) is
    put aside with M to show the map under it as the rollout left it, and back with M again (at 80 x 24
    the card covers the whole map)."""

    BINDINGS = [
        Binding("enter", "continue", N_("Continue")),
        Binding("space", "continue", N_("Continue"), show=False),
        Binding("m", "peek", N_("Map"), show=False),
    ]

    def __init__(self, title: str, body: Text | str, *, hint: str | None = None,
                 classes: str | None = None, peek: bool = False):
        super().__init__(classes=classes)
        self.card_title = title
        self.body = body if isinstance(body, Text) else Text(body)
        self.peek = peek
        if hint is None:
            hint = N_("Press Enter to continue, M to see the map") if peek else N_("Press Enter to continue")
        self.hint = _(hint)

    def compose(self) -> ComposeResult:
        with Vertical(id="card"):
            yield Static(Text(self.card_title, style="bold"), id="card-title")
            yield Static(self.body, id="card-body")
            yield Static(Text(self.hint, style="italic"), id="card-hint")
        if self.peek:
            yield Static(Text(_("The map as the rollout left it. M: the card again; Enter: continue."),
                              style="bold"), id="peek-hint")

    def action_peek(self) -> None:
        if self.peek:
            self.toggle_class("peeking")

    def on_mount(self) -> None:
        # autoplay (a demo on a lab screen, the benchmarks' load) turns the cards by itself
        auto = getattr(self.app, "auto_continue_s", None)
        if auto is not None:
            self.set_timer(auto, self.action_continue)

    def action_continue(self) -> None:
        if self.is_current:
            self.dismiss(None)
        elif getattr(self.app, "auto_continue_s", None) is not None and self.is_attached:
            # autoplay, and another dialog (a failed save) is over this card: try again later
            self.set_timer(self.app.auto_continue_s, self.action_continue)


def glide_text(world: World | GridMap, tick_ms: float) -> str:
    """How the blocks move, for the cards, the help and the instructions."""
    w = as_world(world)
    m = w.motion
    if w.pixels:
        cell_s = m.ticks_per_cell * tick_ms / 1000
        window_ms = m.turning_window * tick_ms
        return _("The blocks glide at a constant speed (one cell in {cell_s} s) in the direction of their "
                 "last key: you choose directions, not steps. A turn into a narrow corridor or doorway must be "
                 "timed: press the key while the block is lined up with the opening (a window of about "
                 "{window_ms} ms); too early or too late, it stops against the wall.").format(
                     cell_s=decimal(f"{cell_s:.1f}"), window_ms=f"{window_ms:.0f}")
    return _("The blocks keep moving, one cell every {tick_ms} ms, in the direction of their last key: "
             "you choose directions, not steps.").format(tick_ms=f"{tick_ms:.0f}")


#: (translated where shown: ``_(GLYPHS_TEXT)``)
GLYPHS_TEXT = N_("The left block is solid blue ███, its goal a square outline ┌──┐; the right block is "
                 "shaded yellow ▓▓▓, its goal a rounded outline ╭──╮. Walls are hatched grey ╱╱╱.")
#: the legend of a map of three or four blocks (docs/multilateral.md: A and B as above, C and D)
GLYPHS_TEXT_N = {
    3: N_("Block A is solid blue ███, its goal a square outline ┌──┐; block B shaded yellow ▓▓▓, its goal a "
          "rounded outline ╭──╮; block C checkered magenta ▚▚▚, its goal a double outline ╔══╗. Walls are "
          "hatched grey ╱╱╱."),
    4: N_("Block A is solid blue ███, its goal a square outline ┌──┐; block B shaded yellow ▓▓▓, its goal a "
          "rounded outline ╭──╮; block C checkered magenta ▚▚▚, its goal a double outline ╔══╗; block D "
          "crossed green ╋╋╋, its goal a heavy outline ┏━━┓. Walls are hatched grey ╱╱╱."),
}
#: the legend's swatches → the maze's style each is drawn in
SWATCHES = {"███": "agent0", "┌──┐": "goal0", "▓▓▓": "agent1", "╭──╮": "goal1", "▚▚▚": "agent2", "╔══╗": "goal2",
            "╋╋╋": "agent3", "┏━━┓": "goal3", "╱╱╱": "wall"}


def glyphs_text(n_blocks: int) -> str:
    """The legend of the blocks, their goals and the walls, for a map of ``n_blocks`` (translated)."""
    return _(GLYPHS_TEXT_N[n_blocks]) if n_blocks in GLYPHS_TEXT_N else _(GLYPHS_TEXT)


def with_swatches(text: str, app) -> Text:
    """``text`` with its legend's swatches (:data:`SWATCHES`) in the colours the maze draws them in (the
    maze of a screen of ``app``'s stack; plain if there is none)."""
    from bibr_tui.ui.maze import MazeView

    out = Text(text)
    mazes = [m for screen in reversed(getattr(app, "screen_stack", [])) for m in screen.query(MazeView)]
    if not mazes:
        return out
    for swatch, key in SWATCHES.items():
        style = mazes[0].swatch_style(key)
        if key != "wall":  # the glyph's colour only: the text's own background around it
            style = Style(color=style.color, bold=style.bold)
        out.highlight_words([swatch], style)
    return out


def help_text(world: World | GridMap, tick_ms: float, quit_key: str = "Ctrl+Q",
              taught: tuple[int, ...] | None = None) -> str:
    """The help's text; ``taught``: the blocks the participant teaches this round (None: every block's keys
    steer it). With two blocks and one taught (a BIBR round), the other hand's keys say that they do
    nothing this round and that the computer steers that block."""
    import textwrap

    def para(text: str) -> str:
        return textwrap.fill(text, width=64, initial_indent="  ", subsequent_indent="  ")

    left = hand_keys_text(0)
    right = hand_keys_text(1).removeprefix("the ")
    width = max(10, len(left), len(right))
    n = as_world(world).map.n_blocks
    if n == 2:
        own = (_("steer the left block (solid blue ███)"), _("steer the right block (shaded yellow ▓▓▓)"))
        computer = (_("nothing: the computer steers the left block now"),
                    _("nothing: the computer steers the right block now"))
        steer = tuple((keys, own[b] if taught is None or b in taught else computer[b])
                      for b, keys in enumerate((left, right)))
    else:
        steer = ((left, _("steer the first block you teach this round")),
                 (right, _("steer the second (when you teach two)")))
    rows = (*steer,
            ("p", _("pause / resume (with a countdown)")),
            ("r", _("restart the demonstration (kept as abandoned)")),
            (_("? or F1"), _("this help")),
            (quit_key, _("quit (what you completed is saved)")))
    return (
        _("Keys") + "\n" + "".join(f"  {k:<{width}s}  {what}\n" for k, what in rows) + "\n"
        + _("How it works") + "\n"
        + para(_("A demonstration starts with your first movement key.") + " " + glide_text(world, tick_ms)
               + " " + (_("It ends when your block(s) are inside their goals: the square outline ┌──┐ is the left "
                          "block's, the rounded ╭──╮ the right block's.") if n == 2 else
                        _("It ends when the blocks you teach are inside their goals; the round's card says which "
                          "blocks are yours.") + " " + glyphs_text(n))) + "\n"
        + para(_("After each round of demonstrations the computer learns one policy per block from what you "
                 "did and plays it back: that is the rollout."))
    )


class HelpScreen(ModalScreen[None]):
    """The keys and the rules, for the world being played."""

    BINDINGS = [
        Binding("escape", "close", N_("Close")),
        Binding("question_mark", "close", "Close", show=False),
        Binding("f1", "close", "Close", show=False),
        Binding("enter", "close", "Close", show=False),
    ]

    def __init__(self, world: World | GridMap, tick_ms: float, *, quit_key: str = "Ctrl+Q",
                 taught: tuple[int, ...] | None = None):
        super().__init__()
        self.text = help_text(world, tick_ms, quit_key, taught)

    def compose(self) -> ComposeResult:
        # scrolls when the terminal is too short for it; the way out is on its border, always in view
        with VerticalScroll(id="card") as card:
            card.border_subtitle = _("Enter, ? or Esc: close")
            yield Static(Text(_("Help"), style="bold"), id="card-title")
            yield Static(Text(self.text), id="card-body")

    def on_mount(self) -> None:
        from bibr_tui.ui.widgets import more_below

        self.query_one("#card-body", Static).update(with_swatches(self.text, self.app))
        card = self.query_one("#card", VerticalScroll)
        self._more_below = more_below(card, lambda more: setattr(card, "border_subtitle", _(
            "More below: Down · Enter, ? or Esc: close") if more else _("Enter, ? or Esc: close")))

    def on_resize(self) -> None:
        if hasattr(self, "_more_below"):
            self.call_after_refresh(self._more_below)

    def action_close(self) -> None:
        self.dismiss(None)


#: a card's text is this wide at most (the card's 72 columns less its border and padding)
PATH_COLUMNS = 66


def wrap_path(path: str, width: int) -> str:
    """``path`` on lines of at most ``width`` characters, broken after a ``/`` (never in a name, unless
    one name alone is longer than a line)."""
    lines: list[str] = []
    line = ""
    for part in path.replace("/", "/\0").split("\0"):
        if line and len(line) + len(part) > width:
            lines.append(line)
            line = ""
        while len(part) > width:  # a name longer than a line: cut, nothing else to do
            lines.append(part[:width])
            part = part[width:]
        line += part
    return "\n".join([*lines, line] if line else lines)


class QuitScreen(ModalScreen[bool]):
    """Confirm quitting. Answers True to quit."""

    BINDINGS = [
        Binding("y", "answer(True)", N_("Quit")),
        Binding("n", "answer(False)", N_("Stay")),
        Binding("escape", "answer(False)", "Stay", show=False),
        Binding("ctrl+q", "answer(True)", "Quit", show=False),
    ]

    def __init__(self, saved_path: str | None, *, unsaved: bool = False):
        super().__init__()
        self.saved_path = saved_path
        self.unsaved = unsaved

    def compose(self) -> ComposeResult:
        where = _("Everything you completed is saved in") + f"\n{wrap_path(self.saved_path, PATH_COLUMNS)}" \
            if self.saved_path else _("Nothing has been recorded yet.")
        if self.unsaved:
            where = _("The last changes could not be saved yet (see the message about saving). Quitting waits "
                      "until they are saved, there or elsewhere.")
        with Vertical(id="card"):
            yield Static(Text(_("Quit bibr-tui?"), style="bold"), id="card-title")
            yield Static(Text(where), id="card-body")
            with Horizontal(id="card-buttons"):
                yield Button(_("Quit (y)"), id="quit", variant="error")
                yield Button(_("Stay (n)"), id="stay", variant="primary")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "quit")

    def action_answer(self, quit_: bool) -> None:
        self.dismiss(quit_)


class SaveFailedScreen(ModalScreen[None]):
    """A save failed: the study waits here, with everything in memory, until the session is safe on disk.

    The app retries by itself every ``retry_s`` seconds; Retry tries now; "Save elsewhere…" takes a folder
    (the session then goes on in ``FOLDER/sessions/``, and its record says it moved). The app dismisses
    this screen once a save succeeded (:meth:`BibrApp.save_study`).

    In a kiosk (a participant in a browser) it shows no path, no folder and no "Save elsewhere…": the
    participant is asked to call the researcher, the retries go on, and the app tells the server's
    console where and why the save failed."""

    BINDINGS = [
        Binding("r", "retry", "Retry"),
        Binding("e", "elsewhere", "Save elsewhere…"),
        Binding("escape", "hide_elsewhere", "Back", show=False),
    ]

    def __init__(self, path: str, error: str, *, retry_s: float, suggestion: str, kiosk: bool = False):
        super().__init__()
        self.kiosk = kiosk
        self.path = path
        self.error = error
        self.retry_s = retry_s
        self.suggestion = suggestion
        self.attempts = 1
        #: a save succeeded while another dialog was over this one: leave when on top again
        self.saved_meanwhile = False

    @staticmethod
    def sentence(path: str, error: str) -> str:
        return f"bibr-tui cannot save {path}: {error.rstrip('.')}."

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        return not (self.kiosk and action in ("elsewhere", "hide_elsewhere"))

    def _compose_kiosk(self) -> ComposeResult:
        with VerticalScroll(id="card"):
            yield Static(Text(_("The session could not be saved just now"), style="bold"), id="card-title")
            yield Static(Text(_(
                "Please call the researcher.\n\nNothing is lost: everything you did is kept, and saving is tried "
                "again every {retry_s} s. The study goes on as soon as it is saved.").format(
                    retry_s=f"{self.retry_s:g}")), id="card-body")
            yield Static(id="save-status", markup=False)
            with Horizontal(id="card-buttons"):
                yield Button(_("Retry (r)"), id="retry", variant="primary")

    def compose(self) -> ComposeResult:
        if self.kiosk:
            yield from self._compose_kiosk()
            return
        with VerticalScroll(id="card"):
            yield Static(Text("The session could not be saved", style="bold"), id="card-title")
            yield Static(Text(self.sentence(self.path, self.error)), id="save-error")
            yield Static(Text(
                "Nothing is lost: everything is kept in memory, and the study waits here until it is saved. "
                "Please call the researcher.\n\n"
                f"Researcher: free some space or fix the disk, then Retry (also tried every {self.retry_s:g} s), "
                "or save elsewhere: the session goes on in FOLDER/sessions/ (FOLDER is then its --data-dir; "
                "the record says it moved)."), id="card-body")
            yield Static(id="save-status", markup=False)
            with Horizontal(id="card-buttons"):
                yield Button("Retry (r)", id="retry", variant="primary")
                yield Button("Save elsewhere… (e)", id="elsewhere")
            yield Input(value=self.suggestion, id="save-folder", placeholder="a folder, e.g. /media/usb/bibr-data")
            yield Static(Text("Type a folder and press Enter (Esc: back).", style="italic"), id="save-folder-hint")

    def on_mount(self) -> None:
        if not self.kiosk:
            self.query_one("#save-folder").display = False
            self.query_one("#save-folder-hint").display = False
        self.set_interval(self.retry_s, self._auto_retry)

    def on_screen_resume(self) -> None:
        if self.saved_meanwhile:
            self.dismiss(None)
            self.app._run_after_save()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "retry":
            self.action_retry()
        else:
            self.action_elsewhere()

    def _auto_retry(self) -> None:
        self.app.retry_save(auto=True)

    def action_retry(self) -> None:
        self.app.retry_save()

    def action_elsewhere(self) -> None:
        if self.kiosk:
            return
        box = self.query_one("#save-folder", Input)
        box.display = True
        hint = self.query_one("#save-folder-hint")
        hint.display = True
        box.focus()
        self.call_after_refresh(hint.scroll_visible)

    def action_hide_elsewhere(self) -> None:
        if self.kiosk:
            return
        self.query_one("#save-folder").display = False
        self.query_one("#save-folder-hint").display = False
        self.query_one("#retry", Button).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        folder = event.value.strip()
        if folder:
            self.app.save_elsewhere(folder)

    def failed(self, path: str, error: str, *, auto: bool = False) -> None:
        """Another attempt failed (the app says so)."""
        import time

        self.attempts += 1
        self.path, self.error = path, error
        if not self.kiosk:
            self.query_one("#save-error", Static).update(Text(self.sentence(path, error)))
        how = "automatic attempt" if auto else "attempt"
        self.query_one("#save-status", Static).update(
            Text(f"{how.capitalize()} {self.attempts} at {time.strftime('%H:%M:%S')} failed too.", style="yellow"))
