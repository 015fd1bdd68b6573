"""``--autoplay`` plans a demonstration ahead (ui/autopilot.py, issue 26's 4-block speed): the keys are those
of planning at every tick, recorded before the change in tests/data/golden/autopilot/keys.json (the code
of 390d0cc, a whole game per case, the calls in the game screen's order: one for the first key, then one
before each tick); and the 4-block demonstrator's faster roll-forward of the other blocks
(learning/demonstrator.py, ``GroupDemonstrator._others_trail``) is :meth:`World.step`'s, tick for tick.

``BIBR_UPDATE_GOLDEN=1`` rewrites the file from the unplanned path (only for an intended change of the
scripted demonstrator, said in the commit)."""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import pytest

from bibr_tui.learning.demonstrator import GroupDemonstrator
from bibr_tui.learning.rollout import follow_policy
from bibr_tui.study.game import ArbitraryPolicy, Game, GameSettings
from bibr_tui.study.seeds import derive
from bibr_tui.ui.autopilot import Autopilot
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden" / "autopilot" / "keys.json"
UPDATE_GOLDEN = os.environ.get("BIBR_UPDATE_GOLDEN") == "1"

#: case -> (map, motion, method, group size, demonstrations per round, rounds); game seed 1
CASES = {
    "quad-doorway ibr k2": ("quad-doorway", "pixels", "ibr", 2, 1, 2),
    "quad-doorway cells k2": ("quad-doorway", "cells", "ibr", 2, 1, 2),
    "trio-doorway ibr k1": ("trio-doorway", "pixels", "ibr", 1, 1, 3),
    "symmetric joint": ("symmetric", "pixels", "joint", 1, 2, 1),
    "symmetric bibr": ("symmetric", "pixels", "bibr", 1, 2, 2),
    "trio-cells ibr k1": ("trio-cells", "cells", "ibr", 1, 1, 3),
}
#: the cases of the quick run, and all (the 4-block pixel game plans for seconds: slow)
QUICK = [c for c in CASES if c != "quad-doorway ibr k2"]
ALL = [*QUICK, pytest.param("quad-doorway ibr k2", marks=pytest.mark.slow)]


def _game(case: str) -> Game:
    name, motion, method, k, demos, rounds = CASES[case]
    w = make_world(resolve_map(name), motion)
    return Game(w, method, label="x", seed=1, index=1,
                settings=GameSettings(group_size=k, demos_per_round=demos, max_rounds=rounds, motion=motion,
                                      stop_on_success=False))


def game_keys(case: str, *, plan: bool, max_ticks: int = 3000, pilots: list | None = None) -> list[str]:
    """Every demonstration's keys (``tick:key``) of a whole game under the autopilot, seeded as the game
    screen seeds it; ``plan``: planned ahead, as ``--autoplay`` does; ``pilots``: gets each autopilot."""
    g = _game(case)
    out = []
    while not g.over:
        n = len(g.current_round.demonstrations)
        live = g.new_demonstration()
        pilot = Autopilot(g.world, live, seed=derive(1, "demonstrator", g.index, 1000 + n))
        if plan:
            pilot.plan(max_ticks)
        if pilots is not None:
            pilots.append(pilot)
        keys = [f"0:{key}" for key in pilot.keys() if live.press(key, 0.0)]
        tick = 0
        while live.started and not live.finished and tick < max_ticks:
            keys += [f"{tick}:{key}" for key in pilot.keys() if live.press(key, 20.0 * tick)]
            live.tick(20.0 * tick)
            tick += 1
        out.append(" ".join(keys))
        g.add_demonstration(live.finish("complete" if live.finished else "timed_out"))
        if g.demonstrations_needed == 0:
            g.learn()
    return out


def _golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("case", ALL)
def test_the_autopilots_keys_are_the_recorded_ones(case):
    keys = game_keys(case, plan=False)
    if UPDATE_GOLDEN:
        data = _golden() if GOLDEN.exists() else {}
        data[case] = keys
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(json.dumps(data, indent=1) + "\n")
    assert keys == _golden()[case]


@pytest.mark.parametrize("case", ALL)
def test_planned_ahead_the_keys_are_the_same_and_every_call_is_looked_up(case):
    pilots: list[Autopilot] = []
    assert game_keys(case, plan=True, pilots=pilots) == _golden()[case]
    assert pilots and all(p.planned and p._on_plan for p in pilots)  # no call planned on the spot


def test_a_live_game_that_leaves_the_plan_gets_the_keys_of_planning_on_the_spot():
    """A key the game holds back (a pause, a terminal too small) leaves the plan: from then on the keys are
    an unplanned autopilot's that saw the same calls."""
    def run(plan: bool) -> tuple[list[str], Autopilot]:
        g = _game("trio-doorway ibr k1")
        live = g.new_demonstration()
        pilot = Autopilot(g.world, live, seed=5)
        if plan:
            pilot.plan(3000)
        keys = [f"0:{k}" for k in pilot.keys() if live.press(k, 0.0)]
        tick = turns = 0
        while not live.finished and tick < 3000:
            got = pilot.keys()
            turns += bool(got)
            if got and turns != 2:  # the second turn's keys are held back
                keys += [f"{tick}:{k}" for k in got if live.press(k, 20.0 * tick)]
            live.tick(20.0 * tick)
            tick += 1
        assert live.finished
        return keys, pilot

    planned, pilot = run(True)
    assert not pilot._on_plan
    assert planned == run(False)[0]


def test_plan_reads_the_live_demonstration_only():
    g = _game("quad-doorway cells k2")
    live = g.new_demonstration()
    pilot = Autopilot(g.world, live, seed=1)
    before = (live.positions, list(live.headings), live.started, list(live.recorder.keys), len(live.ticks))
    pilot.plan(3000)
    assert (live.positions, list(live.headings), live.started, list(live.recorder.keys), len(live.ticks)) == before
    assert pilot.planned and len(pilot._plan) > 2


