"""Rules of the pixel-world BIBR demonstrator's look-ahead (PixelDemonstrator._space_time_step), on
hand-made maps whose answers are worked out by hand below.

The rules (docstring of ``_space_time_step``): the other block's policy is rolled forward while the
demonstrated block stays where it is; the demonstrated block plans cell by cell in time around the
cells the other block covers *around* each cell-step T — any tick from 15·(T − 1) to 15·(T + 1)
(15 ticks a cell: 30 px at 2 px a tick); waiting is pushing against a wall of the current cell (the
current heading first); beyond the look-ahead of 10 cells the other block is taken to stay where the
prediction leaves it.

Pixel geometry: 30 px cells, 18 px blocks, centred at an offset of 6 px, 2 px a tick. A block at
``y`` covers rows ``y // 30`` to ``(y + 17) // 30``.
"""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import ScriptedDemonstrator
from bibr_tui.world.motion import make_world
from helpers import world

# A starts in a dead end (2,1); its only way is right along row 2, across column 2, to a (2,5).
# B comes up column 2 from its start (5,2) to its goal b (1,2), crossing A's way at (2,2).
CROSSING = world(
    "#######",
    "##b####",
    "#A...a#",
    "##.####",
    "##.####",
    "##B####",
    "#######",
)


@pytest.mark.parametrize("b_y, expected", [(148, "left"), (150, "right")])
def test_a_pixel_bibr_demonstrator_waits_while_the_other_block_enters_its_next_cell_within_two_cell_times(
        b_y, expected):
    """A is flush against the dead end's left wall at (30, 66), heading left (pushing: waiting).
    B, driven by "up", is at x = 2·30 + 6 = 66 and ``b_y``.

    B first covers row 2 when (y + 17) // 30 = 2, i.e. y <= 89: y = 88.
    - b_y = 148: y = 88 after (148 − 88) / 2 = 30 ticks. A's step into (2,2) is cell-step T = 1,
      whose window is ticks 0..30: tick 30 is in it, so (2,2) is taken; A waits, and waiting in
      (2,1) is pushing against a wall, the current heading "left" first: "left". (B covers (2,2) up
      to y = 44, tick 52, in the windows of T = 1..4; at y = 42 it is home, in row 1 only.)
    - b_y = 150: y = 88 after 31 ticks, outside the window 0..30; at T = 2 (ticks 15..45) A has
      moved on to (2,3), which B never enters: A goes "right" now.
    """
    w = make_world(CROSSING, "pixels")
    up = lambda pos: "up"  # noqa: E731
    demo = ScriptedDemonstrator(w, [0], (None, up), seed=0)
    assert demo.headings(((30, 66), (66, b_y)), ("left", "up")) == (expected, None)


# A ring corridor of 28 cells. A (1,1) to a (4,10): 12 cells clockwise (right along row 1, down
# column 10), 16 anticlockwise (down column 1, right along row 6, up column 10).
RING = world(
    "############",
    "#A.........#",
    "#.########.#",
    "#.########B#",
    "#.########a#",
    "#.########.#",
    "#....b.....#",
    "############",
)


@pytest.mark.parametrize("b_cell, b_push, expected", [((3, 10), "right", "down"), ((6, 4), "down", "right")])
def test_beyond_the_look_ahead_the_other_block_stays_where_the_prediction_leaves_it(b_cell, b_push, expected):
    """B, centred in ``b_cell``, pushes against the outer wall for good (its policy: ``b_push``), so
    the prediction leaves it there. A, at rest at its start, cannot reach a within the look-ahead of
    10 cells (12 and 16 away), so the plan is: the best cell reached after 10 cell-steps plus its
    grid distance to a around where B is left.

    - B at (3,10), 11 cells clockwise (1,1) -> (1,10) is 9, then (2,10), (3,10): it blocks the short
      way for good. Clockwise A gets 10 cells far, to (2,10), then (around B) back the whole ring:
      far worse than anticlockwise: 10 cells to (6,6) ((6,1) is 5), then 6 more = 16. First step: "down".
      (Were B ignored beyond the look-ahead: (2,10) + 2 = 12 < 16, and "right".)
    - B at (6,4) on the long way instead: the short way is free, 10 + 2 = 12: "right".
    """
    w = make_world(RING, "pixels")
    push = lambda pos: b_push  # noqa: E731
    demo = ScriptedDemonstrator(w, [0], (None, push), seed=0)
    assert demo.headings((w.starts[0], w.position_in(b_cell)), (None, b_push)) == (expected, None)
