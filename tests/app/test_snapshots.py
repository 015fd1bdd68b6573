"""Snapshot tests of the screens a participant sees (pytest-textual-snapshot).

Update after an intended change with ``pytest tests/app/test_snapshots.py --snapshot-update`` and look
at the report before committing.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.study.protocol import factorial, play
from helpers import make_app
from ui_driver import LEFT_PATH_SYMMETRIC, game_screen, play_keys, settle
from ui_driver import halfway_between_cells as halfway


@pytest.fixture
def rel_data_dir(tmp_path, monkeypatch):
    # a relative data dir: the welcome screen shows the path, and it must not vary between runs
    monkeypatch.chdir(tmp_path)
    return Path("data")


def make(data_dir, **kw):
    base = dict(protocol=play("symmetric", "bibr"), data_dir=data_dir, seed=5, manual_clock=True,
                participant="snap", condition="bibr", skip_welcome=True)
    return make_app(**{**base, **kw})


def test_welcome(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=factorial(), skip_welcome=False)
    assert snap_compare(app, terminal_size=(80, 24))


def test_demonstration_halfway_between_cells(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint")
    assert snap_compare(app, terminal_size=(80, 24), run_before=halfway)


def test_demonstration_halfway_between_cells_large(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint")
    assert snap_compare(app, terminal_size=(160, 48), run_before=halfway)


def test_demonstration_in_the_16_colour_theme(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint", theme="ansi-dark")
    assert snap_compare(app, terminal_size=(80, 24), run_before=halfway)


async def demonstrate_round_1(pilot):
    """BIBR round 1 on symmetric: five times the left block's shortest way, then learning."""
    app = pilot.app
    await pilot.pause()
    await pilot.press("enter", "enter")
    await pilot.pause()
    screen = game_screen(app)
    while screen.phase == "ready":
        await play_keys(pilot, app, LEFT_PATH_SYMMETRIC)
    await settle(pilot, app)
    assert screen.phase == "rollout"
    return screen


def test_rollout_with_trails(snap_compare, rel_data_dir):
    async def run_before(pilot):
        screen = await demonstrate_round_1(pilot)
        pilot.app.advance(150)
        await pilot.pause()
        assert screen.phase == "rollout"

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_rollout_result(snap_compare, rel_data_dir):
    async def run_before(pilot):
        screen = await demonstrate_round_1(pilot)
        while screen.phase == "rollout":
            pilot.app.advance(1)
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_rollout_result_put_aside_shows_the_map(snap_compare, rel_data_dir):
    """M on the result card: the map as the rollout left it (at 80 x 24 the card covers all of it), a
    line saying how to get the card back."""
    async def run_before(pilot):
        screen = await demonstrate_round_1(pilot)
        while screen.phase == "rollout":
            pilot.app.advance(1)
        await pilot.pause()
        await pilot.press("m")
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_instructions_with_the_map(snap_compare, rel_data_dir):
    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24))


def test_help(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("question_mark")
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_survey(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        app.start_flow(at="survey", participant="snap")
        await pilot.pause()
        await pilot.press("3")
        await pilot.pause()

    app = make(rel_data_dir, protocol=factorial(), skip_welcome=False)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_terminal_too_small(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(60, 16), run_before=run_before)


def test_demonstration_without_colour(snap_compare, rel_data_dir, monkeypatch):
    """NO_COLOR (Textual greys every colour): hatched walls, the left block in the foreground's grey."""
    monkeypatch.setenv("NO_COLOR", "1")
    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint")
    assert snap_compare(app, terminal_size=(80, 24), run_before=halfway)


def test_a_stall_said_on_the_message_line(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await halfway(pilot)
        screen = game_screen(pilot.app)
        screen.holds.with_countdown = True  # (the manual clock goes on at once: the words are the point)
        screen.ticker.pause()
        screen._on_stall(1060.0, 112.4)
        await pilot.pause()

    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint")
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)
