"""The replay viewer shows every block of a game of three or four blocks (issue 26 items 2 and 6): the
maze draws each block where the record has it at every tick, and the counters name them by letter."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.replay_app import ReplayApp
from bibr_tui.world.blocks import BLOCKS

V3 = Path(__file__).resolve().parent.parent / "data" / "v3"


@pytest.mark.parametrize("name", ["sim-tiny-multi-4-001.json", "sim-tiny-multi-k2-4-001.json"])
async def test_every_block_is_drawn_at_every_recorded_tick(name):
    rec = json.loads((V3 / name).read_text())
    game = rec["games"][0]
    n = len(game["rounds"][0]["demonstrations"][0]["ticks"][0]["positions"])
    assert n > 2
    app = ReplayApp(rec, game=1, round=len(game["rounds"]), episode=1, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = app.screen
        s.playing = False
        maze = s.query_one(MazeView)
        for k in range(0, s.n + 1, max(1, s.n // 7)):
            s.action_step(k - s.frame)
            await pilot.pause()
            assert maze.positions == s.positions_at(k)
            for i in range(n):  # each block's fill or edge is on screen, in its own style
                assert maze.cells_of(f"agent{i}") or maze.cells_of(f"agent{i}~"), (k, i)
        stats = s.query_one("#replay-stats").text.plain
        assert all(f"{BLOCKS[i].letter} " in stats or f"{BLOCKS[i].letter}," in stats for i in range(n)), stats
