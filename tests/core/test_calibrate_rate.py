"""A participant's own practice-rate fit (bibr_tui/study/calibrate.py, :func:`own_timing`, :func:`rate_runaway`;
docs/simulation.md, *Parameter recovery*): a fit whose rate ran away is no estimate of it; the participant
is refitted with the rate fixed at the pooled fit's, left out of the population's means and named, on
calibrate's stderr too. Worked by hand on turns like those of the participant of seed 4's setting 4 whose
own rate came out 9.13 (drawn 0.625)."""

from __future__ import annotations

import math

from bibr_tui.cli import main
from bibr_tui.study import calibrate as cal
from bibr_tui.world.motion import make_world
from calibrate_builders import demonstration, drawn_turns, runaway_turns
from helpers import world
from nblock_sessions import RecordedGame, nblock_session, write_session

TICK = 20.0


def test_turns_on_two_ticks_after_the_first_demonstration_run_the_rate_away():
    """The free fit of the runaway turns: bias -30 ms, SD 43 ms at n = 1 and a rate of 6.1 — past the
    model's bound of 2 (at n = 2 an SD of 0.6 ms). With the rate fixed the fit is an ordinary one (0.1:
    SD 12.2 ms)."""
    fit = cal.fit_timing(runaway_turns(), TICK)
    assert fit["rate"] > 5.0 and abs(fit["bias"] + 30.0) < 0.1, fit
    fixed = cal.fit_timing(runaway_turns(), TICK, {"rate": 0.1})
    assert fixed["rate"] == 0.1 and 10.0 < fixed["sd"] < 15.0, fixed


def test_a_rate_at_the_model_s_bound_or_an_sd_outside_the_window_is_no_estimate():
    """The guard: a rate at or past ±2 (SPECS: the model's 0-2; a rate a little below 0 is a fit's scatter
    around a population at 0 and kept), an SD at n = 1 outside 1-300 ms (the joint fit's bounds)."""
    ok = {"rate": 0.3, "sd": 40.0}
    assert cal.rate_runaway(ok) is None
    assert cal.rate_runaway(ok | {"rate": -0.1}) is None
    assert cal.rate_runaway(ok | {"rate": 1.99}) is None
    assert cal.rate_runaway(ok | {"rate": 2.0}).startswith("its fit ran away (rate 2, at or past the model's ±2)")
    assert cal.rate_runaway(ok | {"rate": 9.13}).startswith("its fit ran away (rate 9.13")
    assert cal.rate_runaway(ok | {"rate": -2.5}) is not None
    assert cal.rate_runaway(ok | {"sd": 2328.0}).startswith("its fit ran away (SD 2.33e+03 ms at n = 1, outside 1-300)")
    assert cal.rate_runaway(ok | {"sd": 0.5}) is not None


def test_a_runaway_rate_is_refused_and_refitted_at_the_pooled_rate_and_a_sane_one_kept():
    """:func:`own_timing` with the pooled rate 0.1: the runaway participant gets no rate of its own — its
    fit is the one with the rate fixed at 0.1, named in ``refused`` —; the sane one (drawn rate 0.3) keeps
    its own rate, 0.25, and is not named."""
    people = [cal.PersonData("runaway", turns=runaway_turns()), cal.PersonData("sane", turns=drawn_turns(1))]
    refused: dict[str, str] = {}
    fits = cal.own_timing(people, 0.1, refused)
    run, sane = fits["runaway"][0], fits["sane"][0]
    assert run["own_rate"] is False and run["rate"] == 0.1
    assert run == cal.fit_timing(runaway_turns(), TICK, {"rate": 0.1}) | {"own_rate": False}
    assert sane["own_rate"] is True and abs(sane["rate"] - 0.249) < 0.01, sane
    assert list(refused) == ["runaway"]
    assert refused["runaway"].startswith("no practice rate of its own: its fit ran away (rate 6.1"), refused


def test_the_population_rate_is_the_mean_of_the_rates_kept():
    """Three sane participants and the runaway one: the population's practice rate is the mean of the three
    own rates (0.31 for a drawn 0.3), not pulled to 1.76 by the runaway's 6.1; the SD and bias means leave
    it out too, as they leave out every participant fitted at the pooled rate."""
    people = [cal.PersonData(f"s{k}", turns=drawn_turns(k)) for k in (1, 2, 3)]
    people.append(cal.PersonData("runaway", turns=runaway_turns()))
    fits = cal.own_timing(people, 0.1)
    kept = [fits[f"s{k}"][0] for k in (1, 2, 3)]
    est = {"timing_sd_ms": 0.0, "timing_bias_ms": 0.0, "practice_rate": 0.0}
    cal._own_means(est, people, fits, {})
    assert math.isclose(est["practice_rate"], sum(f["rate"] for f in kept) / 3)
    assert math.isclose(est["timing_sd_ms"], sum(f["sd"] for f in kept) / 3)
    assert 0.25 < est["practice_rate"] < 0.35, est


def test_calibrate_names_a_refused_rate_on_stderr_and_counts_it_in_the_note(tmp_path, capsys, monkeypatch):
    """The CLI says on stderr, after the session's file, that it has no practice rate of its own, and why
    (the session's one-handed turns are the runaway ones, put in by a wrapped extract); the practice
    rate's note counts it."""
    w = make_world(world("#######", "#A...B#", "#.....#", "#b...a#", "#######", name="open"), "pixels")
    game = RecordedGame(w, "open", [{"index": 1, "taught": (0,), "training": [], "rollout": None,
                                     "demonstrations": [demonstration(w, (0,), {1: [(0, "right")], 15: [(0, "down")]})]}])
    path = write_session(tmp_path, nblock_session([game], tick_ms=TICK))
    real = cal.extract

    def with_runaway_turns(rec):
        data = real(rec)
        data.turns, data.censored = runaway_turns(), []
        return data

    monkeypatch.setattr(cal, "extract", with_runaway_turns)
    assert main(["calibrate", "--data-dir", str(tmp_path), "--bootstrap", "2"]) == 0
    out, err = capsys.readouterr()
    assert f"{path}: no practice rate of its own: its fit ran away (rate 6.1" in err
    line = next(x for x in out.splitlines() if x.startswith("practice_rate"))
    assert "1 participant(s)' own rate ran away (named on stderr" in line, line
