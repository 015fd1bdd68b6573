"""bibr-tui sweep on a real ``dask scheduler`` that has no worker: the tasks wait at 0/N, which looked like a
hang; now a warning says so after --connect-timeout, the sweep keeps waiting, and it finishes once a
``dask worker`` joins."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import pytest

from builders import TINY_PROTOCOL

# (found, not imported: every xdist worker collects this module, and only one of them runs it)
if importlib.util.find_spec("distributed") is None:
    pytest.skip("could not import 'distributed' (dask[distributed], in the test extra)", allow_module_level=True)

#: 1 value x 1 map x 2 methods, 1 participant each: 2 tasks
GRID = """
seed = 5
protocol = "tiny.toml"
participants = 1
task_participants = 1
[parameters]
switch_cost_ms = [0]
"""


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"no {what} within {timeout:g} s"
        time.sleep(0.1)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.mark.slow
def test_a_scheduler_without_workers_is_warned_about_and_the_sweep_finishes_when_one_joins(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_PROTOCOL)
    (tmp_path / "grid.toml").write_text(GRID)
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    err = tmp_path / "sweep.err"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        from distributed import Client

        with Client(address, timeout="60s"):
            pass  # the scheduler is up
        with err.open("w") as f:
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "bibr_tui", "sweep", str(tmp_path / "grid.toml"), "--out", str(tmp_path / "o"),
                 "--scheduler", address, "--connect-timeout", "2"],
                stdout=subprocess.PIPE, stderr=f, text=True, start_new_session=True))
        sweep = procs[-1]
        warning = f"warning: the Dask scheduler at {address} has no workers: 0/2 tasks done"
        _wait_for(lambda: warning in err.read_text(), 120, "warning")
        assert sweep.poll() is None, "the sweep gave up instead of waiting for a worker"
        assert err.read_text().count("has no workers") == 1  # said once, not every 2 s
        procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                       "--no-dashboard", "--local-directory", str(tmp_path / "w")],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        out, _ = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, err.read_text()
        assert "2 task(s) run, 0 already done; 2 participants" in out
    finally:
        _stop(procs)
