"""The Textual app and the one factory that the CLI and the tests both use."""

from __future__ import annotations

import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from textual.app import App
from textual.binding import Binding

from bibr_tui.study.game import Game, ResumeError
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.records import SessionBusy, SessionStore, find_leftovers, new_participant_id, scan_sessions
from bibr_tui.study.run import DEFAULT_TIME_LIMIT_S, StudyRun, save_error_text
from bibr_tui.ui.screens.modals import CardScreen, QuitScreen, SaveFailedScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen


#: Seconds a card stays up in autoplay.
AUTO_CARD_S = 1.0
#: A failed save is tried again by itself this often (seconds), while its dialog is up.
SAVE_RETRY_S = 3.0
#: The signals that end the app: the demonstration in progress is kept as abandoned, the session saved
#: and its lock released (SIGINT: only from outside, e.g. ``kill -INT``; Ctrl+C is a key in the app).
STOP_SIGNALS = ("SIGTERM", "SIGHUP", "SIGINT")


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


class BibrApp(App[None]):
    CSS_PATH = "app.tcss"
    TITLE = "bibr-tui"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [Binding("ctrl+q", "request_quit", "Quit", priority=True)]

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

    def on_mount(self) -> None:
        handle = self.config.handle_signals
        if handle or (handle is None and not self.is_headless):
            self._install_signal_handlers()
        if self.config.resume is not None:
            self.continue_run(self.config.resume)
        elif self.config.skip_welcome:
            self.start_run(self.config.participant or new_participant_id())
        else:
            from bibr_tui.ui.screens.welcome import WelcomeScreen

            unfinished, unreadable = scan_sessions(self.store)
            self.push_screen(WelcomeScreen(
                leftovers=find_leftovers(self.store.data_dir),
                participant=self.config.participant or new_participant_id(),
                consent=self.config.protocol.consent,
                data_dir=str(self.store.sessions_dir),
                on_start=self.start_run,
                unfinished=unfinished,
                unreadable=unreadable,
                on_resume=self.resume_session,
            ))

    def resume_session(self, session_id: str) -> None:
        try:
            study = StudyRun.resume(self.store, session_id)
        except (ResumeError, FileNotFoundError, ValueError, SessionBusy) as exc:
            self.notify(str(exc), severity="error", markup=False, timeout=8)
            return
        self.continue_run(study)

    def continue_run(self, study: StudyRun) -> None:
        """Carry on a resumed session at its first unfinished demonstration."""
        self.study = study
        self._show_lock_note()
        game = study.current_game
        if game is not None and not game.over:
            rnd = game.current_round
            where = (f"Game {game.index} of {study.games_total} ({game.label}), round {rnd.index}, "
                     f"demonstration {len(rnd.complete) + 1} of {game.settings.demos_per_round}.")
            intro = (f"Resuming session {study.session.session_id}",
                     f"Participant {study.session.participant_id}. Continuing at: {where}\n\n"
                     "The learned policies were rebuilt from the stored demonstrations.")
            from bibr_tui.ui.screens.game import GameScreen

            self.switch_or_push(GameScreen(study, game, self.game_done, manual=self.config.manual_clock,
                                           intro=intro))
        elif study._next < study.games_total:
            self.next_game()
        else:
            self.after_games()

    # --- the flow --------------------------------------------------------------------------
    def start_run(self, participant_id: str) -> None:
        c = self.config
        self.study = StudyRun(c.protocol, self.store, participant_id=participant_id, condition=c.condition,
                            seed=c.seed, tick_ms=c.tick_ms, time_limit_s=c.time_limit_s, motion=c.motion)
        # nothing is recorded yet: the first file can wait until the first frame is on screen
        self.call_after_refresh(self.save_study)
        methods = [spec.method for spec in self.study.plan if not spec.practice] or \
            [spec.method for spec in self.study.plan]
        self.switch_or_push(InstructionsScreen(world=self.study.worlds[0], methods=methods, on_begin=self.next_game,
                                               extra=self.config.protocol.instructions,
                                               tick_ms=self.study.tick_ms))
        if self.config.autoplay:
            self.set_timer(AUTO_CARD_S, self.next_game)

    def switch_or_push(self, screen) -> None:
        if len(self.screen_stack) > 1:
            self.switch_screen(screen)
        else:
            self.push_screen(screen)

    def next_game(self) -> None:
        assert self.study is not None
        game = self.study.next_game(save=False)
        if game is None:
            self.after_games()
            return
        from bibr_tui.ui.screens.game import GameScreen

        def show() -> None:
            self.switch_or_push(GameScreen(self.study, game, self.game_done, manual=self.config.manual_clock,
                                           autoplay=self.config.autoplay))

        self.save_study(show)

    def game_done(self, game: Game) -> None:
        assert self.study is not None
        if self.study._next < self.study.games_total:
            nxt = self.study.plan[self.study._next]
            status = {"succeeded": "The learned policy succeeded.", "rounds_exhausted": "All rounds are used.",
                      "abandoned": "The game was given up."}.get(game.status, "")
            self.push_screen(CardScreen(f"{game.label} is over", f"{status}\n\nNext: the {nxt.label} game."),
                             lambda _: self.next_game())
        else:
            self.after_games()

    def after_games(self) -> None:
        assert self.study is not None
        if self.config.protocol.survey and self.study.survey_labels:
            from bibr_tui.ui.screens.survey import SurveyScreen

            self.switch_or_push(SurveyScreen(self.study.survey_labels, self.survey_done,
                                             question=self.config.protocol.survey_question,
                                             comment=self.config.protocol.survey_comment))
        else:
            self.show_thanks()

    def survey_done(self, ratings: dict[str, int], comments: dict[str, str]) -> None:
        assert self.study is not None
        self.study.set_survey(ratings, comments, save=False)
        self.show_thanks()

    def show_thanks(self) -> None:
        assert self.study is not None
        from bibr_tui.ui.screens.survey import ThanksScreen

        study = self.study
        study.finish(save=False)

        def thanks() -> None:
            study.close()
            self.switch_or_push(ThanksScreen(study.summaries(), str(study.path)))
            if self.config.exit_after:
                self.set_timer(AUTO_CARD_S, self.exit)

        self.save_study(thanks)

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
        except OSError as exc:
            self._save_failed(exc)
            return False
        self._saved()
        return True

    def _save_failed(self, exc: OSError) -> None:
        assert self.study is not None
        screen = SaveFailedScreen(str(self.study.path), save_error_text(exc), retry_s=SAVE_RETRY_S,
                                  suggestion=str(Path("~/bibr-tui-rescue").expanduser()))
        self._save_screen = screen
        self.push_screen(screen)

    def retry_save(self, *, auto: bool = False) -> bool:
        """Retry (the dialog's button, and every few seconds)."""
        if self.study is None or self._save_screen is None:
            return True
        try:
            self.study.save()
        except OSError as exc:
            self._save_screen.failed(str(self.study.path), save_error_text(exc), auto=auto)
            return False
        self._saved()
        return True

    def save_elsewhere(self, folder: str) -> bool:
        """Go on saving in ``folder`` (as a data dir: ``folder/sessions/<id>.json``); the record says it moved."""
        if self.study is None or self._save_screen is None:
            return True
        error = self._save_screen.error
        try:
            self.study.move_to(Path(folder), error=error)
        except (OSError, SessionBusy) as exc:
            target = Path(folder).expanduser() / "sessions" / f"{self.study.session.session_id}.json"
            self._save_screen.failed(str(target), save_error_text(exc) if isinstance(exc, OSError) else str(exc))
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
        self.push_screen(QuitScreen(saved, unsaved=self._save_screen is not None), self._quit_answer)

    def _quit_answer(self, quit_: bool | None) -> None:
        if not quit_:
            return
        self.quit_requested = True
        if self.study is None or self.study.session.finished_at:
            self.exit()
            return
        for screen in self.game_screens():
            screen.record_partial(save=False)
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
        if self.stopped_by is not None and self.stopped_by != "quit":
            return  # a second signal while leaving
        self.stopped_by = name
        try:
            self._keep_everything(name)
        finally:
            self.exit(return_code=128 + getattr(signal, name))

    def _keep_everything(self, why: str) -> None:
        """The last save before the process ends: the partial demonstration as abandoned, ``stopped_by``,
        the session saved (or rescued elsewhere), the lock released."""
        study = self.study
        if study is None:
            return
        for screen in self.game_screens():
            screen.record_partial(save=False)
        if not study.session.finished_at:
            study.stop(why)
        old = study.store.sessions_dir
        try:
            path = study.rescue_save()
        except OSError as exc:
            self.save_error = f"{study.path}: {save_error_text(exc)}"
            return  # every place failed: the CLI says so
        if path.parent != old:
            self.rescued_to = path
            self.store = study.store
        study.close()

    # --- unexpected errors ----------------------------------------------------------------------
    def _handle_exception(self, error: Exception) -> None:
        """Any unhandled exception: keep the data, write a crash report, then let Textual exit
        (it restores the terminal); the CLI tells the person where both are."""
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
        if self.crash_report is not None:
            self._exit_renderables.clear()  # the traceback is in the report, not on a participant's screen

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


def write_crash_report(data_dir: Path, error: BaseException, session_id: str | None) -> Path:
    """``<data dir>/logs/crash-<UTC time>-<pid>.txt``: traceback, versions, session id."""
    import os
    import platform
    import traceback
    from datetime import datetime, timezone

    import textual

    from bibr_tui import __version__
    from bibr_tui.study.records import atomic_write_text

    logs = Path(data_dir) / "logs"
    logs.mkdir(mode=0o700, parents=True, exist_ok=True)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    path = logs / f"crash-{stamp}-{os.getpid()}.txt"
    text = (f"bibr-tui {__version__} crash report\n"
            f"time: {stamp}\nsession: {session_id or '-'}\n"
            f"python: {platform.python_version()} ({platform.platform()})\ntextual: {textual.__version__}\n\n"
            + "".join(traceback.format_exception(type(error), error, error.__traceback__)))
    atomic_write_text(path, text)
    return path


def create_app(config: AppConfig) -> BibrApp:
    """The one way to build the app: used by the CLI and by the tests."""
    return BibrApp(config)
