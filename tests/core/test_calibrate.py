"""``bibr-tui calibrate`` (bibr_tui/study/calibrate.py, docs/simulation.md, *Calibration*): what it reads
from a key log, worked by hand on scripted demonstrations; its refusals; and parameter recovery at a
small scale (the full-scale table is benchmarks/recovery.py's, in docs/simulation.md)."""

from __future__ import annotations

import json
import math

import pytest

from bibr_tui.cli import main
from bibr_tui.study import calibrate as cal
from bibr_tui.study.game import Game
from bibr_tui.world.motion import make_world
from calibrate_builders import SMALL_BIBR, joint_turns, scripted

TICK = 20.0


def test_a_turn_two_pixels_past_the_window_s_middle_is_20_ms_late():
    """BIBR on OPEN, the left block from cell (1, 1) at x = 36 px going right, 2 px a tick: before tick k
    it is at x = 36 + 2 (k - 1). "down" acting on tick 17 finds it at x = 68, 2 px past the middle of cell
    (1, 2) (x = 2 × 30 + 6 = 66), whose side below is open: one tick, 20 ms, late. A key acting on tick 15
    (x = 64): 20 ms early."""
    for k, err in ((17, 20.0), (15, -20.0), (16, 0.0)):
        _, rec = scripted({1: (0, "right"), k: (0, "down")})
        data = cal.extract(rec)
        assert data.turns == [(1, err)] and data.joint_turns == []


def test_a_turn_pressed_on_the_first_tick_it_can_be_decided_is_censored():
    """The block's centre (x + 9) enters cell (1, 2) (x 60-89) at x = 52, before tick 9: the demonstrator
    first asks for the turn there, 14 px = 7 ticks before the middle (x = 66). "down" acting on tick 9 is
    the earliest the turn can go out: -140 ms, censored (the press was due then or earlier); on tick 10,
    -120 ms, an exact one."""
    _, rec = scripted({1: (0, "right"), 9: (0, "down")})
    data = cal.extract(rec)
    assert data.censored == [(1, -140.0)] and data.turns == []
    _, rec = scripted({1: (0, "right"), 10: (0, "down")})
    data = cal.extract(rec)
    assert data.censored == [] and data.turns == [(1, -120.0)]


def test_a_turn_pressed_the_tick_after_the_block_s_previous_key_is_censored_there():
    """The earliest a turn can be decided is the later of the tick the block's centre entered the cell
    and the tick after the block's previous key (a correction: a person, like the model, decides the
    turn after it). "up" acting on tick 11 (x = 56), "right" again on tick 13 (x = 58 after it): "down"
    on tick 14, the first tick it can be decided, finds the block at x = 58, 8 px = 4 ticks before the
    middle (66): -80 ms, censored; on tick 15, 2 ticks later: -60 ms, an exact one."""
    _, rec = scripted({1: (0, "right"), 11: (0, "up"), 13: (0, "right"), 14: (0, "down")})
    data = cal.extract(rec)
    assert data.censored == [(1, -80.0)] and data.turns == []
    _, rec = scripted({1: (0, "right"), 11: (0, "up"), 13: (0, "right"), 15: (0, "down")})
    data = cal.extract(rec)
    assert data.censored == [] and data.turns == [(1, -60.0)]


def test_a_turn_that_could_be_decided_only_past_the_window_s_middle_is_not_timed():
    """"up" acting on tick 16 (the block at the middle, x = 66), "right" on tick 18: the turn can be
    decided from tick 19 on, when the block is already past the middle, so it was aimed at no middle:
    "down" on tick 19 (+20 ms) or on tick 20 (+40 ms) is not measured."""
    for k in (19, 20):
        _, rec = scripted({1: (0, "right"), 16: (0, "up"), 18: (0, "right"), k: (0, "down")})
        data = cal.extract(rec)
        assert data.censored == [] and data.turns == []


def test_a_demonstration_that_did_not_complete_is_not_read():
    """A demonstration that ran into the time limit (in the simulator: the demonstrator caught in a loop
    of presses) says nothing of how the task is done: left out."""
    _, rec = scripted({1: (0, "right"), 17: (0, "down")})
    rec["games"][0]["rounds"][0]["demonstrations"][0]["status"] = "timed_out"
    assert cal.extract(rec).turns == []
    assert cal.unusable(rec) == "no complete demonstration with a key log"


