"""Metric definitions (paper §V-A, Table I) on hand-made episodes."""

from __future__ import annotations

from dataclasses import replace

from bibr_tui.world.episode import EpisodeRecorder, check_replay
from helpers import world

W = world(
    "#######",
    "#A...B#",
    "#.....#",
    "#b...a#",
    "#######",
)


def run(actions_seq, start=None):
    rec = EpisodeRecorder(W, "demonstration", start)
    for k, acts in enumerate(actions_seq):
        rec.tick(acts, ("human", "human"), 100 * k)
    return rec.finish("complete" if rec.all_done else "abandoned")


def test_steps_count_ticks_before_the_goal_is_reached():
    # agent 0 from (1,1) to its goal (3,5): right x4, down x2 = 6 ticks; agent 1 stands still
    seq = [("right", None)] * 4 + [("down", None)] * 2 + [(None, None)] * 3
    ep = run(seq, ((1, 1), (2, 2)))
    assert ep.final_positions[0] == (3, 5)
    assert ep.metrics.steps == (6, 9), "agent 1 never finished: every tick is a step"


def test_the_first_heading_is_not_a_turn_and_null_actions_do_not_break_a_heading():
    seq = [("right", None), (None, None), ("right", "left"), ("down", "left"), ("right", "down")]
    ep = run(seq, ((1, 1), (1, 5)))
    # agent 0: right, (null), right, down (turn), right (turn) = 2; agent 1: left, left, down (turn) = 1
    assert ep.metrics.turns == (2, 1)


def test_bumps_are_walls_collisions_are_the_other_agent():
    seq = [("up", "right"), ("right", "left"), ("right", "left")]
    ep = run(seq, ((1, 2), (1, 5)))
    # tick 1: both bump into the top/right wall; tick 2: 0 -> (1,3), 1 -> (1,4);
    # tick 3: swap attempt -> both collide
    assert ep.metrics.bumps == (1, 1)
    assert ep.metrics.collisions == (1, 1)
    assert check_replay(W, ep) == []


def test_rollout_success_rate_is_0_half_or_1():
    rec = EpisodeRecorder(W, "rollout", ((3, 4), (1, 1)))
    rec.tick(("right", None), ("policy", "hold"), 0)
    ep = rec.finish("failure", horizon=10, end_reason="loop")
    d = ep.to_json(W)
    assert d["success"] is False and d["success_rate"] == 0.5


def test_check_replay_finds_a_tampered_record():
    ep = run([("right", None), ("right", None)], ((1, 1), (2, 5)))
    ep.ticks[1] = replace(ep.ticks[1], positions=((2, 2), (2, 5)))
    assert check_replay(W, ep)[0].startswith("tick 1: recorded positions")
