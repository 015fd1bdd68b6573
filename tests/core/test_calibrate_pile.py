"""The dual-task SD's own joint fits (bibr_tui/study/calibrate.py, :func:`fit_joint_timing`; docs/simulation.md,
*Parameter recovery*): a participant's pile of joint turns is accepted only when it stands out beyond chance
(a likelihood-ratio test against no pile), and a fit that runs away is no estimate; either refusal is
named, on calibrate's stderr too. Worked by hand on turns made as the participant model makes them."""

from __future__ import annotations

import random
from collections import Counter

from bibr_tui.cli import main
from bibr_tui.study import calibrate as cal
from bibr_tui.world.motion import make_world
from calibrate_builders import demonstration, joint_turns
from helpers import world
from nblock_sessions import RecordedGame, nblock_session, write_session

TICK = 20.0


def no_pile(rng: random.Random, n: int, sd: float, bias: float) -> list[tuple[int, float, float]]:
    """Joint turns with focus always on the block: each decidable 140 ms before the window's middle (7
    ticks), pressed at the later of then and the middle + N(bias, sd²) (to the tick), kept within the
    window (150 ms past the middle). No pile: nothing waits for focus to come back."""
    out = []
    while len(out) < n:
        e = -140.0 + max(0, 7 + round(rng.gauss(bias, sd) / TICK)) * TICK
        if e <= 150.0:
            out.append((1, e, -140.0))
    return out


def uniform(seed: int) -> list[tuple[int, float, float]]:
    """300 joint turns pressed uniformly over the window's 15 ticks (no normal, no pile)."""
    rng = random.Random(seed)
    return [(1 + rng.randrange(10), -140.0 + TICK * rng.randrange(15), -140.0) for _ in range(300)]


def counts(rows) -> list[int]:
    by = Counter(round((e - a) / TICK) for _, e, a in rows)
    return [by[k] for k in range(15)]


def test_a_clear_pile_is_accepted_at_its_tick():
    """600 joint turns (SD 40 ms, bias -40 ms), half decided when focus came back 9 ticks after the
    earliest decision: 354 presses on tick 9 against 12 and 9 beside it. The pile model against no pile
    (every turn decided on its earliest tick, the best normal and uniform share) gains a likelihood ratio
    of 111 (69 before 2026-12-22, of the turns by the pile only) where 12.4 is needed (¼χ²₀ + ½χ²₁ + ¼χ²₂
    at 0.01 / 14: the 14 candidate ticks 1-14; 10.2 before, ½χ²₁ for one share), and the fit is kept: SD
    within 15 % of 40."""
    rows = joint_turns(random.Random(0), 600, 40.0, -40.0, 9)
    assert counts(rows)[8:11] == [12, 354, 9]
    fit = cal.fit_joint_timing(rows, TICK, 0.0, bias0=-20.0)
    assert "refused" not in fit and fit["switch_ticks"] == 9
    assert abs(fit["needs"] - 12.42) < 0.01 and fit["lr"] > 50.0, fit
    assert abs(fit["sd"] - 40.0) < 6.0, fit


def test_a_normal_without_a_pile_gets_no_pile_though_its_mode_stands_above_its_neighbours():
    """400 turns decided on their earliest tick (SD 20 ms, about a tick; no pile): the normal's mode, tick
    5, has 145 presses against 110 and 89 beside it. A count against its neighbours' would call that a
    pile (binomial(344, 1/3) of at least 145: p = 0.0004, under 0.01 / 9 for the 9 ticks it could have
    read); the likelihood's best pile tick is 4 (calibrate read tick 5, the mode, before 2026-12-22), and
    its likelihood ratio against no pile is 3.4 (11.6 needed; 0.02 at tick 5 before, the likelihood of
    the turns by the tick): no pile, and the fit is the one without it, SD 20.4 ms (``switch_ticks`` 0;
    from 2026-12-19 to 2026-12-22 such a participant got no joint fit of its own; before the pile test
    the pile was kept, an SD of 15 ms)."""
    from scipy.stats import binom

    rows = no_pile(random.Random(0), 400, 20.0, -40.0)
    assert counts(rows)[3:8] == [22, 110, 145, 89, 30] and cal.switch_ticks(rows, TICK) == 4
    assert binom.sf(144, 110 + 145 + 89, 1 / 3) < 0.01 / 9
    fit = cal.fit_joint_timing(rows, TICK, 0.0, bias0=-20.0)
    assert "refused" not in fit and fit["switch_ticks"] == 0 and abs(fit["sd"] - 20.0) < 2.0, fit
    assert fit["lr"] < 5.0 and abs(fit["needs"] - 11.56) < 0.01


