"""Rollouts (paper §V-C; docs/model.md "Rollouts"), in both motion models.

Expected numbers come from the documentation and the map, not from the code: the horizon is
``2 × (free cells) × (ticks to cross a cell)`` with 1 tick a cell in the cells model and 30 px / 2 px =
15 in the pixel model; a rollout that ends on a repeated state is measured as if it had run to the
horizon, the cycle repeating.
"""

from __future__ import annotations

import pytest

from bibr_tui.learning.rollout import horizon_for, rollout
from bibr_tui.world.episode import check_replay
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from builders import OPEN

W = OPEN
#: counted by hand: three rows of five floor cells
W_FREE_CELLS = 15
TICKS_PER_CELL = {"cells": 1, "pixels": 15}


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
    # agent 0: down, right x4, down (2 turns); agent 1: left x4, down x2 (1 turn); a success is
    # measured as it ran, not to the horizon
    assert len(ep.ticks) == 6 and ep.loop_start is None
    assert ep.metrics.steps == (6, 6) and ep.metrics.turns == (2, 1)
    assert ep.metrics.bumps == (0, 0) and ep.metrics.collisions == (0, 0)


def test_one_agent_done_the_other_holding_is_half_a_success():
    go0 = lambda pos: "down" if pos[0][0] < 3 else "right"  # noqa: E731
    ep = rollout(W, (go0, None))
    assert ep.status == "failure" and ep.end_reason == "loop"
    assert ep.to_json(W)["success_rate"] == 0.5


def test_the_horizon_ends_a_rollout_and_is_recorded():
    ep = rollout(W, (lambda pos: "right", None), horizon=3)
    # agent 0 walks right for 3 ticks without repeating a state
    assert ep.end_reason == "horizon" and len(ep.ticks) == 3 and ep.to_json(W)["horizon"] == 3
    assert ep.status == "failure" and ep.loop_start is None


@pytest.mark.parametrize("motion, expected", [("cells", 2 * W_FREE_CELLS * 1), ("pixels", 2 * W_FREE_CELLS * 15)])
def test_the_horizon_is_twice_the_free_cells_times_the_ticks_to_cross_one(motion, expected):
    assert expected == {"cells": 30, "pixels": 450}[motion]
    w = make_world(W, motion)
    ep = rollout(w, (None, None))
    assert ep.horizon == expected and ep.to_json(w)["horizon"] == expected


