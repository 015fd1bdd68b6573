"""Motion models: what a position is and how a block moves in one tick (paper §V-A).

A map (:mod:`maps`) is a grid of cells; a *motion model* says what the blocks'
positions are on it and how they move. Two are built in:

``pixels`` (the default; the paper's game)
    "The dimensions of the GridWorld are 8×10, scaled by 30" and "the two agents
    move at a constant speed of 2 pixels per 20 milliseconds" (§V-A). A cell is
    ``cell_px = 30`` pixels; a block is a square of ``block_px = 18`` pixels; its
    position is the pixel ``(x, y)`` of its top-left corner, always on the 2-pixel
    lattice (blocks start centred in their start cell, at an offset of 6 px); every
    tick a moving block advances ``step_px = 2`` pixels along its latched heading.

    Why 18 px: a block fits a one-cell corridor or doorway with 30 − 18 = 12 px
    to spare, so a turn into a side corridor succeeds from any of 12 / 2 + 1 = 7
    positions — a *turning window* of 7 ticks (140 ms at the paper's 20 ms tick),
    centred on the cell's middle (offset 6 px). Two blocks never fit side by side
    in one cell (2 × 18 > 30), so a doorway passes one block at a time and
    crossing it takes coordination (§I). 30 − 18 is a multiple of 4, so the
    centred start offset (6) is even and lies on the lattice, and a block can come
    flush against a wall.

``cells`` (the earlier model, kept for comparison)
    The position is the cell ``(row, col)``; a block moves one whole cell per tick
    (100 ms by default) and fills its cell.

Rules of one tick, the same for both models (only "fits" and "overlaps" differ):

1. a move that would put the block partly into a wall cell or off the map is
   refused: the block stays and the tick is a **bump** (Table I: "bumps (when the
   agents hit the wall)");
2. between the remaining movers: when their new places overlap, a move that
   would also run into the other block's *current* place is refused while the
   other goes on (pixels: one block crossing just behind the other waits for it);
   if both or neither would (head on, or the same target) both are refused. Two
   blocks swapping cells are both refused. A block moving into the other's
   current place moves only if the other leaves it in the same tick (following
   is allowed). A refusal by the other block is a **collision**. In the cells
   model these are exactly the earlier rules (same target: both refused; swap:
   both; following: allowed);
3. a block is **done** when it lies inside its own goal cell (pixels: all of its
   18 × 18 px within the goal's 30 × 30 px; cells: on the goal cell). A done block
   stays where it is, still in the way of the other, and has no action any more.

Three or four blocks (maps with ``C``/``D``; docs/multilateral.md, "The dynamics rule") follow
the same rules, applied to every pair of movers at once and then to a fixed point, so that the
outcome does not depend on the blocks' numbering: (a) two movers swapping places are both
refused; (b) for every pair of movers whose new places overlap, the pair's two-block decision of
rule 2 (both refused, or only the one running into the other's current place), every pair decided
on the tick's proposed moves, a block refused when any of its pairs refuses it (so three or more
blocks contending for one place are all refused); (c) then, until nothing changes, a remaining
mover whose new place overlaps the place of a block that stays (no move, a bump, done, or refused)
is refused too (a queue following a refused block waits behind it). With two blocks (a)-(c) are
rule 2 exactly (tested on every pair of positions and actions of a map).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from bibr_tui.errors import MotionError
from bibr_tui.world.maps import Cell, GridMap

ACTIONS: tuple[str, ...] = ("up", "down", "left", "right")
#: per action: (d_first, d_second) of a position, per model
_CELL_DELTAS = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}
_PIXEL_DIRS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
OPPOSITE = {"up": "down", "down": "up", "left": "right", "right": "left"}

Position = tuple[int, int]
#: one per block, in block order (two blocks, or three or four: docs/multilateral.md)
Positions = tuple[Position, ...]
Actions = tuple["str | None", ...]

#: The largest map the pixel model takes (the paper's is 8 x 10): larger ones make demonstrations
#: of over a minute at 100 px/s and per-map tables of millions of states.
MAX_PIXEL_ROWS = 12
MAX_PIXEL_COLS = 16


class StepResult(NamedTuple):
    positions: Positions
    bumped: tuple[bool, ...]
    blocked: tuple[bool, ...]


#: ``StepResult(*fields)`` without its ``__new__``'s Python frame (the hot path makes one a tick)
_new_result = tuple.__new__


@dataclass(frozen=True)
class Motion:
    """A motion model and its constants (recorded in every session)."""

    name: str
    #: length units per map cell, per tick, and the side of a block
    cell_px: int
    step_px: int
    block_px: int
    #: the tick period the model is meant for (the session's ``tick_ms`` may differ)
    tick_ms: float
    #: what a position's two numbers are
    position_axes: tuple[str, str]

    @property
    def ticks_per_cell(self) -> int:
        return self.cell_px // self.step_px

    @property
    def turning_window(self) -> int:
        """Ticks during which a turn into a one-cell side corridor succeeds (1 for cells)."""
        return (self.cell_px - self.block_px) // self.step_px + 1

    def to_json(self) -> dict[str, Any]:
        return {"motion": self.name, "cell_px": self.cell_px, "step_px": self.step_px,
                "block_px": self.block_px, "position_axes": list(self.position_axes)}


PIXELS = Motion("pixels", cell_px=30, step_px=2, block_px=18, tick_ms=20.0, position_axes=("x", "y"))
CELLS = Motion("cells", cell_px=1, step_px=1, block_px=1, tick_ms=100.0, position_axes=("row", "col"))
MOTIONS: dict[str, Motion] = {m.name: m for m in (PIXELS, CELLS)}
DEFAULT_MOTION = "pixels"
#: The shortest tick period accepted (``--tick-ms``, a resumed session's): below it the event loop cannot
#: hold the schedule.
MIN_TICK_MS = 5.0


def get_motion(name: str) -> Motion:
    try:
        return MOTIONS[name]
    except KeyError:
        raise MotionError(f"unknown motion model {name!r} (known: {', '.join(MOTIONS)})") from None


#: :meth:`World.fits`' answers per (map rows, free cells, motion model), of which they are a function:
#: shared by the worlds of one map (a study makes a world per game, and refilled its table every game)
_FITS_OF: dict[tuple, dict[Position, bool]] = {}


@dataclass(eq=False)
class World:
    """A map under a motion model: the positions, ``step`` and ``done`` of the game.

    Every part of bibr-tui that moves blocks (the game, rollouts, the demonstrator,
    replays, the maze widget) goes through one of these.
    """

    map: GridMap
    motion: Motion = CELLS
    _fits: dict[Position, bool] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        m = self.map
        if self.motion.name == "pixels" and (m.height > MAX_PIXEL_ROWS or m.width > MAX_PIXEL_COLS):
            raise MotionError(f"map {m.name!r} is {m.height} x {m.width} cells; the pixel motion model takes at "
                              f"most {MAX_PIXEL_ROWS} x {MAX_PIXEL_COLS} (use the cells model: --motion cells)")
        self.starts: Positions = tuple(self.position_in(c) for c in m.starts)
        self.n_blocks = len(self.starts)
        self.pixels = self.motion.name == "pixels"
        s = self.motion.step_px
        self._deltas = ({a: (dx * s, dy * s) for a, (dx, dy) in _PIXEL_DIRS.items()} if self.pixels
                        else dict(_CELL_DELTAS))
        b = self.motion.block_px
        cp = self.motion.cell_px
        self._goal_boxes = tuple((g[1] * cp, g[0] * cp, g[1] * cp + cp - b, g[0] * cp + cp - b) for g in m.goals)
        #: per block ``(x0, y0, x1, y1)``: :meth:`done` is ``x0 <= x <= x1 and y0 <= y <= y1`` (pixels; None for
        #: cells), for the hot loops that ask it several times a tick to test inline, without a call
        self.goal_boxes = self._goal_boxes if self.pixels else None
        if self.pixels and not self._fits:  # the map's shared table (not one handed in)
            self._fits = _FITS_OF.setdefault((m.rows, m.free, self.motion), self._fits)

    # --- the map, as the rest of the code knows it ------------------------------------------
    @property
    def name(self) -> str:
        return self.map.name

    @property
    def sha256(self) -> str:
        return self.map.sha256

    @property
    def rows(self) -> tuple[str, ...]:
        return self.map.rows

    @property
    def height(self) -> int:
        return self.map.height

    @property
    def width(self) -> int:
        return self.map.width

    @property
    def description(self) -> str:
        return self.map.description

    # --- geometry -----------------------------------------------------------------------------
    def position_in(self, cell: Cell) -> Position:
        """A block's position when centred in ``cell``."""
        if self.motion.name == "cells":
            return cell
        cp, b = self.motion.cell_px, self.motion.block_px
        off = (cp - b) // 2
        return (cell[1] * cp + off, cell[0] * cp + off)

    def rect(self, pos: Position) -> tuple[int, int, int, int]:
        """``(x0, y0, x1, y1)`` of a block in length units (cells model: one unit per cell)."""
        if not self.pixels:
            r, c = pos
            return (c, r, c + 1, r + 1)
        x, y = pos
        b = self.motion.block_px
        return (x, y, x + b, y + b)

    def cell_of(self, pos: Position) -> Cell:
        """The map cell that holds the block's centre."""
        if not self.pixels:
            return pos
        cp, half = self.motion.cell_px, self.motion.block_px // 2
        return ((pos[1] + half) // cp, (pos[0] + half) // cp)

    def cells_under(self, pos: Position) -> list[Cell]:
        """Every map cell the block overlaps."""
        if not self.pixels:
            return [pos]
        x, y = pos
        cp, b = self.motion.cell_px, self.motion.block_px
        return [(r, c) for r in range(y // cp, (y + b - 1) // cp + 1) for c in range(x // cp, (x + b - 1) // cp + 1)]

    def fits(self, pos: Position) -> bool:
        """The block lies on the map and overlaps no wall cell."""
        if not self.pixels:
            return pos in self.map.free
        hit = self._fits.get(pos)
        if hit is None:
            x, y = pos
            cp, b = self.motion.cell_px, self.motion.block_px
            if x < 0 or y < 0 or x + b > self.map.width * cp or y + b > self.map.height * cp:
                hit = False
            else:
                free = self.map.free
                hit = all(c in free for c in self.cells_under(pos))
            self._fits[pos] = hit
        return hit

    def overlap(self, p: Position, q: Position) -> bool:
        if not self.pixels:
            return p == q
        b = self.motion.block_px
        return abs(p[0] - q[0]) < b and abs(p[1] - q[1]) < b

    def done(self, agent: int, pos: Position) -> bool:
        if not self.pixels:
            return pos == self.map.goals[agent]
        x0, y0, x1, y1 = self._goal_boxes[agent]
        return x0 <= pos[0] <= x1 and y0 <= pos[1] <= y1

    def moved(self, pos: Position, action: str) -> Position:
        d = self._deltas[action]
        return (pos[0] + d[0], pos[1] + d[1])

    def positions_count(self) -> int:
        """How many positions one block can take (coverage's denominator)."""
        if not self.pixels:
            return len(self.map.free)
        return len(self.all_positions())

    def all_positions(self) -> list[Position]:
        """Every position a block can take, in (y, x) order (pixels) or row-major (cells)."""
        cache = self.__dict__.get("_all")
        if cache is None:
            if not self.pixels:
                cache = sorted(self.map.free)
            else:
                s, b, cp = self.motion.step_px, self.motion.block_px, self.motion.cell_px
                off = ((cp - b) // 2) % s
                cache = [(x, y) for y in range(off, self.map.height * cp - b + 1, s)
                         for x in range(off, self.map.width * cp - b + 1, s) if self.fits((x, y))]
            self.__dict__["_all"] = cache
        return cache

    # --- one tick -------------------------------------------------------------------------------
    def step(self, positions: Positions, actions: Actions) -> StepResult:
        """Apply one tick of the module's rules. Actions of done blocks are ignored."""
        if len(positions) != 2:
            return self.step_many(positions, actions)
        if self.pixels and len(actions) == 2:
            return self._step_two_pixels(positions, actions)
        return self._step_two(positions, actions)

    def _step_two(self, positions: Positions, actions: Actions) -> StepResult:
        """:meth:`step` of two blocks, rule by rule (the cells model's; :meth:`_step_two_pixels` is the same
        rules for two pixel blocks, inline: tests/core/test_motion_fast.py compares them)."""
        targets, bumped = self._targets(positions, actions)
        t0, t1 = targets
        p0, p1 = positions
        blocked = [False, False]
        if t0 is not None and t1 is not None:
            if t0 == p1 and t1 == p0:
                blocked = [True, True]
            elif self.overlap(t0, t1):
                into0, into1 = self.overlap(t0, p1), self.overlap(t1, p0)
                if into0 == into1:
                    blocked = [True, True]
                else:  # only the one running into the other's current place waits
                    blocked = [into0, into1]
            # Otherwise both move: following (moving into the place the other leaves) is allowed.
        else:
            # At most one mover: it is refused if it would overlap the other (staying) block.
            if t0 is not None and self.overlap(t0, p1):
                blocked[0] = True
            if t1 is not None and self.overlap(t1, p0):
                blocked[1] = True
        n0 = t0 if t0 is not None and not blocked[0] else p0
        n1 = t1 if t1 is not None and not blocked[1] else p1
        return StepResult((n0, n1), (bumped[0], bumped[1]), (blocked[0], blocked[1]))

    def _step_two_pixels(self, positions: Positions, actions: Actions) -> StepResult:
        """:meth:`_step_two` for two pixel blocks with :meth:`done`, :meth:`moved`, :meth:`fits` and
        :meth:`overlap` inline (the hot path: every tick of every demonstration and rollout)."""
        (x0, y0), (x1, y1) = p0, p1 = positions
        a0, a1 = actions
        g0, g1 = self._goal_boxes[0], self._goal_boxes[1]
        deltas, fits_of, b = self._deltas, self._fits, self.motion.block_px
        t0 = t1 = None
        bump0 = bump1 = False
        if a0 is not None and not (g0[0] <= x0 <= g0[2] and g0[1] <= y0 <= g0[3]):
            dx, dy = deltas[a0]
            t0 = (x0 + dx, y0 + dy)
            fit = fits_of.get(t0)
            if not (self.fits(t0) if fit is None else fit):
                t0, bump0 = None, True
        if a1 is not None and not (g1[0] <= x1 <= g1[2] and g1[1] <= y1 <= g1[3]):
            dx, dy = deltas[a1]
            t1 = (x1 + dx, y1 + dy)
            fit = fits_of.get(t1)
            if not (self.fits(t1) if fit is None else fit):
                t1, bump1 = None, True
        block0 = block1 = False
        if t0 is not None and t1 is not None:
            if t0 == p1 and t1 == p0:
                block0 = block1 = True
            elif abs(t0[0] - t1[0]) < b and abs(t0[1] - t1[1]) < b:
                into0 = abs(t0[0] - x1) < b and abs(t0[1] - y1) < b
                into1 = abs(t1[0] - x0) < b and abs(t1[1] - y0) < b
                if into0 == into1:
                    block0 = block1 = True
                else:  # only the one running into the other's current place waits
                    block0, block1 = into0, into1
        elif t0 is not None:
            block0 = abs(t0[0] - x1) < b and abs(t0[1] - y1) < b
        elif t1 is not None:
            block1 = abs(t1[0] - x0) < b and abs(t1[1] - y0) < b
        n0 = t0 if t0 is not None and not block0 else p0
        n1 = t1 if t1 is not None and not block1 else p1
        return _new_result(StepResult, ((n0, n1), (bump0, bump1), (block0, block1)))


    def _targets(self, positions: Positions, actions: Actions) -> tuple[list[Position | None], list[bool]]:
        """Where each block's action would take it (None: no action, done, or into a wall) and whether
        it bumps a wall, before the blocks are weighed against each other."""
        n = len(positions)
        targets: list[Position | None] = [None] * n
        bumped = [False] * n
        for i in range(n):
            a = actions[i]
            if a is None or self.done(i, positions[i]):
                continue
            t = self.moved(positions[i], a)
            if self.fits(t):
                targets[i] = t
            else:
                bumped[i] = True
        return targets, bumped

    def step_many(self, positions: Positions, actions: Actions) -> StepResult:
        """One tick for any number of blocks: rules (a)-(c) of the module docstring (with two blocks,
        :meth:`step`'s rule 2 exactly; ``step`` keeps its own loop for two, the hot path)."""
        n = len(positions)
        targets, bumped = self._targets(positions, actions)
        if self.moves_free(positions, targets):  # (a)-(c) refuse nothing then: every move is taken
            return StepResult(tuple(t if t is not None else p for t, p in zip(targets, positions)),
                              tuple(bumped), (False,) * n)
        blocked = self._pair_refusals(positions, targets)
        changed = True
        while changed:  # (c): to the fixed point; refusals only grow, so the order of the scan is free
            changed = False
            for i in range(n):
                t = targets[i]
                if t is None or blocked[i]:
                    continue
                if any(j != i and (targets[j] is None or blocked[j]) and self.overlap(t, positions[j])
                       for j in range(n)):
                    blocked[i] = changed = True
        new = tuple(t if t is not None and not blocked[i] else positions[i] for i, t in enumerate(targets))
        return StepResult(new, tuple(bumped), tuple(blocked))

    def moves_free(self, positions: Positions, targets: list[Position | None]) -> bool:
        """No block's move (``targets``: :meth:`_targets`' first answer) meets another block, neither its
        place nor its move: rules (a)-(c) refuse no move then (a swap, a head-on meeting and a move into a
        block that stays all overlap one of those), so :meth:`step_many` takes every move."""
        overlap = self.overlap
        movers = [(i, t) for i, t in enumerate(targets) if t is not None]
        return all(not overlap(t, p) for i, t in movers for k, p in enumerate(positions) if k != i) and \
            all(not overlap(t, u) for x, (_i, t) in enumerate(movers) for _j, u in movers[x + 1:])

    def _pair_refusals(self, positions: Positions, targets: list[Position | None]) -> list[bool]:
        """Rules (a) and (b): every pair of movers decided on the proposed moves, a refusal by any pair kept."""
        n = len(positions)
        blocked = [False] * n
        for i in range(n):
            ti = targets[i]
            if ti is None:
                continue
            for j in range(i + 1, n):
                tj = targets[j]
                if tj is None:
                    continue
                if ti == positions[j] and tj == positions[i]:
                    blocked[i] = blocked[j] = True
                elif self.overlap(ti, tj):
                    into_i, into_j = self.overlap(ti, positions[j]), self.overlap(tj, positions[i])
                    if into_i == into_j:
                        blocked[i] = blocked[j] = True
                    else:
                        blocked[i] = blocked[i] or into_i
                        blocked[j] = blocked[j] or into_j
        return blocked


def as_world(world: "World | GridMap") -> World:
    """A :class:`World`; a bare map is the cells model (what a version-1 record means)."""
    if isinstance(world, World):
        return world
    cache = world.__dict__.setdefault("_cells_world", [])
    if not cache:
        cache.append(World(world, CELLS))
    return cache[0]


def make_world(grid: GridMap, motion: str | Motion = DEFAULT_MOTION) -> World:
    m = motion if isinstance(motion, Motion) else get_motion(motion)
    return World(grid, m) if m.name != "cells" else as_world(grid)


def world_for_record(game: dict[str, Any]) -> World:
    """The world a recorded game was played in, from the record alone (its ``map_rows`` and
    ``motion``; version-1 records have no motion: the cells model)."""
    from bibr_tui.world.maps import parse_map

    rows = game["map_rows"]
    grid = parse_map("name: recorded\n\n" + "\n".join(rows) + "\n", f"<map of game {game.get('label', '?')!r}>")
    return make_world(grid, (game.get("motion") or {}).get("motion", "cells"))
