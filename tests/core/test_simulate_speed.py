"""Equality tests of the speed work on simulated participants (issue 27 item 3): each shortcut gives what
the plain computation gives, on states of real games."""

from __future__ import annotations

import dataclasses
import json
import math
import random

import pytest

from bibr_tui.learning.demonstrator import JointValues, PixelDemonstrator
from bibr_tui.learning.policy import fit_policy
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.participant import Person, play_person_game
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.episode import Tick, ticks_json_text
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world


@pytest.fixture(scope="module")
def pixel_game() -> Game:
    """A BIBR game on the symmetric pixel map after two rounds (both blocks have a forest)."""
    w = make_world(resolve_map("symmetric"), "pixels")
    g = Game(w, "bibr", label="s", seed=5, index=1, settings=GameSettings(max_rounds=2, stop_on_success=False))
    play_person_game(g, 5, Person(), on_change=None)
    assert all(p is not None for p in g.policies)
    return g


def _states(world, n: int, seed: int):
    rng = random.Random(seed)
    every = world.all_positions()
    out = []
    while len(out) < n:
        a, b = rng.choice(every), rng.choice(every)
        if not world.overlap(a, b):
            out.append((a, b))
    return out


def _inside(rng: random.Random, lo, hi, x, span: int) -> tuple[int, ...]:
    """A feature vector drawn from the box (lo, hi], each feature within ``span`` of ``x``'s."""
    out = []
    for f, v in enumerate(x):
        a = v - span if math.isinf(lo[f]) else max(math.floor(lo[f]) + 1, v - span)
        b = v + span if math.isinf(hi[f]) else min(math.floor(hi[f]), v + span)
        out.append(rng.randint(a, b))
    return tuple(out)


@pytest.mark.parametrize("own", [None, 0, 1, "game"])
def test_a_forest_s_region_holds_its_answer_for_every_state_inside(pixel_game, own):
    """ForestPolicy.region: every state whose features lie in the box gets the region's action (forests
    on random labels, of either features, and a real game's)."""
    w = pixel_game.world
    rng = random.Random(str(own))
    if own == "game":
        policy = pixel_game.policies[1]
    else:
        rows, labels = [], []
        for a, b in _states(w, 300, 11):
            rows.append([*a, *b] if own is None else list((a, b)[own]))
            labels.append(rng.choice(["up", "down", "left", "right"]))
        policy = fit_policy(rows, labels, random_state=3, own=own)
    wider = 0
    for s in _states(w, 60, 12):
        action, lo, hi = policy.region(s)
        assert action == policy(s)
        x = (*s[0], *s[1]) if own in (None, "game") else s[own]
        assert all(lo[f] < x[f] <= hi[f] for f in range(len(x)))
        for _ in range(20):
            t = _inside(rng, lo, hi, x, 40)
            wider += t != x
            state = (t[0:2], t[2:4]) if len(t) == 4 else ((t if own == 0 else s[0]), (t if own == 1 else s[1]))
            assert policy(state) == action, (s, state)
    assert wider > 300


def test_the_look_ahead_by_regions_is_the_policy_stepped_tick_by_tick(pixel_game):
    """The other block's predicted path asked of the forest only at a region's edge equals the path
    with the forest asked every tick (the same policy, hidden behind a plain function)."""
    w = pixel_game.world
    policies = tuple(pixel_game.policies)
    plain = tuple((lambda s, p=p: p(s)) for p in policies)
    fast = PixelDemonstrator(w, (0,), policies, seed=1)
    slow = PixelDemonstrator(w, (0,), plain, seed=1)
    horizon = fast.LOOKAHEAD_CELLS * w.motion.ticks_per_cell
    moving = 0
    for s in _states(w, 300, 13):
        for i in (0, 1):
            fast.demonstrated = slow.demonstrated = (i,)
            got, want = fast._other_path(i, s, horizon), slow._other_path(i, s, horizon)
            assert got == want, (i, s)
            moving += got[-1] != got[0]
    assert moving > 50


