"""The demonstration clock: a fixed tick on an absolute schedule.

Textual's ``set_interval`` keeps an absolute schedule but silently skips ticks
that are late; a demonstration must not lose a tick (each one moves the agents).
:class:`Ticker` schedules tick ``k`` at ``start + paused + k × period`` with
``loop.call_at``: it never drifts, a late tick fires as soon as it can (and is
counted as late), and no tick is dropped.

Time is *active time*: milliseconds since :meth:`start`, less the time spent
paused, so a demonstration's ``t_ms`` stays on the tick grid across pauses.

A *stall* is a tick that fires more than ``STALL_PERIODS`` periods after its
schedule: the process was stopped (a laptop's sleep, a stopped job, SIGSTOP) or
the machine was too busy to run it. Firing the missed ticks back to back would
make the blocks jump further than anyone could see or react to, so with an
``on_stall`` callback the ticker does not fire them: it pauses as of the late
tick's schedule (the stall is paused time, so ``t_ms`` stays on the grid) and
calls ``on_stall(t_ms, length_ms)``; the caller resumes it (after a countdown).
Ticks only a little late (up to ``STALL_PERIODS`` periods) fire as before.

In manual mode nothing is scheduled: tests call :meth:`advance`, and tick ``k``
happens at exactly ``k × period``. Textual's Pilot has no fake clock.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

#: A tick is *late* when it fires more than this fraction of a period after its schedule.
LATE_FRACTION = 0.25

#: A tick more than this many periods behind its schedule is a stall, not a late tick: 5 periods are
#: 100 ms at the pixel model's 20 ms tick (5 steps of 2 px, a sixth of a cell) and 500 ms at the cells
#: model's 100 ms (5 cells); shorter than the pixel model's turning window (7 ticks), which a catch-up
#: burst would carry a block past. docs/reliability.md has the figures (false stalls under load).
STALL_PERIODS = 5

TickCallback = Callable[[int, float, bool], None]
StallCallback = Callable[[float, float], None]


class Ticker:
    def __init__(self, period_ms: float, callback: TickCallback, *, manual: bool = False,
                 on_error: Callable[[Exception], None] | None = None, on_stall: StallCallback | None = None):
        if period_ms <= 0:
            raise ValueError("the tick period must be positive")
        self.period_ms = float(period_ms)
        self.callback = callback
        self.manual = manual
        #: ticks run as bare event-loop callbacks, where an exception would only be logged:
        #: hand it to the app instead (crash report, data saved)
        self.on_error = on_error
        #: None: a stall's missed ticks fire late, back to back (no stall detection)
        self.on_stall = on_stall
        self.k = 0
        self.late = 0
        #: stalls since start: [{t_ms, length_ms}]
        self.stalls: list[dict[str, float]] = []
        self.running = False
        self.paused = False
        self._t0 = 0.0
        self._paused_total = 0.0
        self._paused_at = 0.0
        self._handle: asyncio.TimerHandle | None = None
        self._manual_ms = 0.0

    def _now(self) -> float:
        return asyncio.get_running_loop().time()

    def now_ms(self) -> float:
        """Active milliseconds since start."""
        if self.manual:
            return self._manual_ms
        if not self.running:
            return 0.0
        end = self._paused_at if self.paused else self._now()
        return (end - self._t0 - self._paused_total) * 1000.0

    def start(self) -> None:
        self.k = 0
        self.late = 0
        self.stalls = []
        self.running = True
        self.paused = False
        self._paused_total = 0.0
        self._manual_ms = 0.0
        if not self.manual:
            self._t0 = self._now()
            self._schedule()

    def _schedule(self) -> None:
        when = self._t0 + self._paused_total + (self.k + 1) * self.period_ms / 1000.0
        self._handle = asyncio.get_running_loop().call_at(when, self._fire)

    def _fire(self) -> None:
        self._handle = None
        if not self.running or self.paused:
            return
        now = self._now()
        if self.on_stall is not None:
            due = self._t0 + self._paused_total + (self.k + 1) * self.period_ms / 1000.0
            behind_ms = (now - due) * 1000.0
            if behind_ms > STALL_PERIODS * self.period_ms:
                # paused as of the schedule of the tick that did not come: the active clock stands at it
                self.paused = True
                self._paused_at = due
                stall = {"t_ms": round((self.k + 1) * self.period_ms, 3), "length_ms": round(behind_ms, 1)}
                self.stalls.append(stall)
                try:
                    self.on_stall(stall["t_ms"], stall["length_ms"])
                except Exception as exc:
                    self.stop()
                    if self.on_error is None:
                        raise
                    self.on_error(exc)
                return
        self.k += 1
        t_ms = (now - self._t0 - self._paused_total) * 1000.0
        late = t_ms - self.k * self.period_ms > LATE_FRACTION * self.period_ms
        self.late += late
        # Schedule first: the callback may stop or pause the ticker.
        self._schedule()
        self._call(self.k, round(t_ms, 3), late)

    def _call(self, k: int, t_ms: float, late: bool) -> None:
        try:
            self.callback(k, t_ms, late)
        except Exception as exc:
            self.stop()
            if self.on_error is None:
                raise
            self.on_error(exc)

    def advance(self, n: int = 1) -> None:
        """Manual mode: fire ``n`` ticks now."""
        if not self.manual:
            raise RuntimeError("advance() is for the manual clock")
        for _ in range(n):
            if not self.running or self.paused:
                return
            self.k += 1
            self._manual_ms = self.k * self.period_ms
            self._call(self.k, self._manual_ms, False)

    def pause(self) -> None:
        if not self.running or self.paused:
            return
        self.paused = True
        if not self.manual:
            self._paused_at = self._now()
            if self._handle is not None:
                self._handle.cancel()
                self._handle = None

    def resume(self) -> None:
        if not self.running or not self.paused:
            return
        self.paused = False
        if not self.manual:
            self._paused_total += self._now() - self._paused_at
            self._schedule()

    def stop(self) -> None:
        self.running = False
        self.paused = False
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None
