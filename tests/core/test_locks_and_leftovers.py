"""The rules of a session's lock and owner file, of leftovers of interrupted saves and of their ages
(bibr_tui/records/store.py); the lock a study run takes on its first save is tested in tests/core/test_run.py.

Expected values come from the docstrings of ``SessionStore.lock`` (the owner file names the holder: pid,
host, since; a holder that is not this process is taken over, and ``lock.note`` says so) and of
``find_leftovers`` (``sessions/`` and ``assignment/``), and are worked out by hand below.
"""

from __future__ import annotations

import json
import os
import re
import socket
import time
from pathlib import Path

from bibr_tui.records.store import Leftover, SessionStore, find_leftovers, release_lock

# ---------------------------------------------------------------- ages of leftovers


def test_a_leftover_s_age_is_said_in_days_hours_minutes_or_seconds():
    """2 d = 172,800 s; 2 h = 7,200 s; 2 min = 120 s; under a minute in seconds."""
    p = Path("sessions") / ".s.json.ab12.tmp"
    assert Leftover(p, 5, 172800.0).describe() == f"{p} (5 bytes, 2 d old)"
    assert Leftover(p, 5, 7200.0).describe() == f"{p} (5 bytes, 2 h old)"
    assert Leftover(p, 5, 120.0).describe() == f"{p} (5 bytes, 2 min old)"
    assert Leftover(p, 5, 30.0).describe() == f"{p} (5 bytes, 30 s old)"


# ---------------------------------------------------------------- finding leftovers


def test_a_leftover_in_assignment_is_found_when_there_is_no_sessions_folder(tmp_path):
    """Only ``assignment/`` exists: its one temporary file (7 bytes, written 2 min ago: older than a save in
    progress can be) is still listed."""
    (tmp_path / "assignment").mkdir()
    tmp = tmp_path / "assignment" / ".assignment.json.k2j3_x.tmp"
    tmp.write_text("partial")
    os.utime(tmp, (time.time() - 120, time.time() - 120))
    found = find_leftovers(tmp_path)
    assert [(lo.path, lo.size) for lo in found] == [(tmp, 7)]


def test_a_leftover_dated_in_the_future_is_zero_seconds_old(tmp_path):
    """A clock set back after the write: mtime 1000 s ahead of now; the age is clamped at 0, not negative
    and not 1."""
    (tmp_path / "sessions").mkdir()
    tmp = tmp_path / "sessions" / ".s.json.ab12.tmp"
    tmp.write_text("x")
    future = time.time() + 1000
    os.utime(tmp, (future, future))
    (lo,) = find_leftovers(tmp_path)
    assert lo.age_s == 0.0
    assert lo.describe().endswith("(1 bytes, 0 s old)")


# ---------------------------------------------------------------- the lock and its owner file


def _write_owner(store: SessionStore, sid: str, pid, host: str, since: str = "2026-01-01T00:00:00Z") -> None:
    store.ensure()
    (store.sessions_dir / f".{sid}.owner").write_text(json.dumps({"pid": pid, "host": host, "since": since}))


def test_a_fresh_lock_has_no_note(tmp_path):
    """No owner file before: nothing was taken over, ``note`` is None (not an empty text)."""
    lock = SessionStore(tmp_path).lock("s1")
    try:
        assert lock.note is None
    finally:
        lock.release(force=True)


def test_the_owner_file_names_this_process_and_host(tmp_path):
    """The owner file holds exactly pid, host and since (an ISO time in UTC, ending in Z)."""
    store = SessionStore(tmp_path)
    lock = store.lock("s1")
    try:
        owner = json.loads((store.sessions_dir / ".s1.owner").read_text(encoding="utf-8"))
    finally:
        lock.release(force=True)
    assert set(owner) == {"pid", "host", "since"}
    assert owner["pid"] == os.getpid()
    assert owner["host"] == socket.gethostname()
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", owner["since"])


def test_an_owner_file_of_this_very_process_is_not_a_take_over(tmp_path):
    """Same pid and same host as ours: the holder is us, no note."""
    store = SessionStore(tmp_path)
    _write_owner(store, "s1", os.getpid(), socket.gethostname())
    lock = store.lock("s1")
    try:
        assert lock.note is None
    finally:
        lock.release(force=True)


def test_an_owner_file_of_another_process_on_this_host_is_a_take_over_with_its_text(tmp_path):
    """Another pid on our host: a take-over, said word for word with its pid, host and since."""
    store = SessionStore(tmp_path)
    host = socket.gethostname()
    other = os.getpid() + 1
    _write_owner(store, "s1", other, host)
    lock = store.lock("s1")
    try:
        assert lock.note == (f"took over session s1 from process {other} on {host} "
                             "(holding it since 2026-01-01T00:00:00Z), which is no longer running")
    finally:
        lock.release(force=True)


