"""The simulated participant, second version (bibr_tui/study/participant.py, docs/simulation.md): each
component worked by hand on a scripted stand-in for the demonstrator (as tests/core/test_noisy_participant.py does
for the first version). A key decided at tick ``k`` is logged at ``(k - 0.5) × tick`` (half a tick before
the tick it acts on); the first keys of a demonstration at 0 ms."""

from __future__ import annotations

import dataclasses
import json
import math
import random
import statistics

import pytest

from bibr_tui.learning.demonstrator import Intent, PixelDemonstrator, softmax_pick
from bibr_tui.study import participant as pm
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.participant import OFF, Person, Population, person_demonstration
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from builders import OPEN

TICK = 100.0  # ms
FIVE_TICKS_S = 0.5


def demonstrator_says(monkeypatch, script):
    """The scripted demonstrator replaced by ``script`` (tick k's wishes: ``script[k - 1]``)."""

    class Scripted:
        def __init__(self, *args, **kwargs):
            pass

        def intents(self, positions, current=(None, None)):
            self.k = getattr(self, "k", 0) + 1
            return script[self.k - 1] if self.k <= len(script) else (None, None)

    monkeypatch.setattr(pm, "ScriptedDemonstrator", Scripted)


def planned(heading: str, due: int = 0) -> Intent:
    return Intent(heading, due, True)


def unplanned(heading: str) -> Intent:
    return Intent(heading, 0, False)


def keys(ep) -> list[tuple[float, str]]:
    return [(k["t_ms"], k["key"]) for k in ep.keys]


def joint_game() -> Game:
    return Game(make_world(OPEN, "cells"), "joint", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))


def first_focus(seed: int) -> int:
    """The block focus starts on: the demonstration's first draw."""
    return random.Random(seed).choice((0, 1))


# --- divided attention ------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [1, 2])
def test_a_focus_switch_makes_the_unattended_blocks_turn_late_by_the_dwell_and_the_switch(monkeypatch, seed):
    """Joint, 100 ms ticks, dwell 300 ms (3 ticks), switch cost 200 ms (2 ticks), nothing else. Focus is
    on block f from tick 0. Tick 1: both first keys (0 ms; prepared, no focus needed). Tick 2: both blocks
    want "down" now. Block f is attended: pressed at tick 2, 150 ms. The other block u waits: focus may
    leave f at tick 3 (3 ticks after it came), the move takes 2 ticks, so u is attended at tick 5 and
    pressed then: 450 ms, 300 ms late (the dwell left, 1 tick, and the switch, 2)."""
    f = first_focus(seed)
    u = 1 - f
    wish = [None, None]
    wish[f], wish[u] = planned("down"), planned("down")
    demonstrator_says(monkeypatch, [(planned("right"), planned("left"))] + [tuple(wish)] * 4)
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"focus_dwell_ms": 300.0, "switch_cost_ms": 200.0}))
    ep = person_demonstration(joint_game(), seed, person, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    down = {0: "s", 1: "down"}
    assert keys(ep)[:2] == [(0.0, "d"), (0.0, "left")]
    assert sorted(keys(ep)[2:]) == sorted([(150.0, down[f]), (450.0, down[u])])


def test_with_attention_not_divided_both_turns_are_on_time(monkeypatch):
    """The same wishes with dwell and switch cost 0 (the off value): both pressed at tick 2, 150 ms."""
    demonstrator_says(monkeypatch, [(planned("right"), planned("left"))] + [(planned("down"), planned("down"))] * 4)
    ep = person_demonstration(joint_game(), 1, OFF, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    assert sorted(keys(ep)[2:]) == [(150.0, "down"), (150.0, "s")]


def test_one_handed_play_has_no_attention_cost(monkeypatch):
    """BIBR (the left block taught): the dwell and switch cost do not act; the turn is on time (150 ms)."""
    demonstrator_says(monkeypatch, [(planned("right"), None)] + [(planned("down"), None)] * 4)
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"focus_dwell_ms": 3000.0, "switch_cost_ms": 2000.0}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    assert keys(ep) == [(0.0, "d"), (150.0, "s")]


def test_focus_leaves_a_block_that_is_home_at_once():
    """Focus (unit): on block 0 since tick 4, dwell 10 ticks; block 1 needs a decision at tick 5. Block 0
    not home: focus stays; block 0 home: the move starts at once and, with no switch cost, arrives."""
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"focus_dwell_ms": 1000.0}))
    focus = pm.Focus((0, 1), person, TICK, 0)
    focus.since = 4
    focus.update(5, {1: True}, {0: False, 1: False})
    assert focus.on == 0
    focus.update(6, {1: True}, {0: True, 1: False})
    assert focus.on == 1 and focus.since == 6


