"""Rollouts of the learned policies (paper §V-C: "the joint policies are rolled
out and evaluated by whether or not the automated agents arrive at the goal").

Every block (two; or three or four) starts at its start; each tick a block with a
policy takes the policy's action for the joint state, a block without one holds
(the paper's arbitrary initialisation θ₀), a done block stays. The rollout ends

- with ``success`` when every block is done (its ``success_rate``: the share of
  blocks home);
- with ``failure`` / ``horizon`` after ``horizon`` ticks, where
  ``horizon = HORIZON_PER_FREE_CELL × (free cells of the map) × (ticks to cross a
  cell)`` — twice the time it takes to cross every free cell once: 2 × free cells
  in the cells model, 2 × free cells × 15 in the pixel model (30 px at 2 px a tick);
- with ``failure`` / ``loop`` as soon as a joint state repeats. The policies are
  deterministic, so from there the rollout would cycle until its horizon; the
  computation stops, and the metrics count the whole trajectory up to the horizon
  (:func:`bibr_tui.world.episode.compute_metrics` with ``loop_start``).

The horizon bounds a wandering rollout to a length no participant would watch,
and is recorded in every rollout. That is the rule ``horizon_rule = "free_cells"``
(the default); ``"longest_demonstration"`` makes it the tick count of the round's
longest complete demonstration, so a failed rollout is about as long as the
demonstrations, as the paper's learned steps say its were (docs/model.md, "The
rollout horizon").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from bibr_tui.world.episode import Episode, EpisodeRecorder
from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import Positions, World, as_world

Policy = Callable[[Positions], str]

HORIZON_PER_FREE_CELL = 2
#: how a rollout's horizon is set (module docstring)
HORIZON_RULES = ("free_cells", "longest_demonstration")


def follow_policy(world: World, agent: int, policy: Policy | None, positions: Positions) -> str | None:
    """What block ``agent`` does this tick when the person is not driving it: its policy's action for
    the joint state; ``None`` (it holds still) without a policy (θ₀ = hold, §III-B) or once it is done.

    The one rule for the other block of a BIBR demonstration, both blocks of a rollout and the blocks
    the scripted demonstrator plans around."""
    if policy is None:
        return None
    boxes = world.goal_boxes
    if boxes is not None:  # World.done of a pixel block, inline (asked a tick per block, and in the look-ahead)
        (x, y), (x0, y0, x1, y1) = positions[agent], boxes[agent]
        return None if x0 <= x <= x1 and y0 <= y <= y1 else policy(positions)
    return None if world.done(agent, positions[agent]) else policy(positions)


def horizon_for(world: World | GridMap, per_free_cell: int = HORIZON_PER_FREE_CELL) -> int:
    w = as_world(world)
    return per_free_cell * len(w.map.free) * w.motion.ticks_per_cell


def horizon_by_rule(world: World | GridMap, rule: str, *, per_free_cell: int = HORIZON_PER_FREE_CELL,
                    demonstrations: Sequence[Episode] = ()) -> int:
    """The horizon of a round's rollout under ``rule`` (:data:`HORIZON_RULES`): :func:`horizon_for`, or
    the tick count of the longest of the round's complete ``demonstrations``."""
    if rule == "free_cells":
        return horizon_for(world, per_free_cell)
    if rule == "longest_demonstration":
        lengths = [len(e.ticks) for e in demonstrations if e.status == "complete"]
        if not lengths:
            raise ValueError("horizon_rule longest_demonstration needs a complete demonstration")
        return max(1, max(lengths))
    raise ValueError(f"unknown horizon_rule {rule!r} (known: {', '.join(HORIZON_RULES)})")


def rollout(world: World | GridMap, policies: tuple[Policy | None, ...], *,
            horizon: int | None = None, tick_ms: float = 0.0,
            controllers: tuple[str, ...] | None = None, bump_count: str = "tick") -> Episode:
    """Roll every block's policy out from the starts (``None`` = hold still), one per block.

    ``t_ms`` of tick ``k`` is ``k * tick_ms``: the schedule at which the UI
    animates it, not a measured time.
    """
    w = as_world(world)
    if horizon is None:
        horizon = horizon_for(w)
    if len(policies) != w.n_blocks:
        raise ValueError(f"{len(policies)} policies for the {w.n_blocks} blocks of map {w.name!r}")
    rec = EpisodeRecorder(w, "rollout", bump_count=bump_count)
    seen = {rec.positions: 0}
    if controllers is None:
        controllers = tuple("policy" if p is not None else "hold" for p in policies)  # type: ignore[assignment]
    end = "horizon"
    loop_start = None
    two = len(policies) == 2
    while len(rec.ticks) < horizon:
        pos = rec.positions
        if two:  # unrolled: a tick of every rollout of a two-block game
            actions = (follow_policy(w, 0, policies[0], pos), follow_policy(w, 1, policies[1], pos))
        else:
            actions = tuple(follow_policy(w, i, p, pos) for i, p in enumerate(policies))
        rec.tick(actions, controllers, len(rec.ticks) * tick_ms)  # type: ignore[arg-type]
        if rec.all_done:
            end = "success"
            break
        k = seen.get(rec.positions)
        if k is not None:
            end = "loop"
            loop_start = k
            break
        seen[rec.positions] = len(rec.ticks)
    return rec.finish("success" if end == "success" else "failure", horizon=horizon, end_reason=end,
                      loop_start=loop_start)
