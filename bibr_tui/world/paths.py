"""Single-block shortest plans, and whether the two blocks' plans conflict (``bibr-tui maps``).

A block's *shortest plan* is the heading it takes in each tick to reach its goal
alone (the other block taken away) in the fewest ticks, and among those with the
fewest turns (the first heading is not a turn). Two plans *conflict* when the two
blocks, each following its own shortest plan from the first tick (a done block
staying put), would at some tick be refused a move by the other block: the map
then needs coordination (paper §I: "Crossing this doorway requires coordination
between the two agents"). Ties between equally short plans are broken by the
order up, down, left, right, so the answer is fixed for a map.

Pure Python, no NumPy: ``bibr-tui maps`` stays a light command.
"""

from __future__ import annotations

from dataclasses import dataclass

from bibr_tui.world.motion import ACTIONS, Position, World


@dataclass(frozen=True)
class Plan:
    agent: int
    headings: tuple[str, ...]

    @property
    def ticks(self) -> int:
        return len(self.headings)

    @property
    def turns(self) -> int:
        return sum(1 for a, b in zip(self.headings, self.headings[1:]) if a != b)


def shortest_plan(world: World, agent: int) -> Plan | None:
    """Breadth-first over (position, heading), a tick per layer, keeping the fewest turns per state."""
    start = world.starts[agent]
    if world.done(agent, start):
        return Plan(agent, ())
    # state -> (turns, parent state, heading); a layer holds the states first reached at that tick
    seen: dict[tuple[Position, str], tuple[int, tuple | None]] = {}
    layer: dict[tuple[Position, str], int] = {}
    for a in ACTIONS:
        n = world.moved(start, a)
        if world.fits(n):
            layer[(n, a)] = 0
            seen[(n, a)] = (0, None)
    while layer:
        hits = [s for s in layer if world.done(agent, s[0])]
        if hits:
            end = min(hits, key=lambda s: (layer[s], ACTIONS.index(s[1])))
            out = []
            s: tuple | None = end
            while s is not None:
                out.append(s[1])
                s = seen[s][1]
            return Plan(agent, tuple(reversed(out)))
        nxt: dict[tuple[Position, str], int] = {}
        for (pos, h), turns in layer.items():
            for a in ACTIONS:
                n = world.moved(pos, a)
                if not world.fits(n):
                    continue
                key = (n, a)
                t = turns + (a != h)
                if key in seen and key not in nxt:
                    continue
                if key not in nxt or t < nxt[key]:
                    nxt[key] = t
                    seen[key] = (t, (pos, h))
        layer = nxt
    return None


def plans_conflict(world: World, plans: tuple[Plan, Plan]) -> bool:
    """Whether the blocks, each on its own plan from the first tick, are ever refused by each other."""
    pos = world.starts
    for k in range(max(p.ticks for p in plans)):
        acts = tuple(p.headings[k] if k < p.ticks else None for p in plans)
        res = world.step(pos, acts)  # type: ignore[arg-type]
        if any(res.blocked):
            return True
        pos = res.positions
    return False
