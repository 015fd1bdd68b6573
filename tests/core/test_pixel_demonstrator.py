"""The pixel world's scripted demonstrator (PixelDemonstrator, issue #7): its execution — turns in the
turning window, corrections after early and late turns, the goal cell, and what it does when there is no
way home — and the BIBR look-ahead (``_space_time_step``), on hand-made maps whose answers are worked out
by hand below.

Geometry (bibr_tui/world/motion.py, docs/model.md): cells of 30 px, blocks of 18 px, 2 px a tick, a
block's position is its top-left corner on the 2-px lattice. A block at ``x`` covers columns ``x // 30``
to ``(x + 17) // 30``; its cell is the one holding its centre, column ``(x + 9) // 30``. It fits a
one-cell corridor of column ``c`` iff ``30c <= x <= 30c + 12``: the turning window of 7 positions,
whose middle is ``30c + 6``. The same holds for ``y`` and rows.

The rules of execution (docstrings of PixelDemonstrator and of the module, docs/model.md "The scripted
demonstrator"): a turn is due when the block is centred in its cell, and is still made at once from
any position of the window; out of the window (pushed into the corner's wall by an early turn, or
past the opening after a late one) the block is steered back towards the middle of its cell, as an
unplanned correction; in its goal cell it heads on until it lies inside.

The rules of the look-ahead (docstring of ``_space_time_step``): the other block's policy is rolled
forward while the demonstrated block stays where it is; the demonstrated block plans cell by cell in
time around the cells the other block covers *around* each cell-step T — any tick from 15·(T − 1) to
15·(T + 1) (15 ticks a cell: 30 px at 2 px a tick); waiting is pushing against a wall of the current
cell (the current heading first); beyond the look-ahead of 10 cells the other block is taken to stay
where the prediction leaves it.
"""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import Intent, ScriptedDemonstrator
from bibr_tui.world.motion import make_world
from builders import OPEN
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

# A's way: right along row 1 to column 4, then down to a (3,4) — from (1,4) "down" is the only
# shortest step (2 cells; right would be 4). B holds at its start (1,7), off A's way.
ROW_THEN_DOWN = world(
    "#########",
    "#A.....B#",
    "####.##b#",
    "####a####",
    "#########",
)
# A's way: down column 1 to row 3, then right to a (3,4) — from (3,1) "right" is the only shortest
# step (3 cells; up is 4, down is the dead end (4,1)). B holds at its start (1,3), off A's way.
COLUMN_THEN_RIGHT = world(
    "######",
    "#A#B##",
    "#.#b##",
    "#...a#",
    "#.####",
    "######",
)


def _intent(grid, pos, heading):
    """Agent 0's intent at ``pos`` with ``heading`` latched, B holding at its start (BIBR round 1)."""
    w = make_world(grid, "pixels")
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    it0, it1 = demo.intents((pos, w.starts[1]), (heading, None))
    assert it1 is None
    return it0


@pytest.mark.parametrize("grid, heading, pos, expected", [
    (ROW_THEN_DOWN, "right", (132, 36), Intent("down", 0, True)),
    (ROW_THEN_DOWN, "right", (134, 36), Intent("left", 0, False)),
    (ROW_THEN_DOWN, "right", (140, 36), Intent("left", 0, False)),
    (ROW_THEN_DOWN, "left", (120, 36), Intent("down", 0, True)),
    (ROW_THEN_DOWN, "left", (118, 36), Intent("right", 0, False)),
    (ROW_THEN_DOWN, "left", (112, 36), Intent("right", 0, False)),
    (COLUMN_THEN_RIGHT, "down", (36, 102), Intent("right", 0, True)),
    (COLUMN_THEN_RIGHT, "down", (36, 104), Intent("up", 0, False)),
    (COLUMN_THEN_RIGHT, "up", (36, 90), Intent("right", 0, True)),
    (COLUMN_THEN_RIGHT, "up", (36, 88), Intent("down", 0, False)),
], ids=["right-last-of-window", "right-past-by-2", "right-past-by-8", "left-last-of-window", "left-past-by-2",
        "left-past-by-8", "down-last-of-window", "down-past-by-2", "up-last-of-window", "up-past-by-2"])