def test_the_documented_horizon_of_the_symmetric_map():
    """docs/model.md: 1,560 ticks (31.2 s at 20 ms) on symmetric in the pixel model; it has 52 free cells."""
    sym = resolve_map("symmetric")
    assert horizon_for(make_world(sym, "pixels")) == 1560
    assert 1560 * 20 / 1000 == 31.2
    assert horizon_for(make_world(sym, "cells")) == horizon_for(sym) == 104


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_a_looping_rollout_is_measured_to_the_horizon(motion):
    """Two holding blocks repeat at once: every tick to the horizon is a step of each (neither arrives)."""
    w = make_world(W, motion)
    h = 2 * W_FREE_CELLS * TICKS_PER_CELL[motion]
    ep = rollout(w, (None, None))
    assert ep.end_reason == "loop" and ep.loop_start == 0 and len(ep.ticks) == 1
    assert ep.metrics.steps == (h, h)
    assert ep.metrics.turns == (0, 0) and ep.metrics.bumps == (0, 0) and ep.metrics.collisions == (0, 0)
    assert check_replay(w, ep) == []


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_a_cycle_after_a_prefix_repeats_to_the_horizon(motion):
    """Agent 0 goes right twice, then left, right, left, ... between its 2nd and 3rd position; agent 1
    holds. The state after tick 3 repeats the one after tick 1: loop_start = 1, 3 ticks recorded. To
    the horizon h the actions are R, R, L, R, L, ...: a turn at every tick from the third on."""
    w = make_world(W, motion)
    h = 2 * W_FREE_CELLS * TICKS_PER_CELL[motion]
    first = w.starts[0]
    second = (first[0], first[1] + 1) if motion == "cells" else (first[0] + 2, first[1])
    policy = lambda pos: "right" if pos[0] in (first, second) else "left"  # noqa: E731
    ep = rollout(w, (policy, None))
    assert ep.end_reason == "loop" and ep.loop_start == 1 and len(ep.ticks) == 3
    assert [t.actions[0] for t in ep.ticks] == ["right", "right", "left"]
    assert ep.metrics.steps == (h, h)
    assert ep.metrics.turns == (h - 2, 0)
    assert ep.metrics.bumps == (0, 0)
    assert check_replay(w, ep) == []


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_bumping_for_ever_is_counted_to_the_horizon(motion):
    """Agent 0 pushes up: in cells it is at the wall at once; in pixels it first moves 6 px (start
    offset 6 px, 2 px a tick) to lie flush with the wall, 3 ticks, then bumps. The state then repeats:
    every further tick to the horizon is a bump."""
    w = make_world(W, motion)
    h = 2 * W_FREE_CELLS * TICKS_PER_CELL[motion]
    moves = 0 if motion == "cells" else 3
    ep = rollout(w, (lambda pos: "up", None))
    assert ep.end_reason == "loop"
    assert len(ep.ticks) == moves + 1 and ep.loop_start == moves
    assert ep.metrics.bumps == (h - moves, 0)
    assert ep.metrics.turns == (0, 0) and ep.metrics.steps == (h, h)


def test_rollout_ticks_are_on_the_animation_schedule():
    ep = rollout(W, (lambda pos: "right", None), horizon=3, tick_ms=20.0)
    assert [t.t_ms for t in ep.ticks] == [0.0, 20.0, 40.0]
    assert [t.controllers for t in ep.ticks] == [("policy", "hold")] * 3
    # without a tick period the schedule is 0 for every tick (the signature's default)
    assert [t.t_ms for t in rollout(W, (None, lambda pos: "left"), horizon=2).ticks] == [0.0, 0.0]
    assert [t.controllers for t in rollout(W, (None, lambda pos: "left"), horizon=2).ticks] == [("hold", "policy")] * 2


@pytest.mark.parametrize("map_name", ["pilot", "symmetric", "asymmetric"])
@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_a_round_s_rollout_is_the_same_with_the_fast_fit(map_name, motion):
    """Issue 27 item 4: a round's rollout, tick for tick, whether its forests come from the fast fit
    (:func:`~bibr_tui.learning.forest.fast_forest`) or from scikit-learn's ``fit``, and both as the
    rollout that calls ``predict`` every step."""
    import numpy as np
    from sklearn.ensemble import RandomForestClassifier

    from bibr_tui.learning.policy import ACTION_INDEX, ForestPolicy, features, fit_policy
    from bibr_tui.world.dynamics import ACTIONS
    from builders import round_ready_game

    g = round_ready_game(map_name, 2, motion)
    fast, slow, naive = [], [], []
    for agent in (0, 1):
        X, y = g.training_rows(agent)
        rs = g.forest_seed(1, agent)
        fast.append(fit_policy(X, y, random_state=rs))
        forest = RandomForestClassifier(n_estimators=10, random_state=rs).fit(
            np.asarray(X, dtype=np.int64), np.asarray([ACTION_INDEX[a] for a in y], dtype=np.int64))
        slow.append(ForestPolicy(forest))
        naive.append(lambda pos, f=forest: ACTIONS[int(f.predict([features(pos)])[0])])
    episodes = [rollout(g.world, tuple(p), tick_ms=g.tick_ms).to_json(g.world) for p in (fast, slow, naive)]
    assert episodes[0] == episodes[1] == episodes[2]
    assert len(episodes[0]["ticks"]) > 1
