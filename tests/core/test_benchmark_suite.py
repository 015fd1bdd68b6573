"""benchmarks/run.py reports what it could measure: a failing benchmark is named, its rows are null, the
others still run, and the exit status counts the failures (issue 27 item 6). No timing is asserted."""

from __future__ import annotations

import json
import sys

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run")


def test_every_row_belongs_to_exactly_one_benchmark(bench):
    rows = [r for _f, rs in bench.BENCHES.values() for r in rs]
    assert sorted(rows) == sorted(bench.TARGETS) and len(rows) == len(set(rows))


def test_a_failing_benchmark_gives_null_rows_and_the_others_still_run(bench, monkeypatch, tmp_path, capsys):
    def broken(quick):
        raise RuntimeError("no pty here\nsecond line")

    monkeypatch.setattr(bench, "BENCHES", {"save": (lambda quick: {"save_ms_end_of_pilot": (4.0, 8.0)},
                                                    ("save_ms_end_of_pilot",)),
                                           "light": (broken, ("light_commands_ms",))})
    monkeypatch.setattr(bench, "TARGETS", {"save_ms_end_of_pilot": ("<=", 50.0), "light_commands_ms": ("<=", 300.0)})
    out = tmp_path / "b.json"
    assert bench.main(["--json", str(out)]) == 1
    text = capsys.readouterr().out
    assert "FAILED light: RuntimeError: no pty here" in text and "second line" not in text
    assert "benchmarks failed: 1 of 2" in text
    data = json.loads(out.read_text())
    assert data["light_commands_ms"] is None and data["save_ms_end_of_pilot"] == 4.0
    assert data["failed"] == {"light": "RuntimeError: no pty here"}
    assert data["figures"]["save_ms_end_of_pilot"]["pass"] is True


def test_only_runs_the_benchmark_of_a_row_and_shows_that_row(bench, monkeypatch, capsys):
    ran = []
    monkeypatch.setattr(bench, "BENCHES", {
        "a": (lambda q: ran.append("a") or {"a1": (1.0, 1.0), "a2": (2.0, 1.0)}, ("a1", "a2")),
        "b": (lambda q: ran.append("b") or {"b1": (1.0, 1.0)}, ("b1",))})
    monkeypatch.setattr(bench, "TARGETS", {"a1": ("<=", 5.0), "a2": ("<=", 5.0), "b1": ("<=", 5.0)})
    assert bench.main(["--only", "a2"]) == 0
    assert ran == ["a"]
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("a2 ") for line in lines) and not any(line.startswith("a1 ") for line in lines)


def test_an_unknown_only_name_is_refused_with_the_choices(bench, capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(["--only", "nosuch"])
    assert exc.value.code == 2
    assert "unknown --only nosuch; benchmarks: light," in capsys.readouterr().err


def test_a_benchmark_the_machine_cannot_run_is_skipped_not_failed(bench, monkeypatch, capsys):
    def no_cgroup(quick):
        raise bench.Unavailable("no cgroup cpu controller")

    monkeypatch.setattr(bench, "BENCHES", {"slow_laptop": (no_cgroup, ("half_core_dropped_ticks",))})
    monkeypatch.setattr(bench, "TARGETS", {"half_core_dropped_ticks": ("<=", 0)})
    assert bench.main([]) == 0
    out = capsys.readouterr().out
    assert "SKIPPED slow_laptop: no cgroup cpu controller" in out and "skipped: 1" in out
    assert any(line.startswith("half_core_dropped_ticks") and line.endswith("skipped") for line in out.splitlines())


def test_the_half_core_command_is_started_inside_its_cgroup(bench, tmp_path):
    """The shell moves itself into the group before it execs the command (its pid is the command's)."""
    import subprocess

    (tmp_path / "cgroup.procs").write_text("")
    out = subprocess.run(bench.in_cgroup(tmp_path, [sys.executable, "-c", "import os; print(os.getpid())"]),
                         capture_output=True, text=True, check=True).stdout
    assert (tmp_path / "cgroup.procs").read_text().strip() == out.strip()
