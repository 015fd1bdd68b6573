"""The scripted demonstrator at the keyboard: the keys it would press, tick by tick.

One object serves both ``--autoplay`` (the game screen asks it for keys before each tick) and the
tests (tests/ui_driver.py asks it for keys and presses them through Pilot), so the two cannot
drift apart.
"""

from __future__ import annotations

from bibr_tui.errors import NoBestResponse
from bibr_tui.learning.demonstrator import ScriptedDemonstrator
from bibr_tui.study.game import LiveDemonstration
from bibr_tui.world.motion import World


class Autopilot:
    """Keys for one live demonstration, from a seeded :class:`ScriptedDemonstrator`."""

    def __init__(self, world: World, live: LiveDemonstration, *, seed: int):
        self.live = live
        self.demonstrator = ScriptedDemonstrator(world, live.demonstrated, live.policies, seed=seed)

    def keys(self) -> list[str]:
        """The movement keys to press before the next tick (none: keep going). When no best response
        exists the blocks keep their headings, and the demonstration's time limit ends it."""
        live = self.live
        try:
            heads = self.demonstrator.headings(live.positions, tuple(live.headings))
        except NoBestResponse:
            return []
        return [live.binding.key_for(i, heads[i]) for i in live.demonstrated
                if heads[i] is not None and heads[i] != live.headings[i]]
