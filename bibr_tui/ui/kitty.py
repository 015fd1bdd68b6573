"""Physical keys from terminals that speak the kitty keyboard protocol.

Textual 8.2's Linux driver pushes the protocol's flags 1 | 8 | 16 (disambiguate, every key as an escape
code, the text it types) and parses ``CSI code ; modifiers ; text u``. It does not ask for flag 4, "report
alternate keys", which adds the *base-layout key* — the key at that place on a US PC-101 keyboard — as
``CSI code:shifted:base``; and its parser reads the code with ``int()``, which a ``:`` field would make
fail. So a participant's key is known only by the character it types: ``z`` at the place of QWERTY's W on
an AZERTY keyboard.

:class:`KittyDriver` sets the flags to 1 | 4 | 8 | 16 (``CSI = 29 ; 1 u`` — *set*, not push: Textual's own
``CSI < u`` on leaving pops the one entry it pushed) and asks the terminal which flags it holds
(``CSI ? u``), then for its device attributes (``CSI c``, which every terminal answers, after the answers
to what came before it: a terminal that answers it but not ``CSI ? u`` does not speak the protocol, so
the app knows at once, without waiting on a silence). :class:`KittyParser` reads both answers (``CSI ?
flags u``, ``CSI ? … c``) and every key with its alternates:
the key event is Textual's own, with one more attribute, ``physical``: the base-layout key's Textual name
(``"w"``), or the key's own when the terminal holds flag 4 and sent no base key (a terminal leaves it out
when it is the key itself). A terminal that does not speak the protocol answers nothing and its keys
carry no ``physical``: the app reads them by the character, through the session's key map
(:mod:`bibr_tui.ui.keyinput`). docs/app.md says which terminals report the base-layout key.
"""

from __future__ import annotations

import os
import re
import selectors
from codecs import getincrementaldecoder
from typing import Final

from textual import constants, events
from textual._loop import loop_last
from textual._parser import ParseError
from textual._xterm_parser import XTermParser, _re_extended_key
from textual.drivers.linux_driver import (
    KITTY_DISAMBIGUATE_ESCAPE_CODES,
    KITTY_REPORT_ALL_KEYS,
    KITTY_REPORT_ALTERNATE_KEYS,
    KITTY_REPORT_ASSOCIATED_TEXT,
    LinuxDriver,
)
from textual.keys import _character_to_key
from textual.message import Message

#: Textual's flags and "report alternate keys"
KITTY_FLAGS: Final = (KITTY_DISAMBIGUATE_ESCAPE_CODES | KITTY_REPORT_ALTERNATE_KEYS | KITTY_REPORT_ALL_KEYS
                      | KITTY_REPORT_ASSOCIATED_TEXT)
#: set the flags of the stack's top (mode 1: exactly these), ask which the terminal holds, then its device
#: attributes (answered after the flags by a terminal that speaks the protocol, alone by one that does not)
REQUEST: Final = f"\x1b[={KITTY_FLAGS};1u\x1b[?u\x1b[c"
_re_flags_reply: Final = re.compile(r"\x1b\[\?(\d+)u")
_re_device_attributes: Final = re.compile(r"\x1b\[\?[\d;]*c")


class KittyFlagsReply(events.Key):
    """The terminal's answer to ``CSI ? u``: the flags it holds, or (``flags`` None) its answer to ``CSI c``,
    which ends its answers (a key event only to pass the parser's key path; :class:`KittyDriver` turns it
    into :class:`KeyboardReport` and never lets it reach a screen)."""

    def __init__(self, flags: int | None) -> None:
        super().__init__("kitty_flags_reply", None)
        self.flags = flags


class KeyboardReport(Message):
    """Posted to the app: the terminal holds kitty flags ``flags`` (``physical``: it reports base-layout keys),
    or (``flags`` None) it has answered all it was asked: flags not reported by now never will be."""

    def __init__(self, flags: int | None) -> None:
        super().__init__()
        self.flags = flags

    @property
    def physical(self) -> bool:
        return self.flags is not None and bool(self.flags & KITTY_REPORT_ALTERNATE_KEYS)