def test_a_late_turn_is_made_at_once_inside_the_window_and_steered_back_past_it(grid, heading, pos, expected):
    """ROW_THEN_DOWN, cell (1,4): the block's cell is (1,4) for x = 112..140 (centre x + 9 in 120..149);
    it fits column 4 going down for x = 120..132, middle 126.
    - moving right: at 132 (late, the window's last position) the turn down is due now, planned; at
      134 or 140 it is past the opening (it covers column 5, (2,5) is wall): back towards x = 126,
      "left", a correction (unplanned);
    - moving left, mirrored: at 120 (= 30·4, the window's last position this way) "down" now; at 118
      or 112 past it (column 3 covered, (2,3) is wall): back "right".
    COLUMN_THEN_RIGHT, cell (3,1): the same with y; the cell is row 3 for y = 82..110, the window of row
    3 is y = 90..102, middle 96.
    - moving down: at 102 "right" now; at 104 past (row 4 covered, (4,2) is wall): back "up";
    - moving up (out of the dead end (4,1)): at 90 "right" now; at 88 past ((2,2) is wall): back "down".
    """
    assert _intent(grid, pos, heading) == expected


@pytest.mark.parametrize("grid, heading, pos, expected", [
    (ROW_THEN_DOWN, "down", (118, 42), "right"),
    (ROW_THEN_DOWN, "down", (134, 42), "left"),
    (COLUMN_THEN_RIGHT, "right", (42, 84), "down"),
    (COLUMN_THEN_RIGHT, "right", (42, 108), "up"),
])
def test_an_early_turn_into_the_corner_s_wall_is_steered_back_towards_the_middle_of_the_cell(grid, heading, pos,
                                                                                             expected):
    """ROW_THEN_DOWN: moving right along row 1 (y = 36), "down" pressed at x = 118, 4 px before the
    window 120..132: the block goes down until flush against the wall below (y = 42: 42 + 18 = 60) and
    bumps — it covers columns 3 and 4 and (2,3) is wall. Its cell is (1,4) (centre 127) and it is out
    of line with column 4: it is steered back towards the middle x = 126, "right", unplanned. Pressed
    at 134 instead (columns 4 and 5; (2,5) is wall): "left".
    COLUMN_THEN_RIGHT, the same across: moving down column 1, "right" pressed at y = 84 (window of row
    3: 90..102): flush at x = 42 against (2,2), cell (3,1) (centre y 93): back towards y = 96, "down";
    at y = 108 (rows 3 and 4, (4,2) is wall): "up"."""
    assert _intent(grid, pos, heading) == Intent(expected, 0, False)


def test_a_reversal_is_due_at_once_even_off_the_middle_of_the_cell():
    """ROW_THEN_DOWN, cell (1,2), moving left — away from a (a wrong key) — at y = 40: from (1,2) the
    way home is "right". Going right needs only the block to be in line with row 1 (y in 30..42), which
    it is: the reversal is due now (the class docstring: "the first key, or a reversal"), not when
    the block is centred at y = 36 — it does not move across, so it would never get there."""
    it = _intent(ROW_THEN_DOWN, (66, 40), "left")
    assert (it.heading, it.due) == ("right", 0)


def test_a_turn_is_due_a_whole_number_of_ticks_ahead():
    """ROW_THEN_DOWN, moving right at x = 118 in cell (1,4): the turn down is due when the block is
    centred at x = 126, (126 − 118) / 2 = 4 ticks ahead; ``Intent.due`` counts ticks: an int."""
    it = _intent(ROW_THEN_DOWN, (118, 36), "right")
    assert it == Intent("down", 4, True)
    assert type(it.due) is int


@pytest.mark.parametrize("a_y", [60, 66, 72])
def test_a_block_waiting_against_a_wall_keeps_pushing_from_anywhere_in_line_with_its_cell(a_y):
    """A is flush against the dead end's left wall (x = 30), heading left; B, driven by "up", is at
    (66, 148). B covers row 2 from y = 88 on ((88 + 17) // 30 = 2), after (148 − 88) / 2 = 30 ticks,
    within the window of A's first cell-step (ticks 0..30, the look-ahead's tests below): A waits,
    and waiting in (2,1) is pushing against a wall, the current heading first: "left".
    A's y = 60..72 is the whole band of row 2 (it covers row 2 only): in line, nothing to correct —
    the block keeps pushing left (due now), whatever its place in the band."""
    w = make_world(CROSSING, "pixels")
    up = lambda pos: "up"  # noqa: E731
    demo = ScriptedDemonstrator(w, [0], (None, up), seed=0)
    pos = ((30, a_y), (66, 148))
    it = demo.intents(pos, ("left", "up"))[0]
    assert (it.heading, it.due) == ("left", 0)
    assert demo.headings(pos, ("left", "up")) == ("left", None)