def test_a_correction_is_timed_from_the_bump_onset_less_a_tick():
    """"up" acting on tick 5 turns the left block (y = 36, its cell's top at 30) towards the wall above
    (row 0): it moves 2 px on ticks 5, 6 and 7 and is refused on tick 8, the bump onset (160 ms).
    "right" acting on tick 20 is logged at 390 ms: the latency is 390 - 160 - 20 = 210 ms. The "up" key
    is not a turn timed to a window (there is no opening above), so no turn is counted."""
    _, rec = scripted({1: (0, "right"), 5: (0, "up"), 20: (0, "right")})
    data = cal.extract(rec)
    assert data.corrections == [(1, 210.0)]
    assert data.turns == []


def test_a_key_within_a_tick_of_the_bump_is_no_correction_and_a_wrong_first_key_is_counted():
    """"up" on tick 17 (a wrong key: the opening is below; the block bumps, onset tick 17) and "down" on
    tick 18: one wrong first key; "down" 10 ms after the onset's tick is no reaction to it, and no later
    key of the block follows, so no correction latency."""
    _, rec = scripted({1: (0, "right"), 17: (0, "up"), 18: (0, "down")})
    data = cal.extract(rec)
    assert data.wrong == 1 and data.corrections == []


def test_a_key_pair_that_is_no_timed_turn_is_no_wrong_key():
    """"s" on tick 10 then "w" on tick 11: a third way, then a right angle to "right" — but above is a
    wall (no window to turn into), so this is no wrong first key of a turn. "s" is a turn: before tick
    10 the block is at x = 36 + 18 = 54; the nearest middle whose side below is open is (1, 2)'s at 66,
    12 px = 6 ticks ahead: 120 ms early ((1, 1)'s at 36 is 18 px behind)."""
    _, rec = scripted({1: (0, "right"), 10: (0, "down"), 11: (0, "up")})
    data = cal.extract(rec)
    assert data.wrong == 0 and data.turns == [(1, -120.0)]


def test_the_timing_fit_knows_the_window_cuts_the_late_side_and_censors_the_early():
    """20,000 presses from N(-40, 60²) at whole 20 ms ticks, as the measure sees them: later than 140 ms not
    measured (the window's edge), at -140 ms or earlier pressed at -140 (the first tick the turn can be
    decided: censored). The fit's SD is 60 and its bias -40, within 1.5 ms; the measured errors' own SD
    is under 58."""
    import random
    import statistics

    rng = random.Random(1)
    xs = [20.0 * round(rng.gauss(-40.0, 60.0) / 20.0) for _ in range(20_000)]
    exact = [(1, x) for x in xs if -140 < x <= 140]
    censored = [(1, -140.0) for x in xs if x <= -140]
    fit = cal.fit_timing(exact, 20.0, {"aimed": 1.0, "rate": 0.0}, censored=censored)
    assert abs(fit["sd"] - 60.0) < 1.5 and abs(fit["bias"] + 40.0) < 1.5
    measured = [x for _, x in exact + censored]
    assert statistics.pstdev(measured) < 58


def test_the_population_temperature_is_the_participants_mean_not_the_pooled_fit():
    """40 participants, each with its own temperature (mean 0.8, log-SD 0.5, drawn as the model draws
    it), 200 choices each between options of energy 0 and 1. The pooled softmax fit misses the
    participants' mean by more than 10 %; the random-effects fit is within 10 % of it."""
    import random

    rng = random.Random(3)
    groups, temps = [], []
    for _ in range(40):
        t = 0.8 * math.exp(0.5 * rng.gauss(0.0, 1.0) - 0.125)
        temps.append(t)
        p1 = math.exp(-1 / t) / (1 + math.exp(-1 / t))
        groups.append([((0.0, 1.0), int(rng.random() < p1)) for _ in range(200)])
    mean = sum(temps) / len(temps)
    pooled = cal.fit_temperature([c for g in groups for c in g])
    pop = cal.fit_temperature_population(groups)
    assert abs(pooled - mean) > 0.1 * mean and abs(pop["mean"] - mean) < 0.1 * mean, (mean, pooled, pop)


