"""Small widgets shared by the screens."""

from __future__ import annotations

from collections.abc import Callable

from rich.cells import cell_len
from rich.text import Text
from textual.containers import Center, Middle
from textual.geometry import Region
from textual.strip import Strip
from textual.widget import Widget
from textual.widgets import Static

from bibr_tui.ui.footer import Footer  # (Textual's, its key descriptions in the session's language)
from bibr_tui.ui.paint import Painter


class CachedLines:
    """A widget's rendered lines kept until it is marked dirty (a mixin, before the widget class).

    Textual 8.2's compositor, for any change on screen, asks every widget whose *clip* (its container's
    region; the screen's, for the screen's children) overlaps the box around all changes for its whole
    visible region, and throws away the lines that did not change. The answer comes from the widget's
    styles cache, but building it (its backgrounds from its ancestors, a crop of every line) cost more
    than the changed cells themselves: with the blocks moving, the title, the counters, the message line,
    the footer and the containers around the maze were re-rendered at every tick. Here the last answer is
    kept for the same crop, size and line filters until Textual marks the widget dirty (``_set_dirty``:
    every refresh, a new style or theme), which is when its styles cache would change too."""

    _lines_memo: tuple | None = None

    def render_lines(self, crop: Region) -> list[Strip]:
        key = (crop, self.size, tuple(self.app.get_line_filters()))  # type: ignore[attr-defined]
        memo = self._lines_memo
        if memo is not None and memo[0] == key:
            return memo[1]
        strips = super().render_lines(crop)  # type: ignore[misc]
        self._lines_memo = (key, strips)
        return strips

    def _set_dirty(self, *regions: Region) -> None:
        self._lines_memo = None
        super()._set_dirty(*regions)  # type: ignore[misc]


class HudLine(CachedLines, Widget):
    """One line of text that changes every tick. Unlike ``Static.update``, which asks for a new
    layout of the whole screen, changing it repaints just this line. Not wrapped (the screens choose
    texts that fit): Textual's word wrap was most of a repaint's cost."""

    DEFAULT_CSS = "HudLine { height: 1; width: 1fr; text-wrap: nowrap; text-overflow: clip; }"
    #: the screen's :class:`~bibr_tui.ui.paint.Painter`, if it draws a tick's changes at the tick's end
    painter: Painter | None = None

    def __init__(self, *, id: str | None = None):
        super().__init__(id=id)
        self._text = Text()

    @property
    def text(self) -> Text:
        return self._text

    def show(self, text: Text) -> None:
        """Show ``text``; repaint only the columns that changed where both texts are plain, fit and keep their
        styles (a counter or the clock ticking on: the rest of the line is not sent again)."""
        if text == self._text:
            return
        region = self._changed(self._text, text)
        self._text = text
        regions = () if region is None else (region,)
        if self.painter is not None:
            self.painter.refresh(self, *regions)
        else:
            self.refresh(*regions)

    def _changed(self, old: Text, new: Text) -> Region | None:
        """The columns (content coordinates) where ``new`` differs from ``old``, or None: the whole line (styles
        changed, a character not one cell wide, or a text wider than the line, which is cut at a word)."""
        width = self.content_size.width
        a, b = old.plain, new.plain
        if (not width or old.style != new.style or old.spans != new.spans or old.justify != new.justify
                or self.styles.text_align not in ("left", "start") or max(len(a), len(b)) > width
                or cell_len(a) != len(a) or cell_len(b) != len(b)):
            return None
        n = max(len(a), len(b))
        a, b = a.ljust(n, "\0"), b.ljust(n, "\0")  # (past a text's end: the line's background, not a space of it)
        first = next((i for i in range(n) if a[i] != b[i]), None)
        if first is None:
            return None
        last = next(i for i in range(n - 1, -1, -1) if a[i] != b[i])
        return Region(first, 0, last - first + 1, 1)

    def render(self) -> Text:
        width = self.content_size.width
        text = self._text
        if width and text.cell_len > width:  # too long: its first line as word-wrapped (as Textual wraps)
            text = text.wrap(self.app.console, width)[0]
            text.rstrip()
        return text


class CachedStatic(CachedLines, Static):
    """A :class:`~textual.widgets.Static` whose lines are kept until it changes (:class:`CachedLines`)."""


class CachedMiddle(CachedLines, Middle):
    """:class:`~textual.containers.Middle`, its lines kept (:class:`CachedLines`)."""


class CachedCenter(CachedLines, Center):
    """:class:`~textual.containers.Center`, its lines kept (:class:`CachedLines`)."""


class CachedFooter(CachedLines, Footer):
    """:class:`~textual.widgets.Footer`, its lines kept (:class:`CachedLines`)."""


def more_below(box: Widget, show: Callable[[bool], object]) -> Callable[..., None]:
    """``show(True)`` while the scrolling ``box`` has text below its view, ``show(False)`` once it has
    not: after the next refresh, as it scrolls and as its content changes (How to play and Help at 80 x
    24 end below the fold, and their scroll bar's thumb alone read as a stray glyph). Returns the
    check, for the screen's resize (after a refresh: the new size's layout)."""

    def update(*_) -> None:
        show(box.scroll_y < box.max_scroll_y - 0.5)

    box.screen.watch(box, "scroll_y", update, init=False)
    box.screen.watch(box, "virtual_size", update, init=False)
    box.call_after_refresh(update)
    return update

