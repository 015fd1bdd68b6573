"""Welcome and instructions."""

from __future__ import annotations

from pathlib import Path

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen, Screen
from textual.widgets import Button, Input, OptionList, Static
from textual.widgets.option_list import Option

from bibr_tui.errors import BadId, BibrError, ParticipantHasSession, ReplayError
from bibr_tui.i18n import N_, _
from bibr_tui.records.store import validate_participant_id
from bibr_tui.safe_io import terminal_safe
from bibr_tui.ui.footer import Footer
from bibr_tui.ui.keyinput import hand_keys_text
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.screens.modals import glide_text, glyphs_text, with_swatches
from bibr_tui.ui.widgets import more_below
from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import World, as_world

INTRO = N_(
    "Two blocks must reach their goals, past the walls and past each other. You show the computer "
    "how with the keyboard; after every few demonstrations it learns from you and tries on its own."
)


class WelcomeScreen(Screen[tuple[str, str]]):
    """Consent and the participant id. Dismisses with ``("start", participant_id)`` or, for the
    researcher, ``("resume", session_id)`` of an unfinished session."""

    #: every rule its nodes need is in app.tcss: pushing it does not add screens.tcss (BibrApp.push_screen)
    APP_CSS_ONLY = True
    BINDINGS = [Binding("ctrl+s", "start", "Start")]

    def __init__(self, *, participant: str, consent: str, data_dir: str | None,
                 unfinished: list[dict] | None = None,
                 unreadable: list[tuple[str, str]] | None = None, leftovers: list | None = None):
        super().__init__()
        self.participant = participant
        self.consent = consent
        self.data_dir = data_dir
        self.unfinished = unfinished or []
        self.unreadable = unreadable or []
        #: temporary files of interrupted saves (records.Leftover), listed with their age
        self.leftovers = leftovers or []

    def compose(self) -> ComposeResult:
        # not focusable itself: Tab goes from field to button to list, never to the invisible container
        # (the focused widget is scrolled into view)
        with VerticalScroll(id="welcome", can_focus=False):
            yield Static(Text(_("bibr-tui: teaching two blocks by demonstration"), style="bold"), id="welcome-title")
            if self.data_dir is not None:  # (not in kiosk mode) the researcher's line, on the first screen
                yield Static(Text(researcher_line(self.data_dir, len(self.unfinished)), style="dim"), id="data-dir")
            yield Static(Text(_(INTRO)), classes="para")
            if self.consent.strip():  # a protocol may have no consent text: then no heading over nothing
                yield Static(Text(_("Consent"), style="bold"), classes="heading")
                yield Static(Text(self.consent), classes="para", id="consent")
            yield Static(Text(_("Participant id (keep the suggested one, or type the one you were given):")),
                         classes="heading")
            with Horizontal(id="start-row"):  # the id and the button on one line: all of it fits 80 x 24
                yield Input(value=self.participant, id="participant", max_length=40, compact=True)
                yield Button(_("I agree — start") if self.consent.strip() else _("Start"), id="start",
                             variant="primary", compact=True)
            yield Static(id="pid-error", markup=False)
            if self.unfinished:
                yield Static(Text("Unfinished sessions in this data dir (for the researcher):", style="bold"),
                             classes="heading")
                # every text from a file made terminal-safe: an id with escape sequences moves nothing
                yield OptionList(*(Option(Text(terminal_safe(f"{u['participant_id']}  ·  {u['protocol']}  ·  "
                                                             f"started {u['started_at']}  ·  {u['session_id']}")),
                                          id=u["session_id"])
                                   for u in self.unfinished), id="unfinished", compact=True)
                with Horizontal(id="session-buttons"):
                    yield Button("Resume the selected session", id="resume", compact=True)
                    yield Button("Watch it again", id="replay", compact=True)
            if self.unreadable:
                lines = [f"{len(self.unreadable)} file(s) in the sessions folder cannot be read and are left as "
                         "they are (for the researcher):"]
                lines += [f"  {terminal_safe(path)}: {terminal_safe(why)}" for path, why in self.unreadable[:10]]
                if len(self.unreadable) > 10:
                    lines.append(f"  … and {len(self.unreadable) - 10} more (bibr-tui report lists them all)")
                yield Static(Text("\n".join(lines), style="yellow"), id="unreadable")
            if self.leftovers:
                lines = [f"{len(self.leftovers)} leftover(s) of interrupted saves (temporary files, never read as "
                         "sessions; for the researcher):"]
                lines += [f"  {terminal_safe(lo.describe())}" for lo in self.leftovers[:10]]
                if len(self.leftovers) > 10:
                    lines.append(f"  … and {len(self.leftovers) - 10} more")
                lines.append("Remove them with: bibr-tui clean --leftovers (add --dry-run to see the list first)")
                yield Static(Text("\n".join(lines), style="yellow"), id="leftovers")
        yield Footer()

    def on_mount(self) -> None:
        # the id field first, its suggested id selected: Enter keeps it and starts, typing replaces it
        # (with the button focused, a participant's typed id went nowhere and Enter started with the
        # suggested one)
        self.query_one("#participant", Input).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "start":
            self.action_start()
        elif event.button.id in ("resume", "replay"):
            opts = self.query_one("#unfinished", OptionList)
            if opts.highlighted is None:
                self.notify("Select a session first.", markup=False)
                return
            session_id = opts.get_option_at_index(opts.highlighted).id
            if event.button.id == "resume":
                self.dismiss(("resume", session_id))
            else:
                self.replay(session_id)

    def replay(self, session_id: str) -> None:
        """The researcher watches the demonstrations and rollouts of an unfinished session (read only)."""
        from bibr_tui.ui.screens.replay import EpisodeListScreen, load_session

        try:
            record, _ = load_session(str(Path(self.data_dir or ".") / f"{session_id}.json"))
        except ReplayError as exc:
            self.notify(str(exc), severity="error", markup=False, timeout=8)
            return
        self.app.push_screen(EpisodeListScreen(record))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_start()

    def action_start(self) -> None:
        pid = self.query_one("#participant", Input).value.strip()
        try:
            validate_participant_id(pid)
        except BadId:
            self.query_one("#pid-error", Static).update(
                Text(_("That id cannot be used: {rule}.").format(rule=_(PARTICIPANT_RULE_TEXT)), style="bold red"))
            self.query_one("#participant", Input).focus()
            return
        self.dismiss(("start", pid))


