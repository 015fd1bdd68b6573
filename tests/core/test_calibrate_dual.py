"""The dual-task SD's interval when it is made from the participants' own fits (bibr_tui/study/calibrate.py,
:func:`own_dual_interval`; docs/simulation.md, *Parameter recovery*): Welch's t interval of the difference of
the mean joint SD² and the mean one-handed SD², through the estimate's √(·) / exp(s²/2) — not the
participant bootstrap, whose resamples with fewer than 3 joint fits fall back on the pooled fit (another
estimator) and set the percentile's tail."""

from __future__ import annotations

import math

import pytest

from bibr_tui.study import calibrate as cal


def people_with(joint_sds: list[float], one_sds: list[float]):
    """Joint participants with an own joint fit of the given SDs and one-handed ones with an own timing fit
    (their own rate) of the given SDs, as :func:`own_joint` and :func:`own_timing` return them."""
    people, joint, own = [], {}, {}
    for k, sd in enumerate(joint_sds):
        people.append(cal.PersonData(f"j{k}"))
        joint[f"j{k}"] = {"sd": sd, "bias": -20.0}
    for k, sd in enumerate(one_sds):
        people.append(cal.PersonData(f"o{k}"))
        own[f"o{k}"] = ({"sd": sd, "bias": -20.0, "rate": 0.1, "aimed": 1.0, "own_rate": True}, 100)
    return people, own, joint


def test_welch_s_interval_worked_by_hand():
    """Joint SDs 40, 50, 60 ms, one-handed 20, 30, 40: the mean squares 2,566.7 and 966.7, their squared
    standard errors 334,444 and 121,111, Welch-Satterthwaite df = 455,556² / (334,444² / 2 + 121,111² / 2)
    = 3.28, t(0.95, 3.28) = 2.2735, half-width 1,534.5; the interval √(1,600 ∓ 1,534.5) / exp(0.3² / 2) =
    [7.74, 53.52] ms around the estimate √1,600 / 1.046 = 38.24 (:func:`_own_dual`)."""
    people, own, joint = people_with([40.0, 50.0, 60.0], [20.0, 30.0, 40.0])
    lo, hi = cal.own_dual_interval(people, own, joint)
    assert lo == pytest.approx(7.736, abs=0.01) and hi == pytest.approx(53.523, abs=0.01)
    est = {"dual_task_sd_ms": 0.0}
    assert cal._own_dual(est, people, own, joint)
    assert est["dual_task_sd_ms"] == pytest.approx(38.240, abs=0.01) and lo < est["dual_task_sd_ms"] < hi


def test_a_difference_whose_interval_reaches_below_zero_gives_a_lower_end_of_zero():
    """Joint SDs barely above the one-handed ones: the difference's interval reaches below 0, the SD's lower
    end is 0 (as the estimate is when the difference is negative)."""
    people, own, joint = people_with([31.0, 29.0, 35.0, 33.0], [30.0, 32.0, 28.0])
    lo, hi = cal.own_dual_interval(people, own, joint)
    assert lo == 0.0 and hi > 0.0


def test_no_interval_unless_the_own_fits_make_the_estimate():
    """Fewer than 3 joint fits (or one-handed fits of their own rate): :func:`_own_dual` keeps the pooled
    fit, so its bootstrap interval stands and this gives None; a one-handed fit at the pooled rate does not
    count."""
    people, own, joint = people_with([40.0, 50.0], [20.0, 30.0, 40.0])
    assert cal.own_dual_interval(people, own, joint) is None
    people, own, joint = people_with([40.0, 50.0, 60.0], [20.0, 30.0, 40.0])
    own["o2"] = (own["o2"][0] | {"own_rate": False}, 100)
    assert cal.own_dual_interval(people, own, joint) is None


def test_equal_values_give_an_interval_of_no_width():
    """No spread in either group: the interval is the estimate itself (no division by a zero variance)."""
    people, own, joint = people_with([50.0] * 3, [30.0] * 3)
    lo, hi = cal.own_dual_interval(people, own, joint)
    assert lo == hi == pytest.approx(40.0 / math.exp(0.045))
