"""The session's key map at the app's edge: which block a key press steers, and the keys in words.

The game core knows a movement key by its *role* — a hand and a heading — and names the role by its
QWERTY key (``w`` is the left hand's up, ``up`` the right hand's), as every record did before layouts
existed: a session on AZERTY records ``key: "w"`` for the left hand's up, and the character typed
(``z``) and the physical key (when the terminal reported one) beside it. This module turns a key event
into that role through the session's :class:`~bibr_tui.world.keymaps.KeyMap` (by the physical key when
the terminal reports it and the map is a bundled layout, else by the character: world/keymaps.py's
:func:`~bibr_tui.world.keymaps.role_of`) and writes the keys' words for the screens from the same map.

The map is the app's, set once per session (:func:`set_keymap`), as the language is (bibr_tui/i18n.py).
"""

from __future__ import annotations

from bibr_tui.i18n import _
from bibr_tui.world.keymaps import QWERTY, KeyMap, role_of

_active: KeyMap = QWERTY


def set_keymap(keymap: KeyMap) -> None:
    global _active
    _active = keymap


def keymap() -> KeyMap:
    return _active


def typed_key(key: str) -> str:
    """A Textual key name as a key map names it: Shift and Caps Lock dropped (``W``, ``shift+w`` → ``w``)."""
    key = key.removeprefix("shift+")
    return key.lower() if len(key) == 1 else key


def movement_of(key: str, physical: str | None = None) -> str | None:
    """The role's QWERTY key name (``w`` … ``right``) of a key press, or None when it is no movement key of
    the session's map."""
    if key.startswith(("ctrl+", "alt+", "super+", "meta+", "hyper+")):
        return None  # (the app's shortcuts, whatever key they sit on)
    role = role_of(_active, typed_key(key), physical)
    if role is None:
        return None
    hand, heading = role
    return QWERTY.hands[hand].key_for(heading)


def movement_of_event(event) -> str | None:
    """:func:`movement_of` for a Textual key event (its ``physical``, set by bibr_tui/ui/kitty.py, if any)."""
    return movement_of(event.key, getattr(event, "physical", None))


def hand_keys_text(hand: int) -> str:
    """A hand's keys in words: "W A S D", "Z Q S D", "the arrow keys" (translated)."""
    return _(_active.hands[hand].keys_text)


def keys_text(hands) -> str:
    """The keys of ``hands`` (block i on hand i in the two-block game), in words: "W A S D", "the arrow
    keys", "W A S D and the arrow keys"."""
    words = [hand_keys_text(h) for h in sorted(hands)]
    if len(words) == 2:
        return _("{left} and {right}").format(left=words[0], right=words[1])
    return " and ".join(words)


def key_details(event, role_key: str | None) -> dict[str, str]:
    """What the key log keeps of a key event besides its name: ``typed``, the key the character names,
    where it is not the role's QWERTY key that the log names (``z`` on AZERTY for ``w``), and ``physical``,
    the key's place on a US keyboard, where the terminal reported it (bibr_tui/ui/kitty.py). Empty on a
    QWERTY keyboard without physical keys: those records are as they were."""
    out = {}
    typed = typed_key(event.key)
    if role_key is not None and typed != role_key:
        out["typed"] = typed
    physical = getattr(event, "physical", None)
    if physical is not None:
        out["physical"] = physical
    return out
