"""More rules of a study run (bibr_tui/study/run.py): what a resume keeps or fills in, what a failed move
gives back, what balanced assignment logs, how a save failure is put in words, and abandoning a game.

Every session here plays on the hand-made two-lane map of tests/core/test_run_rules.py (one game, one round of
one demonstration, conditions bibr and joint, cells motion).
"""

from __future__ import annotations

import errno
import json
import shutil

import pytest
from test_run_rules import new_run, protocol, resumed  # the one-game protocol on the two-lane map

from bibr_tui.records.store import SessionStore
from bibr_tui.study.run import StudyRun, save_error_text


def saved_then_closed(tmp_path, data_dir) -> StudyRun:
    """A joint session with its one game started, saved, its lock let go (ready to be resumed)."""
    run = new_run(tmp_path, data_dir)
    run.next_game()
    run.close()
    return run


# --- resume ---------------------------------------------------------------------------------------------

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


# --- a failed move ----------------------------------------------------------------------------------------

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


# --- balanced assignment --------------------------------------------------------------------------------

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


# --- abandoning ---------------------------------------------------------------------------------------

def test_abandoning_the_current_game_marks_it_abandoned_and_saves(tmp_path, data_dir):
    """docs/data-format.md: a game's status is "in_progress" ... or "abandoned"; abandon_current ends the
    game being played as "abandoned" and the file says so."""
    run = new_run(tmp_path, data_dir)
    game = run.next_game()
    assert game.status == "in_progress"
    run.abandon_current()
    try:
        assert game.status == "abandoned"
        assert json.loads(run.path.read_text())["games"][0]["status"] == "abandoned"
    finally:
        run.close()
