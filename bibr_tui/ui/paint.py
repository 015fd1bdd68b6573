"""Screen updates that send the changed characters only (Textual 8.2's compositor, one update class replaced).

Textual sends a partial update as *spans* (a line's changed columns ``x1 … x2``) of *chops* (the parts
of a line between widget edges). For a chop that a span covers only partly, Textual 8.2
(``ChopsUpdate.render_segments``) writes the chop from its start up to the span's end: a move of a block's
right edge re-sent everything left of it in the same widget. :class:`SpanUpdate` writes from the span's
start instead (the cursor moved there), the same characters in the same styles: the terminal shows
the same picture, from fewer bytes and no splitting of the maze into narrow widgets. Where the
characters before the span's start are not all one cell wide (a double-width or combining character
could be cut), it writes from the chop's start as Textual does. A chop that starts where the span ends
is left out (Textual wrote an empty update there: a cursor move).

Styles are written as changes (:class:`_Pen`): Textual writes every segment as its full SGR sequence and a
reset (``ESC[0m``), so a block's edge, its fill and the floor after it each re-sent the background. Here a
segment sends only what differs from the one before it (a new foreground: ``ESC[38;2;r;g;bm``; an
attribute switched on); where an attribute goes off, a reset and the segment's whole sequence, as one
``ESC[0;…m``. The update ends reset, as Textual's do. A segment with a link is written as Textual writes it.

The characters left of a span's start are not re-sent: they are outside every changed region, and
Textual's own partial updates rely on that (the rest of the line is not re-sent either).

:func:`send_changes_only` installs it on a screen (the game screen's). Textual's private names used here
(``textual._compositor``, ``Screen._compositor``, a Rich style's ``_color``, ``_bgcolor``, ``_attributes``) are
exercised by ``tests/app/test_frames_bytes.py`` (Textual is pinned below 8.3).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from functools import lru_cache

from rich.cells import cell_len
from rich.color import ColorSystem
from rich.console import Console, ConsoleOptions
from rich.control import Control
from rich.segment import Segment
from rich.style import Style
from textual._compositor import ChopsUpdate, Compositor
from textual.geometry import Region
from textual.screen import Screen
from textual.strip import SGR_STYLES, Strip

#: the terminal's state after a reset: (attribute bits, foreground codes, background codes)
RESET = (0, None, None)


def _single_width_to(strip: Strip, offset: int) -> bool:
    """Every character of ``strip`` up to the segment holding column ``offset`` is one cell wide, so the
    strip can be cut at ``offset`` without splitting a character."""
    x = 0
    for segment in strip:
        text = segment.text
        width = cell_len(text)
        if width != len(text):
            return False
        x += width
        if x > offset:
            return True
    return True


@lru_cache(maxsize=4096)
def _sgr(style: Style | None, color_system: ColorSystem) -> tuple[int, str | None, str | None, bool]:
    """A style's SGR parts as Textual writes them (``Strip.render_ansi``): its attribute bits (one SGR code
    each, :data:`textual.strip.SGR_STYLES`), its foreground's and background's codes, and whether it links."""
    if style is None:
        return 0, None, None, False
    fg = style._color
    bg = style._bgcolor
    return (style._attributes & style._set_attributes,
            ";".join(fg.downgrade(color_system).get_ansi_codes()) if fg is not None else None,
            ";".join(bg.downgrade(color_system).get_ansi_codes(False)) if bg is not None else None,
            bool(style._link))


class _Pen:
    """Writes segments as changes of the terminal's SGR state (see the module docstring)."""

    def __init__(self, color_system: ColorSystem, append) -> None:
        self.color_system = color_system
        self.append = append
        self.state: tuple[int, str | None, str | None] = RESET

    def write(self, strip: Strip) -> None:
        append = self.append
        for text, style, control in strip:
            if control is not None:
                append(text)
                continue
            if not text:
                continue
            attrs, fg, bg, link = _sgr(style, self.color_system)
            if link:  # (as Textual writes it: its own sequence, reset after it)
                self.reset()
                append(Strip.render_style(style, text, self.color_system))  # type: ignore[arg-type]
                continue
            on, was_fg, was_bg = self.state
            if on & ~attrs:  # an attribute goes off: reset, then the whole style
                codes = Strip.render_ansi(style, self.color_system) if style is not None else ""
                append(f"\x1b[0;{codes}m" if codes else "\x1b[0m")
            else:
                new = attrs & ~on
                parts = [SGR_STYLES[bit] for bit in range(new.bit_length()) if new & (1 << bit)]
                if fg != was_fg:
                    parts.append(fg if fg is not None else "39")
                if bg != was_bg:
                    parts.append(bg if bg is not None else "49")
                if parts:
                    append(f"\x1b[{';'.join(parts)}m")
            self.state = (attrs, fg, bg)
            append(text)

    def reset(self) -> None:
        if self.state != RESET:
            self.append("\x1b[0m")
            self.state = RESET


