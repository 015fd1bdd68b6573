"""Single-block shortest plans, and whether the blocks' plans conflict (``bibr-tui maps``).

A block's *shortest plan* is the heading it takes in each tick to reach its goal
alone (the other block taken away) in the fewest ticks, and among those with the
fewest turns (the first heading is not a turn). Two plans *conflict* when the two
blocks, each following its own shortest plan from the first tick (a done block
staying put), would at some tick be refused a move by the other block: the map
then needs coordination (paper §I: "Crossing this doorway requires coordination
between the two agents"). Ties between equally short plans are broken by the
order up, down, left, right, so the answer is fixed for a map. On a map of three or four blocks a
*pair* conflicts when its two plans conflict with the pair alone on the map (the other blocks taken
away): :func:`conflicting_pairs`.

Pure Python, no NumPy: ``bibr-tui maps`` stays a light command.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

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
    """Fewest ticks, then fewest turns, then the first tick that differs in the order up, down, left,
    right (module docstring); the same search for both motion models."""
    lat = _Lattice(world, agent)
    start = lat.index(world.starts[agent])
    from_start = lat.bfs([start])
    goals = [k for k in range(lat.nx * lat.ny) if lat.done[k] and from_start[k] >= 0]
    if not goals:
        return None
    return Plan(agent, _fewest_turns(lat, start, min(from_start[k] for k in goals), lat.bfs(goals)))


class _Lattice:
    """A block's positions as flat arrays: index ``k = j * nx + i`` is the position ``step·i``
    across and ``step·j`` down from ``off`` (pixels: the top-left pixel ``(x, y)``; cells: the cell
    ``(row, col) = (j, i)``, with one-pixel cells and blocks); ``fits[k]``: the block lies on floor
    there, ``done[k]``: inside ``agent``'s goal. (A map's start is never its own goal: ``maps``.)"""

    def __init__(self, world: World, agent: int):
        m = world.motion
        s, b, cp = m.step_px, m.block_px, m.cell_px
        self.step = s
        self.xy = world.pixels
        self.off = off = ((cp - b) // 2) % s
        self.nx = nx = (world.map.width * cp - b - off) // s + 1
        self.ny = ny = (world.map.height * cp - b - off) // s + 1
        base = world.__dict__.get("_lattice")  # the fits and moves, the same for every block of a map
        if base is None:
            base = world.__dict__["_lattice"] = _lattice_base(world, off, nx, ny)
        self.fits, self.adjacent = base
        self.done = bytearray(nx * ny)
        gr, gc = world.map.goals[agent]
        cols = range(-(-(gc * cp - off) // s), (gc * cp + cp - b - off) // s + 1)  # the lattice inside the goal
        for j in range(-(-(gr * cp - off) // s), (gr * cp + cp - b - off) // s + 1):
            for i in cols:
                k = j * nx + i
                x, y = off + s * i, off + s * j
                if 0 <= i < nx and 0 <= j < ny and self.fits[k]:
                    self.done[k] = world.done(agent, (x, y) if self.xy else (y, x))

    def index(self, pos: Position) -> int:
        x, y = pos if self.xy else (pos[1], pos[0])
        return ((y - self.off) // self.step) * self.nx + (x - self.off) // self.step

    def neighbours(self, k: int) -> tuple[tuple[str, int], ...]:
        """The headings from position ``k`` to a position that fits, and those positions (ACTIONS order)."""
        return self.adjacent[k]

    def bfs(self, sources: list[int]) -> list[int]:
        """Ticks from the nearest of ``sources`` to every position (-1: unreachable)."""
        from collections import deque

        adjacent = self.adjacent
        dist = [-1] * (self.nx * self.ny)
        q = deque(sources)
        for k in sources:
            dist[k] = 0
        while q:
            k = q.popleft()
            d = dist[k] + 1
            for _, n in adjacent[k]:
                if dist[n] < 0:
                    dist[n] = d
                    q.append(n)
        return dist


def _lattice_base(world: World, off: int, nx: int, ny: int) -> tuple[bytearray, list[tuple[tuple[str, int], ...]]]:
    """A map's lattice under its motion model: ``fits[k]`` (the block lies on floor at ``k``) and, per
    position, its moves up, down, left, right to positions that fit (one block's moves, shared by all)."""
    m = world.motion
    s, b, cp = m.step_px, m.block_px, m.cell_px
    free = world.map.free
    spans: dict[tuple[int, int], bool] = {}

    def span(v: int) -> tuple[int, int]:
        return (v // cp, (v + b - 1) // cp)

    fits = bytearray(nx * ny)
    for j in range(ny):
        r0, r1 = span(off + s * j)
        for i in range(nx):
            c0, c1 = span(off + s * i)
            key = (r0 * 1000 + r1, c0 * 1000 + c1)
            ok = spans.get(key)
            if ok is None:
                ok = spans[key] = all((r, c) in free for r in range(r0, r1 + 1) for c in range(c0, c1 + 1))
            fits[j * nx + i] = ok
    size = nx * ny
    adjacent: list[tuple[tuple[str, int], ...]] = [()] * size
    for k in range(size):
        if fits[k]:
            i = k % nx
            adjacent[k] = tuple((a, k + d) for a, d in (("up", -nx), ("down", nx), ("left", -1), ("right", 1))
                                if not ((d == -1 and i == 0) or (d == 1 and i == nx - 1))
                                and 0 <= k + d < size and fits[k + d])
    return fits, adjacent


def _fewest_turns(lat: _Lattice, start: int, total: int, to_goal: list[int]) -> tuple[str, ...]:
    """The headings of the shortest plan (``total`` ticks) with the fewest turns, over the positions on
    shortest plans only, layer by layer: a breadth-first search from the start and one from the goal
    positions give those positions. (A search over (position, heading) directly takes ten times as
    long in pixels, and ``bibr-tui maps`` runs it for every bundled map.) Each state (k, heading)
    keeps (turns, rank, parent): rank orders the kept paths of a layer lexicographically in ACTIONS
    order, so ties go to the same plan as a search over every path would give."""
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
    st: tuple[int, str] | None = min(ends)[2]
    out = []
    for lay in reversed(layers):
        assert st is not None
        out.append(st[1])
        st = lay[st][2]
    return tuple(reversed(out))


def plans_conflict(world: World, plans: tuple[Plan, ...]) -> bool:
    """Whether the blocks, each on its own plan from the first tick, are ever refused by each other."""
    pos = world.starts
    for k in range(max(p.ticks for p in plans)):
        acts = tuple(p.headings[k] if k < p.ticks else None for p in plans)
        res = world.step(pos, acts)  # type: ignore[arg-type]
        if any(res.blocked):
            return True
        pos = res.positions
    return False


def pair_world(world: World, pair: tuple[int, int]) -> World:
    """``world`` with only the blocks of ``pair`` on it (as blocks 0 and 1, in the pair's order)."""
    grid = world.map
    sub = replace(grid, starts=tuple(grid.starts[i] for i in pair), goals=tuple(grid.goals[i] for i in pair))
    return World(sub, world.motion)


def conflicting_pairs(world: World, plans: tuple[Plan, ...]) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, whose shortest plans conflict with the pair alone on the map
    (module docstring); on a two-block map, ``[(0, 1)]`` exactly when :func:`plans_conflict`."""
    out = []
    for i, j in combinations(range(len(plans)), 2):
        w = world if len(plans) == 2 else pair_world(world, (i, j))
        if plans_conflict(w, (plans[i], plans[j])):
            out.append((i, j))
    return out


# --- the exact joint optimum (cells model) ------------------------------------------------------------
@dataclass(frozen=True)
class JointOptimum:
    """The fewest total steps that bring every block home together (Table I's steps added over the
    blocks: a block counts a step every tick before it is home), and one joint plan that does it."""

    steps: int
    #: per block, the steps of the plan (they add up to ``steps``)
    block_steps: tuple[int, ...]
    #: the joint actions of the plan, tick by tick (``None``: the block holds, or is home)
    actions: tuple[tuple[str | None, ...], ...]


#: joint optima already worked out, by (layout, starts, goals): a map's is computed once per process
_OPTIMA: dict[tuple, JointOptimum | None] = {}
#: the most joint states the search takes (trio-cells has 17 free cells: 4,080 states of 3 blocks)
MAX_JOINT_STATES = 200_000


def joint_optimum(world: World) -> JointOptimum | None:
    """The exact joint optimum of ``world`` in the cells model (``None``: the blocks cannot all get
    home), by A* over the joint states under :meth:`World.step` itself, each tick costing the blocks
    not yet home, the heuristic the blocks' distances home alone (never more than the true cost).
    Cached by map; ``ValueError`` for the pixel model or a map of more joint states than
    :data:`MAX_JOINT_STATES`."""
    if world.pixels:
        raise ValueError("the joint optimum is searched in the cells model only (--motion cells)")
    n, free = world.n_blocks, len(world.map.free)
    size = 1
    for k in range(n):
        size *= free - k
    if size > MAX_JOINT_STATES:
        raise ValueError(f"map {world.name!r} has {size} joint states; the search takes at most {MAX_JOINT_STATES}")
    key = (world.map.rows, world.map.starts, world.map.goals)
    if key not in _OPTIMA:
        _OPTIMA[key] = _astar(world)
    return _OPTIMA[key]


def _astar(world: World) -> JointOptimum | None:
    import heapq
    from itertools import product

    n, goals = world.n_blocks, world.map.goals
    dist = [world.map.distances_to(g) for g in goals]
    start = world.starts

    def h(state) -> int:
        return sum(dist[i].get(state[i], 10 ** 6) for i in range(n))

    best = {start: 0}
    parent: dict = {start: None}
    queue = [(h(start), 0, start)]
    while queue:
        _, g, state = heapq.heappop(queue)
        if g > best[state]:
            continue
        home = [state[i] == goals[i] for i in range(n)]
        if all(home):
            return _optimum_plan(parent, state, goals)
        cost = g + home.count(False)
        for acts in product(*[(None,) if home[i] else (None, *ACTIONS) for i in range(n)]):
            nxt = world.step(state, acts).positions
            if nxt != state and cost < best.get(nxt, cost + 1):
                best[nxt] = cost
                parent[nxt] = (state, acts)
                heapq.heappush(queue, (cost + h(nxt), cost, nxt))
    return None


def _optimum_plan(parent: dict, state, goals) -> JointOptimum:
    """The plan that reached ``state``, walked back through ``parent``, and its steps."""
    actions = []
    states = [state]
    while parent[state] is not None:
        state, acts = parent[state]
        actions.append(acts)
        states.append(state)
    actions.reverse()
    states.reverse()
    n = len(goals)
    block_steps = tuple(sum(1 for s in states[:-1] if s[i] != goals[i]) for i in range(n))
    return JointOptimum(sum(block_steps), block_steps, tuple(actions))
