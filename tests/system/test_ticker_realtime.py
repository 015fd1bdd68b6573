"""The demonstration clock run for real (bibr_tui/ui/clock.py), not on the manual clock.

The promise (module docstring of clock.py): tick k is scheduled at ``start + paused + k × period`` on
the event loop's clock; it never fires before that time, a late one fires as soon as it can and is
counted as late (more than a quarter period behind), no tick is ever dropped, and ``t_ms`` is active
time (paused time left out), so a demonstration stays on the tick grid across pauses.

The checks are made for a loaded 2-core machine: every timing check is a lower bound (a tick is
never early; a late tick is flagged) with 1 ms of slack for the clock, or follows from a deliberate
block of the event loop far longer than any scheduling noise. Nothing checks how fast the machine is.
"""

from __future__ import annotations

import asyncio
import time

import pytest

from bibr_tui.ui.clock import LATE_FRACTION, Ticker

PERIOD = 20.0  # ms, the pixel model's tick
SLACK = 0.001  # s: the event loop may run a timer up to its clock resolution early; 1 ms covers it


class Recorder:
    """Callback that records every tick: (k, t_ms, late, loop time)."""

    def __init__(self, loop: asyncio.AbstractEventLoop, action=None):
        self.loop = loop
        self.ticks: list[tuple[int, float, bool, float]] = []
        self.action = action

    def __call__(self, k: int, t_ms: float, late: bool) -> None:
        self.ticks.append((k, t_ms, late, self.loop.time()))
        if self.action is not None:
            self.action(k)

    @property
    def ks(self) -> list[int]:
        return [t[0] for t in self.ticks]


async def wait_until(loop, when: float) -> None:
    await asyncio.sleep(max(0.0, when - loop.time()))


def check_never_early_and_flags(rec: Recorder, start: float, ticker: Ticker, shift=lambda k: 0.0) -> None:
    """Every tick k fired at or after start + shift(k) + k × period, its flag says whether it was more
    than a quarter period behind that, and the ticker's count of late ticks is the number flagged."""
    for k, t_ms, late, at in rec.ticks:
        due = start + shift(k) + k * PERIOD / 1000
        assert at >= due - SLACK, f"tick {k} fired {1000 * (due - at):.2f} ms before its time"
        assert t_ms >= k * PERIOD - 1000 * SLACK, f"tick {k}: t_ms {t_ms} is before its grid time {k * PERIOD}"
        assert late == (t_ms - k * PERIOD > LATE_FRACTION * PERIOD), (k, t_ms, late)
    assert ticker.late == sum(t[2] for t in rec.ticks)


async def test_ticks_fire_in_order_on_the_absolute_grid_and_never_early():
    loop = asyncio.get_running_loop()
    rec = Recorder(loop)
    ticker = Ticker(PERIOD, rec)
    start = loop.time()
    ticker.start()
    await asyncio.sleep(0.3)
    ticker.stop()
    n = len(rec.ticks)
    assert n >= 1
    assert rec.ks == list(range(1, n + 1)) == list(range(1, ticker.k + 1)), "every tick, in order, once"
    check_never_early_and_flags(rec, start, ticker)
    # t_ms is the measured loop time since start, in ms, not the grid time (generous bound: the process
    # may be preempted between the two readings)
    for k, t_ms, _, at in rec.ticks:
        assert abs(t_ms / 1000 - (at - start)) < 0.05


async def test_late_ticks_fire_as_soon_as_they_can_are_counted_and_none_is_dropped():
    """The loop is blocked for 200 ms inside tick 3. Every tick due during the block is then late and
    must still fire, in order, once, each flagged late; none is skipped."""
    loop = asyncio.get_running_loop()
    block_end: list[float] = []

    def block(k):
        if k == 3:
            time.sleep(0.2)
            block_end.append(loop.time())

    rec = Recorder(loop, block)
    ticker = Ticker(PERIOD, rec)
    start = loop.time()
    ticker.start()
    await asyncio.sleep(0.45)
    ticker.stop()
    (end,) = block_end
    n = len(rec.ticks)
    overdue = [k for k in range(4, n + 1) if start + k * PERIOD / 1000 < end - LATE_FRACTION * PERIOD / 1000]
    # the block lasted 200 ms from tick 3 (>= 60 ms): ticks 4..12 (due 80..240 ms) were due before it
    # ended at >= 260 ms
    assert overdue[:9] == list(range(4, 13)), "the test needs the ticks due during the block to have fired"
    assert rec.ks == list(range(1, n + 1)), "no tick is dropped, none repeated"
    by_k = {t[0]: t for t in rec.ticks}
    for k in overdue:
        _, t_ms, late, at = by_k[k]
        assert at >= end, f"tick {k} could not fire during the block"
        assert late, f"tick {k} was due {1000 * (end - start) - k * PERIOD:.0f} ms before it could fire: late"
    assert ticker.late >= len(overdue) >= 9
    check_never_early_and_flags(rec, start, ticker)


