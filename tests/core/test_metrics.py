"""Metric definitions (paper §V-A, Table I) on hand-made episodes."""

from __future__ import annotations

from dataclasses import replace

import pytest

from bibr_tui.world.episode import EpisodeRecorder, Metrics, check_replay, compute_metrics
from bibr_tui.world.motion import make_world
from builders import OPEN

W = OPEN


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


def centred(motion, cell):
    """Documented geometry: a cell's position is the cell (cells model) or the top-left pixel of an
    18 px block centred in the 30 px cell, offset 6 px (pixel model)."""
    return cell if motion == "cells" else (30 * cell[1] + 6, 30 * cell[0] + 6)


@pytest.mark.parametrize("motion", ["cells", "pixels"])
@pytest.mark.parametrize("on_goal, rate", [((False, False), 0), ((True, False), 0.5), ((False, True), 0.5),
                                           ((True, True), 1)])
def test_rollout_success_rate_is_0_half_or_1(motion, on_goal, rate):
    """Table I: 0, 0.5 or 1 if no agent, one or both arrive; success only when both do."""
    w = make_world(W, motion)
    goals, away = ((3, 5), (3, 1)), ((2, 2), (2, 4))
    start = tuple(centred(motion, goals[i] if on_goal[i] else away[i]) for i in (0, 1))
    rec = EpisodeRecorder(w, "rollout", start)  # type: ignore[arg-type]
    rec.tick((None, None), ("policy", "policy"), 0)
    ep = rec.finish("success" if all(on_goal) else "failure", horizon=10, end_reason="loop")
    d = ep.to_json(w)
    assert d["success_rate"] == rate
    assert d["success"] is all(on_goal)
    assert ep.success_flags(w) == on_goal


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_a_block_that_ends_its_rollout_beside_its_goal_has_not_arrived(motion):
    w = make_world(W, motion)
    beside = (3, 4)  # next to agent 0's goal (3, 5)
    rec = EpisodeRecorder(w, "rollout", (centred(motion, beside), centred(motion, (3, 1))))
    rec.tick((None, None), ("hold", "hold"), 0)
    d = rec.finish("failure", horizon=10, end_reason="loop").to_json(w)
    assert d["success_rate"] == 0.5 and d["success"] is False


def test_pixel_metrics_count_ticks_turns_bumps_and_collisions():
    """Pixel model, by hand: agent 0 centred in (1,1) at (36, 36) presses up 5 ticks (moves to y = 30
    in 3, flush with the wall, then bumps twice), then right 2 ticks (a turn). Agent 1, centred in
    (1,5) at (156, 36), runs left: 5 moves from 156 to 146, then 2 more to 142. Every tick is a step."""
    w = make_world(W, "pixels")
    rec = EpisodeRecorder(w, "demonstration", ((36, 36), (156, 36)))
    for k in range(7):
        rec.tick(("up" if k < 5 else "right", "left"), ("human", "human"), 20 * k)
    ep = rec.finish("abandoned")
    assert ep.final_positions == ((40, 30), (142, 36))
    assert ep.metrics.steps == (7, 7) and ep.metrics.turns == (1, 0)
    assert ep.metrics.bumps == (2, 0) and ep.metrics.collisions == (0, 0)
    assert check_replay(w, ep) == []


def test_pixel_collisions_count_the_ticks_a_block_is_refused_by_the_other():
    """Agent 0 at x = 60 and agent 1 at x = 78 touch (18 px apart) in row 1 (y = 36): both pushing
    towards each other is refused for both every tick, a collision each; steps go on."""
    w = make_world(W, "pixels")
    rec = EpisodeRecorder(w, "demonstration", ((60, 36), (78, 36)))
    for k in range(3):
        rec.tick(("right", "left"), ("human", "human"), 20 * k)
    ep = rec.finish("abandoned")
    assert ep.final_positions == ((60, 36), (78, 36))
    assert ep.metrics.collisions == (3, 3) and ep.metrics.bumps == (0, 0) and ep.metrics.steps == (3, 3)


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_steps_stop_when_a_block_is_done(motion):
    """Agent 0 one move from its goal: cells, one tick right from (3,4); pixels, one 2 px tick from
    x = 148 (not inside the goal cell, which needs x >= 150) to 150. One step, then no more."""
    w = make_world(W, motion)
    p0 = (3, 4) if motion == "cells" else (148, 96)
    rec = EpisodeRecorder(w, "demonstration", (p0, centred(motion, (1, 1))))
    for k in range(4):
        rec.tick(("right", None), ("human", "human"), 20 * k)
    ep = rec.finish("abandoned")
    assert ep.metrics.steps == (1, 4)
    assert [t.controllers[0] for t in ep.ticks] == ["human", "done", "done", "done"]
    assert [t.actions[0] for t in ep.ticks] == ["right", None, None, None]


def test_loop_metrics_repeat_the_cycle_to_the_horizon():
    """compute_metrics with loop_start: ticks loop_start… repeat until the horizon. By hand: 3 recorded
    ticks (agent 0: right, down, up; agent 1 holding), loop_start 1 (the final positions are those at
    the start of tick 1), horizon 8: the counted ticks are t0 t1 t2 t1 t2 t1 t2 t1 -> actions
    R D U D U D U D: 7 turns, 8 steps each."""
    rec = EpisodeRecorder(W, "rollout", ((1, 2), (1, 5)))
    rec.tick(("right", None), ("policy", "hold"), 0)     # (1,2) -> (1,3)
    rec.tick(("down", None), ("policy", "hold"), 1)      # (1,3) -> (2,3)
    rec.tick(("up", None), ("policy", "hold"), 2)        # (2,3) -> (1,3): the positions at the start of tick 1
    ep = rec.finish("failure", horizon=8, end_reason="loop", loop_start=1)
    assert ep.metrics.steps == (8, 8)
    assert ep.metrics.turns == (7, 0)
    assert check_replay(W, ep) == []
    assert compute_metrics(W, ep.ticks) == Metrics((3, 3), (2, 0), (0, 0), (0, 0)), "without a loop: as recorded"
    # a horizon already reached: nothing is added
    assert compute_metrics(W, ep.ticks, horizon=3, loop_start=1).steps == (3, 3)
    with pytest.raises(ValueError, match="outside"):
        compute_metrics(W, ep.ticks, horizon=8, loop_start=3)


def test_check_replay_finds_a_tampered_record():
    ep = run([("right", None), ("right", None)], ((1, 1), (2, 5)))
    ep.ticks[1] = replace(ep.ticks[1], positions=((2, 2), (2, 5)))
    assert check_replay(W, ep)[0].startswith("tick 1: recorded positions")
