"""Keys → hands → blocks: who a key press steers, in two steps.

A :class:`KeyMap` says which key each *hand* presses for each heading — the left hand's four letter
keys (W A S D on a QWERTY keyboard) and the right hand's arrows. A :class:`Binding` then gives each
hand a block for the game at hand:

* two blocks (the paper's game): block 0 is the left hand's and block 1 the right hand's, always,
  whichever block is taught this round (BIBR's right block is still steered with the arrows);
* three or four blocks (teaching by groups): the taught blocks, in ascending order, take the left
  hand and then the right hand; the blocks not taught this round take no key.

The world, the game, the screens and the scripted demonstrator all ask a :class:`Binding`; none of
them spells a key. Keys are Textual's key names (``"w"``, ``"up"``).
"""

from __future__ import annotations

from dataclasses import dataclass

from bibr_tui.world.blocks import HEADINGS

#: the hands, in the order a key map lists them
LEFT_HAND, RIGHT_HAND = 0, 1
HAND_NAMES = ("left", "right")


@dataclass(frozen=True)
class Hand:
    index: int
    #: heading → key name
    keys: dict[str, str]
    #: the keys in words: "W A S D", "the arrow keys"
    keys_text: str

    def key_for(self, heading: str) -> str:
        return self.keys[heading]


@dataclass(frozen=True)
class KeyMap:
    #: "qwerty", or the protocol's own name for a custom table
    name: str
    hands: tuple[Hand, Hand]

    def __post_init__(self) -> None:
        seen: dict[str, tuple[int, str]] = {}
        for hand in self.hands:
            if set(hand.keys) != set(HEADINGS):
                raise ValueError(f"key map {self.name!r}: the {HAND_NAMES[hand.index]} hand needs a key for each "
                                 f"of {', '.join(HEADINGS)}")
            for heading, key in hand.keys.items():
                if key in seen:
                    raise ValueError(f"key map {self.name!r}: key {key!r} has two roles")
                seen[key] = (hand.index, heading)
        object.__setattr__(self, "_lookup", seen)

    def hand_of(self, key: str) -> tuple[int, str] | None:
        """(hand, heading) of a movement key, or None for any other key."""
        return self._lookup.get(key)  # type: ignore[attr-defined]

    @property
    def movement_keys(self) -> frozenset[str]:
        return frozenset(self._lookup)  # type: ignore[attr-defined]


ARROWS = Hand(RIGHT_HAND, {"up": "up", "down": "down", "left": "left", "right": "right"}, "the arrow keys")
QWERTY = KeyMap("qwerty", (Hand(LEFT_HAND, {"up": "w", "down": "s", "left": "a", "right": "d"}, "W A S D"), ARROWS))


def hands_for(n_blocks: int, taught: tuple[int, ...] | list[int]) -> dict[int, int]:
    """block → hand for a round: two blocks keep block i ↔ hand i; with more, the taught blocks in
    ascending order take the left hand, then the right (at most two)."""
    if n_blocks == 2:
        return {0: LEFT_HAND, 1: RIGHT_HAND}
    blocks = sorted(taught)
    if len(blocks) > 2:
        raise ValueError(f"two hands cannot teach {len(blocks)} blocks at once")
    return {block: hand for hand, block in enumerate(blocks)}


@dataclass(frozen=True)
class Binding:
    """A key map with each hand given a block (see :func:`hands_for`)."""

    keymap: KeyMap
    #: block → hand
    hands: dict[int, int]

    @classmethod
    def of(cls, keymap: KeyMap, n_blocks: int, taught: tuple[int, ...] | list[int]) -> "Binding":
        return cls(keymap, hands_for(n_blocks, taught))

    def resolve(self, key: str) -> tuple[int, str] | None:
        """(block, heading) of a movement key, or None when the key is not a movement key or its hand
        steers no block this round."""
        found = self.keymap.hand_of(key)
        if found is None:
            return None
        hand, heading = found
        for block, h in self.hands.items():
            if h == hand:
                return block, heading
        return None

    def key_for(self, block: int, heading: str) -> str:
        return self.keymap.hands[self.hands[block]].key_for(heading)

    def keys_text(self, blocks) -> str:
        """The keys for ``blocks``, in words: "W A S D", "the arrow keys", "W A S D and the arrow keys"."""
        hands = sorted({self.hands[b] for b in blocks if b in self.hands})
        return " and ".join(self.keymap.hands[h].keys_text for h in hands)


#: the paper's game: QWERTY, block 0 on W A S D and block 1 on the arrows
TWO_BLOCKS = Binding.of(QWERTY, 2, (0, 1))
