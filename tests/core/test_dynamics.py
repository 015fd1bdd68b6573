"""The rules of the Markov game (issue #2 §3), by hand and by property."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from bibr_tui.world.blocks import keys_text
from bibr_tui.world.dynamics import ACTIONS, step
from bibr_tui.world.episode import EpisodeRecorder, check_replay, replay
from bibr_tui.world.motion import make_world
from builders import LANES, OPEN
from helpers import world


def test_a_move_into_a_wall_is_a_bump_and_does_not_move():
    r = step(OPEN, ((1, 1), (1, 5)), ("up", "right"))
    assert r.positions == ((1, 1), (1, 5))
    assert r.bumped == (True, True) and r.blocked == (False, False)


def test_a_move_off_the_map_is_a_bump():
    edge = world("A.a", "B.b", "...")  # no walls around: the edge is the map's end
    r = step(edge, ((0, 0), (1, 0)), ("up", "left"))
    assert r.positions == ((0, 0), (1, 0)) and r.bumped == (True, True)


def test_two_agents_entering_the_same_cell_are_both_blocked():
    r = step(OPEN, ((1, 2), (1, 4)), ("right", "left"))
    assert r.positions == ((1, 2), (1, 4))
    assert r.blocked == (True, True) and r.bumped == (False, False)


def test_two_agents_swapping_cells_are_both_blocked():
    r = step(OPEN, ((1, 2), (1, 3)), ("right", "left"))
    assert r.positions == ((1, 2), (1, 3)) and r.blocked == (True, True)


def test_following_into_a_cell_being_vacated_is_allowed():
    r = step(OPEN, ((1, 2), (1, 3)), ("right", "right"))
    assert r.positions == ((1, 3), (1, 4)) and r.blocked == (False, False)


def test_entering_the_cell_of_an_agent_that_stays_is_a_collision():
    r = step(OPEN, ((1, 2), (1, 3)), ("right", None))
    assert r.positions == ((1, 2), (1, 3)) and r.blocked == (True, False)
    # the other stays because it bumps: still occupied
    r = step(OPEN, ((1, 4), (1, 5)), ("right", "right"))
    assert r.positions == ((1, 4), (1, 5)) and r.blocked == (True, False) and r.bumped == (False, True)


def test_a_done_agent_stays_on_its_goal_and_blocks_the_cell():
    # agent 1 is done on its goal (3,1); its action is ignored
    r = step(OPEN, ((3, 2), (3, 1)), ("left", "up"))
    assert r.positions == ((3, 2), (3, 1)) and r.blocked == (True, False)


def test_entering_ones_own_goal_makes_one_done_and_null_from_the_next_tick():
    rec = EpisodeRecorder(OPEN, "demonstration", ((3, 4), (1, 4)))
    rec.tick(("right", "left"), ("human", "human"), 0)
    assert rec.done(0) and not rec.done(1)
    t = rec.tick(("right", "left"), ("human", "human"), 100)
    assert t.actions == (None, "left") and t.controllers == ("done", "human")


actions = st.sampled_from((*ACTIONS, None))


@st.composite
def worlds(draw):
    """Random valid maps: random walls, two starts and two goals on free cells."""
    h = draw(st.integers(3, 7))
    w = draw(st.integers(3, 9))
    cells = [(r, c) for r in range(h) for c in range(w)]
    special = draw(st.lists(st.sampled_from(cells), min_size=4, max_size=4, unique=True))
    grid = [["#" if draw(st.booleans()) and draw(st.booleans()) else "." for _ in range(w)] for _ in range(h)]
    for ch, (r, c) in zip("ABab", special):
        grid[r][c] = ch
    from bibr_tui.world.maps import MapError

    try:
        return world(*("".join(row) for row in grid))
    except MapError:
        from hypothesis import assume

        assume(False)


@settings(max_examples=300, deadline=None)
@given(worlds(), st.lists(st.tuples(actions, actions), max_size=60))
def test_invariants_hold_for_any_map_and_any_actions(w, seq):
    rec = EpisodeRecorder(w, "demonstration")
    done_at: dict[int, tuple] = {}
    for acts in seq:
        before = rec.positions
        rec.tick(acts, ("human", "human"), 0)
        p = rec.positions
        for i in (0, 1):
            assert p[i] in w.free, "never in a wall, never off the map"
            r0, c0 = before[i]
            assert abs(p[i][0] - r0) + abs(p[i][1] - c0) <= 1, "at most one cell per tick"
            if i in done_at:
                assert p[i] == done_at[i], "done agents never move"
            elif p[i] == w.goals[i]:
                done_at[i] = p[i]
        assert p[0] != p[1], "never overlapping"
    ep = rec.finish("abandoned")
    assert check_replay(w, ep) == []
    assert replay(w, ep)[-1:] == ([ep.final_positions] if seq else [])


# --- the same rules in both motion models (bibr_tui/world/motion.py, "Rules of one tick") -------------
#
# Positions by hand. Cells model: the cell (row, col). Pixel model: the top-left pixel (x, y) of the
# 18 px block; P(r, c) = (30c + 6, 30r + 6) is the block centred in cell (r, c); a block lies flush
# against the wall above row 1 at y = 30 and against the wall right of column 5 at x = 5·30 + 12 = 162.
# Two blocks in row 1 at x = 60 and x = 78 touch (18 px apart, no overlap); 2 px more and they overlap.

import pytest  # noqa: E402

CASES = {
    # name: {model: (positions, actions, expected positions, bumped, blocked)}
    "wall": {
        "cells": (((1, 1), (1, 5)), ("up", "right"), ((1, 1), (1, 5)), (True, True), (False, False)),
        "pixels": (((36, 30), (162, 36)), ("up", "right"), ((36, 30), (162, 36)), (True, True), (False, False)),
    },
    "same target": {
        "cells": (((1, 2), (1, 4)), ("right", "left"), ((1, 2), (1, 4)), (False, False), (True, True)),
        # 20 px apart: both 2 px moves would overlap (16 px apart), neither runs into the other's place
        "pixels": (((60, 36), (80, 36)), ("right", "left"), ((60, 36), (80, 36)), (False, False), (True, True)),
    },
    "head on": {
        "cells": (((1, 2), (1, 3)), ("right", "left"), ((1, 2), (1, 3)), (False, False), (True, True)),
        "pixels": (((60, 36), (78, 36)), ("right", "left"), ((60, 36), (78, 36)), (False, False), (True, True)),
    },
    "following": {
        "cells": (((1, 2), (1, 3)), ("right", "right"), ((1, 3), (1, 4)), (False, False), (False, False)),
        "pixels": (((60, 36), (78, 36)), ("right", "right"), ((62, 36), (80, 36)), (False, False), (False, False)),
    },
    "into a staying block": {
        "cells": (((1, 2), (1, 3)), ("right", None), ((1, 2), (1, 3)), (False, False), (True, False)),
        "pixels": (((60, 36), (78, 36)), ("right", None), ((60, 36), (78, 36)), (False, False), (True, False)),
    },
    "into a block that stays because it bumps": {
        "cells": (((1, 4), (1, 5)), ("right", "right"), ((1, 4), (1, 5)), (False, True), (True, False)),
        "pixels": (((144, 36), (162, 36)), ("right", "right"), ((144, 36), (162, 36)), (False, True), (True, False)),
    },
    "the other way round": {
        "cells": (((1, 3), (1, 2)), (None, "right"), ((1, 3), (1, 2)), (False, False), (False, True)),
        "pixels": (((78, 36), (60, 36)), (None, "right"), ((78, 36), (60, 36)), (False, False), (False, True)),
    },
    "a done block stays and is in the way": {
        # agent 1 on its goal (3,1): its action is ignored; agent 0 runs into it
        "cells": (((3, 2), (3, 1)), ("left", "up"), ((3, 2), (3, 1)), (False, False), (True, False)),
        "pixels": (((54, 96), (36, 96)), ("left", "up"), ((54, 96), (36, 96)), (False, False), (True, False)),
    },
    "free moves": {
        "cells": (((2, 2), (2, 4)), ("down", "up"), ((3, 2), (1, 4)), (False, False), (False, False)),
        "pixels": (((66, 66), (126, 66)), ("down", "up"), ((66, 68), (126, 64)), (False, False), (False, False)),
    },
}


@pytest.mark.parametrize("model", ["cells", "pixels"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_the_rules_of_a_tick_hold_in_both_motion_models(case, model):
    w = make_world(OPEN, model)
    positions, acts, expected, bumped, blocked = CASES[case][model]
    r = w.step(positions, acts)
    assert r.positions == expected
    assert r.bumped == bumped and r.blocked == blocked
    # the same through the module-level step and the recorder (which nulls a done agent's action)
    assert step(w, positions, acts) == r
    rec = EpisodeRecorder(w, "demonstration", positions)
    t = rec.tick(acts, ("human", "human"), 0)
    assert rec.positions == expected and (t.bumped, t.blocked) == (bumped, blocked)


@pytest.mark.parametrize("model", ["cells", "pixels"])
def test_a_block_comes_flush_against_the_wall_before_it_bumps(model):
    """Cells: the wall is one move away from a start next to it. Pixels: the centred block is 6 px from
    the wall above it, so 3 moves of 2 px, then bumps."""
    w = make_world(OPEN, model)
    pos = w.starts
    bumps = []
    for _ in range(5):
        r = w.step(pos, ("up", None))
        bumps.append(r.bumped[0])
        pos = r.positions
    moves = 0 if model == "cells" else 3
    assert bumps == [False] * moves + [True] * (5 - moves)
    assert pos[0] == ((1, 1) if model == "cells" else (36, 30))


@pytest.mark.parametrize("model", ["cells", "pixels"])
def test_off_the_map_is_a_bump_in_both_models(model):
    edge = world("A.a", "B.b", "...")  # no walls: the map's edge stops the blocks
    w = make_world(edge, model)
    positions = ((0, 0), (1, 0)) if model == "cells" else ((0, 0), (0, 36))  # flush with the top-left edges
    r = w.step(positions, ("up", "left"))
    assert r.positions == positions and r.bumped == (True, True)
    r = w.step(positions, ("left", None))
    assert r.bumped == (True, False)


def test_unknown_actions_statuses_and_kinds_are_refused():
    rec = EpisodeRecorder(OPEN, "demonstration")
    with pytest.raises(ValueError, match="unknown action"):
        rec.tick(("north", None), ("human", "human"), 0)
    with pytest.raises(ValueError, match="status"):
        rec.finish("success")
    with pytest.raises(ValueError, match="kind"):
        EpisodeRecorder(OPEN, "replay")
    with pytest.raises(ValueError, match="status"):
        EpisodeRecorder(OPEN, "rollout").finish("complete")


# --- geometry helpers of a World, and worlds rebuilt from records --------------------------------------

def test_rect_cells_under_and_positions_count_in_both_models():
    """Lanes map: rows 1 and 2, columns 1-5 free (10 cells). Pixels: an 18 px block fits anywhere with
    x in 30..162 and y in 30..72 (it may straddle the two free rows), on the even lattice:
    67 x 22 = 1474 positions."""
    lanes = LANES
    cells, pixels = make_world(lanes, "cells"), make_world(lanes, "pixels")
    assert cells.rect((2, 3)) == (3, 2, 4, 3)
    assert pixels.rect((36, 66)) == (36, 66, 54, 84)
    assert cells.positions_count() == 10 == len(cells.all_positions())
    assert pixels.positions_count() == 67 * 22 == len(pixels.all_positions())
    assert pixels.all_positions()[:2] == [(30, 30), (32, 30)] and pixels.all_positions()[-1] == (162, 72)
    assert pixels.cells_under((36, 36)) == [(1, 1)]
    assert pixels.cells_under((50, 50)) == [(1, 1), (1, 2), (2, 1), (2, 2)]
    assert pixels.cell_of((50, 50)) == (1, 1) and pixels.cell_of((52, 52)) == (2, 2)  # the centre's cell
    assert cells.cells_under((2, 3)) == [(2, 3)] and cells.cell_of((2, 3)) == (2, 3)
    assert (1, 1) in lanes.free and (0, 0) not in lanes.free and (9, 9) not in lanes.free
    # a 3 x 3 map without walls: the block may lie flush with every edge, x and y in 0..72 (= 90 − 18)
    edge = make_world(world("A.a", "B.b", "..."), "pixels")
    assert edge.positions_count() == 37 * 37
    assert edge.all_positions()[0] == (0, 0) and edge.all_positions()[-1] == (72, 72)


def test_a_world_is_rebuilt_from_a_record_and_names_the_game_when_its_map_is_bad():
    from bibr_tui.world.maps import MapError
    from bibr_tui.world.motion import world_for_record

    rows = ["#######", "#A...a#", "#b...B#", "#######"]
    w = world_for_record({"label": "g1", "map_rows": rows, "motion": {"motion": "pixels"}})
    assert w.motion.name == "pixels" and w.rows == tuple(rows) and w.starts == ((36, 36), (156, 66))
    assert world_for_record({"label": "g1", "map_rows": rows}).motion.name == "cells", "version 1: cells"
    bad = ["#####", "#A.a#", "#####"]  # agent 1 missing
    with pytest.raises(MapError) as err:
        world_for_record({"label": "g7", "map_rows": bad})
    assert str(err.value).startswith("<map of game 'g7'>:3:1: missing start 'B'")
    with pytest.raises(MapError) as err:
        world_for_record({"map_rows": bad})
    assert str(err.value).startswith("<map of game '?'>:")


def test_a_map_error_carries_every_problem_one_per_line():
    from bibr_tui.world.maps import MapError, parse_map

    with pytest.raises(MapError) as err:
        parse_map("name: t\n\n#####\n#A.a#\n#####\n", "m.txt")
    lines = ["m.txt:3:1: missing start 'B' of agent 1 (right)", "m.txt:3:1: missing goal 'b' of agent 1 (right)"]
    assert [str(p) for p in err.value.problems] == lines
    assert str(err.value) == "\n".join(lines)


def test_motion_models_by_name_and_as_recorded():
    """docs/data-format.md: a session records its motion model as {motion, cell_px, step_px, block_px,
    position_axes}; make_world takes a name or a Motion; the cells world of a map is one object."""
    from bibr_tui.world.motion import CELLS, PIXELS, MotionError, as_world, get_motion

    assert PIXELS.to_json() == {"motion": "pixels", "cell_px": 30, "step_px": 2, "block_px": 18,
                                "position_axes": ["x", "y"]}
    assert CELLS.to_json() == {"motion": "cells", "cell_px": 1, "step_px": 1, "block_px": 1,
                               "position_axes": ["row", "col"]}
    assert get_motion("pixels") is PIXELS and get_motion("cells") is CELLS
    with pytest.raises(MotionError) as err:
        get_motion("hexagons")
    assert str(err.value) == "unknown motion model 'hexagons' (known: pixels, cells)"
    lanes = world("#######", "#A...a#", "#b...B#", "#######")
    assert make_world(lanes, PIXELS).motion is PIXELS and make_world(lanes, CELLS) is as_world(lanes)
    assert make_world(lanes, "cells") is as_world(lanes) is as_world(lanes)
    assert make_world(lanes).motion is PIXELS, "the default is the paper's pixel world"


def test_the_pixel_model_takes_maps_up_to_12_by_16_cells():
    from bibr_tui.world.motion import MotionError

    def grid(h, w):
        rows = ["#" * w] + ["#" + "." * (w - 2) + "#" for _ in range(h - 2)] + ["#" * w]
        rows[1] = "#Aa" + "." * (w - 6) + "bB#"
        return world(*rows)

    assert make_world(grid(12, 16), "pixels").height == 12
    for h, w in ((13, 16), (12, 17), (13, 17)):
        with pytest.raises(MotionError, match="at most 12 x 16"):
            make_world(grid(h, w), "pixels")
        assert make_world(grid(h, w), "cells").width == w


def test_a_pixel_block_is_done_only_inside_its_goal_cell_on_every_side():
    """Lanes, goal a = cell (1,5): x 150..162 and y 30..42 (18 px within 30)."""
    w = make_world(LANES, "pixels")
    inside = [(150, 30), (162, 30), (150, 42), (162, 42), (156, 36)]
    outside = [(148, 36), (164, 36), (156, 28), (156, 44)]
    assert all(w.done(0, p) for p in inside)
    assert not any(w.done(0, p) for p in outside)


# --- the blocks' vocabulary (bibr_tui/world/blocks.py) -----------------------------------------------

def test_the_keys_of_the_demonstrated_blocks_are_named_in_block_order_joined_by_and():
    """blocks.keys_text's documented words: block 0 (left) "W A S D", block 1 (right) "the arrow keys"
    (README: "Left block (blue): W A S D. Right block (yellow): arrow keys"); both: "W A S D and the
    arrow keys", left first whatever order the agents come in."""
    assert keys_text([0]) == "W A S D"
    assert keys_text({1}) == "the arrow keys"
    assert keys_text([0, 1]) == "W A S D and the arrow keys"
    assert keys_text((1, 0)) == "W A S D and the arrow keys"
