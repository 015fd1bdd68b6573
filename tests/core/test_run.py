"""The rules of a study run (bibr_tui/study/run.py) and of balanced assignment (bibr_tui/study/assignment.py)
that a resume, a survey, a stop, a move (and a move whose save fails), a save failure put in words, the
session's lock, abandoning a game and the end-of-session summaries must keep.

Every session here plays on a hand-made two-lane map (the LANES map of tests/builders.py): the left block
``A`` runs 4 cells right to ``a``, the right block ``B`` 4 cells left to ``b``; no turn, no wall on the way.
"""

from __future__ import annotations

import errno
import json
import os
import shutil

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.study.assignment import balanced_condition
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.run import GameSummary, StudyRun, save_error_text, set_stalls
from builders import demonstrate

LANES_MAP = """name: lanes

#######
#A...a#
#b...B#
#######
"""


def protocol(tmp_path, *, defaults: str = 'motion = "cells"', game: str = "", top: str = ""):
    """A one-game protocol on the lanes map: one round of one demonstration, conditions bibr and joint;
    ``top``: more top-level lines (e.g. the assignment)."""
    (tmp_path / "lanes.txt").write_text(LANES_MAP)
    (tmp_path / "tiny.toml").write_text(f"""
name = "tiny"
conditions = ["bibr", "joint"]
{top}
[defaults]
demos_per_round = 1
max_rounds = 1
{defaults}
[[games]]
label = "lanes"
map = "{tmp_path / 'lanes.txt'}"
{game}
""")
    return load_protocol(str(tmp_path / "tiny.toml"))


def new_run(tmp_path, data_dir, **kwargs) -> StudyRun:
    kwargs.setdefault("condition", "joint")
    return StudyRun.new(protocol(tmp_path), SessionStore(data_dir), participant_id="p1", seed=3, **kwargs)


def learned_run(tmp_path, data_dir) -> StudyRun:
    """The lanes game in joint play, its one round demonstrated (A right, B left) and learned."""
    run = new_run(tmp_path, data_dir)
    game = run.next_game()
    demonstrate(game)  # "d" (A right) and "left" (B left): both home in 4 ticks
    game.learn()
    run.save()
    return run


def resumed(run: StudyRun) -> StudyRun:
    run.close()
    return StudyRun.resume(SessionStore(run.store.data_dir), run.session.session_id)


def saved_then_closed(tmp_path, data_dir) -> StudyRun:
    """A joint session with its one game started, saved, its lock let go (ready to be resumed)."""
    run = new_run(tmp_path, data_dir)
    run.next_game()
    run.close()
    return run


# --- resume keeps what the record says ------------------------------------------------------------------

def test_a_resumed_session_keeps_its_forced_assignment(tmp_path, data_dir):
    """--condition given: the record says assignment "forced" (docs/protocols.md), and so it stays after a
    resume and the next save."""
    run = new_run(tmp_path, data_dir)
    run.save()
    again = resumed(run)
    try:
        assert again.session.assignment == "forced"
        again.save()
        assert json.loads(again.path.read_text())["assignment"] == "forced"
    finally:
        again.close()


def test_a_resumed_session_keeps_its_stops_history(tmp_path, data_dir):
    """docs/data-format.md: ``stops`` is "every such stop ..., kept across resumes"; ``stopped_by`` is null
    while the session runs (it is set anew when this run stops)."""
    run = new_run(tmp_path, data_dir)
    run.stop("SIGHUP")
    run.save()
    at = run.session.stops[0]["at"]
    again = resumed(run)
    try:
        assert again.session.stops == [{"at": at, "by": "SIGHUP"}]
        assert again.session.stopped_by is None
    finally:
        again.close()


def test_a_resumed_session_keeps_the_app_version_it_was_started_with(tmp_path, data_dir):
    """The record's app_version (written as "0.0.1-old" by hand here) is kept on resume, not lost."""
    run = new_run(tmp_path, data_dir)
    run.save()
    rec = json.loads(run.path.read_text())
    rec["app_version"] = "0.0.1-old"
    run.path.write_text(json.dumps(rec))
    again = resumed(run)
    try:
        assert again.session.app_version == "0.0.1-old"
        again.save()
        assert json.loads(again.path.read_text())["app_version"] == "0.0.1-old"
    finally:
        again.close()