def _plain_predicted(demo, i, positions, cell):
    """PixelDemonstrator._predicted as first written: every tick's cells, each cell-step's the union of
    its ticks'."""
    w = demo.world
    span = w.motion.ticks_per_cell
    horizon = demo.LOOKAHEAD_CELLS * span
    ticks_cells = [frozenset(w.cells_under(p)) for p in demo._other_path(i, positions, horizon)]
    occupied = [set().union(*ticks_cells[max(0, (T - 1) * span):min(horizon, (T + 1) * span) + 1])
                for T in range(demo.LOOKAHEAD_CELLS + 1)]
    final = frozenset(c for c in ticks_cells[-1] if c != cell)
    return occupied, demo.grid.distances_to(demo.grid.goals[i], final)


def test_the_look_ahead_s_cells_by_runs_are_those_tick_by_tick(pixel_game):
    """_predicted, which unites the runs of ticks that cover the same cells, gives each cell-step the
    cells the union over its ticks gives, and the same distances beyond the look-ahead."""
    w = pixel_game.world
    demo = PixelDemonstrator(w, (0,), tuple(pixel_game.policies), seed=1)
    moving = 0
    for s in _states(w, 300, 15):
        for i in (0, 1):
            cell = w.cell_of(s[i])
            got, want = demo._predicted(i, s, cell), _plain_predicted(demo, i, s, cell)
            assert got == want, (i, s)
            moving += len(set().union(*got[0])) > 4
    assert moving > 50


def test_the_look_ahead_s_answers_kept_for_the_forest_are_those_computed_afresh(pixel_game):
    """Demonstrations of one game share the look-ahead's answers around the other block's forest: each
    demonstrator (its own seed) gives, on states met before by others, the first step a demonstrator on
    a world of its own (no shared answers) computes."""
    w = pixel_game.world
    policies = tuple(pixel_game.policies)
    states = _states(w, 150, 16)
    met = 0
    for seed in (1, 2, 3):
        shared = PixelDemonstrator(w, (0,), policies, seed=seed)
        fresh = PixelDemonstrator(make_world(resolve_map("symmetric"), "pixels"), (0,), policies, seed=seed)
        for s in states:
            for i in (0, 1):
                cell = w.cell_of(s[i])
                for heading in (None, "up", "left"):
                    got = shared._space_time_step(i, s, cell, heading)
                    assert got == fresh._space_time_step(i, s, cell, heading), (seed, i, s, heading)
                met += ("first", i, s, shared.LOOKAHEAD_CELLS) in shared._look_ahead_table(i)
    assert met > 500


def _plain_text(ep, world) -> str:
    return json.dumps(ep.to_json(world), ensure_ascii=False, separators=(",", ":"))


def test_an_episode_s_text_is_json_dumps_of_its_record(pixel_game):
    """Episode.to_json_text writes the ticks without a dict a tick: the same bytes as json.dumps of
    to_json, for every demonstration and rollout of a real game."""
    w = pixel_game.world
    episodes = [e for r in pixel_game.rounds for e in (*r.demonstrations, r.rollout) if e is not None]
    assert len(episodes) >= 10
    for ep in episodes:
        assert dataclasses.replace(ep).to_json_text(w) == _plain_text(dataclasses.replace(ep), w)


@pytest.mark.parametrize("tick", [
    Tick(40, ((0, 0), (30, 2)), ("up", None), ("human", "policy"), (False, True), (False, False)),
    Tick(0.5, ((0, 0), (30, 2), (60, 4)), ("up", None, "left"), ("human", "hold", "done"), (False,) * 3,
         (True, False, True)),
    Tick(float("inf"), ((0, 0), (30, 2)), (None, None), ("hold", "hold"), (False, False), (False, False)),
    Tick(20.0, ((3, 0), (30, 2)), ("ü\"p", None), ("hold", "hold"), (False, False), (False, False)),
    Tick(20.0, ((3, 0), (30, 2)), (None, None), ("hold", "hold"), (1, False), (False, 0)),
    Tick(True, ((3, 0), (30, 2)), (None, None), ("hold", "hold"), (False, False), (False, False)),
    Tick(20.0, ((3, True), (30, 2)), (None, None), ("hold", "hold"), (False, False), (False, False)),
    Tick(20.0, ((3, 0), (30, 2)), (None, "up", "down"), ("hold", "hold"), (False, False), (False, False)),
    Tick(20.0, ((3, 0), (30, 2)), (1, True), ("hold", None), (False, False), (False, False)),
])
def test_a_tick_s_text_is_json_dumps_of_its_record_whatever_its_types(tick):
    """The fast text where the types are the recorder's, json.dumps where they are not (ints for bools,
    an infinite or bool time, a word to escape)."""
    want = json.dumps([tick.to_json()] * 2, ensure_ascii=False, separators=(",", ":"))
    assert "[" + ticks_json_text([tick, tick]) + "]" == want