# --- correction latency, timing, practice ------------------------------------------------------------------

def test_a_correction_never_comes_before_the_floor():
    """floor + lognormal: 10,000 draws with a wide spread are all at or above the floor, and the median
    above it is the median parameter (within 3 %); median 0: exactly the floor."""
    person = Person(correction_floor_ms=180.0, correction_median_ms=200.0, correction_sigma=1.0)
    rng = random.Random(3)
    xs = [pm.correction_ms(rng, person, 1.0) for _ in range(10_000)]
    assert min(xs) >= 180.0
    assert abs(statistics.median(xs) - 380.0) < 0.03 * 200
    assert pm.correction_ms(rng, Person(correction_floor_ms=180.0, correction_median_ms=0.0), 1.0) == 180.0


@pytest.mark.parametrize("floor_ms, pressed_ms", [(250.0, 450.0), (260.0, 450.0), (300.0, 450.0), (301.0, 550.0)])
def test_a_correction_is_pressed_the_first_tick_at_or_after_the_floor(monkeypatch, floor_ms, pressed_ms):
    """BIBR, 100 ms ticks, correction latency exactly the floor (median 0). Tick 2: an unplanned
    correction "up": pressed ceil(floor / 100) ticks later, never earlier: 250 ms → tick 5 (450 ms),
    300 ms → tick 5, 301 ms → tick 6 (550 ms)."""
    demonstrator_says(monkeypatch, [(planned("right"), None)] + [(unplanned("down"), None)] * 5)
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"correction_floor_ms": floor_ms}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (pressed_ms, "s")]


def test_the_dual_task_spread_adds_in_quadrature_and_the_bias_shifts():
    """A planned press's offset: bias + N(0, sd²); one-handed sd = timing_sd (30), joint sd = √(30² + 40²)
    = 50 ms (20,000 draws, within 3 %); the mean is the bias (-20 ms, within 1.5 ms)."""
    person = Person(timing_sd_ms=30.0, dual_task_sd_ms=40.0, timing_bias_ms=-20.0)
    rng = random.Random(5)
    one = [pm.planned_offset_ms(rng, person, False, 1.0) for _ in range(20_000)]
    two = [pm.planned_offset_ms(rng, person, True, 1.0) for _ in range(20_000)]
    assert abs(statistics.stdev(one) - 30.0) < 0.9 and abs(statistics.stdev(two) - 50.0) < 1.5
    assert abs(statistics.mean(one) + 20.0) < 1.5 and abs(statistics.mean(two) + 20.0) < 1.5


def test_practice_shrinks_spreads_by_the_power_law():
    """n^-rate: rate 0.5 at the 4th demonstration is 1/2, so an SD of 40 ms becomes 20; rate 0: 1."""
    person = Person(timing_sd_ms=40.0, dual_task_sd_ms=0.0, timing_bias_ms=0.0, practice_rate=0.5)
    assert pm.practice_factor(person, 4) == 0.5 and pm.practice_factor(OFF, 50) == 1.0
    rng = random.Random(2)
    xs = [pm.planned_offset_ms(rng, person, False, pm.practice_factor(person, 4)) for _ in range(20_000)]
    assert abs(statistics.stdev(xs) - 20.0) < 0.6


def test_a_planned_turn_is_pressed_at_its_due_moment_plus_the_bias(monkeypatch):
    """BIBR, 100 ms ticks, no spread, bias -100 ms: a turn due in 3 ticks at tick 2 (tick 5) is pressed a
    tick early, at tick 4 (350 ms)."""
    demonstrator_says(monkeypatch, [(planned("right"), None), (planned("down", 3), None)])
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"timing_bias_ms": -100.0}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    assert keys(ep) == [(0.0, "d"), (350.0, "s")]


