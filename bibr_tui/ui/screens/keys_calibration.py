"""The key calibration screen (issue 28): the participant shows which keys their left hand would use.

Four prompts ("press the key you would use for Up with your left middle finger", then Left, Down,
Right), then a check round that asks for each heading again; a key pressed in the check that is not the
one given starts the calibration over. Dismisses with the session's key map: the four keys for the left
hand, the arrows for the right. Shown before the instructions when the protocol asks for it
(``calibrate_keys = true``, or ``"auto"`` when the layout is unknown: bibr_tui/ui/app.py).
"""

from __future__ import annotations

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.screen import Screen
from textual.widgets import Static

from bibr_tui.i18n import N_, _
from bibr_tui.ui.footer import Footer
from bibr_tui.ui.keyinput import typed_key
from bibr_tui.world.keymaps import ARROWS, LEFT_HAND, Hand, KeyMap, hand_text, key_words, reserved

#: the headings in the order they are asked, and the finger each is asked of (W A S D's)
PROMPTS = (("up", N_("Up"), N_("your left middle finger")),
           ("left", N_("Left"), N_("your left ring finger")),
           ("down", N_("Down"), N_("your left middle finger")),
           ("right", N_("Right"), N_("your left index finger")))
#: the name a calibrated map has in the session's settings
CALIBRATED = "calibrated"


def calibrated_map(keys: dict[str, str]) -> KeyMap:
    """The map of a calibration: ``keys`` (heading → key) for the left hand, the arrows for the right."""
    return KeyMap(CALIBRATED, (Hand(LEFT_HAND, dict(keys), hand_text(keys)), ARROWS))


class KeyCalibrationScreen(Screen[KeyMap]):
    """Asks for the left hand's four keys, then checks them (module docstring)."""

    #: every rule its nodes need is in app.tcss: pushing it does not add screens.tcss (BibrApp.push_screen)
    APP_CSS_ONLY = True
    DEFAULT_CSS = """
    #calibration { padding: 1 2; }
    #calibration-prompt { margin-top: 1; }
    #calibration-keys { margin-top: 1; }
    """

    def __init__(self) -> None:
        super().__init__()
        self.keys: dict[str, str] = {}
        #: "ask" (the four prompts) or "check" (each heading again)
        self.stage = "ask"
        self.step = 0
        self.note = ""

    def compose(self) -> ComposeResult:
        with Vertical(id="calibration"):
            yield Static(Text(_("Your keys"), style="bold"), classes="heading")
            yield Static(Text(_("The left block is steered with four keys under your left hand. Show us which "
                                "ones you would use: press each key when asked. The right block is steered with "
                                "the arrow keys.")), classes="para")
            yield Static(id="calibration-prompt")
            yield Static(id="calibration-note")
            yield Static(id="calibration-keys")
        yield Footer()

    def on_mount(self) -> None:
        self._show()

    def _show(self) -> None:
        heading, word, finger = PROMPTS[self.step]
        if self.stage == "ask":
            prompt = _("Press the key you would use for {heading} with {finger}.").format(
                heading=_(word), finger=_(finger))
        else:
            prompt = _("Check: press the key for {heading} again.").format(heading=_(word))
        self.query_one("#calibration-prompt", Static).update(Text(prompt, style="bold"))
        self.query_one("#calibration-note", Static).update(Text(self.note, style="italic"))
        chosen = "   ".join(_("{heading}: {key}").format(heading=_(w), key=key_words(self.keys[h]))
                               for h, w, _f in PROMPTS if h in self.keys)
        self.query_one("#calibration-keys", Static).update(Text(chosen, style="dim"))

    def on_key(self, event: events.Key) -> None:
        if event.key.startswith(("ctrl+", "alt+")):
            return  # the app's (Ctrl+Q quits)
        event.stop()
        event.prevent_default()
        self.press(typed_key(event.key))

    def press(self, key: str) -> None:
        """One key press: an answer to the prompt on screen."""
        heading, word, _finger = PROMPTS[self.step]
        if self.stage == "ask":
            if reserved(key) or key in ARROWS.keys.values():
                self.note = _("{key} is needed for something else; please choose another key.").format(
                    key=key_words(key))
            elif key in self.keys.values():
                self.note = _("{key} is already used; please choose another key.").format(key=key_words(key))
            else:
                self.keys[heading], self.note = key, ""
                self._next()
        elif key == self.keys[heading]:
            self.note = ""
            self._next()
        else:
            self.keys, self.stage, self.step = {}, "ask", 0
            self.note = _("That was not the key you chose for {heading}; let us start again.").format(
                heading=_(word))
        if self.is_attached and self.stage != "done":
            self._show()

    def _next(self) -> None:
        self.step += 1
        if self.step < len(PROMPTS):
            return
        if self.stage == "ask":
            self.stage, self.step = "check", 0
            return
        self.stage = "done"
        self.dismiss(calibrated_map(self.keys))
