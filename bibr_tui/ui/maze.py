"""The maze, drawn with Textual's line API.

Each map cell is ``cw × ch`` terminal cells (``cw = 2 × ch``, so cells look
square). ``render_line`` builds one strip per terminal line from cached
segments; moving an agent refreshes only the regions of the cells that changed,
so a tick repaints a handful of cells instead of the whole maze.

Colours come from component classes (so themes, including the 16-colour
``ansi-dark``, can restyle them), and every kind of cell also has its own glyph,
so the picture reads without colour:

======================  ==================  ======================
thing                   small (2×1)         larger
======================  ==================  ======================
left agent (blue)       ``██`` a square     a filled rectangle
right agent (yellow)    ``◖◗`` a disc       rounded ▗██▖ / ▝██▘
left goal               ``[]``              a square box ┌─┐
right goal              ``()``              a rounded box ╭─╮
wall                    solid background    solid background
trail (rollouts)        ``░`` ``▒`` ``▓``   light (early) to dark (late), as in Fig. 1
======================  ==================  ======================
"""

from __future__ import annotations

from functools import lru_cache

from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region, Size
from textual.strip import Strip
from textual.widget import Widget

from bibr_tui.world.maps import Cell, GridMap

#: (cell width, cell height) in terminal cells, smallest first.
SCALES: tuple[tuple[int, int], ...] = ((2, 1), (4, 2), (6, 3), (8, 4))
TRAIL_SHADES = ("░", "▒", "▓")


@lru_cache(maxsize=256)
def glyph_lines(kind: str, cw: int, ch: int) -> tuple[str, ...]:
    """The text of one map cell of ``kind``, one string per terminal line."""
    return tuple(_glyph_lines(kind, cw, ch))


def _glyph_lines(kind: str, cw: int, ch: int) -> list[str]:
    inner = cw - 2
    if kind in ("floor", "wall"):
        return [" " * cw] * ch
    if kind == "agent0":
        return ["█" * cw] * ch
    if kind == "agent1":
        if ch == 1:
            return ["◖" + "█" * inner + "◗"]
        # rounded corners from quadrant blocks: a disc as far as block characters go
        return ["▗" + "█" * inner + "▖", *(["█" * cw] * (ch - 2)), "▝" + "█" * inner + "▘"]
    if kind in ("goal0", "goal1"):
        if ch == 1:
            return ["[" + " " * inner + "]"] if kind == "goal0" else ["(" + " " * inner + ")"]
        tl, tr, bl, br = ("┌", "┐", "└", "┘") if kind == "goal0" else ("╭", "╮", "╰", "╯")
        return [tl + "─" * inner + tr, *(["│" + " " * inner + "│"] * (ch - 2)), bl + "─" * inner + br]
    if kind.startswith("trail"):
        shade = TRAIL_SHADES[int(kind[-1])]
        return [shade * cw] * ch
    raise ValueError(kind)


