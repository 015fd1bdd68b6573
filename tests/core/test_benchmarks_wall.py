"""benchmarks/run.py's full run in fewer minutes (issue 27.6, 2026-12-22): its pixel games play GAME_DEMOS
demonstrations a round (the cells game CELLS_DEMOS, --quick 2), the 4-block autoplay game has a time
limit, the typed games ask for as many demonstrations as their source has a round, and the report's
one-process run reads hard links to a part of the 1,000 sessions. The games are fakes; no timing."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run_wall")


def _flag(argv: list[str], name: str) -> str | None:
    return argv[argv.index(name) + 1] if name in argv else None


@pytest.fixture
def played(bench, monkeypatch):
    """The argv of every autoplay game the benchmarks start (each writes an empty session where asked)."""
    seen: list[list[str]] = []

    def fake_pty(argv, **_kw):
        seen.append(argv)
        sessions = Path(_flag(argv, "--data-dir")) / "sessions"
        sessions.mkdir(parents=True)
        (sessions / "s.json").write_text(json.dumps({"games": []}))
        return {}

    monkeypatch.setattr(bench, "run_pty", fake_pty)
    monkeypatch.setattr(bench, "_demo_stats", lambda rec, run, tick: {"jitter_p99": 1.0, "dropped": 0,
                                                                       "bytes_per_s": 1.0, "cpu_moving": 1.0})
    return seen


@pytest.mark.parametrize("quick", [False, True])
def test_the_pixel_games_play_game_demos_a_round_and_the_cells_game_its_own(bench, played, quick):
    bench._autoplay_run(quick, "pixels", 20.0, "symmetric")
    bench._autoplay_run(quick, "cells", 100.0, "symmetric", demos=2 if quick else bench.CELLS_DEMOS)
    pixels, cells = played
    assert _flag(pixels, "--demos-per-round") == ("2" if quick else str(bench.GAME_DEMOS))
    assert _flag(cells, "--demos-per-round") == ("2" if quick else "5")
    assert bench.GAME_DEMOS == 3 and bench.game_demos(True) == 2
    assert _flag(pixels, "--time-limit") is None  # the app's own (60 s) unless asked


def test_the_four_block_autoplay_game_has_a_time_limit_of_its_own(bench, played):
    bench._two_block_games[False] = ({"of": "two"}, {"games": []})  # the 2-block game: not played here
    bench._quad_autoplay_games(False)
    (four,) = played
    assert _flag(four, "--time-limit") == "15" and bench.QUAD_TIME_LIMIT_S == 15
    assert _flag(four, "--max-rounds") == "2" and _flag(four, "--demos-per-round") == str(bench.GAME_DEMOS)


def test_the_typed_game_asks_for_as_many_demonstrations_a_round_as_its_source(bench, monkeypatch):
    started = []

    class FakeTerminal:
        def __init__(self, argv):
            started.append(argv)
            sessions = Path(_flag(argv, "--data-dir")) / "sessions"
            sessions.mkdir(parents=True)
            (sessions / "s.json").write_text(json.dumps({"games": []}))

        def close(self):
            return {}

    monkeypatch.setattr(bench, "_Terminal", FakeTerminal)
    monkeypatch.setattr(bench, "_drive", lambda term, demos, tick, timeout, limit_s=None, order=None: 0)
    monkeypatch.setattr(bench, "_demo_stats", lambda rec, run, tick: {})
    source = {"games": [{"rounds": [{"demonstrations": [
        {"status": "complete", "ticks": [{"t_ms": 20.0 * (k + 1), "positions": []} for k in range(300)],
         "final_positions": []}] * bench.GAME_DEMOS}]}]}
    bench._participant_run(False, "symmetric", ("--method", "joint"), 1, source)
    (argv,) = started
    assert _flag(argv, "--demos-per-round") == str(bench.GAME_DEMOS)
    assert _flag(argv, "--time-limit") == "11"  # the longest complete source (6 s) + 5 s


def test_both_serve_benchmarks_serve_game_demos_beside_one_alone(bench, monkeypatch):
    pytest.importorskip("aiohttp")
    pytest.importorskip("textual_serve")
    served = []

    def fake_serve(sessions, demos):
        served.append((sessions, demos))
        return {"jitter_p99": 1.0, "dropped": 0, "cpu_per_session_moving": 1.0, "peak_rss_mb_per_session": 1.0,
                "server_cpu_moving": 1.0, "learner_peak_rss_mb": 1.0}

    monkeypatch.setattr(bench, "_serve_run", fake_serve)
    bench.bench_serve(False)
    bench.bench_serve_12(False)
    assert served == [(8, 3), (1, 3), (12, 3)]


def test_the_one_process_report_reads_hard_links_to_the_first_sessions(bench, tmp_path):
    d = tmp_path / "data"
    (d / "sessions").mkdir(parents=True)
    for k in (3, 0, 4, 1, 2):
        (d / "sessions" / f"bench-{k:04d}.json").write_text(f"{{\"k\": {k}}}")
    part = bench._linked_subset(d, 3)
    try:
        got = sorted(p.name for p in (part / "sessions").iterdir())
        assert got == ["bench-0000.json", "bench-0001.json", "bench-0002.json"]
        for name in got:
            assert os.path.samefile(part / "sessions" / name, d / "sessions" / name)
    finally:
        shutil.rmtree(part)
    assert bench.ONE_PROCESS_SESSIONS == 200
