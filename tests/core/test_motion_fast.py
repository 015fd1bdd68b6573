"""Equality tests of the two-block fast paths of a tick (issue 27 item 3): ``World._step_two_pixels`` gives
what the rule-by-rule ``World._step_two`` gives, and ``EpisodeRecorder``'s unrolled two-block tick records
what the general one records, on every bundled two-block map, on positions near each other (where the
rules between the blocks decide) and far apart; the unrolled two-block count of the metrics counts what
the general loop counts."""

from __future__ import annotations

import itertools
import random

import pytest

from bibr_tui.world.episode import EpisodeRecorder, MetricsCounter, Tick, _new_tick
from bibr_tui.world.maps import bundled_map_paths, resolve_map
from bibr_tui.world.motion import ACTIONS, MAX_PIXEL_COLS, MAX_PIXEL_ROWS, make_world

#: the bundled two-block maps the pixel model takes (the large ones are for the cells model)
TWO_BLOCK_MAPS = [n for n in bundled_map_paths() if len(resolve_map(n).starts) == 2
                  and resolve_map(n).height <= MAX_PIXEL_ROWS and resolve_map(n).width <= MAX_PIXEL_COLS]
CHOICES = (None, *ACTIONS)


def _pairs(world, n: int, seed: int):
    """``n`` pairs of positions: half with the second block within a block's side of the first (or on
    it), the rest anywhere; goal cells' positions among them (done blocks)."""
    rng = random.Random(seed)
    every = world.all_positions()
    b = world.motion.block_px
    near = {p: [q for q in every if abs(p[0] - q[0]) <= b + 2 and abs(p[1] - q[1]) <= b + 2] for p in
            rng.sample(every, min(len(every), n))}
    out = [(p, rng.choice(qs)) for p, qs in near.items()]
    out += [(rng.choice(every), rng.choice(every)) for _ in range(n)]
    out += [(world.starts[0], world.starts[1]), (world.starts[1], world.starts[0])]
    goals = [q for q in every if world.done(0, q) or world.done(1, q)]
    out += [(g, rng.choice(every)) for g in goals] + [(rng.choice(every), g) for g in goals]
    return out


@pytest.mark.parametrize("name", TWO_BLOCK_MAPS)
def test_the_inline_pixel_step_of_two_blocks_is_the_rule_by_rule_step(name):
    """Every pair of actions (and none) on ~600 pairs of positions: the same positions, bumps and
    refusals, element by element and type by type."""
    w = make_world(resolve_map(name), "pixels")
    for positions in _pairs(w, 300, seed=len(name)):
        for actions in itertools.product(CHOICES, repeat=2):
            fast = w._step_two_pixels(positions, actions)
            plain = w._step_two(positions, actions)
            assert fast == plain, (positions, actions)
            assert [type(v) for v in (*fast.bumped, *fast.blocked)] == [bool] * 4
            assert w.step(positions, actions) == plain


def _plain_tick(world, positions, actions, controllers, t_ms) -> tuple[Tick, tuple]:
    """EpisodeRecorder.tick's general rule: done blocks get a null action and the controller ``done``."""
    acts, ctrl = list(actions), list(controllers)
    for i in range(2):
        if world.done(i, positions[i]):
            acts[i], ctrl[i] = None, "done"
    r = world._step_two(positions, tuple(acts))
    return Tick(t_ms, positions, tuple(acts), tuple(ctrl), r.bumped, r.blocked), r.positions


@pytest.mark.parametrize("name", ["symmetric", "asymmetric", "pilot-spiral"])
def test_the_unrolled_two_block_tick_records_what_the_general_rule_records(name):
    """A long random walk of both blocks (random actions, some null, some done): every recorded tick and
    every next position equal the general rule's; the tick made slot by slot equals the dataclass's."""
    w = make_world(resolve_map(name), "pixels")
    rng = random.Random(name)
    rec = EpisodeRecorder(w, "demonstration")
    for k in range(4000):
        if k % 500 == 0:  # jump somewhere else now and then (near the goals too)
            rec.positions = rng.choice(_pairs(w, 20, seed=k))
        before = rec.positions
        actions = (rng.choice(CHOICES), rng.choice(CHOICES))
        controllers = (rng.choice(("human", "policy")), rng.choice(("human", "policy", "hold")))
        expect, after = _plain_tick(w, before, actions, controllers, k * 20.0)
        got = rec.tick(actions, controllers, k * 20.0)
        assert got == expect and type(got) is Tick
        assert rec.positions == after
    assert _new_tick(1.0, ((6, 6), (36, 6)), ("up", None), ("human", "done"), (False, False), (True, False)) == \
        Tick(1.0, ((6, 6), (36, 6)), ("up", None), ("human", "done"), (False, False), (True, False))


def test_the_unrolled_tick_refuses_an_unknown_action_as_the_general_one_does():
    w = make_world(resolve_map("symmetric"), "pixels")
    rec = EpisodeRecorder(w, "demonstration")
    with pytest.raises(ValueError, match="unknown action 'north'"):
        rec.tick(("north", None), ("human", "policy"), 0.0)
    with pytest.raises(ValueError, match="unknown action 'south'"):
        rec.tick(("up", "south"), ("human", "policy"), 0.0)
    assert rec.ticks == [] and rec.positions == w.starts


