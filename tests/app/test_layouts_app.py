"""Keyboard layouts through the app (issue 28): on AZERTY, z q s d steer the left block and w is a key like
any other (logged as ``unknown``); a physical W from a kitty-protocol terminal on an AZERTY layout (the
character z, the base-layout key w), replayed from its escape sequence, moves the left block up on any map."""

from __future__ import annotations

from bibr_tui.study.protocol import play
from bibr_tui.ui.kitty import KeyboardReport, KittyParser, for_app
from bibr_tui.world.keymaps import AZERTY, QWERTY
from helpers import make_app
from ui_driver import press
from ui_driver import to_first_key as start

#: a physical W on an AZERTY layout with the kitty flags 1|4|8|16: the code z (122), no shifted key,
#: the base-layout key w (119); modifiers 1 (none); the text z. The encoding of a layout-aware terminal's
#: own test of the protocol (``CSI 122::121;1;122u`` for Y on a Czech layout), with AZERTY's keys
PHYSICAL_W_ON_AZERTY = "\x1b[122::119;1;122u"
#: the key labelled W on AZERTY: the character w at QWERTY's Z (122)
PHYSICAL_Z_ON_AZERTY = "\x1b[119::122;1;119u"


def play_app(data_dir, keys=None):
    return make_app(protocol=play("symmetric", "joint"), data_dir=data_dir, seed=3, condition="joint",
                    skip_welcome=True, participant="keys", keys=keys)


def logged(live):
    return [(k["key"], k["outcome"]) for k in live.recorder.keys]


async def test_azerty_z_q_s_d_steer_the_left_block_and_w_is_ignored(data_dir):
    app = play_app(data_dir, keys=AZERTY)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["w"])
        assert screen.live.headings == [None, None]
        await press(pilot, app, ["d"])
        assert screen.live.headings == ["right", None]
        for key, heading in (("z", "up"), ("q", "left"), ("s", "down"), ("Z", "up")):
            await press(pilot, app, [key])
            assert screen.live.headings[0] == heading, key
        await press(pilot, app, ["a"])  # QWERTY's left: nothing on AZERTY
        assert screen.live.headings[0] == "up"
        assert logged(screen.live)[:3] == [("w", "unknown"), ("d", "applied"), ("w", "applied")]
        assert logged(screen.live)[-1] == ("a", "unknown")
        # the game core is given the role's QWERTY key (ui/keyinput.py reads the layout at the app's edge): a
        # Game given the session's own map as well would read z as nothing
        assert screen.game.keymap is QWERTY
        # the key log names the role by its QWERTY key and keeps the character typed beside it
        keys = screen.live.recorder.keys
        assert [k.get("typed") for k in keys] == [None, None, "z", "q", None, "z", None]  # (s is s on both)
        assert all("physical" not in k for k in keys)


def from_terminal(*sequences: str, flags_reply: str | None = None):
    """The messages the app's driver posts for what the terminal wrote (the parser fed one sequence at a
    time, as a terminal writes them): the flags reply (if any) as a KeyboardReport, then the keys."""
    parser = KittyParser()
    return [for_app(m) for chunk in ([flags_reply] if flags_reply else []) + list(sequences)
            for m in parser.feed(chunk)]


def kitty_keys(*sequences: str, flags_reply: str | None = None):
    return [m for m in from_terminal(*sequences, flags_reply=flags_reply) if not isinstance(m, KeyboardReport)]


def test_the_parser_reads_the_base_layout_key_and_the_flags_reply():
    reply, w, z = from_terminal(PHYSICAL_W_ON_AZERTY, PHYSICAL_Z_ON_AZERTY, flags_reply="\x1b[?29u")
    assert isinstance(reply, KeyboardReport) and reply.flags == 29 and reply.physical
    assert (w.key, w.character, w.physical) == ("z", "z", "w")
    assert (z.key, z.character, z.physical) == ("w", "w", "z")
    # flag 4 held and no base key: the key is at its own place; with shift, the shifted key alone
    (d,) = kitty_keys("\x1b[100;1;100u", flags_reply="\x1b[?29u")
    (shift_d,) = kitty_keys("\x1b[100:68;2;68u", flags_reply="\x1b[?29u")
    assert (d.key, d.physical) == ("d", "d") and shift_d.physical == "d"


def test_a_base_key_no_key_has_is_no_place_and_no_crash():
    (z,) = kitty_keys("\x1b[122::99999999;1;122u", flags_reply="\x1b[?29u")
    assert z.key == "z" and getattr(z, "physical", None) is None


def test_a_terminal_without_the_protocol_gives_no_physical_key():
    plain = kitty_keys("z", "\x1b[A")
    assert [(k.key, getattr(k, "physical", None)) for k in plain] == [("z", None), ("up", None)]
    # Textual's own flags (1|8|16) without flag 4: its encoding, no physical key either
    (z,) = kitty_keys("\x1b[122;1;122u")
    assert z.key == "z" and getattr(z, "physical", None) is None


