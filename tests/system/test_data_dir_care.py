"""The data dir over time: leftovers of interrupted saves, locks of dead processes, assignment slots of
sessions that never finished, and a disk that fills up under a simulation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from collections import Counter
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore, find_leftovers
from bibr_tui.study import assignment
from helpers import mount_tmpfs


def test_leftovers_are_listed_and_removed_only_when_asked(data_dir, capsys):
    sessions = data_dir / "sessions"
    sessions.mkdir(parents=True)
    keep = sessions / "p-1_x.json"
    keep.write_text("{}")
    tmp = sessions / ".p-1_x.json.k2j4h1xz.tmp"
    tmp.write_text('{"half": ')
    os.utime(tmp, (0, os.path.getmtime(tmp) - 7200))
    assert [lo.path for lo in find_leftovers(data_dir)] == [tmp]
    assert "2 h old" in find_leftovers(data_dir)[0].describe()
    assert main(["clean", "--leftovers", "--dry-run", "--data-dir", str(data_dir)]) == 0
    assert tmp.exists() and "would remove" in capsys.readouterr().out
    assert main(["clean", "--leftovers", "--data-dir", str(data_dir)]) == 0
    assert not tmp.exists() and keep.read_text() == "{}", "the session file is never touched"
    assert main(["clean", "--leftovers", "--data-dir", str(data_dir)]) == 0
    assert "no leftovers" in capsys.readouterr().out
    assert main(["clean", "--data-dir", str(data_dir)]) == 2


def test_the_lock_of_a_process_that_died_is_taken_over_with_a_note(data_dir):
    store = SessionStore(data_dir)
    store.ensure()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    (store.sessions_dir / ".s1.owner").write_text(json.dumps({"pid": pid, "host": "lab-3", "since": "2026-01-01T10:00:00Z"}))
    lock = store.lock("s1")
    try:
        assert lock.note is not None and f"process {pid} on lab-3" in lock.note and "no longer running" in lock.note
        owner = json.loads((store.sessions_dir / ".s1.owner").read_text())
        assert owner["pid"] == os.getpid()
    finally:
        lock.release(force=True)
    again = store.lock("s2")
    assert again.note is None, "a fresh session: nothing to take over"
    again.release(force=True)


def test_a_session_that_never_finished_gives_its_slot_back(data_dir, monkeypatch):
    from bibr_tui.records.store import Session

    monkeypatch.setattr(assignment, "RELEASE_AFTER_S", 0)
    store = SessionStore(data_dir)
    conds = ("bibr", "joint")

    def assign(sid):
        return assignment.balanced_condition(data_dir, "f", conds, participant=sid, session_id=sid)

    def finish(sid, cond):
        s = Session(session_id=sid, participant_id=sid, protocol="f", condition=cond, seed=1, settings={})
        s.finished_at = "2026-01-01T00:00:00Z"
        store.save(s)

    finished = []
    # 4 participants; the 2nd quits after the welcome screen (no file), the 3rd part-way (unfinished file)
    got = {"a": assign("a")}
    finish("a", got["a"])
    finished.append(got["a"])
    got["b"] = assign("b")
    got["c"] = assign("c")  # b's slot is released now and handed to c
    assert got["c"] == got["b"]
    unfinished = Session(session_id="c", participant_id="c", protocol="f", condition=got["c"], seed=1, settings={})
    store.save(unfinished)
    got["d"] = assign("d")  # c's slot too
    assert got["d"] == got["c"]
    for sid in ("d",):
        finish(sid, got[sid])
        finished.append(got[sid])
    # the next two complete a block over *finished* sessions
    for sid in ("e", "f"):
        got[sid] = assign(sid)
        finish(sid, got[sid])
        finished.append(got[sid])
    state = json.loads((data_dir / "assignment" / "f.json").read_text())
    released = [e["session_id"] for e in state["assigned"] if e.get("released")]
    assert released == ["b", "c"]
    assert Counter(finished) == {"bibr": 2, "joint": 2}


def test_an_open_session_keeps_its_slot(data_dir, monkeypatch):
    monkeypatch.setattr(assignment, "RELEASE_AFTER_S", 0)
    store = SessionStore(data_dir)
    first = assignment.balanced_condition(data_dir, "g", ("bibr", "joint"), participant="a", session_id="a")
    lock = store.lock("a")  # participant a is playing right now
    try:
        second = assignment.balanced_condition(data_dir, "g", ("bibr", "joint"), participant="b", session_id="b")
    finally:
        lock.release(force=True)
    state = json.loads((data_dir / "assignment" / "g.json").read_text())
    assert not any(e.get("released") for e in state["assigned"])
    assert [first, second] == state["block"][:2] and not state.get("reissue"), "the block goes on as usual"


@pytest.fixture
def tiny_disk(tmp_path):
    """A real 400 KiB filesystem (tmpfs), or a skip where this machine does not allow mounting."""
    mnt = tmp_path / "disk"
    mount_tmpfs(mnt, "400k")
    yield mnt
    subprocess.run(["umount", str(mnt)], capture_output=True)


def test_simulate_on_a_full_disk_retries_then_stops_with_exit_1_and_the_path(tiny_disk, monkeypatch, capsys):
    from bibr_tui.study import simulate

    monkeypatch.setattr(simulate, "SAVE_RETRY_S", (0.01, 0.01))
    d = tiny_disk / f"data-{uuid.uuid4().hex[:6]}"
    rc = main(["simulate", "--participants", "1", "--seed", "1", "--protocol", "pilot", "--data-dir", str(d)])
    err = capsys.readouterr().err
    assert rc == 1
    assert "cannot save" in err and str(d / "sessions") in err and "No space left on device" in err
    # what was saved before the disk filled is intact and readable
    files = list((d / "sessions").glob("*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text())["games"]
    assert not list(Path(d / "sessions").glob(".*.tmp")), "a failed write leaves no temporary file"
