"""Partial pooling of the participants' own practice rates (bibr_tui/study/calibrate.py, :func:`shrunk_rates`,
:func:`rate_variance`, :func:`pooled_partially`; docs/simulation.md, *Parameter recovery*, 2026-12-22): every
participant with at least 8 timed one-handed turns counts in the population's timing means, its rate its own
estimate shrunk toward the population's by how little its turns tell (an empirical-Bayes shrinkage), where
before a participant under 40 turns was fitted at the pooled rate and left out, and with fewer than 3 at 40
turns the pooled fit stood for all (the held-out prediction's symmetric game: 2 of 17). Worked by hand."""

from __future__ import annotations

import math

from bibr_tui.study import calibrate as cal
from calibrate_builders import drawn_turns as turns

TICK = 20.0


def test_the_rates_shrink_by_dersimonian_and_laird_by_hand():
    """Rates 0.1, 0.2, 0.6 of variances 0.01, 0.01, 0.04, and one of no information: weights 100, 100, 25,
    the fixed-effect mean 45 / 225 = 0.2, Q = 1 + 0 + 4 = 5 on 2 degrees of freedom, τ² = (5 - 2) / (225 -
    20,625 / 225) = 0.0225; the random-effects weights 1 / 0.0325, 1 / 0.0325, 1 / 0.0625 give μ = 0.24286;
    each rate (τ² r + v μ) / (τ² + v): 0.14396, 0.21319, 0.37143, and μ for the one of no information."""
    got = cal.shrunk_rates({"a": (0.1, 0.01), "b": (0.2, 0.01), "c": (0.6, 0.04), "d": (1.7, math.inf)})
    want = {"a": 0.14396, "b": 0.21319, "c": 0.37143, "d": 0.24286}
    assert all(abs(got[s] - want[s]) < 5e-5 for s in want), got
    assert cal.shrunk_rates({"a": (0.1, 0.01), "b": (0.2, math.inf)}) == {}


def test_a_rate_the_turns_do_not_bound_has_no_information():
    """Turns all in the first demonstration say nothing of the rate (the SD at n = 1 is the same whatever
    it is): the rate's variance is infinite; 200 turns over demonstrations 1-40 bound it (a variance under
    0.01, the rate's SE under 0.1)."""
    first = [(1, e) for _, e in turns(0, 40)]
    fit = cal.fit_own_timing(first, TICK, {"rate": 0.3})
    assert cal.rate_variance(fit, first, TICK) == math.inf
    spread = turns(0, 40)
    free = cal.fit_own_timing(spread, TICK)
    assert 0 < cal.rate_variance(free, spread, TICK) < 0.01, free


def test_participants_under_forty_turns_count_in_the_means():
    """Six participants of 6 demonstrations, 28-30 turns each (SD 40 ms, rate 0.3, bias -20 ms): none has
    the 40 turns for a rate of its own (:func:`own_timing` fits them at the pooled rate, and the means fell
    back on the pooled fit); partially pooled, all six count, each fitted at its shrunk rate, which lies
    among the free rates' range; the SD and bias means are theirs, the rate the random-effects mean of the
    free rates (DerSimonian and Laird), with its t interval (5 degrees of freedom) around it."""
    people = [cal.PersonData(f"p{k}", turns=turns(k, 6)) for k in range(6)]
    assert all(28 <= len(p.turns) <= 30 for p in people)
    own = cal.own_timing(people, 0.1)
    assert not any(f["own_rate"] for f, _ in own.values())
    pooled = cal.pooled_partially(people, own)
    assert sorted(pooled) == sorted(own) and all(f["own_rate"] for f, _ in pooled.values())
    free = [cal.fit_own_timing(p.turns, TICK)["rate"] for p in people]
    assert all(min(free) <= f["rate"] <= max(free) for f, _ in pooled.values()), (free, pooled)
    est = {"timing_sd_ms": 0.0, "timing_bias_ms": 0.0, "practice_rate": 0.0}
    cal._own_means(est, people, pooled, {})
    assert math.isclose(est["timing_sd_ms"], sum(f["sd"] for f, _ in pooled.values()) / 6)
    mu, _, se = cal.dersimonian_laird([(f["rate_free"], f["rate_var"]) for f, _ in pooled.values()])
    assert math.isclose(est["practice_rate"], max(0.0, mu)) and 0.0 < mu < 1.0, mu
    lo, hi = cal.own_mean_intervals(people, pooled)["practice_rate"]
    assert math.isclose(hi, mu + 2.015048 * se, rel_tol=1e-6), (lo, hi, mu, se)


def test_a_participant_whose_presses_fall_on_one_tick_stays_out_of_the_means():
    """Five participants as above and one whose 30 presses all fall on one tick (-20 ms): its fit at any rate
    is a spike (an SD at n = 1 far under 1 ms, outside the runaway bounds of 1-300 ms), no estimate, so it
    is left out of the means, as it was before partial pooling; with it in, Cox's interval of the mean SD
    (over the logs) ran off as seed 9's setting 2 did ([128, 2e8] ms for an estimate of 12.5)."""
    people = [cal.PersonData(f"p{k}", turns=turns(k, 6)) for k in range(5)]
    people.append(cal.PersonData("tick", turns=[(n, -20.0) for n in range(1, 7) for _ in range(5)]))
    pooled = cal.pooled_partially(people, cal.own_timing(people, 0.1))
    assert pooled["tick"][0]["own_rate"] is False and pooled["tick"][0]["sd"] < 1.0, pooled["tick"]
    assert all(pooled[f"p{k}"][0]["own_rate"] for k in range(5))
    lo, hi = cal.own_mean_intervals(people, pooled)["timing_sd_ms"]
    assert 20.0 < lo < 40.0 < hi < 80.0, (lo, hi)
