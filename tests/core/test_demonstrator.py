"""The scripted demonstrator: best responses of paper §IV-A."""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import NoBestResponse, plan_best_response
from bibr_tui.world.dynamics import step
from bibr_tui.world.maps import resolve_map
from helpers import world


def execute(w, plan, others=(None, None)):
    pos = w.starts
    for acts in plan:
        full = tuple(acts[i] if acts[i] is not None else (others[i](pos) if others[i] and pos[i] != w.goals[i] else None)
                     for i in (0, 1))
        pos = step(w, pos, full).positions
    return pos


@pytest.mark.parametrize("name", ["symmetric", "asymmetric", "pilot"])
def test_a_single_agent_best_response_against_a_holding_agent_is_a_shortest_path(name):
    w = resolve_map(name)
    for i in (0, 1):
        plan = plan_best_response(w, w.starts, [i], (None, None), seed=0)
        assert len(plan) == w.distances_to(w.goals[i])[w.starts[i]]
        assert execute(w, plan)[i] == w.goals[i]


def test_joint_plans_bring_both_agents_home_and_must_wait_at_the_symmetric_door():
    w = resolve_map("symmetric")
    plan = plan_best_response(w, w.starts, [0, 1], (None, None), seed=0)
    assert execute(w, plan) == w.goals
    shortest = w.distances_to(w.goals[0])[w.starts[0]]
    assert len(plan) > shortest, "mirror-image paths meet in the doorway: one agent must wait"


def test_the_same_seed_gives_the_same_plan():
    w = resolve_map("symmetric")
    a = plan_best_response(w, w.starts, [0, 1], (None, None), seed=5)
    b = plan_best_response(w, w.starts, [0, 1], (None, None), seed=5)
    assert a == b


RING = (
    "#######",
    "#A...a#",
    "#.###.#",
    "#b...B#",
    "#######",
)
# agent 1's fixed policy: up the right side, left along the top (agent 0's short way), down home
RING_POLICY_1 = {(3, 5): "up", (2, 5): "up", (1, 5): "left", (1, 4): "left", (1, 3): "left",
                 (1, 2): "left", (1, 1): "down", (2, 1): "down"}


def test_best_response_gives_way_to_the_other_agents_fixed_policy():
    w = world(*RING)
    other = lambda pos: RING_POLICY_1.get(pos[1], "up")  # noqa: E731
    naive = [("right", None)] * 4
    assert execute(w, naive, (None, other))[0] != w.goals[0], "the short way runs into agent 1"
    plan = plan_best_response(w, w.starts, [0], (None, other), seed=0)
    assert execute(w, plan, (None, other))[0] == w.goals[0]
    assert len(plan) > 4


def test_no_best_response_when_the_other_agent_blocks_for_good():
    w = world(
        "#######",
        "#A...a#",
        "###B###",
        "#b...##",
        "#######",
    )
    blocker = lambda pos: "up"  # noqa: E731  - steps into the corridor, then pushes the wall
    with pytest.raises(NoBestResponse):
        plan_best_response(w, w.starts, [0], (None, blocker), seed=0)


@pytest.mark.parametrize("name", ["symmetric", "asymmetric", "pilot"])
def test_the_joint_cost_to_go_table_obeys_the_bellman_equation_of_the_real_rules(name):
    """The vectorised transitions must be those of world.dynamics.step: check the table against it."""
    import itertools
    import math

    from bibr_tui.learning.demonstrator import JointValues
    from bibr_tui.world.dynamics import ACTIONS

    w = resolve_map(name)
    jv = JointValues.of(w)
    assert jv.value(w.goals) == 0
    states = [(a, b) for a, b in itertools.product(w.free_cells, repeat=2) if a != b]
    for s in states:  # every joint state of the map
        if s == w.goals:
            continue
        c = sum(1 for i in (0, 1) if s[i] != w.goals[i])
        choices = [ACTIONS if s[i] != w.goals[i] else (None,) for i in (0, 1)]
        succ = [step(w, s, (a0, a1)).positions for a0 in choices[0] for a1 in choices[1]]
        best = min((c + jv.value(t) for t in succ if t != s), default=math.inf)
        assert jv.value(s) == best, s
    plan = plan_best_response(w, w.starts, [0, 1], (None, None), seed=0)
    pos, cost = w.starts, 0
    for acts in plan:
        cost += sum(1 for i in (0, 1) if pos[i] != w.goals[i])
        pos = step(w, pos, acts).positions
    assert jv.value(w.starts) == cost, "the table and A* agree on the optimum"