# A runs left along row 1 from (1,5) to its goal a (1,2); B's own lane is row 3.
GOAL_LANE = world(
    "#######",
    "#.a..A#",
    "#######",
    "#B...b#",
    "#######",
)


@pytest.mark.parametrize("pos, heading", [((76, 36), "left"), ((76, 30), "up")])
def test_in_its_goal_cell_a_block_overhanging_the_far_side_heads_back_in_now(pos, heading):
    """a is (1,2): A lies inside it for 60 <= x <= 72 (and 30 <= y <= 42); its centre is in a's cell for
    x = 51..80. At x = 76 it overhangs a's right side by 4 px: it must head left, now (due 0) — moving
    left (2 ticks from inside), or after a wrong key "up" that pushed it flush against the top wall
    (y = 30, still inside a's rows): then the key "left" is pressed this very tick."""
    w = make_world(GOAL_LANE, "pixels")
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    positions = (pos, w.starts[1])
    it = demo.intents(positions, (heading, None))[0]
    assert (it.heading, it.due) == ("left", 0)
    assert demo.headings(positions, (heading, None)) == ("left", None)


def test_with_no_way_round_a_holding_block_a_block_at_rest_has_no_intent_and_a_moving_one_keeps_going():
    """GOAL_LANE with B holding (no policy: BIBR round 1) centred in (1,3) = (96, 36), between A at its
    start (1,5) and a (1,2): row 1 is a one-cell corridor, so around the cells B covers ({(1,3)}) there
    is no way to a. _solo_step's rule: no way — keep going (a push or a wait). A block at rest has
    nothing to keep: no intent, no key; a block heading left keeps heading left (it will push
    against B: a wait)."""
    w = make_world(GOAL_LANE, "pixels")
    positions = (w.starts[0], (96, 36))
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    assert demo.intents(positions, (None, None)) == (None, None)
    assert demo.headings(positions, (None, None)) == (None, None)
    demo = ScriptedDemonstrator(w, [0], (None, None), seed=0)
    it = demo.intents(positions, ("left", None))[0]
    assert (it.heading, it.due) == ("left", 0)
    assert demo.headings(positions, ("left", None)) == ("left", None)


# one corridor: A (1,1) -> a (1,3), B (1,7) -> b (1,5); from the starts there is a joint way
LINE = world("#########", "#A.a.b.B#", "#########")


def test_with_no_joint_way_home_both_blocks_keep_their_headings():
    """Joint play on LINE with A centred in (1,4) = (126, 36) and B in (1,2) = (66, 36): A's goal (1,3)
    lies behind B, B's goal (1,5) behind A, in a one-cell corridor — they can never pass: no joint
    way home (the cost-to-go is infinite). docs/model.md: with no plan, a scripted participant keeps
    its heading until the time limit: heading left and right, they keep left and right (pushing into
    each other); at rest, there is no intent."""
    w = make_world(LINE, "pixels")
    positions = ((126, 36), (66, 36))
    demo = ScriptedDemonstrator(w, [0, 1], (None, None), seed=0)
    assert demo.headings(positions, ("left", "right")) == ("left", "right")
    assert demo.intents(positions, (None, None)) == (None, None)


def test_ties_between_shortest_first_steps_around_a_holding_block_are_broken_by_the_seed():
    """OPEN in pixels, B holding at its start (1,5) (it covers (1,5) only), A at rest at (1,1), a at
    (3,5): around (1,5) the shortest ways are 6 cells (2 down, 4 right; only those along row 1 to
    column 5 first meet B). Both first steps are on one: "right" to (1,2) and "down" to (2,1) are each
    5 from a. With no heading to keep, the module doc's rule: ties are broken by a seeded random draw
    (deterministic for a seed). So every seed takes one of the two, the same one every time, and
    20 seeds take both (a fair draw misses one with probability 2·2^-20)."""
    w = make_world(OPEN, "pixels")
    firsts = {}
    for seed in range(20):
        first = ScriptedDemonstrator(w, [0], (None, None), seed=seed).headings(w.starts)
        again = ScriptedDemonstrator(w, [0], (None, None), seed=seed).headings(w.starts)
        assert first == again
        firsts[seed] = first[0]
    assert set(firsts.values()) == {"right", "down"}


