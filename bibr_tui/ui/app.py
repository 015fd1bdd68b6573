"""The Textual app and the one factory that the CLI and the tests both use."""

from __future__ import annotations

import asyncio
import contextlib
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from textual.app import App
from textual.binding import Binding

from bibr_tui.errors import BibrError, LockFailed, ParticipantBusy, ParticipantHasSession, SessionBusy
from bibr_tui.i18n import N_, _, set_language
from bibr_tui.records.store import SessionStore, find_leftovers, new_participant_id, scan_sessions
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.run import DEFAULT_TIME_LIMIT_S, StudyRun, save_error_text
from bibr_tui.ui.keyinput import set_keymap
from bibr_tui.ui.screens.modals import CardScreen, QuitScreen, SaveFailedScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen
from bibr_tui.world.keymaps import QWERTY, KeyMap, keymap_from_json

#: Seconds a card stays up in autoplay.
AUTO_CARD_S = 1.0
#: A failed save is tried again by itself this often (seconds), while its dialog is up.
SAVE_RETRY_S = 3.0
#: The signals that end the app: the demonstration in progress is kept as abandoned, the session saved
#: and its lock released (SIGINT: only from outside, e.g. ``kill -INT``; Ctrl+C is a key in the app).
STOP_SIGNALS = ("SIGTERM", "SIGHUP", "SIGINT")
#: seconds after a stop signal (its session saved) before the process ends even if Textual's shutdown has
#: not: SIGHUP means the terminal is gone (nothing to restore, and the shutdown can wait on it for ever);
#: otherwise the terminal is restored first (it takes 0.13-0.25 s)
EXIT_WATCHDOG_S = {"SIGHUP": 0.5, "other": 2.0, "second": 1.0}
#: the worker group of the study flow
FLOW = "flow"
#: the longest wait for the terminal's answer about physical keys (it comes in milliseconds; a terminal
#: that answers nothing at all is taken not to report them)
KEYBOARD_ANSWER_S = 1.0


def stage_of(study: StudyRun) -> str:
    """Where a session stands: "instructions" (no game started), "games" (a game to play or to go on
    with), "survey" (every game over), "thanks" (the survey answered or the session finished)."""
    if study.session.finished_at or study.session.survey:
        return "thanks"
    if not study.games:
        return "instructions"
    if study.next_spec is not None or not study.games[-1].over:
        return "games"
    return "survey"


def study_methods(study: StudyRun) -> list[str]:
    """The methods the participant will use (the practice game's only if there is nothing else)."""
    def name(spec) -> str:  # teaching by groups in words of its group size (welcome.method_text)
        return f"ibr-k{spec.settings.group_size}" if spec.method == "ibr" else spec.method

    return [name(spec) for spec in study.plan if not spec.practice] or [name(spec) for spec in study.plan]


def resume_card(study: StudyRun) -> tuple[str, str]:
    """The card that says where a resumed session goes on."""
    game = study.current_game
    assert game is not None
    rnd = game.current_round
    where = _("Game {game} of {games} ({label}), round {round}, demonstration {demo} of {demos}.").format(
        game=game.index, games=study.games_total, label=game.label, round=rnd.index, demo=len(rnd.complete) + 1,
        demos=game.settings.demos_per_round)
    # (policies are said to be rebuilt only when this game has learned any: before, there were none)
    rebuilt = any(p is not None for p in game.policies)
    return (_("Resuming session {session}").format(session=study.session.session_id),
            _("Participant {participant}. Continuing at: {where}").format(
                participant=study.session.participant_id, where=where)
            + ("\n\n" + _("The learned policies were rebuilt from the stored demonstrations.") if rebuilt else ""))


