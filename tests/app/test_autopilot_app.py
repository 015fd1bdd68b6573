"""``--autoplay`` in the game screen (ui/screens/game.py's autoplay hook): each demonstration is planned ahead in
a thread before its first key (ui/autopilot.py), the first key waits for the plan, and every tick's keys are
the plan's, the keys of planning at each tick (an unplanned autopilot with the screen's seed, asked about
the same states). On the manual clock: the test advances the ticks; the cards turn by themselves (1 s)."""

from __future__ import annotations

import asyncio

from bibr_tui.study.protocol import play
from bibr_tui.study.seeds import derive
from bibr_tui.ui.autopilot import Autopilot
from helpers import make_app
from ui_driver import game_screen


async def _until(pilot, cond, seconds: float = 20.0) -> None:
    for _ in range(int(seconds / 0.05)):
        if cond():
            return
        await asyncio.sleep(0.05)
        await pilot.pause()
    raise AssertionError(f"timed out: {[type(s).__name__ for s in pilot.app.screen_stack]} "
                         f"{getattr(pilot.app.screen_stack[-1], 'phase', None)}")


async def test_autoplay_plans_each_demonstration_before_its_first_key_and_presses_the_planned_keys(data_dir):
    app = make_app(protocol=play("trio-doorway", "ibr", demos_per_round=2, max_rounds=1), condition="ibr-k1",
                   data_dir=data_dir, seed=4, skip_welcome=True, autoplay=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await _until(pilot, lambda: any(type(s).__name__ == "GameScreen" for s in app.screen_stack)
                     and game_screen(app).phase == "running")
        screen = game_screen(app)
        live, autopilot = screen.live, screen.autopilot
        assert autopilot is not None and autopilot.planned and autopilot._plan and autopilot.live is live
        game = screen.game
        # planning at every tick, from the same start with the screen's seed: a call for the first key, then
        # one before each tick, as the screen makes them
        fresh = Autopilot(screen.world, game.new_demonstration(),
                          seed=derive(screen.study.seed, "demonstrator", game.index, 1000))
        unplanned = fresh.live
        want = []
        for k in fresh.keys():
            want.append(k)
            unplanned.press(k, 0.0)
        while not unplanned.finished and len(unplanned.ticks) < 3000:
            for k in fresh.keys():
                want.append(k)
                unplanned.press(k, 0.0)
            unplanned.tick(0.0)
        for _ in range(3000):
            if screen.live is not live:
                break
            app.advance(1)  # (the autopilot presses inside the tick: no key events to wait for)
        await pilot.pause()
        assert screen.live is not live, "the demonstration ended"
        assert autopilot._on_plan, "every call was the plan's"
        assert [e["key"] for e in live.recorder.keys if e["outcome"] == "applied"] == want
        done = game.current_round.demonstrations[0]
        assert done.status == "complete" and [t.positions for t in done.ticks] == [t.positions for t in unplanned.ticks]


async def test_autoplay_does_not_start_a_demonstration_under_a_dialog_and_starts_when_it_closes(data_dir, monkeypatch):
    import bibr_tui.ui.screens.game as game_module

    monkeypatch.setattr(game_module, "AUTOPLAY_START_S", 1.5)  # time to open the dialog before it starts
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1), data_dir=data_dir,
                   seed=4, skip_welcome=True, autoplay=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await _until(pilot, lambda: any(type(s).__name__ == "GameScreen" for s in app.screen_stack)
                     and game_screen(app).phase == "ready" and app.screen is game_screen(app))
        screen = game_screen(app)
        await pilot.press("ctrl+q")  # the quit dialog, over the game waiting for its first key
        await pilot.pause()
        assert app.screen is not screen
        await asyncio.sleep(2.0)  # past the autoplay's start (1.5 s) and its plan
        await pilot.pause()
        assert screen.phase == "ready" and not screen.live.started, "no demonstration started under the dialog"
        await pilot.press("n")  # stay
        await _until(pilot, lambda: screen.phase == "running")
        assert screen.autopilot is not None and screen.autopilot._on_plan


async def test_a_plan_still_running_when_the_game_screen_goes_gives_up(data_dir, monkeypatch):
    import bibr_tui.ui.screens.game as game_module

    # the screen's own autoplay must not start (0.4 s) before the poll sees it ready: a loaded machine polls late
    monkeypatch.setattr(game_module, "AUTOPLAY_START_S", 600.0)
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1), data_dir=data_dir,
                   seed=4, skip_welcome=True, autoplay=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await _until(pilot, lambda: any(type(s).__name__ == "GameScreen" for s in app.screen_stack)
                     and game_screen(app).phase == "ready")
        screen = game_screen(app)
        screen._unmounted.set()  # what on_unmount does
        fresh = Autopilot(screen.world, screen.live, seed=1)
        fresh.plan(3000, lambda: screen._unmounted.is_set())
        assert fresh.planned and len(fresh._plan) == 1, "a cancelled plan stops after the first key's call"
