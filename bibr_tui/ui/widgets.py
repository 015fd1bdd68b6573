"""Small widgets shared by the screens."""

from __future__ import annotations

from rich.text import Text
from textual.widget import Widget


class HudLine(Widget):
    """One line of text that changes every tick. Unlike ``Static.update``, which asks for a new
    layout of the whole screen, changing it repaints just this line."""

    DEFAULT_CSS = "HudLine { height: 1; width: 1fr; }"

    def __init__(self, *, id: str | None = None):
        super().__init__(id=id)
        self._text = Text()

    @property
    def text(self) -> Text:
        return self._text

    def show(self, text: Text) -> None:
        if text != self._text:
            self._text = text
            self.refresh()

    def render(self) -> Text:
        return self._text
