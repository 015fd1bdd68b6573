"""The report's worker processes (records.read.iter_prepared, ``report --jobs``): the same report, the
same CSV, the same messages and the same sources as reading in one process, which reads as
``iter_session_sources`` does. No timing is asserted (docs/benchmarks.md has the figures)."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
from functools import partial

import pytest

from bibr_tui.cli import main
from bibr_tui.cli.report import default_jobs
from bibr_tui.errors import ReaderDied
from bibr_tui.records import read
from bibr_tui.records.read import PARALLEL_FILES, iter_prepared, iter_session_sources
from bibr_tui.report.build import build_from_dirs, session_part
from bibr_tui.report.geometry import geometry
from bibr_tui.report.render import to_json
from builders import simulated_sessions
from report_data import write_hand_made, write_two_laptops


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Two laptops (tests/report_data.py: a duplicate, a conflict, broken and corrupt files, a simulated
    session) and, on the first, copies of its sessions and of two simulated pixel-world sessions under
    new ids, past PARALLEL_FILES files; one copy keeps its record's id under another file name."""
    tmp = tmp_path_factory.mktemp("lab")
    one, two = write_two_laptops(write_hand_made(tmp / "hand"), tmp)
    records = [json.loads(p.read_text()) for p in sorted((one / "sessions").glob("[A-Z].json"))]
    records += simulated_sessions(tmp / "sim", "pixels", seed=3)
    for k in range(PARALLEL_FILES):
        rec = dict(records[k % len(records)])
        rec["session_id"] = rec["participant_id"] = f"copy-{k:02d}"
        (one / "sessions" / f"copy-{k:02d}.json").write_text(json.dumps(rec))
    shutil.copy(one / "sessions" / "copy-03.json", one / "sessions" / "renamed.json")
    # (the leftover's line says its age in minutes, which may turn between two reports of one test)
    (one / "sessions" / ".A.json.x.tmp").unlink()
    return [one, two]


def _sources(it):
    return [(str(s.path), s.session_id, s.problem, s.duplicate_of) for s in it]


@pytest.mark.parametrize("include_simulated", [True, False])
def test_prepared_sources_are_the_session_sources_in_one_process_and_in_workers(lab, include_simulated):
    want = _sources(iter_session_sources(lab, include_simulated=include_simulated))
    assert any("already read from" in (p or "") for *_, p, _ in want)  # the renamed copy
    assert any(p and p.startswith(read.CONFLICT) for *_, p, _ in want)
    for jobs in (1, 2):
        got = list(iter_prepared(lab, _session_id_and_pid, include_simulated=include_simulated, jobs=jobs))
        assert _sources(got) == want
        assert all((s.value is None) == (s.problem is not None) for s in got)
        assert all(s.value[0] == json.loads(s.path.read_text())["session_id"] for s in got if s.value)


def _session_id_and_pid(rec):
    return rec["session_id"], os.getpid()


