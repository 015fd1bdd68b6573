"""wrong_turn's 90 % interval (:func:`calibrate.wrong_turn_interval`): the share's delta-method interval on
the log scale with Student's t, not a percentile bootstrap over participants (docs/simulation.md,
*Parameter recovery*, 2026-12-21)."""

from __future__ import annotations

import math
import random

import pytest

from bibr_tui.study import calibrate as cal
from bibr_tui.study.participant import Population


def _person(sid: str, wrong: int, timed: int, turns: list[tuple[int, float]] | None = None) -> cal.PersonData:
    return cal.PersonData(sid, turns=list(turns or []), wrong=wrong, timed=timed)


def test_the_interval_worked_by_hand():
    # (wrong, timed) of five participants: R = 15 / 500 = 0.03; the residuals wrong - R timed are -1, 2,
    # -0.5, -0.5, 0, their squares sum to 5.5; SE = √(5.5 / (4 × 5)) / 100 = 0.0052440; t(0.95, 4) =
    # 2.131847; half = 2.131847 × 0.0052440 / 0.03 = 0.372650; 0.03 × exp(∓0.372650)
    people = [_person(f"p{i}", a, b) for i, (a, b) in enumerate([(2, 100), (5, 100), (1, 50), (4, 150), (3, 100)])]
    lo, hi = cal.wrong_turn_interval(people)
    assert lo == pytest.approx(0.0206672, rel=1e-5)
    assert hi == pytest.approx(0.0435473, rel=1e-5)
    assert math.sqrt(lo * hi) == pytest.approx(0.03)  # symmetric about the share on the log scale


def test_participants_without_timed_turns_are_not_counted_and_none_without_enough():
    two = [_person("a", 2, 100), _person("b", 3, 100)]
    assert cal.wrong_turn_interval(two) is None
    assert cal.wrong_turn_interval(two + [_person("c", 0, 0)]) is None  # a joint participant: no timed turn
    assert cal.wrong_turn_interval([_person(f"p{i}", 0, 100) for i in range(5)]) is None  # no wrong key


def test_calibrate_gives_wrong_turn_this_interval():
    rng = random.Random(3)
    people = []
    for i in range(8):
        turns = [(n, 20.0 * round(rng.gauss(-20, 30) / 20)) for n in range(1, 11) for _ in range(3)]
        people.append(_person(f"p{i}", rng.randint(0, 4), len(turns), turns))
    got = cal.calibrate_people(people, seed=1, bootstrap=20)
    assert got.intervals["wrong_turn"]["mean"] == cal.wrong_turn_interval(people)
    assert got.means["wrong_turn"] == pytest.approx(sum(p.wrong for p in people) / sum(p.timed for p in people))


def _coverage(interval, populations: int, seed: int) -> tuple[int, int, int]:
    """How often ``interval(people)`` covers the population's mean wrong-key rate, and how often the mean
    is below and above it: ~15 participants a population (of 30, each BIBR with probability 1/2), each
    rate drawn as the simulator draws it (mean 0.06, the default spread), wrong keys binomial over 150-250
    timed turns."""
    rng = random.Random(seed)
    pop = Population.of({"wrong_turn": 0.06})
    cover = below = above = 0
    for _ in range(populations):
        people = []
        for i in range(sum(rng.random() < 0.5 for _ in range(30))):
            w = pop.draw(random.Random(rng.getrandbits(32))).wrong_turn
            t = rng.randint(150, 250)
            people.append(_person(f"p{i}", sum(rng.random() < w for _ in range(t)), t))
        lo, hi = interval(people)
        cover += lo <= 0.06 <= hi
        below += 0.06 < lo
        above += 0.06 > hi
    return cover, below, above


def _percentile(people, rng=random.Random(0)):
    """calibrate's interval before: the percentile bootstrap of the share over participants."""
    xs = []
    for _ in range(100):
        s = [people[rng.randrange(len(people))] for _ in people]
        xs.append(sum(p.wrong for p in s) / max(1, sum(p.timed for p in s)))
    xs.sort()
    return xs[4], xs[95]


def test_the_interval_covers_the_population_mean_about_nine_times_in_ten():
    # 400 populations: a right 90 % interval covers 360 (binomial SD 6); the percentile bootstrap, with the
    # same populations, fewer and lopsided (the truth above it more often: the share is right-skewed)
    cover, below, above = _coverage(cal.wrong_turn_interval, 400, seed=22)
    old, old_below, old_above = _coverage(_percentile, 400, seed=22)
    assert cover >= 348, (cover, below, above)
    assert above <= 2 * below + 6, (below, above)
    assert old < cover, (old, old_below, old_above)  # (here 357, below 18, above 25; the percentile 344, 20, 36)