def _arrivals_backwards(demo: PixelDemonstrator, occupied, rest, goal):
    """The earliest arrival at ``goal`` from every cell at cell-step 1, backwards over the time-expanded
    cells (the demonstrator's computation before the forward pass of _arrivals_from)."""
    L = demo.LOOKAHEAD_CELLS
    later = {c: L + d for c, d in rest.items()}
    if goal in later:
        later[goal] = L
    cells = [(c, [n for _, n in demo._moves(c)]) for c in demo.grid.free if c != goal]
    for T in range(L - 1, 0, -1):
        now = {goal: T}
        blocked = occupied[T + 1]
        for c, nbrs in cells:
            best = None
            for n in nbrs:
                v = later.get(n)
                if v is not None and (best is None or v < best) and n not in blocked:
                    best = v
            if best is not None:
                now[c] = best
        later = now
    return later


def test_the_forward_arrivals_are_the_backward_ones(pixel_game):
    """_arrivals_from (one forward pass from the cells a block can step to) gives each of them the
    arrival the backward pass over every cell gives, around real predicted paths of the other block."""
    w = pixel_game.world
    demo = PixelDemonstrator(w, (0,), tuple(pixel_game.policies), seed=1, temperature=0.5)
    compared = late = 0
    for s in _states(w, 200, 14):
        for i in (0, 1):
            cell = w.cell_of(s[i])
            goal = demo.grid.goals[i]
            if cell == goal:
                continue
            occupied, rest = demo._predicted(i, s, cell)
            starts = [n for _, n in demo._moves(cell) if n not in occupied[1]]
            want = _arrivals_backwards(demo, occupied, rest, goal)
            got = demo._arrivals_from(starts, occupied, rest, goal)
            assert got == {n: want[n] for n in starts if n in want}, (i, s)
            compared += len(got)
            late += sum(v >= demo.LOOKAHEAD_CELLS for v in got.values())
    assert compared > 500 and late > 50  # arrivals inside the look-ahead and beyond it


def test_joint_play_s_cached_answers_are_the_uncached_ones():
    """JointValues keeps each state's candidates and softmax options: asked again (also at another
    temperature, then back), it answers as a fresh table does, draw for draw."""
    grid = resolve_map("symmetric")
    cached, rng = JointValues(grid), random.Random(3)
    cells = sorted(grid.free)
    heads = [None, "up", "down", "left", "right"]
    cases = []
    while len(cases) < 150:
        a, b = rng.choice(cells), rng.choice(cells)
        if a != b and not math.isinf(cached.value((a, b))):
            cases.append(((a, b), (rng.choice(heads), rng.choice(heads))))
    for temperature in (0.5, 2.0, 0.5):
        fresh = JointValues(grid)
        r1, r2 = random.Random(int(temperature * 10)), random.Random(int(temperature * 10))
        for _ in range(2):
            for s, h in cases:
                assert cached.best_headings(s, h, 7) == fresh.best_headings(s, h, 7)
                assert cached.softmax_headings(s, h, r1, temperature) == fresh.softmax_headings(s, h, r2, temperature)


# --- the collector: the imports frozen while participants are simulated ----------------------------------


