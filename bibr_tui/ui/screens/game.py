"""The game screen: round cards, demonstrations on a fixed tick, learning, the rollout.

Phases of one round: a card says who the person steers → demonstrations until
the round has ``demos_per_round`` complete ones → learning in a worker thread
(the UI keeps drawing) → the rollout, animated with fading trails → a result
card. The game ends on a successful rollout or after its last round.

The clock ticks at the session's ``tick_ms`` (20 ms in the pixel world). A rollout
is animated on the same clock, ``rollout_stride`` of its ticks per clock tick: in
real time when it lasts at most ``ROLLOUT_MAX_S``, faster otherwise, so that a
rollout that runs to its horizon (1,530–1,590 ticks on the bundled maps, about
31 s of game time) is shown in under 8 s (4 ticks a frame). Enter skips the rest.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from rich.text import Text
from textual import events, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Center, Middle
from textual.screen import Screen
from textual.widget import Widget
from textual.widgets import Footer, LoadingIndicator, Static

from bibr_tui.learning.demonstrator import KEYS, NoBestResponse, ScriptedDemonstrator
from bibr_tui.study.game import Game, LiveDemonstration, RoundResult
from bibr_tui.study.seeds import derive
from bibr_tui.study.run import StudyRun, set_stalls
from bibr_tui.ui.clock import Ticker
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.screens.modals import CardScreen, HelpScreen, glide_text
from bibr_tui.world.episode import Episode, compute_metrics

#: Lines of the screen that are not the maze: title, stats, message, footer.
CHROME_LINES = 4
AGENT_LABEL = ("left block (solid blue, W A S D)", "right block (shaded yellow, arrow keys)")
SHORT = ("Left", "Right")
MOVE_KEYS: dict[str, str] = {"w": "w", "a": "a", "s": "s", "d": "d",
                             "up": "up", "down": "down", "left": "left", "right": "right"}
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


def rollout_stride(n_ticks: int, tick_ms: float) -> int:
    """Rollout ticks shown per clock tick: 1 (real time) if the rollout lasts at most
    ``ROLLOUT_MAX_S``, else just enough that it takes no longer."""
    return max(1, math.ceil(n_ticks * tick_ms / (ROLLOUT_MAX_S * 1000.0)))


class HudLine(Widget):
    """One line of text that changes every tick. Unlike ``Static.update``, which asks for a new
    layout of the whole screen, changing it repaints just this line."""

    DEFAULT_CSS = "HudLine { height: 1; width: 1fr; }"

    def __init__(self, *, id: str | None = None):
        super().__init__(id=id)
        self._text = Text()

    def show(self, text: Text) -> None:
        if text != self._text:
            self._text = text
            self.refresh()

    def render(self) -> Text:
        return self._text


async def in_daemon_thread(fn: Callable[[], object]):
    """``await`` ``fn()`` run in a daemon thread (which the process does not wait for when it ends)."""
    import asyncio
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
    return MOVE_KEYS.get(key)


ROLES = {"human": "you", "policy": "auto", "hold": "waits", "done": "done"}


def stats_text(m, controllers: tuple[str, str], width: int) -> str:
    """The HUD's counters: in words when they fit ``width``, else as steps/turns/bumps."""
    roles = [ROLES.get(c, c) for c in controllers]
    full = " │ ".join(f"{SHORT[i]}, {roles[i]}: {m.steps[i]} steps {m.turns[i]} turns {m.bumps[i]} bumps"
                      for i in (0, 1))
    if len(full) <= width:
        return full
    return " │ ".join(f"{SHORT[i]}, {roles[i]}: {m.steps[i]}/{m.turns[i]}/{m.bumps[i]}" for i in (0, 1)) + \
        "  (steps/turns/bumps)"


def who_text(game: Game) -> str:
    demo = game.current_round.demonstrated_agents
    if len(demo) == 2:
        return ("You steer BOTH blocks at once: the left one (solid blue) with W A S D, the right one "
                "(shaded yellow) with the arrow keys.")
    i = demo[0]
    other = 1 - i
    how = "follows what it has learned" if game.policies[other] is not None else "waits at its start (not taught yet)"
    return f"You steer the {AGENT_LABEL[i]}. The {SHORT[other].lower()} block moves by itself: it {how}."


