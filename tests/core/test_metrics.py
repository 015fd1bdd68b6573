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


# --- the replay's counters at every tick (episode.metrics_by_tick) -----------------------------------

def test_the_counters_after_each_tick_start_at_zero_and_follow_the_metric_definitions():
    """A hand-made record on builders.OPEN (cells model; agent 0 starts at (1,1), its goal a is (3,5);
    agent 1 starts at (1,5), its goal b is (3,1)), three ticks, flags written by hand from the rules:

    - tick 0: right / left, both move ((1,2) and (1,4)): one step each, nothing else;
    - tick 1: up / left: agent 0 runs into the wall above (1,2), a bump; agent 1 moves to (1,3);
      agent 0's up after right is a turn, agent 1 keeps its heading;
    - tick 2: right / left from (1,2) and (1,3): a swap, both refused by the other, a collision each;
      agent 0's right after up is its second turn;
    - tick 3: right / none from the same places: agent 0 runs into agent 1, which stays: a collision
      for agent 0 only (right after right: no turn).

    docs/model.md / the episode module: steps = ticks at whose start the agent was not done (neither
    ever is here), turns = a non-null action differing from the previous one, bumps = wall, collisions
    = the other block. The list holds the counters after 0, 1, 2, 3 and 4 ticks."""
    from bibr_tui.world.episode import Metrics, Tick, metrics_by_tick

    hh = ("human", "human")
    ticks = [
        Tick(0.0, ((1, 1), (1, 5)), ("right", "left"), hh, (False, False), (False, False)),
        Tick(100.0, ((1, 2), (1, 4)), ("up", "left"), hh, (True, False), (False, False)),
        Tick(200.0, ((1, 2), (1, 3)), ("right", "left"), hh, (False, False), (True, True)),
        Tick(300.0, ((1, 2), (1, 3)), ("right", None), hh, (False, False), (True, False)),
    ]
    assert metrics_by_tick(OPEN, ticks) == [
        Metrics(steps=(0, 0), turns=(0, 0), bumps=(0, 0), collisions=(0, 0)),
        Metrics(steps=(1, 1), turns=(0, 0), bumps=(0, 0), collisions=(0, 0)),
        Metrics(steps=(2, 2), turns=(1, 0), bumps=(1, 0), collisions=(0, 0)),
        Metrics(steps=(3, 3), turns=(2, 0), bumps=(1, 0), collisions=(1, 1)),
        Metrics(steps=(4, 4), turns=(2, 0), bumps=(1, 0), collisions=(2, 1)),
    ]
    assert metrics_by_tick(OPEN, []) == [Metrics((0, 0), (0, 0), (0, 0), (0, 0))], "no tick: the zero counters"
    # pixels: agent 0's goal a = cell (3,5) holds the block for x in 150..162, y in 90..102. From
    # (148, 96) one 2 px move right puts it at (150, 96), done: tick 1 starts with it done, no step.
    # Agent 1 holds at its centred start (36, 36) (not done) and steps both ticks.
    pixels = make_world(OPEN, "pixels")
    ticks = [
        Tick(0.0, ((148, 96), (36, 36)), ("right", None), ("human", "hold"), (False, False), (False, False)),
        Tick(20.0, ((150, 96), (36, 36)), (None, None), ("done", "hold"), (False, False), (False, False)),
    ]
    assert [m.steps for m in metrics_by_tick(pixels, ticks)] == [(0, 0), (1, 1), (1, 2)]


# --- a rollout ended by a loop, measured to its horizon (episode.compute_metrics) ---------------------

def _looping_rollout():
    """A hand-made rollout on builders.OPEN (cells), 4 recorded ticks, whose final positions repeat
    those at the start of tick 1 (loop_start = 1, a cycle of 3 ticks). Agent 0 (goal (3,5)) from (1,1):

    - t0: right -> (1,2); agent 1 (goal (3,1)), at its start (1,5), pushes up into the wall: a bump,
      the only tick in which agent 1 acts;
    - t1: up into the wall above (1,2): a bump, stays at (1,2);
    - t2: down -> (2,2);
    - t3: up -> (1,2): the positions at the start of t1 again ((1,2), (1,5)).
    """
    from bibr_tui.world.episode import Tick

    pp, ph = ("policy", "policy"), ("policy", "hold")
    return [
        Tick(0.0, ((1, 1), (1, 5)), ("right", "up"), pp, (False, True), (False, False)),
        Tick(20.0, ((1, 2), (1, 5)), ("up", None), ph, (True, False), (False, False)),
        Tick(40.0, ((1, 2), (1, 5)), ("down", None), ph, (False, False), (False, False)),
        Tick(60.0, ((2, 2), (1, 5)), ("up", None), ph, (False, False), (False, False)),
    ]


def test_a_loop_repeats_its_cycle_from_loop_start_in_order_up_to_the_horizon():
    """docs/model.md / data-format.md: ticks loop_start ... end repeat, in order, until the horizon.
    Horizon 8: the counted ticks are t0 t1 t2 t3, then the cycle t1 t2 t3 and t1 again:
    agent 0's actions R U D U | U D U U -> turns R>U, U>D, D>U, U>D, D>U = 5; its bumps are the three
    t1s = 3. Agent 1 acts only in t0 (up, a bump): 1 bump, no turn, and t0 is never repeated.
    Neither block reaches its goal: 8 steps each.
    (A cycle walked backwards, t1 t0 t3 t1, would count agent 1's bump twice; one started at the
    wrong place, t3 t1 t2 t3, would count agent 0's bumps as 2.)"""
    from bibr_tui.world.episode import Metrics, compute_metrics

    m = compute_metrics(OPEN, _looping_rollout(), horizon=8, loop_start=1)
    assert m == Metrics(steps=(8, 8), turns=(5, 0), bumps=(3, 1), collisions=(0, 0))


def test_loop_start_is_only_read_when_the_record_is_shorter_than_its_horizon():
    """A record that already has its horizon's ticks (4 of 4) is measured as recorded, whatever its
    loop_start says (nothing is to be repeated): R U D U -> 3 turns for agent 0; bumps t1 (agent 0) and
    t0 (agent 1); 4 steps each. Its loop_start is not used, so not checked either (an out-of-range one
    is an error only when the cycle would be repeated: tests/core/test_metrics.py)."""
    from bibr_tui.world.episode import Metrics, compute_metrics

    expected = Metrics(steps=(4, 4), turns=(3, 0), bumps=(1, 1), collisions=(0, 0))
    assert compute_metrics(OPEN, _looping_rollout(), horizon=4, loop_start=1) == expected
    assert compute_metrics(OPEN, _looping_rollout(), horizon=4, loop_start=4) == expected
