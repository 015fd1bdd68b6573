"""benchmarks/run.py's 4-block rows (issue 26's Speed): the printed table keeps its columns with the 32-character
``quad_autoplay_*`` names, and the typed (participant) game's harness: a timed-out source demonstration's keys
are typed only up to the participant game's time limit, and it counts as replayed when the typed one is the
source's first ticks. No timing is asserted."""

from __future__ import annotations

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run_autopilot")


def test_the_table_keeps_its_columns_with_the_longest_row_names(bench, capsys):
    names = ["tick_jitter_p99_ms", "quad_autoplay_tick_jitter_p99_ms", "quad_autoplay_cpu_percent_moving",
             "quad_dropped_ticks"]
    results = {"tick_jitter_p99_ms": (2.0, 7.0), "quad_autoplay_tick_jitter_p99_ms": (6.7, 5.2),
               "quad_autoplay_cpu_percent_moving": (10.3, 10.2)}
    bench.print_table(bench.table(results, names))
    head, *lines = capsys.readouterr().out.splitlines()
    w = max(len(n) for n in names)
    assert w == 32 and head.index("value") + len("value") == w + 1 + 10
    for name, line in zip(names, lines, strict=True):
        # the name, a space, then the value right-aligned in 10: every column where the header's is
        assert line[:w].rstrip() == name and line[w] == " " and line[w + 1:w + 11].strip() in ("null", *(
            f"{v:.2f}" for v, _ in results.values())) and line[w + 10] != " "
        assert line[w + 11:].split()[0] in ("null", *(f"{b:.2f}" for _, b in results.values()))


def test_a_short_table_prints_as_before(bench, capsys):
    bench.print_table(bench.table({"tick_jitter_p99_ms": (2.0, 7.0)}, ["tick_jitter_p99_ms"]))
    assert capsys.readouterr().out.splitlines() == [
        "figure                               value   baseline   ratio    target  pass",
        "tick_jitter_p99_ms                    2.00       7.00    0.29      <= 3  yes"]
