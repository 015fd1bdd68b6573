"""The key calibration screen (issue 28): the four keys a participant shows become the session's map (the
instructions name them, they steer the left block, the settings keep them); a check that disagrees starts
over; a key the app needs is refused."""

from __future__ import annotations

import json
from dataclasses import replace

from bibr_tui.study.protocol import play
from bibr_tui.ui.screens.keys_calibration import KeyCalibrationScreen, calibrated_map
from builders import session_files
from helpers import make_app
from ui_driver import game_screen, press


def calibrating_app(data_dir, **kw):
    return make_app(protocol=play("symmetric", "joint"), calibrate_keys=True, data_dir=data_dir, seed=3,
                    condition="joint", skip_welcome=True, participant="calib", **kw)


async def test_the_keys_shown_become_the_sessions_map(data_dir):
    app = calibrating_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        assert isinstance(screen, KeyCalibrationScreen)
        await press(pilot, app, ["i", "j", "k", "l"])  # up, left, down, right
        assert screen.stage == "check"
        await press(pilot, app, ["i", "j", "k", "l"])
        await pilot.pause()
        keymap_text = str(app.screen.query_one("#keymap").render())
        assert keymap_text.startswith("I J K L steer the left block, the arrow keys the right block.")
        await pilot.press("enter")  # instructions
        await pilot.pause()
        await pilot.press("enter")  # round card
        await pilot.pause()
        game = game_screen(app)
        await press(pilot, app, ["w", "j"])
        assert game.live.headings == ["left", None]
        assert [(k["key"], k["outcome"]) for k in game.live.recorder.keys] == [("w", "unknown"), ("a", "applied")]
        app.save_study()
    rec = json.loads(session_files(data_dir)[0].read_text())
    assert rec["settings"]["keys"] == {"name": "calibrated", "positional": False,
                                       "left": {"up": "i", "down": "k", "left": "j", "right": "l"},
                                       "right": {"up": "up", "down": "down", "left": "left", "right": "right"}}
    assert rec["settings"]["language"] == "en"


async def test_a_check_that_disagrees_starts_over_and_app_keys_are_refused(data_dir):
    app = calibrating_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        await press(pilot, app, ["p", "up", "z", "z"])  # p: the pause key; up: the right hand's; z twice
        assert screen.keys == {"up": "z"} and "already used" in screen.note
        await press(pilot, app, ["q", "s", "d"])
        assert screen.stage == "check"
        await press(pilot, app, ["z", "w"])  # w is not Left's key: again from the start
        assert (screen.stage, screen.step, screen.keys) == ("ask", 0, {})
        assert "start again" in screen.note
        for _ in range(2):
            await press(pilot, app, ["z", "q", "s", "d"])
        await pilot.pause()
        assert not isinstance(app.screen, KeyCalibrationScreen)


def test_a_calibrated_map_is_the_keys_it_was_shown():
    m = calibrated_map({"up": "comma", "left": "a", "down": "o", "right": "e"})
    assert m.hand_of("comma") == (0, "up") and m.hands[0].keys_text == ", A O E" and not m.positional


def test_auto_calibrates_only_when_the_layout_is_unknown(data_dir):
    from bibr_tui.world.keymaps import AZERTY

    auto = play("symmetric", "joint")
    assert auto.calibrate_keys == "auto"  # the default
    assert make_app(protocol=auto, data_dir=data_dir, calibrate_keys=None).needs_key_calibration()
    assert not make_app(protocol=auto, data_dir=data_dir, calibrate_keys=None, keys=AZERTY).needs_key_calibration()
    assert not make_app(protocol=replace(auto, keys=AZERTY), data_dir=data_dir,
                        calibrate_keys=None).needs_key_calibration()
    physical = make_app(protocol=auto, data_dir=data_dir, calibrate_keys=None)
    physical.physical_keys = True  # the terminal reports each key's place: no need to ask
    assert not physical.needs_key_calibration()
    assert not make_app(protocol=auto, data_dir=data_dir, calibrate_keys=None,
                        autoplay=True).needs_key_calibration()  # (the scripted demonstrator has the keys)
    assert not make_app(protocol=replace(auto, calibrate_keys=False), data_dir=data_dir,
                        calibrate_keys=None).needs_key_calibration()