def test_one_job_simulates_with_the_imports_frozen_and_unfreezes_them_after(tmp_path, monkeypatch):
    """simulate(jobs=1) runs its participants with what was there before them out of the cyclic collector's
    sight (gc.freeze: each full collection walked scikit-learn's 130,000 objects again), and puts it back
    when it is done; the files are those of the golden tests (test_simulate_golden.py)."""
    import gc

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study import simulate as sim
    from bibr_tui.study.protocol import parse_protocol
    from builders import SMALL_PROTOCOL

    seen = []
    worker = sim._worker
    monkeypatch.setattr(sim, "_worker", lambda t: (seen.append(gc.get_freeze_count()), worker(t))[1])
    assert gc.get_freeze_count() == 0
    sim.simulate(parse_protocol(SMALL_PROTOCOL, "<protocol>"), SessionStore(tmp_path), participants=2, seed=5,
                 noise=sim.NoiseModel())
    assert len(seen) == 2 and min(seen) > 1000
    assert gc.get_freeze_count() == 0


def test_freezing_leaves_what_another_froze_alone():
    """freeze_imports freezes nothing when something is frozen already (the caller's), so that its caller
    does not unfreeze what it did not freeze."""
    import gc

    from bibr_tui.study.simulate import freeze_imports

    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        assert freeze_imports() is False and gc.get_freeze_count() == frozen
    finally:
        gc.unfreeze()
    assert freeze_imports() is True and gc.get_freeze_count() > 0
    gc.unfreeze()


def test_the_pool_s_workers_start_with_the_imports_frozen():
    """Each worker of simulate's pool freezes its imports as it starts (the forkserver's fork has them)."""
    import gc

    from bibr_tui.study import simulate as sim

    ctx = sim.pool_context()
    try:
        with sim.worker_pool(1, ctx) as pool:
            assert pool.submit(gc.get_freeze_count).result() > 1000
    finally:
        sim._stop_server(ctx)


# --- fifth round: a tick's time text, the demonstrator's tick ---------------------------------------------


@pytest.mark.parametrize("times", [(0.0, -0.0, 0.0), (-0.0, 0.0), (20.0, 20, 20.0), (1e16, 0.1 + 0.2, 5e-324, 1e16),
                                   (40.0, 40.0, 1.0, True, 1.0)])
def test_a_tick_s_time_text_kept_from_before_is_json_dumps_of_it(times):
    """_tick_text keeps the text of a float time it has written (the same few thousand times in every
    session): a time written again, an int or bool equal to a kept float, -0.0 beside 0.0 — each is
    json.dumps's text."""
    for ms in times:
        tick = Tick(ms, ((3, 0), (30, 2)), ("up", None), ("human", "policy"), (False, False), (False, True))
        want = json.dumps([tick.to_json()], ensure_ascii=False, separators=(",", ":"))
        assert "[" + ticks_json_text([tick]) + "]" == want, ms


class _PlainDemonstrator(PixelDemonstrator):
    """The demonstrator's tick as written before the fifth round: intents asks _cell_actions for the
    blocks' cells and homes anew, _first_visit keeps its counts key by key."""

    def intents(self, positions, current=(None, None)):
        w = self.world
        acts = self._cell_actions(positions, current)
        out = [None, None]
        for i in self.demonstrated:
            if w.done(i, positions[i]):
                continue
            out[i] = self._execute(i, positions[i], w.cell_of(positions[i]), acts[i], current[i])
        return (out[0], out[1])

    def _first_visit(self, who, state):
        if self.temperature <= 0:
            return False
        if self._last.get(who) != state:
            self._last[who] = state
            self._visits[(who, state)] = self._visits.get((who, state), 0) + 1
            self._held[who] = 0
        self._held[who] += 1
        if self._held[who] > self._hold_ticks:
            self._visits[(who, state)] += 1
            self._held[who] = 0
        return self._visits[(who, state)] == 1