# A's goal a (4,3) is reached only through the door (3,3), from a room of rows 1-2.
ROOM_WITH_DOOR = world(
    "########",
    "#A...B##",
    "#....b##",
    "###.####",
    "###a####",
    "########",
)


@pytest.mark.parametrize("heading", ["right", "down"])
def test_with_no_way_round_the_other_block_s_predicted_path_the_block_heads_the_shortest_way_keeping_its_heading(
        heading):
    """ROOM_WITH_DOOR, BIBR with B's policy "left": B in the door (3,3), flush against the wall (3,2) at
    (90, 96), pushes against it for ever, so its predicted path is (3,3) at every tick (and it is not
    done: b is (2,5)). a (4,3) lies behind the door: no way round B within the look-ahead, nor beyond it
    (B stays where the prediction leaves it). With no way, the block keeps going (_solo_step: a push
    or a wait) the plain shortest way, as if B were not there: from (1,1) to (4,3) that is 2 right
    and 3 down, so "right" and "down" both start a 5-cell way; the current heading is kept (a turn
    costs, module doc: cost (2) turns): "right" stays "right", "down" stays "down"."""
    w = make_world(ROOM_WITH_DOOR, "pixels")
    left = lambda pos: "left"  # noqa: E731
    demo = ScriptedDemonstrator(w, [0], (None, left), seed=0)
    positions = (w.starts[0], (90, 96))
    assert demo.headings(positions, (heading, "left")) == (heading, None)


# --- the BIBR look-ahead (PixelDemonstrator._space_time_step) -------------------------------------------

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


def _rolled_by_step(d, i, positions, horizon):
    """The other block's positions rolled forward by World.step (the look-ahead before it had a loop of
    its own), block ``i`` holding."""
    from bibr_tui.learning.rollout import follow_policy

    other, pos, out = 1 - i, positions, [positions[1 - i]]
    for _ in range(horizon):
        acts = [None, None]
        acts[other] = follow_policy(d.world, other, d.others[other], pos)
        pos = d.world.step(pos, (acts[0], acts[1])).positions
        out.append(pos[other])
    return out


@pytest.mark.parametrize("policy_kind", ["forest", "up", "none"])
def test_the_look_ahead_s_own_loop_rolls_the_other_block_as_world_step_does(policy_kind):
    """Issue 27's equality test for the look-ahead's loop (``_other_path``): on symmetric, block 0 driven
    by a forest learned from 5 scripted demonstrations of BIBR round 1 (or pushing up for good, or
    holding), from 200 joint positions — block 1 held where it is — the other block's 150 positions
    are those World.step gives, tick by tick (including every move refused by a wall or by block 1)."""
    from bibr_tui.learning.demonstrator import PixelDemonstrator
    from bibr_tui.study.game import Game
    from bibr_tui.study.headless import scripted_demonstration
    from bibr_tui.world.maps import resolve_map

    w = make_world(resolve_map("symmetric"), "pixels")
    policy = None
    if policy_kind == "forest":
        g = Game(w, "bibr", label="t", seed=0, index=1)
        while g.demonstrations_needed:
            g.add_demonstration(scripted_demonstration(g, len(g.current_round.demonstrations)))
        g.learn()
        policy = g.policies[0]
    elif policy_kind == "up":
        def policy(pos):
            return "up"
    d = PixelDemonstrator(w, (1,), (policy, None), seed=0)
    every = w.all_positions()
    pairs = [(every[(37 * k) % len(every)], every[(101 * k + 13) % len(every)]) for k in range(200)]
    pairs = [(a, b) for a, b in pairs if not w.overlap(a, b)]
    assert len(pairs) > 150
    horizon = d.LOOKAHEAD_CELLS * w.motion.ticks_per_cell
    for a, b in pairs:
        assert d._other_path(1, (a, b), horizon) == _rolled_by_step(d, 1, (a, b), horizon)
