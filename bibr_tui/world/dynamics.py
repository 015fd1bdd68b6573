"""The deterministic Markov game of paper eq. (1), one tick at a time (two blocks; or three or four).

The rules live in :mod:`bibr_tui.world.motion` (one ``World.step`` for both motion
models). This module keeps the names the rest of the code and the tests use:
``step(world, positions, actions)`` takes a :class:`~bibr_tui.world.motion.World`
or a bare :class:`~bibr_tui.world.maps.GridMap` (the cells model).
"""

from __future__ import annotations

from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import ACTIONS, Actions, Positions, StepResult, World, as_world

#: Cell deltas ``(d_row, d_col)`` of the cells model (the pixel model's are ``World.moved``).
DELTAS: dict[str, tuple[int, int]] = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}

__all__ = ["ACTIONS", "DELTAS", "Actions", "Positions", "StepResult", "step"]


def step(world: World | GridMap, positions: Positions, actions: Actions) -> StepResult:
    """Apply one tick (:mod:`bibr_tui.world.motion`). Actions of done agents are ignored."""
    return as_world(world).step(positions, actions)
