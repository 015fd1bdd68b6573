"""The timing SD's 90 % interval (:func:`calibrate.own_mean_intervals`): Cox's interval of a lognormal mean
over the participants' own SDs (:func:`calibrate.cox_interval`), not Student's t (docs/simulation.md,
*Parameter recovery*, 2026-12-21)."""

from __future__ import annotations

import math
import random

import pytest

from bibr_tui.study import calibrate as cal
from bibr_tui.study.participant import Population


def _own(sds: list[float], biases: list[float] | None = None):
    people = [cal.PersonData(f"p{i}") for i in range(len(sds))]
    biases = biases or [-20.0] * len(sds)
    fits = {p.session_id: ({"sd": sd, "bias": b, "rate": 0.1, "aimed": 0.99, "own_rate": True}, 100)
            for p, sd, b in zip(people, sds, biases)}
    return people, fits


def test_cox_s_interval_worked_by_hand():
    from scipy.stats import t as student

    # logs of 20, 30, 40, 50, 60: mean 3.618435, variance S² 0.188149 (sum of squares 0.752597 / 4);
    # half = t(0.95, 4) 2.131847 × √(0.188149 / 5 + 0.188149² / 8) = 2.131847 × 0.205073 = 0.437185;
    # exp(3.618435 + 0.094075 ∓ 0.437185)
    lo, hi = cal.cox_interval([20.0, 30.0, 40.0, 50.0, 60.0], float(student.ppf(0.95, 4)))
    assert lo == pytest.approx(26.4518, rel=1e-5)
    assert hi == pytest.approx(63.4146, rel=1e-5)


def test_the_timing_sd_gets_cox_s_interval_and_the_bias_student_s():
    from scipy.stats import t as student

    people, fits = _own([20.0, 30.0, 40.0, 50.0, 60.0], [-30.0, -25.0, -20.0, -15.0, -10.0])
    ivs = cal.own_mean_intervals(people, fits)
    assert ivs["timing_sd_ms"] == pytest.approx((26.4518, 63.4146), rel=1e-5)  # t's: [24.9, 55.1]
    half = float(student.ppf(0.95, 4)) * math.sqrt(62.5 / 5)  # the biases' variance 62.5
    assert ivs["timing_bias_ms"] == pytest.approx((-20.0 - half, -20.0 + half))


def test_the_interval_is_not_lopsided_for_sds_drawn_as_the_model_draws_them():
    # 2,000 samples of 15 SDs drawn by Population.draw (mean 40 ms, the default spread): a right interval
    # misses about as often above as below; Student's t (before) put the population above it twice as often
    # as below (here 151 above, 71 below: 0.889 covered; this interval 113 and 85: 0.901)
    rng = random.Random(8)
    pop = Population.of({"timing_sd_ms": 40.0})
    below = above = 0
    for _ in range(2000):
        people, fits = _own([pop.draw(random.Random(rng.getrandbits(32))).timing_sd_ms for _ in range(15)])
        lo, hi = cal.own_mean_intervals(people, fits)["timing_sd_ms"]
        below += 40.0 < lo
        above += 40.0 > hi
    assert 150 <= below + above <= 250, (below, above)
    assert above <= 1.8 * below, (below, above)