def test_a_resume_keeps_each_game_s_own_motion_model_unless_motion_was_forced(tmp_path, data_dir):
    """A practice game in pixels (the defaults), then the main game in cells by its own setting, no --motion:
    the record's settings are the main game's (motion "cells", motion_forced false), and the resumed plan
    still has the practice game in pixels (a 30 px-cell world), the main one in cells."""
    (tmp_path / "lanes.txt").write_text(LANES_MAP)
    (tmp_path / "two.toml").write_text(f"""
name = "two"
conditions = ["bibr", "joint"]
[defaults]
motion = "pixels"
[[games]]
label = "warm-up"
map = "{tmp_path / 'lanes.txt'}"
practice = true
max_rounds = 1
[[games]]
label = "lanes"
map = "{tmp_path / 'lanes.txt'}"
motion = "cells"
""")
    p = load_protocol(str(tmp_path / "two.toml"))
    run = StudyRun.new(p, SessionStore(data_dir), participant_id="p1", seed=3, condition="joint")
    run.save()
    assert run.session.settings["motion_forced"] is False and run.session.settings["motion"] == "cells"
    again = resumed(run)
    try:
        assert [spec.settings.motion for spec in again.plan] == ["pixels", "cells"]
        assert [w.pixels for w in again.worlds] == [True, False]
    finally:
        again.close()


def test_a_resumed_game_keeps_the_session_s_tick(tmp_path, data_dir):
    """--tick-ms 37: the resumed game ticks at 37 ms, not the cells model's default 100 ms."""
    run = new_run(tmp_path, data_dir, tick_ms=37)
    run.next_game()
    again = resumed(run)
    try:
        assert again.games[0].tick_ms == 37.0
    finally:
        again.close()


def test_a_rollout_s_stalls_survive_a_resume(tmp_path, data_dir):
    """A stall recorded by hand in the learned round's rollout ({t_ms 200, length_ms 1500}) is in the resumed
    game's rollout again (retraining is compared without it, then it is put back)."""
    run = learned_run(tmp_path, data_dir)
    set_stalls(run.games[0].rounds[0].rollout, [{"t_ms": 200.0, "length_ms": 1500.0}])
    run.save()
    again = resumed(run)
    try:
        assert again.games[0].rounds[0].rollout.extra["stalls"] == [{"t_ms": 200.0, "length_ms": 1500.0}]
    finally:
        again.close()


def test_no_stalls_on_an_episode_without_any_is_no_stalls_field(tmp_path, data_dir):
    """set_stalls with an empty list on a rollout that never had stalls: no error, no ``stalls`` field; and one
    with stalls loses them again."""
    run = learned_run(tmp_path, data_dir)
    try:
        ro = run.games[0].rounds[0].rollout
        assert "stalls" not in ro.extra
        set_stalls(ro, [])
        assert "stalls" not in ro.extra
        set_stalls(ro, [{"t_ms": 200.0, "length_ms": 1500.0}])
        set_stalls(ro, [])
        assert "stalls" not in ro.extra
    finally:
        run.close()


def test_a_resumed_session_keeps_when_it_started(tmp_path, data_dir):
    """docs/data-format.md: ``started_at`` is the session's start (ISO 8601 UTC); a resume is the same
    session, so the record read back and saved again still says the first start, not null nor now."""
    run = saved_then_closed(tmp_path, data_dir)
    first = json.loads(run.path.read_text())["started_at"]
    assert isinstance(first, str) and first
    again = resumed(run)
    try:
        assert again.session.started_at == first
        again.save()
        assert json.loads(again.path.read_text())["started_at"] == first
    finally:
        again.close()


def test_a_record_without_its_assignment_resumes_as_random(tmp_path, data_dir, session_validator):
    """``assignment`` is optional in the session schema (version 2 files written before it existed lack
    it); such a session was assigned the paper's way, "random" (docs/protocols.md), and a resume says so
    (a string, docs/export.md) instead of writing null."""
    run = saved_then_closed(tmp_path, data_dir)
    rec = json.loads(run.path.read_text())
    del rec["assignment"]
    session_validator.validate(rec)  # still a valid session record
    run.path.write_text(json.dumps(rec))
    again = resumed(run)
    try:
        assert again.session.assignment == "random"
        again.save()
        assert json.loads(again.path.read_text())["assignment"] == "random"
    finally:
        again.close()


def test_a_record_without_a_time_limit_resumes_with_the_60_s_limit(tmp_path, data_dir, session_validator):
    """``settings.time_limit_s`` is optional in the schema; without it a resumed session uses the default
    time limit, 60 s (docs/app.md: a demonstration ends "after the time limit (60 s)"), never no limit."""
    run = saved_then_closed(tmp_path, data_dir)
    rec = json.loads(run.path.read_text())
    del rec["settings"]["time_limit_s"]
    session_validator.validate(rec)
    run.path.write_text(json.dumps(rec))
    again = resumed(run)
    try:
        assert again.time_limit_s == 60.0
    finally:
        again.close()


# --- move, survey, stop ---------------------------------------------------------------------------------