class SpanUpdate(ChopsUpdate):
    """A partial update that writes each span from its own start (see the module docstring)."""

    def _pieces(self) -> Iterator[tuple[int, int, Strip | None]]:
        """``(x, y, strip)`` to write at ``(x, y)``, in order; ``strip`` None ends a line (a span's end)."""
        chops = self.chops
        chop_ends = self.chop_ends
        for y, x1, x2 in self.spans:
            for end, (x, strip) in zip(chop_ends[y], chops[y].items()):
                if strip is None or x >= x2 or end <= x1:
                    continue
                if x1 <= x and end <= x2:
                    yield x, y, strip
                    continue
                start = x1 if x1 > x and _single_width_to(strip, x1 - x) else x
                yield start, y, strip.crop(start - x, min(end, x2) - x)
            yield 0, y, None

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> Iterator[Segment]:
        move_to = Control.move_to
        new_line = Segment.line()
        last_y = self.spans[-1][0]
        for x, y, strip in self._pieces():
            if strip is None:
                if y != last_y:
                    yield new_line
                continue
            yield move_to(x, y).segment
            yield from strip

    def render_segments(self, console: Console) -> str:
        move_to = Control.move_to
        last_y = self.spans[-1][0]
        sequences: list[str] = []
        append = sequences.append
        pen = _Pen(console._color_system or ColorSystem.TRUECOLOR, append)
        for x, y, strip in self._pieces():
            if strip is None:
                if y != last_y:
                    append("\n")
                continue
            append(move_to(x, y).segment.text)
            pen.write(strip)
        pen.reset()
        return "".join(sequences)


class SpanCompositor(Compositor):
    """Textual's compositor, its partial updates :class:`SpanUpdate`, and a widget rendered for an update only
    where it shows inside the update's box.

    Textual 8.2 (``Compositor._get_renders``) renders every widget whose *clip* (its container's region)
    overlaps the box around the changes: with a block moving, the HUD's lines, the message line and the
    footer (the screen's children: the screen is their clip) were rendered at every frame, to be thrown
    away. Here a widget whose visible part (its region within its clip) is outside the box is left out:
    it has no character in the box, and a span update writes no chop outside its spans. And once a widget
    whose visible part holds the whole box is rendered, the widgets behind it are not (the screen and the
    containers under the maze, for a move): the compositor paints front to back, the first strip of a
    chop wins, and every chop inside the box is that widget's.
    """

    def _get_renders(self, crop: Region | None = None) -> Iterable[tuple[Region, Region, list[Strip]]]:
        intersection = Region.intersection
        for widget, (region, clip) in self.visible_widgets.items():  # (front to back)
            x, y, width, height = visible = intersection(region, clip)
            if not (width and height) or (crop is not None and not crop.overlaps(visible)):
                continue
            yield region, clip, widget.render_lines(Region(x - region.x, y - region.y, width, height))
            if crop is not None and visible.contains_region(crop):
                return

    def render_partial_update(self) -> ChopsUpdate | None:
        update = super().render_partial_update()
        if update is None:
            return None
        return SpanUpdate(update.chops, update.spans, update.chop_ends)


def send_changes_only(screen: Screen) -> None:
    """Give ``screen`` (before it is mounted) a :class:`SpanCompositor`."""
    screen._compositor = SpanCompositor()


class Painter:
    """Draws what changed during a tick at the end of the tick: one compositor update, at once.

    Textual repaints a refreshed widget through its message queues: the widget's queue gets a prompt,
    its idle handler posts an update to the screen, the screen's idle handler wakes its update timer,
    and the timer draws, up to a frame later (1/60 s). At 50 ticks a second that traffic cost about as
    much as drawing. Inside :meth:`tick`, widgets that have the painter (the maze, the HUD's lines) mark
    their regions dirty as :meth:`Widget.refresh` does but post nothing, and at the end the screen draws
    them as its update timer would (``Screen._on_timer_update``, Textual 8.2). When the screen cannot
    draw now (not the current screen, a layout or a whole repaint pending, the app batching updates),
    the widgets go the usual way (their idle handlers post the updates)."""

    def __init__(self, screen: Screen):
        self.screen = screen
        self.active = False
        self._pending: list = []

    def refresh(self, widget, *regions) -> None:
        """``widget.refresh(*regions)``; inside :meth:`tick`, deferred to the tick's end."""
        if not self.active or not widget.is_mounted:
            widget.refresh(*regions)
            return
        # Widget.refresh (Textual 8.2) for a repaint, less its prompt to the widget's queue
        widget._layout_cache.clear()
        widget._set_dirty(*regions)
        widget.clear_cached_dimensions()
        widget._rich_style_cache.clear()
        widget._repaint_required = True
        self._pending.append(widget)

    @contextmanager
    def tick(self) -> Iterator[None]:
        self.active = True
        try:
            yield
        finally:
            self.active = False
            self.paint()

    def paint(self) -> None:
        widgets = [w for w in dict.fromkeys(self._pending) if w._repaint_required]
        self._pending.clear()
        if not widgets:
            return
        if not self._can_draw():
            for widget in widgets:
                widget.check_idle()  # (its idle handler posts the update, as after Widget.refresh)
            return
        screen = self.screen
        for widget in widgets:
            widget._repaint_required = False
        screen._dirty_widgets.update(widgets)
        screen._compositor.update_widgets(screen._dirty_widgets)
        screen._compositor_refresh()

    def _can_draw(self) -> bool:
        """The screen can draw now: it is the current one, the app is not batching updates, and no layout,
        scroll, whole repaint or recompose is pending (those go through the screen's update timer)."""
        screen = self.screen
        return bool(screen.is_current and not screen.app._batch_count and not (
            screen._layout_required or screen._scroll_required or screen._repaint_required
            or screen._recompose_required))
