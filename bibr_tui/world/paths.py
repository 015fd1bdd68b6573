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
    """Fewest ticks, then fewest turns (module docstring)."""
    if world.pixels:
        return _pixel_plan(world, agent)
    return _state_plan(world, agent)


class _Lattice:
    """The block's positions of the pixel world as flat arrays: index ``k = j * nx + i`` is the
    position ``(off + step·i, off + step·j)``; ``fits[k]``: the block lies on floor there, ``done[k]``:
    inside ``agent``'s goal."""

    def __init__(self, world: World, agent: int):
        m = world.motion
        s, b, cp = m.step_px, m.block_px, m.cell_px
        self.step = s
        self.off = off = ((cp - b) // 2) % s
        self.nx = nx = (world.map.width * cp - b - off) // s + 1
        self.ny = ny = (world.map.height * cp - b - off) // s + 1
        free = world.map.free
        spans: dict[tuple[int, int], bool] = {}

        def span(v: int) -> tuple[int, int]:
            return (v // cp, (v + b - 1) // cp)

        self.fits = bytearray(nx * ny)
        self.done = bytearray(nx * ny)
        for j in range(ny):
            r0, r1 = span(off + s * j)
            for i in range(nx):
                c0, c1 = span(off + s * i)
                key = (r0 * 1000 + r1, c0 * 1000 + c1)
                ok = spans.get(key)
                if ok is None:
                    ok = spans[key] = all((r, c) in free for r in range(r0, r1 + 1) for c in range(c0, c1 + 1))
                if ok:
                    k = j * nx + i
                    self.fits[k] = 1
                    self.done[k] = world.done(agent, (off + s * i, off + s * j))
        self.moves = (("up", -nx), ("down", nx), ("left", -1), ("right", 1))

    def index(self, pos: Position) -> int:
        return ((pos[1] - self.off) // self.step) * self.nx + (pos[0] - self.off) // self.step

    def neighbours(self, k: int):
        nx = self.nx
        i = k % nx
        for a, d in self.moves:
            if (d == -1 and i == 0) or (d == 1 and i == nx - 1):
                continue
            n = k + d
            if 0 <= n < nx * self.ny and self.fits[n]:
                yield a, n

    def bfs(self, sources: list[int]) -> list[int]:
        """Ticks from the nearest of ``sources`` to every position (-1: unreachable)."""
        from collections import deque

        dist = [-1] * (self.nx * self.ny)
        q = deque(sources)
        for k in sources:
            dist[k] = 0
        while q:
            k = q.popleft()
            for _, n in self.neighbours(k):
                if dist[n] < 0:
                    dist[n] = dist[k] + 1
                    q.append(n)
        return dist


def _pixel_plan(world: World, agent: int) -> Plan | None:
    """The pixel lattice as an array: a breadth-first search from the start and one from the goal
    positions give the positions on some shortest plan; the fewest turns are then counted over those
    alone, tick by tick. (A search over (position, heading) directly takes ten times as long, and
    ``bibr-tui maps`` runs it for every bundled map.)"""
    lat = _Lattice(world, agent)
    start = lat.index(world.starts[agent])
    if lat.done[start]:
        return Plan(agent, ())
    from_start = lat.bfs([start])
    goals = [k for k in range(lat.nx * lat.ny) if lat.done[k] and from_start[k] >= 0]
    if not goals:
        return None
    headings = _fewest_turns(lat, start, min(from_start[k] for k in goals), lat.bfs(goals))
    return None if headings is None else Plan(agent, headings)


def _fewest_turns(lat: _Lattice, start: int, total: int, to_goal: list[int]) -> tuple[str, ...] | None:
    """The headings of the shortest plan (``total`` ticks) with the fewest turns, over the positions on
    shortest plans only, layer by layer. Each state (k, heading) keeps (turns, rank, parent): rank
    orders the kept paths of a layer lexicographically in ACTIONS order, so ties go to the same plan
    as a search over every path would give."""
    layers: list[dict[tuple[int, str], tuple[int, int, tuple[int, str] | None]]] = []
    first: dict[tuple[int, str], tuple[int, int, tuple[int, str] | None]] = {}
    for a, n in lat.neighbours(start):
        if to_goal[n] == total - 1:
            first[(n, a)] = (0, ACTIONS.index(a), None)
    layers.append(first)
    for _ in range(total - 1):
        prev = layers[-1]
        nxt: dict[tuple[int, str], tuple[int, tuple[int, int], tuple[int, str]]] = {}
        for key, (turns, rank, _) in prev.items():
            k, h = key
            for a, n in lat.neighbours(k):
                if to_goal[n] != to_goal[k] - 1:
                    continue
                cand = (turns + (a != h), (rank, ACTIONS.index(a)), key)
                old = nxt.get((n, a))
                if old is None or cand[:2] < old[:2]:
                    nxt[(n, a)] = cand
        by_path = sorted(nxt, key=lambda st: nxt[st][1])
        layers.append({st: (nxt[st][0], r, nxt[st][2]) for r, st in enumerate(by_path)})
    ends = [(v[0], v[1], st) for st, v in layers[-1].items() if lat.done[st[0]]]
    if not ends:
        return None
    st: tuple[int, str] | None = min(ends)[2]
    out = []
    for lay in reversed(layers):
        assert st is not None
        out.append(st[1])
        st = lay[st][2]
    return tuple(reversed(out))


def _state_plan(world: World, agent: int) -> Plan | None:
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