def test_workers_read_in_other_processes_and_are_replaced(lab, monkeypatch):
    monkeypatch.setattr(read, "TASKS_PER_WORKER", 4)
    got = [s for s in iter_prepared(lab, _session_id_and_pid, jobs=2) if s.value]
    pids = [s.value[1] for s in got]
    assert pids[0] == os.getpid()  # the first file here (what the workers import lazily, imported once)
    assert os.getpid() not in pids[1:]
    # a fresh pool of 2 workers every 2 x 4 session ids: at least one new process a batch (which worker
    # takes how many of a batch's 8 is the pool's: one may take them all)
    tasks = len(dict.fromkeys(s.session_id for s in got[1:]))
    assert tasks > 4 * 8 and len(set(pids[1:])) >= -(-tasks // 8)


def test_a_data_dir_of_few_files_is_read_in_this_process(tmp_path):
    one = write_hand_made(tmp_path / "hand")
    pids = {s.value[1] for s in iter_prepared([one], _session_id_and_pid, jobs=2) if s.value}
    assert pids == {os.getpid()}


@pytest.mark.parametrize("include_simulated", [True, False])
def test_the_report_is_the_same_with_workers(lab, include_simulated):
    reports = [to_json(build_from_dirs(lab, include_simulated=include_simulated, jobs=j)) for j in (1, 2)]
    assert reports[0] == reports[1]
    assert json.loads(reports[0])["sources"]["skipped"]


@pytest.mark.parametrize("args", [["--format", "text"], ["--format", "json"], ["--format", "csv"],
                                  ["--paper"], ["--paper", "--format", "csv"],
                                  # slow (docs/testing.md, "Markers"): the cells world's mixed models, 3.6 CPU s
                                  pytest.param(["--motion", "cells"], marks=pytest.mark.slow)])
def test_report_jobs_prints_the_same_bytes(lab, capsys, args):
    """One process, the default (``default_jobs()``: the CPUs, at most 4) and two workers, which on two
    CPUs is the default already: that run is not made twice (six reports of 18 a run of this test)."""
    argv = ["report", "--data-dir", str(lab[0]), "--data-dir", str(lab[1]), "--include-simulated", *args]
    assert 1 <= default_jobs() <= 4
    out = []
    for jobs in ("1", None) + (("2",) if default_jobs() != 2 else ()):
        assert main(argv + (["--jobs", jobs] if jobs else [])) == 0
        out.append(capsys.readouterr())
    assert out[0].out and out[0].err
    assert all(o == out[0] for o in out[1:]) and len(out) >= 2


def test_a_geometry_is_sent_by_its_key_and_received_as_the_cached_one(lab):
    rec, _ = read.read_session(lab[0] / "sessions" / "copy-07.json")  # a simulated pixel-world session
    part = session_part(rec, motion="pixels", include_simulated=True)
    geo = part.figures.factorial_games[0].geometry
    assert geo is not None and geo.source is not None
    assert pickle.loads(pickle.dumps(geo)) is geo is geometry(*geo.source)
    again = pickle.loads(pickle.dumps(part))
    assert again == part


def test_a_worker_prepares_with_a_partial_of_a_module_function(lab):
    prepare = partial(session_part, motion="pixels", include_simulated=True)
    values = [s.value for s in iter_prepared(lab, prepare, jobs=2) if s.value is not None]
    assert len(values) > PARALLEL_FILES


def _dies_on(session_id, rec):
    if rec["session_id"] == session_id:
        os.kill(os.getpid(), signal.SIGKILL)  # the out-of-memory killer's way: no exception, no result
    return rec["session_id"]


def test_a_worker_that_dies_ends_the_read_with_a_clear_error_not_a_wait(lab):
    """A worker killed mid-task: multiprocessing.Pool.imap waited for its result for ever (reproduced in
    review: the report stopped, no message); the read now ends with ReaderDied, the sessions before it
    given in order."""
    got = []
    with pytest.raises(ReaderDied, match="died .*run again, or with --jobs 1"):
        for s in iter_prepared(lab, partial(_dies_on, "copy-10"), jobs=2):
            got.append(s.value)
    want = [s.value for s in iter_prepared(lab, partial(_dies_on, None), jobs=1)]
    assert got == want[:len(got)] and len(got) <= want.index("copy-10")  # in order, and none past it


_KILLED_PARENT = """
import sys, time
from pathlib import Path
from bibr_tui.records.read import iter_prepared

def slow(rec):
    time.sleep(0.2)
    return rec["session_id"]

print("reading", flush=True)
for _ in iter_prepared([Path(p) for p in sys.argv[1:]], slow, jobs=2):
    pass
"""


def test_workers_end_when_the_reading_process_is_killed_on_its_own(lab):
    """``kill PID`` of a report reading in workers (or the out-of-memory killer choosing it): its workers
    end too, and with them their hold on the command's output (concurrent.futures' workers waited on
    their task queue for ever, reparented, and a pipe from the report never closed: found in review)."""
    import subprocess
    import sys

    import psutil

    p = subprocess.Popen([sys.executable, "-c", _KILLED_PARENT, *map(str, lab)], stdout=subprocess.PIPE,
                         stderr=subprocess.DEVNULL)
    try:
        assert p.stdout.readline() == b"reading\n"
        parent, workers = psutil.Process(p.pid), []
        for _ in range(600):  # its two workers forked (after the first session, read in the parent)
            workers = parent.children()
            if len(workers) == 2:
                break
            psutil.wait_procs([parent], timeout=0.05)
        assert len(workers) == 2, f"{len(workers)} workers"
        p.terminate()  # to the reading process alone, not its group
        p.wait(timeout=60)
        gone, alive = psutil.wait_procs(workers, timeout=30)
        assert not alive, f"{len(alive)} of 2 workers outlived the reading process"
        assert p.stdout.read() == b""  # the pipe closed: nobody holds it open any more
    finally:
        if p.poll() is None:
            p.kill()


def test_a_consumer_that_stops_early_ends_the_batch_s_workers_at_once(lab):
    """A reader that stops mid-batch (the report's consumer gone, an error in it): the batch's workers are
    ended as the generator closes, not left to finish or to wait on their queue."""
    import psutil

    me = psutil.Process()
    before = {c.pid for c in me.children()}
    it = iter_prepared(lab, partial(_dies_on, None), jobs=2)
    got = [next(it).value for _ in range(3)]
    workers = [c for c in me.children() if c.pid not in before]
    assert got and len(workers) == 2
    it.close()
    gone, alive = psutil.wait_procs(workers, timeout=30)
    assert not alive
