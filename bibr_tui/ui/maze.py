"""The maze, drawn with Textual's line API at sub-character precision.

Each map cell is ``cw × ch`` terminal cells (integers, chosen by :meth:`MazeView.fit`
from the space there is: the largest that fits, with ``ch ≤ cw ≤ 4·ch``). A block is
the rectangle :meth:`World.rect` gives, in world units (pixels, or cells for the
cells model), mapped onto the terminal grid and drawn with eighth-block characters:

* a character the block covers completely is its *fill*: ``█`` (left block, A), ``▓`` (right
  block, B), ``▚`` (C) or ``╋`` (D) (:mod:`bibr_tui.world.blocks`);
* a character it covers over its whole height but only the left part of its width
  is a left eighth ``▏▎▍▌▋▊▉`` in the block's colour; only the right part: the
  complementary left eighth in ``reverse`` (the colours swap, so the floor is drawn
  by the glyph and the block by the background). Likewise vertically with the lower
  eighths ``▁▂▃▄▅▆▇`` (top part covered: reversed). ``reverse`` also works in the
  16-colour theme, where the floor is the terminal's default background;
* a character covered partly in both directions (a corner) gets whichever of blank,
  horizontal eighth, vertical eighth or fill has the smallest area error — except that
  a horizontal eighth counts double when the block has no fully covered line: it is a
  full-height bar, and at 2 lines per cell (80×24), where a block 1.2 lines tall mostly
  has only partial lines, bars at its ends would stick out above and below it (an
  "H"). There the block stays a rectangle whose sides snap to whole columns and whose
  top and bottom move in eighths;
* where two blocks touch one character, the larger coverage wins (of equals, the lower block).

At 80×24 a cell is 8 × 2 characters: 2 px is 1.07 eighths of a line, so every vertical
2-px move changes the picture; horizontally 2 px is 0.53 of a column, and with the
sides snapping to columns (above) at least every second horizontal move changes it.
From 3 lines a cell on, blocks have fully covered lines and their sides move in
eighths too (2 px = 4.3 eighths of a column at 16 × 5): every move changes the picture.

Glyphs read without colour: the left block is solid (``█``), the right one shaded
(``▓``), C checkered (``▚``), D crossed (``╋``). When a block other than the left one has no fully
covered character (at 2 or 3 lines per cell
it is only 1.2–1.8 lines tall, so mostly straddles two lines), the line it covers most
is drawn ``▓`` across its fully covered columns, so it is always told apart by its
shading; its other edges keep their eighths. Goals are outlines of their cell: the left
goal square (``┌┐└┘─│``), the right goal rounded (``╭╮╰╯``), C's double (``╔╗╚╝``), D's heavy (``┏┓┗┛``). Walls are hatched (``╱``, as
walls are in an architect's section) on a grey background: a text capture of the screen shows the
maze, and without colour (``NO_COLOR``, where Textual turns every colour into its grey, or drops
colour altogether in the 16-colour theme) a wall is told from the solid left block by its hatching;
there the left block is drawn in the foreground colour (its blue's grey is the walls' grey). A thin frame (``▁ ▔ ▕ ▏``) marks the map's edge where there is room.
Rollout trails shade the characters the block passed (their centres inside its
rectangle), light to dark ``░ ▒ ▓`` from early to late, as in Fig. 1; they are kept
as world-unit rectangles, so a rescale redraws them.

Repainting: the picture is kept as one list of ``(glyph, style key)`` per terminal
line. A move recomputes only the characters under the blocks' old and new rectangles,
compares them with what is shown, and refreshes the Regions of the characters that
changed (one region per run of changes on a line, one refresh per move); a line becomes a
cached Strip, which the widget hands to Textual's compositor itself (:meth:`MazeView.render_lines`).

On the game screen a tick's changes are drawn at the tick's end (:class:`~bibr_tui.ui.paint.Painter`)
and a partial update sends only the changed characters (:mod:`bibr_tui.ui.paint`):
Textual 8.2 alone writes a changed span from the start of the widget's part of the line, which is
why the maze was once drawn by a row of narrow tiles. The floor's style carries no foreground
colour, which keeps its escape codes short.
"""

from __future__ import annotations

