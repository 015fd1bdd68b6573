"""``--autoplay``'s keys (ui/autopilot.py) for games taught by groups: the round's binding gives each taught
block its hand (three or four blocks: the group's first on W A S D, its second on the arrows)."""

from __future__ import annotations

import pytest

from bibr_tui.study.game import Game, GameSettings
from bibr_tui.ui.autopilot import Autopilot
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world


@pytest.mark.parametrize("name, k, method", [("trio-doorway", 1, "ibr"), ("quad-doorway", 2, "ibr"),
                                             ("symmetric", 1, "bibr")])
def test_the_autopilot_brings_the_taught_group_home_with_the_rounds_keys(name, k, method):
    w = make_world(resolve_map(name), "pixels")
    g = Game(w, method, label="x", seed=1, index=1, settings=GameSettings(group_size=k))
    live = g.new_demonstration()
    pilot = Autopilot(w, live, seed=1)
    t = 0
    while not live.finished and t < 60_000:
        for key in pilot.keys():
            assert live.press(key, t) == "applied"
        live.tick(t)
        t += 20
    assert live.finished
    hands = {"w", "a", "s", "d"} if k == 1 else {"w", "a", "s", "d", "up", "down", "left", "right"}
    assert {e["key"] for e in live.recorder.keys} <= hands and live.finish("complete").status == "complete"
