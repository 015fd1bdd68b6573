"""Snapshots of a four-block game (teaching by groups, issue 26 item 2) at 80x24: the second round of
k = 2 on quad-doorway, blocks C and D taught (C on the left hand's keys, D on the arrows: the round's
binding), A and B following the policies learned in round 1; in the default theme, without colour and in
the 16-colour theme. Update with ``--snapshot-update`` and look at the report (or the PNGs) first."""

from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.study.game import GameSettings
from bibr_tui.study.protocol import GameSpec, Protocol
from helpers import make_app
from ui_driver import game_screen, play_demonstration, press, settle


@pytest.fixture
def rel_data_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return Path("data")


def quad(data_dir, k: int = 2, **kw):
    settings = GameSettings(demos_per_round=1, max_rounds=4, stop_on_success=True)
    protocol = Protocol(name="play", games=(GameSpec("quad-doorway", "quad-doorway", method="participant",
                                                     settings=settings),),
                        survey=False, conditions=("ibr-k1", "ibr-k2"))
    return make_app(protocol=protocol, data_dir=data_dir, seed=5, manual_clock=True, participant="snap",
                    condition=f"ibr-k{k}", skip_welcome=True, **kw)


async def second_round(pilot):
    """Round 1 (A and B) demonstrated once by the scripted demonstrator and learned, its rollout skipped;
    round 2's card passed, C and D started (d, left) and moved 12 ticks."""
    app = pilot.app
    await pilot.pause()
    await pilot.press("enter", "enter")
    await pilot.pause()
    screen = game_screen(app)
    await play_demonstration(pilot, app)
    await settle(pilot, app)
    assert screen.phase == "rollout"
    await pilot.press("enter")  # skip the rollout
    await settle(pilot, app)
    await pilot.press("enter")  # the result card
    await settle(pilot, app)
    await pilot.press("enter")  # round 2's card
    await settle(pilot, app)
    assert screen.game.current_round.demonstrated_agents == (2, 3) and screen.phase == "ready"
    await press(pilot, app, ["d", "left"])
    app.advance(12)
    await pilot.pause()


def test_four_blocks_in_the_second_round(snap_compare, rel_data_dir):
    assert snap_compare(quad(rel_data_dir), terminal_size=(80, 24), run_before=second_round)


def test_four_blocks_without_colour(snap_compare, rel_data_dir, monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    assert snap_compare(quad(rel_data_dir), terminal_size=(80, 24), run_before=second_round)


def test_four_blocks_in_the_16_colour_theme(snap_compare, rel_data_dir):
    assert snap_compare(quad(rel_data_dir, theme="ansi-dark"), terminal_size=(80, 24), run_before=second_round)
