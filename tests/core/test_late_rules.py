"""Rules pinned for surviving mutants of study/game.py, study/headless.py, study/report.py, records/read.py.

Expected values come from the docstrings and messages of the modules (texts a researcher reads are
part of the interface) and from hand-made records written out in each test."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from bibr_tui.records.read import check_record
from bibr_tui.records.store import SessionStore
from bibr_tui.report import _paper_value
from bibr_tui.study.game import ArbitraryPolicy, Game, GameSettings
from bibr_tui.study.headless import NoiseError, NoiseModel, play_game, scripted_demonstration
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import simulate
from bibr_tui.world.motion import make_world
from builders import LANES, SMALL_PROTOCOL, world

NOISE_MSG = "noise: times >= 0 ms, 0 <= wrong_turn <= 1, 0 <= mirror_intrusion <= 1"


def test_arbitrary_policies_of_different_seeds_differ():
    """θ₀ is "drawn from a seed": two seeds give two policies, so over 50 joint states seeds 1 and 2
    disagree somewhere (a policy that ignored its seed would agree everywhere)."""
    states = [((x, 0), (0, y)) for x in range(5) for y in range(10)]
    a, b = ArbitraryPolicy(1), ArbitraryPolicy(2)
    assert any(a(s) != b(s) for s in states)
    assert ArbitraryPolicy(1).seed == 1


@pytest.mark.parametrize("kw", [{"wrong_turn": 1.5}, {"wrong_turn": -0.1}, {"mirror_intrusion": 1.01},
                                {"reaction_ms": -1.0}])
def test_noise_out_of_range_refused_with_its_message(kw):
    """wrong_turn is a probability: 1.5 > 1 is refused, with the documented text."""
    with pytest.raises(NoiseError) as e:
        NoiseModel(**kw)
    assert str(e.value) == NOISE_MSG


def test_noise_probability_bounds_accepted():
    """0 and 1 are probabilities: accepted."""
    NoiseModel(wrong_turn=1.0, mirror_intrusion=0.0)
    NoiseModel(wrong_turn=0.0, mirror_intrusion=1.0)


def test_paper_value_ours_without_value_says_no_data_with_n():
    """Our side with no value but n=3 reads "no data (n=3)"; with n=0 or none, "no data"."""
    assert _paper_value({"value": None, "n": 3}, "%", ours=True) == "no data (n=3)"
    assert _paper_value({"value": None, "n": 0}, "%", ours=True) == "no data"
    assert _paper_value({"value": None}, "%", ours=True) == "no data"


def test_paper_value_paper_side_without_value_gives_its_claim():
    """The paper's side with no number shows its claim; without a claim, "not given"."""
    assert _paper_value({"value": None, "claim": "fewer steps", "n": 12}, "%") == "fewer steps (n=12)"
    assert _paper_value({"value": None}, "%") == "not given"


@pytest.mark.parametrize("unit", ["subjects", "participants", "demonstrations", "rollouts", "positions"])
def test_paper_value_counts_carry_no_n(unit):
    """A count (1,474 positions) is its own n: "1,474", no " (n=...)" after it."""
    assert _paper_value({"value": 1474, "n": 5}, unit) == "1,474"


def test_paper_value_measure_carries_n():
    """A measure: two decimals, " %" for percent, then " (n=5)": 12.5 % of 5 -> "12.50 % (n=5)"."""
    assert _paper_value({"value": 12.5, "n": 5}, "%") == "12.50 % (n=5)"


V1_RECORD = Path(__file__).parents[1] / "data" / "v1" / "sim-tiny-v1-3-001.json"


def test_check_record_checks_the_rollout_episode():
    """A round's rollout is an episode too: one lacking "ticks" is named, so is a metric that is not a
    pair; the whole record passes."""
    rec = json.loads(V1_RECORD.read_text(encoding="utf-8"))
    assert check_record(rec) is None
    lacking = copy.deepcopy(rec)
    del lacking["games"][0]["rounds"][0]["rollout"]["ticks"]
    assert check_record(lacking) == "games[0].rounds[0].rollout: missing 'ticks'"
    bad = copy.deepcopy(rec)
    bad["games"][0]["rounds"][0]["rollout"]["metrics"]["steps"] = 3
    assert check_record(bad) == "games[0].rounds[0].rollout.metrics.steps is 3, not a pair of whole numbers ≥ 0"


# --- game.py / headless.py: a game on the two-lane map --------------------------------------------


def test_a_bibr_game_teaching_the_right_block_first_resumes():
    """bibr_first="right": round 1 demonstrates block 1 (§IV-B "i <- 1" left open; game.py BIBR_FIRST).
    The record names that demonstrator, and Game.from_record accepts it (checking against the
    left-first order, block 0, would refuse round 1)."""
    w = make_world(LANES, "cells")
    st = GameSettings(demos_per_round=1, max_rounds=1, stop_on_success=False, bibr_first="right")
    g = play_game(Game(w, "bibr", label="r", seed=5, index=1, settings=st), seed=5, tick_ms=100.0)
    rec = g.to_json()
    assert [r["demonstrated_agents"] for r in rec["rounds"]] == [[1]]
    back = Game.from_record(w, rec, seed=5, index=1, settings=st)
    assert [r.demonstrated_agents for r in back.rounds] == [(1,)]


