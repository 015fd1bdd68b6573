"""Textual's footer with its key descriptions in the session's language (bibr_tui/i18n.py).

A binding's description ("Pause", "Quit") is written once, in English, where the screen's ``BINDINGS``
are (marked ``N_`` for extraction); this footer translates each one as it shows it.
"""

from __future__ import annotations

from textual.widgets import Footer as TextualFooter
from textual.widgets._footer import FooterKey

from bibr_tui.i18n import _


class Footer(TextualFooter):
    def compose(self):
        for widget in super().compose():
            if isinstance(widget, FooterKey) and widget.description:
                widget.description = _(widget.description)
            yield widget