def test_the_pooled_sd_is_divided_by_the_spread_s_lognormal_factor():
    est = {"timing_sd_ms": 40.0}
    cal._mean_of_sd(est, {"timing_sd_ms": 0.3})
    assert est["timing_sd_ms"] == pytest.approx(40.0 / math.exp(0.045))


def test_joint_play_gives_the_gap_between_the_two_hands():
    """Joint: the right block's first key is "left" at 0 ms with the left block's "d"; then "s" on
    tick 17 (330 ms) and "down" on tick 30 (590 ms): one gap between the hands, 260 ms; the two turns are
    joint turns, none one-handed."""
    _, rec = scripted({1: (0, "right"), 17: (0, "down"), 30: (1, "down")}, method="joint")
    rec["games"][0]["rounds"][0]["demonstrations"][0]["keys"].insert(1, {"t_ms": 0.0, "key": "left",
                                                                        "outcome": "applied"})
    _, rec2 = scripted({1: (0, "right"), 17: (0, "down")}, method="joint")
    data = cal.extract(rec)
    assert 260.0 in data.gaps and data.turns == [] and data.joint_demos == 1
    assert cal.extract(rec2).joint_turns == [(1, 20.0)]


def test_route_choices_are_scored_as_the_participant_model_scores_them():
    """BIBR on OPEN, the left block from (1, 1) going right for 40 ticks (its goal (3, 5), the right
    block holding at (1, 5)): it leaves (1, 1), (1, 2) and (1, 3) to the right. Options, in the order up,
    down, left, right, each 1 + the neighbour's distance - this cell's + 1 for a turn: at (1, 1) (no
    heading yet) down 1 + 5 - 6 = 0, right 0; at (1, 2), coming in going right, down 1 + 4 - 5 + 1 = 1,
    left 1 + 6 - 5 + 1 = 3, right 0; at (1, 3) the same: 1, 3, 0. With a heading, the way back (left,
    option 1) and the way straight on (right, option 2) are named: a drawn reversal may be called off."""
    _, rec = scripted({1: (0, "right")})
    assert cal.extract(rec).choices == [((0.0, 0.0), 1, -1, -1), ((1.0, 3.0, 0.0), 2, 1, 2), ((1.0, 3.0, 0.0), 2, 1, 2)]


def test_a_route_choice_is_the_way_the_block_was_steered_not_the_way_it_left():
    """As above, but "down" acts on tick 16 in the middle of cell (1, 2) and "right" on tick 18 takes the
    block on before it has left the cell (4 px down, its centre still in row 1): it leaves (1, 2) straight
    on, yet the way it was steered there, the choice, is down (option 0) — as a participant model's drawn
    turn into a wall is left for the cheapest way once the cell's visit runs out. A wrong first key is no
    way steered: "left" (the way back) on tick 16 followed by "down" on tick 17 reads as down."""
    _, rec = scripted({1: (0, "right"), 16: (0, "down"), 18: (0, "right")})
    assert cal.extract(rec).choices[:2] == [((0.0, 0.0), 1, -1, -1), ((1.0, 3.0, 0.0), 0, 1, 2)]
    _, rec = scripted({1: (0, "right"), 16: (0, "left"), 17: (0, "down"), 19: (0, "right")})
    data = cal.extract(rec)
    assert data.wrong == 1 and data.choices[1] == ((1.0, 3.0, 0.0), 0, 1, 2)