# --- varied routes -------------------------------------------------------------------------------------------

def test_softmax_pick_is_a_boltzmann_choice_and_temperature_0_the_cheapest():
    """Energies 0 and 1 at temperature 1: the first with probability 1 / (1 + e^-1) = 0.731 (20,000
    draws, within 0.01); temperature 0: always the first of least energy."""
    rng = random.Random(4)
    picks = [softmax_pick([(0.0, "a"), (1.0, "b")], rng, 1.0) for _ in range(20_000)]
    assert abs(picks.count("a") / len(picks) - 1 / (1 + math.exp(-1))) < 0.01
    assert {softmax_pick([(1.0, "x"), (0.0, "a"), (0.0, "b")], rng, 0.0) for _ in range(50)} == {"a"}


@pytest.mark.parametrize("name", ["symmetric", "asymmetric", "pilot"])
@pytest.mark.parametrize("method", ["joint", "bibr"])
def test_every_component_off_is_the_first_versions_scripted_optimum(name, method):
    """Temperature 0 and every other parameter 0 (:data:`OFF`): tick for tick the first version's
    noiseless demonstrations (its planner, its presses), on the paper's maps, for 3 seeds."""
    from bibr_tui.study.headless import scripted_demonstration

    w = make_world(resolve_map(name), "pixels")
    for seed in range(3):
        ours = person_demonstration(Game(w, method, label="a", seed=0, index=1), seed, OFF)
        old = scripted_demonstration(Game(w, method, label="a", seed=0, index=1), seed)
        assert [t.to_json() for t in ours.ticks] == [t.to_json() for t in old.ticks]
        assert ours.keys == old.keys


def test_with_a_temperature_the_five_demonstrations_of_a_round_take_different_routes():
    """Joint on symmetric, timing noise off: temperature 1 gives 5 different paths in 5 demonstrations
    (seeds 0-4); temperature 0 (the first version: only ties between equally cheap ways are drawn by
    the seed) 2."""
    w = make_world(resolve_map("symmetric"), "pixels")

    def paths(t):
        person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"temperature": t}))
        eps = [person_demonstration(Game(w, "joint", label="a", seed=0, index=1), s, person) for s in range(5)]
        assert all(e.status == "complete" for e in eps)
        return {tuple(tuple(t.positions) for t in e.ticks) for e in eps}

    assert len(paths(1.0)) == 5 and len(paths(0.0)) == 2


def test_the_one_pass_arrivals_equal_the_search_from_each_first_step():
    """The softmax of a BIBR round whose other block moves needs the earliest arrival after each first
    step: :meth:`_arrivals_from` (one forward pass for every first step) equals :meth:`_arrival` (a search
    per first step) on 40 random situations of symmetric, against a policy that goes a random way per
    position."""
    w = make_world(resolve_map("symmetric"), "pixels")
    moves = ("up", "down", "left", "right")

    def policy(pos):
        return moves[sum(map(sum, pos)) % 4]

    d = PixelDemonstrator(w, (0,), (None, policy), seed=1, temperature=1.0)
    rng = random.Random(0)
    every = w.all_positions()
    checked = 0
    for _ in range(40):
        p0, p1 = rng.choice(every), rng.choice(every)
        if w.overlap(p0, p1):
            continue
        cell, goal = w.cell_of(p0), w.map.goals[0]
        occupied, rest = d._predicted(0, (p0, p1), cell)
        arrive = d._arrivals_from([n for _, n in d._moves(cell) if n not in occupied[1]], occupied, rest, goal)
        for a, n in d._moves(cell):
            if n not in occupied[1]:
                got = d._arrival({n: a}, 1, occupied, rest, goal)
                assert (got[0] if got else None) == arrive.get(n)
                checked += 1
    assert checked > 60


# --- participants that differ ---------------------------------------------------------------------------------

