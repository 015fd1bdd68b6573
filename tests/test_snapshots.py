"""Snapshot tests of the screens a participant sees (pytest-textual-snapshot).

Update after an intended change with ``pytest tests/test_snapshots.py --snapshot-update`` and look
at the report before committing.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui.app import AppConfig, create_app
from ui_driver import game_screen, play_demonstration, settle


@pytest.fixture
def rel_data_dir(tmp_path, monkeypatch):
    # a relative data dir: the welcome screen shows the path, and it must not vary between runs
    monkeypatch.chdir(tmp_path)
    return Path("data")


def make(data_dir, **kw):
    base = dict(protocol=play("symmetric", "bibr"), data_dir=data_dir, seed=5, manual_clock=True,
                participant="snap", condition="bibr", skip_welcome=True)
    return create_app(AppConfig(**{**base, **kw}))


def test_welcome(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=factorial(), skip_welcome=False)
    assert snap_compare(app, terminal_size=(80, 24))


def test_demonstration_in_progress(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("d")
        app.advance(6)
        await pilot.press("s")
        app.advance(2)
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_rollout_result(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        screen = game_screen(app)
        await pilot.press("enter")
        await pilot.pause()
        while screen.phase == "ready":
            await play_demonstration(pilot, app, 0)
        await settle(pilot, app)
        while screen.phase == "rollout":
            app.advance(1)
        await pilot.pause()

    app = make(rel_data_dir)
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_survey(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        app.start_run("snap")
        await pilot.pause()
        app.after_games()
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


def test_demonstration_in_the_16_colour_theme_with_large_cells(snap_compare, rel_data_dir):
    async def run_before(pilot):
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("d")
        app.advance(4)
        await pilot.pause()

    app = make(rel_data_dir, theme="ansi-dark")
    assert snap_compare(app, terminal_size=(140, 40), run_before=run_before)