def test_move_to_saves_in_the_other_data_dir_s_sessions_folder(tmp_path, data_dir):
    """``<data_dir>/sessions/<session_id>.json`` (move_to's docstring), and the move is logged."""
    run = new_run(tmp_path, data_dir)
    run.save()
    other = tmp_path / "other"
    try:
        path = run.move_to(other, error="No space left on device")
        sid = run.session.session_id
        assert path == other / "sessions" / f"{sid}.json" and path.is_file()
        (move,) = json.loads(path.read_text())["moves"]
        assert move["to"] == str(other / "sessions") and move["error"] == "No space left on device"
    finally:
        run.close()


def test_a_move_whose_save_fails_lets_the_new_folder_go(tmp_path, data_dir, monkeypatch):
    """move_to: "Raises OSError (then nothing changed)". The new folder's session lock, taken before the
    save, is let go: its owner file is removed (records.release_lock) and another run can lock the session
    there; no move is recorded."""
    run = new_run(tmp_path, data_dir)
    run.save()
    other = tmp_path / "other"
    real_save = SessionStore.save

    def full_disk(store, session):
        if store.data_dir == other.absolute():
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_save(store, session)

    monkeypatch.setattr(SessionStore, "save", full_disk)
    sid = run.session.session_id
    with pytest.raises(OSError) as failed:
        run.move_to(other, error="Read-only file system")
    assert failed.value.errno == errno.ENOSPC
    assert run.session.moves == []
    assert not (other / "sessions" / f".{sid}.owner").exists()
    lock = SessionStore(other).lock(sid)  # SessionBusy if the failed move still held it
    lock.release()
    run.close()


def test_the_survey_is_stored_as_ratings_and_comments(tmp_path, data_dir):
    """docs/data-format.md: survey = {ratings: {label: 1..5}, comments: {label: string}}; the one non-practice
    game is "lanes"."""
    run = new_run(tmp_path, data_dir)
    assert run.survey_labels == ["lanes"]
    run.set_survey({"lanes": 4}, {"lanes": "fine"}, save=False)
    assert run.session.survey == {"ratings": {"lanes": 4}, "comments": {"lanes": "fine"}}


@pytest.mark.parametrize("ratings,message", [
    ({"lanes": 6}, "rating for 'lanes' must be 1-5"),
    ({"lanes": 0}, "rating for 'lanes' must be 1-5"),
    ({"lanes": True}, "rating for 'lanes' must be 1-5"),   # a bool is an int in Python, not a rating
    ({"lanes": 3.0}, "rating for 'lanes' must be 1-5"),
    ({"lanes": 3, "other": 2}, "rating for 'other' must be 1-5"),
    ({}, "a difficulty rating is required for lanes"),
])
def test_a_bad_survey_is_refused_with_its_message(tmp_path, data_dir, ratings, message):
    run = new_run(tmp_path, data_dir)
    with pytest.raises(ValueError) as err:
        run.set_survey(ratings, {}, save=False)
    assert str(err.value) == message
    assert run.session.survey is None


def test_a_second_stop_of_the_same_run_changes_nothing(tmp_path, data_dir):
    """stop: stopped_by says why this run ended; the first reason stands, one line in ``stops``."""
    run = new_run(tmp_path, data_dir)
    run.stop("SIGHUP")
    run.stop("quit")
    assert run.session.stopped_by == "SIGHUP"
    assert [s["by"] for s in run.session.stops] == ["SIGHUP"]


def test_a_finished_session_is_not_stopped(tmp_path, data_dir):
    run = new_run(tmp_path, data_dir)
    run.finish(save=False)
    run.stop("quit")
    assert run.session.stopped_by is None and run.session.stops == []


# --- summaries ------------------------------------------------------------------------------------------

def test_the_summary_of_a_learned_lanes_game_counts_by_hand(tmp_path, data_dir):
    """One round, learned from the one demonstration (A right, B left, every tick): the joint policy knows one
    answer, so its rollout drives both blocks straight home: 4 ticks each before home (steps), no turn
    (the first heading is not a turn), no bump; a success, and stop_on_success (the default) ends the game
    "succeeded" after 1 round."""
    run = learned_run(tmp_path, data_dir)
    try:
        assert run.summaries() == [GameSummary(
            label="lanes", map="lanes", method="joint", practice=False, status="succeeded", rounds_used=1,
            success=True, steps=(4, 4), turns=(0, 0), bumps=(0, 0))]
    finally:
        run.close()


def test_the_summary_of_a_game_not_yet_learned_has_no_rounds_and_no_metrics(tmp_path, data_dir):
    run = new_run(tmp_path, data_dir)
    run.next_game(save=False)
    assert run.summaries() == [GameSummary(
        label="lanes", map="lanes", method="joint", practice=False, status="in_progress", rounds_used=0,
        success=False, steps=None, turns=None, bumps=None)]


# --- balanced assignment --------------------------------------------------------------------------------

