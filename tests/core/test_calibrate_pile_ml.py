"""The dual-task SD's own joint fits choose the pile tick by maximum likelihood (bibr_tui/study/calibrate.py,
:func:`fit_joint_timing`, :func:`pile_search`; docs/simulation.md, *Parameter recovery*, 2026-12-22): every
timed joint turn is in the likelihood at every candidate tick — attended (pressed at the later of its
earliest decision and its due moment), returned with focus at the pile tick, returned later, or aimed at
no window — so the candidates' likelihoods compare; and a press on a tick another block entered a new cell
(the joint demonstrator decides again then) is censored there. Worked by hand."""

from __future__ import annotations

import math
import random

from bibr_tui.study import calibrate as cal
from calibrate_builders import scripted

TICK = 20.0


def practised(rng: random.Random, n: int, returned: float, c: int) -> list[tuple[int, float, float]]:
    """Joint turns decidable 140 ms before the window's middle (7 ticks), their presses due at the middle +
    N(-20, 8²) ms (tighter than a tick: about 8 in 10 on tick 6), each decided on its earliest tick or, a
    share ``returned`` of them, when focus came back ``c`` ticks later (pressed at the later of the
    decision and the due moment, to the tick)."""
    out = []
    while len(out) < n:
        decided = c if rng.random() < returned else 0
        out.append((1, -140.0 + max(decided, 7 + round(rng.gauss(-20.0, 8.0) / TICK)) * TICK, -140.0))
    return out


def test_the_pile_tick_is_the_likelihood_s_not_the_tightest_presses_mode():
    """400 practised turns, 35 % returned at tick 12: tick 6 (the normal's mode) has 201 presses against 32
    and 32 beside it, tick 12 the pile's 135 against none. Read as the tick standing highest above its
    neighbours (calibrate before 2026-12-22) the pile is tick 6, the normal's own peak (K10's diagnosis A:
    the fit then took the returned turns for the normal's late side); by maximum likelihood over the same
    turns at every candidate it is tick 12, the pile is accepted, and the SD is within a quarter of 8."""
    rows = practised(random.Random(0), 400, 0.35, 12)
    by = [sum(1 for _, e, a in rows if round((e - a) / TICK) == k) for k in range(15)]
    assert by[5:8] == [32, 201, 32] and by[11:14] == [0, 135, 0], by
    assert cal.switch_ticks(rows, TICK) == 12
    fit = cal.fit_joint_timing(rows, TICK, 0.0)
    assert "refused" not in fit and fit["switch_ticks"] == 12, fit
    assert abs(fit["sd"] - 8.0) < 2.0 and abs(fit["bias"] + 20.0) < 4.0, fit


def test_each_component_s_likelihood_of_one_turn_by_hand():
    """One turn pressed 20 ms early (tick 6 of 14 after its earliest decision at -140 ms), bias -20 ms, SD
    20 ms, all weight on one component (the others' logits -50). Attended: the normal's mass over its tick,
    Φ(½) - Φ(-½) = 0.38292, over the mass inside the window, Φ(8.5) ≈ 1: -log L 0.9600; pressed on a
    tick another block entered a new cell, censored there: Φ(½) = 0.69146, 0.3689. Returned at tick 6: the
    mass below it, 0.3689; at tick 8 it cannot be (a press before focus came back): only the attended
    share's e^-50 is left, -log L over 50. Returned
    later than tick 3 (decided on one of its ticks 4-14, each 1/11): (Φ(½) + 2 × 0.38292) / 11 = 0.13248,
    2.0213. Aimed at no window: uniform over the window's 15 ticks, log 15 = 2.7081."""
    plain = cal._joint_arrays([(1, -20.0, -140.0)], TICK)
    moved = cal._joint_arrays([(1, -20.0, -140.0, True)], TICK)
    s = math.log(20.0)

    def nll(arrays, c, back=-50.0, late=-50.0, uniform=-50.0):
        return cal._joint_nll([-20.0, s, back, late, uniform], arrays, c, TICK, 0.0)

    assert abs(nll(plain, 0) - 0.9600) < 1e-4 and abs(nll(moved, 0) - 0.3689) < 1e-4
    assert abs(nll(plain, 6, back=50.0) - 0.3689) < 1e-4 and nll(plain, 8, back=50.0) > 50.0
    assert abs(nll(plain, 3, late=50.0) - 2.0213) < 1e-4
    assert abs(nll(plain, 5, uniform=50.0) - math.log(15)) < 1e-4


def test_every_candidate_tick_scores_the_same_turns():
    """The likelihood at any candidate tick with nothing returned is the no-pile likelihood of the same
    turns, to the last digit: the pile test's two models and every candidate's fit see every turn (before,
    the likelihood kept only the turns pressed by the candidate tick, a different set for each)."""
    rows = practised(random.Random(1), 300, 0.35, 12)
    arrays = cal._joint_arrays(rows, TICK)
    theta = [-25.0, math.log(15.0), -50.0, -50.0, -2.0]
    none = cal._joint_nll(theta, arrays, 0, TICK, 0.0)
    assert all(abs(cal._joint_nll(theta, arrays, c, TICK, 0.0) - none) < 1e-6 * none for c in range(1, 15))
    assert int(arrays[-1].sum()) == 300  # each distinct turn once, with its count


def test_a_press_on_a_tick_another_block_entered_a_new_cell_is_flagged():
    """A joint demonstration on OPEN: block 0 turns down on tick 16 at the window's middle (0 ms, decidable
    from -140 ms); block 1, set going down on tick 8, enters its next cell on tick 16 — the turn's fourth
    item is True (the joint demonstrator decided again then); set going on tick 7 or 9 it enters it on
    another tick: False."""
    for k1, moved in ((8, True), (7, False), (9, False)):
        _, rec = scripted({1: (0, "right"), k1: (1, "down"), 16: (0, "down")}, method="joint")
        assert cal.extract(rec).joint_timed == [(1, 0.0, -140.0, moved)], k1