def researcher_line(data_dir: str, unfinished: int) -> str:
    """The welcome's second line, for the researcher: where the data goes, and the unfinished sessions
    listed below the Start button (Tab reaches them)."""
    line = f"Data is stored in {terminal_safe(data_dir)}"
    if unfinished:
        line += f" · {unfinished} unfinished session{'s' if unfinished != 1 else ''} below (Tab)"
    return line


#: records.store's PARTICIPANT_RULE, marked for translation here (tests/core/test_translations.py checks they match)
PARTICIPANT_RULE_TEXT = N_("1-40 characters of A-Z a-z 0-9 _ -, starting with a letter or digit")
KIOSK_REENTRY = N_("This participant id already has a session. Please ask the researcher.")


def reentry_text(exc: BibrError, *, kiosk: bool) -> tuple[str, str]:
    """Title and text of :class:`ReentryScreen`. In a kiosk nothing about the session but that it exists
    (a browser participant may be someone else typing another's id)."""
    if kiosk or not isinstance(exc, ParticipantHasSession):
        return _("This id cannot start a new session"), _(KIOSK_REENTRY) if kiosk else str(exc)
    pid = exc.participant_id
    prior = exc.resumable
    if prior is not None:
        return (_("Participant {pid} has an unfinished session").format(pid=pid),
                _("Session {session} (protocol {protocol}, started {started}) is not finished. Resume it? It goes "
                  "on where it stopped, with the same condition and seed.").format(
                      session=prior.session_id, protocol=prior.protocol, started=prior.started_at))
    last = exc.prior[-1]
    if last.problem is None and not last.finished:  # (not resumable: found only in a renamed copy)
        return (_("Participant {pid} has an unfinished session").format(pid=pid),
                f"{last.describe()}. " + _("Please ask the researcher."))
    if last.problem is not None:
        return (_("Participant {pid} has a session that cannot be read").format(pid=pid),
                f"{last.path}: {last.problem}. " + _("Please ask the researcher."))
    return (_("Participant {pid} has finished a session").format(pid=pid),
            _("Session {session} (protocol {protocol}, started {started}) is finished: a participant takes part "
              "once. Please ask the researcher (who can start another with {command}; it is recorded).").format(
                  session=last.session_id, protocol=last.protocol, started=last.started_at,
                  command=f"bibr-tui study --participant {pid} --allow-repeat"))

