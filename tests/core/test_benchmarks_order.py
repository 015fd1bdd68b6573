"""benchmarks/run.py's order and shared games (issue 27.6's full run in fewer minutes): every benchmark runs
once, in ORDER; the 2-block autoplay game is played once for the four benchmarks that use it, and one
browser served alone once for both serve benchmarks. No timing is asserted: the games are fakes."""

from __future__ import annotations

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run_order")


def test_every_benchmark_runs_once_in_the_order(bench):
    assert list(bench.BENCHES) == list(bench.ORDER) and len(set(bench.ORDER)) == len(bench.ORDER)
    assert bench.selected(None)[0] == list(bench.ORDER)
    # the games that share the 2-block game one after the other, the game's own benchmark first
    at = {name: k for k, name in enumerate(bench.ORDER)}
    assert [at[n] - at["autoplay"] for n in ("autoplay", "autoplay_large", "quad_autoplay", "quad_app")] == [0, 1, 2, 3]
    assert at["serve_12"] == at["serve"] + 1


def test_the_two_block_game_is_played_once_for_all_that_use_it(bench, monkeypatch):
    played = []

    def fake_run(quick, motion, tick, map_name, cgroup=None, *, method=("--method", "joint"), rounds=1, record=None,
                 size=(24, 80), demos=None, time_limit=None):
        played.append((map_name, motion, size))
        if record is not None:
            record.append({"map": map_name})
        return {"jitter_p99": 1.0, "dropped": 0, "bytes_per_s": 1.0, "cpu_moving": 1.0, "rss": 1.0, "of": map_name}

    monkeypatch.setattr(bench, "_autoplay_run", fake_run)
    monkeypatch.setattr(bench, "_baseline_ticks", lambda quick, cgroup=None: (
        {"chunks": [], "cpu_s": 1.0, "wall_s": 2.0, "peak_rss_mb": 3.0}, {"t_ms": [20.0, 40.0], "t0_monotonic_s": 0.0}))
    bench.bench_autoplay(True)
    bench.bench_autoplay_large(True)
    bench.bench_quad_autoplay(True)
    (two, two_rec), _four = bench._quad_autoplay_games(True)
    assert sorted(played) == [("quad-doorway", "pixels", (24, 80)), ("symmetric", "cells", (24, 80)),
                              ("symmetric", "pixels", (24, 80)), ("symmetric", "pixels", (48, 160))]
    assert two_rec == {"map": "symmetric"} and two["of"] == "symmetric"


def test_one_browser_served_alone_is_the_baseline_of_both(bench, monkeypatch):
    served = []
    monkeypatch.setattr(bench, "_serve_run", lambda sessions, demos: served.append((sessions, demos)) or {"n": sessions})
    assert bench._served_alone(5) is bench._served_alone(5)
    assert served == [(1, 5)]


def test_the_sweep_row_sweeps_80_participants_and_an_8_participant_floor(bench, monkeypatch):
    pytest.importorskip("distributed")
    grids = []

    def fake_wall(grid, *flags, cpu=None, tasks_cpu=None):
        text = grid.read_text()
        per = int(text.split("participants = ")[1].split("\n")[0])
        grids.append((per, int(text.split("task_participants = ")[1].split("\n")[0]), flags))
        cpu.append(1.0)
        tasks_cpu.append(1.0)
        jobs = 2 if "2" in flags else 1
        return 3.0 + 8 * per * 0.75 / jobs + (1.0 if "--dask-local" in flags else 0.0)  # 8 * per: the participants

    monkeypatch.setattr(bench, "_sweep_wall", fake_wall)
    monkeypatch.setattr(bench, "_dask_ms_per_task_apart", lambda n: (4.0, 1.0))
    out = bench.bench_sweep(False)
    assert [(per, task) for per, task, _f in grids] == [(10, 10)] * 3 + [(1, 1)] * 3  # 8 tasks each
    details = out["_sweep"]
    assert details["participants"] == 80 and details["floor"]["participants"] == 8
    assert out["sweep_2_workers_speedup"][0] == pytest.approx(63 / 33)
    assert details["marginal"]["speedup"] == pytest.approx(2.0)  # what every pass pays taken out
    assert details["marginal"]["dask_over_pool"] == pytest.approx(1.0)