@dataclass
class AppConfig:
    protocol: Protocol
    data_dir: Path
    participant: str | None = None
    condition: str | None = None
    seed: int | None = None
    #: the tick period; None: the motion model's (20 ms for pixels, 100 ms for cells)
    tick_ms: float | None = None
    #: the motion model of every game ("pixels" or "cells"); None: as the protocol says
    motion: str | None = None
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    #: tests advance ticks themselves with ``app.advance(n)``
    manual_clock: bool = False
    theme: str | None = None
    #: ``bibr-tui play``: no welcome/consent screen
    skip_welcome: bool = False
    #: a session rebuilt by ``StudyRun.resume`` to continue
    resume: StudyRun | None = None
    #: the scripted demonstrator plays through the real UI at the real tick; cards turn by themselves
    autoplay: bool = False
    #: leave the app once the thank-you screen is reached
    exit_after: bool = False
    #: handle SIGTERM, SIGHUP and SIGINT (None: when the app runs in a terminal, not under Pilot)
    handle_signals: bool | None = None
    #: a participant sees only their own session: no data path, no list of other sessions, no resume
    #: (``bibr-tui serve`` turns it on; the researcher resumes from a terminal)
    kiosk: bool = False
    #: how the keys reach the app: "terminal", or "web" (a browser through ``bibr-tui serve``; network
    #: delay enters the key timing). Recorded with every demonstration's timing.
    transport: str = "terminal"
    #: a participant id that has a session in the data dir may start another (``--allow-repeat``; recorded)
    allow_repeat: bool = False
    #: the key map (``--keys``); None: the protocol's (QWERTY if it names none)
    keys: KeyMap | None = None
    #: the participant's screens' language (``--lang``); None: the protocol's (English if it names none)
    language: str | None = None

    @property
    def keymap(self) -> KeyMap:
        return self.keys or self.protocol.keys or QWERTY

    @property
    def lang(self) -> str:
        return self.language or self.protocol.language


TRANSPORTS = ("terminal", "web")
#: the quit key per transport (a browser takes Ctrl+Q for itself: Firefox quits on it)


