"""A turn begun by a wrong first key is timed from that key's tick (bibr_tui/study/calibrate.py,
``_wrong_keys`` and ``_episode``; docs/simulation.md, *Parameter recovery*, 2026-12-21, the practice rate's
low bias): the participant model presses the wrong key on the tick its planned offset puts the turn on and
the right key a tick later, so the offset is the first key's. Timed at the right key's own tick, a turn
after a reversal came out as 20 ms - its offset and one after a key into the other side not at all."""

from __future__ import annotations

import random

from bibr_tui.study import calibrate as cal
from bibr_tui.study import participant as pm
from bibr_tui.study.game import Game
from bibr_tui.study.participant import Person, person_demonstration
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from calibrate_builders import scripted


def test_a_turn_begun_by_a_reversal_is_timed_from_the_reversal_s_tick():
    """OPEN, the left block going right (before tick k at x = 36 + 2 (k - 1)). "left" acting on tick 15
    (x = 64, 2 px before the middle of cell (1, 2) at 66: -20 ms), "down" on tick 16: one wrong first key,
    and the turn -20 ms, as "down" alone on tick 15 is. Timed at tick 16 it was +40 ms: the block had
    stepped back to x = 62 and the error was read along "left", 20 - (-20)."""
    _, rec = scripted({1: (0, "right"), 15: (0, "left"), 16: (0, "down")})
    data = cal.extract(rec)
    assert data.wrong == 1 and data.turns == [(1, -20.0)] and data.censored == []
    _, rec = scripted({1: (0, "right"), 15: (0, "down")})
    assert cal.extract(rec).turns == [(1, -20.0)]


def test_a_turn_begun_by_a_key_into_the_other_side_is_timed_too():
    """"up" acting on tick 15 (above is open on OPEN: the block moves up 2 px), "down" on tick 16: one
    wrong first key and the turn -20 ms. Timed at tick 16 it was no turn at all ("down" after "up" is a
    reversal, not a right angle), so the turns a wrong key began were half of them lost, half mirrored."""
    _, rec = scripted({1: (0, "right"), 15: (0, "up"), 16: (0, "down")})
    data = cal.extract(rec)
    assert data.wrong == 1 and data.turns == [(1, -20.0)]


def _one_handed(person: Person, demos: int, seed: int = 0) -> cal.PersonData:
    """``demos`` BIBR round-1 demonstrations on symmetric by ``person``, the n-th at practice n, read as
    calibrate reads them."""
    w = make_world(resolve_map("symmetric"), "pixels")
    data = cal.PersonData("t")
    for n in range(1, demos + 1):
        ep = person_demonstration(Game(w, "bibr", label="a", seed=seed, index=1), seed * 1000 + n, person, n=n)
        if ep.status == "complete":
            cal._episode(data, w, ep.to_json(w), (0,), False, n)
    return data


def test_the_model_s_wrong_first_keys_leave_every_turn_at_its_offset():
    """The real demonstrator on symmetric, timing SD 0 and bias -40 ms (2 ticks early, inside the
    window), every planned turn begun by a wrong key with probability 0.5: every timed turn is at -40 ms
    (before: the reversals' at +60 ms, 20 - (-40)), and wrong_turn's share of the timed turns is near 0.5
    (binomial: within 4 SDs)."""
    person = Person(**(dict.fromkeys(pm.NAMES, 0.0) | {"timing_bias_ms": -40.0, "wrong_turn": 0.5}))
    data = _one_handed(person, 8)
    timed = data.turns + data.censored
    assert len(timed) >= 20 and {e for _, e in timed} == {-40.0}
    share = data.wrong / len(timed)
    assert abs(share - 0.5) <= 4 * (0.25 / len(timed)) ** 0.5, (data.wrong, len(timed))


def test_a_practising_population_with_wrong_keys_gets_its_practice_rate_back():
    """Eight participants drawn through the participant model's own code path (``Population.draw``, the
    spreads at their defaults) from a population of SD 40 ms at n = 1, bias -50 ms, practice rate 0.4
    (SD 10.2 ms by the 30th demonstration) and wrong first keys in 25 % of planned turns; 30
    demonstrations each (about 4.5 s). The 90 % intervals of the means of their own fits (calibrate's
    ``own_timing`` and ``own_mean_intervals``) cover the population's rate and bias: 0.386 [0.287, 0.485]
    for drawn rates averaging 0.388. Before, the reversals' mirror images at about +70 ms, far from the
    practised presses at -60 and -40, gave 0.255 [0.128, 0.383]."""
    from bibr_tui.study.participant import Population

    pop = Population.of({"timing_sd_ms": 40.0, "timing_bias_ms": -50.0, "practice_rate": 0.4, "wrong_turn": 0.25})
    people = []
    for k in range(1, 9):
        data = _one_handed(pop.draw(random.Random(k)), 30, seed=k)
        data.session_id = f"p{k}"
        people.append(data)
    fits = cal.own_timing(people, 0.1)
    assert sum(f["own_rate"] for f, _ in fits.values()) == 8
    got = cal.own_mean_intervals(people, fits)
    lo, hi = got["practice_rate"]
    assert lo <= 0.4 <= hi, got
    lo, hi = got["timing_bias_ms"]
    assert lo <= -50.0 <= hi, got
