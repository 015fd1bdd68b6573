"""The game screen: round cards, demonstrations on a fixed tick, learning, the rollout.

One game is one coroutine, :meth:`GameScreen.play` (a Textual worker), in the steps of
:func:`bibr_tui.study.headless.play_game`: a card says who the person steers → demonstrations until
the round has ``demos_per_round`` complete ones, each saved as it ends → learning in a daemon thread
(the UI keeps drawing), saved → the rollout, animated with fading trails → a result card. The game
ends on a successful rollout or after its last round. The screen keeps what is on it: the
demonstration or the rollout, and the keys that route to them.

The clock ticks at the session's ``tick_ms`` (20 ms in the pixel world); why it is held and the
countdown that lets it go on are :class:`~bibr_tui.ui.holds.Holds`'. A rollout is animated on the
same clock, a few of its ticks a frame if it is long (:class:`~bibr_tui.ui.animation.RolloutAnimation`);
Enter skips the rest.
"""

from __future__ import annotations

import asyncio
import gc
import threading
import time
from collections.abc import Callable
from enum import StrEnum

from rich.text import Text
from textual import events, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.reactive import reactive
from textual.screen import Screen
from textual.widgets import LoadingIndicator, Static
from textual.worker import WorkerCancelled, WorkerFailed

from bibr_tui.i18n import N_, _
from bibr_tui.study.game import Game, LiveDemonstration, RoundResult
from bibr_tui.study.run import StudyRun, set_stalls
from bibr_tui.study.seeds import derive
from bibr_tui.ui import texts
from bibr_tui.ui.animation import Frame, RolloutAnimation
from bibr_tui.ui.autopilot import Autopilot
from bibr_tui.ui.clock import Ticker
from bibr_tui.ui.holds import Hold, Holds, stall_steps
from bibr_tui.ui.keyinput import key_details, movement_of_event
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.paint import Painter, send_changes_only
from bibr_tui.ui.screens.modals import CardScreen, HelpScreen, glide_text
from bibr_tui.ui.widgets import CachedCenter, CachedFooter, CachedLines, CachedMiddle, CachedStatic, HudLine
from bibr_tui.world.blocks import KEYMAP
from bibr_tui.world.episode import Episode, MetricsCounter, metrics_counter

#: Lines of the screen that are not the maze: title, stats, message, footer.
CHROME_LINES = 4
#: Movement keys are ignored this long after a demonstration ends (a held key must not start the next).
SETTLE_S = 0.6
#: The HUD's counters are repainted at most this often while the blocks move.
HUD_PERIOD_MS = 200
#: Autoplay waits this long on a fresh demonstration before its first key.
AUTOPLAY_START_S = 0.4
#: The countdown before the clock goes on again (after p, a dialog, a resize, the focus back, a stall).
COUNTDOWN_STEPS = 3
COUNTDOWN_STEP_S = 0.5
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