async def test_a_physical_w_on_azerty_moves_the_left_block_up_whatever_the_map(data_dir):
    for keys in (QWERTY, AZERTY):
        app = play_app(data_dir / keys.name, keys=keys)
        async with app.run_test(size=(80, 24)) as pilot:
            screen = await start(pilot, app)
            for event in from_terminal(PHYSICAL_Z_ON_AZERTY, PHYSICAL_W_ON_AZERTY, flags_reply="\x1b[?29u"):
                app.post_message(event)
            await pilot.pause()
            assert app.physical_keys
            assert screen.live.headings == ["up", None], keys.name
            assert logged(screen.live) == [("w", "unknown"), ("w", "applied")]
            ignored, applied = screen.live.recorder.keys
            assert (ignored.get("typed"), ignored["physical"]) == (None, "z")
            assert (applied["typed"], applied["physical"]) == ("z", "w")


def test_the_copied_input_loop_is_textuals_own():
    """KittyDriver.run_input_thread is Textual 8.2's with the parser swapped: a Textual whose loop changed
    fails here, so the copy is looked at again (pyproject pins textual <8.3)."""
    import hashlib
    import inspect

    from textual.drivers.linux_driver import LinuxDriver

    from bibr_tui.ui.kitty import KittyDriver, driver_class

    source = inspect.getsource(LinuxDriver.run_input_thread)
    assert hashlib.sha256(source.encode()).hexdigest() == \
        "d796af6d69db337d6fa6bd463984f7d17188d991dbb22f60efb92a8a9619507c"
    assert driver_class(LinuxDriver) is KittyDriver and driver_class(object) is object


def test_the_device_attributes_answer_ends_the_terminals_answers():
    """The driver asks ``CSI ? u`` and then ``CSI c`` (every terminal answers the device attributes, after
    what came before): one that answers only ``CSI c`` does not speak the protocol; its answer is a
    KeyboardReport without flags, and the keys after it are read as before."""
    from bibr_tui.ui.kitty import REQUEST

    assert REQUEST.endswith("\x1b[?u\x1b[c")
    report, z = from_terminal("z", flags_reply="\x1b[?62;22c")
    assert isinstance(report, KeyboardReport) and report.flags is None and not report.physical
    assert z.key == "z" and getattr(z, "physical", None) is None
    flags, done = from_terminal(flags_reply="\x1b[?29u") + from_terminal(flags_reply="\x1b[?1;2c")
    assert (flags.flags, flags.physical, done.flags) == (29, True, None)


async def test_auto_calibration_waits_for_the_terminals_answer(data_dir, monkeypatch):
    """``calibrate_keys = "auto"`` (the default) asks for the keys only once the terminal has said it
    does not report physical keys: a flags reply with flag 4 skips the calibration; the device
    attributes alone (or no answer within KEYBOARD_ANSWER_S) bring it."""
    from bibr_tui.ui import app as app_module
    from bibr_tui.ui import kitty
    from bibr_tui.ui.screens.keys_calibration import KeyCalibrationScreen
    from bibr_tui.ui.screens.welcome import InstructionsScreen

    monkeypatch.setattr(kitty, "asks_terminal", lambda driver: True)  # (as the KittyDriver of a real terminal)
    monkeypatch.setattr(app_module, "KEYBOARD_ANSWER_S", 0.3)
    # (25 = 1|8|16: a terminal of the protocol that did not take flag 4)
    for answers, expected in (([29, None], InstructionsScreen), ([25, None], KeyCalibrationScreen),
                              ([None], KeyCalibrationScreen), ([], KeyCalibrationScreen)):
        app = make_app(protocol=play("symmetric", "joint"), data_dir=data_dir / str(answers), seed=3,
                       condition="joint", skip_welcome=True, participant="auto", calibrate_keys=None)
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            if answers:
                assert not isinstance(app.screen, (InstructionsScreen, KeyCalibrationScreen))  # (waiting)
            for flags in answers:
                app.post_message(KeyboardReport(flags))
            await pilot.pause(0.5 if not answers else 0.05)
            assert isinstance(app.screen, expected), (answers, app.screen)
            app.study.close()


async def test_q_quits_the_thanks_screen_only_where_it_steers_no_block(data_dir):
    """On AZERTY q is the left hand's Left: a participant still at the keys must not end the app with it
    on the thanks screen; there Escape quits, and the screen says so (QWERTY: q, as before)."""
    from bibr_tui.study.protocol import factorial

    for keys, quit_word, q_quits in ((QWERTY, "q", True), (AZERTY, "Esc", False)):
        app = make_app(protocol=factorial(), data_dir=data_dir / keys.name, participant="thanks", keys=keys)
        async with app.run_test(size=(100, 40)) as pilot:
            app.start_flow(at="thanks", participant="thanks")
            await pilot.pause()
            await pilot.pause()
            assert type(app.screen).__name__ == "ThanksScreen"
            text = " ".join(str(w.render()) for w in app.screen.query("Static"))
            assert f"{quit_word} to quit" in text, text
            if q_quits:
                await pilot.press("escape")  # (Escape quits only where q cannot: a key storm's Escape stays)
                await pilot.pause()
                assert app.return_code is None
            await pilot.press("q")
            await pilot.pause()
            assert (app.return_code is not None) is q_quits, keys.name
            if not q_quits:
                await pilot.press("escape")
                await pilot.pause()
                assert app.return_code is not None
