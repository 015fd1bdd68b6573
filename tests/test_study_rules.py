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
from bibr_tui.study.headless import NO_NOISE, NoiseModel, noisy_demonstration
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