class BibrApp(App[None]):
    #: the first screens' rules (welcome, key calibration, instructions), parsed before the first frame
    CSS_PATH = "app.tcss"
    #: the other screens' rules (the game's HUD, the cards and dialogs, the survey, the thanks), added when
    #: the first of them is pushed (:meth:`push_screen`): about 5 ms of CPU less before the first frame
    LATER_CSS_PATH = Path(__file__).with_name("screens.tcss")
    TITLE = "bibr-tui"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [Binding("ctrl+q", "request_quit", N_("Quit"), priority=True)]
    #: the quit key as the screens write it
    QUIT_KEY_TEXT = "Ctrl+Q"

    def __init__(self, config: AppConfig):
        super().__init__()
        self.config = config
        self.store = SessionStore(config.data_dir)
        self.study: StudyRun | None = None
        self.quit_requested = False
        self.crash_report: Path | None = None
        #: why the app ended before the session's end ("quit", a signal's name, "crash"); None otherwise
        self.stopped_by: str | None = None
        #: where the last save before leaving went when the data dir failed (a rescue folder)
        self.rescued_to: Path | None = None
        #: the last save before leaving failed everywhere (the data dir and the rescue folders)
        self.save_error: str | None = None
        #: what waits for the session to be safely saved (a failed save holds the study here)
        self._after_save: list[Callable[[], None]] = []
        self._save_screen: SaveFailedScreen | None = None
        self._lock_note_shown = False
        self._signals: list[int] = []
        #: cards turn by themselves after this many seconds (autoplay), else they wait for Enter
        self.auto_continue_s: float | None = AUTO_CARD_S if config.autoplay else None
        if config.theme:
            self.theme = config.theme
        #: the terminal reports each key's physical place (the kitty protocol's base-layout key; ui/kitty.py)
        self.physical_keys = False
        #: the terminal has answered the driver's kitty questions (or was never asked: bibr_tui/ui/kitty.py)
        self._keyboard_answered = asyncio.Event()
        set_keymap(config.keymap)
        set_language(config.lang)

    def push_screen(self, screen, *args, **kwargs):
        """Textual's, with :data:`LATER_CSS_PATH` added first for a screen that needs it: any but the first
        screens, which say ``APP_CSS_ONLY`` (welcome, key calibration, instructions)."""
        if not getattr(screen, "APP_CSS_ONLY", False):
            self.add_later_css()
        return super().push_screen(screen, *args, **kwargs)

    def add_later_css(self) -> None:
        """Add :data:`LATER_CSS_PATH`'s rules (once), after app.tcss's: no rule there and rule here set one
        property of one node with the same specificity, so their order decides no style; and no rule there
        matches a node of the first screens, so those need no restyle (tests/app/test_startup_css.py)."""
        path = str(self.LATER_CSS_PATH)
        if not self.stylesheet.has_source(path):
            self.stylesheet.add_source(self.LATER_CSS_PATH.read_text(encoding="utf-8"), read_from=(path, ""))

    def get_driver_class(self):
        """Textual's driver, or the one that asks the terminal for physical keys (bibr_tui/ui/kitty.py)."""
        from bibr_tui.ui.kitty import driver_class

        return driver_class(super().get_driver_class())

    def on_keyboard_report(self, message) -> None:
        """The terminal's kitty flags (bibr_tui/ui/kitty.py): does it report physical keys? Its answer to
        the device attributes query (``flags`` None) says no more flags will come."""
        if message.flags is not None:
            self.physical_keys = message.physical
        self._keyboard_answered.set()

    async def keyboard_answered(self) -> None:
        """Wait until the terminal has said whether it reports physical keys (at most
        :data:`KEYBOARD_ANSWER_S`: a terminal that answers nothing, not even its device attributes, is
        taken not to); at once where the driver did not ask (the web, Windows, headless)."""
        from bibr_tui.ui import kitty

        if kitty.asks_terminal(self._driver) and not self._keyboard_answered.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._keyboard_answered.wait(), KEYBOARD_ANSWER_S)

    @property
    def quit_key_text(self) -> str:
        return self.QUIT_KEY_TEXT

    @property
    def transport(self) -> str:
        """How the keys reach the app: "terminal" or "web" (recorded with every demonstration's timing)."""
        return self.config.transport

    def watch_app_focus(self, focused: bool) -> None:
        """The terminal window or the browser tab lost the focus (another window, a hidden tab): the
        blocks stop, and go on after the usual countdown when it is back."""
        for screen in self.game_screens():
            screen.focus_changed(focused)

    def on_mount(self) -> None:
        handle = self.config.handle_signals
        if handle or (handle is None and not self.is_headless):
            self._install_signal_handlers()
        self.start_flow(self.config.resume)

    # --- the flow --------------------------------------------------------------------------
    def start_flow(self, study: StudyRun | None = None, *, at: str | None = None,
                   participant: str | None = None) -> None:
        """Run the study flow (:meth:`flow`) in a worker: for ``study`` where it stands, else a new session
        (``participant`` given: no welcome screen). ``at`` ("games", "survey", "thanks") starts it there
        instead (tests jump to the survey with it). A flow already running is cancelled and its screens
        closed."""
        for worker in self.workers:
            if worker.group == FLOW:
                worker.cancel()
        while len(self.screen_stack) > 1:
            self.pop_screen()
        self.run_worker(self.flow(study, at=at, participant=participant), group=FLOW, name="study flow",
                        exclusive=True)

    async def flow(self, study: StudyRun | None = None, *, at: str | None = None,
                   participant: str | None = None) -> None:
        """The whole study, one step after the other: welcome → instructions → the games → survey →
        thanks; each screen is shown with ``push_screen_wait`` and dismisses with its result. A resumed
        session enters the same walk where it stands (:func:`stage_of`)."""
        resumed = study is not None
        if study is None:
            if participant is None and self.config.skip_welcome:
                participant = self.config.participant or new_participant_id()
            study = await self.new_or_resumed(participant)
            resumed = study.session.games != []
        self.study = study
        self.record_keys_and_language(study, resumed=resumed)
        self._show_lock_note()
        stage = at or stage_of(study)
        if stage == "instructions":
            await self.calibrate_keys(study)
            await self.show(InstructionsScreen(world=study.worlds[0], methods=study_methods(study),
                                               extra=self.config.protocol.instructions, tick_ms=study.tick_ms))
            stage = "games"
        if stage == "games":
            await self.play_games(study, resumed=resumed)
            stage = "survey"
        if stage == "survey" and self.config.protocol.survey and study.survey_labels:
            from bibr_tui.ui.screens.survey import SurveyScreen

            ratings, comments = await self.show(SurveyScreen(
                study.survey_labels, question=self.config.protocol.survey_question,
                comment=self.config.protocol.survey_comment))
            study.set_survey(ratings, comments, save=False)
        await self.thank(study)

    def needs_key_calibration(self) -> bool:
        """The protocol's ``calibrate_keys``: true, false, or "auto" (the default): when neither the protocol
        nor ``--keys`` names the layout and the terminal does not report physical keys (bibr_tui/ui/kitty.py).
        Never with ``--autoplay``: the scripted demonstrator has the keys."""
        ask = self.config.protocol.calibrate_keys
        if self.config.autoplay:
            return False
        if ask == "auto":
            return not self.layout_named() and not self.physical_keys
        return bool(ask)

    def layout_named(self) -> bool:
        """``--keys`` or the protocol names the session's key map."""
        return self.config.keys is not None or self.config.protocol.keys is not None

    async def calibrate_keys(self, study: StudyRun) -> None:
        """The key calibration screen, if asked for: its map becomes the session's (and its settings')."""
        if self.config.protocol.calibrate_keys == "auto" and not self.layout_named() and not self.config.autoplay:
            await self.keyboard_answered()
        if not self.needs_key_calibration():
            return
        from bibr_tui.ui.screens.keys_calibration import KeyCalibrationScreen

        keymap = await self.show(KeyCalibrationScreen())
        set_keymap(keymap)
        study.session.settings["keys"] = keymap.to_json()

    def record_keys_and_language(self, study: StudyRun, *, resumed: bool) -> None:
        """A new session's settings name its key map and language; a resumed one goes on with its own
        (unless ``--keys`` or ``--lang`` says otherwise: then the settings say so)."""
        settings = study.session.settings
        if resumed and "keys" in settings and self.config.keys is None:
            set_keymap(keymap_from_json(settings["keys"]))
        else:
            settings["keys"] = self.config.keymap.to_json()
        if resumed and "language" in settings and self.config.language is None:
            set_language(settings["language"])
        else:
            settings["language"] = self.config.lang

    async def show(self, screen):
        """Push ``screen`` and wait for what it dismisses with."""
        return await self.push_screen_wait(screen)

    async def new_or_resumed(self, participant: str | None) -> StudyRun:
        """A new session for ``participant``, or (no participant) the welcome screen's choice: a new
        session, or an unfinished one resumed (a resume that fails says why and shows the welcome again).
        A participant id that has a session already (one participant, one condition) is offered its
        unfinished session to resume, or told it has finished; in a kiosk, to ask the researcher."""
        suggest = self.config.participant
        while True:
            if participant is None:
                choice, value = await self.welcome(suggest)
                if choice == "resume":
                    study = self.resume_or_say(value)
                    if study is not None:
                        return study
                    continue
                participant = suggest = value
            c = self.config
            try:
                study = StudyRun.new(c.protocol, self.store, participant_id=participant, condition=c.condition,
                                     seed=c.seed, tick_ms=c.tick_ms, time_limit_s=c.time_limit_s, motion=c.motion,
                                     allow_repeat=c.allow_repeat)
            except (ParticipantHasSession, ParticipantBusy) as exc:
                study = await self.reentry(exc)
                if study is not None:
                    return study
                participant = None
                continue
            # nothing is recorded yet: the first file can wait until the first frame is on screen
            self.call_after_refresh(self.save_study)
            return study

    async def welcome(self, suggest: str | None) -> tuple[str, str]:
        """The welcome screen: ``("start", participant_id)`` or ``("resume", session_id)`` (not in a kiosk)."""
        from bibr_tui.ui.screens.welcome import WelcomeScreen

        while True:
            kiosk = self.config.kiosk
            unfinished, unreadable = ([], []) if kiosk else scan_sessions(self.store)
            choice, value = await self.show(WelcomeScreen(
                leftovers=[] if kiosk else find_leftovers(self.store.data_dir),
                participant=suggest or new_participant_id(),
                consent=self.config.protocol.consent.replace("Ctrl+Q", self.quit_key_text),
                data_dir=None if kiosk else str(self.store.sessions_dir),
                unfinished=unfinished, unreadable=unreadable))
            if choice == "start" or not kiosk:  # (the kiosk's welcome lists no sessions)
                return choice, value

    def resume_or_say(self, session_id: str) -> StudyRun | None:
        """The session resumed, or None after saying why it cannot be."""
        try:
            return StudyRun.resume(self.store, session_id)
        except (BibrError, FileNotFoundError, ValueError) as exc:
            self.notify(str(exc), severity="error", markup=False, timeout=8)
            return None

    async def reentry(self, exc: BibrError) -> StudyRun | None:
        """A participant id that has a session: its unfinished session resumed if the person chooses so
        (never in a kiosk), else None (back to the welcome screen)."""
        from bibr_tui.ui.screens.welcome import ReentryScreen

        prior = exc.resumable if isinstance(exc, ParticipantHasSession) else None
        # a served participant was told only to call the researcher: the server's console says what for
        from bibr_tui.safe_io import terminal_safe

        self._tell_researcher(terminal_safe(f"{exc}; the participant was asked to call you"))
        answer = await self.show(ReentryScreen(exc, kiosk=self.config.kiosk))
        if answer == "resume" and prior is not None and not self.config.kiosk:
            return self.resume_or_say(prior.session_id)
        return None

    async def play_games(self, study: StudyRun, *, resumed: bool) -> None:
        """Every game of the plan that is not over, each on its game screen; a card between games."""
        from bibr_tui.ui.screens.game import GameScreen

        game = study.current_game
        intro = resume_card(study) if resumed and game is not None and not game.over else None
        if intro is None:
            game = None
        while True:
            if game is None:
                game = study.next_game(save=False)
                if game is None:
                    return
                await self.saved()
            await self.show(GameScreen(study, game, manual=self.config.manual_clock, intro=intro,
                                       autoplay=self.config.autoplay))
            nxt = study.next_spec
            if nxt is None:
                return
            from bibr_tui.ui.texts import game_over_card

            await self.show(CardScreen(*game_over_card(game, nxt.label)))
            game, intro = None, None

    async def thank(self, study: StudyRun) -> None:
        """The session ends: saved, its lock released, the summary shown."""
        from bibr_tui.ui.screens.survey import ThanksScreen

        study.finish(save=False)
        await self.saved()
        study.close()
        await self.push_screen(ThanksScreen(study.summaries(), None if self.config.kiosk else str(study.path),
                                            record=study.session.to_json()))
        if self.config.exit_after:
            self.set_timer(AUTO_CARD_S, self.exit)

    async def saved(self) -> None:
        """Return once the session is safe on disk (at once, or after a failed save's dialog)."""
        import asyncio

        done = asyncio.get_running_loop().create_future()
        self.save_study(lambda: done.done() or done.set_result(None))
        await done

    # --- saving -------------------------------------------------------------------------------
    def save_study(self, then: Callable[[], None] | None = None) -> bool:
        """Save the session, then run ``then``. A failed save (any OSError: a full or read-only disk, the
        data dir removed or unmounted, a permission changed) does not end anything: a dialog names the
        path and the error, the clock is paused (the game screen is covered), everything stays in memory,
        and ``then`` (and whatever else waits) runs only once a save succeeded: by Retry, by itself every
        ``SAVE_RETRY_S`` seconds, or in a folder the researcher types. True if saved now."""
        if then is not None:
            self._after_save.append(then)
        if self.study is None:
            self._run_after_save()
            return True
        if self._save_screen is not None:
            return False  # the dialog is up: this waits with the rest
        try:
            self.study.save()
        except (OSError, LockFailed) as exc:
            self._save_failed(exc)
            return False
        self._saved()
        return True

    def _save_failed(self, exc: OSError | LockFailed) -> None:
        assert self.study is not None
        kiosk = self.config.kiosk
        screen = SaveFailedScreen(str(self.study.path), save_error_text(exc), retry_s=SAVE_RETRY_S, kiosk=kiosk,
                                  suggestion="" if kiosk else str(Path("~/bibr-tui-rescue").expanduser()))
        self._save_screen = screen
        self._tell_researcher(f"cannot save {self.study.path}: {save_error_text(exc).rstrip('.')}; the participant "
                              f"was asked to call you, and saving is retried every {SAVE_RETRY_S:g} s")
        self.push_screen(screen)

    def _tell_researcher(self, text: str) -> None:
        """A served kiosk's message for the researcher, never on the participant's screen: on the app's stderr,
        which ``bibr-tui serve`` passes on to its console line by line (bibr_tui/serve.py)."""
        if not (self.config.kiosk and self.config.transport == "web"):
            return
        import os

        try:
            os.write(2, f"bibr-tui: {text}\n".encode("utf-8", "replace"))
        except OSError:
            pass

    def retry_save(self, *, auto: bool = False) -> bool:
        """Retry (the dialog's button, and every few seconds)."""
        if self.study is None or self._save_screen is None:
            return True
        try:
            self.study.save()
        except (OSError, LockFailed) as exc:
            self._save_screen.failed(str(self.study.path), save_error_text(exc), auto=auto)
            return False
        self._tell_researcher(f"saved {self.study.path} again, after {self._save_screen.attempts} failed attempts")
        self._saved()
        return True

    def save_elsewhere(self, folder: str) -> bool:
        """Go on saving in ``folder`` (as a data dir: ``folder/sessions/<id>.json``); the record says it moved.
        Never in a kiosk: a participant does not choose the server's folders."""
        if self.study is None or self._save_screen is None or self.config.kiosk:
            return self.study is None or self._save_screen is None
        error = self._save_screen.error
        try:
            self.study.move_to(Path(folder), error=error)
        except (OSError, LockFailed, SessionBusy) as exc:
            target = Path(folder).expanduser() / "sessions" / f"{self.study.session.session_id}.json"
            self._save_screen.failed(str(target), save_error_text(exc) if isinstance(exc, (OSError, LockFailed))
                                     else str(exc))
            return False
        self.store = self.study.store
        self.notify(f"The session is now saved in {self.study.path}.", markup=False, timeout=8)
        self._saved()
        return True

    def _saved(self) -> None:
        screen, self._save_screen = self._save_screen, None
        self._show_lock_note()
        if screen is not None and screen.is_attached:
            if screen is not self.screen:
                # another dialog (quit, help) is over it: it goes, and what waits runs, when that one does
                screen.saved_meanwhile = True
                return
            screen.dismiss(None)
        self._run_after_save()

    def _run_after_save(self) -> None:
        pending, self._after_save = self._after_save, []
        for then in pending:
            then()

    def _show_lock_note(self) -> None:
        note = self.study.lock_note if self.study is not None else None
        if note and not self._lock_note_shown:
            self._lock_note_shown = True
            self.notify(f"Note: {note}.", markup=False, timeout=10)

    # --- quitting -----------------------------------------------------------------------------
    def action_request_quit(self) -> None:
        if isinstance(self.screen, QuitScreen):
            return
        saved = str(self.study.path) if self.study is not None else None
        if saved is not None and self.config.kiosk:
            saved = _("this study's data folder")
        self.push_screen(QuitScreen(saved, unsaved=self._save_screen is not None), self._quit_answer)

    def _quit_answer(self, quit_: bool | None) -> None:
        if not quit_:
            return
        self.quit_requested = True
        if self.study is None or self.study.session.finished_at:
            self.exit()
            return
        for screen in self.game_screens():
            screen.record_partial()
        self.study.stop("quit")
        self.stopped_by = "quit"
        study = self.study

        def leave() -> None:
            study.close()
            self.exit()

        self.save_study(leave)

    # --- signals -------------------------------------------------------------------------------
    def _install_signal_handlers(self) -> None:
        import asyncio

        loop = asyncio.get_running_loop()
        for name in STOP_SIGNALS:
            sig = getattr(signal, name)
            loop.add_signal_handler(sig, self._on_signal, name)
            self._signals.append(sig)

    def _on_signal(self, name: str) -> None:
        """SIGTERM, SIGHUP, SIGINT: keep the demonstration in progress as abandoned, save (in a rescue
        folder if the data dir fails), release the lock and leave (Textual restores the terminal)."""
        code = 128 + getattr(signal, name)
        if self.stopped_by is not None and self.stopped_by != "quit":
            # a second signal while leaving, or a signal after a crash or an unasked exit: everything
            # was kept then; just leave
            self._exit_watchdog(code, EXIT_WATCHDOG_S["second"])
            self.exit(return_code=code)
            return
        self.stopped_by = name
        try:
            self._keep_everything(name)
        finally:
            self._exit_watchdog(code, EXIT_WATCHDOG_S.get(name, EXIT_WATCHDOG_S["other"]))
            self.exit(return_code=code)

    def _exit_watchdog(self, code: int, after_s: float) -> None:
        """End the process ``after_s`` from now if Textual's shutdown has not. The session is saved and its
        lock released by then; but the shutdown writes to the terminal, and a terminal that has gone away
        (a closed window, a dropped SSH link) can leave it waiting for ever on its output queue (seen under
        load, py-spy: ``WriterThread.stop`` blocked in ``Queue.put``). Not under Pilot (tests)."""
        if self.is_headless:
            return
        import os
        import threading

        timer = threading.Timer(after_s, os._exit, args=(code,))
        timer.daemon = True
        timer.start()

    def _keep_everything(self, why: str) -> None:
        """The last save before the process ends: the partial demonstration as abandoned, ``stopped_by``,
        the session saved (or rescued elsewhere), the lock released."""
        study = self.study
        if study is None:
            return
        for screen in self.game_screens():
            screen.record_partial()
        if not study.session.finished_at:
            study.stop(why)
        old = study.store.sessions_dir
        try:
            path = study.rescue_save()
        except (OSError, LockFailed) as exc:
            self.save_error = f"{study.path}: {save_error_text(exc)}"
            return  # every place failed: the CLI says so
        if path.parent != old:
            self.rescued_to = path
            self.store = study.store
        study.close()

    def on_exit_app(self, event) -> None:
        """An exit the app did not ask for — textual-serve's page sends a quit message when its tab
        closes, Textual turns it into this — keeps everything as a signal does (``stopped_by: "exit"``).
        (Runs before Textual's own handler ends the message loop.)"""
        study = self.study
        if self.stopped_by is not None or self.quit_requested or study is None or study.session.finished_at:
            return
        self.stopped_by = "exit"
        self._keep_everything("exit")

    # --- unexpected errors ----------------------------------------------------------------------
    def crash(self, error: Exception) -> None:
        """An unexpected exception raised where Textual does not see it (the game clock's ticks run as bare
        event-loop callbacks): handled as every unhandled exception is (:meth:`_handle_exception`)."""
        self._handle_exception(error)

    def _handle_exception(self, error: Exception) -> None:
        """Any unhandled exception: keep the data, write a crash report, then let Textual exit
        (it restores the terminal); the CLI tells the person where both are. A write to a terminal or
        web server that has gone is no crash: it is the hang-up (:meth:`_hung_up`)."""
        if terminal_gone(error):
            self._hung_up()
            return
        self.stopped_by = "crash"
        try:
            self._keep_everything("crash")
        except Exception:  # noqa: BLE001 - the report below still gets written
            pass
        try:
            self.crash_report = write_crash_report(self.store.data_dir, error,
                                                   self.study.session.session_id if self.study else None)
        except OSError:
            self.crash_report = None
        super()._handle_exception(error)
        self._exit_watchdog(1, EXIT_WATCHDOG_S["other"])  # (a broken terminal can hold the shutdown too)
        if self.crash_report is not None:
            self._exit_renderables.clear()  # the traceback is in the report, not on a participant's screen

    def _hung_up(self) -> None:
        """The terminal (or, served, the web server's pipe) went away under a write. That is what SIGHUP
        says, and the kernel sends it too (the controlling terminal's hang-up, or ``PR_SET_PDEATHSIG``
        when the server dies), but which of the two the app notices first is a race: either way the
        session is kept as for SIGHUP (unless a stop is already recorded) and the app leaves with
        SIGHUP's code, without a crash report (there is no bug to report) and without more writes."""
        code = 128 + signal.SIGHUP
        if self.stopped_by is None and not self.quit_requested:
            self.stopped_by = "SIGHUP"
            try:
                self._keep_everything("SIGHUP")
            except Exception:  # noqa: BLE001 - leaving matters more now; the last save stands
                pass
        self._return_code = code
        self._exit_watchdog(code, EXIT_WATCHDOG_S["SIGHUP"])
        self.exit(return_code=code)

    # --- tests ------------------------------------------------------------------------------------
    def game_screens(self) -> list:
        """The game screens on the stack (the module is imported when first needed: the first
        frame does not need it)."""
        from bibr_tui.ui.screens.game import GameScreen

        return [s for s in self.screen_stack if isinstance(s, GameScreen)]

    def advance(self, n: int = 1) -> None:
        """Manual clock: run ``n`` ticks of the game screen (demonstration or rollout)."""
        screens = self.game_screens()
        if not screens:
            raise RuntimeError("no game screen")
        screens[-1].ticker.advance(n)


