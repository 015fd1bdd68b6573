"""The deterministic two-agent Markov game of paper eq. (1).

State: the two agents' cells. Actions (paper §V-A): left, up, right, down. Each
tick, every agent that is not done and has an action tries to move one cell:

1. a move into a wall or off the map is blocked and counts as a **bump**
   (paper Table I: "bumps (when the agents hit the wall)");
2. between the remaining movers: two agents entering the same cell are both
   blocked; two agents swapping cells are both blocked; an agent entering the
   other's current cell moves only if the other leaves it in the same tick
   (following is allowed). Blocks by the other agent are **collisions**;
3. an agent that enters its own goal is **done**: it stays on that cell (still
   occupying it) and has no action from the next tick on.

An agent is done exactly when it stands on its own goal (a map never starts an
agent on its goal), so the positions alone are the state.
"""

from __future__ import annotations

from typing import NamedTuple

from bibr_tui.world.maps import Cell, GridMap

ACTIONS: tuple[str, ...] = ("up", "down", "left", "right")
DELTAS: dict[str, tuple[int, int]] = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}

Positions = tuple[Cell, Cell]
Actions = tuple["str | None", "str | None"]


class StepResult(NamedTuple):
    positions: Positions
    bumped: tuple[bool, bool]
    blocked: tuple[bool, bool]


def is_done(world: GridMap, positions: Positions, agent: int) -> bool:
    return positions[agent] == world.goals[agent]


def step(world: GridMap, positions: Positions, actions: Actions) -> StepResult:
    """Apply one tick of the rules above. Actions of done agents are ignored."""
    free = world.free
    goals = world.goals
    targets: list[Cell | None] = [None, None]
    bumped = [False, False]
    for i in (0, 1):
        a = actions[i]
        if a is None or positions[i] == goals[i]:
            continue
        dr, dc = DELTAS[a]
        r, c = positions[i]
        t = (r + dr, c + dc)
        if t in free:
            targets[i] = t
        else:
            bumped[i] = True
    t0, t1 = targets
    p0, p1 = positions
    blocked = [False, False]
    if t0 is not None and t1 is not None:
        if t0 == t1 or (t0 == p1 and t1 == p0):
            blocked = [True, True]
        # Otherwise both move: following (t0 == p1 while agent 1 leaves) is allowed.
    else:
        # At most one mover: it is blocked if it enters the other's (staying) cell.
        if t0 is not None and t0 == p1:
            blocked[0] = True
        if t1 is not None and t1 == p0:
            blocked[1] = True
    n0 = t0 if t0 is not None and not blocked[0] else p0
    n1 = t1 if t1 is not None and not blocked[1] else p1
    return StepResult((n0, n1), (bumped[0], bumped[1]), (blocked[0], blocked[1]))
