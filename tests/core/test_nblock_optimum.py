"""The exact joint optimum (issue 26 item 1; bibr_tui.world.paths.joint_optimum) against an exhaustive
dynamic programme over every joint state and every joint action, on tiny maps; and on the bundled
trio-cells map, its plan replayed through the dynamics."""

from __future__ import annotations

import time
from itertools import permutations, product

import pytest

from bibr_tui.world import maps
from bibr_tui.world.motion import ACTIONS, make_world
from bibr_tui.world.paths import JointOptimum, joint_optimum
from helpers import world


def exhaustive_optimum(w) -> int | None:
    """The fewest total steps home from the starts, by value iteration over every joint state of
    distinct cells and every joint action (no heuristic, no search order): V(home) = 0, V(s) = min
    over the actions of (blocks not home) + V(next), repeated until nothing changes."""
    n, goals = w.n_blocks, w.map.goals
    states = list(permutations(sorted(w.map.free), n))
    table = {}
    for s in states:
        home = [s[i] == goals[i] for i in range(n)]
        acts = product(*[(None,) if home[i] else (None, *ACTIONS) for i in range(n)])
        table[s] = (home.count(False), {w.step(s, a).positions for a in acts})
    inf = float("inf")
    value = {s: 0 if cost == 0 else inf for s, (cost, _) in table.items()}
    changed = True
    while changed:
        changed = False
        for s, (cost, nexts) in table.items():
            if cost:
                v = cost + min(value[t] for t in nexts)
                if v < value[s]:
                    value[s] = v
                    changed = True
    v = value[w.starts]
    return None if v == inf else int(v)


TINY = {
    # found by a random search over tiny maps for a joint optimum above the blocks' distances alone
    # (8 against 6, and 12 against 7): the blocks must give way to each other
    "three blocks, eight cells": world("#####", "##b.#", "#caC#", "#AB.#", "#####"),
    "three blocks, ten cells": world("######", "#Aab.#", "##.#C#", "#.c.B#", "######"),
    "two blocks round a ring": world("#####", "#A.b#", "#.#.#", "#B.a#", "#####"),
    "two blocks head-on in two lanes": world("#######", "#Ab.aB#", "#.....#", "#######"),
}


@pytest.mark.parametrize("name", sorted(TINY))
def test_the_search_finds_the_exhaustive_optimum(name):
    w = make_world(TINY[name], "cells")
    found = joint_optimum(w)
    assert found is not None and found.steps == exhaustive_optimum(w)
    assert _replayed(w, found) == (w.map.goals, list(found.block_steps))


def _replayed(w, opt: JointOptimum) -> tuple[tuple, list[int]]:
    pos, steps = w.starts, [0] * w.n_blocks
    for acts in opt.actions:
        for i in range(w.n_blocks):
            steps[i] += not w.done(i, pos[i])
        pos = w.step(pos, acts).positions
    return pos, steps


def test_the_trio_cells_optimum_is_a_plan_that_brings_every_block_home_at_its_steps():
    w = make_world(maps.resolve_map("trio-cells"), "cells")
    t = time.process_time()
    opt = joint_optimum(w)
    first = time.process_time() - t
    assert first <= 5.0, f"{first:.2f} s of CPU (issue 26: at most 5 s)"
    end, steps = _replayed(w, opt)
    assert end == w.map.goals and tuple(steps) == opt.block_steps and sum(steps) == opt.steps
    alone = sum(w.map.distances_to(w.map.goals[i])[w.starts[i]] for i in range(3))
    assert opt.steps > alone, "the doorway costs the blocks steps: coordination is needed"
    t = time.process_time()
    assert joint_optimum(w) is opt and time.process_time() - t < 0.01, "cached by map"


def test_the_optimum_of_a_two_block_map_is_the_joint_value_table_s():
    """The scripted demonstrator's joint value table (cells) is the same quantity for two blocks."""
    from bibr_tui.learning.demonstrator import JointValues

    for name in ("symmetric", "asymmetric", "pilot"):
        w = make_world(maps.resolve_map(name), "cells")
        assert joint_optimum(w).steps == JointValues.of(w.map).value(w.starts)


def test_the_pixel_model_and_large_maps_are_refused():
    with pytest.raises(ValueError, match="cells model only"):
        joint_optimum(make_world(maps.resolve_map("trio-cells"), "pixels"))
    with pytest.raises(ValueError, match="274560 joint states"):
        joint_optimum(make_world(maps.resolve_map("trio-doorway"), "cells"))