async def test_pause_and_resume_keep_the_active_time_grid():
    """Paused ~150 ms between ticks 5 and 6: no tick fires while paused, active time stands still, and
    after the resume tick k is due at start + pause + k × period in loop time, t_ms staying k × period
    plus its lateness (the pause is not active time)."""
    loop = asyncio.get_running_loop()
    rec = Recorder(loop)
    ticker = Ticker(PERIOD, rec)
    start = loop.time()
    ticker.start()
    await wait_until(loop, start + 0.110)  # half-way between tick 5 (100 ms) and tick 6 (120 ms)
    ticker.pause()
    paused_at = loop.time()
    k_at_pause = ticker.k
    active = ticker.now_ms()
    await asyncio.sleep(0.075)
    assert ticker.now_ms() == active, "active time does not run while paused"
    await asyncio.sleep(0.075)
    assert ticker.k == k_at_pause and len(rec.ticks) == k_at_pause, "no tick while paused"
    resumed_at = loop.time()
    ticker.resume()
    pause_len = resumed_at - paused_at
    await asyncio.sleep(0.25)
    ticker.stop()
    n = len(rec.ticks)
    assert rec.ks == list(range(1, n + 1)), "ticks go on from where they stopped, none dropped, none repeated"
    assert n > k_at_pause + 1, "ticks resume after the pause"
    assert not any(paused_at + SLACK < t[3] < resumed_at - SLACK for t in rec.ticks), "no tick while paused"
    # The pause is somewhere between paused_at and resumed_at as the ticker saw it; its length as
    # the ticker counts it is at least what we measured between our two calls, so every tick after it
    # is due no earlier than start + pause_len + k × period.
    check_never_early_and_flags(rec, start, ticker, shift=lambda k: pause_len if k > k_at_pause else 0.0)
    after = [t for t in rec.ticks if t[0] > k_at_pause]
    # t_ms is active time: the ~150 ms pause is not in it. Each tick's t_ms is its grid time plus its
    # lateness; the median lateness of the ticks after the pause is far below the pause length.
    lateness = sorted(t[1] - t[0] * PERIOD for t in after)
    assert lateness[len(lateness) // 2] < 1000 * pause_len / 2


async def test_a_pause_inside_a_tick_holds_the_next_one_and_stop_ends_the_schedule():
    loop = asyncio.get_running_loop()
    ticker: Ticker

    def act(k):
        if k == 2:
            ticker.pause()  # the next tick was scheduled before the callback ran: pausing cancels it

    rec = Recorder(loop, act)
    ticker = Ticker(PERIOD, rec)
    ticker.start()
    await asyncio.sleep(0.15)
    assert rec.ks == [1, 2] and ticker.paused
    ticker.resume()
    await asyncio.sleep(0.1)
    ticker.stop()
    n = len(rec.ticks)
    assert n >= 3 and rec.ks == list(range(1, n + 1))
    await asyncio.sleep(0.1)
    assert len(rec.ticks) == n and not ticker.running, "nothing fires after stop"
    assert ticker.now_ms() == 0.0


async def test_an_exception_in_a_tick_stops_the_clock_and_goes_to_on_error():
    loop = asyncio.get_running_loop()
    errors: list[Exception] = []

    def boom(k):
        if k == 2:
            raise RuntimeError("tick 2")

    rec = Recorder(loop, boom)
    ticker = Ticker(PERIOD, rec, on_error=errors.append)
    ticker.start()
    await asyncio.sleep(0.15)
    assert rec.ks == [1, 2] and not ticker.running
    assert [str(e) for e in errors] == ["tick 2"]


async def test_start_again_begins_a_new_grid():
    loop = asyncio.get_running_loop()
    rec = Recorder(loop)
    ticker = Ticker(PERIOD, rec)
    ticker.start()
    await asyncio.sleep(0.07)
    ticker.stop()
    first = len(rec.ticks)
    rec.ticks.clear()
    start = loop.time()
    ticker.start()
    await asyncio.sleep(0.07)
    ticker.stop()
    assert first >= 1 and rec.ks == list(range(1, len(rec.ticks) + 1))
    check_never_early_and_flags(rec, start, ticker)


def test_the_period_must_be_positive():
    with pytest.raises(ValueError):
        Ticker(0, lambda k, t, late: None)


def test_advance_is_only_for_the_manual_clock():
    with pytest.raises(RuntimeError):
        Ticker(PERIOD, lambda k, t, late: None).advance()
