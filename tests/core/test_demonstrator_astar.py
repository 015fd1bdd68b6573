"""Rules of the demonstrator's searches (learning/demonstrator.py): the A* best response
(``plan_best_response``) and the joint cost-to-go table (``JointValues``), on hand-made maps whose
answers are counted by hand below.

The cost of a plan (module docstring), compared lexicographically: (1) steps — per demonstrated agent,
the ticks before it is done; (2) turns — a demonstrated agent's heading changing from one tick to the
next (the first heading after ``None`` is no turn; a given starting heading counts); (3) bumps +
collisions of the demonstrated agents. ``plan_cost`` below counts them by replaying a plan with the
world's rules (``world.dynamics.step``), independently of the search.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from bibr_tui.learning.demonstrator import JointValues, NoBestResponse, plan_best_response
from bibr_tui.learning.rollout import follow_policy
from bibr_tui.world.dynamics import step
from bibr_tui.world.motion import as_world
from builders import LANES, OPEN
from helpers import world


def plan_cost(w, plan, demo, others=(None, None), headings=(None, None), pos=None):
    """(steps, turns, bumps) of ``plan`` replayed from ``pos`` (the starts), and where it ends."""
    pos = w.starts if pos is None else pos
    steps = turns = bumps = 0
    heading = list(headings)
    for acts in plan:
        full = tuple(acts[i] if i in demo else follow_policy(as_world(w), i, others[i], pos) for i in (0, 1))
        for i in demo:
            if pos[i] != w.goals[i]:
                steps += 1
                turns += heading[i] is not None and acts[i] != heading[i]
                heading[i] = acts[i]
        res = step(w, pos, full)
        bumps += sum(res.bumped[i] + res.blocked[i] for i in demo)
        pos = res.positions
    return (steps, turns, bumps), pos


# --- plan_best_response: the cost ----------------------------------------------------------------

@pytest.mark.parametrize("demo, expected", [([0], (6, 1, 0)), ([1], (6, 1, 0)), ([0, 1], (12, 2, 0))])
def test_a_best_response_takes_the_fewest_turns_among_the_shortest_ways(demo, expected):
    """OPEN (builders): A (1,1) → a (3,5) and B (1,5) → b (3,1) are each 2 rows and 4 columns away:
    6 moves, and a way that goes both down and sideways turns at least once; the L "down, down, then
    sideways along row 3" has one turn and misses the other (holding) block's start: (6, 1, 0).
    Joint: 6 + 6 = 12 steps and at least 1 + 1 turns; A right x4 along row 1 then down x2, B down x2
    then left x4 along row 3 never meet (B has left (1,5) at tick 1, A gets there at tick 4; A reaches
    row 3 at tick 6, when B is long gone to (3,1)): (12, 2, 0). A plan with more turns is not a best
    response, however short."""
    plan = plan_best_response(OPEN, OPEN.starts, demo, (None, None), seed=0)
    cost, end = plan_cost(OPEN, plan, demo)
    assert cost == expected
    assert all(end[i] == OPEN.goals[i] for i in demo)


# B waits for A in a 3 x 3 room: A (agent 0, not demonstrated) runs its fixed way
# (1,3) -> (2,3) -> (2,2) -> (3,2) -> (3,1) = a, through B's goal b (2,3) and the cell (2,2) before it.
ROOM3 = world(
    "#####",
    "#..A#",
    "#B.b#",
    "#a..#",
    "#####",
)
A_WAY = {(1, 3): "down", (2, 3): "left", (2, 2): "down", (3, 2): "left"}


def test_a_best_response_waits_by_stepping_aside_rather_than_bumping_when_the_turns_are_equal():
    """B (2,1), already heading right, to b (2,3), against A's fixed way (ROOM3). By the rules of a tick:

    - done by tick 3 is impossible: A is on b from tick 1 and leaves it only by moving left into (2,2),
      at tick 2 at the earliest; B cannot come from (2,2) while A goes there (a swap: both refused),
      and the other sides of b, (1,3) and (3,3), are 3 moves from B. So at least 4 steps.
    - 0 turns (right, right, ...): B is on (2,2) at tick 1 and swaps with A for ever. 1 turn (right^k
      then another direction for good): from (2,1) or (2,2), up, down or left never reaches b. So at
      least 2 turns.
    - right, left, right, right: (2,2); back to (2,1) while A follows into (2,2); (2,2) while A leaves
      down; b, while A reaches a. 4 steps, 2 turns and no bump: the optimum is (4, 2, 0).
    Pushing the wall twice instead (left, left, right, right) costs as many steps and turns, plus 2
    bumps: the third part of the cost must count bumps against a plan, not for it."""
    others = (lambda pos: A_WAY[pos[0]], None)
    plan = plan_best_response(ROOM3, ROOM3.starts, [1], others, headings=(None, "right"), seed=0)
    cost, end = plan_cost(ROOM3, plan, [1], others, headings=(None, "right"))
    assert cost == (4, 2, 0)
    assert end[1] == ROOM3.goals[1]


# --- plan_best_response: the search --------------------------------------------------------------

def test_max_expansions_is_the_number_of_states_the_search_may_expand():
    """LANES (builders): A (1,1) runs right to a (1,5), B holds at (2,5). The heuristic (grid distance)
    is exact along row 1: every "right" successor has f = 4, every other move f >= 5 (a bump or a turn
    back: one more step; down to (2,1): 1 + 5). So A* pops exactly start, (1,2), (1,3), (1,4) — 4
    expansions — then (1,5), done. 4 allowed expansions find the plan; with 3 the search gives up."""
    plan = plan_best_response(LANES, LANES.starts, [0], (None, None), seed=0, max_expansions=4)
    assert plan == [("right", None)] * 4
    with pytest.raises(NoBestResponse):
        plan_best_response(LANES, LANES.starts, [0], (None, None), seed=0, max_expansions=3)


# B (agent 1, not demonstrated) comes round a ring of 8 cells the short way, through A's start and
# goal: (3,1) -> (3,2) = a -> (3,3) = A -> (2,3) -> (1,3) = b.
RING8 = world(
    "#####",
    "#..b#",
    "#.#.#",
    "#BaA#",
    "#####",
)
B_WAY = {(3, 1): "right", (3, 2): "right", (3, 3): "up", (2, 3): "up"}


def test_the_search_expands_each_state_at_most_once():
    """A* with a consistent heuristic (module docstring) never expands a state twice: the cost
    (steps, turns, bumps) never decreases along a move, and the heap orders by it. In BIBR a state is
    (joint positions, A's heading) — B's entry never changes — and the other block's policy is asked
    once per expansion. So no joint position is asked about more than 5 times: 4 headings, plus
    ``None`` at the start. (Re-pushing a state at an equal cost would expand it again, and its
    successors with it: 8 asks for one position on RING8.)"""
    asked: Counter = Counter()

    def b_policy(pos):
        asked[pos] += 1
        return B_WAY[pos[1]]

    others = (None, b_policy)
    plan = plan_best_response(RING8, RING8.starts, [0], others, seed=0)
    _, end = plan_cost(RING8, plan, [0], (None, lambda pos: B_WAY[pos[1]]))
    assert end[0] == RING8.goals[0]
    assert max(asked.values()) <= 5, asked.most_common(3)


def test_the_default_seed_is_zero():
    """The signature's default, also ScriptedDemonstrator's: a plan made without a seed is the seed-0
    plan. On OPEN in joint mode the seed matters (several equally cheap plans: see the first test)."""
    plans = [plan_best_response(OPEN, OPEN.starts, [0, 1], (None, None), seed=seed) for seed in range(8)]
    assert any(p != plans[0] for p in plans), "the test needs a map where the seed matters"
    assert plan_best_response(OPEN, OPEN.starts, [0, 1], (None, None)) == plans[0]


# --- JointValues ---------------------------------------------------------------------------------

def test_the_joint_table_is_computed_once_per_map_layout():
    """JointValues' docstring: computed once per map layout (cached per process) — the same rows and
    goals under another name are the same layout."""
    same_layout = world(*OPEN.rows, name="another-name")
    assert JointValues.of(OPEN) is JointValues.of(same_layout)


# OPEN: A (1,1) -> a (3,5), B (1,5) -> b (3,1). With one block home, the other has two first moves
# that keep the cost-to-go optimal and neither turns (no heading yet) nor bumps: a true tie.
TIES = [((3, 5), (1, 5)),  # A home: B goes down or left
        ((1, 1), (3, 1)),  # B home: A goes down or right
        ((1, 1), (1, 5))]  # the starts


def test_the_seed_breaks_ties_between_equally_good_joint_headings():
    """best_headings: among equally good joint actions "a draw that is fixed for (seed, state,
    action)": with A home, B's two tied moves down and left both come up over 16 seeds."""
    jv = JointValues.of(OPEN)
    picks = {jv.best_headings(TIES[0], (None, None), seed)[1] for seed in range(16)}
    assert picks == {"down", "left"}


_CHILD = """
import sys
from bibr_tui.learning.demonstrator import JointValues
from bibr_tui.world.maps import parse_map
rows = {rows!r}
w = parse_map("name: t\\n\\n" + "\\n".join(rows) + "\\n", "<test>")
jv = JointValues.of(w)
print([jv.best_headings(s, (None, None), seed) for s in {states!r} for seed in range(16)])
"""


def test_joint_headings_are_the_same_in_every_process():
    """The draw must not depend on the process (the code's comment: --jobs must not change results):
    str hashes are salted per process, and in Python < 3.12 the hash of None is its address, which
    moves from run to run. A fresh interpreter gives the same 48 answers for the tied states."""
    import bibr_tui

    jv = JointValues.of(OPEN)
    here = [jv.best_headings(s, (None, None), seed) for s in TIES for seed in range(16)]
    root = str(Path(bibr_tui.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", _CHILD.format(rows=list(OPEN.rows), states=TIES)],
                         capture_output=True, text=True, env=env, check=True).stdout
    assert out.strip() == str(here)