def test_the_temperature_s_likelihood_knows_a_drawn_reversal_may_be_called_off():
    """20 participants (temperature mean 1.2, log-SD 0.1), 300 choices each, half in a corridor (straight
    on 0, back 3), half at a junction (a turn 1, back 3, straight on 0), drawn by softmax; a drawn
    reversal is carried out 1 time in 10, else the block goes straight on (the participant model: a
    reversal is a correction, called off once the block has left the cell). The fit that knows it is
    within 10 % of the participants' mean temperature; the same choices read as plain softmax choices
    give one more than 20 % low."""
    import random

    rng = random.Random(1)
    groups, temps = [], []
    kinds = (((0.0, 3.0), 1, 0), ((1.0, 3.0, 0.0), 1, 2))  # energies, way back, way straight on
    for _ in range(20):
        t = 1.2 * math.exp(0.1 * rng.gauss(0.0, 1.0) - 0.005)
        temps.append(t)
        g = []
        for k in range(300):
            e, back, ahead = kinds[k % 2]
            drawn = rng.choices(range(len(e)), [math.exp(-x / t) for x in e])[0]
            g.append((e, ahead if drawn == back and rng.random() >= 0.1 else drawn, back, ahead))
        groups.append(g)
    mean = sum(temps) / len(temps)
    knows = cal.fit_temperature_population(groups)["mean"]
    plain = cal.fit_temperature_population([[c[:2] for c in g] for g in groups])["mean"]
    assert abs(knows - mean) < 0.1 * mean and plain < 0.8 * mean, (mean, knows, plain)


def test_the_share_of_reversals_carried_out_is_fitted_apart_where_going_back_is_the_cheapest_way(monkeypatch):
    """20 participants (temperature mean 1.2), 300 choices each, a third in each of three kinds: a
    corridor (straight on 0, back 3) and a junction (a turn 1, back 3, straight on 0), where a drawn
    reversal is carried out 1 time in 20, and a cell where going back is the cheapest way (back 0,
    straight on 1, a turn 2), where it is carried out 6 times in 10 (else the block goes straight on).
    The fit, with a share of its own for that kind, is within 10 % of the participants' mean; with one
    share for every way straight on (a corner's apart), as before, it is more than 15 % low."""
    import random

    import numpy as np

    rng = random.Random(1)
    groups, temps = [], []
    kinds = (((0.0, 3.0), 1, 0, 0.05), ((1.0, 3.0, 0.0), 1, 2, 0.05), ((0.0, 1.0, 2.0), 0, 1, 0.6))
    for _ in range(20):
        t = 1.2 * math.exp(0.1 * rng.gauss(0.0, 1.0) - 0.005)
        temps.append(t)
        g = []
        for k in range(300):
            e, back, ahead, q = kinds[k % 3]
            drawn = rng.choices(range(len(e)), [math.exp(-x / t) for x in e])[0]
            g.append((e, ahead if drawn == back and rng.random() >= q else drawn, back, ahead))
        groups.append(g)
    mean = sum(temps) / len(temps)
    apart = cal.fit_temperature_population(groups)["mean"]
    carried_out = cal._carried_out
    monkeypatch.setattr(cal, "_carried_out", lambda theta, ahead, cheapest: carried_out(theta, ahead, np.zeros_like(cheapest)))
    together = cal.fit_temperature_population(groups)["mean"]
    assert abs(apart - mean) < 0.1 * mean and together < 0.85 * mean, (mean, apart, together)


def test_the_temperature_is_the_maximum_likelihood_one():
    """Two options of energy 0 and 1, the second taken 18 times in 68: e^(-1/T) = 18 / 50, T = 1 / ln(50 / 18)
    = 0.979; every choice the cheapest: near the least temperature searched (0.01)."""
    choices = [((0.0, 1.0), 0)] * 50 + [((0.0, 1.0), 1)] * 18
    assert cal.fit_temperature(choices) == pytest.approx(1 / math.log(50 / 18), rel=1e-3)
    assert cal.fit_temperature([((0.0, 1.0), 0)] * 30) < 0.05
    assert cal.fit_temperature([((0.0, 1.0), 0)] * 19) is None


def test_what_cannot_be_calibrated_from_is_named():
    assert cal.unusable({"schema_version": 1}) == "a version-1 record (no key timing)"
    _, rec = scripted({1: (0, "right")})
    assert cal.unusable(rec) is None
    rec["games"][0]["rounds"][0]["demonstrations"][0]["keys"] = []
    assert cal.unusable(rec) == "no demonstration with a key log"
    rec["games"][0]["motion"]["motion"] = "cells"
    assert cal.unusable(rec).startswith("no game in the pixel world")


