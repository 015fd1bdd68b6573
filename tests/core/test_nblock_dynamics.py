"""The dynamics of three and four blocks (issue 26 item 1; docs/multilateral.md, "The dynamics rule"),
by hand and by property: never two blocks overlapping, never one in a wall, at most ``step_px`` a
tick, replay equal, the outcome independent of the blocks' numbering; and with two blocks the
general rule is the two-block rule exactly."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bibr_tui.world import maps
from bibr_tui.world.episode import EpisodeRecorder, check_replay, replay
from bibr_tui.world.motion import ACTIONS, World, make_world
from helpers import world

MOVES = st.sampled_from((None, *ACTIONS))
WORLDS = {(name, motion): make_world(maps.resolve_map(name), motion)
          for name in ("quad-doorway", "trio-doorway", "trio-cells", "symmetric")
          for motion in ("pixels", "cells")}
N_BLOCK = [k for k in WORLDS if k[0] != "symmetric"]


def _valid_states(w: World, n: int, draw) -> tuple:
    """``n`` non-overlapping positions of ``w``, drawn from its lattice (a position that overlaps one
    drawn before is drawn again)."""
    every = w.all_positions()
    out: list = []
    while len(out) < n:
        p = every[draw(st.integers(0, len(every) - 1))]
        if not any(w.overlap(p, q) for q in out):
            out.append(p)
    return tuple(out)


@st.composite
def walks(draw, keys):
    """A world, a start state, and a run of joint actions (some ticks repeat the last ones, as a
    latched heading does)."""
    w = WORLDS[draw(st.sampled_from(keys))]
    start = _valid_states(w, w.n_blocks, draw) if draw(st.booleans()) else w.starts
    acts = draw(st.lists(st.tuples(*[MOVES] * w.n_blocks), min_size=1, max_size=40))
    reps = draw(st.integers(1, 8))
    return w, start, [a for a in acts for _ in range(reps)]


def _assert_legal(w: World, before, after):
    for i, p in enumerate(after):
        assert w.fits(p), f"block {i} in a wall at {p}"
        moved = abs(p[0] - before[i][0]) + abs(p[1] - before[i][1])
        assert moved in (0, w.motion.step_px), f"block {i} moved {moved}"
        for j in range(i):
            assert not w.overlap(p, after[j]), f"blocks {j} and {i} overlap at {after[j]}, {p}"


@settings(max_examples=150, deadline=None)
@given(walks(N_BLOCK))
def test_blocks_never_overlap_never_enter_a_wall_and_move_at_most_step_px(case):
    w, pos, acts = case
    for a in acts:
        r = w.step(pos, a)
        _assert_legal(w, pos, r.positions)
        for i in range(w.n_blocks):
            if r.positions[i] != pos[i]:
                assert not (r.bumped[i] or r.blocked[i]) and a[i] is not None and not w.done(i, pos[i])
            if r.bumped[i]:
                assert not w.fits(w.moved(pos[i], a[i]))
        pos = r.positions


@settings(max_examples=60, deadline=None)
@given(walks(N_BLOCK))
def test_a_recorded_n_block_episode_replays_equal(case):
    w, _, acts = case
    rec = EpisodeRecorder(w, "demonstration")
    for k, a in enumerate(acts):
        rec.tick(a, ("human",) * w.n_blocks, 20.0 * k)
        if rec.all_done:
            break
    ep = rec.finish("complete")
    assert check_replay(w, ep) == []
    assert replay(w, ep)[-1] == ep.final_positions
    again = type(ep).from_json(ep.to_json(w))
    assert again.ticks == ep.ticks and again.metrics == ep.metrics and check_replay(w, again) == []


def _renumbered(w: World, perm: tuple[int, ...]) -> World:
    """``w`` with block ``perm[k]`` as block ``k`` (starts and goals renumbered)."""
    g = w.map
    return World(replace(g, starts=tuple(g.starts[i] for i in perm), goals=tuple(g.goals[i] for i in perm)),
                 w.motion)


@settings(max_examples=150, deadline=None)
@given(walks(N_BLOCK), st.randoms(use_true_random=False))
def test_the_outcome_does_not_depend_on_the_blocks_numbering(case, rnd):
    """The rule names no block index: renumbering the blocks renumbers the outcome, tick by tick."""
    w, pos, acts = case
    perm = list(range(w.n_blocks))
    rnd.shuffle(perm)
    wp = _renumbered(w, tuple(perm))
    pos_p = tuple(pos[i] for i in perm)
    for a in acts:
        r = w.step(pos, a)
        rp = wp.step(pos_p, tuple(a[i] for i in perm))
        assert rp.positions == tuple(r.positions[i] for i in perm)
        assert rp.blocked == tuple(r.blocked[i] for i in perm) and rp.bumped == tuple(r.bumped[i] for i in perm)
        pos, pos_p = r.positions, rp.positions


@settings(max_examples=300, deadline=None)
@given(walks([("symmetric", "pixels"), ("symmetric", "cells")]))
def test_with_two_blocks_the_general_rule_is_the_two_block_rule(case):
    w, pos, acts = case
    for a in acts:
        r = w.step(pos, a)
        assert w.step_many(pos, a) == r
        pos = r.positions


@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_with_two_blocks_every_state_and_action_pair_agrees_on_a_small_map(motion):
    w = make_world(world("#####", "#A.a#", "#B.b#", "#...#", "#####"), motion)
    every = w.all_positions()
    pairs = [(p, q) for p in every for q in every if not w.overlap(p, q)]
    moves = [(a, b) for a in (None, *ACTIONS) for b in (None, *ACTIONS)]
    stride = 1 if motion == "cells" else len(pairs) // 4000  # pixels: 4000 pairs of positions, spread over all
    for pos in pairs[::stride]:
        for a in moves:
            assert w.step_many(pos, a) == w.step(pos, a), (pos, a)


# --- the rule by hand (cells: one block fills its cell) -----------------------------------------------
ROOM = world("#######", "#A.B.C#", "#.....#", "#.....#", "#a.b.c#", "#######")  # the states are set by hand


def test_three_blocks_contending_for_one_cell_are_all_refused():
    w = make_world(ROOM, "cells")
    r = w.step(((2, 2), (2, 4), (3, 3)), ("right", "left", "up"))
    assert r.positions == ((2, 2), (2, 4), (3, 3)) and r.blocked == (True, True, True)


def test_two_contend_and_the_third_takes_another_place():
    w = make_world(ROOM, "cells")
    r = w.step(((2, 2), (2, 4), (3, 3)), ("right", "left", "down"))
    assert r.positions == ((2, 2), (2, 4), (4, 3)) and r.blocked == (True, True, False)


def test_a_queue_waits_behind_a_block_that_is_refused():
    """C follows B, B follows A; A is refused by the wall (a bump): B and C wait, one after the other."""
    w = make_world(world("######", "#ABC.#", "#abc.#", "######"), "cells")
    r = w.step(((1, 1), (1, 2), (1, 3)), ("left", "left", "left"))
    assert r.positions == ((1, 1), (1, 2), (1, 3))
    assert r.bumped == (True, False, False) and r.blocked == (False, True, True)


def test_a_queue_moves_together_when_its_head_can():
    w = make_world(world("######", "#ABC.#", "#abc.#", "######"), "cells")
    r = w.step(((1, 1), (1, 2), (1, 3)), ("right", "right", "right"))
    assert r.positions == ((1, 2), (1, 3), (1, 4)) and r.blocked == (False, False, False)


def test_four_blocks_turning_round_a_square_all_move():
    """Each follows into the place the next leaves, and none runs into a staying block."""
    w = make_world(world("#######", "#A.B.C#", "#..D..#", "#.....#", "#a.bdc#", "#######"), "cells")
    r = w.step(((2, 2), (2, 3), (3, 3), (3, 2)), ("right", "down", "left", "up"))
    assert r.positions == ((2, 3), (3, 3), (3, 2), (2, 2)) and not any(r.blocked)


def test_three_blocks_contending_in_pixels_are_all_refused():
    """Flush left of, right of and below one place, all three moving into it: left and right each
    contend with the one below (neither into the other's place: both refused); without the one below
    the two pass, 32 px apart."""
    w = make_world(ROOM, "pixels")
    x, y = w.position_in((2, 3))
    three = ((x - 18, y), (x + 18, y), (x, y + 18))
    r = w.step(three, ("right", "left", "up"))
    assert r.positions == three and r.blocked == (True, True, True)
    r = w.step(three, ("right", "left", None))
    assert r.positions == ((x - 16, y), (x + 16, y), (x, y + 18)) and not any(r.blocked)


def test_a_done_block_stays_in_the_way_of_the_others():
    w = make_world(world("######", "#Aa..#", "#..B.#", "#.Cbc#", "######"), "cells")
    r = w.step(((1, 2), (2, 2), (3, 2)), ("right", "up", "up"))
    assert r.positions == ((1, 2), (2, 2), (3, 2)), "A is home: its action is ignored, B runs into it, C into B"
    assert r.blocked == (False, True, True)
