"""The action codes and observation bounds of the game as a learning problem: one definition for the
env (:mod:`bibr_tui.env`) and the datasets (:mod:`bibr_tui.export.datasets`), as Minigrid keeps its
actions in its core.

**Actions**: one code per block, ``0`` = no heading (datasets: the block has no heading yet; env:
keep the latched heading), ``1``–``4`` = the headings ``up``, ``down``, ``left``, ``right`` in the
learning code's order (:data:`bibr_tui.world.motion.ACTIONS`).

**Observations**: the joint state ``[x0, y0, x1, y1]`` (pixels) or ``[row0, col0, row1, col1]``
(cells), bounded by :func:`position_high`, fixed per motion model (not per map) so that every
dataset and env of one motion model has the same space (Minari combines only datasets with equal
spaces).

**Three or four blocks** (maps with ``C``/``D``, docs/multilateral.md): one action code per block,
``MultiDiscrete([5] * N)``, and the joint state of the ``2N`` coordinates ``[x0, y0, x1, y1, x2, y2, …]``
in block order (the learning code's features), each pair bounded as for two blocks; the agents are
``block_0`` … ``block_{N-1}`` (:func:`agents_for`; two blocks keep ``left`` and ``right``). A space
holds one number of blocks: datasets and envs of 2, 3 and 4 blocks are apart.
"""

from __future__ import annotations

from collections.abc import Iterable

from bibr_tui.errors import BibrError
from bibr_tui.world.maps import MAX_BLOCKS, MAX_COLS, MAX_ROWS
from bibr_tui.world.motion import ACTIONS, MAX_PIXEL_COLS, MAX_PIXEL_ROWS, get_motion

#: the PettingZoo agents: block 0 (the left block, W A S D) and block 1 (the right block, the arrows)
AGENTS: tuple[str, str] = ("left", "right")
#: the numbers of blocks a world has
BLOCK_COUNTS = tuple(range(2, MAX_BLOCKS + 1))
#: action code → heading (module docstring)
ACTION_NAMES: tuple[str | None, ...] = (None, *ACTIONS)
ACTION_CODES: dict[str | None, int] = {a: k for k, a in enumerate(ACTION_NAMES)}
N_ACTIONS = len(ACTION_NAMES)


def agents_for(n_blocks: int) -> tuple[str, ...]:
    """The agents of a world of ``n_blocks``: ``left``, ``right`` for two; ``block_0`` … for three or four."""
    check_blocks(n_blocks)
    return AGENTS if n_blocks == 2 else tuple(f"block_{i}" for i in range(n_blocks))


def check_blocks(n_blocks: int) -> int:
    if n_blocks not in BLOCK_COUNTS:
        raise BibrError(f"a world has 2 to {MAX_BLOCKS} blocks, not {n_blocks!r}")
    return n_blocks


def position_high(motion: str, n_blocks: int = 2) -> tuple[int, ...]:
    """The largest value of each observation component (``2 × n_blocks`` of them) under ``motion`` on
    any map it takes."""
    m = get_motion(motion)
    if m.name == "cells":
        hi = (MAX_ROWS - 1, MAX_COLS - 1)  # [row, col]
    else:
        hi = (MAX_PIXEL_COLS * m.cell_px - m.block_px, MAX_PIXEL_ROWS * m.cell_px - m.block_px)  # [x, y]
    return hi * check_blocks(n_blocks)


def encode_actions(actions: Iterable[str | None]) -> list[int]:
    """A tick's recorded ``actions`` as action codes (``[None, "up"]`` → ``[0, 1]``)."""
    try:
        return [ACTION_CODES[a] for a in actions]
    except KeyError as exc:
        raise BibrError(f"unknown recorded action {exc.args[0]!r}") from None
