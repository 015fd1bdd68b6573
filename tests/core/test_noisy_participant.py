"""The rules of the simulated participant (bibr_tui/study/headless.py, docs/simulation.md), each pinned
on a hand-made map with the expected key log or tick count worked out by hand in the docstring.

Most tests put a scripted stand-in in the demonstrator's place (``demonstrator_says``): it says, tick
by tick, which heading each block wants and in how many ticks it is due (``Intent``), and records
what it was told. The noise model then acts on those wishes as the module docstring says, and the
key log of the (real) ``LiveDemonstration`` shows when each key was pressed: a key decided at tick
``k`` is logged at ``(k - 0.5) × tick`` (half a tick before the tick it acts on), except the first key
of a demonstration, which starts the clock at 0 ms.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from bibr_tui.learning.demonstrator import Intent, NoBestResponse
from bibr_tui.study import headless
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import (
    NO_NOISE,
    NoiseError,
    NoiseModel,
    noisy_demonstration,
)
from bibr_tui.world.motion import make_world
from builders import OPEN

TICK = 100.0  # ms
#: five ticks of 100 ms: no block of OPEN can get home in them (each needs 6 cells)
FIVE_TICKS_S = 0.5


def demonstrator_says(monkeypatch, script):
    """Replace the scripted demonstrator by ``script`` (tick k's wishes: ``script[k - 1]``, a pair
    ``(intent of block 0, intent of block 1)``, or an exception to raise; nothing after the script
    ends). Returns the list of
    the ``current`` headings it is told, one pair per tick."""
    told = []

    class Scripted:
        def __init__(self, *args, **kwargs):
            pass

        def intents(self, positions, current=(None, None)):
            told.append(tuple(current))
            k = len(told)
            says = script[k - 1] if k <= len(script) else (None, None)
            if isinstance(says, Exception):
                raise says
            return says

    monkeypatch.setattr(headless, "ScriptedDemonstrator", Scripted)
    return told


def joint_game(motion: str = "cells") -> Game:
    return Game(make_world(OPEN, motion), "joint", label="t", seed=0, index=1)


def keys(ep) -> list[tuple[float, str]]:
    return [(k["t_ms"], k["key"]) for k in ep.keys]


def planned(heading: str, due: int = 0) -> Intent:
    return Intent(heading, due, True)


# --- the time limit ----------------------------------------------------------------------------------

@pytest.mark.parametrize("motion", ["cells", "pixels"])
def test_a_participant_with_no_way_home_keeps_its_heading_until_the_time_limit(monkeypatch, motion):
    """Module docstring: when no best response exists the participant keeps its heading until the time
    limit and the demonstration is ``timed_out``. BIBR round 1 on OPEN (the right block holds still).
    Tick 1: first key "d" (0 ms); at tick 2 the demonstrator finds no way, for good (it is not asked
    again). At 1 ms ticks a 1 s limit is 1000 / 1 = 1000 ticks, the last at 1000 ms (not 1001), every
    one of them heading right on the one key pressed."""
    told = demonstrator_says(monkeypatch, [(planned("right"), None), NoBestResponse("no way")])
    g = Game(make_world(OPEN, motion), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion=motion))
    ep = noisy_demonstration(g, 1, NO_NOISE, tick_ms=1.0, time_limit_s=1.0)
    assert ep.status == "timed_out"
    assert len(ep.ticks) == 1000
    assert ep.ticks[-1].t_ms == 1000.0
    assert keys(ep) == [(0.0, "d")]
    assert {t.actions[0] for t in ep.ticks} == {"right"}
    assert ep.final_positions[1] == ep.start_positions[1]
    assert len(told) == 2


@pytest.mark.parametrize("limit_s, tick_ms, n", [
    (2.01, 10.0, 201),   # 2.01 × 1000 is 2009.9999999999998 in floating point: still the tick at 2010 ms
    (1.005, 10.0, 101),  # not a whole number of ticks: the tick at 1010 ms is the first past 1005 ms
    (0.06, 20.0, 3),     # exactly 3 ticks: the third, at 60 ms, is at the limit and ends it
])
def test_the_first_tick_at_or_past_the_time_limit_ends_a_demonstration(monkeypatch, limit_s, tick_ms, n):
    """The app's rule (ui/screens/game.py: a tick whose time is at or past the limit times the
    demonstration out), for the simulated participant too: ticks at tick_ms, 2 tick_ms, …; the first
    with k × tick_ms ≥ the limit is the last, so a 2.01 s limit at 10 ms runs 201 ticks, never 200
    (the old floor(2009.99… / 10))."""
    demonstrator_says(monkeypatch, [(planned("right"), None), NoBestResponse("no way")])
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    ep = noisy_demonstration(g, 1, NO_NOISE, tick_ms=tick_ms, time_limit_s=limit_s)
    assert ep.status == "timed_out"
    assert len(ep.ticks) == n


# --- what the demonstrator is told ---------------------------------------------------------------------

@pytest.mark.parametrize("method", ["joint", "bibr"])
def test_the_demonstrator_is_told_the_heading_decided_not_the_one_still_latched(monkeypatch, method):
    """Each tick the demonstrator is told, per block, the heading the participant has decided to press
    (a turn due later is already decided), else the block's latched heading (None for a block no key
    drives). Joint, and BIBR with the right block taught first (the left block is not driven by keys).

    Tick 1: the right block's first key "left" (pressed at once, 0 ms; joint: the left block's "right"
    too). Tick 2: the right block wants "down", due in 2 ticks (no noise: pressed at tick 4, 350 ms).
    Told: tick 1 nothing yet; tick 2 the latched "left"; ticks 3 and 4 the decided "down" while "left"
    is still latched; tick 5 "down" (latched at tick 4)."""
    left_block = planned("right") if method == "joint" else None
    told = demonstrator_says(monkeypatch, [(left_block, planned("left")), (None, planned("down", 2))])
    g = (joint_game() if method == "joint" else
         Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1,
              settings=GameSettings(motion="cells", bibr_first="right")))
    ep = noisy_demonstration(g, 1, NO_NOISE, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    h0 = "right" if method == "joint" else None
    assert told == [(None, None), (h0, "left"), (h0, "down"), (h0, "down"), (h0, "down")]
    first = [(0.0, "d")] if method == "joint" else []
    assert keys(ep) == first + [(0.0, "left"), (350.0, "down")]


def test_a_turn_one_hand_calls_off_does_not_hold_up_the_other_hand(monkeypatch):
    """Joint, no noise. Tick 1: first keys "d" and "left" (0 ms). Tick 2: the left block wants "down"
    in 2 ticks (due at tick 4). Tick 3: it wants "right" again, the heading still latched, so the
    pending "down" is called off (never pressed); in the same tick the right block wants "up" now:
    pressed at tick 3, (3 - 0.5) × 100 = 250 ms."""
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (planned("down", 2), None),
                                    (planned("right"), planned("up"))])
    ep = noisy_demonstration(joint_game(), 1, NO_NOISE, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (250.0, "up")]


# --- the timing of a planned turn ------------------------------------------------------------------------

class DrawsOf:
    """A stand-in for the participant's random source: ``gauss`` gives ``mu + sigma × z`` with the
    given z; ``random`` gives the given values in turn, then 0.5."""

    def __init__(self, z: float = 0.0, randoms=()):
        self.z, self.randoms = z, list(randoms)

    def gauss(self, mu, sigma):
        return mu + sigma * self.z

    def random(self):
        return self.randoms.pop(0) if self.randoms else 0.5


def draws(monkeypatch, **kwargs) -> None:
    monkeypatch.setattr(headless, "random", SimpleNamespace(Random=lambda seed: DrawsOf(**kwargs)))


def test_a_planned_turn_drawn_early_past_the_present_is_pressed_at_once(monkeypatch):
    """Timing noise N(0, 100 ms) at 100 ms ticks: SD 1 tick. BIBR, left block. Tick 1: first key "d"
    (0 ms, never delayed). Tick 2: a turn "down" due in 1 tick, drawn 3 SD early: 1 + (-3) = -2 ticks
    from now, but a key cannot be pressed in the past: pressed at tick 2 itself, (2 - 0.5) × 100 =
    150 ms (not at tick 3, 250 ms)."""
    draws(monkeypatch, z=-3.0)  # random() 0.5: no wrong key at P = 0
    demonstrator_says(monkeypatch, [(planned("right"), None), (planned("down", 1), None)])
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    noise = NoiseModel(timing_sd_ms=100.0, reaction_ms=0.0, wrong_turn=0.0, bimanual_window_ms=0.0,
                       bimanual_delay_ms=0.0, mirror_intrusion=0.0)
    ep = noisy_demonstration(g, 1, noise, tick_ms=TICK, time_limit_s=FIVE_TICKS_S)
    assert keys(ep) == [(0.0, "d"), (150.0, "s")]


# --- two hands at once -------------------------------------------------------------------------------

#: always the mirror intrusion (P = 1), two presses within 3 ticks (300 ms) are one act, no extra
#: delay, no reaction time (so the correction comes max(1, 0) = 1 tick after the intrusion)
ALWAYS_INTRUDES = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=0.0, bimanual_window_ms=300.0,
                             bimanual_delay_ms=0.0, mirror_intrusion=1.0)


@pytest.mark.parametrize("right_key, expected", [
    # the right block's "up" mirrors to "up" ("w"), not the left block's heading: pressed at tick 4
    # (350 ms), then the intended "s" one tick later (tick 5, 450 ms)
    ("up", [(0.0, "d"), (0.0, "up"), (350.0, "w"), (450.0, "s")]),
    # the right block's "left" mirrors to "right", the heading the left block has already: pressing it
    # again is no error to make; the intended "s" comes on time (tick 4, 350 ms)
    ("left", [(0.0, "d"), (0.0, "left"), (350.0, "s")]),
])
def test_a_mirror_intrusion_presses_the_other_hand_s_mirror_image_at_the_press_s_moment(
        monkeypatch, right_key, expected):
    """Joint. Tick 1: first keys "d" (left block right) and the right block's key (0 ms). Tick 2: the
    left block wants "down" in 2 ticks, at tick 4: 4 - 1 = 3 ticks after the right block's press,
    within the 3-tick window, and "down" is not the mirror image of "up" or "left": two different
    presses at once. With P = 1 the left hand first presses the mirror image of the other hand's key
    at the moment it meant to press, unless that is its heading already."""
    demonstrator_says(monkeypatch, [(planned("right"), planned(right_key)), (planned("down", 2), None)])
    ep = noisy_demonstration(joint_game(), 1, ALWAYS_INTRUDES, tick_ms=TICK, time_limit_s=0.6)
    assert keys(ep) == expected


def test_the_correction_after_a_mirror_intrusion_waits_a_reaction_time(monkeypatch):
    """As above ("up" on the right), with a mean reaction time of 100 ms = 1 tick, P = 0.6. The draws:
    0.5 < 0.6, an intrusion ("w" at tick 4, 350 ms); then the geometric reaction time, counting draws
    below 1 / (1 + 1) = 0.5: 0.1 and 0.2 count, 0.9 stops: 2 ticks, so "s" at tick 6, 550 ms."""
    draws(monkeypatch, randoms=[0.5, 0.1, 0.2, 0.9])
    demonstrator_says(monkeypatch, [(planned("right"), planned("up")), (planned("down", 2), None)])
    noise = NoiseModel(timing_sd_ms=0.0, reaction_ms=100.0, wrong_turn=0.0, bimanual_window_ms=300.0,
                       bimanual_delay_ms=0.0, mirror_intrusion=0.6)
    ep = noisy_demonstration(joint_game(), 1, noise, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (0.0, "up"), (350.0, "w"), (550.0, "s")]


def test_a_press_called_off_is_no_press_for_the_other_hand_to_coordinate_with(monkeypatch):
    """Joint, ALWAYS_INTRUDES. Tick 1: first keys "d" and "left" (0 ms). Tick 2: the right block wants
    "down" in 3 ticks (tick 5). Tick 3: it wants "left" again, the heading it has: the "down" is called
    off and never pressed. Tick 4: the left block wants "up" at once. The right hand's last press is
    then its "left" of tick 1 (3 ticks before, within the window, not the mirror image of "up"): the
    left hand's "up" is the later of the two and would copy the mirror image of "left", but that is
    "right", the left block's heading already, so "w" goes at tick 4, (4 - 0.5) × 100 = 350 ms. Had the
    called-off "down" counted, "up" would have met it one tick away and first pressed its mirror image
    "s" at 350 ms, "w" only at 450 ms."""
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (None, planned("down", 3)),
                                    (None, planned("left")), (planned("up"), None)])
    ep = noisy_demonstration(joint_game(), 1, ALWAYS_INTRUDES, tick_ms=TICK, time_limit_s=0.6)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (350.0, "w")]


def test_of_two_different_presses_the_later_one_waits_whichever_hand_decided_first(monkeypatch):
    """Joint, ALWAYS_INTRUDES. Tick 1: first keys "d" and "left". Tick 2: the left block decides
    "down" for tick 5 (450 ms). Tick 3: the right block decides "up" at once, tick 3 (250 ms): two
    ticks before the left hand's press, within the window, and "up" is not the mirror image of "down".
    The *later* press is the left hand's, though it was decided first: it is the one that copies the
    other hand's mirror image ("w" for "up", at its own moment, tick 5, 450 ms) and is corrected a tick
    later ("s", tick 6, 550 ms); the right hand's "up" goes on time at 250 ms. (The rule of
    docs/simulation.md, "the later waits"; before the fix the hand that decided second paid: "down"
    at 250 ms, "up" at 350 ms, "s" at 450 ms.)"""
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (planned("down", 3), None),
                                    (None, planned("up"))])
    ep = noisy_demonstration(joint_game(), 1, ALWAYS_INTRUDES, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (250.0, "up"), (450.0, "w"), (550.0, "s")]


def test_the_later_press_of_the_hand_that_decided_first_copies_no_mirror_image_it_is_heading_already(
        monkeypatch):
    """Joint, ALWAYS_INTRUDES. Tick 1: first keys "w" (the left block up, into the wall) and "left".
    Tick 2: the left block decides "down" for tick 5. Tick 3: the right block decides "up" at once:
    within the window, not the mirror image of "down", and earlier: the left hand's press is the later
    one. Its intrusion would be the mirror image of "up", "w" — the heading the left block has: no
    error to make, so "s" goes on time at tick 5, 450 ms."""
    demonstrator_says(monkeypatch, [(planned("up"), planned("left")), (planned("down", 3), None),
                                    (None, planned("up"))])
    ep = noisy_demonstration(joint_game(), 1, ALWAYS_INTRUDES, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "w"), (0.0, "left"), (250.0, "up"), (450.0, "s")]


def test_the_last_press_made_still_counts_after_a_later_one_is_called_off(monkeypatch):
    """Joint, ALWAYS_INTRUDES. Tick 1: first keys "d" and "left". Tick 2: the right block "up" at once
    (150 ms; within the window of the left hand's "d" of tick 1 and later, but the mirror image of "d"
    is "left", its heading already: no intrusion). Tick 3: it decides "right" for tick 6; tick 4 it
    wants "up" again, its heading: the "right" is called off, and the right hand's last press is its
    "up" of tick 2 again. Tick 5: the left block wants "down" at once: 5 - 2 = 3 ticks after that "up",
    within the window, not its mirror image, and later: the left hand first presses the mirror image
    of "up", "w" (450 ms), then "s" a tick later (550 ms)."""
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (None, planned("up")),
                                    (None, planned("right", 3)), (None, planned("up")), (planned("down"), None)])
    ep = noisy_demonstration(joint_game(), 1, ALWAYS_INTRUDES, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (150.0, "up"), (450.0, "w"), (550.0, "s")]


def test_a_probability_of_0_never_happens_even_on_a_draw_of_0(monkeypatch):
    """random() is uniform on [0, 1): an event of probability P happens when the draw is < P, so at
    P = 0 never, even on a draw of exactly 0.0 (with <= it would happen once in 2^53 draws, and every
    time on this stand-in, whose draws are all 0.0). Joint, P = 0 for a wrong key and for an intrusion.
    Tick 1: first keys "d" and "left". Tick 2: the left block "down" at once (its wrong-key draw: 0.0,
    not < 0), then the right block "up" at once: the same tick, not the mirror image of "down", so
    the right hand's is the later press (the left hand decides first); its intrusion draw 0.0 is not
    < 0 either. Both keys at tick 2, 150 ms, and nothing else."""
    draws(monkeypatch, randoms=[0.0] * 10)
    noise = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=0.0, bimanual_window_ms=300.0,
                       bimanual_delay_ms=0.0, mirror_intrusion=0.0)
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (planned("down"), planned("up"))])
    ep = noisy_demonstration(joint_game(), 1, noise, tick_ms=TICK, time_limit_s=0.4)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (150.0, "s"), (150.0, "up")]


def test_a_wrong_key_goes_at_the_planned_moment_and_the_right_one_a_tick_later(monkeypatch):
    """docs/simulation.md --wrong-turn: "a planned turn first goes one of the two other ways for one
    tick, then the right one". BIBR, left block, P = 1, no other noise. Tick 1: first key "d" (never
    wrong: the first key starts the clock). Tick 2: "down" due in 2 ticks: the wrong key at tick 4
    (350 ms), one of the two ways that are neither "down" nor the heading "right" ("w" or "a"), and
    "s" at tick 5 (450 ms)."""
    g = Game(make_world(OPEN, "cells"), "bibr", label="t", seed=0, index=1, settings=GameSettings(motion="cells"))
    noise = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=1.0, bimanual_window_ms=0.0,
                       bimanual_delay_ms=0.0, mirror_intrusion=0.0)
    for seed in range(4):
        demonstrator_says(monkeypatch, [(planned("right"), None), (planned("down", 2), None)])
        ep = noisy_demonstration(g, seed, noise, tick_ms=TICK, time_limit_s=0.6)
        (t0, k0), (t1, wrong), (t2, right) = keys(ep)
        assert (t0, k0, t1, t2, right) == (0.0, "d", 350.0, 450.0, "s")
        assert wrong in ("w", "a")


def test_the_later_press_waits_the_bimanual_delay(monkeypatch):
    """As above, without intrusions (P = 0) and with a mean bimanual delay of 100 ms = 1 tick. The
    draws, in turn: tick 2, the left hand's wrong-key draw (0.5, not < 0: no wrong key; the right
    hand's "left" of tick 1 is 4 ticks from tick 5, outside the window); tick 3, the left hand's
    geometric delay, counting draws below 1 / (1 + 1) = 0.5: 0.1 counts, 0.9 stops: 1 tick; its
    intrusion draw (0.5, not < 0); the right hand's wrong-key draw (0.5). So the later press, the
    left hand's "s" due at tick 5, goes at tick 6 (550 ms); the right hand's "up" at tick 3 (250 ms)
    does not wait."""
    draws(monkeypatch, randoms=[0.5, 0.1, 0.9])
    demonstrator_says(monkeypatch, [(planned("right"), planned("left")), (planned("down", 3), None),
                                    (None, planned("up"))])
    noise = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=0.0, bimanual_window_ms=300.0,
                       bimanual_delay_ms=100.0, mirror_intrusion=0.0)
    ep = noisy_demonstration(joint_game(), 1, noise, tick_ms=TICK, time_limit_s=0.7)
    assert keys(ep) == [(0.0, "d"), (0.0, "left"), (250.0, "up"), (550.0, "s")]


NOISE_MSG = "noise: times >= 0 ms, 0 <= wrong_turn <= 1, 0 <= mirror_intrusion <= 1"


@pytest.mark.parametrize("kw", [{"wrong_turn": 1.5}, {"wrong_turn": -0.1}, {"mirror_intrusion": 1.01},
                                {"reaction_ms": -1.0}])
def test_noise_out_of_range_refused_with_its_message(kw):
    """wrong_turn is a probability: 1.5 > 1 is refused, with the documented text."""
    with pytest.raises(NoiseError) as e:
        NoiseModel(**kw)
    assert str(e.value) == NOISE_MSG


def test_noise_probability_bounds_accepted():
    """0 and 1 are probabilities: accepted."""
    NoiseModel(wrong_turn=1.0, mirror_intrusion=0.0)
    NoiseModel(wrong_turn=0.0, mirror_intrusion=1.0)
