"""Learning and rollouts of three and four blocks (issue 26 item 3): one Random Forest per block on the
joint state (2N features), the exact fast policy, a rollout's success when every block is home and its
success rate the share of blocks home; loops and the horizon as for two blocks."""

from __future__ import annotations

import random

import pytest

from bibr_tui.learning.policy import ForestPolicy, features, fit_policy
from bibr_tui.learning.rollout import horizon_for, rollout
from bibr_tui.world import maps
from bibr_tui.world.episode import EpisodeRecorder, check_replay
from bibr_tui.world.motion import ACTIONS, make_world
from bibr_tui.world.paths import shortest_plan

_PLANS: dict = {}


def plan(w, i):
    """Block ``i``'s shortest plan on ``w`` (worked out once per map and motion)."""
    key = (w.sha256, w.motion.name, i)
    if key not in _PLANS:
        _PLANS[key] = shortest_plan(w, i)
    return _PLANS[key]


def sequential_demonstration(w, order):
    """Each block in ``order`` along its shortest plan alone while the others hold (on the bundled
    doorway maps this brings every block home: the others wait at their starts or goals)."""
    n = w.n_blocks
    rec = EpisodeRecorder(w, "demonstration")
    for i in order:
        for a in plan(w, i).headings:
            acts = [None] * n
            acts[i] = a
            rec.tick(tuple(acts), ("human",) * n, 20.0 * len(rec.ticks))
    return rec.finish("complete")


def training_rows(demos, agent):
    X, y = [], []
    for ep in demos:
        for t in ep.ticks:
            if t.actions[agent] is not None:
                X.append(features(t.positions))
                y.append(t.actions[agent])
    return X, y


def test_the_joint_features_of_four_blocks_are_their_eight_coordinates_in_block_order():
    pos = ((6, 6), (276, 6), (36, 36), (246, 36))
    assert features(pos) == [6, 6, 276, 6, 36, 36, 246, 36]
    assert features(pos, own=2) == [36, 36]


@pytest.mark.parametrize("name", ["quad-doorway", "trio-doorway"])
def test_each_block_s_forest_is_evaluated_exactly_on_the_joint_state(name):
    w = make_world(maps.resolve_map(name), "pixels")
    rng = random.Random(4)
    demos = [sequential_demonstration(w, rng.sample(range(w.n_blocks), w.n_blocks)) for _ in range(3)]
    assert all(check_replay(w, d) == [] and all(w.done(i, p) for i, p in enumerate(d.final_positions))
               for d in demos)
    every = w.all_positions()
    states = [t.positions for d in demos for t in d.ticks]
    states += [tuple(rng.choice(every) for _ in range(w.n_blocks)) for _ in range(300)]
    for agent in range(w.n_blocks):
        X, y = training_rows(demos, agent)
        assert len(X[0]) == 2 * w.n_blocks
        pol = fit_policy(X, y, random_state=agent)
        expected = [ACTIONS[int(k)] for k in pol.forest.predict([features(s) for s in states])]
        assert pol.predict_many(states) == expected


def test_a_rollout_of_four_learned_blocks_equals_the_one_by_sklearn_predict_per_step():
    w = make_world(maps.resolve_map("quad-doorway"), "pixels")
    demos = [sequential_demonstration(w, order) for order in ((0, 1, 2, 3), (3, 2, 1, 0), (1, 0, 3, 2))]
    pols = [fit_policy(*training_rows(demos, i), random_state=10 + i) for i in range(4)]
    fast = rollout(w, tuple(pols), tick_ms=20.0)

    def naive(forest):
        return lambda pos: ACTIONS[int(forest.predict([features(pos)])[0])]

    slow = rollout(w, tuple(naive(p.forest) for p in pols), tick_ms=20.0)
    assert [t.positions for t in fast.ticks] == [t.positions for t in slow.ticks]
    assert fast.to_json(w) == slow.to_json(w) and check_replay(w, fast) == []
    d = fast.to_json(w)
    home = [w.done(i, p) for i, p in enumerate(fast.final_positions)]
    assert d["success"] == all(home) and d["success_rate"] == sum(home) / 4
    assert d["horizon"] == horizon_for(w) == 2 * len(w.map.free) * 15


def _policy_of(demo, agent):
    """Block ``agent``'s recorded action in each joint state of ``demo`` (``None``: it holds)."""
    table = {t.positions: t.actions[agent] for t in demo.ticks}
    return lambda pos: table.get(pos)


def test_two_of_three_blocks_home_is_a_failure_at_a_success_rate_of_two_thirds_ended_by_the_loop():
    """A and B follow the demonstration (A first, then B); C has no policy and holds at its start: once
    A and B are home nothing moves, the joint state repeats, and the rollout ends on the loop."""
    w = make_world(maps.resolve_map("trio-doorway"), "pixels")
    demo = sequential_demonstration(w, (0, 1, 2))
    ep = rollout(w, (_policy_of(demo, 0), _policy_of(demo, 1), None))
    d = ep.to_json(w)
    assert (d["success"], d["success_rate"], d["end_reason"]) == (False, 2 / 3, "loop")
    assert ep.final_positions[2] == w.starts[2] and ep.ticks[0].controllers == ("policy", "policy", "hold")
    assert check_replay(w, ep) == []
    a_and_b = plan(w, 0).ticks + plan(w, 1).ticks
    assert len(ep.ticks) == a_and_b + 1, "the demonstration's ticks, then one still tick that repeats"
    assert ep.metrics.steps[2] == ep.horizon, "C's steps count the whole trajectory up to the horizon"


def test_every_block_home_is_a_success():
    w = make_world(maps.resolve_map("trio-cells"), "cells")
    rec = EpisodeRecorder(w, "demonstration")
    # C first (its way is clear with A and B at their starts), then A, then B; each on a path around
    # the blocks that stay (the cells model: a block fills its cell)
    for i, headings in ((2, ("up", "left", "left", "left", "down", "left")),
                        (0, ("right", "down", "down", "right", "right", "up", "up", "right")),
                        (1, ("right", "down", "right", "right", "right", "up"))):
        for a in headings:
            acts = [None, None, None]
            acts[i] = a
            rec.tick(tuple(acts), ("human",) * 3, 0.0)
    demo = rec.finish("complete")
    assert rec.all_done
    ep = rollout(w, tuple(_policy_of(demo, i) for i in range(3)))
    d = ep.to_json(w)
    assert (d["success"], d["success_rate"], d["end_reason"]) == (True, 1.0, "success")


def test_one_policy_per_block():
    w = make_world(maps.resolve_map("quad-doorway"), "cells")
    with pytest.raises(ValueError, match="2 policies for the 4 blocks of map 'quad-doorway'"):
        rollout(w, (None, None))


def test_a_round_of_four_forests_is_fitted_on_rows_of_eight_features():
    w = make_world(maps.resolve_map("quad-doorway"), "pixels")
    demos = [sequential_demonstration(w, (0, 1, 2, 3))]
    for i in range(4):
        pol = fit_policy(*training_rows(demos, i), random_state=i)
        assert isinstance(pol, ForestPolicy) and pol.forest.n_features_in_ == 8