class ReentryScreen(ModalScreen[str]):
    """A participant id that has a session already: Resume (an unfinished one, not in a kiosk) or Back.
    Dismisses with ``"resume"`` or ``"back"``."""

    DEFAULT_CSS = "ReentryScreen { align: center middle; background: $background 60%; }"
    BINDINGS = [Binding("escape", "back", "Back", show=False)]

    def __init__(self, exc: BibrError, *, kiosk: bool):
        super().__init__()
        self.title_text, self.body_text = (terminal_safe(t) for t in reentry_text(exc, kiosk=kiosk))
        self.can_resume = (not kiosk and isinstance(exc, ParticipantHasSession) and exc.resumable is not None)

    def compose(self) -> ComposeResult:
        with Vertical(id="card"):
            yield Static(Text(self.title_text, style="bold"), id="card-title")
            yield Static(Text(self.body_text), id="card-body")
            with Horizontal(id="card-buttons"):
                if self.can_resume:
                    yield Button(_("Resume it"), id="resume", variant="primary")
                yield Button(_("Back"), id="back", variant="default" if self.can_resume else "primary")

    def on_mount(self) -> None:
        self.query_one("#resume" if self.can_resume else "#back", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss("resume" if event.button.id == "resume" and self.can_resume else "back")

    def action_back(self) -> None:
        self.dismiss("back")


def method_text(method: str) -> str:
    """The method in words, its keys from the session's key map (bibr_tui/ui/keyinput.py); ``ibr-k1``
    and ``ibr-k2``: teaching by groups of one or two blocks (app.study_methods)."""
    left, right = hand_keys_text(0), hand_keys_text(1)
    if method == "ibr-k1":
        return _("Your method: one block at a time. In each round you steer one block with {left} while every "
                 "other block does what it learned from you (or waits, until it has been taught); the blocks "
                 "take turns, and the round's card says which one is yours.").format(left=left)
    if method == "ibr-k2":
        return _("Your method: two blocks at a time. In each round you steer two blocks, the first with {left} "
                 "and the second with {right}, while every other block does what it learned from you (or "
                 "waits, until it has been taught); the round's card says which two are yours."
                 ).format(left=left, right=right)
    if method == "joint":
        return _("Your method: JOINT. Steer both blocks at once, the left with {left} and the right "
                 "with {right}, in every round.").format(left=left, right=right)
    return _("Your method: BIBR (one at a time). Teach one block at a time while the other moves by "
             "itself: in round 1 you steer the left block ({left}); in round 2 the right block "
             "({right}) while the left one does what it learned from you; and so on, alternating."
             ).format(left=left, right=right.removeprefix("the "))


def keymap_text(world: World | GridMap, tick_ms: float, quit_key: str = "Ctrl+Q") -> str:
    n = as_world(world).map.n_blocks
    keys = (_("{left} steer the left block, {right} the right block.") if n == 2 else
            _("{left} steer the first block you teach in a round, {right} the second.")).format(
                left=hand_keys_text(0), right=hand_keys_text(1))
    return (keys + " " + glyphs_text(n) + "\n\n"
            + glide_text(world, tick_ms) + " " + _("Walls stop a block (a bump), and so does the other block.")
            + "\n\n" + _("p pause · r restart · ? help · {quit_key} quit").format(quit_key=quit_key))


#: Beside the map preview the text gets at least this many columns; narrower screens stack them.
TEXT_MIN_COLS = 32


class InstructionsScreen(Screen[None]):
    """How to play; Enter dismisses it (in autoplay it turns by itself, as the cards do). The text
    scrolls with the arrow keys and Page Up/Down where the screen is too small for it (80 x 24): its
    container is not focusable (Tab would land on nothing visible), so the screen binds them."""

    #: every rule its nodes need is in app.tcss: pushing it does not add screens.tcss (BibrApp.push_screen)
    APP_CSS_ONLY = True
    BINDINGS = [Binding("enter", "begin", N_("Begin")),
                Binding("down,j", "scroll('down')", "Scroll", show=False),
                Binding("up,k", "scroll('up')", show=False),
                Binding("pagedown,space", "scroll('page_down')", show=False),
                Binding("pageup", "scroll('page_up')", show=False),
                Binding("end", "scroll('end')", show=False),
                Binding("home", "scroll('home')", show=False)]

    def __init__(self, *, world: World | GridMap, methods: list[str], extra: str = "",
                 tick_ms: float | None = None):
        super().__init__()
        self.world = as_world(world)
        self.tick_ms = tick_ms if tick_ms is not None else self.world.motion.tick_ms
        self.methods = methods
        self.extra = extra

    def on_mount(self) -> None:
        self.call_after_refresh(self._swatches)  # (the maze's styles are there once it is mounted)
        self._more_below = more_below(self.query_one("#instructions", VerticalScroll), self._begin_line)
        auto = getattr(self.app, "auto_continue_s", None)
        if auto is not None:
            self.set_timer(auto, self.action_begin)

    def compose(self) -> ComposeResult:
        # what the person must know first (their method) above the map, and how to go on on a line of its
        # own under the scrolling part: both in view at 80 x 24
        with VerticalScroll(id="instructions", can_focus=False):
            yield Static(Text(_("How to play"), style="bold"), classes="heading")
            if len(set(self.methods)) > 1:
                yield Static(Text(_("You will play one game with each method: ") +
                                  _(" Then: ").join(method_text(m) for m in dict.fromkeys(self.methods))),
                             classes="para", id="method")
            else:
                yield Static(Text(method_text(self.methods[0])), classes="para", id="method")
            with Horizontal(id="instr-top"):
                yield MazeView(self.world, id="instr-maze")
                with Vertical(id="instr-keys"):
                    yield Static(Text(keymap_text(self.world, self.tick_ms, self.quit_key)), id="keymap")
            if self.extra:
                yield Static(Text(self.extra), classes="para")
        yield Static(Text(_("Press Enter to begin."), style="bold italic"), id="begin")
        yield Footer()

    @property
    def quit_key(self) -> str:
        return getattr(self.app, "quit_key_text", "Ctrl+Q")

    def _begin_line(self, more: bool) -> None:
        """How to go on; while the text goes on below the view (80 x 24), that it does, and how to see it."""
        text = _("More below: Down or Page Down. Press Enter to begin.") if more else _("Press Enter to begin.")
        self.query_one("#begin", Static).update(Text(text, style="bold italic"))

    def _swatches(self) -> None:
        self.query_one("#keymap", Static).update(
            with_swatches(keymap_text(self.world, self.tick_ms, self.quit_key), self.app))

    def on_resize(self, event: events.Resize) -> None:
        """The map beside the keys when there is room for both (80 x 24: a 40 x 16 map and 32 columns
        of text), else above them; the map at most half the width and the screen's height."""
        maze = self.query_one(MazeView)
        inner = max(1, self.size.width - 6)  # padding 2 a side and a scroll bar
        min_w = maze.min_size.width
        beside = inner >= min_w + 2 + TEXT_MIN_COLS
        self.query_one("#instr-top").styles.layout = "horizontal" if beside else "vertical"
        self.query_one("#instr-keys").styles.margin = (0, 0, 0, 2) if beside else (1, 0, 0, 0)
        width = max(min_w, min(inner - 2 - TEXT_MIN_COLS, inner // 2 + 2)) if beside else inner
        # cells no taller than square (2 lines per 4 columns) in a preview
        cw = width // self.world.width
        # under the heading (1 line) and the method's text, above "Press Enter" and the footer
        method = self.query_one("#method", Static).render()
        above = 1 + len(method.wrap(self.app.console, inner)) + 1 if isinstance(method, Text) else 6
        height = min(self.size.height - above - 2, (cw // 2) * self.world.height + 2)
        maze.fit(width, max(maze.min_size.height, height))
        if hasattr(self, "_more_below"):
            self.call_after_refresh(self._more_below)

    def action_scroll(self, how: str) -> None:
        getattr(self.query_one("#instructions", VerticalScroll), f"scroll_{how}")(animate=False)

    def action_begin(self) -> None:
        if self.is_current:
            self.dismiss(None)
