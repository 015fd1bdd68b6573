"""Keyboard layouts as data (issue 28): the bundled layouts, a protocol's own table, and the one-line errors
(``PATH:LINE:`` in a protocol, exit 2 for a flag)."""

import pytest

from bibr_tui.cli import main
from bibr_tui.errors import KeyMapError, ProtocolError
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.world.keymaps import (
    AZERTY,
    DVORAK,
    LAYOUTS,
    QWERTY,
    QWERTZ,
    keymap_from_table,
    layout,
    role_of,
    role_text,
)

GAMES = '\n[[games]]\nlabel = "S"\nmap = "symmetric"\n'


def test_the_bundled_layouts_put_the_left_hand_at_qwertys_w_a_s_d():
    assert list(LAYOUTS) == ["qwerty", "azerty", "qwertz", "dvorak"]
    assert {m.name: m.hands[0].keys_text for m in LAYOUTS.values()} == {
        "qwerty": "W A S D", "azerty": "Z Q S D", "qwertz": "W A S D", "dvorak": ", A O E"}
    assert QWERTZ.hands[0].keys == QWERTY.hands[0].keys  # the same letters: only Y and Z swap
    assert AZERTY.hand_of("z") == (0, "up") and AZERTY.hand_of("q") == (0, "left")
    assert DVORAK.hand_of("comma") == (0, "up") and DVORAK.hand_of("e") == (0, "right")
    assert all(m.hands[1].keys_text == "the arrow keys" for m in LAYOUTS.values())
    assert AZERTY.hand_of("w") is None and AZERTY.hand_of("a") is None


def test_a_physical_key_is_read_by_its_place_on_a_bundled_layout_not_on_a_table():
    assert role_of(AZERTY, "z", physical="w") == (0, "up")
    assert role_of(AZERTY, "w", physical="z") is None       # AZERTY's W sits where QWERTY's Z is
    assert role_of(QWERTY, "z", physical="w") == (0, "up")  # an AZERTY keyboard, the QWERTY map: by place
    assert role_of(AZERTY, "z") == (0, "up")                # no physical key: by the character
    table = keymap_from_table({"left": {"up": "i", "down": "k", "left": "j", "right": "l"}})
    assert role_of(table, "i", physical="i") == (0, "up") and role_of(table, "w", physical="w") is None
    assert role_text((0, "up")) == "left.up" and role_text(None) is None


def test_a_table_names_keys_as_written_and_defaults_the_right_hand_to_the_arrows():
    m = keymap_from_table({"name": "lab", "left": {"up": "I", "down": "K", "left": "J", "right": "L"}})
    assert m.name == "lab" and m.hands[0].keys_text == "I J K L" and m.hands[1].keys_text == "the arrow keys"
    assert keymap_from_table({"left": {"up": ",", "down": "o", "left": "a", "right": "e"}}).hand_of("comma")


@pytest.mark.parametrize("left, message", [
    ({"up": "w", "down": "w", "left": "a", "right": "d"}, "key 'w' has two roles"),
    ({"up": "w", "left": "a", "right": "d"}, r"down has none"),
    ({"up": "ctrl+w", "down": "s", "left": "a", "right": "d"}, "one the app needs"),
    ({"up": "p", "down": "s", "left": "a", "right": "d"}, "one the app needs"),
    ({"up": "up", "down": "s", "left": "a", "right": "d"}, "two roles"),  # the right hand's arrow
    ({"up": "w", "down": "s", "left": "a", "right": "d", "jump": "x"}, "not a heading"),
])
def test_bad_tables_are_refused_with_the_reason(left, message):
    with pytest.raises(ValueError, match=message):
        keymap_from_table({"left": left})


def test_the_app_keys_a_map_may_not_take_include_the_game_screens_own():
    from bibr_tui.ui.screens.game import COMMAND_KEYS
    from bibr_tui.world.keymaps import reserved

    assert all(reserved(k) for k in COMMAND_KEYS) and reserved("ctrl+q") and reserved("ctrl+x")


def test_an_unknown_layout_is_one_line():
    with pytest.raises(KeyMapError, match=r"unknown keyboard layout 'colemak' \(known: qwerty, azerty"):
        layout("colemak")
    assert layout(" AZERTY ") is AZERTY


def test_a_protocol_names_its_layout_and_language():
    p = parse_protocol('name = "lab"\nkeys = "azerty"\nlanguage = "fr"\n' + GAMES)
    assert p.keys is AZERTY and p.language == "fr" and p.calibrate_keys == "auto"  # (named: no calibration)
    assert parse_protocol('name = "lab"\n' + GAMES).keys is None  # not named: QWERTY, or the calibrated keys
    assert parse_protocol('name = "lab"\ncalibrate_keys = false\n' + GAMES).calibrate_keys is False
    own = parse_protocol('name = "lab"\n[keys]\nname = "ijkl"\nleft = { up = "i", down = "k", left = "j", '
                         'right = "l" }\n' + GAMES)
    assert own.keys.name == "ijkl" and own.keys.hand_of("j") == (0, "left")


@pytest.mark.parametrize("body, line, message", [
    ('keys = "colemak"\n', 2, "unknown keyboard layout 'colemak'"),
    ('language = "xx"\n', 2, "unknown language 'xx'"),
    ('\n[keys]\nleft = { up = "w", down = "w", left = "a", right = "d" }\n', 3, "two roles"),
    ('\n[keys]\nleft = { up = "w", left = "a", right = "d" }\n', 3, "down has none"),
    ('\n[keys]\nleft = { up = "ctrl+q", down = "s", left = "a", right = "d" }\n', 3, "one the app needs"),
    ('calibrate_keys = "maybe"\n', 2, "calibrate_keys must be"),
])
def test_bad_keys_in_a_protocol_name_the_file_and_line(tmp_path, body, line, message):
    path = tmp_path / "lab.toml"
    path.write_text('name = "lab"\n' + body + GAMES)
    with pytest.raises(ProtocolError) as err:
        from bibr_tui.study.protocol import load_protocol
        load_protocol(str(path))
    assert str(err.value).startswith(f"{path}:{line}: ") and message in str(err.value)
    assert "\n" not in str(err.value) and err.value.exit_code == 2


@pytest.mark.parametrize("flag, value, message", [
    ("--keys", "colemak", "argument --keys: unknown keyboard layout 'colemak'"),
    ("--lang", "xx", "argument --lang: unknown language 'xx'"),
])
def test_bad_flags_are_one_line_exit_2(capsys, tmp_path, flag, value, message):
    for command in (["play", "symmetric"], ["study"], ["serve"]):
        with pytest.raises(SystemExit) as exit_:
            main([*command, flag, value, "--data-dir", str(tmp_path)])
        assert exit_.value.code == 2
        last = capsys.readouterr().err.splitlines()[-1]
        assert last.startswith("bibr-tui") and ": error: " + message in last


def test_serve_hands_keys_and_language_on_to_every_session(tmp_path):
    from bibr_tui.cli import build_parser
    from bibr_tui.serve import served_command

    args = build_parser("serve").parse_args(["serve", "--keys", "azerty", "--lang", "fr",
                                               "--data-dir", str(tmp_path)])
    command = served_command(args)
    assert "--keys azerty" in command and "--lang fr" in command
