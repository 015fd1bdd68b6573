"""What a terminal would show, frame by frame, from the updates Textual sends it (under Pilot).

Headless, Textual composes every update (a full layout or the changed chops of lines) but writes none
of it. :func:`recording` catches each update the app would have written, applies it to a grid of
``(character, style)`` — a terminal at the level of Rich segments — and counts the bytes it would
have been. A frame is the grid's text and its style runs, so two runs are compared exactly: what
the screen shows, not how it got there (the repaint may change; the picture must not).
"""

from __future__ import annotations

import gzip
import json
from contextlib import contextmanager
from pathlib import Path

from rich.segment import ControlType
from textual._compositor import CompositorUpdate

DATA = Path(__file__).resolve().parent / "data" / "frames"


class Terminal:
    """A grid of ``(character, style)`` that compositor updates are applied to."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.cells = [[(" ", "")] * width for _ in range(height)]
        #: bytes the updates would have written
        self.bytes = 0
        #: each row's two lines of :meth:`frame` as last worked out, None where a cell changed since
        self._lines: list[tuple[str, str] | None] = [None] * height

    def apply(self, update: CompositorUpdate, console) -> None:
        self.bytes += len(update.render_segments(console).encode())
        x = y = 0
        for seg in update.__rich_console__(console, console.options):
            if seg.control:
                for code in seg.control:
                    if code[0] == ControlType.CURSOR_MOVE_TO:
                        x, y = code[1], code[2]
                continue
            if seg.text == "\n":
                continue
            style = str(seg.style) if seg.style is not None else ""
            if 0 <= y < self.height:
                self._lines[y] = None
            for ch in seg.text:
                if 0 <= y < self.height and 0 <= x < self.width:
                    self.cells[y][x] = (ch, style)
                x += 1

    def frame(self) -> list[str]:
        """The screen as lines of text, each followed by its style runs (``style×count|…``). A row no
        update wrote to since the last frame is not worked out again (most of a moving frame's rows)."""
        out = []
        for y, row in enumerate(self.cells):
            lines = self._lines[y]
            if lines is None:
                lines = self._lines[y] = _row_lines(row)
            out += lines
        return out


def _row_lines(row: list[tuple[str, str]]) -> tuple[str, str]:
    """A row's text and its style runs."""
    runs: list[list] = []
    for _, style in row:
        if runs and runs[-1][0] == style:
            runs[-1][1] += 1
        else:
            runs.append([style, 1])
    return "".join(ch for ch, _ in row), "|".join(f"{s}×{n}" for s, n in runs)


@contextmanager
def recording(app, width: int, height: int):
    """Catch the updates ``app`` would write to its terminal into a :class:`Terminal`."""
    term = Terminal(width, height)

    def display(screen, renderable) -> None:
        if isinstance(renderable, CompositorUpdate):
            term.apply(renderable, app.console)

    app._display = display
    try:
        yield term
    finally:
        del app._display


def save_frames(path: Path, frames: list[list[str]], **extra) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({**extra, "frames": frames}, ensure_ascii=False, separators=(",", ":"))
    path.write_bytes(gzip.compress(text.encode(), compresslevel=9, mtime=0))


def load_frames(path: Path) -> dict:
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        return json.load(fh)
