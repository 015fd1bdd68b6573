"""The bytes the game screen writes (bibr_tui/ui/paint.py) paint what Textual's own would: a terminal emulator
(pyte) fed each update of a recorded demonstration both ways shows the same characters in the same colours
and attributes after every update, from fewer bytes. And the pen alone: strips of mixed styles written as
changes of the SGR state look as Textual writes them, in each colour system.
"""

from __future__ import annotations

import json
import random

import pyte
import pytest
from rich.color import ColorSystem
from rich.console import Console
from rich.segment import Segment
from rich.style import Style
from textual._compositor import ChopsUpdate
from textual.strip import Strip

from bibr_tui.study.protocol import play
from bibr_tui.ui.paint import Painter, SpanUpdate, _Pen
from helpers import make_app
from screen_frames import DATA, recording
from ui_driver import game_screen, press

KEYS = DATA / "joint_symmetric_keys.json"


def _screen(width: int, height: int) -> tuple[pyte.Screen, pyte.Stream]:
    screen = pyte.Screen(width, height)
    return screen, pyte.Stream(screen)


def _cells(screen: pyte.Screen) -> list[list[tuple]]:
    return [[tuple(screen.buffer[y][x]) for x in range(screen.columns)] for y in range(screen.lines)]


async def _updates(tmp_path, size: tuple[int, int], ticks: int) -> list:
    """The compositor updates the game screen gives its terminal in the first ``ticks`` ticks of the first
    recorded demonstration (and everything before: the first full frame)."""
    keys = {int(k): v for k, v in json.loads(KEYS.read_text())[0].items()}
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1),
                   data_dir=tmp_path, seed=5, participant="bytes", condition="joint", skip_welcome=True)
    updates: list = []
    async with app.run_test(size=size) as pilot:
        app._display = lambda screen, update: updates.append(update) if update is not None else None
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        for k in range(ticks):
            if k in keys:
                await press(pilot, app, keys[k])
            app.advance(1)
            await pilot.pause()
        assert screen.live is not None and screen.live.started
        console = app.console
    return [(u, console) for u in updates]


# 160x48 is slow (docs/testing.md, "Markers"): 80x24 holds the same rule in the README's line
@pytest.mark.parametrize("size", [pytest.param((80, 24), id="80x24"),
                                  pytest.param((160, 48), id="160x48", marks=pytest.mark.slow)])
async def test_the_written_updates_paint_what_textuals_would(tmp_path, size):
    updates = await _updates(tmp_path, size, ticks=120)
    spans = [u for u, _ in updates if isinstance(u, SpanUpdate)]
    assert len(spans) > 60, "the blocks moved: partial updates"
    ours, stream = _screen(*size)
    theirs, their_stream = _screen(*size)
    sent = textual_sent = 0
    for update, console in updates:
        data = update.render_segments(console)
        # Textual's own rendering of the same chops and spans
        own = ChopsUpdate(update.chops, update.spans, update.chop_ends).render_segments(console) \
            if isinstance(update, SpanUpdate) else data
        stream.feed(data)
        their_stream.feed(own)
        if isinstance(update, SpanUpdate):
            sent += len(data.encode())
            textual_sent += len(own.encode())
        assert _cells(ours) == _cells(theirs)
    assert sent < 0.8 * textual_sent, (sent, textual_sent)


def styles() -> list:
    """Fresh styles (Textual keeps a style's SGR codes on the style itself, for the first colour system it met)."""
    return [None, Style(), Style(bold=True), Style(color="red"), Style(bgcolor="#1e1e1e"),
            Style(color="#3d8bff", bgcolor="#1e1e1e"), Style(color="#3d8bff", bgcolor="#1e1e1e", reverse=True),
            Style(color="#ffd21f", bgcolor="#1e1e1e", bold=True), Style(bold=True, italic=True, underline=True),
            Style(dim=True, strike=True), Style(color="bright_magenta", bgcolor="default"),
            Style(color="color(208)", bgcolor="grey23", reverse=True), Style(link="https://example.org")]


@pytest.mark.parametrize("system", [ColorSystem.TRUECOLOR, ColorSystem.EIGHT_BIT, ColorSystem.STANDARD])
def test_the_pen_writes_styles_as_textual_would(system):
    console = Console(color_system={ColorSystem.TRUECOLOR: "truecolor", ColorSystem.EIGHT_BIT: "256",
                                    ColorSystem.STANDARD: "standard"}[system], width=40)
    rng = random.Random(7)
    palette = styles()
    for _trial in range(60):
        strips = [Strip([Segment("▌█▓ab"[rng.randrange(5)] * rng.randint(0, 4), rng.choice(palette))
                         for _ in range(rng.randint(1, 8))]) for _ in range(3)]
        written: list[str] = []
        pen = _Pen(system, written.append)
        own = []
        for y, strip in enumerate(strips):
            written.append(f"\x1b[{y + 1};1H")
            pen.write(strip)
            own.append(f"\x1b[{y + 1};1H" + strip.render(console))
        pen.reset()
        ours, stream = _screen(40, 3)
        theirs, their_stream = _screen(40, 3)
        stream.feed("".join(written) + "x")  # (a character after the update: it is written reset)
        their_stream.feed("".join(own) + "x")
        assert _cells(ours) == _cells(theirs)


async def _frames(tmp_path, ticks: int) -> list[list[str]]:
    """The screen after each of the first ``ticks`` ticks of the first recorded demonstration, at 80x24."""
    keys = {int(k): v for k, v in json.loads(KEYS.read_text())[0].items()}
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1),
                   data_dir=tmp_path, seed=5, participant="painter", condition="joint", skip_welcome=True)
    frames = []
    async with app.run_test(size=(80, 24)) as pilot:
        with recording(app, 80, 24) as term:
            await pilot.pause()
            await pilot.press("enter", "enter")
            await pilot.pause()
            for k in range(ticks):
                if k in keys:
                    await press(pilot, app, keys[k])
                app.advance(1)
                await pilot.pause()
                frames.append(term.frame())
    return frames


async def test_a_tick_the_screen_cannot_draw_at_once_is_drawn_the_usual_way_alike(tmp_path, monkeypatch):
    """The painter's two ways (drawn at the tick's end; handed to Textual's refresh when the screen cannot
    draw then: another screen on top, a layout pending) give the same frames."""
    direct = await _frames(tmp_path / "direct", ticks=60)
    monkeypatch.setattr(Painter, "_can_draw", lambda self: False)
    usual = await _frames(tmp_path / "usual", ticks=60)
    assert len(direct) == len(usual) == 60
    assert direct == usual
    assert len({tuple(f) for f in direct}) > 20, "the blocks moved"
