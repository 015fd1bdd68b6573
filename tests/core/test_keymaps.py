"""world/keymaps: key → hand → block, and the paper's two-block mapping it must keep."""

import pytest

from bibr_tui.world.blocks import BLOCKS, KEYMAP
from bibr_tui.world.keymaps import QWERTY, TWO_BLOCKS, Binding, Hand, KeyMap, hands_for


def test_two_blocks_is_todays_mapping():
    assert {k: TWO_BLOCKS.resolve(k) for k in QWERTY.movement_keys} == KEYMAP
    for b in BLOCKS:
        for heading, key in b.keys.items():
            assert TWO_BLOCKS.key_for(b.index, heading) == key


def test_two_blocks_keep_their_hands_whoever_is_taught():
    assert hands_for(2, (1,)) == {0: 0, 1: 1}
    assert Binding.of(QWERTY, 2, (1,)).resolve("up") == (1, "up")
    assert TWO_BLOCKS.keys_text([0, 1]) == "W A S D and the arrow keys"
    assert TWO_BLOCKS.keys_text([1]) == "the arrow keys"


def test_groups_take_the_hands_in_block_order():
    b = Binding.of(QWERTY, 4, (3, 1))
    assert b.resolve("w") == (1, "up")
    assert b.resolve("left") == (3, "left")
    assert b.key_for(3, "down") == "down"
    one = Binding.of(QWERTY, 3, (2,))
    assert one.resolve("d") == (2, "right")
    assert one.resolve("up") is None          # the right hand steers nothing this round
    assert one.resolve("x") is None
    with pytest.raises(ValueError, match="two hands"):
        hands_for(4, (0, 1, 2))


def test_bad_key_maps_are_refused():
    arrows = QWERTY.hands[1]
    with pytest.raises(ValueError, match="two roles"):
        KeyMap("dup", (Hand(0, {"up": "up", "down": "s", "left": "a", "right": "d"}, "x"), arrows))
    with pytest.raises(ValueError, match="needs a key"):
        KeyMap("short", (Hand(0, {"up": "w", "down": "s", "left": "a"}, "x"), arrows))