def test_the_same_seed_draws_the_same_participant_and_spreads_0_the_means():
    pop = Population()
    assert pop.draw(random.Random(7)) == pop.draw(random.Random(7)) != pop.draw(random.Random(8))
    assert pop.without_differences().draw(random.Random(7)) == Person()
    # a scale parameter whose mean is 0 stays 0 whatever its spread; the bias (a shift) is drawn around 0
    drawn = Population.of(dict.fromkeys(pm.NAMES, 0.0)).draw(random.Random(1))
    assert drawn.timing_bias_ms != 0 and dataclasses.replace(drawn, timing_bias_ms=0.0) == OFF


def test_a_scale_parameter_keeps_its_population_mean():
    """scale: mean × exp(s z - s²/2) has the population's mean (timing_sd_ms 30, spread 0.3: within 2 %
    over 5,000 participants); shift: mean + s z (bias -20, spread 15)."""
    pop = Population()
    people = [pop.draw(random.Random(n)) for n in range(5000)]
    assert abs(statistics.mean(p.timing_sd_ms for p in people) - 30.0) < 0.6
    assert abs(statistics.mean(p.timing_bias_ms for p in people) + 20.0) < 0.6
    assert abs(statistics.stdev(p.timing_bias_ms for p in people) - 15.0) < 0.5


def test_a_simulated_session_records_its_participant_and_the_same_seed_gives_the_same(tmp_path):
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import simulate_participant
    from builders import SMALL_PROTOCOL

    proto = parse_protocol(SMALL_PROTOCOL)
    recs = [json.loads(simulate_participant(proto, SessionStore(tmp_path / d), 5, 1, Population()).read_text())
            for d in ("a", "b")]
    rec = recs[0]["settings"]["participant"]
    assert rec["model"] == 2 and set(rec["drawn"]) == set(pm.NAMES)
    assert rec["population"]["timing_sd_ms"] == {"mean": 30.0, "spread": 0.3}
    assert "noise" not in recs[0]["settings"]
    strip = lambda r: {k: v for k, v in r.items() if k not in ("started_at", "finished_at")}  # noqa: E731
    assert strip(recs[0]) == strip(recs[1])


# --- the params file and the flags ----------------------------------------------------------------------------

def test_a_params_file_round_trips():
    pop = Population.of({"focus_dwell_ms": 650.0}, {"temperature": 0.0})
    text = pm.format_params(pop, source="test", intervals={"focus_dwell_ms": {"mean": (500.0, 800.0)}},
                            notes={"temperature": "not identified: no routes"})
    assert pm.parse_params(text, "p.toml") == pop


@pytest.mark.parametrize("note, identified", [
    ("not identified: no routes", False),
    ("recovery: not identified at 30 participants (r 0.50)", False),
    ("not identified separately from the correction latency (not identified itself)", False),
    ("mean estimated; spread not identified (kept at its default)", True),
    ("mean estimated; spread not identified (kept at its default); recovery: r 0.99, covered 5/5", True),
    ("mean estimated; recovery: not identified at 30 participants", False),
])
def test_identified_is_false_only_when_the_parameter_itself_is_not(note, identified):
    """A parameter whose mean has an interval and whose spread alone is not identified is identified (the
    params file said false for any note holding "not identified": docs/simulation.md says otherwise)."""
    text = pm.format_params(Population.of({}, {}), notes={"wrong_turn": note},
                            intervals={"wrong_turn": {"mean": (0.01, 0.03)}})
    block = text.split("[wrong_turn]")[1].split("\n[")[0]
    assert f"identified = {'true' if identified else 'false'}" in block


