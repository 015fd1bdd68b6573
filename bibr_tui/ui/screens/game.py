"""The game screen: round cards, demonstrations on a fixed tick, learning, the rollout.

One game is one coroutine, :meth:`GameScreen.play` (a Textual worker), in the steps of
:func:`bibr_tui.study.headless.play_game`: a card says who the person steers → demonstrations until
the round has ``demos_per_round`` complete ones, each saved as it ends → learning in a daemon thread
(the UI keeps drawing), saved → the rollout, animated with fading trails → a result card. The game
ends on a successful rollout or after its last round. The screen keeps what is on it: the
demonstration or the rollout, the clock and why it is held.

The clock ticks at the session's ``tick_ms`` (20 ms in the pixel world). A rollout
is animated on the same clock, ``rollout_stride`` of its ticks per clock tick: in
real time when it lasts at most ``ROLLOUT_MAX_S``, faster otherwise, so that a
rollout that runs to its horizon (1,530–1,590 ticks on the bundled maps, about
31 s of game time) is shown in under 8 s (4 ticks a frame). Enter skips the rest.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
from enum import StrEnum

from rich.text import Text
from textual import events, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Center, Middle
from textual.reactive import reactive
from textual.screen import Screen
from textual.widgets import Footer, LoadingIndicator, Static
from textual.worker import WorkerCancelled, WorkerFailed

from bibr_tui.study.game import Game, LiveDemonstration, RoundResult
from bibr_tui.study.run import StudyRun, set_stalls
from bibr_tui.study.seeds import derive
from bibr_tui.ui import texts
from bibr_tui.ui.autopilot import Autopilot
from bibr_tui.ui.clock import Ticker
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.screens.modals import CardScreen, HelpScreen, glide_text
from bibr_tui.ui.widgets import HudLine
from bibr_tui.world.blocks import KEYMAP
from bibr_tui.world.episode import Episode, compute_metrics

#: Lines of the screen that are not the maze: title, stats, message, footer.
CHROME_LINES = 4
#: Movement keys are ignored this long after a demonstration ends (a held key must not start the next).
SETTLE_S = 0.6
#: The HUD's counters are repainted at most this often while the blocks move.
HUD_PERIOD_MS = 200
#: Autoplay waits this long on a fresh demonstration before its first key.
AUTOPLAY_START_S = 0.4
COUNTDOWN_STEPS = 3
COUNTDOWN_STEP_S = 0.5
#: A rollout animation lasts at most about this long: longer rollouts are shown several ticks a frame.
ROLLOUT_MAX_S = 10.0
#: The worker group of a game's round flow (:meth:`GameScreen.play`), which runs until the game is over.
ROUNDS = "rounds"


class Phase(StrEnum):
    """What the game screen shows (the round flow sets it; the title, the learning indicator and
    which keys do what follow it)."""

    CARD = "card"            #: a round card (or the resume card) is up
    READY = "ready"          #: a demonstration waits for its first key
    RUNNING = "running"      #: a demonstration is on the clock
    SAVING = "saving"        #: waiting for the session to be safe on disk
    LEARNING = "learning"    #: the forests are being trained
    ROLLOUT = "rollout"      #: the learned policies play, animated
    RESULT = "result"        #: the rollout's result card is up
    OVER = "over"            #: the game is over (the screen dismisses)


class Hold(StrEnum):
    """Why the clock of a demonstration or a rollout is held. Several may hold at once; the countdown
    begins when the last of the others ends, and the clock goes on when it has counted down."""

    USER = "user"              #: ``p``
    MODAL = "modal"            #: a dialog is over the screen
    RESIZE = "resize"          #: the terminal was resized (and holds while it is too small)
    BLUR = "blur"              #: the window or tab lost the focus
    COUNTDOWN = "countdown"    #: about to go on (after the others, or a stall)


#: what the message line says while a hold holds (the first of these that does)
HOLD_TEXT = {Hold.USER: "Paused. Press p to resume.",
             Hold.BLUR: "Paused: this window is not in front. Click it (or switch back) to go on."}


def rollout_stride(n_ticks: int, tick_ms: float) -> int:
    """Rollout ticks shown per clock tick: 1 (real time) if the rollout lasts at most
    ``ROLLOUT_MAX_S``, else just enough that it takes no longer."""
    return max(1, math.ceil(n_ticks * tick_ms / (ROLLOUT_MAX_S * 1000.0)))


async def in_daemon_thread(fn: Callable[[], object]):
    """``await`` ``fn()`` run in a daemon thread (which the process does not wait for when it ends)."""
    import threading

    loop = asyncio.get_running_loop()
    fut = loop.create_future()

    def deliver(ok: bool, value) -> None:
        if not fut.done():
            fut.set_result(value) if ok else fut.set_exception(value)

    def run() -> None:
        try:
            value, ok = fn(), True
        except BaseException as exc:  # noqa: BLE001 - handed to the awaiting task
            value, ok = exc, False
        try:
            loop.call_soon_threadsafe(deliver, ok, value)
        except RuntimeError:  # the loop is closed: the app has ended
            pass

    threading.Thread(target=run, name="bibr-learn", daemon=True).start()
    return await fut


def movement_key(key: str) -> str | None:
    """``w``/``W`` (Shift, Caps Lock) and arrows (also with Shift) → our key names."""
    if key.startswith("shift+"):
        key = key[len("shift+"):]
    if len(key) == 1:
        key = key.lower()
    return key if key in KEYMAP else None


class GameScreen(Screen[Game]):
    """One game: shows it and turns keys into the core's calls; :meth:`play` runs its rounds. Dismisses
    with the game once it is over. Saving is the app's (``await app.saved()``), awaited where the core
    has recorded something: a demonstration added, a round learned, a rollout's stalls noted."""

    BINDINGS = [
        Binding("p", "pause", "Pause"),
        Binding("r", "restart", "Restart demo"),
        Binding("question_mark", "help", "Help", key_display="?"),
        Binding("f1", "help", "Help", show=False),
        Binding("enter", "skip", "Skip rollout", show=False),
    ]

    phase: reactive[Phase] = reactive(Phase.CARD, init=False)

    def __init__(self, study: StudyRun, game: Game, *, manual: bool = False,
                 intro: tuple[str, str] | None = None, autoplay: bool = False):
        super().__init__()
        self.set_reactive(GameScreen.phase, Phase.CARD)
        #: ``--autoplay``: the scripted demonstrator presses the keys (:class:`Autopilot`)
        self.autoplay = autoplay
        self.autopilot: Autopilot | None = None
        #: a card to show before starting (e.g. where a resumed session goes on)
        self.intro = intro
        self.study = study
        self.game = game
        self.world = game.world
        self.manual = manual
        self.ticker = Ticker(study.tick_ms, self._on_tick, manual=self.manual,
                             on_error=lambda exc: self.app.crash(exc), on_stall=self._on_stall)
        # the HUD's counters change every tick; a person reads them at a few Hz (and each repaint costs bytes)
        self._hud_every = max(1, round(HUD_PERIOD_MS / study.tick_ms)) if not manual else 1
        self.live: LiveDemonstration | None = None
        self.rollout_ep: Episode | None = None
        #: why the clock is held (empty: it is not)
        self.holds: set[Hold] = set()
        #: what the round flow waits for: the end of the demonstration or the rollout on screen
        self._waiting: asyncio.Future | None = None
        self._t0_monotonic: float | None = None
        self._rollout_round = None
        self._settle_until = 0.0
        self._last_hint = 0.0
        self._too_small = False
        self._countdown = 0
        #: which countdown's steps may run (a newer countdown ends an older one's)
        self._countdown_gen = 0
        #: rollout animation: ticks shown so far, and how many per clock tick
        self._rollout_shown = 0
        self._rollout_stride = 1
        #: stalls of the rollout animation on screen: [{t_ms (of the rollout tick shown), length_ms}]
        self._rollout_stalls: list[dict] = []

    # --- layout -------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield HudLine(id="hud-title")
        yield HudLine(id="hud-stats")
        with Middle(id="stage"):
            with Center():
                yield MazeView(self.world, id="maze")
        yield Static(id="too-small", markup=False)
        yield LoadingIndicator(id="learning")
        yield Static(id="message", markup=False)
        yield Footer()

    @property
    def maze(self) -> MazeView:
        return self.query_one(MazeView)

    def on_mount(self) -> None:
        self.query_one("#learning").display = False
        self.query_one("#too-small").display = False
        self._fit()
        self._title()
        self.play()

    # --- the round flow -----------------------------------------------------------------------
    @work(group=ROUNDS, exclusive=True, name="rounds")
    async def play(self) -> None:
        """The game, one step after the other, as :func:`~bibr_tui.study.headless.play_game` plays it:
        demonstrations until the round has its complete ones (each saved), learning (saved), the rollout
        animated (its stalls saved), the result card; round after round until the game is over. A resumed
        game goes on where it stands: within a round (no round card), or learning if its demonstrations
        are all in."""
        if self.intro is not None:
            await self.app.push_screen_wait(CardScreen(*self.intro))
        card = not self.game.current_round.demonstrations
        while not self.game.over:
            if self.game.demonstrations_needed:
                if card:
                    await self._round_card()
                await self._demonstrations()
                if self.game.over:  # abandoned (the session was stopped meanwhile)
                    break
            result = await self._learn()
            await self.app.saved()
            await self._rollout(result)
            await self._result_card()
            card = True
        self._finish_game()

    async def _round_card(self) -> None:
        self.phase = Phase.CARD
        self.maze.reset()
        self._stats([], None, self.game.controllers())
        title, body = texts.round_card(self.game, glide_text(self.world, self.study.tick_ms))
        await self.app.push_screen_wait(CardScreen(title, Text(body)))

    async def _demonstrations(self) -> None:
        """Demonstrations until the round has its complete ones, each saved when it ends (a failed save
        waits here until it is)."""
        note = ""
        while self.game.demonstrations_needed and not self.game.over:
            self._new_demo(note)
            status = await self._until_ended()
            await self.app.saved()
            self._settle_until = time.monotonic() + SETTLE_S
            if status == "timed_out":
                self.notify(f"Time is up ({self.study.time_limit_s:g} s). This demonstration will be repeated.",
                            severity="warning", markup=False)
            note = f"Demonstration {len(self.game.current_round.complete)} done. " if status == "complete" else ""

    async def _learn(self) -> RoundResult:
        """The round learned (in memory; the caller has it saved)."""
        self.phase = Phase.LEARNING
        try:
            result = await self._compute().wait()
        except WorkerFailed as failed:
            raise failed.error from None  # (this worker's failure is the app's, with the error itself)
        except WorkerCancelled:
            raise asyncio.CancelledError from None  # the screen is going: so is this worker
        self._rollout_round = self.game.current_round
        self.game.apply_round(result)
        self.phase = Phase.SAVING
        return result

    @work(exclusive=True, group="learn", exit_on_error=False)
    async def _compute(self) -> RoundResult:
        """Learning in a daemon thread, awaited by a Textual worker (tests wait for the worker): a signal
        or Ctrl+Q during learning ends the app at once, without waiting for the forests (a thread
        worker's pool is joined when the process exits)."""
        return await in_daemon_thread(self.game.compute_round)

    async def _rollout(self, result: RoundResult) -> None:
        """The rollout animated to its end (or Enter); the stalls of its animation saved, if any."""
        self._start_rollout(result)
        if await self._until_ended():
            await self.app.saved()

    async def _result_card(self) -> None:
        self.phase = Phase.RESULT
        ep = self.rollout_ep
        assert ep is not None
        g = self.game
        rnd_index = self._rollout_round.index if self._rollout_round is not None else g.current_round.index
        await self.app.push_screen_wait(CardScreen(f"{g.label}: rollout of round {rnd_index}",
                                                   Text("\n".join(texts.result_lines(ep, self.world, g)))))

    async def _until_ended(self):
        """What the demonstration or the rollout on screen ends with (:meth:`_ended`)."""
        self._waiting = asyncio.get_running_loop().create_future()
        return await self._waiting

    def _ended(self, value) -> None:
        """The demonstration (its status) or the rollout (whether stalls were added) on screen has ended:
        the round flow goes on."""
        waiting, self._waiting = self._waiting, None
        if waiting is not None and not waiting.done():
            waiting.set_result(value)

    def _finish_game(self) -> None:
        self.phase = Phase.OVER
        self._stop_clock()
        self.dismiss(self.game)

    # --- text ---------------------------------------------------------------------------
    def watch_phase(self, phase: Phase) -> None:
        """Title, the learning indicator and the learning message follow the phase (saving, the result
        card and the end keep the title as it was, with the clock's last reading)."""
        if phase not in (Phase.SAVING, Phase.RESULT, Phase.OVER):
            self._title()
        learning = phase == Phase.LEARNING
        self.query_one("#learning").display = learning
        if learning:
            self._message("Learning from your demonstrations…")

    def _title(self) -> None:
        g = self.game
        rnd = g.current_round
        if self.phase in (Phase.ROLLOUT, Phase.RESULT) and self._rollout_round is not None:
            rnd = self._rollout_round
        self._title_text = texts.title_text(g, self.study.games_total, self.phase, rnd.index, len(rnd.complete) + 1)
        self._clock(None)

    def _clock(self, t_ms: float | None) -> None:
        clock = f" · {t_ms / 1000:4.1f} s" if t_ms is not None else ""
        self.query_one("#hud-title", HudLine).show(Text(self._title_text + clock, style="bold"))

    def _stats(self, ticks, t_ms: float | None, controllers: tuple[str, str], metrics=None) -> None:
        m = metrics if metrics is not None else compute_metrics(self.world, ticks,
                                                                bump_count=self.game.settings.bump_count)
        hud = self.query_one("#hud-stats", HudLine)
        hud.show(Text(texts.stats_text(m, controllers, hud.content_size.width or 78)))
        if t_ms is not None and self.phase in (Phase.RUNNING, Phase.ROLLOUT):
            self._clock(t_ms)

    def _message(self, text: str) -> None:
        self.query_one("#message", Static).update(Text(text))

    # --- a demonstration --------------------------------------------------------------------
    def _new_demo(self, note: str = "") -> None:
        self.live = self.game.new_demonstration()
        self._t0_monotonic = None
        self.phase = Phase.READY  # (its watcher writes the title with the demonstration's number)
        self.maze.reset()
        self._stats([], 0.0, self.live.controllers)
        self._message(texts.start_prompt(self.live.demonstrated, note))
        self.autopilot = None
        if self.autoplay:
            self.set_timer(AUTOPLAY_START_S, self._autopilot_start)

    def on_key(self, event: events.Key) -> None:
        """Every key that reaches the screen while a demonstration is on it goes into its key log (with
        what became of it), except Ctrl combinations: the app's shortcuts (Ctrl+Q quits, recorded as
        the session's stop) and the terminal's or browser's own, not play. Other keys go on to the
        bindings (``p``, ``r``, …) after they are logged."""
        key = movement_key(event.key)
        if key is None:
            if "ctrl+" not in event.key:
                self._note(event.key, "command" if event.key in COMMAND_KEYS else "unknown")
            return
        event.stop()
        event.prevent_default()
        if self.autoplay:
            self._note(key, "autoplay")  # autoplay: the scripted demonstrator has the keys
            return
        self._move_key(key)

    def _key_ms(self) -> float:
        """A key's time on the demonstration's axis: active time (it stands still while paused)."""
        return self.ticker.now_ms() if self.phase == Phase.RUNNING else 0.0

    def _note(self, key: str, outcome: str) -> None:
        if self.phase in (Phase.READY, Phase.RUNNING) and self.live is not None:
            self.live.note(key, self._key_ms(), outcome)

    def _held(self) -> str | None:
        """Why a movement key pressed now does not reach the blocks (None: it does). Held keys are
        dropped, never kept for later: a pause or countdown ends with the headings it began with."""
        if self._too_small:
            return "paused"
        if Hold.COUNTDOWN in self.holds:
            return "countdown"
        if self.holds or self.ticker.paused:
            return "paused"
        if not self.manual and not self.autoplay and time.monotonic() < self._settle_until:
            return "settle"
        return None

    def _move_key(self, key: str) -> None:
        live = self.live
        if self.phase not in (Phase.READY, Phase.RUNNING) or live is None:
            return
        held = self._held()
        if held is not None:
            live.note(key, self._key_ms(), held)
            return
        if live.press(key, self._key_ms()) == "not_taught":
            now = time.monotonic()
            if now - self._last_hint > 2.0:
                self._last_hint = now
                self.notify(texts.wrong_block_hint(live.demonstrated[0]), timeout=2, markup=False)
        if self.phase == Phase.READY and live.started:
            self.phase = Phase.RUNNING
            self._message("")
            self.ticker.start()
            self._t0_monotonic = time.monotonic()

    def _on_tick(self, k: int, t_ms: float, late: bool) -> None:
        if self.phase == Phase.ROLLOUT:
            self._rollout_step(k)
            return
        live = self.live
        if self.phase != Phase.RUNNING or live is None:
            return
        if self.autopilot is not None:
            for key in self.autopilot.keys():
                self._move_key(key)
        live.tick(t_ms)
        self.maze.move(live.positions)
        if k % self._hud_every == 0 or live.finished:
            self._stats(live.ticks, t_ms, live.controllers)
        if live.finished:
            self._end_demo("complete")
        elif t_ms >= self.study.time_limit_s * 1000:
            self._end_demo("timed_out")

    def _close_demo(self, status: str) -> None:
        """The core's record of the demonstration on screen: stopped, finished with ``status`` and
        added to the game (in memory; the round flow has it saved)."""
        live = self.live
        assert live is not None
        self._stop_clock()
        self.game.add_demonstration(live.finish(status, extra=self._timing()))
        self.live = None

    def _end_demo(self, status: str) -> None:
        self._close_demo(status)
        self.phase = Phase.SAVING
        self._ended(status)

    def _timing(self) -> dict:
        """Timing facts of a demonstration: its tick, its late ticks, and the CLOCK_MONOTONIC second of
        its first key (to line the record up with other recordings of the same machine)."""
        t0 = self._t0_monotonic
        return {"late_ticks": self.ticker.late, "tick_ms": self.ticker.period_ms,
                "transport": self.app.transport,
                "stalls": [dict(x) for x in self.ticker.stalls],
                **({"t0_monotonic_s": round(t0, 6)} if t0 is not None and not self.manual else {})}

    def action_restart(self) -> None:
        if self.phase == Phase.RUNNING and self.live is not None and self.live.started:
            self._end_demo("abandoned")
            self.notify("Demonstration restarted. The partial one is kept as abandoned.", timeout=2, markup=False)

    # --- autoplay -------------------------------------------------------------------------------
    def _autopilot_start(self) -> None:
        live = self.live
        if live is None or self.phase != Phase.READY:
            return
        n = len(self.game.current_round.demonstrations)
        self.autopilot = Autopilot(self.world, live,
                                   seed=derive(self.study.seed, "demonstrator", self.game.index, 1000 + n))
        for key in self.autopilot.keys():
            self._move_key(key)

    # --- the rollout ------------------------------------------------------------------------------
    def _start_rollout(self, result: RoundResult) -> None:
        self.rollout_ep = result.rollout
        self._rollout_stalls = []
        self.phase = Phase.ROLLOUT
        self.maze.reset()
        self._stats([], 0.0, ("policy", "policy"))
        n = len(self.rollout_ep.ticks)
        self._rollout_shown = 0
        self._rollout_stride = rollout_stride(n, self.study.tick_ms)
        speed = f" at {self._rollout_stride}x speed" if self._rollout_stride > 1 else ""
        self._message(f"Rollout{speed}: the learned policies play on their own. (Enter skips)")
        self.ticker.start()

    def _rollout_step(self, k: int) -> None:
        """Clock tick ``k`` of the rollout animation: show its next ``rollout_stride`` ticks."""
        self._show_rollout_until(k * self._rollout_stride, hud=k % self._hud_every == 0)

    def _show_rollout_until(self, end: int, *, hud: bool) -> None:
        ep = self.rollout_ep
        assert ep is not None
        n = len(ep.ticks)
        end = min(end, n)
        ticks = ep.ticks
        for j in range(self._rollout_shown, end):
            t = ticks[j]
            after = ticks[j + 1].positions if j + 1 < n else ep.final_positions
            shade = min(2, (3 * j) // max(1, n))
            for i in (0, 1):
                if t.positions[i] != after[i]:
                    self.maze.add_trail(i, t.positions[i], shade)
        self._rollout_shown = max(self._rollout_shown, end)
        self.maze.move(ticks[end].positions if end < n else ep.final_positions)
        if end >= n:
            # the whole trajectory's counts (a rollout stopped on a repeated state counts to its horizon)
            self._stats(ticks, n * self.ticker.period_ms, ticks[-1].controllers if ticks else ("policy", "policy"),
                        metrics=ep.metrics)
            self._end_rollout()
        elif hud and end > 0:
            self._stats(ticks[:end], end * self.ticker.period_ms, ticks[end - 1].controllers)

    def action_skip(self) -> None:
        if self.phase == Phase.ROLLOUT and self.rollout_ep is not None:
            self.ticker.stop()
            self._show_rollout_until(len(self.rollout_ep.ticks), hud=True)

    def _end_rollout(self) -> None:
        """The animation is over: its stalls go into the rollout's record (saved when it was learned: the
        round flow saves it again if there are any)."""
        if self.phase != Phase.ROLLOUT:
            return
        self._stop_clock()
        kept = self._keep_rollout_stalls()
        self.phase = Phase.SAVING if kept else Phase.RESULT
        self._ended(kept)

    def _keep_rollout_stalls(self) -> bool:
        """Add the animation's stalls to the rollout's record (in memory). True if there were any."""
        if self.rollout_ep is None or not self._rollout_stalls:
            return False
        set_stalls(self.rollout_ep, self._rollout_stalls)
        self._rollout_stalls = []
        return True

    # --- the clock held: pause, a dialog, a resize, the focus, a stall -----------------------------
    def _clock_on(self) -> bool:
        """A demonstration or a rollout is on the clock (held or not)."""
        return self.phase in (Phase.RUNNING, Phase.ROLLOUT) and self.ticker.running

    def _stop_clock(self) -> None:
        """The clock stops for good (a demonstration or rollout ended): nothing holds it any more, and a
        countdown under way ends."""
        self.ticker.stop()
        self.holds.clear()
        self._countdown_gen += 1

    def _hold(self, why: Hold) -> None:
        """Hold the clock for ``why``; a countdown under way ends (it begins again once nothing holds)."""
        self.ticker.pause()
        self.holds.discard(Hold.COUNTDOWN)
        self.holds.add(why)
        self._countdown = 0
        self._hold_message()

    def _release(self, why: Hold) -> None:
        """``why`` holds no more: once nothing does, the countdown."""
        if why not in self.holds:
            return
        self.holds.discard(why)
        if not self.holds:
            self._countdown_resume()
        elif not self._hold_message() and why in HOLD_TEXT:
            self._message("")

    def _hold_message(self) -> bool:
        """Say why the clock is held, if a hold has words for it (:data:`HOLD_TEXT`); True if one has."""
        why = next((h for h in HOLD_TEXT if h in self.holds), None)
        if why is not None:
            self._message(HOLD_TEXT[why])
        return why is not None

    def _countdown_resume(self) -> None:
        if self.manual:
            self._resume_now()
            return
        self._countdown = COUNTDOWN_STEPS
        self.holds.add(Hold.COUNTDOWN)  # (nothing else holds)
        # a new countdown ends the steps of any earlier one still pending (p p p p, a dialog during one):
        # two chains of steps would count down at twice the speed
        self._countdown_gen += 1
        self._tick_countdown(self._countdown_gen)

    def _tick_countdown(self, gen: int) -> None:
        if Hold.COUNTDOWN not in self.holds or gen != self._countdown_gen:
            return
        if self._countdown <= 0:
            self._resume_now()
            return
        self._message(f"Moving again in {self._countdown}…")
        self._countdown -= 1
        self.set_timer(COUNTDOWN_STEP_S, lambda: self._tick_countdown(gen))

    def _resume_now(self) -> None:
        self.holds.clear()
        self._message("")
        self.ticker.resume()

    def action_pause(self) -> None:
        if Hold.USER in self.holds:
            self._release(Hold.USER)
        elif self._clock_on() and not self.ticker.paused:
            self._hold(Hold.USER)

    def action_help(self) -> None:
        self.app.push_screen(HelpScreen(self.world, self.study.tick_ms, quit_key=self.app.quit_key_text))

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        """A dialog over the screen holds the clock (a countdown under way too: it ended under the dialog,
        the game unseen); it counts down again once the game is back in view."""
        if self._clock_on():
            self._hold(Hold.MODAL)

    def on_screen_resume(self, event: events.ScreenResume) -> None:
        self._release(Hold.MODAL)

    def on_resize(self, event: events.Resize) -> None:
        """A resize holds the clock: for a countdown if the maze fits, else until it does."""
        fits = self._fit()
        if self._clock_on():
            self._hold(Hold.RESIZE)
            if fits:
                self._release(Hold.RESIZE)

    def focus_changed(self, focused: bool) -> None:
        """The window or tab lost the focus: hold the clock; back: the usual countdown."""
        if not focused:
            if self._clock_on():
                self._hold(Hold.BLUR)
        else:
            self._release(Hold.BLUR)

    def _on_stall(self, t_ms: float, length_ms: float) -> None:
        """The clock stalled (the process was stopped, the machine asleep or overloaded): the ticker paused
        itself instead of firing the missed ticks; go on as after ``p``, with a countdown. The stall is in
        the ticker's list (demonstrations) or added to the rollout's record."""
        if self.phase == Phase.ROLLOUT and self.rollout_ep is not None:
            self._rollout_stalls.append({"t_ms": round(self._rollout_shown * self.ticker.period_ms, 3),
                                         "length_ms": length_ms})
        self.notify(texts.stall_text(length_ms), severity="warning", timeout=4, markup=False)
        self._countdown_resume()

    def _fit(self) -> bool:
        w, h = self.size.width, self.size.height - CHROME_LINES
        fits = self.maze.fit(w, h) if w > 0 and h > 0 else False
        need = self.maze.min_size
        self._too_small = not fits
        msg = self.query_one("#too-small", Static)
        msg.display = not fits
        self.query_one("#stage").display = fits
        if not fits:
            msg.update(Text(texts.too_small_text(need.width, need.height + CHROME_LINES,
                                                 self.size.width, self.size.height), justify="center"))
        return fits

    def on_unmount(self) -> None:
        self.ticker.stop()

    # --- leaving ---------------------------------------------------------------------------------
    def record_partial(self) -> bool:
        """Leaving in the middle of a demonstration (quit, a signal, a crash): keep it as abandoned, and a
        rollout animation's stalls, in memory — the caller saves. True if anything changed."""
        if self.live is not None and self.live.started and self.phase == Phase.RUNNING:
            self._close_demo("abandoned")
            self.phase = Phase.OVER
            return True
        if self.phase == Phase.ROLLOUT and self._keep_rollout_stalls():
            self._stop_clock()
            return True
        return False


#: keys of the game screen's own commands (pause, restart, help, skip): logged as ``command``
COMMAND_KEYS = frozenset(key for b in GameScreen.BINDINGS for key in b.key.split(","))
