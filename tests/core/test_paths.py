"""Single-block shortest plans (``bibr_tui/world/paths.py``) on small hand-made maps.

A shortest plan (module docstring of ``paths``) is the fewest ticks to the goal alone, then the fewest
turns (the first heading is not a turn), then ties broken by the order up, down, left, right. Every
expected plan below is worked out by hand from the geometry (docs/model.md): cells, one cell a tick;
pixels, 30 px cells, an 18 px block centred in its start cell (offset 6 px), 2 px a tick, done when
``x`` and ``y`` are each within 12 px of the goal cell's corner.
"""

from __future__ import annotations

import pytest

from bibr_tui.world.maps import parse_map
from bibr_tui.world.motion import make_world
from bibr_tui.world.paths import shortest_plan


def _world(rows: list[str], motion: str):
    return make_world(parse_map("name: t\n\n" + "\n".join(rows) + "\n"), motion)


# (1,1) is a wall: the block of A at (3,1) cannot go up first to reach a at (1,3) with one turn.
CORNER = [
    "#####",
    "##.a#",
    "#...#",
    "#A..#",
    "#B.b#",
    "#####",
]


@pytest.mark.parametrize("motion, headings", [
    ("cells", ("right", "right", "up", "up")),
    ("pixels", ("right",) * 27 + ("up",) * 27),
])
def test_a_shortest_plan_takes_the_fewest_turns_of_the_shortest_ways(motion, headings):
    """A at (3,1) goes 2 cells right and 2 up to a at (1,3); (1,1) is a wall.

    cells: the 4-tick ways are the orders of R R U U; U U R R passes (1,1); of the rest, R R U U has
    1 turn, U R R U and R U U R 2, U R U R and R U R U 3: R R U U.
    pixels: from (36, 96) to x in [90, 102], y in [30, 42]: 54 px right and 54 up, 27 + 27 = 54 ticks.
    Right first along row 3 (y 96..113) to x = 90, then up in column 3 (x 90..107): 1 turn. Up first
    in column 1 (x 36..53) stops at y = 60 (row 1 there is the wall (1,1)), so every up-first way turns
    at least twice: right x 27, up x 27."""
    plan = shortest_plan(_world(CORNER, motion), 0)
    assert plan.headings == headings
    assert (plan.ticks, plan.turns) == (len(headings), 1)


# B at (1,4) must go 3 cells left and 2 down to b at (3,1); (1,1) and (2,1) are walls, and so is (3,4).
STAIR = [
    "######",
    "##.AB#",
    "##...#",
    "#b.a##",
    "######",
]


@pytest.mark.parametrize("motion, headings", [
    ("cells", ("left", "down", "down", "left", "left")),
    ("pixels", ("left",) * 12 + ("down",) * 27 + ("left",) * 30),
])
def test_among_equally_good_plans_the_first_tick_that_differs_goes_to_up_down_left_right(motion, headings):
    """Both one-turn ways are walled off: left first along row 1 ends at (1,2) ((1,1) is a wall), down
    first in column 4 ends at (2,4) ((3,4) is a wall), and row 2 is walled at (2,1), so a down-first
    way turns 3 times. The fewest is 2 turns, left, down, left, every such plan ending heading left;
    they differ in where they turn down, and the earliest turn down wins (down before left).

    cells: L D D L L and L L D D L (5 ticks, 2 turns each): at tick 2, down before left: L D D L L.
    pixels: from (126, 36) to x in [30, 42], y in [90, 102]: 84 px left, 54 down: 42 + 27 = 69 ticks.
    Going down from row 1 to row 3 needs the block within columns 2..3, x in [60, 102]: after 12 to
    33 ticks left. The earliest is 12 ticks (x = 102): left x 12, down x 27, left x 30."""
    plan = shortest_plan(_world(STAIR, motion), 1)
    assert plan.headings == headings
    assert (plan.ticks, plan.turns) == (len(headings), 2)


@pytest.mark.parametrize("motion, headings", [
    ("cells", ("down", "right")),
    ("pixels", ("down",) * 12 + ("right",) * 12),
])
def test_ties_between_one_turn_plans_go_to_the_earlier_first_heading(motion, headings):
    """A at (1,1) to a at (2,2) in an open 2 x 2 room. Down then right (column 1, then row 2) and right
    then down (row 1, then column 2) both take the fewest ticks with 1 turn; at the first tick down
    comes before right. cells: (down, right). pixels: from (36, 36) to x and y in [60, 72], 24 px
    right and 24 down, 12 + 12 = 24 ticks: down x 12, right x 12.

    (Until 2026-12-14 the cells planner answered (right, down): it broke ties by the heading the block
    arrived with, not at the first tick that differs, as the module says and the pixel planner did.)"""
    plan = shortest_plan(_world(["#####", "#A.B#", "#.ab#", "#####"], motion), 0)
    assert plan.headings == headings


# A at (2,3) to a at (3,2); B at (1,2) to b at (3,3).
CROSSING = [
    "#####",
    "##B.#",
    "##.A#",
    "##ab#",
    "#####",
]


def test_the_tie_rule_decides_whether_the_cells_plans_conflict():
    """cells. A: (down, left) and (left, down), 2 ticks and 1 turn each; at tick 1 down comes before left:
    (down, left). B: 3 ticks; (down, down, right) and (right, down, down) have 1 turn, (down, right,
    down) 2; at tick 1 down before right: (down, down, right). Together from the first tick: tick 1,
    A to (3,3), B to (2,2); tick 2, A left to (3,2) and B down to (3,2): the same target, both refused:
    a conflict. (Under the old arrival-heading rule A took (left, down) and B (right, down, down), and
    they never met.)"""
    from bibr_tui.world.paths import plans_conflict

    w = _world(CROSSING, "cells")
    plans = (shortest_plan(w, 0), shortest_plan(w, 1))
    assert [p.headings for p in plans] == [("down", "left"), ("down", "down", "right")]
    assert plans_conflict(w, plans) is True