def test_calibrate_on_a_data_dir_with_no_usable_sessions_says_why_and_exits_2(tmp_path, capsys):
    sessions = tmp_path / "sessions"
    sessions.mkdir()
    assert main(["calibrate", "--data-dir", str(tmp_path)]) == 2
    assert "nothing to calibrate from" in capsys.readouterr().err
    old = {"schema_version": 1, "session_id": "old", "participant_id": "p", "simulated": False,
           "protocol": "pilot", "condition": "bibr", "seed": 1, "app_version": "0", "started_at": "2020-01-01T00:00:00Z",
           "finished_at": None, "settings": {"tick_ms": 100, "demos_per_round": 5, "max_rounds": 1,
                                             "n_estimators": 10}, "games": [], "survey": None}
    (sessions / "old.json").write_text(json.dumps(old))
    assert main(["calibrate", "--data-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].endswith("old.json: a version-1 record (no key timing); skipped")
    assert err[-1].startswith("bibr-tui: error: nothing to calibrate from") and "1 session file(s), none usable" in err[-1]


def test_calibrate_refuses_to_overwrite_its_out_file(tmp_path, capsys):
    out = tmp_path / "p.toml"
    out.write_text("x")
    assert main(["calibrate", "--data-dir", str(tmp_path), "--out", str(out)]) == 2
    assert "exists; use --force" in capsys.readouterr().err and out.read_text() == "x"


#: the small-scale recovery's settings of the timing parameters (the others at their defaults), spanning
#: benchmarks/recovery.py's ranges; the spreads between participants small (below), so that 20
#: participants give intervals narrow enough for a 20 % error to show
SETTINGS = ({"timing_sd_ms": 20.0, "timing_bias_ms": -40.0, "practice_rate": 0.1},
            {"timing_sd_ms": 50.0, "timing_bias_ms": 10.0, "practice_rate": 0.2},
            {"timing_sd_ms": 35.0, "timing_bias_ms": -15.0, "practice_rate": 0.05},
            {"timing_sd_ms": 60.0, "timing_bias_ms": -60.0, "practice_rate": 0.3})
SPREADS = {"timing_sd_ms": 0.1, "timing_bias_ms": 5.0, "practice_rate": 0.1}


@pytest.fixture(scope="module")
def recovery_dirs(tmp_path_factory):
    """Per setting of :data:`SETTINGS`, 20 BIBR participants of 10 demonstrations each (2 rounds of 5 on
    symmetric, ≥ 40 turns each, so most get their own fit): (the truth, their data dir)."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.participant import Population
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import simulate

    out = []
    for k, truth in enumerate(SETTINGS, 1):
        d = tmp_path_factory.mktemp(f"setting{k}")
        simulate(parse_protocol(SMALL_BIBR), SessionStore(d), participants=20, seed=k,
                 noise=Population.of(truth, SPREADS))
        out.append((truth, d))
    return out


def calibrate_settings(dirs) -> list:
    """(truth, calibration) per setting (10 resamples: the timing intervals are Student's t over the
    participants' own fits, not the bootstrap's)."""
    return [(truth, cal.calibrate_dirs([d], seed=k, bootstrap=10)) for k, (truth, d) in enumerate(dirs, 1)]


@pytest.fixture(scope="module")
def recovered(recovery_dirs):
    return calibrate_settings(recovery_dirs)


def coverage_misses(recovered) -> list[str]:
    """What the recovery criterion finds wrong, if anything. A 90 % interval covers its truth with
    probability 0.9, so over the 4 settings x 3 parameters: at least 8 of the 12 intervals cover (a
    right estimator has fewer with probability 0.4 %, binomial(12, 0.9)), and each parameter's cover in
    at least 2 of its 4 settings (fewer: 0.4 % per parameter) — about 1.5 % in all that a right
    estimator fails, taking the intervals as independent. Not one fixed seed asked to cover 4 of 4
    (0.66 by design), as before."""
    per = {name: sum(c.intervals[name]["mean"][0] <= truth[name] <= c.intervals[name]["mean"][1]
                     for truth, c in recovered) for name in SETTINGS[0]}
    misses = [f"{name}: {k}/{len(recovered)} covered" for name, k in per.items() if k < 2]
    if sum(per.values()) < 8:
        misses.append(f"{sum(per.values())}/12 intervals covered")
    return misses


@pytest.mark.slow
def test_parameter_recovery_at_a_small_scale(recovered):
    """The timing parameters' 90 % intervals cover the truth as often as 90 % intervals do
    (:func:`coverage_misses`), and the SD's and the bias's estimates keep the settings' order (the
    practice rate's need not: its truths 0.2 and 0.3 are within its intervals' half-width)."""
    assert coverage_misses(recovered) == [], [(t, {n: (c.means[n], c.intervals[n]["mean"]) for n in t})
                                               for t, c in recovered]
    for name in ("timing_sd_ms", "timing_bias_ms"):
        truths = [t[name] for t, _ in recovered]
        got = [c.means[name] for _, c in recovered]
        assert sorted(range(4), key=truths.__getitem__) == sorted(range(4), key=got.__getitem__), (name, got)


@pytest.mark.slow
def test_the_recovery_criterion_fails_on_an_estimator_whose_sd_is_20_percent_low(recovery_dirs, monkeypatch):
    """The same sessions, every timing fit's SD multiplied by 0.8: the criterion above says so (the SD's
    intervals cover in 0 of 4, and 5 of the 12 cover; 1 of 4 before the practice rates were partially
    pooled, 2026-12-22, when participants under 40 turns were left out; with Student's t for the SD's interval, before Cox's
    interval of a lognormal mean, 0 of 4 and 4 of 12; before the turns begun by a wrong key were timed
    from its tick and one-handed turns only while the other block held or was home, 1 of 4 and at least
    8 of 12)."""
    fit = cal.fit_timing

    def low(*args, **kwargs):
        out = fit(*args, **kwargs)
        return out | {"sd": 0.8 * out["sd"]} if out else out

    monkeypatch.setattr(cal, "fit_timing", low)
    assert coverage_misses(calibrate_settings(recovery_dirs)) == ["timing_sd_ms: 0/4 covered", "5/12 intervals covered"]


@pytest.mark.slow  # the same calibration as above (module-scoped): a quick run leaves both out
def test_the_params_file_calibrate_writes_is_the_one_simulate_reads(recovered, tmp_path):
    from bibr_tui.study.participant import load_params

    _, c = recovered[1]
    path = tmp_path / "p.toml"
    path.write_text(c.params_text("test"))
    pop = load_params(str(path))
    assert pop.mean("timing_sd_ms") == pytest.approx(c.means["timing_sd_ms"], rel=1e-5)
    assert "not identified" in path.read_text()  # the attention parameters: no joint play here
    assert c.notes["focus_dwell_ms"].startswith("not identified")
    assert not c.notes.get("temperature", "").startswith("not identified")  # estimated from the routes
    assert "mean" in c.intervals["temperature"]


def test_the_attention_pair_is_estimated_but_named_not_identified_with_no_interval(monkeypatch):
    """The dwell and the switch cost are not identified apart from the correction latency (and from each
    other: docs/simulation.md, *Parameter recovery*), so calibrate gives their estimate, which simulate
    uses, with no interval, each named not identified and written ``identified = false``. The attention
    fit itself (an emulator of simulated joint play) is replaced here by fixed values: what is checked
    is what calibrate makes of its estimate."""
    import random

    monkeypatch.setattr(cal, "fit_attention", lambda *a, **k: {"focus_dwell_ms": 400.0, "switch_cost_ms": 150.0})
    rng = random.Random(5)
    people = [cal.PersonData(f"p{k}", turns=[(1, 20.0 * round(rng.gauss(-10, 30) / 20)) for _ in range(12)])
              for k in range(6)]
    c = cal.calibrate_people(people, bootstrap=10)
    text = c.params_text("test")
    for name, value in (("focus_dwell_ms", 400.0), ("switch_cost_ms", 150.0)):
        assert c.means[name] == value and "mean" not in c.intervals.get(name, {}) and name in c.estimated
        assert c.notes[name].startswith("not identified separately from the correction latency")
        block = text[text.index(f"[{name}]"):].split("\n\n")[0]
        assert "identified = false" in block and "mean_interval" not in block, block


def test_a_resample_s_temperature_fit_from_the_choice_table_is_the_fit_of_its_own_choices():
    """The bootstrap takes a resample's counts from the table of every participant's route choices
    (:class:`ChoiceTable`, made once) instead of building its arrays again: the same fit to the last
    digit, kinds one resample lacks left out. 12 participants over three kinds of choice, one kind made
    only by participant 0 (left out of the resample), one participant with fewer than 10 choices."""
    import random

    rng = random.Random(4)
    kinds = (((0.0, 3.0), 1, 0), ((1.0, 3.0, 0.0), 1, 2), ((0.0, 1.0, 2.0, 2.0), -1, -1))
    people = []
    for k in range(12):
        g = []
        for j in range(6 if k == 11 else 40):
            e, back, ahead = kinds[j % 3 if k == 0 else j % 2]  # only participant 0 has the third kind
            g.append((e, rng.choices(range(len(e)), [math.exp(-x / 0.8) for x in e])[0], back, ahead))
        people.append(cal.PersonData(f"p{k}", choices=g))
    table = cal.ChoiceTable(people)
    sample = [people[j] for j in (1, 2, 2, 3, 5, 5, 5, 7, 8, 9, 10, 11)]
    direct = cal.fit_temperature_population([p.choices for p in sample], start=[0.0, -1.0, 0.0, 0.0, 0.0])
    assert table.fit(sample, start=[0.0, -1.0, 0.0, 0.0, 0.0]) == direct and direct is not None
    assert table.fit(people) == cal.fit_temperature_population([p.choices for p in people])
    assert table.fit(people[:4]) is None  # fewer than 5 participants with 10 choices


def test_the_log_sum_exp_is_scipy_s():
    import numpy as np
    from scipy.special import logsumexp

    a = np.array([[[0.0, -1.5, -np.inf], [-700.0, -800.0, -np.inf]], [[3.0, 2.0, 1.0], [-np.inf, 0.5, -2.0]]])
    with np.errstate(divide="ignore"):  # log(0) = -inf where every entry is -inf, as scipy's
        for axis in (0, 1, 2):
            assert np.allclose(cal._logsumexp(a, axis=axis), logsumexp(a, axis=axis), rtol=1e-15, atol=1e-300)
        assert np.allclose(cal._logsumexp(a, axis=2, keepdims=True), logsumexp(a, axis=2, keepdims=True),
                           rtol=1e-15, atol=1e-300)


def test_the_emulator_s_light_record_reads_as_the_record():
    """The attention emulator reads its simulated joint demonstrations from the episodes' ticks as they
    are (:func:`_light_record`), not from their records: :func:`_episode` gives the same from both, on
    four joint demonstrations of the symmetric map by a noisy participant (a late turn, bumps, gaps)."""
    import dataclasses
    import random

    from bibr_tui.study.participant import Population, person_demonstration
    from bibr_tui.world.maps import resolve_map

    world = make_world(resolve_map("symmetric"), "pixels")
    person = Population.of({"timing_sd_ms": 60.0, "switch_cost_ms": 250.0}).draw(random.Random(2))
    via_record, light = cal.PersonData("a"), cal.PersonData("a")
    for n in range(1, 5):
        ep = person_demonstration(Game(world, "joint", label="e", seed=n, index=1), n, person, n=n)
        cal._episode(via_record, world, ep.to_json(world), (0, 1), True, n)
        cal._episode(light, world, cal._light_record(ep), (0, 1), True, n)
    assert via_record.joint_turns and via_record.gaps and via_record.joint_onsets
    assert dataclasses.asdict(light) == dataclasses.asdict(via_record)


def test_the_attention_emulator_gives_the_same_surfaces_from_two_processes(monkeypatch):
    """``jobs`` processes simulate the emulator's grid points, each from its own seeded draws: the same
    surfaces as one process (a small emulator: 3 participants of 1 demonstration a point)."""
    import numpy as np

    from bibr_tui.world.maps import resolve_map

    monkeypatch.setattr(cal, "EMULATOR_PEOPLE", 3)
    monkeypatch.setattr(cal, "EMULATOR_DEMOS", 2)
    world = make_world(resolve_map("symmetric"), "pixels")
    people = [cal.PersonData("p", joint_maps={("rows",): [world, 1]}, joint_n=[1, 2])]
    means = {n: cal.SPECS[n].mean for n in cal.NAMES}
    one = cal._emulator(people, means, 3, {}, jobs=1)
    assert one is not None
    two = cal._emulator(people, means, 3, {}, jobs=2)
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])


def test_the_recovery_table_prints_a_bound_that_reads_as_the_truth_with_more_digits():
    """benchmarks/recovery.py's cells: a bound that at 3 digits reads as the truth but is not gets
    digits until it does not, so the table says whether the interval covers it; other bounds keep 3."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "recovery.py"
    spec = importlib.util.spec_from_file_location("recovery_for_test", path)
    recovery = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recovery)
    assert [recovery.bound(x, t) for x, t in ((0.2004, 0.2), (0.19996, 0.2), (0.0, 0.0), (27.61, 10.0),
                                              (-59.98, -60.0), (0.276, 0.2))] == \
        ["0.2004", "0.19996", "0", "27.6", "-59.98", "0.276"]
    truth = {n: 0.2 for n in recovery.RANGES}
    c = cal.Calibration({"temperature": 0.24}, {}, {"temperature": {"mean": (0.2004, 0.276)}}, {}, 30, [],
                        estimated={"temperature"})
    assert "0.2 → 0.24 [0.2004, 0.276]" in recovery.table_row("temperature", [(truth, c)] * 3)


