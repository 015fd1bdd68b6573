"""A participant's demonstration starts with the garbage collected (ui/screens/game.py ``_new_demo``): what
learning and the last demonstration left would otherwise bring a full (gen-2) collection on while the
blocks move, a stall of the 20 ms tick (87 ms in a round-2 demonstration of the 4-block game,
docs/benchmarks.md). The collection is made while the demonstration waits for its first key, never
after its clock has started."""

from __future__ import annotations

import gc

from bibr_tui.study.protocol import play
from helpers import make_app
from ui_driver import game_screen, play_demonstration, to_first_key


async def test_each_demonstration_collects_the_garbage_before_its_clock_starts(data_dir, monkeypatch):
    phases = []
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1), data_dir=data_dir, seed=3,
                   skip_welcome=True)
    real = gc.collect

    def collect(*args):
        if any(type(s).__name__ == "GameScreen" for s in app.screen_stack):
            screen = game_screen(app)
            phases.append((screen.phase, screen.live is not None and screen.live.started))
        return real(*args)

    monkeypatch.setattr(gc, "collect", collect)
    async with app.run_test(size=(80, 24)) as pilot:
        await to_first_key(pilot, app)
        assert phases == [("ready", False)], "the first demonstration collected before its first key"
        await play_demonstration(pilot, app, seed=1)
        assert game_screen(app).phase == "ready"
        assert phases == [("ready", False)] * 2, "the second one too, and nothing while the blocks moved"