class GameScreen(Screen[None]):
    BINDINGS = [
        Binding("p", "pause", "Pause"),
        Binding("r", "restart", "Restart demo"),
        Binding("question_mark", "help", "Help", key_display="?"),
        Binding("f1", "help", "Help", show=False),
        Binding("enter", "skip", "Skip rollout", show=False),
    ]

    def __init__(self, study: StudyRun, game: Game, on_done: Callable[[Game], None], *, manual: bool = False,
                 intro: tuple[str, str] | None = None, autoplay: bool = False):
        super().__init__()
        self.autoplay = autoplay
        self.autopilot = None
        #: a card to show before starting (e.g. where a resumed session goes on)
        self.intro = intro
        self.study = study
        self.game = game
        self.on_done = on_done
        self.world = game.world
        self.manual = manual
        self.ticker = Ticker(study.tick_ms, self._on_tick, manual=self.manual,
                             on_error=lambda exc: self.app._handle_exception(exc), on_stall=self._on_stall)
        # the HUD's counters change every tick; a person reads them at a few Hz (and each repaint costs bytes)
        self._hud_every = max(1, round(HUD_PERIOD_MS / study.tick_ms)) if not manual else 1
        self.phase = "card"
        self.live: LiveDemonstration | None = None
        self.rollout_ep: Episode | None = None
        self._t0_monotonic: float | None = None
        self._rollout_round = None
        self._paused_by: str | None = None
        self._settle_until = 0.0
        self._last_hint = 0.0
        self._too_small = False
        self._countdown = 0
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
        if self.intro is not None:
            self.app.push_screen(CardScreen(*self.intro), lambda _: self.start())
        else:
            self.start()

    def start(self) -> None:
        """Begin (or, resumed, continue) the game: learning if the round's demonstrations are all in."""
        if self.phase != "card" or self.live is not None:
            return
        if self.game.demonstrations_needed == 0 and self.game.current_round.rollout is None:
            self._learn()
        elif self.game.current_round.demonstrations:
            self._new_demo()  # resumed in the middle of a round: no round card
        else:
            self._round_card()

    # --- text ---------------------------------------------------------------------------
    def _title(self) -> None:
        g = self.game
        rnd = g.current_round
        if self.phase in ("rollout", "result") and self._rollout_round is not None:
            rnd = self._rollout_round
        n_done = len(rnd.complete)
        n_total = g.settings.demos_per_round
        games = f"Game {g.index}/{self.study.games_total}"
        if g.practice:
            games += " (practice)"
        demo = f"Demo {min(n_done + 1, n_total)}/{n_total}" if self.phase in ("ready", "running", "paused") else \
            ("Rollout" if self.phase in ("rollout", "result") else "Learning" if self.phase == "learning" else "")
        parts = [games, g.label, "BIBR" if g.method == "bibr" else "joint",
                 f"Round {rnd.index}/{g.settings.max_rounds}"]
        if demo:
            parts.append(demo)
        self._title_text = " · ".join(parts)
        self._clock(None)

    def _clock(self, t_ms: float | None) -> None:
        clock = f" · {t_ms / 1000:4.1f} s" if t_ms is not None else ""
        self.query_one("#hud-title", HudLine).show(Text(self._title_text + clock, style="bold"))

    def _stats(self, ticks, t_ms: float | None, controllers: tuple[str, str], metrics=None) -> None:
        m = metrics if metrics is not None else compute_metrics(self.world, ticks)
        hud = self.query_one("#hud-stats", HudLine)
        hud.show(Text(stats_text(m, controllers, hud.content_size.width or 78)))
        if t_ms is not None and self.phase in ("running", "rollout"):
            self._clock(t_ms)

    def _message(self, text: str) -> None:
        self.query_one("#message", Static).update(Text(text))

    # --- round flow -----------------------------------------------------------------------
    def _round_card(self) -> None:
        self.phase = "card"
        g = self.game
        rnd = g.current_round
        self._title()
        self.maze.reset()
        self._stats([], None, g.controllers())
        title = f"{g.label}: round {rnd.index} of {g.settings.max_rounds}"
        body = Text(who_text(g) + "\n\n" +
                    f"Give {g.settings.demos_per_round} demonstrations: bring your block"
                    f"{'s' if len(rnd.demonstrated_agents) == 2 else ''} to "
                    f"{'their goals' if len(rnd.demonstrated_agents) == 2 else 'its goal'}. "
                    "A demonstration starts with your first movement key. "
                    + glide_text(self.world, self.study.tick_ms))
        self.app.push_screen(CardScreen(title, body), lambda _: self._new_demo())


    def _new_demo(self, note: str = "") -> None:
        self.live = self.game.new_demonstration()
        self._t0_monotonic: float | None = None
        self.phase = "ready"
        self.maze.reset()
        self._title()
        self._stats([], 0.0, self.live.controllers)
        demo = self.live.demonstrated
        keys = "W A S D and the arrow keys" if len(demo) == 2 else ("W A S D" if demo[0] == 0 else "the arrow keys")
        self._message(f"{note}Press {keys} to start.")
        if self.autoplay:
            self.autopilot = None
            self.set_timer(AUTOPLAY_START_S, self._autopilot_start)

    def on_key(self, event: events.Key) -> None:
        key = movement_key(event.key)
        if key is None:
            return
        event.stop()
        event.prevent_default()
        if self.autoplay:
            return  # autoplay: the scripted demonstrator has the keys
        self._move_key(key)

    def _move_key(self, key: str) -> None:
        if self.phase not in ("ready", "running") or self.live is None or self._too_small:
            return
        if not self.manual and not self.autoplay and time.monotonic() < self._settle_until:
            return
        t_ms = self.ticker.now_ms() if self.phase == "running" else 0.0
        accepted = self.live.press(key, t_ms)
        if not accepted:
            now = time.monotonic()
            if now - self._last_hint > 2.0:
                self._last_hint = now
                other = 1 - self.live.demonstrated[0]
                mine = "W A S D" if self.live.demonstrated[0] == 0 else "the arrow keys"
                self.notify(f"The {SHORT[other].lower()} block moves by itself this round. Steer with {mine}.",
                            timeout=2, markup=False)
            return
        if self.phase == "ready":
            self.phase = "running"
            self._title()
            self._message("")
            self.ticker.start()
            self._t0_monotonic = time.monotonic()

    def _on_tick(self, k: int, t_ms: float, late: bool) -> None:
        if self.phase == "rollout":
            self._rollout_step(k)
            return
        live = self.live
        if self.phase != "running" or live is None:
            return
        if self.autopilot is not None:
            self._autopilot_keys()
        live.tick(t_ms)
        self.maze.move(live.positions)
        if k % self._hud_every == 0 or live.finished:
            self._stats(live.ticks, t_ms, live.controllers)
        if live.finished:
            self._end_demo("complete")
        elif t_ms >= self.study.time_limit_s * 1000:
            self._end_demo("timed_out")

    def _end_demo(self, status: str) -> None:
        live = self.live
        assert live is not None
        self.ticker.stop()
        ep = live.finish(status, extra=self._timing())
        self.game.add_demonstration(ep)
        self.live = None
        self.phase = "saving"
        self.app.save_study(lambda: self._after_demo_saved(status))

    def _after_demo_saved(self, status: str) -> None:
        """The demonstration is safe on disk: go on (a failed save waits here until it is)."""
        self._settle_until = time.monotonic() + SETTLE_S
        if status == "timed_out":
            self.notify(f"Time is up ({self.study.time_limit_s:g} s). This demonstration will be repeated.",
                        severity="warning", markup=False)
        if self.game.over:  # abandoned
            self._finish_game()
        elif self.game.demonstrations_needed == 0:
            self._learn()
        else:
            done = len(self.game.current_round.complete)
            self._new_demo(f"Demonstration {done} done. " if status == "complete" else "")

    def _timing(self) -> dict:
        """Timing facts of a demonstration: its tick, its late ticks, and the CLOCK_MONOTONIC second of
        its first key (to line the record up with other recordings of the same machine)."""
        t0 = self._t0_monotonic
        return {"late_ticks": self.ticker.late, "tick_ms": self.ticker.period_ms,
                "stalls": [dict(x) for x in self.ticker.stalls],
                **({"t0_monotonic_s": round(t0, 6)} if t0 is not None and not self.manual else {})}

    # --- stalls -------------------------------------------------------------------------------
    def _on_stall(self, t_ms: float, length_ms: float) -> None:
        """The clock stalled (the process was stopped, the machine asleep or overloaded): the ticker paused
        itself instead of firing the missed ticks; go on as after ``p``, with a countdown. The stall is in
        the ticker's list (demonstrations) or added to the rollout's record."""
        if self.phase == "rollout" and self.rollout_ep is not None:
            shown = self._rollout_shown
            self._rollout_stalls.append({"t_ms": round(shown * self.ticker.period_ms, 3),
                                         "length_ms": length_ms})
        self._paused_by = "stall"
        self.notify(f"The clock stood still for {length_ms / 1000:.1f} s (the computer was asleep, stopped or "
                    "busy). The blocks waited; they move again after a countdown.", severity="warning",
                    timeout=4, markup=False)
        self._countdown_resume()

    # --- autoplay -------------------------------------------------------------------------------
    def _autopilot_start(self) -> None:
        live = self.live
        if live is None or self.phase != "ready":
            return
        n = len(self.game.current_round.demonstrations)
        self.autopilot = ScriptedDemonstrator(self.world, live.demonstrated, live.policies,
                                              seed=derive(self.study.seed, "demonstrator", self.game.index, 1000 + n))
        self._autopilot_keys()

    def _autopilot_keys(self) -> None:
        live = self.live
        assert live is not None and self.autopilot is not None
        try:
            heads = self.autopilot.headings(live.positions, (live.headings[0], live.headings[1]))
        except NoBestResponse:
            return  # keep going the same way: the time limit ends it
        for i in live.demonstrated:
            if heads[i] is not None and heads[i] != live.headings[i]:
                self._move_key(KEYS[i][heads[i]])

    # --- learning -----------------------------------------------------------------------------
    def _learn(self) -> None:
        self.phase = "learning"
        self._title()
        self._message("Learning from your demonstrations…")
        self.query_one("#learning").display = True
        self._compute()

    @work(exclusive=True, group="learn")
    async def _compute(self) -> None:
        """Learning in a daemon thread, awaited by a Textual worker (tests wait for the worker): a signal
        or Ctrl+Q during learning ends the app at once, without waiting for the forests (a thread
        worker's pool is joined when the process exits)."""
        result = await in_daemon_thread(self.game.compute_round)
        self._learned(result)

    def _learned(self, result: RoundResult) -> None:
        self.query_one("#learning").display = False
        self._rollout_round = self.game.current_round
        self.game.apply_round(result)
        self.phase = "saving"
        self.app.save_study(lambda: self._start_rollout(result))

    def _start_rollout(self, result: RoundResult) -> None:
        self.rollout_ep = result.rollout
        self._rollout_stalls = []
        self.phase = "rollout"
        self._title()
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
        if self.phase == "rollout" and self.rollout_ep is not None:
            self.ticker.stop()
            self._show_rollout_until(len(self.rollout_ep.ticks), hud=True)

    def _end_rollout(self) -> None:
        if self.phase != "rollout":
            return
        self.ticker.stop()
        ep = self.rollout_ep
        assert ep is not None
        if self._rollout_stalls:
            # the rollout was saved when it was learned; its animation's stalls are added now
            set_stalls(ep, self._rollout_stalls)
            self.phase = "saving"
            self.app.save_study(self._show_result)
        else:
            self._show_result()

    def _show_result(self) -> None:
        self.phase = "result"
        ep = self.rollout_ep
        assert ep is not None
        flags = ep.success_flags(self.world)
        n_ok = sum(flags)
        head = {2: "Both blocks reached their goals.", 1: "One block reached its goal.",
                0: "Neither block reached its goal."}[n_ok]
        m = ep.metrics
        lines = [head]
        untaught = [SHORT[i].lower() for i in (0, 1) if ep.ticks and ep.ticks[0].controllers[i] == "hold"]
        if untaught:
            lines.append(f"(The {untaught[0]} block has not been taught yet: it waited at its start.)")
        if ep.end_reason == "loop" and ep.loop_start is not None:
            cycle = len(ep.ticks) - ep.loop_start
            what = "the blocks no longer move" if cycle == 1 else \
                f"the blocks repeat the same {cycle} ticks over and over"
            lines.append(f"From tick {ep.loop_start} on {what}, so the animation stops there; the counts below "
                         f"run on to the rollout's limit of {ep.horizon} ticks.")
        lines.append("")
        for i in (0, 1):
            lines.append(f"{SHORT[i]:5s}  {'goal' if flags[i] else 'no goal':7s}  steps {m.steps[i]:4d}"
                         f"  turns {m.turns[i]:3d}  bumps {m.bumps[i]:4d}")
        g = self.game
        lines.append("")
        if g.over:
            lines.append("This game is over." if g.status != "succeeded" else
                         "The learned policy works: this game is over.")
        else:
            nxt = g.current_round
            lines.append(f"Next: round {nxt.index}. " + who_text(g))
        rnd_index = self._rollout_round.index if self._rollout_round is not None else g.current_round.index
        self.app.push_screen(CardScreen(f"{g.label}: rollout of round {rnd_index}", Text("\n".join(lines))),
                             lambda _: self._after_result())

    def _after_result(self) -> None:
        if self.game.over:
            self._finish_game()
        else:
            self._round_card()

    def _finish_game(self) -> None:
        self.phase = "over"
        self.ticker.stop()
        self.on_done(self.game)

    # --- pause, restart, help, resize -------------------------------------------------------------
    def action_pause(self) -> None:
        if self.phase in ("running", "rollout") and not self.ticker.paused:
            self._pause("user")
        elif self._paused_by == "user":
            self._countdown_resume()

    def _pause(self, why: str) -> None:
        self.ticker.pause()
        self._paused_by = why
        self._countdown = 0
        if why == "user":
            self._message("Paused. Press p to resume.")

    def _countdown_resume(self) -> None:
        if self.manual:
            self._resume_now()
            return
        self._countdown = COUNTDOWN_STEPS
        self._paused_by = "countdown"
        self._tick_countdown()

    def _tick_countdown(self) -> None:
        if self._paused_by != "countdown":
            return
        if self._countdown <= 0:
            self._resume_now()
            return
        self._message(f"Moving again in {self._countdown}…")
        self._countdown -= 1
        self.set_timer(COUNTDOWN_STEP_S, self._tick_countdown)

    def _resume_now(self) -> None:
        self._paused_by = None
        self._message("")
        self.ticker.resume()

    def action_restart(self) -> None:
        if self.phase == "running" and self.live is not None and self.live.started:
            self._end_demo_abandoned()

    def _end_demo_abandoned(self) -> None:
        self._paused_by = None
        self._end_demo("abandoned")
        self.notify("Demonstration restarted. The partial one is kept as abandoned.", timeout=2, markup=False)

    def action_help(self) -> None:
        self.app.push_screen(HelpScreen(self.world, self.study.tick_ms))

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        if self.phase in ("running", "rollout") and self.ticker.running and not self.ticker.paused:
            self._pause("modal")

    def on_screen_resume(self, event: events.ScreenResume) -> None:
        if self._paused_by == "modal":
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
            msg.update(Text(f"The terminal is too small for this map: it needs at least "
                            f"{need.width} x {need.height + CHROME_LINES} (columns x rows); it is "
                            f"{self.size.width} x {self.size.height}. Enlarge the window (80 x 24 or more shows "
                            "the blocks best); the clock is paused.",
                            justify="center"))
        return fits

    def on_resize(self, event: events.Resize) -> None:
        fits = self._fit()
        if self.phase in ("running", "rollout") and self.ticker.running:
            if not self.ticker.paused:
                self._pause("resize")
            if fits and self._paused_by in ("resize", "countdown"):
                self._countdown_resume()

    # --- leaving ---------------------------------------------------------------------------------
    def record_partial(self, *, save: bool = True) -> bool:
        """Quitting in the middle of a demonstration: keep it as abandoned (in memory; saved unless
        ``save=False``, when the caller saves). Also a rollout animation's stalls. True if anything changed."""
        changed = False
        if self.live is not None and self.live.started and self.phase in ("running",):
            self.ticker.stop()
            ep = self.live.finish("abandoned", extra=self._timing())
            self.game.add_demonstration(ep)
            self.live = None
            self.phase = "over"
            changed = True
        elif self.phase == "rollout" and self.rollout_ep is not None and self._rollout_stalls:
            self.ticker.stop()
            set_stalls(self.rollout_ep, self._rollout_stalls)
            self._rollout_stalls = []
            changed = True
        if changed and save:
            self.study.save()
        return changed
