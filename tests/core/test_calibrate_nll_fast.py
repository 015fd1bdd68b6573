"""The joint timing likelihood's kept parts (``calibrate.JointArrays``, 2026-12-22): ``_joint_nll`` gives the
same number, bit for bit, as the likelihood written out whole as it was (below, the reference), for random
turns, parameters, pile ticks and practice rates, so every search, fit and calibration is unchanged."""

from __future__ import annotations

import math
import random

from bibr_tui.study import calibrate as cal

TICK = 20.0


def reference_nll(theta, arrays, c, tick_ms, rate):
    """``_joint_nll`` as of 7947ae3, every part computed at each call."""
    import numpy as np
    from scipy.special import ndtr

    n, e, a, k, kmax, moved, count = arrays
    bias, log_sd = float(theta[0]), float(theta[1])
    logits = [0.0] + [min(50.0, max(-50.0, float(x))) for x in theta[2:5]]
    top_logit = max(logits) if c else max(0.0, logits[3])
    w = [math.exp(x - top_logit) if c or j in (0, 3) else 0.0 for j, x in enumerate(logits)]
    w0, w1, w2, u = (x / sum(w) for x in w)
    sd = math.exp(min(8.0, max(-5.0, log_sd))) * n ** -rate
    half = tick_ms / 2
    below = ndtr((e + half - bias) / sd)
    mass = below - ndtr((e - half - bias) / sd)
    top = ndtr((a + kmax * tick_ms + half - bias) / sd)
    attended = np.where((k == 0) | moved, below, mass)
    returned = np.where(k < c, 0.0, np.where((k == c) | moved, below, mass))
    later = np.maximum(kmax - c, 1)
    late = np.where(k > c, (below + (k - c - 1) * mass) / later, 0.0)
    lik = w0 * attended + w1 * returned + w2 * late + u / (kmax + 1)
    seen = w0 * top + w1 * np.where(c <= kmax, top, 0.0) + w2 * np.where(kmax > c, top, 0.0) + u
    return float(-(count * np.log(np.maximum(lik / seen, 1e-300))).sum())


def turns(rng: random.Random, m: int) -> list[tuple]:
    """``m`` timed joint turns: demo 1-10, an earliest decision 0-7 ticks before the window's start, a
    press on one of the window's ticks, another block's move on a tick now and then."""
    rows = []
    for _ in range(m):
        earliest = -140.0 - TICK * rng.randrange(8)
        rows.append((1 + rng.randrange(10), earliest + TICK * rng.randrange(20), earliest, rng.random() < 0.1))
    return rows


def test_the_kept_parts_give_the_likelihood_bit_for_bit():
    rng = random.Random(2026_12_22)
    compared = 0
    for trial in range(40):
        arrays = cal._joint_arrays(turns(rng, rng.choice([1, 5, 60, 300])), TICK)
        plain = tuple(arrays)  # a bare tuple is read too (and keeps nothing)
        for _ in range(25):
            theta = [rng.uniform(-200, 200), rng.uniform(-6, 9), *(rng.uniform(-60, 60) for _ in range(3))]
            c, rate = rng.randrange(0, 30), rng.choice([0.0, 0.1, 0.3, rng.random()])
            want = reference_nll(theta, arrays, c, TICK, rate)
            assert cal._joint_nll(theta, arrays, c, TICK, rate) == want, (trial, theta, c, rate)
            assert cal._joint_nll(theta, plain, c, TICK, rate) == want
            compared += 1
    assert compared == 1000


def test_a_search_goes_the_same_way_with_the_kept_parts():
    """pile_search on 60 turns, against the same search through the reference likelihood: the same tick, the
    same fits to the last bit."""
    rng = random.Random(5)
    rows = turns(rng, 60)
    got = cal.pile_search(rows, TICK)
    real = cal._joint_nll
    try:
        cal._joint_nll = reference_nll
        want = cal.pile_search(rows, TICK)
    finally:
        cal._joint_nll = real
    assert got[0] == want[0] and got[3] == want[3]
    assert list(got[1].x) == list(want[1].x) and got[1].fun == want[1].fun
    assert list(got[2].x) == list(want[2].x) and got[2].fun == want[2].fun