def _random_ticks(world, rng: random.Random, n: int) -> list[Tick]:
    """``n`` recorded ticks of a random walk (runs of one action, so that bumps come in runs), with
    jumps near the goals now and then."""
    rec = EpisodeRecorder(world, "demonstration")
    acts = [None, None]
    for k in range(n):
        if k % 300 == 0:
            rec.positions = rng.choice(_pairs(world, 20, seed=k))
        for i in (0, 1):
            if rng.random() < 0.15:
                acts[i] = rng.choice(CHOICES)
        rec.tick(tuple(acts), ("human", "policy"), k * 20.0)
    return rec.ticks


@pytest.mark.parametrize("per_hit", [False, True])
def test_the_unrolled_two_block_count_is_the_general_count(per_hit):
    """MetricsCounter.extend of two blocks (unrolled) against the general loop (which ``every`` takes),
    in one go and in pieces, per tick and per hit."""
    w = make_world(resolve_map("symmetric"), "pixels")
    ticks = _random_ticks(w, random.Random(per_hit), 3000)
    fast, plain = MetricsCounter(w.done, 2, per_hit), MetricsCounter(w.done, 2, per_hit)
    every: list = []
    for lo in range(0, len(ticks), 700):
        got, want = fast.extend(ticks[lo:lo + 700]), plain.extend(ticks[lo:lo + 700], every)
        assert got == want and every[-1] == want
        assert (fast.last, fast.pushing, fast.n_ticks) == (plain.last, plain.pushing, plain.n_ticks)
    assert all(v > 0 for v in (*got.steps, *got.turns, *got.bumps, *got.collisions))


# --- sixth round: World.done inline (the goal boxes) --------------------------------------------------------


@pytest.mark.parametrize("name", TWO_BLOCK_MAPS)
def test_the_inline_home_tests_are_world_done(name):
    """The recorder's tick, ``done`` and ``all_done`` and ``follow_policy``, which test a pixel block's goal
    box inline (``World.goal_boxes``), answer as ``World.done`` (and the general tick) on ~600 pairs of
    positions, every goal position among them, and on the boxes' edges (a pixel and a step either side)."""
    from bibr_tui.learning.rollout import follow_policy

    w = make_world(resolve_map(name), "pixels")
    rec = EpisodeRecorder(w, "demonstration")
    pairs = _pairs(w, 300, seed=len(name) + 1)
    s = w.motion.step_px
    for x0, y0, x1, y1 in w.goal_boxes:  # just inside and just outside each edge of each box
        edges = [(x, y) for x in (x0 - s, x0 - 1, x0, x1, x1 + 1, x1 + s) for y in (y0 - s, y0 - 1, y0, y1, y1 + 1)]
        pairs += [(p, q) for p in edges for q in (w.starts[1], (x0, y0))]
        pairs += [(q, p) for p in edges for q in (w.starts[0], (x0, y0))]
    homes = 0
    for k, positions in enumerate(pairs):
        actions = (CHOICES[k % 5], CHOICES[(k // 5) % 5])
        expect, after = _plain_tick(w, positions, actions, ("human", "policy"), 20.0)
        rec.positions = positions
        assert rec.tick(actions, ("human", "policy"), 20.0) == expect and rec.positions == after, positions
        rec.positions = positions
        want = (w.done(0, positions[0]), w.done(1, positions[1]))
        assert (rec.done(0), rec.done(1)) == want, positions
        assert rec.all_done == (want[0] and want[1])
        for i in (0, 1):
            assert follow_policy(w, i, lambda _s: "up", positions) == (None if want[i] else "up"), (i, positions)
        assert follow_policy(w, 0, None, positions) is None
        homes += want[0] + want[1]
    assert homes > 50


@pytest.mark.parametrize("per_hit", [False, True])
@pytest.mark.parametrize("name", ["symmetric", "asymmetric"])
def test_the_metrics_count_with_the_goal_boxes_is_the_count_with_done(name, per_hit):
    """MetricsCounter with the world's goal boxes (done inline, as compute_metrics counts a pixel
    episode) counts what it counts with ``World.done`` alone, and compute_metrics is that count."""
    from bibr_tui.world.episode import compute_metrics

    w = make_world(resolve_map(name), "pixels")
    ticks = _random_ticks(w, random.Random(name + str(per_hit)), 3000)
    boxed, plain = MetricsCounter(w.done, 2, per_hit, w.goal_boxes), MetricsCounter(w.done, 2, per_hit)
    assert boxed.boxes is not None and plain.boxes is None
    for lo in range(0, len(ticks), 700):
        assert boxed.extend(ticks[lo:lo + 700]) == plain.extend(ticks[lo:lo + 700])
    got = boxed.metrics()
    assert got.steps[0] < len(ticks) and got.steps[1] < len(ticks)  # some ticks at home
    assert compute_metrics(w, ticks, bump_count="hit" if per_hit else "tick") == got
    cells = make_world(resolve_map(name), "cells")
    assert cells.goal_boxes is None and MetricsCounter(cells.done, 2, per_hit, cells.goal_boxes).boxes is None