from collections.abc import Iterable

from rich.segment import Segment
from rich.style import Style
from textual.color import Color
from textual.geometry import Region, Size
from textual.strip import Strip
from textual.widget import Widget

from bibr_tui.ui.paint import Painter
from bibr_tui.world.blocks import BLOCKS
from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import Position, Positions, World, as_world

#: ``LEFT[k]``: the left k eighths of a character; ``LOWER[k]``: the lower k eighths.
LEFT = " ▏▎▍▌▋▊▉█"
LOWER = " ▁▂▃▄▅▆▇█"
FILL = tuple(block.glyph for block in BLOCKS)
#: the glyph of a wall character (hatching, drawn in the wall's foreground on its background)
WALL = "╱"
TRAIL_SHADES = ("░", "▒", "▓")
#: The smallest cell (columns, lines) per motion model: below it a pixel block is under one
#: line tall and the two blocks cannot be told apart by their glyphs.
MIN_CELL = {"pixels": (4, 2), "cells": (2, 1)}
#: A cell is at most this many times as wide (in columns) as it is tall (in lines).
MAX_ASPECT = 4
#: Changed characters of a line closer than this many unchanged ones are one region: a second region costs
#: a cursor move and its styles' escape codes (about 45 bytes), an unchanged character 1-3 bytes.
GAP = 4
#: At most this many blocks' glyphs are kept (:meth:`MazeView._block`); then the cache starts again.
BLOCK_CACHE = 8192

Char = tuple[int, int]  # (x, y) of a terminal cell inside the map area
Glyph = tuple[str, str, int]  # (text, style key, covered area)


