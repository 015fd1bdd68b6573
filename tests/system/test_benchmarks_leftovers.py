"""benchmarks/run.py leaves nothing behind between its rows: a process a benchmark started and did not end
is found (by the run's mark in its environment, also once reparented to init), named, ended, and the
benchmark counted as failed; a cgroup an earlier, interrupted run left is removed; the Dask measurement
of the sweep row runs in a process of its own (its resource tracker stayed in the runner before)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    module = load_benchmarks(monkeypatch, "bench_leftovers")
    monkeypatch.setenv(module.RUN_MARK, f"test-{os.getpid()}-{time.time_ns()}")
    return module


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_benchmark_that_leaves_a_process_fails_and_the_process_is_ended(bench, monkeypatch, tmp_path, capsys):
    started: list[int] = []

    def leaky(quick):
        # detached from the runner as a daemon of a crashed tool would be: its own session, never waited for
        p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], start_new_session=True)
        started.append(p.pid)
        return {"save_ms_end_of_pilot": (4.0, 8.0)}

    def clean(quick):
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        return {"light_commands_ms": (100.0, 40.0)}

    monkeypatch.setattr(bench, "BENCHES", {"save": (leaky, ("save_ms_end_of_pilot",)),
                                           "light": (clean, ("light_commands_ms",))})
    monkeypatch.setattr(bench, "TARGETS", {"save_ms_end_of_pilot": ("<=", 50.0), "light_commands_ms": ("<=", 300.0)})
    out = tmp_path / "b.json"
    assert bench.main(["--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert list(data["failed"]) == ["save"]
    assert data["failed"]["save"].startswith("left 1 process(es) behind: ") and "time.sleep(60)" in data["failed"]["save"]
    assert data["save_ms_end_of_pilot"] == 4.0 and data["light_commands_ms"] == 100.0  # the figures stay
    rows = data["details"]["_rows"]
    assert rows["light"]["left_behind"] == [] and len(rows["save"]["left_behind"]) == 1
    assert set(rows["light"]) == {"wall_s", "load_before", "load_after", "steal_s", "left_behind"}
    assert not _alive(started[0])
    assert "FAILED save: left 1 process(es) behind" in capsys.readouterr().out


def test_a_process_of_another_run_is_not_counted(bench):
    env = dict(os.environ, **{bench.RUN_MARK: "another-run"})
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"], env=env)
    try:
        assert bench.leftover_processes(os.environ[bench.RUN_MARK], grace_s=0) == {}
        assert list(bench.leftover_processes("another-run", grace_s=0)) == [p.pid]
    finally:
        p.kill()
        p.wait()


def test_only_empty_groups_of_dead_runs_are_removed(bench, monkeypatch, tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    groups = {}
    for name, procs in ((f"bibr-bench-{dead.pid}", ""), (f"bibr-bench-{os.getpid()}", ""),
                        ("bibr-bench-999999999", "1234\n"), ("other-999999999", "")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "cgroup.procs").write_text(procs)
        groups[name] = tmp_path / name
    removed: list[Path] = []
    monkeypatch.setattr(bench, "remove_cgroup", lambda group, tries=20: removed.append(group) or True)
    assert bench.remove_stale_cgroups(tmp_path) == [groups[f"bibr-bench-{dead.pid}"]] == removed


def test_the_dask_measurement_leaves_no_process_in_the_runner(bench):
    pytest.importorskip("distributed")
    dask_ms, pool_ms = bench._dask_ms_per_task_apart(3)
    assert dask_ms > 0 and pool_ms > 0
    assert bench.leftover_processes(os.environ[bench.RUN_MARK]) == {}
