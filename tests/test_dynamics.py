"""The rules of the Markov game (issue #2 §3), by hand and by property."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from bibr_tui.world.dynamics import ACTIONS, step
from bibr_tui.world.episode import EpisodeRecorder, check_replay, replay
from helpers import world

OPEN = world(
    "#######",
    "#A...B#",
    "#.....#",
    "#b...a#",
    "#######",
)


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
