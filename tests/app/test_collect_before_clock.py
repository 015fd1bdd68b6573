"""A participant's demonstration starts with the garbage collected (ui/screens/game.py ``_new_demo``): what
learning and the last demonstration left would otherwise bring a full (gen-2) collection on while the
blocks move, a stall of the 20 ms tick (86.6 ms in a round-2 demonstration of the 4-block game,
docs/benchmarks.md). The collection is made while the demonstration waits for its first key, never
after its clock has started, and only on the real clock (the manual one cannot be late: tests and
replays skip it)."""

from __future__ import annotations

import asyncio
import gc

from bibr_tui.study.protocol import play
from helpers import make_app
from ui_driver import game_screen, to_first_key


def _counting(monkeypatch, app) -> list:
    phases = []
    real = gc.collect

    def collect(*args):
        if any(type(s).__name__ == "GameScreen" for s in app.screen_stack):
            screen = game_screen(app)
            phases.append((screen.phase, screen.live is not None and screen.live.started))
        return real(*args)

    monkeypatch.setattr(gc, "collect", collect)
    return phases


async def test_a_demonstration_on_the_real_clock_collects_the_garbage_before_its_clock_starts(data_dir, monkeypatch):
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1), data_dir=data_dir, seed=3,
                   skip_welcome=True, manual_clock=False)
    phases = _counting(monkeypatch, app)
    async with app.run_test(size=(80, 24)) as pilot:
        await to_first_key(pilot, app)
        assert phases == [("ready", False)], "the demonstration collected before its first key"
        await pilot.press("d", "left")
        await asyncio.sleep(0.3)  # 15 ticks of the real 20 ms clock
        await pilot.pause()
        screen = game_screen(app)
        assert screen.phase == "running" and screen.live.ticks, "the blocks moved"
        assert phases == [("ready", False)], "nothing collected while the blocks moved"
        screen.ticker.stop()  # (leaving with the real clock running: a tick could fire as the screen goes)


async def test_the_manual_clock_makes_no_collection(data_dir, monkeypatch):
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1), data_dir=data_dir, seed=3,
                   skip_welcome=True)
    phases = _counting(monkeypatch, app)
    async with app.run_test(size=(80, 24)) as pilot:
        await to_first_key(pilot, app)
        assert phases == []