@pytest.mark.parametrize("demonstrated,temperature", [((0,), 0.0), ((1,), 0.7), ((0, 1), 0.7), ((0, 1), 0.0)])
def test_the_demonstrator_s_tick_is_the_plain_one(pixel_game, demonstrated, temperature):
    """PixelDemonstrator.intents (the blocks' cells and homes worked out once a tick, an intent to go on
    made once) and _first_visit (its counts in fewer look-ups) answer as the plain code does, tick for
    tick, along every recorded tick of a real game (states met again, held, home), and keep the same
    counts."""
    w = pixel_game.world
    policies = tuple(pixel_game.policies)
    fast = PixelDemonstrator(w, demonstrated, policies, seed=4, temperature=temperature)
    plain = _PlainDemonstrator(w, demonstrated, policies, seed=4, temperature=temperature)
    ticks = [t for r in pixel_game.rounds for e in r.demonstrations for t in e.ticks]
    assert len(ticks) > 1000
    turns = 0
    for t in ticks:
        current = (t.actions[0], t.actions[1])
        got, want = fast.intents(t.positions, current), plain.intents(t.positions, current)
        assert got == want, t
        turns += any(it is not None and it.heading != c for it, c in zip(got, current))
    assert (fast._visits, fast._held, fast._last) == (plain._visits, plain._held, plain._last)
    assert turns > 20


@pytest.mark.parametrize("own", [None, 1])
@pytest.mark.parametrize("labels", ["game", "random"])
@pytest.mark.parametrize("agent,seed", [(0, 2), (1, 3)])
def test_a_forest_asked_along_a_path_answers_as_its_trees_walked(pixel_game, own, labels, agent, seed):
    """ForestPolicy.__call__ answers a new state inside the last walked state's box without a walk: along
    every recorded tick of a real game, forwards and (a fresh policy) backwards, as a policy is asked in
    demonstrations and rollouts (a block a step a tick), its answers are those of every tree walked
    (ForestPolicy.walk) and of scikit-learn's predict, and most new states were answered by the box (a game's
    actions). The forests learn the game's actions of a block, or random ones (whose votes change at most splits)."""
    import numpy as np

    rng = random.Random(seed)
    rows, ys = [], []
    for r in pixel_game.rounds:
        for e in r.demonstrations:
            for t in e.ticks:
                if t.actions[agent] is not None:
                    rows.append([*t.positions[0], *t.positions[1]] if own is None else list(t.positions[own]))
                    ys.append(t.actions[agent] if labels == "game" else rng.choice(ACTIONS))
    path = [t.positions for r in pixel_game.rounds for e in (*r.demonstrations, r.rollout) if e is not None
            for t in e.ticks]
    assert len(path) > 2000
    for states in (path, path[::-1]):
        policy = fit_policy(rows, ys, random_state=seed, own=own)
        walks = 0
        region = policy.region

        def counted(positions, region=region):
            nonlocal walks
            walks += 1
            return region(positions)

        policy.region = counted
        got = [policy(s) for s in states]
        assert got == [policy.walk(s) for s in states]
        xs = np.asarray([[*s[0], *s[1]] if own is None else list(s[own]) for s in states], dtype=np.int64)
        assert got == [ACTIONS[int(k)] for k in policy.forest.predict(xs)]  # the classes: action indices
        if labels == "game":  # (random labels split almost every state from the next: a box a state)
            assert walks < len(set(states)) / 2


def test_no_participant_freezes_nothing(tmp_path, monkeypatch):
    """simulate with nothing to do imports and freezes nothing (scikit-learn's import is seconds of CPU)."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study import simulate as sim
    from bibr_tui.study.protocol import parse_protocol
    from builders import SMALL_PROTOCOL

    calls = []
    monkeypatch.setattr(sim, "freeze_imports", lambda: calls.append(1) or True)
    assert sim.simulate(parse_protocol(SMALL_PROTOCOL, "<protocol>"), SessionStore(tmp_path), participants=0,
                        seed=5, noise=sim.NoiseModel()) == []
    assert calls == []


# --- sixth round: the fit's generators made once --------------------------------------------------------------


def test_forests_fitted_one_after_another_and_in_threads_are_sklearn_s():
    """fast_forest seeds this thread's three generators, made once, before every use (it made three a fit):
    fits in a row (the generators left as the last fit left them) and in two threads at once (the learner
    fits in threads) give the forests of scikit-learn's fit, tree by tree."""
    import threading

    import numpy as np
    from sklearn.ensemble import RandomForestClassifier

    from bibr_tui.learning.forest import fast_fit_release, fast_forest

    if not fast_fit_release():
        pytest.skip("this scikit-learn release is fitted by its own fit")
    rng = np.random.default_rng(8)
    cases = []
    for k in range(6):
        X = rng.integers(0, 300, (200 + 50 * k, 4))
        X[: 60] = X[0]
        cases.append((X, rng.choice(4, len(X)), 3 + k))

    def same(X, y, seed) -> bool:
        fast = fast_forest(X, y, random_state=seed)
        slow = RandomForestClassifier(n_estimators=10, random_state=seed).fit(X, y)
        return all(np.array_equal(getattr(a.tree_, f), getattr(b.tree_, f)) for a, b in
                   zip(fast.estimators_, slow.estimators_) for f in ("feature", "threshold", "children_left", "value"))

    assert all(same(*c) for c in cases + cases[::-1])
    results: list[bool] = []
    threads = [threading.Thread(target=lambda c=c: results.extend(same(*c) for _ in range(3))) for c in cases[:2]]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [True] * 6