@pytest.mark.parametrize("text, line, message", [
    ("model = 2\n\n[focus_dwel_ms]\nmean = 3\n", 3, "unknown parameter 'focus_dwel_ms'"),
    ("[focus_dwell_ms]\nmean = 300\nspred = 0.1\n", 3, "unknown key 'spred' in [focus_dwell_ms]"),
    ("[focus_dwell_ms]\nmean = -1\n", 2, "focus_dwell_ms.mean must be in [0, 5000] ms"),
    ("[wrong_turn]\nspread = 0.1\nmean = \"often\"\n", 3, "wrong_turn.mean must be a number, not str"),
    ("model = 1\n", 1, "model must be 2"),
    ("focus_dwell_ms = 3\n", 1, "focus_dwell_ms must be a table"),
    ("[focus_dwell_ms\n", 1, "not valid TOML"),
])
def test_a_bad_params_file_is_path_line_message_and_exit_2(tmp_path, capsys, text, line, message):
    from bibr_tui.cli import main

    p = tmp_path / "p.toml"
    p.write_text(text)
    assert main(["simulate", "--participants", "1", "--seed", "1", "--model", "2", "--params", str(p),
                 "--data-dir", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"bibr-tui: error: {p}:{line}: {message}")
    assert not (tmp_path / "d" / "sessions").exists() or not list((tmp_path / "d" / "sessions").iterdir())


def test_the_flags_set_the_means_and_a_model_2_flag_needs_model_2(tmp_path, capsys):
    import argparse

    from bibr_tui.cli import build_parser
    from bibr_tui.cli.simulate import simulate_noise
    from bibr_tui.study.headless import NoiseModel

    def noise(*flags):
        args = build_parser().parse_args(["simulate", "--participants", "1", "--seed", "1", *flags])
        assert isinstance(args, argparse.Namespace)
        return simulate_noise(args, NoiseModel)

    pop = noise("--model", "2", "--focus-dwell-ms", "0", "--switch-cost-ms", "0", "--same-participants")
    assert pop.mean("focus_dwell_ms") == 0 and pop.spread("timing_sd_ms") == 0
    assert noise("--model", "2", "--noise", "none").draw(random.Random(1)) == OFF
    assert noise() == NoiseModel()
    from bibr_tui.cli import main
    assert main(["simulate", "--participants", "1", "--seed", "1", "--temperature", "1",
                 "--data-dir", str(tmp_path)]) == 2
    assert "--temperature is a flag of --model 2" in capsys.readouterr().err


def test_the_demonstrator_is_told_the_latched_heading_while_a_decided_turn_waits(monkeypatch):
    """BIBR, 100 ms ticks. Tick 1: "d"; tick 2: "down" due in 3 ticks (pressed at tick 5). On ticks 3-5
    the demonstrator is told the block still goes right (the latched heading): told the decided "down",
    the pixel demonstrator takes a block still moving across for one pushing into a wall and asks for
    a correction, which called the turn off and drew it again every tick."""
    told = []

    class Scripted:
        def __init__(self, *args, **kwargs):
            self.k = 0

        def intents(self, positions, current=(None, None)):
            self.k += 1
            told.append(current[0])
            return [(planned("right"), None), (planned("down", 3), None)][self.k - 1] if self.k <= 2 else (None, None)

    monkeypatch.setattr(pm, "ScriptedDemonstrator", Scripted)
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    ep = person_demonstration(g, 1, OFF, tick_ms=TICK, time_limit_s=0.6)
    assert told == [None, "right", "right", "right", "right", "down"]
    assert keys(ep) == [(0.0, "d"), (450.0, "s")]


def test_every_planned_turn_of_the_real_demonstrator_is_drawn_once_and_comes_at_its_moment(monkeypatch):
    """The pixel demonstrator on symmetric, BIBR round 1, timing SD 0 and bias +60 ms (3 ticks late,
    still inside the window): every turn the calibration measures is 60 ms late, and each was drawn
    once (10 demonstrations). Before the participant was told the latched heading, a turn decided
    early was called off and drawn again, tick after tick, until it went out."""
    from bibr_tui.study.calibrate import PersonData, _episode

    draws = []
    real = pm.planned_offset_ms
    monkeypatch.setattr(pm, "planned_offset_ms", lambda *a: draws.append(1) or real(*a))
    w = make_world(resolve_map("symmetric"), "pixels")
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"timing_bias_ms": 60.0}))
    data = PersonData("t")
    for seed in range(10):
        ep = person_demonstration(Game(w, "bibr", label="a", seed=0, index=1), seed, person)
        _episode(data, w, ep.to_json(w), (0,), False, 1)
    assert len(data.turns) >= 30 and {e for _, e in data.turns} == {60.0}
    assert len(draws) == len(data.turns)


def test_a_correction_does_not_stop_a_planned_press_under_way(monkeypatch):
    """BIBR, 100 ms ticks, correction latency exactly 100 ms (1 tick). Tick 2: "down" due in 3 ticks
    (tick 5). Tick 3: a correction "left" is asked for: it would go out at tick 4, but the turn already
    under way goes first, at tick 5 (450 ms), and the correction after it, at tick 6 (550 ms)."""
    demonstrator_says(monkeypatch, [(planned("right"), None), (planned("down", 3), None), (unplanned("left"), None)])
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"correction_floor_ms": 100.0}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (450.0, "s"), (550.0, "a")]