def test_the_joint_fit_knows_a_turn_is_pressed_when_focus_comes_back():
    """600 joint turns (SD 40 ms, bias -40 ms), half decided when focus came back 9 ticks after the
    earliest decision, a fifth later still (:func:`joint_turns`): :func:`switch_ticks` finds the pile at
    9 and the joint fit's SD is within 15 % of 40 (over seeds 0-7 it gave 34.7-41.8; 34.8-40.2 before
    2026-12-22, when its likelihood was of the presses by the pile only); the timing fit
    of one-handed turns (censored on the first tick, the bias at its truth), as the pooled joint fit
    reads them, is more than 50 % high (66-69 over those seeds: the pile is its late side)."""
    import random

    rows = joint_turns(random.Random(7), 600, 40.0, -40.0, 9)
    assert cal.switch_ticks(rows, TICK) == 9
    fit = cal.fit_joint_timing(rows, TICK, 0.0, bias0=-20.0)
    assert fit["switch_ticks"] == 9 and abs(fit["sd"] - 40.0) < 6.0 and abs(fit["bias"] + 40.0) < 8.0, fit
    plain = cal.fit_timing([(n, e) for n, e, a in rows if e != a], TICK, {"rate": 0.0, "bias": -40.0},
                           censored=[(n, e) for n, e, a in rows if e == a])
    assert plain["sd"] > 60.0, plain


