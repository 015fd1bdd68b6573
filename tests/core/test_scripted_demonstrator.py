"""The scripted demonstrator (learning/demonstrator.py) on hand-made maps whose answers are known.

Its promises (module and class docstrings): a best response — fewest steps, then fewest turns,
then fewest bumps and collisions, ties broken by a seeded draw; in BIBR it follows its plan while
the world does what the plan expects and plans again from the current state otherwise; in the pixel
world it plans in cells and turns a block when it is centred in its cell (the middle of the turning
window), pressing each key at the tick it is due.
"""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import PixelDemonstrator, ScriptedDemonstrator, plan_best_response
from bibr_tui.world.motion import make_world
from builders import LANES
from helpers import world

# Agent 0 (A) goes right two cells, then down two cells, to a; agent 1 (B) has its own lane.
ELL = world(
    "#######",
    "#A..###",
    "###.###",
    "###a###",
    "#b...B#",
    "#######",
)
# agent 0 must go round the wall in the middle, above or below: a mirror image, a true tie
PILLAR = world(
    "#######",
    "#.....#",
    "#A.#.a#",
    "#.....#",
    "#######",
    "#b...B#",
    "#######",
)
# a room for agent 0 alone (agent 1 has a lane below the wall)
ROOM = world(
    "#######",
    "#A....#",
    "#.....#",
    "#....a#",
    "#######",
    "#b...B#",
    "#######",
)


def drive(w, demo, agent, others=(None, None), max_ticks=200):
    """Press the demonstrator's headings tick by tick (the other block by ``others``); returns the
    heading latched at each tick, until the demonstrated block is done."""
    pos = w.starts
    current = [None, None]
    out = []
    for _ in range(max_ticks):
        if w.done(agent, pos[agent]):
            return out, pos
        h = demo.headings(pos, (current[0], current[1]))
        if h[agent] is not None:
            current[agent] = h[agent]
        acts = [None, None]
        acts[agent] = current[agent]
        other = 1 - agent
        if others[other] is not None and not w.done(other, pos[other]):
            acts[other] = others[other](pos)
        out.append(current[agent])
        pos = w.step(pos, (acts[0], acts[1])).positions
    raise AssertionError("the demonstrated block never arrived")


@pytest.mark.parametrize("model", ["cells", "pixels"])
def test_the_demonstrator_takes_the_shortest_way_and_turns_in_the_middle_of_the_window(model):
    """Cells: right, right, down, down. Pixels: the block starts centred at x = 36 and is centred in
    the corner cell (1,3) at x = 3·30 + 6 = 96 after 30 ticks; it turns there, then goes down from
    y = 36 until it lies inside the goal cell (3,3), y >= 90: 27 ticks."""
    w = make_world(ELL, model)
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    assert isinstance(demo, PixelDemonstrator) is (model == "pixels")
    headings, pos = drive(w, demo, 0)
    if model == "cells":
        assert headings == ["right", "right", "down", "down"]
    else:
        assert headings == ["right"] * 30 + ["down"] * 27
        assert pos[0] == (96, 90)


@pytest.mark.parametrize("model", ["cells", "pixels"])
def test_a_bibr_demonstration_against_a_policy_follows_one_plan(model):
    """Round 2 of BIBR on the lanes map: agent 1 demonstrated, agent 0 driven by "always right". The
    world does what the plan expects: no replanning (cells), and agent 1 goes straight home."""
    w = make_world(LANES, model)
    right = lambda pos: "right"  # noqa: E731
    demo = ScriptedDemonstrator(w, [1], (right, None), seed=0)
    headings, pos = drive(w, demo, 1, others=(right, None))
    n = 4 if model == "cells" else 57
    assert headings == ["left"] * n
    assert w.done(0, pos[0]) and w.done(1, pos[1])
    if model == "cells":
        assert demo.replans == 0


