"""Coverage's geometry: the allowable positions of one block on a recorded map under a recorded
motion model (``World.all_positions``), the map cell of each, and the positions an episode visited.

Fig. 7's coverage is the share of the allowable positions visited (pixel positions or cells); the
heat map sums the same counts per map cell (a :data:`MapCell`, ``(row, col)``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from operator import itemgetter
from typing import TYPE_CHECKING, Any

from bibr_tui.records.views import EpisodeRecord, MotionRecord
from bibr_tui.world.maps import MapError

if TYPE_CHECKING:
    from bibr_tui.world.motion import World

#: a cell of a map, ``(row, col)``
MapCell = tuple[int, int]


@dataclass(frozen=True)
class Geometry:
    """What coverage needs of a map under a motion model."""

    motion: str
    allowable: frozenset
    cell_of: Mapping[Any, MapCell]
    positions_per_cell: Counter
    #: the arguments of :func:`geometry` that made it: sent to another process (the report's workers,
    #: :func:`bibr_tui.records.read.iter_prepared`) by them, the receiver's own cached one is used
    source: tuple | None = field(default=None, compare=False, repr=False)

    def __reduce__(self):
        if self.source is None:
            return Geometry, (self.motion, self.allowable, self.cell_of, self.positions_per_cell)
        return geometry, self.source

    @property
    def units(self) -> str:
        return "cells" if self.motion == "cells" else "pixel positions"


def motion_key(motion: MotionRecord) -> tuple:
    """A recorded motion model as a hashable key of :func:`geometry`."""
    if motion.name == "cells":
        return ("cells",)
    return (motion.name, motion.cell_px, motion.step_px, motion.block_px)


@lru_cache(maxsize=64)
def recorded_world(rows: tuple[str, ...], key: tuple) -> World | None:
    """The world of a recorded map under a recorded motion model (:func:`motion_key`); None if the map
    or the motion model cannot be built."""
    from bibr_tui.world.motion import CELLS, PIXELS, Motion, MotionError, make_world, world_for_record

    try:
        if key[0] == "cells":
            motion = CELLS
        elif key == ("pixels", PIXELS.cell_px, PIXELS.step_px, PIXELS.block_px):
            motion = PIXELS
        else:
            name, cp, sp, bp = key
            motion = Motion(name, cell_px=int(cp), step_px=int(sp), block_px=int(bp), tick_ms=PIXELS.tick_ms,
                            position_axes=PIXELS.position_axes)
        return make_world(world_for_record({"map_rows": list(rows)}).map, motion)
    except (MapError, MotionError, TypeError, ValueError):
        return None


@lru_cache(maxsize=64)
def geometry(rows: tuple[str, ...], key: tuple) -> Geometry | None:
    """The allowable positions of one block on a recorded map (``World.all_positions``); None if the
    map or the motion model cannot be built."""
    from bibr_tui.world.motion import MotionError

    world = recorded_world(rows, key)
    if world is None:
        return None
    try:
        positions = world.all_positions()
    except (MapError, MotionError, TypeError, ValueError):
        return None
    cell_of = {p: world.cell_of(p) for p in positions}
    return Geometry(key[0], frozenset(positions), cell_of, Counter(cell_of.values()), (rows, key))


_POSITIONS = itemgetter("positions")


def visited_positions(ep: EpisodeRecord, agents: Iterable[int]) -> set[tuple[int, int]]:
    """The positions the given blocks held in an episode: every tick's (before its move) and the final."""
    out: set[tuple[int, int]] = set()
    ticks = ep.ticks
    for i in agents:  # C-level iteration: this is the report's inner loop (~10,000 ticks per session)
        out.update(map(tuple, map(itemgetter(i), map(_POSITIONS, ticks))))
        out.add(tuple(ep.final_positions[i]))
    return out