def test_the_assignment_file_names_its_protocol_and_starts_with_nothing_to_reissue(data_dir):
    """The first participant of protocol "factorial": ``assignment/factorial.json`` says "protocol":
    "factorial", its conditions, an empty reissue queue, and the one slot given."""
    got = balanced_condition(data_dir, "factorial", ("bibr", "joint"), participant="p1", session_id="s1")
    state = json.loads((data_dir / "assignment" / "factorial.json").read_text())
    assert state["protocol"] == "factorial" and state["conditions"] == ["bibr", "joint"]
    assert state["reissue"] == []
    assert [(a["participant"], a["session_id"], a["condition"]) for a in state["assigned"]] == [("p1", "s1", got)]


def test_an_old_unfinished_slot_is_released_and_its_condition_goes_to_the_next_participant(data_dir):
    """A hand-written state (no ``reissue`` queue yet) with one slot of 2020, condition "joint", whose session
    has no file and no lock: it is older than 15 minutes and unfinished, so it is released and the next
    participant gets "joint" again, reissued, without taking a slot of the block (position stays 1)."""
    folder = data_dir / "assignment"
    folder.mkdir(parents=True)
    (folder / "factorial.json").write_text(json.dumps({
        "protocol": "factorial", "conditions": ["bibr", "joint"], "seed": 5, "blocks": 1,
        "block": ["joint", "bibr", "bibr", "joint"], "position": 1,
        "assigned": [{"participant": "old", "session_id": "old_20200101T000000Z_abcdef", "condition": "joint",
                      "at": "2020-01-01T00:00:00Z"}]}))
    got = balanced_condition(data_dir, "factorial", ("bibr", "joint"), participant="p2", session_id="s2")
    assert got == "joint"
    state = json.loads((folder / "factorial.json").read_text())
    assert state["position"] == 1 and state["reissue"] == []
    old, new = state["assigned"]
    assert old["released"]
    assert (new["participant"], new["session_id"], new["condition"], new["reissued"]) == ("p2", "s2", "joint", True)
    # to see that nobody has the old session open, the assigner takes its lock for a moment: it leaves no
    # owner file naming itself (a later resume would report a takeover from this process) and no lock
    assert sorted(f.name for f in (data_dir / "sessions").iterdir() if "old_" in f.name) in (
        [], [".old_20200101T000000Z_abcdef.lock"])


def test_balanced_assignment_logs_the_participant_who_got_the_condition(tmp_path, data_dir):
    """docs/protocols.md: the balanced assignment file "also logs who got what": the new session of
    participant p1 is logged as participant "p1", its session id and its condition."""
    p = protocol(tmp_path, top='assignment = "balanced"')
    run = StudyRun.new(p, SessionStore(data_dir), participant_id="p1", seed=3)
    state = json.loads((data_dir / "assignment" / "tiny.json").read_text())
    (entry,) = state["assigned"]
    assert entry["participant"] == "p1"
    assert entry["session_id"] == run.session.session_id
    assert entry["condition"] == run.condition
    assert run.session.assignment == "balanced"


# --- save failures in words -----------------------------------------------------------------------------

def test_an_os_error_is_put_in_words_by_its_strerror_else_its_text_else_its_type():
    """save_error_text: "its strerror (``No space left on device``), else its text" — str() of that OSError
    would be "[Errno 28] No space left on device"; an error with neither is named by its type."""
    assert save_error_text(OSError(errno.ENOSPC, "No space left on device")) == "No space left on device"
    assert save_error_text(ValueError("the disk is odd")) == "the disk is odd"
    assert save_error_text(RuntimeError()) == "RuntimeError"


def test_a_save_after_the_sessions_folder_is_gone_says_so(tmp_path, data_dir):
    """docs/reliability.md: for the removed data dir the dialog reads "…: the sessions folder is gone
    (removed, or its disk unmounted)."; the save raises FileNotFoundError with those words."""
    run = new_run(tmp_path, data_dir)
    run.save()
    shutil.rmtree(data_dir / "sessions")
    try:
        with pytest.raises(FileNotFoundError) as gone:
            run.save()
        assert save_error_text(gone.value) == "the sessions folder is gone (removed, or its disk unmounted)"
    finally:
        run.close()


# --- a run's first save takes its session's lock ------------------------------------------------------

def test_a_run_s_first_save_locks_its_own_session(tmp_path, data_dir):
    """After the first save the sessions folder holds the session file and the owner file of that session
    (``.<session_id>.owner``), naming this process."""
    run = new_run(tmp_path, data_dir)
    try:
        run.save()
        sid = run.session.session_id
        owner = run.store.sessions_dir / f".{sid}.owner"
        assert owner.is_file()
        assert json.loads(owner.read_text(encoding="utf-8"))["pid"] == os.getpid()
        assert not (run.store.sessions_dir / ".None.owner").exists()
    finally:
        run.close()
