"""bibr-tui sweep as a person runs it: a real ``dask scheduler`` and two ``dask worker`` processes started
here (no mock) give the same session files as the process pool and as --jobs 1, timestamps aside; a sweep
killed mid-way resumes, skipping the finished tasks; an unreachable scheduler, a bad grid and another
sweep's out dir are one line each, exit 2."""

from __future__ import annotations

import importlib.util
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from builders import TINY_PROTOCOL  # one game on the symmetric map in the cell world, 2 x 2 demonstrations

# (found, not imported: every xdist worker collects this module, and only one of them runs it)
if importlib.util.find_spec("distributed") is None:
    pytest.skip("could not import 'distributed' (dask[distributed], in the test extra)", allow_module_level=True)

#: 2 values x 1 map x 2 methods = 4 cells of 2 participants, in tasks of 1: 8 tasks
TINY_GRID = """
seed = 11
protocol = "tiny.toml"
participants = 2
task_participants = 1
[parameters]
switch_cost_ms = [0, 600]
"""

TIMES = re.compile(rb'"(started_at|finished_at)": ?"[^"]*"')


def sweep(*args: str, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bibr_tui", "sweep", *args], capture_output=True, text=True,
                          timeout=timeout, **kw)


def session_bytes(out: Path) -> dict[str, bytes]:
    """Every session file of a sweep, as bytes, its two timestamps blanked."""
    return {str(p.relative_to(out)): TIMES.sub(rb'"\1":""', p.read_bytes())
            for p in sorted(out.glob("cells/*/sessions/*.json"))}


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("grid")
    (d / "tiny.toml").write_text(TINY_PROTOCOL)
    (d / "grid.toml").write_text(TINY_GRID)
    return d / "grid.toml"


@pytest.fixture(scope="module")
def reference(grid, tmp_path_factory) -> dict[str, bytes]:
    """The sweep with --jobs 1 (in one process)."""
    out = tmp_path_factory.mktemp("ref") / "out"
    done = sweep(str(grid), "--out", str(out), "--jobs", "1")
    assert done.returncode == 0, done.stderr
    assert "8 task(s) run, 0 already done; 8 participants" in done.stdout
    assert {p.name for p in out.iterdir()} >= {"summary.csv", "summary.parquet", "heatmap.svg", "sweep.json"}
    files = session_bytes(out)
    assert len(files) == 8 and all(b'"started_at":""' in f and b'"finished_at":""' in f for f in files.values())
    return files


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes (one thread each), their address."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker1", "worker2")]
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True)]
    procs += [subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                "--local-directory", str(tmp_path / f"w{k}")],
                               stdout=logs[k], stderr=subprocess.STDOUT, start_new_session=True) for k in (1, 2)]
    try:
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs:
            f.close()


@pytest.mark.slow
def test_two_dask_workers_a_local_cluster_and_the_pool_give_the_files_of_jobs_1(grid, reference, dask_cluster, tmp_path):
    on_dask = sweep(str(grid), "--out", str(tmp_path / "dask"), "--scheduler", dask_cluster)
    assert on_dask.returncode == 0, on_dask.stderr
    on_pool = sweep(str(grid), "--out", str(tmp_path / "pool"), "--jobs", "2")
    assert on_pool.returncode == 0, on_pool.stderr
    on_local = sweep(str(grid), "--out", str(tmp_path / "local"), "--dask-local", "--jobs", "2")
    assert on_local.returncode == 0, on_local.stderr
    for engine in ("dask", "pool", "local"):
        assert session_bytes(tmp_path / engine) == reference, engine
        assert (tmp_path / engine / "summary.csv").read_bytes() == (tmp_path / "pool" / "summary.csv").read_bytes()
    # the work was shared: the tasks' markers name the process each ran in
    import json

    workers = {json.loads(p.read_text())["worker"] for p in (tmp_path / "dask" / "done").glob("*.json")}
    assert len(workers) == 2


@pytest.mark.slow
def test_a_sweep_killed_mid_way_resumes_skipping_the_finished_tasks(grid, reference, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "bibr_tui", "sweep", str(grid), "--out", str(out), "--jobs", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 240
    while len(list((out / "done").glob("*.json"))) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list((out / "done").glob("*.json")))
    assert 3 <= finished < 8, "the sweep ended before it could be killed mid-way"
    again = sweep(str(grid), "--out", str(out), "--jobs", "2")
    assert again.returncode == 0, again.stderr
    assert f"{8 - finished} task(s) run, {finished} already done" in again.stdout
    assert session_bytes(out) == reference


def one_error_line(done: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("bibr-tui: error: ")
    return lines[0]


def test_an_unreachable_scheduler_is_one_line_and_exit_2_after_the_connect_timeout(grid, tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    t0 = time.monotonic()
    done = sweep(str(grid), "--out", str(tmp_path / "o"), "--scheduler", address, "--connect-timeout", "2",
                 timeout=60)
    assert done.returncode == 2
    line = one_error_line(done)
    assert f"cannot reach the Dask scheduler at {address} within 2 s" in line
    assert time.monotonic() - t0 < 30


def test_bad_input_is_one_line_and_exit_2(grid, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY_GRID.replace("switch_cost_ms", "switch_cost"))
    (tmp_path / "tiny.toml").write_text(TINY_PROTOCOL)
    done = sweep(str(bad), "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "unknown parameter 'switch_cost'" in one_error_line(done)
    empty = tmp_path / "empty.toml"
    empty.write_text("seed = 1\nprotocol = 'tiny.toml'\n[parameters]\nswitch_cost_ms = []\n")
    done = sweep(str(empty), "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "empty grid" in one_error_line(done)
    # an out dir holding another sweep: refused without --force
    other = tmp_path / "other.toml"
    other.write_text(TINY_GRID.replace("seed = 11", "seed = 12"))
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "sweep.json").write_text('{"format": 1, "grid": {"seed": 11}}\n')
    done = sweep(str(other), "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "holds another sweep's results" in one_error_line(done)