def test_a_cancelled_plan_stops_and_the_calls_past_it_plan_on_the_spot():
    g = _game("trio-doorway ibr k1")
    live = g.new_demonstration()
    calls = iter(range(10 ** 6))
    pilot = Autopilot(g.world, live, seed=1)
    pilot.plan(3000, cancelled=lambda: next(calls) >= 5)
    assert len(pilot._plan) == 6  # the first key and five ticks
    other = Autopilot(g.world, g.new_demonstration(), seed=1)
    for tick in range(12):
        ours, theirs = pilot.keys(), other.keys()
        assert ours == theirs
        for k in ours:
            live.press(k, 20.0 * tick)
            other.live.press(k, 20.0 * tick)
        live.tick(20.0 * tick)
        other.live.tick(20.0 * tick)
    assert not pilot._on_plan


def _reference_trail(w, others, positions, group, horizon):
    """The roll-forward as it was written before: every block outside ``group`` on follow_policy,
    World.step each tick, until a tick leaves everyone where they were."""
    n = len(positions)
    pos = tuple(positions)
    trail = [pos]
    for _ in range(horizon):
        acts = tuple(None if j in group else follow_policy(w, j, others[j], pos) for j in range(n))
        nxt = w.step(pos, acts).positions if any(a is not None for a in acts) else pos
        if nxt == pos:
            break
        pos = nxt
        trail.append(pos)
    return trail


class _Chase:
    """A policy that heads for another block (the longer way first): blocks that meet, head on or side by side."""

    def __init__(self, world, me: int, target: int):
        self.w, self.me, self.target = world, me, target

    def __call__(self, positions) -> str:
        (x0, y0), (x1, y1) = positions[self.me], positions[self.target]
        if not self.w.pixels:
            (y0, x0), (y1, x1) = (x0, y0), (x1, y1)  # cells are (row, column)
        dx, dy = x1 - x0, y1 - y0
        if abs(dx) >= abs(dy):
            return "right" if dx > 0 else "left"
        return "down" if dy > 0 else "up"


@pytest.mark.parametrize("motion", ["pixels", "cells"])
@pytest.mark.parametrize("name", ["quad-doorway", "trio-doorway"])
def test_the_fast_roll_forward_is_world_steps(name, motion):
    """Random joint states (every block on a free position, none overlapping), random groups, the others on
    arbitrary policies (a move per state, drawn) or chasing another block (they meet each other and the
    group), or holding."""
    w = make_world(resolve_map(name), motion)
    rng = random.Random(7)
    spots = w.all_positions()
    n = w.n_blocks
    cases = 120 if w.pixels else 300  # (a pixel trail is up to 80 ticks)
    checked = met = 0
    for case in range(cases):
        pos: list = []
        while len(pos) < n:
            p = rng.choice(spots)
            if not any(w.overlap(p, q) for q in pos):
                pos.append(p)
        group = tuple(sorted(rng.sample(range(n), rng.choice((1, 2)))))
        others = [None if j in group or rng.random() < 0.15
                  else ArbitraryPolicy(1000 * case + j) if rng.random() < 0.3
                  else _Chase(w, j, rng.choice([k for k in range(n) if k != j])) for j in range(n)]
        d = GroupDemonstrator(w, group, others, seed=1)
        horizon = d.LOOKAHEAD_CELLS * w.motion.ticks_per_cell
        want = _reference_trail(w, others, tuple(pos), group, horizon)
        assert d._others_trail(tuple(pos), group, horizon) == want, (case, pos, group)
        checked += 1
        met += any(any(w.step(a, tuple(None if j in group else follow_policy(w, j, others[j], a)
                                       for j in range(n))).blocked) for a in want)
    assert checked == cases and met > cases // 3  # blocks refused by another: World.step's rules, not every move taken


@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_a_tick_of_free_moves_is_what_the_rules_give(motion, monkeypatch):
    """World.step's every-move-taken answer for a tick in which no move meets another block
    (World.moves_free, which the roll-forward above leans on) against the rules alone: blocks close
    together (a step or two apart: swaps, head-on meetings, following, pushing into one that waits),
    random actions; the same positions, bumps and refusals, and both answers are exercised."""
    from bibr_tui.world.motion import World

    w = make_world(resolve_map("quad-doorway"), motion)
    rng = random.Random(11)
    spots = w.all_positions()
    places = set(spots)
    # another block's place: up to 3 steps past touching one already placed (pixels: a block's side plus
    # 3 steps; cells: 3 cells)
    unit, reach = (w.motion.step_px, w.motion.block_px // w.motion.step_px + 3) if w.pixels else (1, 3)
    seen = {True: 0, False: 0}
    for _ in range(3000):
        pos: list = [rng.choice(spots)]
        while len(pos) < w.n_blocks:
            x, y = rng.choice(pos)
            p = (x + unit * rng.randint(-reach, reach), y + unit * rng.randint(-reach, reach))
            if p not in places:
                p = rng.choice(spots)
            if not any(w.overlap(p, q) for q in pos):
                pos.append(p)
        acts = tuple(rng.choice([None, "up", "down", "left", "right"]) for _ in pos)
        free = w.moves_free(tuple(pos), w._targets(tuple(pos), acts)[0])
        seen[free] += 1
        got = w.step_many(tuple(pos), acts)
        with monkeypatch.context() as m:
            m.setattr(World, "moves_free", lambda self, positions, targets: False)
            want = w.step_many(tuple(pos), acts)
        assert got == want, (pos, acts)
    assert min(seen.values()) > 300, seen
