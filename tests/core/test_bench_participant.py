"""benchmarks/run.py's participant-driven rows (issue 26's Speed, four blocks): the recorded keys of an
autoplay game are typed at their ticks, and the driver turns cards and starts demonstrations as the
screen asks. No timing is asserted: a fake terminal stands for the pty."""

from __future__ import annotations

import time

import pytest

from helpers import load_benchmarks


@pytest.fixture
def bench(monkeypatch):
    return load_benchmarks(monkeypatch, "bench_run_participant")


def _demo(keys, n_ticks=60, turns=(), times=None, tick=20.0):
    """A recorded demonstration of two blocks: tick k at k * tick ms (or ``times``), block 0 heading
    right and block 1 left, then each (tick, block, heading) of ``turns`` from that tick (1-based) on;
    ``keys``: (t_ms, key, block) as the key log has them."""
    heads = ["right", "left"]
    ticks = []
    for k in range(1, n_ticks + 1):
        for at, block, heading in turns:
            if at == k:
                heads[block] = heading
        ticks.append({"t_ms": times[k - 1] if times else k * tick, "actions": list(heads)})
    return {"ticks": ticks, "keys": [{"t_ms": t, "key": key, "block": b} for t, key, b in keys]}


def test_keys_are_typed_half_a_tick_before_the_tick_that_took_them(bench):
    # block 0 turns down on tick 3 and block 1 up on tick 7 (with a second key, w, on block 0 there):
    # typed at 2.5 and 6.5 ticks, between the tick before and the tick's slot; tick 1's keys go first
    demo = _demo([(0.0, "d", 0), (0.04, "left", 1), (67.5, "s", 0), (140.1, "up", 1), (140.2, "w", 0)],
                 turns=[(3, 0, "down"), (7, 1, "up"), (7, 0, "up")])
    assert bench._key_schedule(demo, 20.0) == [
        (0.0, b"d"), (0.0, b"\x1b[D"), (0.05, b"s"), (0.13, b"\x1b[A"), (0.13, b"w")]


def test_a_key_planned_past_the_next_slot_stays_on_its_tick(bench):
    # ticks 62-66 as an autoplay game recorded them: the planner took 77 ms inside tick 62, the clock
    # stalled, and the resumed tick 63 carries a later time than ticks 64-65; the key went on tick 62
    times = [20.0 * k for k in range(1, 62)] + [1240.664, 1325.896, 1280.113, 1301.721, 1323.637, 1340.626]
    demo = _demo([(0.0, "d", 0), (1317.474, "down", 1)], n_ticks=67, turns=[(62, 1, "down")], times=times)
    assert bench._key_schedule(demo, 20.0) == [(0.0, b"d"), (1.23, b"\x1b[B")]


def test_a_joint_games_keys_name_no_block_the_hand_tells(bench):
    demo = _demo([(0.0, "d", 0), (0.04, "left", 1), (90.5, "s", 0), (150.0, "down", 1)],
                 turns=[(5, 0, "down"), (8, 1, "down")])
    for key in demo["keys"]:
        del key["block"]
    assert bench._key_schedule(demo, 20.0) == [(0.0, b"d"), (0.0, b"\x1b[D"), (0.09, b"s"), (0.15, b"\x1b[B")]


def test_a_key_no_tick_took_stays_with_the_key_before(bench):
    demo = _demo([(0.0, "left", 1), (100.0, "s", 0), (5000.0, "down", 1)], n_ticks=10, turns=[(5, 0, "down")])
    assert bench._key_schedule(demo, 20.0) == [(0.0, b"\x1b[D"), (0.09, b"s"), (0.09, b"\x1b[B")]


class FakeTerminal:
    """Screens in order, none of them waiting on the clock: each is shown until the driver answers it
    (Enter for a card, the first key for a demonstration prompt); the app then moves on to the next once
    the driver waits a quarter of a second past the answer (a card's turn, a demonstration's end). The
    app ends after the last screen."""

    def __init__(self, screens):
        self.screens = list(screens)
        self.sent: list[bytes] = []
        self.open = True
        self.answered_at: float | None = None

    def pump(self, until):
        if self.answered_at is not None and until >= self.answered_at + 0.25:
            self.screens.pop(0)
            self.answered_at = None
        if not self.screens:
            self.open = False

    def shows(self, text):
        return self.answered_at is None and bool(self.screens) and text in self.screens[0]

    def send(self, data):
        self.sent.append(data)
        if self.answered_at is None:
            self.answered_at = time.monotonic()


def test_the_driver_turns_cards_with_enter_and_types_each_demonstration_when_asked(bench):
    demos = [_demo([(0.0, "d", 0), (30.0, "s", 0)], n_ticks=3, turns=[(2, 0, "down")]),
             _demo([(0.0, "a", 0)], n_ticks=2, turns=[(1, 0, "left")])]
    term = FakeTerminal(["Press Enter to begin.", "Press Enter to continue", "Press W A S D to start.",
                         "Press W A S D to start.", "Press Enter to continue"])
    assert bench._drive(term, demos, 20.0, timeout=30) == 2
    assert term.sent == [b"\r", b"\r", b"d", b"s", b"a", b"\r"]


def test_the_driver_stops_when_the_app_asks_for_more_demonstrations_than_recorded(bench):
    term = FakeTerminal(["Press W A S D to start.", "Press W A S D to start."])
    assert bench._drive(term, [_demo([(0.0, "w", 0)], n_ticks=2, turns=[(1, 0, "up")])], 20.0, timeout=30) == 1
    assert term.sent == [b"w"]