def test_the_dual_task_sd_is_the_joint_participants_mean_square_less_the_one_handed_ones():
    """√(mean joint SD² - mean one-handed SD²) / exp(0.3²/2) over the participants' own fits (0.3: the
    dual-task SD's default spread): joint SDs 50, 50 and 60, one-handed 40, 40 and 40 → √(2,866.7 -
    1,600) / 1.046 = 34.0 ms; with 2 joint fits of their own, the pooled fit's value is kept."""
    est = {"dual_task_sd_ms": 99.0}
    people = [cal.PersonData(f"p{k}") for k in range(6)]
    joint = {"p0": {"sd": 50.0}, "p1": {"sd": 50.0}, "p2": {"sd": 60.0}}
    own = {f"p{k}": ({"sd": 40.0, "own_rate": True}, 50) for k in (3, 4, 5)}
    cal._own_dual(est, people, own, joint)
    worked = math.sqrt((2500 + 2500 + 3600) / 3 - 1600) / math.exp(0.045)
    assert est["dual_task_sd_ms"] == pytest.approx(worked)
    few = {"dual_task_sd_ms": 99.0}
    cal._own_dual(few, people, own, {"p0": {"sd": 50.0}, "p1": {"sd": 50.0}})
    assert few["dual_task_sd_ms"] == 99.0  # fewer than 3 joint fits of their own: the pooled fit's
