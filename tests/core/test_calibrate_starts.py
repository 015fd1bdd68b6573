"""A participant's own timing fit from several starts (bibr_tui/study/calibrate.py, :func:`fit_own_timing`,
:data:`OWN_START_TICKS`, :data:`OWN_START_RATES`; docs/simulation.md, *Parameter recovery*): the best of a
small fixed set of Nelder-Mead searches, so that a participant whose presses nearly all fall on one tick
keeps a sane SD instead of the spike of SD ~ 0 the one-start search collapsed onto (three of seed 5's
setting 1 were refused for it), with the runaway guard still the last line."""

from __future__ import annotations

from collections import Counter

from bibr_tui.study import calibrate as cal
from calibrate_builders import runaway_turns

TICK = 20.0


def one_tick_turns() -> list[tuple[int, float]]:
    """120 turns, 3 in each of demonstrations 1-40: the first three demonstrations' spread over -60..-20
    ms, then every turn on -40 ms but every sixth on -20 — the presses of a bias of about -35 ms (a
    quarter tick from -40) whose SD falls under a tick with practice (like seed 5's participant 001-001:
    drawn SD 10.9 ms, rate 0.24, bias -34.9)."""
    first = [-60.0, -40.0, -20.0, -40.0, -20.0, -40.0, -60.0, -40.0, -40.0]
    rest = [(4 + k // 3, -20.0 if k % 6 == 5 else -40.0) for k in range(111)]
    return [(1 + k // 3, e) for k, e in enumerate(first)] + rest


def test_the_one_tick_turns_are_as_described_and_one_start_collapses_onto_the_spike():
    """98 presses on -40 ms, 20 on -20, 2 on -60. The search from the data's start (an SD of 5 ms: the
    errors' interquartile range is 0) ends at an SD of 0.78 ms at n = 1 and -log L 68.8 — refused by the
    runaway guard — where an SD of 12 ms with a rate of 0.28 has -log L 60.5 (worked below)."""
    turns = one_tick_turns()
    assert Counter(e for _, e in turns) == {-40.0: 98, -20.0: 20, -60.0: 2}
    one = cal.fit_timing(turns, TICK)
    assert one["sd"] < 1.0 and cal.rate_runaway(one) is not None, one
    assert abs(cal.timing_nll(one, turns, TICK) - 68.83) < 0.05


def test_presses_nearly_all_on_one_tick_keep_a_sane_sd():
    """The fit from several starts: SD 12.1 ms at n = 1, rate 0.28, bias -35.1 ms, -log L 60.50 — not
    refused. (With the rate fixed at 0.2 from the data's start alone: SD 10.2 ms, -log L 60.72, so the
    spike is the search's, not the likelihood's.)"""
    turns = one_tick_turns()
    fit = cal.fit_own_timing(turns, TICK)
    assert 10.0 < fit["sd"] < 14.0 and 0.25 < fit["rate"] < 0.32 and abs(fit["bias"] + 35.1) < 0.5, fit
    assert abs(cal.timing_nll(fit, turns, TICK) - 60.50) < 0.05
    assert cal.rate_runaway(fit) is None
    fixed = cal.fit_timing(turns, TICK, {"rate": 0.2})
    assert 9.0 < fixed["sd"] < 11.0 and abs(cal.timing_nll(fixed, turns, TICK) - 60.72) < 0.05, fixed


def test_the_best_start_wins():
    """:func:`fit_own_timing` is the search, among the data's start and the fixed ones (SD at n = 1 of one
    and three ticks × rates 0 and the model's default 0.1, the bias at the errors' median), whose end has
    the lowest -log L, taken in that order (a later end replaces the best so far only when lower by more
    than :data:`OWN_START_TIE`, the search's tolerance); here a fixed start's, not the data's."""
    turns = one_tick_turns()
    data = cal.fit_timing(turns, TICK)
    ends = [data] + [cal.fit_timing(turns, TICK, start={"bias": -40.0, "sd": k * TICK, "rate": r,
                                                        "aimed": data["aimed"]})
                     for k in cal.OWN_START_TICKS for r in cal.OWN_START_RATES]
    assert len(ends) == 5
    best = ends[0]
    for end in ends[1:]:
        if cal.timing_nll(end, turns, TICK) < cal.timing_nll(best, turns, TICK) - cal.OWN_START_TIE:
            best = end
    assert cal.fit_own_timing(turns, TICK) == best
    assert best is not data and cal.timing_nll(best, turns, TICK) < cal.timing_nll(data, turns, TICK) - 8.0


def test_a_fixed_rate_is_kept_and_searched_from_the_fixed_sds():
    """With the rate fixed (a participant fitted at the pooled rate) only the SD starts vary: at 0.3 the
    data's start alone ends on SD 2.0 ms (-log L 69.3), the fixed starts on 12.5 ms (60.5)."""
    turns = one_tick_turns()
    assert cal.fit_timing(turns, TICK, {"rate": 0.3})["sd"] < 2.5
    fit = cal.fit_own_timing(turns, TICK, {"rate": 0.3})
    assert fit["rate"] == 0.3 and 11.0 < fit["sd"] < 14.0, fit
    assert abs(cal.timing_nll(fit, turns, TICK) - 60.51) < 0.05


def test_own_timing_keeps_the_one_tick_participant_with_its_own_rate_and_still_refuses_a_runaway():
    """In :func:`own_timing` the one-tick participant gets its own rate (the commit before refused it: SD
    0.78 ms), and the runaway participant of test_calibrate_rate (a rate rising without bound: a
    likelihood's runaway, not a search's) is still refused and refitted at the pooled rate."""
    people = [cal.PersonData("one-tick", turns=one_tick_turns()), cal.PersonData("runaway", turns=runaway_turns())]
    refused: dict[str, str] = {}
    fits = cal.own_timing(people, 0.1, refused)
    assert fits["one-tick"][0]["own_rate"] is True and 10.0 < fits["one-tick"][0]["sd"] < 14.0
    assert list(refused) == ["runaway"] and fits["runaway"][0]["rate"] == 0.1
