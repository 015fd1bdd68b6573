"""Builders shared by the calibrate tests (tests/core/test_calibrate*.py): scripted demonstrations and
turns as the participant model makes them, and the small BIBR protocol of the recovery tests."""

from __future__ import annotations

from bibr_tui.study.game import Game, GameSettings
from bibr_tui.world.episode import EpisodeRecorder
from bibr_tui.world.keymaps import QWERTY, hands_for
from bibr_tui.world.motion import make_world
from builders import OPEN

TICK = 20.0


def scripted(presses: dict[int, tuple[int, str]], method: str = "bibr", ticks: int = 40) -> tuple[Game, dict]:
    """A pixel-world game on OPEN whose one demonstration has the key ``presses[k]`` (block, heading) acting
    on tick ``k`` (logged at ``(k - 0.5) × 20`` ms, the first at 0), ``ticks`` ticks long; and its record."""
    g = Game(make_world(OPEN, "pixels"), method, label="open", seed=0, index=1, settings=GameSettings())
    live = g.new_demonstration()
    for k in range(1, ticks + 1):
        if k in presses:
            live.set_heading(presses[k][0], presses[k][1], 0.0 if k == 1 else (k - 0.5) * TICK)
        live.tick(k * TICK)
    g.add_demonstration(live.finish("timed_out"))
    rec = {"schema_version": 2, "session_id": "t", "simulated": True, "settings": {"tick_ms": TICK},
           "games": [g.to_json()]}
    rec["games"][0]["rounds"][0]["demonstrations"][0]["status"] = "complete"  # calibrate reads only these
    return g, rec


def joint_turns(rng, n: int, sd: float, bias: float, c: int, tick: float = TICK) -> list[tuple[int, float, float]]:
    """Joint turns as the participant model makes them, each (demo n, error ms, the earliest decision's
    error ms): decidable from 140 ms before the window's middle (7 ticks), decided then (focus on the
    block, 3 in 10), ``c`` ticks later (focus back from the other block, 5 in 10) or later still (the
    dwell not over: 1-20 ticks more), pressed at the later of the decision and the middle + N(bias, sd²)
    (to the tick); kept if within the window (150 ms past the middle)."""
    out = []
    while len(out) < n:
        u = rng.random()
        decided = 0 if u < 0.3 else c if u < 0.8 else c + rng.randint(1, 20)
        press = max(decided, 7 + round(rng.gauss(bias, sd) / tick))
        e = -140.0 + press * tick
        if e <= 150.0:
            out.append((1, e, -140.0))
    return out


def demonstration(w, taught: tuple[int, ...], presses: dict[int, list[tuple[int, str]]], ticks: int = 40):
    """A complete demonstration on ``w`` in which the blocks ``taught`` take the headings ``presses[k]``
    (block, heading) on tick ``k`` — each key logged at ``(k - 0.5) × 20`` ms (the first at 0) with the
    block it steered, by the hand :func:`hands_for` gives it —, every other block holding."""
    rec = EpisodeRecorder(w, "demonstration")
    hands = hands_for(w.n_blocks, taught)
    heading: dict[int, str | None] = {i: None for i in taught}
    for k in range(1, ticks + 1):
        for i, h in presses.get(k, ()):
            rec.log_key(0.0 if k == 1 else (k - 0.5) * TICK, QWERTY.hands[hands[i]].key_for(h), "applied", block=i)
            heading[i] = h
        acts = tuple(heading.get(j) for j in range(w.n_blocks))
        rec.tick(acts, tuple("human" if j in taught else "hold" for j in range(w.n_blocks)), k * TICK)
    return rec.finish("complete")


def runaway_turns() -> list[tuple[int, float]]:
    """88 one-handed turns: 8 in the first demonstration spread over -80..+40 ms, then 80 over
    demonstrations 2-41 alternating -40 and -20 ms — the presses of a bias of -30 ms (halfway between two
    ticks) with an SD under a tick's resolution. An SD of 0 after the first demonstration puts half of
    them on each tick, exactly what is seen, so the likelihood rises with the rate without bound."""
    first = [0.0, 40.0, 20.0, 0.0, -60.0, 20.0, -20.0, -80.0]
    return [(1, e) for e in first] + [(2 + k // 2, -40.0 if k % 2 else -20.0) for k in range(80)]


def drawn_turns(seed: int, demos: int = 40, sd: float = 40.0, rate: float = 0.3,
                bias: float = -20.0) -> list[tuple[int, float]]:
    """5 one-handed turns in each of demonstrations 1..``demos``, pressed at bias + N(0, (sd · n^-rate)²) to
    the tick, those inside -140..+150 ms kept (the measured window)."""
    import random

    rng = random.Random(seed)
    out = []
    for n in range(1, demos + 1):
        for _ in range(5):
            e = TICK * round(rng.gauss(bias, sd * n ** -rate) / TICK)
            if -140.0 <= e <= 150.0:
                out.append((n, e))
    return out


SMALL_BIBR = """
name = "bibr-small"
conditions = ["bibr"]
[defaults]
demos_per_round = 5
max_rounds = 2
stop_on_success = false
[[games]]
label = "one"
map = "symmetric"
"""