def terminal_gone(error: BaseException) -> bool:
    """Whether ``error`` says the other end of the app's output has gone: a broken pipe or a reset
    connection (the web server's pipes), or EIO from a pseudo-terminal whose window closed."""
    import errno

    if isinstance(error, (BrokenPipeError, ConnectionResetError)):
        return True
    return isinstance(error, OSError) and error.errno == errno.EIO


def write_crash_report(data_dir: Path, error: BaseException, session_id: str | None) -> Path:
    """``<data dir>/logs/crash-<UTC time>-<pid>.txt``: traceback, versions, session id."""
    import os
    import platform
    import traceback
    from datetime import datetime, timezone

    import textual

    from bibr_tui import __version__
    from bibr_tui.records.store import atomic_write_text

    logs = Path(data_dir) / "logs"
    logs.mkdir(mode=0o700, parents=True, exist_ok=True)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    path = logs / f"crash-{stamp}-{os.getpid()}.txt"
    text = (f"bibr-tui {__version__} crash report\n"
            f"time: {stamp}\nsession: {session_id or '-'}\n"
            f"python: {platform.python_version()} ({platform.platform()})\ntextual: {textual.__version__}\n\n"
            + "".join(traceback.format_exception(type(error), error, error.__traceback__)))
    inner = getattr(error, "error", None)  # textual's WorkerFailed holds the worker's own error, not chained
    if isinstance(inner, BaseException) and inner is not error.__cause__ and inner is not error.__context__:
        text += "\nthe worker's error:\n" + "".join(traceback.format_exception(type(inner), inner,
                                                                               inner.__traceback__))
    atomic_write_text(path, text)
    return path


class WebBibrApp(BibrApp):
    """The app in a browser (``bibr-tui serve``): Ctrl+X quits, since the browser takes Ctrl+Q."""

    BINDINGS = [Binding("ctrl+q", "request_quit", "Quit", priority=True, show=False),
                Binding("ctrl+x", "request_quit", N_("Quit"), priority=True)]
    QUIT_KEY_TEXT = "Ctrl+X"


def create_app(config: AppConfig) -> BibrApp:
    """The one way to build the app: used by the CLI and by the tests."""
    if config.transport not in TRANSPORTS:
        raise ValueError(f"transport must be one of {', '.join(TRANSPORTS)}, not {config.transport!r}")
    return WebBibrApp(config) if config.transport == "web" else BibrApp(config)
