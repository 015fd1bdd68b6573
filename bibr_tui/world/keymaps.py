"""Keys → hands → blocks: who a key press steers, in two steps.

A :class:`KeyMap` says which key each *hand* presses for each heading — the left hand's four letter
keys (W A S D on a QWERTY keyboard) and the right hand's arrows. A :class:`Binding` then gives each
hand a block for the game at hand:

* two blocks (the paper's game): block 0 is the left hand's and block 1 the right hand's, always,
  whichever block is taught this round (BIBR's right block is still steered with the arrows);
* three or four blocks (teaching by groups): the taught blocks, in ascending order, take the left
  hand and then the right hand; the blocks not taught this round take no key.

The world, the game, the screens and the scripted demonstrator all ask a :class:`Binding`; none of
them spells a key. Keys are Textual's key names (``"w"``, ``"up"``, ``"comma"``).

Layouts are data (:data:`LAYOUTS`): the left hand's four keys sit at QWERTY's W A S D positions on every
bundled layout, so the key *typed* there differs — ``z q s d`` on AZERTY, ``w a s d`` on QWERTZ (the same
letters as QWERTY: only Y and Z swap places), ``, a o e`` on Dvorak — and the right hand keeps the
arrows. A protocol may give its own table instead (:func:`keymap_from_table`). Where the terminal reports
the physical key (the kitty keyboard protocol's base-layout key, ``bibr_tui.ui.kitty``), a bundled
layout's keys are found by their position (:func:`role_of`), whatever the layout in use.
"""

from __future__ import annotations

from dataclasses import dataclass

from bibr_tui.errors import KeyMapError
from bibr_tui.i18n import N_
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
    #: its keys sit at QWERTY's W A S D positions and the arrows (every bundled layout): a physical key
    #: the terminal reports is read by its position (:func:`role_of`); a protocol's own table is not
    positional: bool = False

    def __post_init__(self) -> None:
        seen: dict[str, tuple[int, str]] = {}
        for hand in self.hands:
            for key in hand.keys.values():
                if reserved(key):
                    raise ValueError(f"key map {self.name!r}: key {key!r} is one the app needs "
                                     f"({RESERVED_TEXT})")
            if set(hand.keys) != set(HEADINGS):
                missing = [h for h in HEADINGS if h not in hand.keys]
                raise ValueError(f"key map {self.name!r}: the {HAND_NAMES[hand.index]} hand needs a key for each "
                                 f"of {', '.join(HEADINGS)}" + (f" ({', '.join(missing)} has none)" if missing else ""))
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

    def to_json(self) -> dict:
        """The map as a session's settings keep it: its name and each hand's heading → key."""
        return {"name": self.name, "positional": self.positional,
                **{HAND_NAMES[h.index]: dict(h.keys) for h in self.hands}}


#: keys the app needs for itself (besides every Ctrl+ and Alt+ key): the game's pause, restart, help and
#: skip, and the keys that move between and press buttons and fields
RESERVED_KEYS = frozenset({"p", "r", "question_mark", "f1", "enter", "escape", "tab", "shift+tab", "space",
                           "backspace"})
RESERVED_TEXT = "Ctrl and Alt keys, P, R, ?, F1, Enter, Escape, Tab, Space and Backspace are the app's"


def reserved(key: str) -> bool:
    """A key the app needs itself: no key map may give it a block."""
    return key in RESERVED_KEYS or key.startswith(("ctrl+", "alt+", "super+", "meta+"))


#: the words for a key name on the screens (letters upper case; other names as printed on the key)
KEY_WORDS = {"comma": ",", "full_stop": ".", "semicolon": ";", "apostrophe": "'", "slash": "/",
             "minus": "-", "left_square_bracket": "[", "right_square_bracket": "]", "backslash": "\\",
             "up": "↑", "down": "↓", "left": "←", "right": "→"}
#: characters a protocol's table may write as themselves, and their Textual key names
CHARACTER_NAMES = {v: k for k, v in KEY_WORDS.items() if len(k) > 1 and k not in HEADINGS}


def key_words(key: str) -> str:
    """A key as the screens write it: ``W``, ``,``, ``↑``."""
    return KEY_WORDS.get(key, key.upper() if len(key) == 1 else key)


def hand_text(keys: dict[str, str]) -> str:
    """A hand's keys in words, in the keyboard's order (up, left, down, right): "W A S D", "Z Q S D"."""
    if keys == {"up": "up", "down": "down", "left": "left", "right": "right"}:
        return N_("the arrow keys")
    return " ".join(key_words(keys[h]) for h in ("up", "left", "down", "right"))


def left_hand(up: str, left: str, down: str, right: str) -> Hand:
    keys = {"up": up, "down": down, "left": left, "right": right}
    return Hand(LEFT_HAND, keys, hand_text(keys))