def test_presses_spread_uniformly_have_no_pile():
    """300 turns pressed uniformly over the window's 15 ticks (no normal, no pile): the sharpest peak is
    tick 13's 34 presses (17 and 25 beside it), a fluctuation; the likelihood's best pile tick is 13 too,
    its likelihood ratio 5.6, under the 12.4 needed, and without a pile 93 % of the presses fall to the
    uniform share (presses aimed at no window), so the participant gets no joint fit of its own. (A search of the no-pile model from a
    bias near the default alone stays in a local optimum here and gave a ratio of 15: the searches
    start from a grid of biases too.) On four such seeds none is accepted (eight until 2026-12-22: each is a
    whole search, 1 CPU s; the README's line holds four)."""
    rows = uniform(0)
    assert counts(rows)[12:15] == [17, 34, 25]
    fit = cal.fit_joint_timing(rows, TICK, 0.0)  # (its refusal names the likelihood's tick: switch_ticks's)
    assert fit["refused"].startswith("no pile beyond chance (at tick 13"), fit
    assert fit["refused"].endswith("needed), and without one 93% of its presses aimed at no window"), fit
    assert 5.0 < fit["lr"] < 6.5
    assert all("refused" in cal.fit_joint_timing(uniform(s), TICK, 0.0) for s in range(1, 4))


def test_a_fit_that_runs_away_is_no_estimate():
    """The participant of seed 3's setting 4 (docs/simulation.md): its pile past the window, the peak
    read at tick 4, its fit SD 514 ms and bias +1,517 ms — a normal centred a second past the window. Refused
    for its bias; an SD at the bound (300 ms, the window's width) or a pile past the window's late edge
    (tick 15 after a turn decidable at -140 ms: +160 ms, past +150) too; a fit inside them is kept, its
    pile on the window's last tick (14: +140 ms) too."""
    assert cal.runaway({"sd": 514.0, "bias": -20.0}, 4, -140.0, TICK).startswith("its fit ran away (SD 514 ms")
    assert cal.runaway({"sd": 40.0, "bias": 1517.0}, 4, -140.0, TICK).startswith("its fit ran away (bias +1517 ms")
    assert cal.runaway({"sd": 300.0, "bias": -20.0}, 4, -140.0, TICK) is not None
    assert cal.runaway({"sd": 40.0, "bias": -20.0}, 15, -140.0, TICK).startswith("its pile at tick 15 lies past")
    assert cal.runaway({"sd": 40.0, "bias": -20.0}, 14, -140.0, TICK) is None


def test_own_joint_names_whom_it_refused():
    """:func:`own_joint` keeps the accepted fits and names the participants with joint turns it refused
    (one without joint turns, a BIBR participant, is not named)."""
    people = [cal.PersonData("pile", joint_timed=joint_turns(random.Random(0), 600, 40.0, -40.0, 9)),
              cal.PersonData("flat", joint_timed=no_pile(random.Random(0), 400, 20.0, -40.0)),
              cal.PersonData("aimless", joint_timed=uniform(0)),
              cal.PersonData("bibr")]
    refused: dict[str, str] = {}
    fits = cal.own_joint(people, 0.0, -20.0, refused)
    assert list(fits) == ["pile", "flat"] and list(refused) == ["aimless"]
    assert refused["aimless"].startswith("no joint fit of its own (dual_task_sd_ms): no pile beyond chance")


def test_calibrate_names_a_refused_joint_participant_on_stderr(tmp_path, capsys, monkeypatch):
    """The CLI says on stderr, after the session's file, that its joint turns gave no joint fit of its
    own, and why (the session's joint turns are the uniform ones above, put in by a wrapped extract)."""
    w = make_world(world("#######", "#A...B#", "#.....#", "#b...a#", "#######", name="open"), "pixels")
    game = RecordedGame(w, "open", [{"index": 1, "taught": (0,), "training": [], "rollout": None,
                                     "demonstrations": [demonstration(w, (0,), {1: [(0, "right")], 15: [(0, "down")]})]}])
    path = write_session(tmp_path, nblock_session([game], tick_ms=TICK))
    real = cal.extract

    def with_joint_turns(rec):
        data = real(rec)
        data.joint_timed = uniform(0)
        return data

    monkeypatch.setattr(cal, "extract", with_joint_turns)
    assert main(["calibrate", "--data-dir", str(tmp_path), "--bootstrap", "2"]) == 0
    err = capsys.readouterr().err
    assert f"{path}: no joint fit of its own (dual_task_sd_ms): no pile beyond chance (at tick 13" in err