# --- sixth round: the cyclic collector off while a participant runs -------------------------------------------


def _collector_on(_task) -> bool:
    import gc

    return gc.isenabled()


def test_one_job_simulates_each_participant_with_the_collector_off_and_on_again_after(tmp_path, monkeypatch):
    """simulate(jobs=1) runs each participant with the cyclic collector off (it walked a participant's live
    objects again and again and found no garbage) and turns it on again after each; the files are those of
    the golden tests (test_simulate_golden.py)."""
    import gc

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study import simulate as sim
    from bibr_tui.study.protocol import parse_protocol
    from builders import SMALL_PROTOCOL

    seen, between = [], []
    worker = sim._worker
    monkeypatch.setattr(sim, "_worker", lambda t: (seen.append(gc.isenabled()), worker(t))[1])
    assert gc.isenabled()
    sim.simulate(parse_protocol(SMALL_PROTOCOL, "<protocol>"), SessionStore(tmp_path), participants=3, seed=5,
                 noise=sim.NoiseModel(), progress=lambda _p: between.append(gc.isenabled()))
    assert seen == [False] * 3 and between == [True] * 3 and gc.isenabled()


def test_a_collector_turned_off_by_the_caller_stays_off():
    import gc

    from bibr_tui.study.simulate import collector_off, participant_map

    gc.disable()
    try:
        assert collector_off(_collector_on, None) is False and not gc.isenabled()
        assert list(participant_map(_collector_on, [1, 2], 1)) == [False, False] and not gc.isenabled()
    finally:
        gc.enable()
    assert collector_off(_collector_on, None) is False and gc.isenabled()


def test_the_pool_s_workers_run_each_participant_with_the_collector_off():
    """participant_map with two jobs: in the workers too each task runs with the collector off."""
    from bibr_tui.study.simulate import participant_map

    assert list(participant_map(_collector_on, range(4), 2)) == [False] * 4


@pytest.mark.parametrize("demonstrated", [(0,), (1,), (0, 1)])
def test_the_demonstrator_s_tick_is_the_plain_one_on_the_edges_of_home(pixel_game, demonstrated):
    """intents tests the blocks' goal boxes inline: on each box's edges (a pixel and a step either side), the
    other block anywhere it does not overlap, the plain code's answers."""
    w = pixel_game.world
    policies = tuple(pixel_game.policies)
    fast = PixelDemonstrator(w, demonstrated, policies, seed=4)
    plain = _PlainDemonstrator(w, demonstrated, policies, seed=4)
    s = w.motion.step_px
    others = _states(w, 40, 21)
    homes = 0
    for i, (x0, y0, x1, y1) in enumerate(w.goal_boxes):
        for x in (x0 - s, x0 - 1, x0, x1, x1 + 1, x1 + s):
            for y in (y0 - s, y0 - 1, y0, y1, y1 + 1, y1 + s):
                for o in others:
                    q = o[1 - i]
                    if w.overlap((x, y), q):
                        continue
                    positions = ((x, y), q) if i == 0 else (q, (x, y))
                    for current in ((None, None), ("up", "left"), ("right", "down")):
                        assert fast.intents(positions, current) == plain.intents(positions, current), positions
                    homes += w.done(i, (x, y))
    assert homes > 100