def test_an_unfinished_demonstration_cannot_be_complete_exact_message():
    """The researcher-facing text of the refusal, pinned exactly."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=2, stop_on_success=False))
    live = g.new_demonstration()
    live.press("d", 0.0)
    live.tick(100.0)  # one tick: block 0 is 1 cell of 4 along its lane, not home
    with pytest.raises(ValueError) as e:
        live.finish("complete")
    assert str(e.value) == "a demonstration is complete only when its demonstrated agents are done"


def test_play_game_records_demonstrations_at_its_tick():
    """play_game(tick_ms=100): the default scripted demonstrations tick at 100 ms: ticks at 100, 200,
    300, 400 ms (lanes, cells: 4 cells to go) and extra tick_ms 100 (not the 20 ms default)."""
    w = make_world(LANES, "cells")
    g = Game(w, "joint", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=1, max_rounds=1))
    play_game(g, seed=3, tick_ms=100.0)
    ep = g.rounds[0].demonstrations[0]
    assert ep.extra == {"tick_ms": 100.0, "late_ticks": 0}
    assert [t.t_ms for t in ep.ticks] == [100.0, 200.0, 300.0, 400.0]


def test_play_game_gives_each_demonstration_its_own_seed_and_returns_an_abandoned_game():
    """Three time-outs in a row give the game up (MAX_CONSECUTIVE_TIMEOUTS = 3): play_game still
    returns the game; the three demonstrations got three different seeds (one seed per demonstration,
    so a retried demonstration is not a copy of the last)."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=5, max_rounds=2))
    seeds = []

    def demonstrate(game, seed):
        seeds.append(seed)
        live = game.new_demonstration()
        live.press("d", 0.0)
        live.tick(100.0)
        return live.finish("timed_out")

    assert play_game(g, seed=1, demonstrate=demonstrate) is g
    assert g.status == "abandoned"
    assert len(seeds) == 3 and len(set(seeds)) == 3


# --- simulate.py ---------------------------------------------------------------------------------


def test_simulate_clashes_only_with_the_sessions_it_would_write(tmp_path):
    """Simulating 0 participants with seed 5 writes nothing, so an existing sim-small-5-001.json is no
    clash: the result is [] (a check one participant too far would refuse)."""
    store = SessionStore(tmp_path)
    store.ensure()
    store.path_for("sim-small-5-001").write_text("{}")
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    assert simulate(proto, store, participants=0, seed=5, noise=NoiseModel()) == []


def test_simulate_with_two_jobs_and_nothing_to_do_returns_nothing(tmp_path):
    """jobs=2 takes the process-pool path (spawn context); with 0 participants no process is started
    and the result is []."""
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    assert simulate(proto, SessionStore(tmp_path), participants=0, seed=5, noise=NoiseModel(), jobs=2) == []


# --- report.py: the paper table's maps of a task -------------------------------------------------

def test_paper_rows_of_a_task_are_for_its_maps_in_the_data(tmp_path):
    """paper_figures.toml [tasks]: asymmetric = ["asymmetric", "asymmetric-large"]. Data on
    asymmetric-large only: the asymmetric figures (Fig. 4 steps) get a row for asymmetric-large, with
    our 2 BIBR games in it, and none for the plain asymmetric map (no data there)."""
    from test_report_paper import pixel_sessions, write

    from bibr_tui import report

    sessions = pixel_sessions()
    for s in sessions:
        s["games"][0]["map"] = "asymmetric-large"
    write(tmp_path, sessions)
    rep = report.build_from_dir(tmp_path).to_json()
    steps = [r for r in rep["paper"] if r["id"].startswith("fig4.steps.asym")]
    assert [r["map"] for r in steps] == ["asymmetric-large"]
    assert steps[0]["ours"]["bibr"]["n"] == 2


def test_a_demonstrator_with_no_way_home_starts_the_clock_and_times_out():
    """headless docstring: "the first key starts the clock at 0 ... If no best response exists (the
    other agent's policy blocks the way for good), the participant keeps its heading until the time
    limit and the demonstration is timed_out".  Map (cells):

        #######
        #A...a#      A (agent 0, demonstrated in BIBR round 1) must go right along row 1
        ##B#b##      B's policy is made "up": it steps into row 1 at column 2 and stays there

    so A has no way to a.  0.3 s at 100 ms -> ticks at 100, 200, 300 ms, timed_out; one key, at 0 ms
    (the clock must start even though no turn is wanted: the code presses "up", WASD "w")."""
    m = world("#######", "#A...a#", "##B#b##", "#######", name="blocked")
    g = Game(make_world(m, "cells"), "bibr", label="x", seed=1, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=2, stop_on_success=False))
    g.policies[1] = lambda pos: "up"
    ep = scripted_demonstration(g, seed=0, tick_ms=100.0, time_limit_s=0.3)
    assert ep.status == "timed_out"
    assert [t.t_ms for t in ep.ticks] == [100.0, 200.0, 300.0]
    assert ep.keys == [{"t_ms": 0.0, "key": "w", "outcome": "applied"}]