def choose_cell(map_w: int, map_h: int, width: int, height: int, minimum: tuple[int, int]) -> tuple[int, int] | None:
    """The cell size ``(cw, ch)`` for a ``map_w × map_h`` map in ``width × height`` terminal cells:
    the roughly square-looking one (``min(cw, 2·ch)``, a character being about twice as tall as
    wide) that is largest, then the one that fills most; ``ch ≤ cw ≤ MAX_ASPECT·ch``.
    ``None`` if not even ``minimum`` fits."""
    best = None
    best_key = None
    min_cw, min_ch = minimum
    for ch in range(min_ch, height // map_h + 1):
        for cw in range(max(ch, min_cw), min(MAX_ASPECT * ch, width // map_w) + 1):
            key = (min(cw, 2 * ch), cw * ch, -abs(cw - 2 * ch))
            if best_key is None or key > best_key:
                best, best_key = (cw, ch), key
    return best


def _eighths(length: int, unit: int) -> int:
    """``round(8 · length / unit)`` in integers (halves round up)."""
    return (16 * length + unit) // (2 * unit)


def _span(lo: int, hi: int, unit: int) -> tuple[int, int]:
    """The characters ``[first, last]`` that ``[lo, hi)`` touches (units of ``unit`` per character)."""
    return lo // unit, (hi - 1) // unit


def _coverage(lo: int, hi: int, u: int) -> list[tuple[int, int, int]]:
    """Per character that ``[lo, hi)`` touches: (index, covered length, side) — side 0 full, 1 the
    low part (left / top) covered, 2 the high part (right / bottom), 3 the middle."""
    first, last = _span(lo, hi, u)
    out = []
    for c in range(first, last + 1):
        a, b = max(lo, c * u), min(hi, (c + 1) * u)
        side = 0 if (a == c * u and b == (c + 1) * u) else 1 if a == c * u else 2 if b == (c + 1) * u else 3
        out.append((c, b - a, side))
    return out


def _edge(eighths: str, length: int, side: int, u: int, fill: str, key: str, rkey: str) -> tuple[str, str] | None:
    """The character of a block's edge that covers ``length`` of ``u`` on one axis: blank, an eighth
    block (``eighths``: LEFT or LOWER) as is or reversed (the complementary eighth, ``rkey``), or fill.
    LEFT eighths are drawn as is for a left part (side 1); LOWER ones for a bottom part (side 2)."""
    k = _eighths(length, u)
    if side == 3:
        return (fill, key) if 2 * length >= u else None
    if k <= 0:
        return None
    if k >= 8:
        return (fill, key)
    as_is = 1 if eighths is LEFT else 2
    return (eighths[k], key) if side == as_is else (eighths[8 - k], rkey)


def _corner_choice(lx: int, ly: int, u: int, h_weight: int, v_weight: int) -> int:
    """What a corner character covered ``lx × ly`` of ``u × u`` is drawn as: 0 blank, 1 the horizontal
    eighth (full height), 2 the vertical eighth (full width) or 3 fill, whichever has the smallest
    area error (the weights: :func:`block_glyphs`)."""
    area = lx * ly
    errors = (
        (area, 0),  # blank: the covered lx × ly is missing
        (h_weight * lx * (u - ly), 1),  # horizontal eighth: draws lx × u
        (v_weight * ly * (u - lx), 2),  # vertical eighth: draws u × ly
        (u * u - area, 3),  # fill
    )
    return min(errors)[1]


def _shade_fullest_line(out: dict[Char, Glyph], rows: list[tuple[int, int, int]], cols: list[tuple[int, int, int]],
                        fill: str, key: str) -> None:
    """Glyph-only reading: a block (not the solid left one) with no fully covered character still shows its fill, as
    fill across its fully covered columns on the line it covers most (the first of equals)."""
    cy, ly, _ = max(rows, key=lambda r: (r[1], -r[0]))
    for cx, lx, sx in cols:
        if sx == 0:
            out[(cx, cy)] = (fill, key, lx * ly)


def block_glyphs(agent: int, rect: tuple[int, int, int, int], cw: int, ch: int, cell_px: int) -> dict[Char, Glyph]:
    """The characters of one block (see the module docstring). Blank characters are left out.

    ``rect`` is in world units; with ``cell_px`` units per map cell, a character is
    ``cell_px / cw`` units wide and ``cell_px / ch`` tall. Everything is scaled to integers:
    x by ``cw`` and y by ``ch``, so a character is ``cell_px`` scaled units each way.
    """
    u = cell_px
    x0, y0, x1, y1 = rect[0] * cw, rect[1] * ch, rect[2] * cw, rect[3] * ch
    fill = FILL[agent]
    key, rkey = f"agent{agent}", f"agent{agent}~"
    cols = _coverage(x0, x1, u)
    rows = _coverage(y0, y1, u)

    def horizontal(lx: int, sx: int) -> tuple[str, str] | None:
        return _edge(LEFT, lx, sx, u, fill, key, rkey)

    def vertical(ly: int, sy: int) -> tuple[str, str] | None:
        # the lower eighths: the block's top edge is in this line (bottom part covered) → as is;
        # its bottom edge (top part covered) → the complementary eighth, reversed
        return _edge(LOWER, ly, sy, u, fill, key, rkey)

    out: dict[Char, Glyph] = {}
    any_full = False
    # A corner's horizontal eighth is a full-height bar: it continues the block's side where the
    # block has fully covered lines; where it has none (at 2 lines a cell, mostly), it would stick
    # out above and below the block's top and bottom eighths, so it counts double. Likewise the
    # vertical eighth without a fully covered column (only for blocks under one column wide).
    h_weight = 1 if any(sy == 0 for _, _, sy in rows) else 2
    v_weight = 1 if any(sx == 0 for _, _, sx in cols) else 2
    for cy, ly, sy in rows:
        for cx, lx, sx in cols:
            if sx == 0 and sy == 0:
                g: tuple[str, str] | None = (fill, key)
                any_full = True
            elif sy == 0:
                g = horizontal(lx, sx)
            elif sx == 0:
                g = vertical(ly, sy)
            else:
                choice = _corner_choice(lx, ly, u, h_weight, v_weight)
                g = horizontal(lx, sx) if choice == 1 else vertical(ly, sy) if choice == 2 else \
                    (fill, key) if choice == 3 else None
            if g is not None:
                out[(cx, cy)] = (g[0], g[1], lx * ly)
    if agent != 0 and not any_full and rows:
        _shade_fullest_line(out, rows, cols, fill, key)
    return out


def goal_lines(agent: int, cw: int, ch: int) -> list[str]:
    """The outline of a goal cell, one string per terminal line (the block's ``goal_box``)."""
    inner = cw - 2
    tl, tr, bl, br, hz, vt, left, right = BLOCKS[agent].goal_box
    if ch == 1:
        return [left + " " * inner + right]
    return [tl + hz * inner + tr, *([vt + " " * inner + vt] * (ch - 2)), bl + hz * inner + br]


class MazeView(Widget):
    """A world (either motion model) with its 2-4 blocks, goals, and (in rollouts) fading trails."""

    COMPONENT_CLASSES = {"maze--floor", "maze--wall", "maze--frame",
                         *(f"maze--{part}{b.index}" for b in BLOCKS for part in ("agent", "goal", "trail"))}
    DEFAULT_CSS = """
    MazeView { width: auto; height: auto; }
    MazeView > .maze--floor { background: $surface; }
    MazeView > .maze--wall { color: $foreground 35%; background: $foreground 55%; }
    MazeView > .maze--frame { color: $foreground 55%; background: $surface; }
    MazeView:ansi > .maze--floor { background: ansi_default; }
    MazeView:ansi > .maze--wall { color: ansi_bright_black; background: ansi_white; }
    MazeView:ansi > .maze--frame { color: ansi_white; background: ansi_default; }
    MazeView.-no-color > .maze--agent0, MazeView.-no-color > .maze--goal0, MazeView.-no-color > .maze--trail0 {
        color: $foreground;
    }
    """ + "".join(f"""
    MazeView > .maze--agent{b.index} {{ color: {b.colour}; background: $surface; }}
    MazeView > .maze--goal{b.index} {{ color: {b.colour}; background: $surface; text-style: bold; }}
    MazeView > .maze--trail{b.index} {{ color: {b.colour} 70%; background: $surface; }}
    MazeView:ansi > .maze--agent{b.index}, MazeView:ansi > .maze--goal{b.index}, MazeView:ansi > .maze--trail{b.index} {{
        color: {b.ansi_colour}; background: ansi_default;
    }}""" for b in BLOCKS)

    can_focus = False
    #: the screen's :class:`~bibr_tui.ui.paint.Painter`, if it draws a tick's changes at the tick's end
    painter: Painter | None = None

    def __init__(self, world: World | GridMap, *, minimum: tuple[int, int] | None = None, id: str | None = None,
                 classes: str | None = None):
        """``minimum``: the smallest cell (columns, lines) :meth:`fit` may choose; by default
        :data:`MIN_CELL` of the world's motion model (a still preview may go smaller)."""
        super().__init__(id=id, classes=classes)
        self.world: World = as_world(world)
        self.positions: Positions = self.world.starts
        self.minimum: tuple[int, int] = minimum or MIN_CELL[self.world.motion.name]
        self._cell = self.minimum
        #: frame lines/columns drawn around the map (0 or 1 each): (sides, top and bottom)
        self._frame = (0, 0)
        #: rollout trails as (agent, shade 0..2, rect in world units), in the order drawn
        self.trails: list[tuple[int, int, tuple[int, int, int, int]]] = []
        self._trail_chars: dict[Char, tuple[int, int]] = {}
        self._glyphs: list[dict[Char, Glyph]] = [{} for _ in range(self.world.n_blocks)]
        self._block_cache: dict[tuple[int, Position], dict[Char, Glyph]] = {}
        self._base: list[list[tuple[str, str]]] = []
        self._rows: list[list[tuple[str, str]]] = []
        self._line_cache: dict[int, Strip] = {}
        #: the lines as drawn (the app's line filters applied), until one changes
        self._drawn: dict[int, Strip] = {}
        #: the last answer to :meth:`render_lines`: (crop, lines), until a line changes
        self._memo: tuple[Region, list[Strip]] | None = None
        self._background: Color | None = None
        self._styles: dict[str, Style] | None = None
        self._resize()
        self._rebuild()

    def on_mount(self) -> None:
        # NO_COLOR: Textual greys every colour, and the left block's blue is the walls' grey
        self.set_class(bool(getattr(self.app, "no_color", False)), "-no-color")

    def _resize(self) -> None:
        size = self.full_size
        self.styles.width = size.width
        self.styles.height = size.height

    # --- geometry ---------------------------------------------------------------------
    @property
    def cell_size(self) -> tuple[int, int]:
        """Terminal columns × lines per map cell."""
        return self._cell

    @property
    def map_size(self) -> Size:
        cw, ch = self._cell
        return Size(self.world.width * cw, self.world.height * ch)

    @property
    def full_size(self) -> Size:
        m = self.map_size
        sx, sy = self._frame
        return Size(m.width + 2 * sx, m.height + 2 * sy)

    @property
    def min_size(self) -> Size:
        """The smallest space the map can be drawn in (no frame)."""
        cw, ch = self.minimum
        return Size(self.world.width * cw, self.world.height * ch)

    def fit(self, width: int, height: int) -> bool:
        """Choose the cell size for ``width × height`` terminal cells; False if not even the smallest fits."""
        w, h = self.world.width, self.world.height
        cell = choose_cell(w, h, width, height, self.minimum)
        fits = cell is not None
        cell = cell or self.minimum
        top = int(h * cell[1] + 2 <= height)
        frame = (top * int(w * cell[0] + 2 <= width), top)  # sides only with top and bottom
        if cell != self._cell or frame != self._frame:
            self._cell, self._frame = cell, frame
            self._resize()
            self._rebuild()
            self.refresh(layout=True)
        return fits

    def get_content_width(self, container: Size, viewport: Size) -> int:
        return self.full_size.width

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        return self.full_size.height

    def char_box(self, rect: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        """The characters ``(x0, y0, x1, y1)`` (inclusive) a world-unit rectangle touches."""
        cw, ch = self._cell
        u = self.world.motion.cell_px
        cx0, cx1 = _span(rect[0] * cw, rect[2] * cw, u)
        cy0, cy1 = _span(rect[1] * ch, rect[3] * ch, u)
        return cx0, cy0, cx1, cy1

    def _trail_chars_of(self, rect: tuple[int, int, int, int]) -> list[Char]:
        """The characters whose centres lie inside ``rect``."""
        cw, ch = self._cell
        u = self.world.motion.cell_px
        x0, y0, x1, y1 = rect[0] * cw * 2, rect[1] * ch * 2, rect[2] * cw * 2, rect[3] * ch * 2
        xs = [cx for cx in range(x0 // (2 * u), x1 // (2 * u) + 1) if x0 <= (2 * cx + 1) * u < x1]
        ys = [cy for cy in range(y0 // (2 * u), y1 // (2 * u) + 1) if y0 <= (2 * cy + 1) * u < y1]
        return [(cx, cy) for cy in ys for cx in xs]

    # --- the picture ------------------------------------------------------------------
    def _rebuild(self) -> None:
        """Everything from scratch: base layer, trails, blocks (a new scale, style or reset)."""
        cw, ch = self._cell
        w = self.world
        base: list[list[tuple[str, str]]] = []
        for r, row in enumerate(w.rows):
            for _sub in range(ch):
                line: list[tuple[str, str]] = []
                for chr_ in row:
                    line.extend([(WALL, "wall") if chr_ == "#" else (" ", "floor")] * cw)
                base.append(line)
        for agent in range(w.n_blocks):
            gr, gc = w.map.goals[agent]
            for sub, text in enumerate(goal_lines(agent, cw, ch)):
                line = base[gr * ch + sub]
                for j, glyph in enumerate(text):
                    if glyph != " ":
                        line[gc * cw + j] = (glyph, f"goal{agent}")
        self._base = base
        self._block_cache.clear()
        self._trail_chars = {}
        for agent, shade, rect in self.trails:
            for c in self._trail_chars_of(rect):
                self._trail_chars[c] = (agent, shade)
        self._glyphs = [self._block(i, self.positions[i]) for i in range(w.n_blocks)]
        self._rows = [[self._char_at(x, y) for x in range(len(line))] for y, line in enumerate(base)]
        self._redraw()

    def _block(self, agent: int, pos: Position) -> dict[Char, Glyph]:
        """:func:`block_glyphs` of ``agent`` at ``pos``, kept per position at this scale (blocks pass the same
        positions again in later demonstrations and rollouts; the dicts are only read)."""
        key = (agent, pos)
        glyphs = self._block_cache.get(key)
        if glyphs is None:
            if len(self._block_cache) >= BLOCK_CACHE:
                self._block_cache.clear()
            cw, ch = self._cell
            glyphs = self._block_cache[key] = block_glyphs(agent, self.world.rect(pos), cw, ch,
                                                           self.world.motion.cell_px)
        return glyphs

    def _char_at(self, x: int, y: int) -> tuple[str, str]:
        g = None
        for glyphs in self._glyphs:  # the larger coverage wins; of equals, the lower block
            h = glyphs.get((x, y))
            if h is not None and (g is None or h[2] > g[2]):
                g = h
        if g is not None:
            return (g[0], g[1])
        base = self._base[y][x]
        if base[1] == "floor":
            t = self._trail_chars.get((x, y))
            if t is not None:
                return (TRAIL_SHADES[t[1]], f"trail{t[0]}")
        return base

    def _update(self, chars: Iterable[Char]) -> None:
        """Recompose ``chars`` and refresh the regions of those that changed (one refresh)."""
        by_line: dict[int, set[int]] = {}
        height = len(self._rows)
        width = len(self._rows[0]) if height else 0
        for x, y in chars:
            if 0 <= y < height and 0 <= x < width:
                by_line.setdefault(y, set()).add(x)
        ox, oy = self._frame
        regions: list[Region] = []
        for y, xs in by_line.items():
            row = self._rows[y]
            changed = []
            for x in sorted(xs):
                new = self._char_at(x, y)
                if row[x] != new:
                    row[x] = new
                    changed.append(x)
            if not changed:
                continue
            self._forget_line(y + oy)
            start = prev = changed[0]
            for x in changed[1:]:
                if x - prev > GAP:  # a gap: a separate region, so the unchanged middle is not resent
                    regions.append(Region(start + ox, y + oy, prev - start + 1, 1))
                    start = x
                prev = x
            regions.append(Region(start + ox, y + oy, prev - start + 1, 1))
        if regions:
            if self.painter is not None:
                self.painter.refresh(self, *regions)
            else:
                self.refresh(*regions)

    def _forget_line(self, y: int) -> None:
        """Line ``y`` has changed: built and drawn anew when next asked for."""
        self._line_cache.pop(y, None)
        self._drawn.pop(y, None)
        self._memo = None

    def _box_chars(self, boxes: Iterable[tuple[int, int, int, int]]) -> set[Char]:
        out: set[Char] = set()
        for x0, y0, x1, y1 in boxes:
            out.update((x, y) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1))
        return out

    def move(self, positions: Positions) -> None:
        """Show the blocks at ``positions``, repainting only the characters that changed."""
        if positions == self.positions:
            return
        old = self.positions
        self.positions = positions
        boxes = []
        blocks = range(len(positions))
        for i in blocks:
            if old[i] != positions[i]:
                boxes.append(self.char_box(self.world.rect(old[i])))
                boxes.append(self.char_box(self.world.rect(positions[i])))
        # where the blocks share a character the larger coverage wins: both boxes are recomposed
        self._glyphs = [self._block(i, positions[i]) if old[i] != positions[i] else self._glyphs[i] for i in blocks]
        if boxes:
            self._update(self._box_chars(boxes))

    def add_trail(self, agent: int, pos: Position, shade: int) -> None:
        """Shade the characters under the block of ``agent`` at ``pos`` (a rollout's trail)."""
        rect = self.world.rect(pos)
        self.trails.append((agent, shade, rect))
        changed = []
        for c in self._trail_chars_of(rect):
            if self._trail_chars.get(c) != (agent, shade):
                self._trail_chars[c] = (agent, shade)
                changed.append(c)
        if changed:
            self._update(changed)

    def clear_trails(self) -> None:
        chars = list(self._trail_chars)
        self.trails.clear()
        self._trail_chars.clear()
        self._update(chars)

    def reset(self, positions: Positions | None = None) -> None:
        self.clear_trails()
        self.move(positions if positions is not None else self.world.starts)

    # --- reading it back (tests, screenshots) -------------------------------------------
    def text_lines(self) -> list[str]:
        """The map area as text, one string per line (glyphs only: what reads without colour)."""
        return ["".join(t for t, _ in row) for row in self._rows]

    def cells_of(self, key: str) -> set[Char]:
        """The map-area characters drawn with style ``key`` (``agent0``, ``agent1~`` (reversed), ``goal1``, …)."""
        return {(x, y) for y, row in enumerate(self._rows) for x, (_, k) in enumerate(row) if k == key}

    # --- drawing ----------------------------------------------------------------------
    def notify_style_update(self) -> None:
        super().notify_style_update()
        self._styles = None
        self._redraw()

    def _redraw(self) -> None:
        """Every line built and drawn anew (a new scale, a style or a reset)."""
        self._line_cache.clear()
        self._drawn.clear()
        self._memo = None
        self._background = None
        self.refresh()

    def _style(self, key: str) -> Style:
        if self._styles is None:
            self._styles = {}
        st = self._styles.get(key)
        if st is None:
            if key.endswith("~"):  # the complementary eighth: the block's colours swapped
                st = self._style(key[:-1]) + Style(reverse=True)
            else:
                st = self.get_component_rich_style(f"maze--{key}")
                if key == "floor":  # blank characters: only the background shows
                    st = Style(bgcolor=st.bgcolor)
            self._styles[key] = st
        return st

    def swatch_style(self, key: str) -> Style:
        """The style the maze draws ``key`` (``agent0``, ``goal1``, ``wall``, …) in: the legends' swatches."""
        return self._style(key)

    def render_line(self, y: int) -> Strip:
        return self.full_line(y)

    def render_lines(self, crop: Region) -> list[Strip]:
        """The compositor's call, answered from the lines as drawn without Textual's styles cache: the maze
        has no border, padding, tint or opacity, so its lines are :meth:`full_line` as they are, through the
        app's line filters (``NO_COLOR``'s monochrome). (The styles cache re-rendered and re-filtered every
        refreshed line and walked the widget's ancestors for their backgrounds: most of a moving frame's
        CPU.)"""
        memo = self._memo
        if memo is not None and memo[0] == crop:
            return memo[1]
        drawn = self._drawn
        out = []
        for y in crop.line_range:
            strip = drawn.get(y)
            if strip is None:
                strip = drawn[y] = self._filtered(self.full_line(y))
            out.append(strip)
        if crop.column_span != (0, self.full_size.width):
            x1, x2 = crop.column_span
            out = [strip.crop(x1, x2) for strip in out]
        self._memo = (crop, out)
        return out

    def _filtered(self, strip: Strip) -> Strip:
        """``strip`` through the app's line filters, as Textual's styles cache passes it."""
        filters = self.app.get_line_filters()
        if filters:
            background = self._background
            if background is None:
                background = self._background = self.background_colors[1]
            for line_filter in filters:
                strip = strip.apply_filter(line_filter, background)
        return strip

    def _segments(self, cells) -> list[Segment]:
        """(text, style key) cells as segments, one per run of the same key."""
        segments = []
        run: list[str] = []
        run_key: str | None = None
        for text, key in cells:
            if key != run_key:
                if run:
                    segments.append(Segment("".join(run), self._style(run_key)))  # type: ignore[arg-type]
                run, run_key = [text], key
            else:
                run.append(text)
        if run:
            segments.append(Segment("".join(run), self._style(run_key)))  # type: ignore[arg-type]
        return segments

    def full_line(self, y: int) -> Strip:
        """Line ``y`` of the widget (frame included), cached until something on it changes."""
        strip = self._line_cache.get(y)
        if strip is not None:
            return strip
        ox, oy = self._frame
        size = self.full_size
        if oy and y in (0, size.height - 1):
            glyph = "▁" if y == 0 else "▔"
            segments = [Segment(" " * ox + glyph * self.map_size.width + " " * ox, self._style("frame"))]
        elif not 0 <= y - oy < len(self._rows):
            return Strip.blank(size.width)
        else:
            segments = [Segment("▕", self._style("frame"))] if ox else []
            segments += self._segments(self._rows[y - oy])
            if ox:
                segments.append(Segment("▏", self._style("frame")))
        strip = Strip(segments, size.width)
        self._line_cache[y] = strip
        return strip
