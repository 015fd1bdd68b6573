"""A clock that does not jump (issue 11, part 2).

A tick more than ``STALL_PERIODS`` periods behind its schedule is a stall: the missed ticks are not
fired, the demonstration (or rollout animation) pauses as after ``p`` and counts down, and the stall is
recorded in the episode. Ticks only a little late fire as before. Three levels: the ticker on a real
event loop blocked for real; the app under Pilot on the real clock, for both motion models; and the
app in a pseudo-terminal stopped with SIGSTOP and continued with SIGCONT, its record read back.

The tests on the real clock are marked ``realtime`` (the README's second phase, alone); the rollout's
recorded stalls and their resume need no clock and run in the parallel phase.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time

import pytest

from bibr_tui.ui.clock import STALL_PERIODS, Ticker
from bibr_tui.ui.holds import stall_steps
from bibr_tui.ui.screens.game import COUNTDOWN_STEPS, Hold
from helpers import make_app

# --- the ticker -------------------------------------------------------------------------------------

@pytest.mark.realtime
@pytest.mark.parametrize("period", [20.0, 100.0])
async def test_a_block_of_a_few_periods_fires_the_late_ticks_and_a_longer_one_is_a_stall(period):
    loop = asyncio.get_running_loop()
    fired: list[tuple[int, float]] = []
    stalls: list[tuple[float, float]] = []
    blocks = {3: 2.5 * period / 1000, 8: 12 * period / 1000}  # in tick k, block the loop this long (s)

    def tick(k, t_ms, late):
        fired.append((k, t_ms))
        if k in blocks:
            time.sleep(blocks.pop(k))

    def stalled(t_ms, length_ms):
        stalls.append((t_ms, length_ms))
        loop.call_later(0.05, ticker.resume)  # the app counts down first

    ticker = Ticker(period, tick, on_stall=stalled)
    ticker.start()
    while ticker.k < 14:
        await asyncio.sleep(period / 1000)
    ticker.stop()
    ks = [k for k, _ in fired]
    assert ks == list(range(1, len(ks) + 1)), "no tick is dropped or doubled"
    # a block of 2.5 periods in tick 3: ticks 4 and 5 fire late (as before), no stall
    assert ticker.late >= 2
    # a block of 12 periods in tick 8: one stall, at tick 9's time, about 11 periods long
    (t_stall, length),  = stalls
    assert t_stall == 9 * period
    assert 10 * period <= length <= 12 * period + 200, length
    # after it the ticks are back on the active-time grid: no burst of 11 missed ticks
    for k, t_ms in fired:
        assert t_ms - k * period <= STALL_PERIODS * period + 1, (k, t_ms)
    assert ticker.stalls == [{"t_ms": t_stall, "length_ms": length}]
    print(f"period {period:g} ms: stall at {t_stall:g} ms of {length:.0f} ms; late ticks {ticker.late}")


@pytest.mark.realtime
async def test_without_on_stall_the_ticker_fires_every_missed_tick_as_before():
    fired = []

    def tick(k, t_ms, late):
        fired.append(k)
        if k == 2:
            time.sleep(0.2)

    ticker = Ticker(20.0, tick)
    ticker.start()
    await asyncio.sleep(0.35)
    ticker.stop()
    assert fired == list(range(1, len(fired) + 1)) and len(fired) >= 12 and ticker.stalls == []


# --- the app under Pilot, on the real clock ----------------------------------------------------------

@pytest.mark.realtime
@pytest.mark.parametrize("motion", ["pixels", "cells"])
async def test_a_stalled_demonstration_counts_down_and_records_the_stall(data_dir, motion, monkeypatch):
    from bibr_tui.study.protocol import play
    from bibr_tui.ui.screens import game as game_module
    from ui_driver import game_screen, settle

    monkeypatch.setattr(game_module, "COUNTDOWN_STEP_S", 0.3)
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2), data_dir=data_dir, manual_clock=False,
                   skip_welcome=True, condition="joint", participant="stall", motion=motion, time_limit_s=1.2)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await settle(pilot, app)
        await pilot.press("enter")
        await settle(pilot, app)
        gs = game_screen(app)
        period = gs.ticker.period_ms
        original = gs._on_tick

        # the process does not run for 8 periods, or 0.65 s if that is longer: a countdown of all three steps
        # (it is as long as the stall, rounded up to its steps of 0.3 s here: holds.stall_steps)
        blocked_s = max(8 * period / 1000, 0.65)
        assert stall_steps(blocked_s * 1000, COUNTDOWN_STEPS, 0.3) == COUNTDOWN_STEPS

        def block_once(k, t_ms, late):
            original(k, t_ms, late)
            if k == 3:
                time.sleep(blocked_s)

        gs.ticker.callback = block_once
        live = gs.live
        await pilot.press("s")  # down: into the wall at once; bumping until the time limit
        await pilot.pause(0.05 + 3 * period / 1000)
        for _ in range(200):
            if any(st["t_ms"] == 4 * period for st in gs.ticker.stalls):
                break
            await asyncio.sleep(0.005)
        assert gs.ticker.paused and gs.holds.reasons == {Hold.COUNTDOWN}, "paused as after p, counting down"
        assert str(gs.query_one("#message").render()).startswith("The clock stood still "), "on the message line"
        k_at_stall = gs.ticker.k
        await asyncio.sleep(0.2)  # the countdown lasts 0.9 s here
        assert gs.ticker.k == k_at_stall, "no tick during the countdown"
        for _ in range(300):  # to the time limit (1.2 s of active time)
            # (ended: None until it is saved, then the repeat's new demonstration; a poll for None alone
            # missed that moment and waited out all 300 rounds, 6 s)
            if gs.live is not live:
                break
            await asyncio.sleep(0.02)
        await settle(pilot, app)
    rec = json.loads(app.study.path.read_text())
    d = rec["games"][0]["rounds"][0]["demonstrations"][0]
    assert d["status"] == "timed_out"
    # ours, at tick 4's time; a loaded machine may add one of its own elsewhere (over 5 periods late)
    (stall,) = [st for st in d["stalls"] if st["t_ms"] == 4 * period]
    assert stall["length_ms"] >= 6 * period
    for j, t in enumerate(d["ticks"]):
        assert t["t_ms"] - (j + 1) * period <= STALL_PERIODS * period + 1
    print(f"{motion}: stall {stall}, {len(d['ticks'])} ticks, late {d['late_ticks']}")


# not realtime: a record written and resumed, no clock (the README's parallel phase)
def test_rollout_stalls_are_kept_and_a_session_with_them_still_resumes(data_dir):
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.headless import scripted_demonstration
    from bibr_tui.study.protocol import factorial
    from bibr_tui.study.run import StudyRun, set_stalls

    store = SessionStore(data_dir)
    run = StudyRun.new(factorial(), store, participant_id="rs", seed=4, condition="bibr")
    game = run.next_game()
    for n in range(game.demonstrations_needed):
        game.add_demonstration(scripted_demonstration(game, n, tick_ms=run.tick_ms))
    game.learn()
    rollouts = [r.rollout for r in game.rounds if r.rollout is not None]
    set_stalls(rollouts[0], [{"t_ms": 240.0, "length_ms": 2100.5}])
    run.save()
    sid = run.session.session_id
    run.close()
    rec = json.loads(run.path.read_text())
    assert rec["games"][0]["rounds"][0]["rollout"]["stalls"] == [{"t_ms": 240.0, "length_ms": 2100.5}]
    again = StudyRun.resume(store, sid)
    try:
        r0 = again.games[0].rounds[0]
        assert r0.rollout.extra["stalls"] == [{"t_ms": 240.0, "length_ms": 2100.5}]
        again.save()
        assert json.loads(again.path.read_text()) == rec, "resumed and saved again: the same record"
    finally:
        again.close()


# --- the app in a pty, stopped and continued -----------------------------------------------------------

@pytest.mark.slow
@pytest.mark.realtime
@pytest.mark.parametrize("motion,stop_s", [("pixels", 1.0), ("cells", 1.5)])
def test_sigstop_sigcont_of_the_app_pauses_the_blocks_and_the_record_says_so(tmp_path, motion, stop_s):
    from pty_app import PtyApp

    data = tmp_path / "data"
    app = PtyApp(["play", "symmetric", "--autoplay", "--method", "joint", "--data-dir", str(data),
                  "--participant", "stop", "--motion", motion, "--seed", "2"], home=tmp_path)
    try:
        found = None
        mark = 0
        for attempt in range(4):
            # a new demonstration is on screen; autoplay's first key comes 0.4 s later, plus the scripted
            # demonstrator's set-up (its first joint table: ~0.3 s in cells): stop it inside the
            # demonstration (about 5 s in pixels, 1.8 s in cells)
            mark = app.wait_for("to start", 60, since=mark)
            time.sleep(0.4 + (0.6 if motion == "pixels" else 0.8))
            os.kill(app.pid, signal.SIGSTOP)
            time.sleep(stop_s)
            os.kill(app.pid, signal.SIGCONT)
            # the stalled episode is saved when it ends (a demonstration lasts about 5 s / 2 s)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and found is None:
                for ep in app.episodes(data):
                    # ours: as long as the stop (a loaded machine may add short ones of its own)
                    if any(st["length_ms"] >= 0.8 * stop_s * 1000 for st in ep.get("stalls", [])):
                        found = ep
                time.sleep(0.2)
            if found is not None:
                break
            mark = len(app.output)
        assert found is not None, "no stall was recorded"
        tick = found.get("tick_ms") or (20.0 if motion == "pixels" else 100.0)
        (stall,) = [st for st in found["stalls"] if st["length_ms"] >= 0.8 * stop_s * 1000]
        print(f"{motion}: SIGSTOP for {stop_s} s (attempt {attempt + 1}) → {found['kind']} {found['status']}: "
              f"stall {stall}; {len(found['ticks'])} ticks, late ticks {found.get('late_ticks')}")
        assert stop_s * 1000 - 2 * tick <= stall["length_ms"] <= stop_s * 1000 + 700
        if found["kind"] == "demonstration":
            for j, t in enumerate(found["ticks"]):
                assert t["t_ms"] - (j + 1) * tick <= STALL_PERIODS * tick + 1, "no burst of missed ticks"
            assert found["status"] in ("complete", "timed_out")
        app.kill(signal.SIGTERM)
    finally:
        app.close()
