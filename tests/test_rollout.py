from __future__ import annotations

from bibr_tui.learning.rollout import HORIZON_PER_FREE_CELL, horizon_for, rollout
from bibr_tui.world.episode import check_replay
from helpers import world

W = world(
    "#######",
    "#A...B#",
    "#.....#",
    "#b...a#",
    "#######",
)


def scripted(plan):
    """A 'policy' that maps a state to an action from a dict, else a default."""
    return lambda pos: plan.get(pos, "up")


def test_two_holding_agents_loop_at_once():
    ep = rollout(W, (None, None))
    assert ep.status == "failure" and ep.end_reason == "loop" and len(ep.ticks) == 1


def test_policies_that_reach_both_goals_succeed():
    go0 = lambda pos: "down" if pos[0][0] == 1 or pos[0][1] == 5 else "right"  # noqa: E731  row 2, then down
    go1 = lambda pos: "left" if pos[1][1] > 1 else "down"  # noqa: E731  row 1, then down
    ep = rollout(W, (go0, go1))
    assert ep.status == "success" and ep.end_reason == "success"
    assert ep.final_positions == W.goals
    assert ep.to_json(W)["success_rate"] == 1
    assert check_replay(W, ep) == []


def test_one_agent_done_the_other_holding_is_half_a_success():
    go0 = lambda pos: "down" if pos[0][0] < 3 else "right"  # noqa: E731
    ep = rollout(W, (go0, None))
    assert ep.status == "failure" and ep.end_reason == "loop"
    assert ep.to_json(W)["success_rate"] == 0.5


def test_the_horizon_ends_a_rollout_and_is_recorded():
    ep = rollout(W, (lambda pos: "right", None), horizon=3)
    # agent 0 walks right for 3 ticks without repeating a state
    assert ep.end_reason == "horizon" and len(ep.ticks) == 3 and ep.to_json(W)["horizon"] == 3
    assert horizon_for(W) == HORIZON_PER_FREE_CELL * len(W.free)
