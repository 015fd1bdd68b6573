"""Balanced assignment (bibr_tui/study/assignment.py): it stays balanced when two processes share a data dir;
its folder is private; a held assignment lock is waited for at most ``lock_timeout_s``."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import threading
from collections import Counter

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.study import assignment
from bibr_tui.study.assignment import BLOCK_REPEATS, balanced_condition
from bibr_tui.study.protocol import parse_protocol


def assign_many(data_dir, who, n, out):
    got = [balanced_condition(data_dir, "factorial", ("bibr", "joint"), participant=f"{who}-{k}",
                              session_id=f"{who}-{k}") for k in range(n)]
    out.put(got)


def test_two_processes_share_the_blocks_without_losing_or_doubling_a_slot(data_dir):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    procs = [ctx.Process(target=assign_many, args=(data_dir, who, 12, q)) for who in ("a", "b")]
    for p in procs:
        p.start()
    results = [q.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    allgot = results[0] + results[1]
    assert Counter(allgot) == {"bibr": 12, "joint": 12}, "24 slots = 6 full blocks of 4"
    state = json.loads((data_dir / "assignment" / "factorial.json").read_text())
    assert len(state["assigned"]) == 24 and state["blocks"] == 6
    log = [a["condition"] for a in state["assigned"]]
    block = 2 * BLOCK_REPEATS
    for k in range(0, 24, block):
        assert Counter(log[k:k + block]) == {"bibr": BLOCK_REPEATS, "joint": BLOCK_REPEATS}


def test_a_balanced_protocol_assigns_through_the_data_dir(data_dir, tmp_path):
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.run import StudyRun

    text = (load_protocol("factorial").source and open(load_protocol("factorial").source).read())
    p = parse_protocol(text.replace('assignment = "random"', 'assignment = "balanced"'), "<protocol>")
    store = SessionStore(data_dir)
    got = [StudyRun.new(p, store, participant_id=f"p{k}", seed=k).condition for k in range(8)]
    assert Counter(got) == {"bibr": 4, "joint": 4}
    runs = [StudyRun.new(p, store, participant_id=f"q{k}", seed=k, condition="joint") for k in range(2)]
    assert all(r.session.assignment == "forced" for r in runs)


def test_simulated_participants_of_a_balanced_protocol_are_recorded_as_balanced(data_dir):
    """simulate balances in permuted blocks of its own (so that --jobs cannot change who gets what) and
    passes the condition on: the session must still say it was assigned by the protocol's rule,
    "balanced" (docs/protocols.md: "forced" is for --condition), and within each block of 4 the two
    conditions come twice each."""
    from bibr_tui.study.headless import NO_NOISE
    from bibr_tui.study.simulate import simulate_participant
    from builders import SMALL_PROTOCOL

    p = parse_protocol(SMALL_PROTOCOL.replace('name = "small"', 'name = "small"\nassignment = "balanced"'))
    assert p.assignment == "balanced"
    store = SessionStore(data_dir)
    recs = [json.loads(simulate_participant(p, store, 7, n, NO_NOISE).read_text()) for n in range(1, 5)]
    assert [r["assignment"] for r in recs] == ["balanced"] * 4
    assert Counter(r["condition"] for r in recs) == {"bibr": 2, "joint": 2}


# --- the assignment folder and its lock -----------------------------------------------------------------

def test_the_assignment_folder_is_private(tmp_path):
    """docs/reliability.md (row 9): "data dir, sessions/, logs/, assignment/ are 0700" — even under a
    umask of 022 that would leave a plain mkdir at 0755."""
    old = os.umask(0o022)
    try:
        assignment.balanced_condition(tmp_path / "d", "p", ("bibr", "joint"), participant="x", session_id="x")
    finally:
        os.umask(old)
    assert (tmp_path / "d" / "assignment").stat().st_mode & 0o777 == 0o700


def test_a_held_assignment_lock_is_waited_for_at_most_lock_timeout_s(tmp_path, monkeypatch):
    """The state file is read and rewritten under a file lock that is waited for at most LOCK_TIMEOUT_S
    (then filelock's Timeout, a TimeoutError): a lock held elsewhere does not hang the app forever. With
    the timeout set to 0.2 s and the lock held for 3 s, the call gives up, and no slot is handed out."""
    from filelock import FileLock

    monkeypatch.setattr(assignment, "LOCK_TIMEOUT_S", 0.2)
    folder = tmp_path / "assignment"
    folder.mkdir(mode=0o700)
    other = FileLock(str(folder / "p.json") + ".lock")  # another bibr-tui in the middle of its update
    other.acquire()
    timer = threading.Timer(3.0, other.release)  # so that a call that waits forever still comes back
    timer.start()
    try:
        with pytest.raises(TimeoutError):
            assignment.balanced_condition(tmp_path, "p", ("bibr", "joint"), participant="x", session_id="x")
    finally:
        timer.cancel()
        other.release(force=True)
    assert not (folder / "p.json").exists()
