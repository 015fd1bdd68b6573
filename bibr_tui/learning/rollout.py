"""Rollouts of the learned policies (paper §V-C: "the joint policies are rolled
out and evaluated by whether or not the automated agents arrive at the goal").

Both agents start at their start cells; each tick an agent with a policy takes
the policy's action for the joint state, an agent without one holds (the
paper's arbitrary initialisation θ₀), a done agent stays. The rollout ends

- with ``success`` when both agents are done;
- with ``failure`` / ``loop`` when a joint state repeats: the policies are
  deterministic, so the rollout would cycle forever;
- with ``failure`` / ``horizon`` after ``horizon`` ticks, where
  ``horizon = HORIZON_PER_FREE_CELL × (free cells of the map)``.

The loop rule alone would end every rollout (the joint space is finite), but
only after up to (free cells)² ticks; the horizon bounds a wandering rollout to
a length no participant would watch. It is recorded in every rollout.
"""

from __future__ import annotations

from collections.abc import Callable

from bibr_tui.world.dynamics import Positions
from bibr_tui.world.episode import Episode, EpisodeRecorder
from bibr_tui.world.maps import GridMap

Policy = Callable[[Positions], str]

HORIZON_PER_FREE_CELL = 2


def horizon_for(world: GridMap) -> int:
    return HORIZON_PER_FREE_CELL * len(world.free)


def rollout(world: GridMap, policies: tuple[Policy | None, Policy | None], *,
            horizon: int | None = None, tick_ms: float = 0.0) -> Episode:
    """Roll both policies out from the start cells (``None`` = hold still).

    ``t_ms`` of tick ``k`` is ``k * tick_ms``: the schedule at which the UI
    animates it, not a measured time.
    """
    if horizon is None:
        horizon = horizon_for(world)
    rec = EpisodeRecorder(world, "rollout")
    seen = {rec.positions}
    controllers = tuple("policy" if p is not None else "hold" for p in policies)
    end = "horizon"
    while len(rec.ticks) < horizon:
        pos = rec.positions
        actions = tuple(
            None if (p is None or pos[i] == world.goals[i]) else p(pos) for i, p in enumerate(policies)
        )
        rec.tick(actions, controllers, len(rec.ticks) * tick_ms)  # type: ignore[arg-type]
        if rec.all_done:
            end = "success"
            break
        if rec.positions in seen:
            end = "loop"
            break
        seen.add(rec.positions)
    return rec.finish("success" if end == "success" else "failure", horizon=horizon, end_reason=end)