def test_the_cells_demonstrator_plans_again_when_the_world_does_not_do_what_it_expected():
    right = lambda pos: "right"  # noqa: E731
    demo = ScriptedDemonstrator(LANES, [1], (right, None), seed=0)
    start = LANES.starts
    assert demo.headings(start, (None, None)) == (None, "left")
    assert demo.replans == 0
    # the plan expects ((1,2),(2,4)) now; the block is somewhere else (it was held up)
    assert demo.headings(((1, 2), (2, 5)), (None, "left")) == (None, "left")
    assert demo.replans == 1
    assert demo.headings(((1, 3), (2, 4)), (None, "left")) == (None, "left")
    assert demo.replans == 1, "back on the new plan"
    assert demo.headings(((1, 4), (2, 4)), (None, "left")) == (None, "left")
    assert demo.replans == 2, "held up again: a second new plan"


def test_ties_between_equally_good_ways_are_broken_by_the_seed():
    """PILLAR: up, right x4, down or its mirror image down, right x4, up: 6 steps and 2 turns each, the
    turns at the same ticks. Different seeds take both; the same seed always the same."""
    firsts = {}
    for seed in range(20):
        plans = [plan_best_response(PILLAR, PILLAR.starts, [0], (None, None), seed=seed) for _ in range(2)]
        assert plans[0] == plans[1]
        heads = [a[0] for a in plans[0]]
        assert heads in (["up"] + ["right"] * 4 + ["down"], ["down"] + ["right"] * 4 + ["up"])
        firsts[seed] = heads[0]
        demo = ScriptedDemonstrator(PILLAR, [0], (None, None), seed=seed)
        assert demo.headings(PILLAR.starts)[0] == firsts[seed], "the demonstrator uses its seed"
    assert set(firsts.values()) == {"up", "down"}


def test_among_equally_short_ways_the_one_with_fewer_turns_wins():
    """ROOM: right x4 then down x2 (one turn) beats every staircase of the same 6 steps."""
    for seed in range(5):
        plan = plan_best_response(ROOM, ROOM.starts, [0], (None, None), seed=seed)
        heads = [a[0] for a in plan]
        assert len(heads) == 6 and sum(a != b for a, b in zip(heads, heads[1:])) == 1


def test_a_plan_from_a_moving_block_keeps_its_heading_when_that_costs_no_turn():
    """ROOM, already heading right (resp. down) at (1,1): right x4 then down x2 (resp. down x2 then
    right x4) is one turn, the other way round two."""
    for seed in range(12):
        for heading, plan_0 in (("down", ["down"] * 2 + ["right"] * 4), ("right", ["right"] * 4 + ["down"] * 2)):
            plan = plan_best_response(ROOM, ROOM.starts, [0], (None, None), headings=(heading, None), seed=seed)
            assert [a[0] for a in plan] == plan_0
            demo = ScriptedDemonstrator(ROOM, [0], (None, None), seed=seed)
            assert demo.headings(ROOM.starts, (heading, None))[0] == heading
            demo = ScriptedDemonstrator(ROOM, [0], (None, None), seed=seed)
            assert demo.intents(ROOM.starts, (heading, None))[0].heading == heading


def test_intents_of_the_cells_demonstrator_are_due_now_and_planned():
    demo = ScriptedDemonstrator(ELL, [0], (None, None), seed=0)
    it0, it1 = demo.intents(ELL.starts)
    assert it1 is None and (it0.heading, it0.due, it0.planned) == ("right", 0, True)


def test_pixel_intents_say_when_a_turn_is_due():
    """At x = 80 in the corner cell's row, heading right, the turn down into column 3 is due when the
    block is centred at x = 96: (96 − 80) / 2 = 8 ticks ahead; noiseless presses keep right till then."""
    w = make_world(ELL, "pixels")
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    pos = ((82, 36), w.starts[1])
    it = demo.intents(pos, ("right", None))[0]
    assert (it.heading, it.due, it.planned) == ("down", 7, True)
    assert demo.headings(pos, ("right", None)) == ("right", None)
    assert demo.headings(((96, 36), w.starts[1]), ("right", None)) == ("down", None)


# agent 1 (B) stands on agent 0's straight way to its goal: holding there (BIBR round 1, θ0), it
# must be gone round through row 2 — down, right x4, up (6 ticks, 2 turns)
BLOCKER = world(
    "#######",
    "#A.B.a#",
    "#.....#",
    "#b#####",
    "#######",
)