class GameScreen(CachedLines, Screen[Game]):
    """One game: shows it and turns keys into the core's calls; :meth:`play` runs its rounds. Dismisses
    with the game once it is over. Saving is the app's (``await app.saved()``), awaited where the core
    has recorded something: a demonstration added, a round learned, a rollout's stalls noted."""

    BINDINGS = [
        Binding("p", "pause", N_("Pause")),
        # (while the participant's pause holds the clock, the footer says what p does then)
        Binding("p", "resume", N_("Resume")),
        Binding("r", "restart", N_("Restart demo")),
        Binding("question_mark", "help", N_("Help"), key_display="?"),
        Binding("f1", "help", N_("Help"), show=False),
        Binding("enter", "skip", N_("Skip rollout"), show=False),
    ]

    phase: reactive[Phase] = reactive(Phase.CARD, init=False)

    def __init__(self, study: StudyRun, game: Game, *, manual: bool = False,
                 intro: tuple[str, str] | None = None, autoplay: bool = False):
        super().__init__()
        send_changes_only(self)  # a partial update sends the changed characters, not their widget's line up to them
        #: a tick's changes (the maze, the HUD) drawn at the tick's end, without Textual's message round
        self.painter = Painter(self)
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
        #: why the clock is held, and the countdown that lets it go on (the manual clock's is immediate)
        #: whether the footer shows p as Resume (the participant's pause holds the clock)
        self._shown_paused = False
        self.holds = Holds(self.ticker, say=self._hold_said, later=lambda s, step: self.set_timer(s, step),
                           steps=COUNTDOWN_STEPS, step_s=COUNTDOWN_STEP_S, countdown=not manual)
        #: the rollout animated on screen (or last shown)
        self.rollout: RolloutAnimation | None = None
        #: what the round flow waits for: the end of the demonstration or the rollout on screen
        self._waiting: asyncio.Future | None = None
        self._t0_monotonic: float | None = None
        self._rollout_round = None
        self._settle_until = 0.0
        self._last_hint = 0.0
        self._message_text = ""
        #: set when the screen goes (read by the autopilot's planning thread)
        self._unmounted = threading.Event()
        self._too_small = False
        #: the HUD's running count of the ticks on screen (:meth:`_stats`)
        self._counter: MetricsCounter | None = None
        #: which of restart and skip the footer offers (:meth:`check_action`), as last drawn
        self._offered = (False, False)

    # --- layout -------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield HudLine(id="hud-title")
        yield HudLine(id="hud-stats")
        with CachedMiddle(id="stage"):
            with CachedCenter():
                yield MazeView(self.world, id="maze")
        yield Static(id="too-small", markup=False)
        yield LoadingIndicator(id="learning")
        yield CachedStatic(id="message", markup=False)
        yield CachedFooter()

    @property
    def maze(self) -> MazeView:
        return self.query_one(MazeView)

    def on_mount(self) -> None:
        for widget in (self.maze, *self.query(HudLine)):
            widget.painter = self.painter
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
            # (said on the message line with the next start prompt: a notice box covered the map)
            note = _("Demonstration {n} done. ").format(n=len(self.game.current_round.complete)) \
                if status == "complete" else \
                texts.time_up_note(self.study.time_limit_s) if status == "timed_out" else ""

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
        await self.app.push_screen_wait(CardScreen(_("{label}: rollout of round {index}").format(
                                                       label=g.label, index=rnd_index),
                                                   Text("\n".join(texts.result_lines(ep, self.world, g))),
                                                   peek=True))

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
        offered = (phase in (Phase.READY, Phase.RUNNING), phase == Phase.ROLLOUT)
        if offered != self._offered:  # (not on a demonstration's first key: nothing to redraw then)
            self._offered = offered
            self.refresh_bindings()  # the footer shows what the keys do now (no "Restart demo" in a rollout)
        self._pause_key_shown()  # (a demonstration that ends while paused ends the pause: Holds.end)
        learning = phase == Phase.LEARNING
        self.query_one("#learning").display = learning
        if learning:
            self._message(_("Learning from your demonstrations…"))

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
        """The HUD's counters of ``ticks`` (a demonstration's or a rollout's so far, growing: counted on from
        the last call, not from the first tick; an empty list starts a new count)."""
        m = metrics if metrics is not None else self._count(ticks)
        hud = self.query_one("#hud-stats", HudLine)
        hud.show(Text(texts.stats_text(m, controllers, hud.content_size.width or 78)))
        if t_ms is not None and self.phase in (Phase.RUNNING, Phase.ROLLOUT):
            self._clock(t_ms)

    def _count(self, ticks):
        counter = self._counter
        if counter is None or not ticks or counter.n_ticks > len(ticks):
            counter = self._counter = metrics_counter(self.world, bump_count=self.game.settings.bump_count)
        return counter.extend(ticks[counter.n_ticks:])

    def _message(self, text: str) -> None:
        # one line of a fixed height: no new layout of the screen (the first key of a demonstration clears it)
        self._message_text = text
        self.query_one("#message", Static).update(Text(text), layout=False)

    def _hint(self, text: str, seconds: float = 2.0) -> None:
        """``text`` on the message line for ``seconds``, then what was there before (unless it changed
        meanwhile): a hint never covers the map, as a notice box did."""
        before = self._message_text
        self._message(text)

        def restore() -> None:
            if self._message_text == text:
                self._message(before)

        self.set_timer(seconds, restore)

    # --- a demonstration --------------------------------------------------------------------
    def _new_demo(self, note: str = "") -> None:
        self.live = self.game.new_demonstration()
        self._t0_monotonic = None
        self.phase = Phase.READY  # (its watcher writes the title with the demonstration's number)
        self.maze.reset()
        self._stats([], 0.0, self.live.controllers)
        self._message(texts.start_prompt(self.live.demonstrated, note, self.live.binding))
        self.autopilot = None
        if self.autoplay:
            self._plan_autopilot()
            self.set_timer(AUTOPLAY_START_S, self._autopilot_start)  # (it collects once the plan is made)
        else:
            self._collect_before_clock()

    def _collect_before_clock(self) -> None:
        """A full collection while the blocks stand (the clock starts at the first key), so that what
        learning, the rollout and planning left (the forests and their caches, the last demonstration's
        ticks, the plan) does not bring a gen-2 collection on while they move: one took 86.6 ms inside a
        round-2 demonstration of the 4-block game, others 90-330 ms after planning (docs/benchmarks.md).
        Not on the manual clock (tests, replays): no tick of it can be late, and a collection walks the
        test process's whole heap (about 0.2 s each)."""
        if not self.manual:
            gc.collect()

    def on_key(self, event: events.Key) -> None:
        """Every key that reaches the screen while a demonstration is on it goes into its key log (with
        what became of it), except Ctrl combinations: the app's shortcuts (Ctrl+Q quits, recorded as
        the session's stop) and the terminal's or browser's own, not play. Other keys go on to the
        bindings (``p``, ``r``, …) after they are logged."""
        key = movement_of_event(event)  # (the session's key map: bibr_tui/ui/keyinput.py)
        details = key_details(event, key)  # the character typed, the physical key (where they say more)
        if key is None:
            if "ctrl+" not in event.key:
                self._note(event.key, "command" if event.key in COMMAND_KEYS else "unknown", **details)
            return
        event.stop()
        event.prevent_default()
        if self.autoplay:
            self._note(key, "autoplay", **details)  # autoplay: the scripted demonstrator has the keys
            return
        self._move_key(key, **details)

    def _key_ms(self) -> float:
        """A key's time on the demonstration's axis: active time (it stands still while paused)."""
        return self.ticker.now_ms() if self.phase == Phase.RUNNING else 0.0

    def _note(self, key: str, outcome: str, **details) -> None:
        if self.phase in (Phase.READY, Phase.RUNNING) and self.live is not None:
            self.live.note(key, self._key_ms(), outcome, **details)

    def _held(self) -> str | None:
        """Why a movement key pressed now does not reach the blocks (None: it does). Held keys are
        dropped, never kept for later: a pause or countdown ends with the headings it began with."""
        if self._too_small:
            return "paused"
        held = self.holds.key_outcome()
        if held is not None:
            return held
        if not self.manual and not self.autoplay and time.monotonic() < self._settle_until:
            return "settle"
        return None

    def _move_key(self, key: str, **details) -> None:
        live = self.live
        if self.phase not in (Phase.READY, Phase.RUNNING) or live is None:
            return
        held = self._held()
        if held is not None:
            live.note(key, self._key_ms(), held, **details)
            return
        if live.press(key, self._key_ms(), **details) == "not_taught":
            now = time.monotonic()
            if now - self._last_hint > 2.0:
                self._last_hint = now
                self._hint(texts.wrong_block_hint(live.demonstrated, live.binding, self.game.n_blocks))
        if self.phase == Phase.READY and live.started:
            self.phase = Phase.RUNNING
            self._message("")
            self.ticker.start()
            self._t0_monotonic = time.monotonic()

    def _on_tick(self, k: int, t_ms: float, late: bool) -> None:
        with self.painter.tick():
            self._tick(k, t_ms)

    def _tick(self, k: int, t_ms: float) -> None:
        if self.phase == Phase.ROLLOUT:
            assert self.rollout is not None
            self._show_frame(self.rollout.frame(k), hud=k % self._hud_every == 0)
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

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """``r`` (restart) is a demonstration's and Enter (skip) a rollout's: elsewhere the footer leaves
        them out (the keys still reach the key log). ``p`` is shown as Pause, or as Resume while the
        participant's pause holds the clock."""
        if action in ("pause", "resume"):
            return (Hold.USER in self.holds) == (action == "resume")
        if action == "restart":
            return self.phase in (Phase.READY, Phase.RUNNING)
        if action == "skip":
            return self.phase == Phase.ROLLOUT
        return True

    def action_restart(self) -> None:
        if self.phase == Phase.RUNNING and self.live is not None and self.live.started:
            self._end_demo("abandoned")
            self.notify(_("Demonstration restarted. The partial one is kept as abandoned."), timeout=2, markup=False)

    # --- autoplay -------------------------------------------------------------------------------
    def _plan_autopilot(self) -> None:
        """The new demonstration's keys planned ahead in a daemon thread while it waits for its first key
        (:meth:`Autopilot.plan`): no planning on the tick."""
        n = len(self.game.current_round.demonstrations)
        pilot = self._next_autopilot = Autopilot(
            self.world, self.live, seed=derive(self.study.seed, "demonstrator", self.game.index, 1000 + n))
        ticks = int(self.study.time_limit_s * 1000 / self.study.tick_ms) + 2
        gone = self._unmounted
        threading.Thread(target=pilot.plan, args=(ticks, lambda: gone.is_set() or self.live is not pilot.live),
                         name="bibr-autopilot", daemon=True).start()

    def _autopilot_start(self) -> None:
        live = self.live
        pilot = self._next_autopilot
        if live is None or self.phase != Phase.READY or pilot.live is not live:
            return
        if not pilot.planned or self.app.screen is not self:
            # still planning, or a dialog (quit, help) is over the game: start once the keys are ready and
            # the game is on top
            self.set_timer(0.05, self._autopilot_start)
            return
        self._collect_before_clock()
        self.autopilot = pilot
        for key in self.autopilot.keys():
            self._move_key(key)

    # --- the rollout ------------------------------------------------------------------------------
    @property
    def rollout_ep(self) -> Episode | None:
        """The rollout on screen (or last shown): its result card's."""
        return self.rollout.episode if self.rollout is not None else None

    def _start_rollout(self, result: RoundResult) -> None:
        self.rollout = anim = RolloutAnimation(result.rollout, self.study.tick_ms)
        self.phase = Phase.ROLLOUT
        self.maze.reset()
        self._stats([], 0.0, ("policy",) * self.game.n_blocks)
        speed = _(" at {stride}x speed").format(stride=anim.stride) if anim.stride > 1 else ""
        self._message(_("Rollout{speed}: the learned policies play on their own. (Enter skips)").format(speed=speed))
        self.ticker.start()

    def _show_frame(self, frame: Frame, *, hud: bool) -> None:
        """Draw a frame of the rollout: its trails, the blocks, the counts (at the end, and with ``hud``)."""
        for agent, position, shade in frame.trails:
            self.maze.add_trail(agent, position, shade)
        self.maze.move(frame.positions)
        if frame.done or (hud and frame.shown > 0):
            assert self.rollout is not None
            counts = self.rollout.counts(frame.shown)
            self._stats(counts.ticks, counts.t_ms, counts.controllers, metrics=counts.metrics)
        if frame.done:
            self._end_rollout()

    def action_skip(self) -> None:
        if self.phase == Phase.ROLLOUT and self.rollout is not None:
            self.ticker.stop()
            self._show_frame(self.rollout.rest(), hud=True)

    def _end_rollout(self) -> None:
        """The animation is over: its stalls go into the rollout's record (saved when it was learned: the
        round flow saves it again if there are any)."""
        if self.phase != Phase.ROLLOUT:
            return
        self._stop_clock()
        self._message("")  # ("(Enter skips)" is over: the result card says "Press Enter to continue")
        kept = self._keep_rollout_stalls()
        self.phase = Phase.SAVING if kept else Phase.RESULT
        self._ended(kept)

    def _keep_rollout_stalls(self) -> bool:
        """Add the animation's stalls to the rollout's record (in memory). True if there were any."""
        stalls = self.rollout.take_stalls() if self.rollout is not None else []
        if stalls:
            set_stalls(self.rollout.episode, stalls)
        return bool(stalls)

    # --- the clock held: pause, a dialog, a resize, the focus, a stall -----------------------------
    def _clock_on(self) -> bool:
        """A demonstration or a rollout is on the clock (held or not)."""
        return self.phase in (Phase.RUNNING, Phase.ROLLOUT) and self.ticker.running

    def _stop_clock(self) -> None:
        """The clock stops for good (a demonstration or rollout ended): nothing holds it any more."""
        self.ticker.stop()
        self.holds.end()

    def action_pause(self) -> None:
        if Hold.USER in self.holds:
            self.holds.release(Hold.USER)
        elif self._clock_on() and not self.ticker.paused:
            self.holds.hold(Hold.USER)

    action_resume = action_pause

    def _hold_said(self, text: str) -> None:
        """What the holds say goes to the message line; when the participant's pause began or ended, the
        footer's p says what it does now (Pause, Resume)."""
        self._message(text)
        self._pause_key_shown()

    def _pause_key_shown(self) -> None:
        paused = Hold.USER in self.holds
        if paused != self._shown_paused:
            self._shown_paused = paused
            self.refresh_bindings()

    def action_help(self) -> None:
        self.app.push_screen(HelpScreen(self.world, self.study.tick_ms, quit_key=self.app.quit_key_text,
                                        taught=self.game.current_round.demonstrated_agents))

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        """A dialog over the screen holds the clock (a countdown under way too: it ended under the dialog,
        the game unseen); it counts down again once the game is back in view."""
        if self._clock_on():
            self.holds.hold(Hold.MODAL)

    def on_screen_resume(self, event: events.ScreenResume) -> None:
        self.holds.release(Hold.MODAL)

    def on_resize(self, event: events.Resize) -> None:
        """A resize holds the clock: for a countdown if the maze fits, else until it does."""
        fits = self._fit()
        if self._clock_on():
            self.holds.hold(Hold.RESIZE)
            if fits:
                self.holds.release(Hold.RESIZE)

    def focus_changed(self, focused: bool) -> None:
        """The window or tab lost the focus: hold the clock; back: the usual countdown."""
        if not focused:
            if self._clock_on():
                self.holds.hold(Hold.BLUR)
        else:
            self.holds.release(Hold.BLUR)

    def _on_stall(self, t_ms: float, length_ms: float) -> None:
        """The clock stalled (the process was stopped, the machine asleep or overloaded): the ticker paused
        itself instead of firing the missed ticks; go on as after ``p``, with a countdown as long as the stall
        (rounded up to a step, at most the full one), said on the message line. The stall is in
        the ticker's list (demonstrations) or added to the rollout's record."""
        if self.phase == Phase.ROLLOUT and self.rollout is not None:
            self.rollout.stall(length_ms)
        # one line in the message area, never a notice over the map (a stack of them hid both blocks)
        self.holds.count_down(stall_steps(length_ms, COUNTDOWN_STEPS, COUNTDOWN_STEP_S), texts.stall_text(length_ms))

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
        self._unmounted.set()  # (an autopilot still planning gives up: :meth:`_plan_autopilot`)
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