def split_alternates(sequence: str) -> tuple[str, int | None, bool] | None:
    """``CSI code:shifted:base ; … u`` → (the sequence without the alternates, the base-layout code — None
    when there is none, 0 when it is no key's —, whether it had alternates); None when ``sequence`` is not a
    kitty key."""
    match = _re_extended_key.fullmatch(sequence)
    if match is None:
        return None
    codes, end = match.groups(default="")
    first, sep, rest = codes.partition(";")
    code, *alternates = first.split(":")
    base = int(alternates[1]) if len(alternates) > 1 and alternates[1].isdecimal() else None
    if base is not None and not 0x20 < base <= 0x10FFFF:  # a code no key has: 0, no place
        base = 0
    return f"\x1b[{code}{sep}{rest}{end}", base, bool(alternates)


class KittyParser(XTermParser):
    """Textual's parser, plus kitty's alternate keys and the flags reply (module docstring)."""

    def __init__(self, debug: bool = False) -> None:
        super().__init__(debug)
        #: the terminal said it holds flag 4: a key without a base-layout key is at its own place
        self.reports_base_keys = False

    def _sequence_to_key_events(self, sequence: str, alt: bool = False):
        if (reply := _re_flags_reply.fullmatch(sequence)) is not None:
            flags = int(reply.group(1))
            self.reports_base_keys = bool(flags & KITTY_REPORT_ALTERNATE_KEYS)
            yield KittyFlagsReply(flags)
            return
        if _re_device_attributes.fullmatch(sequence) is not None:
            yield KittyFlagsReply(None)
            return
        split = None if constants.DISABLE_KITTY_KEY else split_alternates(sequence)
        if split is None or not (split[2] or self.reports_base_keys):
            yield from super()._sequence_to_key_events(sequence, alt)
            return
        plain, base, _ = split
        for key in super()._sequence_to_key_events(plain, alt):
            key = key.copy()
            if base:
                key.physical = _character_to_key(chr(base))  # type: ignore[attr-defined]
            elif base is None and plain.endswith("u") and not key.key.startswith(("ctrl+", "alt+")):
                # (flag 4 held, no base key sent: the key is at its own place)
                name = key.key.removeprefix("shift+")
                key.physical = name.lower() if len(name) == 1 else name  # type: ignore[attr-defined]
            yield key


def for_app(message: Message) -> Message:
    """What the driver posts to the app for a message of the parser: the flags reply as a
    :class:`KeyboardReport`, anything else as it is."""
    return KeyboardReport(message.flags) if isinstance(message, KittyFlagsReply) else message


class KittyDriver(LinuxDriver):
    """Textual's Linux driver, asking for the base-layout key and parsing it (module docstring)."""

    def start_application_mode(self) -> None:
        super().start_application_mode()
        if not constants.DISABLE_KITTY_KEY:
            self.write(REQUEST)
            self.flush()

    def process_message(self, message: Message) -> None:
        super().process_message(for_app(message))

    def run_input_thread(self) -> None:
        """Textual 8.2's ``LinuxDriver.run_input_thread`` with :class:`KittyParser` for its parser
        (tests/app/test_kitty.py checks the original is unchanged)."""
        selector = selectors.SelectSelector()
        selector.register(self.fileno, selectors.EVENT_READ)
        fileno = self.fileno
        EVENT_READ = selectors.EVENT_READ
        parser = KittyParser(self._debug)
        feed = parser.feed
        tick = parser.tick
        decode = getincrementaldecoder("utf-8")().decode
        read = os.read

        def process_selector_events(selector_events, final: bool = False) -> None:
            for last, (_selector_key, mask) in loop_last(selector_events):
                if mask & EVENT_READ:
                    unicode_data = decode(read(fileno, 1024 * 4), final=final and last)
                    if not unicode_data:
                        break
                    for event in feed(unicode_data):
                        self.process_message(event)
            for event in tick():
                self.process_message(event)

        try:
            while not self.exit_event.is_set():
                process_selector_events(selector.select(0.1))
            selector.unregister(self.fileno)
            process_selector_events(selector.select(0.1), final=True)
        finally:
            selector.close()
            try:
                for _event in feed(""):
                    pass
            except (EOFError, ParseError):
                pass


def asks_terminal(driver: object) -> bool:
    """The app's driver asked the terminal for its kitty flags (:class:`KittyDriver`, the protocol not
    turned off by ``TEXTUAL_DISABLE_KITTY_KEY``): a :class:`KeyboardReport` will come."""
    return isinstance(driver, KittyDriver) and not constants.DISABLE_KITTY_KEY


def driver_class(default: type) -> type:
    """The driver for the app: :class:`KittyDriver` where Textual would use its Linux driver (a terminal on
    Linux or macOS), else Textual's (Windows, the web, a driver named by ``TEXTUAL_DRIVER``)."""
    return KittyDriver if default is LinuxDriver else default