class MazeView(Widget):
    """A map with two agents, goals, and (in rollouts) fading trails."""

    COMPONENT_CLASSES = {
        "maze--floor", "maze--wall", "maze--agent0", "maze--agent1", "maze--goal0", "maze--goal1",
        "maze--trail0", "maze--trail1",
    }
    DEFAULT_CSS = """
    MazeView { width: auto; height: auto; }
    MazeView > .maze--floor { background: $surface; }
    MazeView > .maze--wall { background: $foreground 55%; }
    MazeView > .maze--agent0 { color: #3d8bff; background: $surface; text-style: bold; }
    MazeView > .maze--agent1 { color: #ffd21f; background: $surface; text-style: bold; }
    MazeView > .maze--goal0 { color: #3d8bff; background: $surface; text-style: bold; }
    MazeView > .maze--goal1 { color: #ffd21f; background: $surface; text-style: bold; }
    MazeView > .maze--trail0 { color: #3d8bff; background: $surface; }
    MazeView > .maze--trail1 { color: #ffd21f; background: $surface; }
    MazeView:ansi > .maze--floor { background: ansi_default; }
    MazeView:ansi > .maze--wall { background: ansi_white; }
    MazeView:ansi > .maze--agent0, MazeView:ansi > .maze--goal0, MazeView:ansi > .maze--trail0 {
        color: ansi_bright_blue; background: ansi_default;
    }
    MazeView:ansi > .maze--agent1, MazeView:ansi > .maze--goal1, MazeView:ansi > .maze--trail1 {
        color: ansi_bright_yellow; background: ansi_default;
    }
    """

    can_focus = False

    def __init__(self, world: GridMap, *, id: str | None = None, classes: str | None = None):
        super().__init__(id=id, classes=classes)
        self.world = world
        self.positions = world.starts
        self.scale_index = 0
        #: cell -> (agent, shade 0..2) for rollout trails
        self.trails: dict[Cell, tuple[int, int]] = {}
        self._line_cache: dict[int, Strip] = {}
        self._styles: dict[str, Style] | None = None
        self._kinds = self._base_kinds()

    # --- geometry ---------------------------------------------------------------------
    @property
    def cell_size(self) -> tuple[int, int]:
        return SCALES[self.scale_index]

    def size_at(self, scale_index: int) -> Size:
        cw, ch = SCALES[scale_index]
        return Size(self.world.width * cw, self.world.height * ch)

    def fit(self, width: int, height: int) -> bool:
        """Choose the largest scale that fits ``width × height``; False if none does."""
        best = None
        for k in range(len(SCALES)):
            s = self.size_at(k)
            if s.width <= width and s.height <= height:
                best = k
        fits = best is not None
        best = 0 if best is None else best
        if best != self.scale_index or self.styles.width is None:
            self.scale_index = best
            size = self.size_at(best)
            self.styles.width = size.width
            self.styles.height = size.height
            self._line_cache.clear()
            self.refresh(layout=True)
        return fits

    @property
    def min_size(self) -> Size:
        return self.size_at(0)

    def get_content_width(self, container: Size, viewport: Size) -> int:
        return self.size_at(self.scale_index).width

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        return self.size_at(self.scale_index).height

    # --- state ------------------------------------------------------------------------
    def _base_kinds(self) -> dict[Cell, str]:
        kinds: dict[Cell, str] = {}
        for r, row in enumerate(self.world.rows):
            for c, chr_ in enumerate(row):
                kinds[(r, c)] = "wall" if chr_ == "#" else "floor"
        return kinds

    def kind_at(self, cell: Cell) -> str:
        for i in (0, 1):
            if self.positions[i] == cell:
                return f"agent{i}"
        for i in (0, 1):
            if self.world.goals[i] == cell:
                return f"goal{i}"
        trail = self.trails.get(cell)
        if trail is not None:
            return f"trail{trail[0]}{trail[1]}"
        return self._kinds[cell]

    def _refresh_cells(self, cells) -> None:
        cw, ch = self.cell_size
        for r, c in set(cells):
            for y in range(r * ch, (r + 1) * ch):
                self._line_cache.pop(y, None)
            self.refresh(Region(c * cw, r * ch, cw, ch))

    def move(self, positions) -> None:
        """Show the agents at ``positions``, repainting only the cells that changed."""
        if positions == self.positions:
            return
        old = self.positions
        self.positions = positions
        self._refresh_cells([*old, *positions])

    def set_trail(self, cell: Cell, agent: int, shade: int) -> None:
        if self.trails.get(cell) != (agent, shade):
            self.trails[cell] = (agent, shade)
            self._refresh_cells([cell])

    def clear_trails(self) -> None:
        cells = list(self.trails)
        self.trails.clear()
        self._refresh_cells(cells)

    def reset(self, positions=None) -> None:
        self.clear_trails()
        self.move(positions if positions is not None else self.world.starts)

    # --- drawing ----------------------------------------------------------------------
    def notify_style_update(self) -> None:
        super().notify_style_update()
        self._styles = None
        self._line_cache.clear()

    def _style(self, kind: str) -> Style:
        if self._styles is None:
            self._styles = {}
        st = self._styles.get(kind)
        if st is None:
            comp = "maze--trail" + kind[5] if kind.startswith("trail") else f"maze--{kind}"
            st = self.get_component_rich_style(comp)
            self._styles[kind] = st
        return st

    def render_line(self, y: int) -> Strip:
        strip = self._line_cache.get(y)
        if strip is not None:
            return strip
        cw, ch = self.cell_size
        r, sub = divmod(y, ch)
        if r >= self.world.height:
            return Strip.blank(self.size.width)
        segments: list[Segment] = []
        run_text = ""
        run_style: Style | None = None
        for c in range(self.world.width):
            kind = self.kind_at((r, c))
            text = glyph_lines(kind, cw, ch)[sub]
            # trail kinds are "trail<agent><shade>": the style is the agent's, the glyph the shade's
            style = self._style(kind[:6] if kind.startswith("trail") else kind)
            if style == run_style:
                run_text += text
            else:
                if run_text:
                    segments.append(Segment(run_text, run_style))
                run_text, run_style = text, style
        if run_text:
            segments.append(Segment(run_text, run_style))
        strip = Strip(segments, self.world.width * cw)
        self._line_cache[y] = strip
        return strip