def test_an_owner_file_of_our_pid_on_another_host_is_a_take_over(tmp_path):
    """Our pid on another host (a shared data dir): another process, a take-over."""
    store = SessionStore(tmp_path)
    _write_owner(store, "s1", os.getpid(), "elsewhere.example")
    lock = store.lock("s1")
    try:
        assert lock.note == (f"took over session s1 from process {os.getpid()} on elsewhere.example "
                             "(holding it since 2026-01-01T00:00:00Z), which is no longer running")
    finally:
        lock.release(force=True)


def test_release_lock_releases_a_lock_however_often_it_was_acquired(tmp_path):
    """filelock counts re-entrant acquires, and a plain release() only counts one down: release_lock
    ends the session's hold for good (and removes the owner file), so that another process — here
    another lock object on the same file, as a second bibr-tui would make — can take the session."""
    store = SessionStore(tmp_path)
    lock = store.lock("s1")
    lock.acquire()  # a second, re-entrant hold
    assert lock.is_locked
    release_lock(lock)
    assert not lock.is_locked
    assert not (store.sessions_dir / ".s1.owner").exists()
    other = store.lock("s1")  # would raise SessionBusy while the first were held
    release_lock(other)


def test_a_lock_let_go_without_release_lock_takes_its_owner_file_with_it(tmp_path):
    """A lock whose last reference goes (a study run never closed) is released by filelock itself: its owner
    file goes too, before the OS lock, so that no owner file names a process that let the session go."""
    import gc

    store = SessionStore(tmp_path)
    lock = store.lock("s1")
    owner = store.sessions_dir / ".s1.owner"
    assert owner.exists()
    del lock
    gc.collect()
    assert not owner.exists()
    other = store.lock("s1")  # free again, and nothing taken over
    assert other.note is None
    release_lock(other)


def test_a_resume_refused_after_its_lock_leaves_no_owner_file_behind(tmp_path):
    """``study --resume ID --theme nope`` takes the session's lock, then refuses the theme (exit 2): the
    process ends without closing the run. Its owner file was left there, and the next resume said it "took
    over session ID from process N … which is no longer running" (a process that never had it open for a
    participant). In a real process, whose exit releases the lock (filelock's own exit handler)."""
    import subprocess
    import sys

    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.run import StudyRun

    store = SessionStore(tmp_path)
    run = StudyRun.new(load_protocol("factorial"), store, participant_id="p1", seed=3)
    run.next_game()
    run.save()
    run.close()
    sid = run.session.session_id
    r = subprocess.run([sys.executable, "-m", "bibr_tui", "study", "--resume", sid, "--theme", "nope",
                        "--data-dir", str(tmp_path)], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[2])})
    assert r.returncode == 2 and "unknown theme 'nope'" in r.stderr
    assert not (store.sessions_dir / f".{sid}.owner").exists()
    again = StudyRun.resume(store, sid)
    assert again.lock_note is None
    again.close()


def test_a_lock_taken_in_another_thread_is_released_with_its_owner_file(tmp_path):
    """A session lock is the process's, not a thread's: filelock's default (thread-local state) made a
    lock taken in a worker thread look unlocked from the main thread, so release_lock did nothing there
    and the owner file stayed (found in review)."""
    import threading

    store = SessionStore(tmp_path)
    box = []
    t = threading.Thread(target=lambda: box.append(store.lock("s1")))
    t.start()
    t.join()
    (lock,) = box
    assert lock.is_locked
    release_lock(lock)
    assert not (store.sessions_dir / ".s1.owner").exists()
    again = store.lock("s1")
    assert again.note is None
    release_lock(again)


def test_a_forked_child_s_exit_leaves_the_parent_s_lock_and_owner_file(tmp_path):
    """A child forked while the parent holds a session lock (a pool's worker) runs our exit handler and
    finalises its copy of the lock when it ends normally: it must not remove the parent's owner file nor
    let go of the parent's OS lock (filelock 3.x's own finaliser unlocked the shared open file)."""
    from bibr_tui.errors import SessionBusy
    from bibr_tui.records.store import _release_held

    store = SessionStore(tmp_path)
    lock = store.lock("s1")
    owner = store.sessions_dir / ".s1.owner"
    pid = os.fork()
    if pid == 0:  # the child: what its normal exit does with the lock (not pytest's own exit handlers)
        code = 1
        try:
            _release_held()
            lock.__del__()  # its finaliser, as the child's last reference going runs it
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0 and owner.exists() and lock.is_locked
    try:
        store.lock("s1")
    except SessionBusy:
        pass
    else:
        raise AssertionError("the session was free after the child's exit")
    release_lock(lock)
    assert not owner.exists()
