"""benchmarks/run.py's typed participant (the quad_* rows): the app's own clock as its title shows it (a pause
moves its ticks later), and which recorded demonstration is typed for the one the app asks for (a timed-out
one is typed again when the app repeats it). No timing is asserted: clocks are lists of (value, time)."""

from __future__ import annotations

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run_typed")


class Clock:
    """A terminal whose title's clock showed ``clock``: (seconds shown, monotonic time of the chunk)."""

    app_clock = None  # replaced by the real method below

    def __init__(self, bench, clock):
        self.clock = clock
        self.app_clock = bench._Terminal.app_clock.__get__(self)


def _hud(t0, ticks, draw_ms, *, paused_after=None, pause_s=0.0):
    """The title's clock of a 20 ms game started at ``t0``: each 10th tick shown ``draw_ms[j]`` ms after it,
    the clock paused for ``pause_s`` after tick ``paused_after``."""
    out = []
    for j, k in enumerate(range(10, ticks + 1, 10)):
        late = pause_s if paused_after is not None and k > paused_after else 0.0
        out.append((round(k * 0.02, 1), t0 + k * 0.02 + late + draw_ms[j % len(draw_ms)] / 1000))
    return out


def test_a_clock_that_keeps_step_has_no_delay_whatever_its_drawing_delay(bench):
    term = Clock(bench, _hud(100.0, 300, [2.0, 7.5, 15.0, 3.1]))
    delay, last = term.app_clock(100.0, 20.0)
    assert delay == 0.0 and last == 300


def test_a_paused_clock_delays_the_ticks_after_it_by_the_pause(bench):
    draw = [2.0, 7.5, 15.0, 3.1, 4.4]
    term = Clock(bench, _hud(100.0, 300, draw, paused_after=150, pause_s=0.8))
    delay, last = term.app_clock(100.0, 20.0)
    assert last == 300 and delay == pytest.approx(0.8, abs=0.006)  # the drawing delays' medians, either side


def test_values_off_the_huds_ticks_and_before_the_first_key_are_not_read(bench):
    # the last tick of the previous demonstration (before t0), a last tick's 2.3 s, a 0.0 s title, and a
    # tick 10 drawn 60 ms late (shows 0.3 s, not a 10th tick): none is a tick the clock can be read from
    clock = [(9.1, 99.9), (0.0, 100.001), (0.3, 100.26), (0.4, 100.402), (2.3, 102.35)]
    delay, last = Clock(bench, clock).app_clock(100.0, 20.0)
    assert (delay, last) == (0.0, 20)
    assert Clock(bench, []).app_clock(100.0, 20.0) == (0.0, 0)


def _source():
    d = {"ticks": [], "keys": []}
    return {"games": [{"rounds": [{"demonstrations": [{**d, "status": "complete"}, {**d, "status": "complete"}]},
                                  {"demonstrations": [{**d, "status": "timed_out"}, {**d, "status": "complete"},
                                                      {**d, "status": "complete"}]}]}]}


def test_each_recorded_demonstration_knows_the_number_its_title_showed(bench):
    shown = [d["_shown"] for d in bench._shown_numbers(_source())]
    assert shown == [(1, 1, 1), (1, 1, 2), (1, 2, 1), (1, 2, 1), (1, 2, 2)]


def test_the_app_is_given_the_demonstration_it_asks_for_and_a_repeat_is_typed_again(bench):
    demos = bench._shown_numbers(_source())
    typed: list[int] = []

    def ask(shown):
        i = bench._source_index(demos, shown, typed)
        if i is not None:
            typed.append(i)
        return i

    assert [ask((1, 1, 1)), ask((1, 1, 2))] == [0, 1]
    assert ask((1, 1, 2)) == 1  # the typed one timed out: the app repeats it, the same keys again
    assert [ask((1, 2, 1)), ask((1, 2, 1))] == [2, 3]  # the source's own time-out, then its repeat
    assert [ask((1, 2, 2)), ask((1, 2, 2)), ask((1, 2, 2))] == [4, 4, 4]
    assert ask((1, 2, 2)) is None  # typed 1 + _RETYPES times: the replay went elsewhere
    assert ask((1, 3, 1)) is None  # a demonstration the source never had


def test_without_a_title_the_demonstrations_go_in_order(bench):
    demos = bench._shown_numbers(_source())
    assert [bench._source_index(demos, None, list(range(n))) for n in range(6)] == [0, 1, 2, 3, 4, None]
    assert bench._source_index([], (1, 1, 1), []) is None


def test_the_title_is_read_as_the_game_screen_writes_it(bench):
    from bibr_tui.study.game import Game
    from bibr_tui.ui import texts
    from bibr_tui.ui.screens.game import HUD_PERIOD_MS
    from bibr_tui.world.maps import resolve_map
    from bibr_tui.world.motion import make_world

    assert bench._HUD_PERIOD_MS == HUD_PERIOD_MS
    g = Game(make_world(resolve_map("symmetric"), "pixels"), "joint", label="symmetric", seed=1, index=2)
    title = texts.title_text(g, 3, "running", 4, 3) + f" · {12400.7 / 1000:4.1f} s"

    class Screen:
        columns = 80
        buffer = {0: {x: type("Char", (), {"data": (title.ljust(80))[x]}) for x in range(80)}}

    term = type("T", (), {"screen": Screen()})()
    assert bench._Terminal.title(term).rstrip() == title
    assert bench._TITLE_DEMO.search(title).groups() == ("2", "4", "3")
    assert bench._TITLE_CLOCK.search(bench._Terminal.title(term)).group(1) == "12.4"
