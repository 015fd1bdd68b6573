"""Rules of simulate.py and assignment.py that the other tests leave open (issue #15, surviving mutants).

Expected values come from the docs (docs/simulation.md, docs/protocols.md, docs/reliability.md) and the
module docstrings, worked out by hand in each test's docstring."""

from __future__ import annotations

import os
import threading
from collections import Counter
from pathlib import Path

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.study import assignment, simulate
from bibr_tui.study.headless import NoiseModel
from bibr_tui.study.protocol import parse_protocol
from builders import read_record

#: a balanced protocol of one game of one round of one demonstration: as short as a session gets
TINY_BALANCED = """
name = "tiny"
assignment = "balanced"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 1
max_rounds = 1
[[games]]
label = "one"
map = "pilot"
"""

#: a noise model with every parameter away from its default, so that settings.noise shows each one
NOISE = NoiseModel(timing_sd_ms=5.0, reaction_ms=40.0, wrong_turn=0.0, bimanual_window_ms=60.0,
                   bimanual_delay_ms=70.0, mirror_intrusion=0.0)


@pytest.fixture
def four(tmp_path):
    """``simulate`` of 4 participants (seed 1) of TINY_BALANCED with --jobs 1, the progress calls kept.
    Made anew for every test (not once per module): mutmut ties the code a fixture runs to the first test
    that used it, and a shared result would leave the other tests' rules out of its runs."""
    data = tmp_path / "four"
    seen: list[str] = []
    paths = simulate.simulate(parse_protocol(TINY_BALANCED), SessionStore(data), participants=4, seed=1,
                              noise=NOISE, progress=seen.append)
    return data, paths, seen


# --- simulate.py ---------------------------------------------------------------------------------------


def test_progress_is_told_each_session_file_as_it_is_written(four):
    """``progress`` is called once per participant with that participant's file, in order: the calls are
    exactly the list ``simulate`` returns (sim-tiny-1-001 … -004)."""
    _, paths, seen = four
    assert seen == paths
    assert [Path(p).name for p in seen] == [f"sim-tiny-1-00{n}.json" for n in (1, 2, 3, 4)]


def test_the_noise_parameters_are_recorded_in_settings_noise(four):
    """docs/simulation.md: "the noise parameters are recorded in `settings.noise`" — every field of the
    noise model by its name, with the values given (written out here by hand)."""
    _, paths, _ = four
    for p in paths:
        assert read_record(p)["settings"]["noise"] == {
            "timing_sd_ms": 5.0, "reaction_ms": 40.0, "wrong_turn": 0.0, "bimanual_window_ms": 60.0,
            "bimanual_delay_ms": 70.0, "mirror_intrusion": 0.0}


def test_a_full_block_of_simulated_participants_gives_each_condition_twice(four):
    """Balanced assignment is permuted blocks of each condition twice (docs/protocols.md; BLOCK_REPEATS =
    2): 2 conditions -> blocks of 4, so participants 1-4 (one full block) are 2 bibr + 2 joint, whatever
    the shuffle, each recorded as assigned by the protocol's rule, "balanced". (Seed 1 is one where a block
    made of 3 copies per condition, cut after 4, would give 1 bibr + 3 joint.)"""
    _, paths, _ = four
    recs = [read_record(p) for p in paths]
    assert [r["assignment"] for r in recs] == ["balanced"] * 4
    assert Counter(r["condition"] for r in recs) == {"bibr": 2, "joint": 2}


def test_a_forced_condition_beats_the_balanced_blocks_of_simulate(tmp_path):
    """docs/protocols.md: "--condition forces a condition (recorded as assignment: "forced")" — also for a
    balanced protocol: participant 1 simulated with condition "joint" plays joint and says "forced"."""
    path = simulate.simulate_participant(parse_protocol(TINY_BALANCED), SessionStore(tmp_path), 1, 1, NOISE,
                                         condition="joint")
    rec = read_record(path)
    assert (rec["condition"], rec["assignment"]) == ("joint", "forced")


def test_a_failing_save_is_tried_again_after_each_pause(monkeypatch):
    """retrying_save: an OSError is followed by a pause and another attempt; a save that fails twice and
    then works returns what the third attempt returned (3 calls, the 2 pauses slept)."""
    slept: list[float] = []
    monkeypatch.setattr(simulate, "SAVE_RETRY_S", (0.25, 0.5, 1.0))
    monkeypatch.setattr("time.sleep", slept.append)
    calls = []

    def save():
        calls.append(1)
        if len(calls) < 3:
            raise OSError(28, "No space left on device")
        return Path("done.json")

    assert simulate.retrying_save(save, Path("x.json")) == Path("done.json")
    assert len(calls) == 3 and slept == [0.25, 0.5]


def test_a_save_that_always_fails_gives_up_after_the_last_pause_naming_the_path(monkeypatch):
    """With pauses (0.25, 0.5) a save that always fails is tried 3 times (before, between, after the
    pauses), then SaveFailed says "cannot save <path>: <strerror>"."""
    slept: list[float] = []
    monkeypatch.setattr(simulate, "SAVE_RETRY_S", (0.25, 0.5))
    monkeypatch.setattr("time.sleep", slept.append)
    calls = []

    def save():
        calls.append(1)
        raise OSError(28, "No space left on device")

    with pytest.raises(simulate.SaveFailed, match="cannot save x.json: No space left on device"):
        simulate.retrying_save(save, Path("x.json"))
    assert len(calls) == 3 and slept == [0.25, 0.5]


# --- assignment.py -------------------------------------------------------------------------------------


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


def test_no_state_file_is_left_by_simulated_balancing(four):
    """simulate balances in its own permuted blocks (so that --jobs cannot change who gets what): the data
    dir's assignment/<protocol>.json of the app's balanced assignment is not touched."""
    data, _, _ = four
    assert len(list((data / "sessions").glob("*.json"))) == 4
    assert not (data / "assignment").exists()
