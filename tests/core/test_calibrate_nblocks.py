"""``bibr-tui calibrate`` on sessions of schema version 3 (games of 3 or 4 blocks, teaching by groups;
issue 26): what it reads of them, worked by hand on a scripted three-block game, and what it names as
left out (docs/simulation.md, *Calibration*)."""

from __future__ import annotations

from bibr_tui.cli import main
from bibr_tui.study import calibrate as cal
from bibr_tui.world.motion import make_world
from calibrate_builders import demonstration
from helpers import world
from nblock_sessions import RecordedGame, nblock_session, write_session

TICK = 20.0

#: OPEN (tests/builders.py) with a third block: C starts at (4, 1), its goal c at (4, 5); rows 1-3 as OPEN
TRIO_OPEN = world(
    "#######",
    "#A...B#",
    "#.....#",
    "#b...a#",
    "#C...c#",
    "#######",
    name="trio-open",
)


def trio_record(rounds: list[tuple[tuple[int, ...], dict]]) -> dict:
    """A schema-3 session record of one three-block game on TRIO_OPEN in the pixel world, one
    demonstration per round: (taught blocks, presses) each."""
    w = make_world(TRIO_OPEN, "pixels")
    game = RecordedGame(w, "trio", [{"index": r, "taught": taught, "training": [], "rollout": None,
                                     "demonstrations": [demonstration(w, taught, presses)]}
                                    for r, (taught, presses) in enumerate(rounds, 1)])
    rec = nblock_session([game], tick_ms=TICK).to_json()
    assert rec["schema_version"] == 3 and rec["games"][0]["n_blocks"] == 3
    return rec


def test_a_three_block_game_s_one_handed_turns_are_timed_as_in_the_two_block_game():
    """Round 1 teaches block C alone, on the left hand ("d", then "w", each logged with block 2: the key
    map alone would say block 0). C goes right from (4, 1) at x = 36, 2 px a tick, as A does on OPEN:
    "up" acting on tick 17 finds it at x = 68, 2 px past the middle of cell (4, 2) (x = 66), whose side
    above is open: 20 ms late, one-handed. Round 2 teaches A alone: "down" on tick 15, 20 ms early (the
    two-block test's numbers). Both while the other blocks hold, so C's round is no two-handed play."""
    rec = trio_record([((2,), {1: [(2, "right")], 17: [(2, "up")]}),
                       ((0,), {1: [(0, "right")], 15: [(0, "down")]})])
    keys = rec["games"][0]["rounds"][0]["demonstrations"][0]["keys"]
    assert [(k["key"], k["block"]) for k in keys] == [("d", 2), ("w", 2)]
    assert cal.unusable(rec) is None
    data = cal.extract(rec)
    assert data.turns == [(1, 20.0), (2, -20.0)] and data.joint_turns == [] and data.censored == []


def test_a_two_handed_round_of_three_blocks_gives_joint_turns_but_no_attention_statistics():
    """A round teaching A and C at once (A on the left hand, C on the right: "right", then "up"): both
    turns are two-handed (the dual-task SD's data), A's "down" on tick 17 +20 ms and C's "up" on tick 15
    -20 ms; but the gaps between the hands, the bumps and late turns that the attention fit compares with
    simulated two-block joint play are left out, nor are route choices read, and the record says so."""
    rec = trio_record([((0, 2), {1: [(0, "right"), (2, "right")], 15: [(2, "up")], 17: [(0, "down")]})])
    keys = rec["games"][0]["rounds"][0]["demonstrations"][0]["keys"]
    assert [(k["key"], k["block"]) for k in keys] == [("d", 0), ("right", 2), ("up", 2), ("s", 0)]
    data = cal.extract(rec)
    assert sorted(data.joint_turns) == [(1, -20.0), (1, 20.0)] and data.turns == []
    assert data.joint_demos == 0 and data.gaps == [] and data.joint_maps == {} and data.choices == []
    assert data.left_out == [f"games[0] 'trio' (3 blocks): {cal.N_BLOCKS_LEFT_OUT}"]


def test_a_two_block_game_of_a_schema_3_session_is_read_whole():
    """Teaching by groups on two blocks (the multilateral protocol's practice game): a round of one
    block is BIBR's one-handed play, its route choices read as in a BIBR game; nothing is left out."""
    w = make_world(world("#######", "#A...B#", "#.....#", "#b...a#", "#######", name="open"), "pixels")
    game = RecordedGame(w, "practice", [{"index": 1, "taught": (0,), "training": [], "rollout": None,
                                         "demonstrations": [demonstration(w, (0,), {1: [(0, "right")],
                                                                                    17: [(0, "down")]})]}])
    rec = nblock_session([game], tick_ms=TICK).to_json()
    rec["schema_version"] = 3  # written as 2 (two blocks, method ibr of one block is as BIBR); read as 3
    data = cal.extract(rec)
    assert data.turns == [(1, 20.0)] and data.choices and data.left_out == []


def test_versions_without_key_timing_are_named_by_their_version():
    assert cal.unusable({"schema_version": 1}) == "a version-1 record (no key timing)"
    assert cal.unusable({"schema_version": 4}) == "schema version 4 (calibrate reads 2 and 3)"


def test_calibrate_names_what_it_left_out_of_a_three_block_session(tmp_path, capsys):
    """The CLI reads a schema-3 session (no longer skipped as version 1) and says on stderr what of its
    three-block game it left out."""
    presses = {1: [(2, "right")], 17: [(2, "up")]}
    rec_rounds = [((2,), presses), ((0,), {1: [(0, "right")], 15: [(0, "down")]}),
                  ((2,), {1: [(2, "right")], 16: [(2, "up")]})]
    w = make_world(TRIO_OPEN, "pixels")
    game = RecordedGame(w, "trio", [{"index": r, "taught": taught, "training": [], "rollout": None,
                                     "demonstrations": [demonstration(w, taught, p)]}
                                    for r, (taught, p) in enumerate(rec_rounds, 1)])
    path = write_session(tmp_path, nblock_session([game], tick_ms=TICK))
    assert main(["calibrate", "--data-dir", str(tmp_path), "--bootstrap", "2"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("calibrated from 1 session(s); 0 skipped")
    assert f"{path}: games[0] 'trio' (3 blocks): its turn timing" in err
    assert "version-1" not in err


def test_a_participant_whose_turns_are_all_late_gets_no_practice_rate_of_its_own():
    """The practice rate is the timing SD's slope over log n: 48 one-handed turns all in demonstrations
    30-45 (a multilateral participant taught by pairs has one-handed turns only in its last game) do not
    identify it, so the participant's own fit keeps the rate given (0.1); the same turns spread over
    demonstrations 1-45 get a rate of their own. (One such simulated participant's own fit of both
    gave an SD of 2,328 ms at n = 1, for 38.8 drawn.)"""
    import random

    rng = random.Random(2)
    errors = [20.0 * round(rng.gauss(0.0, 30.0) / 20.0) for _ in range(48)]
    late = cal.PersonData("late", turns=[(30 + k % 16, e) for k, e in enumerate(errors)])
    spread = cal.PersonData("spread", turns=[(1 + k % 45, e) for k, e in enumerate(errors)])
    fits = cal.own_timing([late, spread], 0.1)
    assert fits["late"][0]["own_rate"] is False and fits["late"][0]["rate"] == 0.1
    assert fits["spread"][0]["own_rate"] is True
