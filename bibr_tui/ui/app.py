"""The Textual app and the one factory that the CLI and the tests both use."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from textual.app import App
from textual.binding import Binding

from bibr_tui.study.game import Game, ResumeError
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.records import SessionBusy, SessionStore, new_participant_id, scan_sessions
from bibr_tui.study.run import DEFAULT_TIME_LIMIT_S, StudyRun
from bibr_tui.ui.screens.modals import CardScreen, QuitScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen


#: Seconds a card stays up in autoplay.
AUTO_CARD_S = 1.0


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
        #: cards turn by themselves after this many seconds (autoplay), else they wait for Enter
        self.auto_continue_s: float | None = AUTO_CARD_S if config.autoplay else None
        if config.theme:
            self.theme = config.theme

    def on_mount(self) -> None:
        if self.config.resume is not None:
            self.continue_run(self.config.resume)
        elif self.config.skip_welcome:
            self.start_run(self.config.participant or new_participant_id())
        else:
            from bibr_tui.ui.screens.welcome import WelcomeScreen

            unfinished, unreadable = scan_sessions(self.store)
            self.push_screen(WelcomeScreen(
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
        self.call_after_refresh(self.study.save)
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
        game = self.study.next_game()
        if game is None:
            self.after_games()
            return
        from bibr_tui.ui.screens.game import GameScreen

        screen = GameScreen(self.study, game, self.game_done, manual=self.config.manual_clock,
                            autoplay=self.config.autoplay)
        self.switch_or_push(screen)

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
        self.study.set_survey(ratings, comments)
        self.show_thanks()

    def show_thanks(self) -> None:
        assert self.study is not None
        from bibr_tui.ui.screens.survey import ThanksScreen

        path = self.study.finish()
        self.switch_or_push(ThanksScreen(self.study.summaries(), str(path)))
        if self.config.exit_after:
            self.set_timer(AUTO_CARD_S, self.exit)

    # --- quitting -----------------------------------------------------------------------------
    def action_request_quit(self) -> None:
        if isinstance(self.screen, QuitScreen):
            return
        saved = str(self.study.path) if self.study is not None else None
        self.push_screen(QuitScreen(saved), self._quit_answer)

    def _quit_answer(self, quit_: bool | None) -> None:
        if not quit_:
            return
        self.quit_requested = True
        for screen in self.game_screens():
            screen.record_partial()
        if self.study is not None:
            self.study.save()
        self.exit()

    # --- unexpected errors ----------------------------------------------------------------------
    def _handle_exception(self, error: Exception) -> None:
        """Any unhandled exception: keep the data, write a crash report, then let Textual exit
        (it restores the terminal); the CLI tells the person where both are."""
        try:
            for screen in self.game_screens():
                screen.record_partial()
            if self.study is not None:
                self.study.save()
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
