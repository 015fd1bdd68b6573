"""The rollout animation: which of a rollout's ticks each clock tick shows, and the trails they leave.

A rollout is animated on the demonstration clock, :func:`rollout_stride` of its ticks per clock tick:
in real time when it lasts at most ``ROLLOUT_MAX_S``, faster otherwise, so that a rollout that runs to
its horizon (1,530–1,590 ticks on the bundled maps, about 31 s of game time) is shown in under 8 s (4
ticks a frame). Every tick shown leaves its trail: where a block was when it moved, shaded by how far
into the rollout (light, medium, dark thirds), none skipped at a stride over 1.

:class:`RolloutAnimation` is the state of one animation (ticks shown, the stalls of its clock) and
hands out :class:`Frame` s: what the maze draws. No Textual: the game screen draws the frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bibr_tui.world.episode import Episode, Metrics, Tick
from bibr_tui.world.motion import Position, Positions

#: A rollout animation lasts at most about this long: longer rollouts are shown several ticks a frame.
ROLLOUT_MAX_S = 10.0


#: a trail: (agent, the position it left, shade 0..2)
Trail = tuple[int, Position, int]


def rollout_stride(n_ticks: int, tick_ms: float) -> int:
    """Rollout ticks shown per clock tick: 1 (real time) if the rollout lasts at most
    ``ROLLOUT_MAX_S``, else just enough that it takes no longer."""
    return max(1, math.ceil(n_ticks * tick_ms / (ROLLOUT_MAX_S * 1000.0)))


def trails_between(episode: Episode, start: int, end: int) -> list[Trail]:
    """The trails of ticks ``start … end - 1`` as (agent, position it left, shade 0..2): one for each
    block that moved in the tick, shaded by the third of the episode it is in."""
    ticks, n = episode.ticks, len(episode.ticks)
    out = []
    for j in range(start, end):
        before = ticks[j].positions
        after = ticks[j + 1].positions if j + 1 < n else episode.final_positions
        shade = min(2, (3 * j) // max(1, n))
        out.extend((i, before[i], shade) for i in (0, 1) if before[i] != after[i])
    return out


@dataclass(frozen=True)
class Frame:
    """What one frame changes: the trails it adds, where the blocks are after ``shown`` ticks, and
    whether it is the last."""

    trails: list[Trail]
    positions: Positions
    shown: int
    done: bool


@dataclass(frozen=True)
class Counts:
    """What the HUD counts after ``shown`` ticks: the ticks so far, their game time, who controls each
    block, and the whole rollout's metrics at its end (a rollout stopped on a repeated state counts to
    its horizon), else None (counted from the ticks)."""

    ticks: list[Tick]
    t_ms: float
    controllers: tuple[str, str]
    metrics: Metrics | None


class RolloutAnimation:
    """One rollout on screen: :meth:`frame` for clock tick ``k``, :meth:`rest` for what Enter skips to;
    :meth:`stall` notes a stall of the clock at the tick shown, :meth:`take_stalls` hands them over."""

    def __init__(self, episode: Episode, tick_ms: float):
        self.episode = episode
        self.tick_ms = float(tick_ms)
        self.n = len(episode.ticks)
        self.stride = rollout_stride(self.n, tick_ms)
        #: the rollout's ticks shown so far
        self.shown = 0
        #: stalls of the clock: [{t_ms (of the rollout tick shown), length_ms}]
        self.stalls: list[dict] = []

    def frame(self, k: int) -> Frame:
        """Clock tick ``k``: the next ``stride`` ticks."""
        return self.show_until(k * self.stride)

    def rest(self) -> Frame:
        """Every tick not shown yet: the end."""
        return self.show_until(self.n)

    def show_until(self, end: int) -> Frame:
        end = min(end, self.n)
        ep = self.episode
        trails = trails_between(ep, self.shown, end)
        self.shown = max(self.shown, end)
        positions = ep.ticks[end].positions if end < self.n else ep.final_positions
        return Frame(trails, positions, end, end >= self.n)

    def counts(self, shown: int) -> Counts:
        """The HUD's counts after ``shown`` ticks (the whole rollout's once it is all shown)."""
        ticks = self.episode.ticks
        controllers = ticks[shown - 1].controllers if shown > 0 else ("policy", "policy")
        done = shown >= self.n
        return Counts(ticks if done else ticks[:shown], shown * self.tick_ms, controllers,
                      self.episode.metrics if done else None)

    def stall(self, length_ms: float) -> None:
        self.stalls.append({"t_ms": round(self.shown * self.tick_ms, 3), "length_ms": length_ms})

    def take_stalls(self) -> list[dict]:
        """The stalls noted since the last call (for the rollout's record)."""
        stalls, self.stalls = self.stalls, []
        return stalls