ARROWS = Hand(RIGHT_HAND, {"up": "up", "down": "down", "left": "left", "right": "right"}, N_("the arrow keys"))
QWERTY = KeyMap("qwerty", (left_hand("w", "a", "s", "d"), ARROWS), positional=True)
#: French (and Belgian) AZERTY: the keys at QWERTY's W A S D type z q s d
AZERTY = KeyMap("azerty", (left_hand("z", "q", "s", "d"), ARROWS), positional=True)
#: German, Austrian and Swiss QWERTZ: the same four letters as QWERTY (only Y and Z change places)
QWERTZ = KeyMap("qwertz", (left_hand("w", "a", "s", "d"), ARROWS), positional=True)
#: US Dvorak: the keys at QWERTY's W A S D type , a o e
DVORAK = KeyMap("dvorak", (left_hand("comma", "a", "o", "e"), ARROWS), positional=True)
#: the bundled layouts by name (``keys = "azerty"`` in a protocol, ``--keys azerty``)
LAYOUTS: dict[str, KeyMap] = {m.name: m for m in (QWERTY, AZERTY, QWERTZ, DVORAK)}


def layout(name: str) -> KeyMap:
    """A bundled layout by name; :class:`~bibr_tui.errors.KeyMapError` (one line, exit 2) for another."""
    found = LAYOUTS.get(name.strip().lower()) if isinstance(name, str) else None
    if found is None:
        raise KeyMapError(f"unknown keyboard layout {name!r} (known: {', '.join(LAYOUTS)}, or a protocol's "
                          "own [keys] table)")
    return found


def key_name(text: str) -> str:
    """A key as a protocol's table writes it (``"Z"``, ``","``, ``"comma"``, ``"up"``) → Textual's name."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"{text!r} is not a key")
    text = text.strip()
    if len(text) == 1:
        return CHARACTER_NAMES.get(text, text.lower())
    return text.lower()


def keymap_from_table(table: dict, name: str = "custom") -> KeyMap:
    """A protocol's own key map: ``left`` (and optionally ``right``, else the arrows) as tables of
    heading → key. ``ValueError`` with the reason (a key with two roles, a heading without a key, a key the
    app needs, an unknown field)."""
    unknown = set(table) - {"name", "left", "right"}
    if unknown:
        raise ValueError(f"unknown key {sorted(unknown)[0]!r} in [keys] (known: name, left, right)")
    hands = []
    for index, hand in ((LEFT_HAND, "left"), (RIGHT_HAND, "right")):
        raw = table.get(hand)
        if raw is None and hand == "right":
            hands.append(ARROWS)
            continue
        if not isinstance(raw, dict):
            raise ValueError(f"[keys] needs a {hand} table of {', '.join(HEADINGS)} = key")
        extra = set(raw) - set(HEADINGS)
        if extra:
            raise ValueError(f"[keys] {hand}: {sorted(extra)[0]!r} is not a heading ({', '.join(HEADINGS)})")
        keys = {h: key_name(raw[h]) for h in HEADINGS if h in raw}
        hands.append(Hand(index, keys, hand_text(keys) if set(keys) == set(HEADINGS) else ""))
    return KeyMap(str(table.get("name", name)), (hands[0], hands[1]))


def role_of(keymap: KeyMap, key: str, physical: str | None = None) -> tuple[int, str] | None:
    """(hand, heading) of a key press: by its physical position (``physical``: the US layout's name of
    the key, as the kitty protocol reports it) when the terminal gave one and the map is positional,
    else by the key typed."""
    if physical is not None and keymap.positional:
        return QWERTY.hand_of(physical)
    return keymap.hand_of(key)


def role_text(role: tuple[int, str] | None) -> str | None:
    """``"left.up"``: a role as the key log records it."""
    return None if role is None else f"{HAND_NAMES[role[0]]}.{role[1]}"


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


def protocol_keymap(value) -> KeyMap:
    """A protocol's ``keys``: a bundled layout's name, or its own table (``[keys]``)."""
    if isinstance(value, str):
        return layout(value)
    if isinstance(value, dict):
        return keymap_from_table(value, str(value.get("name", "custom")))
    raise ValueError(f"keys must be a layout name ({', '.join(LAYOUTS)}) or a [keys] table, not {value!r}")


def keymap_from_json(data: dict) -> KeyMap:
    """The map a session's settings keep (:meth:`KeyMap.to_json`), for a resumed session."""
    hands = tuple(Hand(i, dict(data[name]), hand_text(data[name])) for i, name in enumerate(HAND_NAMES))
    return KeyMap(str(data["name"]), hands, positional=bool(data.get("positional", False)))  # type: ignore[arg-type]