def _bibr_round_two(map_name: str, policy) -> Game:
    """A BIBR game of ``map_name`` in which block 1 is demonstrated while block 0 follows ``policy``."""
    g = Game(make_world(resolve_map(map_name), "pixels"), "bibr", label="t", seed=0, index=1)
    g.policies = [policy, None]
    g.rounds[0].demonstrated_agents = (1,)
    return g


@pytest.mark.parametrize("seed", range(6))
def test_a_softmax_wait_for_a_block_that_never_moves_does_not_last_for_good(seed):
    """Block 0's policy pushes into a wall for good (it never moves); block 1, on the disjoint maze of
    pilot-disjoint, is never in its way. A drawn route choice holds for at most two cell steps (30 ticks)
    and a wait is never drawn while the way is clear, so at the default temperature (0.5) every
    demonstration ends within its plan (177 ticks) and a detour of a cell or two, and at temperature 5
    it still ends. Before: a wait drawn at the first visit of a state held while the state stayed, which
    it always did: the demonstration timed out at 3,000 ticks (BIBR games abandoned in round 2 on the
    pilot protocol)."""
    for temperature, most in ((0.5, 177 + 30), (5.0, 3 * 177)):
        person = dataclasses.replace(OFF, temperature=temperature)
        ep = person_demonstration(_bibr_round_two("pilot-disjoint", lambda pos: "up"), seed, person)
        assert ep.status == "complete", temperature
        assert len(ep.ticks) <= most, (temperature, len(ep.ticks))


def test_a_wait_is_drawn_only_while_the_other_block_is_in_the_way():
    """The softmax's options on a clear way hold no wait: from every position of block 1's maze, with
    block 0 parked in its own maze, 200 draws at temperature 20 never wait."""
    w = make_world(resolve_map("pilot-disjoint"), "pixels")
    d = PixelDemonstrator(w, (1,), (lambda pos: "up", None), seed=3, temperature=20.0)
    start0 = w.starts[0]
    walls = 0
    for p1 in w.all_positions()[::7][:200]:
        if w.overlap(start0, p1) or w.done(1, p1):
            continue
        cell = w.cell_of(p1)
        step = d._space_time_step(1, (start0, p1), cell, None, softmax=True)
        dr, dc = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}.get(step, (0, 0))
        walls += step is not None and (cell[0] + dr, cell[1] + dc) not in w.map.free
    assert walls == 0


def test_a_reversal_is_a_correction_so_a_wish_that_flips_every_tick_is_no_key_storm(monkeypatch):
    """BIBR, 100 ms ticks, correction latency exactly 300 ms (3 ticks). Tick 1: "d" (right). From tick 2
    the demonstrator wishes, tick by tick, left, right, left, … (a block whose centre crosses a cell
    boundary back and forth, each cell's plan sending it to the other: seen on symmetric in BIBR round 2,
    a key every tick and then a head-on block until the time limit). A reversal is a change of mind,
    pressed after the correction latency: left wished at tick 2 would go out at tick 5, but right wished
    at tick 3 is the heading the block has and calls it off, and so on: no key after the first. Before,
    a reversal was a planned turn due now: a key every tick, 0.15 s, 0.25 s, …"""
    flips = [(planned("left" if k % 2 == 0 else "right"), None) for k in range(2, 12)]
    demonstrator_says(monkeypatch, [(planned("right"), None)] + flips)
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"correction_floor_ms": 300.0}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=1.0)
    assert keys(ep) == [(0.0, "d")]


def test_a_reversal_held_goes_out_after_the_correction_latency(monkeypatch):
    """The same with the reversal wished from tick 2 on: pressed at tick 5 (450 ms), the floor after."""
    demonstrator_says(monkeypatch, [(planned("right"), None)] + [(planned("left"), None)] * 6)
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"correction_floor_ms": 300.0}))
    ep = person_demonstration(g, 1, person, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (450.0, "a")]
