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


def _demo(n_ticks: int, turns: dict[int, str], keys: list[tuple[float, str]], status: str = "complete") -> dict:
    """A recorded 2-block demonstration: block 0 heading right, turning at the ticks of ``turns`` (1-based)."""
    head, ticks = "right", []
    for k in range(1, n_ticks + 1):
        head = turns.get(k, head)
        ticks.append({"t_ms": 20.0 * k, "actions": [head, None], "positions": [[k, 0], [9, 9]]})
    return {"ticks": ticks, "keys": [{"t_ms": t, "key": key, "block": 0} for t, key in keys], "status": status,
            "final_positions": [[n_ticks + 1, 0], [9, 9]]}


def test_keys_due_after_the_typed_games_time_limit_are_left_out(bench):
    # a source demonstration of 60 s (a time-out) typed into a game whose limit is 2 s: the keys of ticks
    # 10 and 90 are typed, that of tick 2,000 (40 s) is not, nor is one in the limit's last tick
    demo = _demo(3000, {10: "down", 90: "up", 100: "down", 2000: "up"},
                 [(0.0, "d"), (190.0, "s"), (1790.0, "w"), (1990.0, "s"), (39990.0, "w")], status="timed_out")
    assert [b for _, b in bench._key_schedule(demo, 20.0)] == [b"d", b"s", b"w", b"s", b"w"]
    assert bench._key_schedule(demo, 20.0, 2.0) == [(0.0, b"d"), (0.19, b"s"), (1.79, b"w")]


def test_a_time_out_shorter_than_its_sources_is_replayed_when_it_is_the_sources_first_ticks(bench):
    source = _demo(3000, {}, [(0.0, "d")], status="timed_out")
    typed = _demo(100, {}, [(0.0, "d")], status="timed_out")
    assert bench._replayed(typed, source)
    typed["final_positions"] = [[100, 0], [9, 9]]  # one tick short of where the source was
    assert not bench._replayed(typed, source)
    complete = _demo(100, {}, [(0.0, "d")])
    assert bench._replayed(complete, _demo(100, {}, [(0.0, "d")]))
    assert not bench._replayed(typed | {"status": "complete"}, source)
