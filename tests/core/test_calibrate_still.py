"""A one-handed turn is timed only while every other block holds or is home (bibr_tui/study/calibrate.py,
``_others_still``; docs/simulation.md, *Parameter recovery*, 2026-12-21, the practice rate's low bias):
while the other block moves by its learned policy, a move of it can change the demonstrator's plan on any
tick, and the turn is then decided late, on or past the window's middle, and pressed at once, where
calibrate counts its error from the cell's entry as a press aimed at the middle."""

from __future__ import annotations

import json

from bibr_tui.study import calibrate as cal
from calibrate_builders import SMALL_BIBR, scripted


def test_a_turn_made_while_the_other_block_moves_by_its_policy_is_counted_but_not_timed():
    """OPEN, "down" acting on tick 16 with the block at the middle: 0 ms, timed while the other block
    holds. The same record with the other block's controller "policy" on one tick of the turn's approach
    (the ticks from the one before the block's centre entered the cell to the press; record tick 12):
    counted among the timed turns (``timed``, wrong_turn's denominator) but not in ``turns``; on a tick
    before the approach (record tick 3) it does not matter, and "done" (home) is as "hold"."""
    _, rec = scripted({1: (0, "right"), 16: (0, "down")})
    data = cal.extract(rec)
    assert data.turns == [(1, 0.0)] and data.timed == 1
    for k, who, timed in ((12, "policy", []), (3, "policy", [(1, 0.0)]), (12, "done", [(1, 0.0)])):
        changed = json.loads(json.dumps(rec))
        changed["games"][0]["rounds"][0]["demonstrations"][0]["ticks"][k]["controllers"][1] = who
        data = cal.extract(changed)
        assert data.turns == timed and data.timed == 1, (k, who)


def test_every_turn_timed_from_the_model_is_at_its_offset(tmp_path):
    """Three participants of the participant model (timing SD 0, bias -20 ms, no wrong keys, no spreads)
    on symmetric, 2 rounds of 5 (round 2: the other block moves by its learned policy): every one-handed
    turn calibrate times is at -20 ms (about 95 of 125; the others made while the other block moved).
    Before, those were timed too, and one came out at +140 ms: decided when the block was past the
    middle, pressed at once (the model's intent due then), read as a press 140 ms late."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.participant import NAMES, Population
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import simulate

    pop = Population.of({"timing_sd_ms": 0.0, "timing_bias_ms": -20.0, "wrong_turn": 0.0}, dict.fromkeys(NAMES, 0.0))
    simulate(parse_protocol(SMALL_BIBR), SessionStore(tmp_path), participants=3, seed=3, noise=pop)
    errors, timed = set(), 0
    for f in sorted((tmp_path / "sessions").glob("*.json")):
        data = cal.extract(json.loads(f.read_text()))
        errors |= {e for _, e in data.turns + data.censored}
        timed += data.timed
        assert len(data.turns) + len(data.censored) < data.timed
    assert errors == {-20.0} and timed >= 60