def test_a_bibr_best_response_goes_round_a_holding_block_that_joint_play_would_move():
    w = make_world(BLOCKER, "cells")
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    headings, pos = drive(w, demo, 0)
    assert headings == ["down"] + ["right"] * 4 + ["up"]
    assert pos[1] == BLOCKER.starts[1], "the other block held still"
    # in joint play both blocks are the person's: the left one may go straight while B steps aside
    joint = ScriptedDemonstrator(BLOCKER, [0, 1], (None, None), seed=0)
    assert joint.headings(BLOCKER.starts)[0] == "right"


def test_joint_ties_are_broken_by_the_seed_too():
    """PILLAR in joint play (JointValues.best_headings): among the joint actions that keep the cost-to-go
    optimal, the fewest turns *this tick* (none, before the first key), then a seeded draw. From the
    start up, down and right (round the pillar one cell later) are all on a 6-step way: seeds take
    all three — unlike the BIBR plan above, which counts the turns of the whole way."""
    firsts = {ScriptedDemonstrator(PILLAR, [0, 1], (None, None), seed=s).headings(PILLAR.starts)[0]
              for s in range(20)}
    assert firsts == {"up", "down", "right"}
    again = [ScriptedDemonstrator(PILLAR, [0, 1], (None, None), seed=3).headings(PILLAR.starts) for _ in range(2)]
    assert again[0] == again[1]


def test_the_default_seed_is_zero():
    assert ScriptedDemonstrator(PILLAR, [0], (None, None)).headings(PILLAR.starts) == \
        ScriptedDemonstrator(PILLAR, [0], (None, None), seed=0).headings(PILLAR.starts)
    first = {s: ScriptedDemonstrator(PILLAR, [0], (None, None), seed=s).headings(PILLAR.starts)[0] for s in (0, 1)}
    assert first[0] != first[1], "seeds 0 and 1 differ here (see the tie test), so the default is seed 0"


# Agent 1's goal b lies on agent 0's straight way along row 1, with a pocket below it (2,4). Parked
# on b, agent 1 leaves agent 0 only the detour down the left side, along row 4 and up the right side.
POCKET = world(
    "#########",
    "#A..b..a#",
    "#.##.##.#",
    "#.#####.#",
    "#...B...#",
    "#########",
)
# the same with the roles of the two agents swapped
POCKET_SWAPPED = world(
    "#########",
    "#B..a..b#",
    "#.##.##.#",
    "#.#####.#",
    "#...A...#",
    "#########",
)


@pytest.mark.parametrize("grid, parked, corner", [
    (POCKET, ((1, 1), (1, 4)), ((1, 7), (2, 1))),
    (POCKET_SWAPPED, ((1, 4), (1, 1)), ((2, 1), (1, 7))),
])
def test_the_joint_cost_to_go_table_follows_the_real_rules_on_a_map_where_parking_matters(grid, parked, corner):
    """JointValues on POCKET (and with the agents' roles swapped), checked against the rules of a tick
    (world.step) and two values by hand:

    - ``parked``: one block done on its goal in the middle of row 1, the other at its start: a done
      block stays, so the other takes the detour, 3 down + 6 along + 3 up = 12 steps (had the done
      block stepped into the pocket, 10);
    - ``corner``: one block done at the end of row 1, the other at (2,1): up through (1,1) — the map's
      first free cell — and right to its goal, 4 steps.

    And for every joint state, its value is the least over the joint actions of (blocks not done) +
    the successor's value, with successors from world.step (the Bellman equation of the real rules)."""
    import itertools
    import math

    from bibr_tui.learning.demonstrator import JointValues
    from bibr_tui.world.dynamics import ACTIONS, step

    jv = JointValues(grid)
    assert jv.value(parked) == 12
    assert jv.value(corner) == 4
    assert jv.value(grid.goals) == 0
    for s in itertools.permutations(grid.free_cells, 2):
        if s == grid.goals:
            continue
        c = sum(1 for i in (0, 1) if s[i] != grid.goals[i])
        choices = [ACTIONS if s[i] != grid.goals[i] else (None,) for i in (0, 1)]
        succ = [step(grid, s, (a0, a1)).positions for a0 in choices[0] for a1 in choices[1]]
        best = min((c + jv.value(t) for t in succ if t != s), default=math.inf)
        assert jv.value(s) == best, s
