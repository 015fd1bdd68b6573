"""The k = 2 scripted demonstrator's jams (issue 26; learning/demonstrator.py's GroupDemonstrator). A jam is a
situation the deterministic demonstrator meets again and again: every tick the same steps, every block
refused, until the time limit. Three causes were found and fixed (docs/multilateral.md):

- the taught pair into one cell: the second block, with no way home, took the shortest way regardless of
  the others, into the first one's next cell (both refused by the dynamics);
- a way out whose first step is into the cell a block on its policy enters in the same tick;
- pixels: two blocks touching in one cell (or head on in a doorway), each planning through the other
  (the plan sees cells).
"""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import ScriptedDemonstrator
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import scripted_demonstration
from bibr_tui.study.seeds import derive
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

_DELTA = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}


def _after_round_one(motion: str) -> Game:
    """quad-doorway taught two blocks a round (A and B in round 1, five noiseless demonstrations, learned),
    game seed 3, demonstrator seeds as ``play_game(g, 7)`` draws them: round 2 teaches C and D."""
    w = make_world(resolve_map("quad-doorway"), motion)
    g = Game(w, "ibr", label="n", seed=3, index=1,
             settings=GameSettings(group_size=2, motion=motion, max_rounds=3, stop_on_success=False))
    for n in range(1, 6):
        g.add_demonstration(scripted_demonstration(g, derive(7, "demonstrator", 1, n)))
    g.learn()
    assert g.current_round.demonstrated_agents == (2, 3)
    return g


@pytest.fixture(scope="module")
def cells_game() -> Game:
    return _after_round_one("cells")


def _next(w, cell, a):
    if a is None:
        return cell
    n = (cell[0] + _DELTA[a][0], cell[1] + _DELTA[a][1])
    return n if n in w.map.free else cell


def test_the_taught_pair_never_steps_into_one_cell(cells_game):
    """C at (3, 5) on its way right, D at (2, 6) with no way home (A holds the doorway): D's shortest way
    is down into (3, 6), C's next cell. Before: both headed there, every tick, to the time limit."""
    g = cells_game
    w = g.world
    live = g.new_demonstration()
    d = ScriptedDemonstrator(w, live.demonstrated, live.policies, seed=1)
    cells = ((3, 4), (0, 6), (3, 5), (2, 6))
    heads = d.headings(tuple(w.position_in(c) for c in cells), (None,) * 4)
    assert heads[2] == "right", "C keeps its way"
    assert _next(w, cells[3], heads[3]) != _next(w, cells[2], heads[2]), "D does not contend for C's next cell"


def test_the_second_round_of_two_blocks_a_round_completes(cells_game):
    """The whole of round 2 (C and D taught, A and B on their forests): five complete demonstrations, each
    with C and D home (before: a time-out, three in a row, and the game given up)."""
    g = cells_game
    for n in range(6, 11):
        ep = scripted_demonstration(g, derive(7, "demonstrator", 1, n))
        assert ep.status == "complete", f"demonstration {n}: {ep.status}"
        assert g.world.done(2, ep.final_positions[2]) and g.world.done(3, ep.final_positions[3])


def test_pixels_a_block_does_not_plan_through_one_that_touches_it():
    """Pixels, round 2: D (200, 102) and A (182, 96) side by side in one cell of the doorway row, A on its
    policy heading right into D, D's plan (cells) going left through A. Before: D headed left, both refused,
    every tick. D's step now is not into A."""
    g = _after_round_one("pixels")
    w = g.world
    live = g.new_demonstration()
    d = ScriptedDemonstrator(w, live.demonstrated, live.policies, seed=1)
    positions = ((182, 96), (180, 78), (246, 180), (200, 102))
    assert w.cell_of(positions[0]) == w.cell_of(positions[3]) == (3, 6)
    heads = d.headings(positions, ("right", "down", None, "left"))
    assert heads[3] != "left"
    # and the jam is over: the next tick with A on its heading, D on its new one, refuses D no move
    actions = ("right", heads[1], heads[2], heads[3])
    after = w.step(positions, actions)
    assert heads[3] is None or (not after.blocked[3] and after.positions[3] != positions[3]), (heads, after)
    assert not (after.blocked[0] and after.blocked[3]), "A and D no longer refuse each other"


def test_pixels_a_touching_block_is_followed_when_it_goes_away_and_backed_off_from_when_it_comes():
    """The ban is on a step into a touching block that is not heading away that way; a taught block whose
    heading is such a step (its plan's turn not due yet) backs off at once, the opposite way."""
    w = make_world(resolve_map("quad-doorway"), "pixels")
    d = ScriptedDemonstrator(w, (2, 3), (None, None, None, None), seed=1)
    a, dd = (210, 96), (228, 96)  # A's right edge at 228: touching D's left edge, one row
    positions = (a, (6, 210), (246, 180), dd)
    assert dict(d._touching(positions, (2, 3), ("right", None, None, "left"))) == {3: frozenset({"left"})}
    assert d._touching(positions, (2, 3), ("left", None, None, "left")) == (), "A going left is followed"
    assert d._back_off(frozenset({"left"})).heading == "right"
    assert d._back_off(frozenset({"left", "right"})) is None
    cells = make_world(resolve_map("quad-doorway"), "cells")
    assert ScriptedDemonstrator(cells, (2, 3), (None,) * 4, seed=1)._touching(((3, 6), (0, 9), (1, 1), (3, 7)),
                                                                               (2, 3)) == ()
