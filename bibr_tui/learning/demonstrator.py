"""A scripted demonstrator: the best response of paper §IV-A, as key presses.

For the demonstrated agent(s) ``D`` — ``{i}`` in BIBR, ``{0, 1}`` in joint
mode — it searches joint states for the cheapest way to bring every agent of
``D`` to its goal while every other agent follows its fixed policy (or holds
when it has none). In BIBR this is exactly β^i[θ^{-i}] of §IV-A (the other
agent's policy is fixed); in joint mode the search runs over both agents'
actions.

Cost, compared lexicographically: (1) the sum over ``D`` of steps (ticks before
each agent is done), (2) turns, (3) bumps + collisions. A* with the admissible,
consistent heuristic "sum of grid distances to the goals" finds an optimum;
ties between equally cheap plans are broken by a seeded random draw, so the
demonstrator is deterministic for a seed. Agents move at constant speed (§V-A),
so an agent that must wait pushes against a wall or the other agent: the cost
counts that as bumps or collisions.
"""

from __future__ import annotations

import heapq
import itertools
import random
from collections.abc import Sequence

from bibr_tui.learning.rollout import Policy
from bibr_tui.world.dynamics import ACTIONS, DELTAS, Actions, Positions, step
from bibr_tui.world.maps import GridMap

KEYS = ({"up": "w", "down": "s", "left": "a", "right": "d"},
        {"up": "up", "down": "down", "left": "left", "right": "right"})


class NoBestResponse(Exception):
    """The demonstrated agent(s) cannot reach their goals against the other's policy."""


def plan_best_response(
    world: GridMap,
    positions: Positions,
    demonstrated: Sequence[int],
    others: Sequence[Policy | None],
    *,
    headings: tuple[str | None, str | None] = (None, None),
    seed: int = 0,
    max_expansions: int = 2_000_000,
) -> list[Actions]:
    """The cheapest sequence of joint headings for ``demonstrated`` (see module doc).

    ``others[j]`` drives agent ``j`` when ``j`` is not demonstrated (``None``:
    hold). Returned tuples hold the demonstrated agents' headings; other agents'
    entries are ``None`` (their policies act at run time). Raises
    :class:`NoBestResponse` when no plan exists.
    """
    demo = tuple(sorted(set(demonstrated)))
    goals = world.goals
    dist = [world.distances_to(goals[i]) for i in (0, 1)]
    rng = random.Random(seed)
    counter = itertools.count()

    def h(pos: Positions) -> int:
        return sum(dist[i].get(pos[i], 0) for i in demo)

    def finished(pos: Positions) -> bool:
        return all(pos[i] == goals[i] for i in demo)

    State = tuple  # (positions, heading0, heading1)
    start: State = (positions, headings[0], headings[1])
    best: dict[State, tuple[int, int, int]] = {start: (0, 0, 0)}
    parent: dict[State, tuple[State, Actions]] = {}
    # Entries: (f, turns, bumps, -steps, random tie-break, counter, state). Among equally good
    # entries the deepest goes first (fewer plateau expansions), then a seeded random draw.
    heap = [(h(positions), 0, 0, 0, rng.random(), next(counter), start)]
    expansions = 0
    while heap:
        f, turns, bumps, _, _, _, state = heapq.heappop(heap)
        pos, h0, h1 = state
        g = best[state]
        if (f - h(pos), turns, bumps) != g:
            continue  # stale entry
        if finished(pos):
            plan: list[Actions] = []
            while state in parent:
                state, acts = parent[state]
                plan.append(acts)
            plan.reverse()
            return plan
        expansions += 1
        if expansions > max_expansions:
            break
        steps = g[0] + sum(1 for i in demo if pos[i] != goals[i])
        choices = [ACTIONS if (i in demo and pos[i] != goals[i]) else (None,) for i in (0, 1)]
        other_act = [None, None]
        for j in (0, 1):
            if j not in demo and pos[j] != goals[j] and others[j] is not None:
                other_act[j] = others[j](pos)
        for a0 in choices[0]:
            for a1 in choices[1]:
                acts = (a0 if 0 in demo else other_act[0], a1 if 1 in demo else other_act[1])
                res = step(world, pos, acts)
                nt = turns + (a0 is not None and h0 is not None and a0 != h0) + (a1 is not None and h1 is not None and a1 != h1)
                nb = bumps + sum(res.bumped[i] + res.blocked[i] for i in demo)
                nh0 = a0 if a0 is not None else h0
                nh1 = a1 if a1 is not None else h1
                nxt = (res.positions, nh0, nh1)
                cost = (steps, nt, nb)
                old = best.get(nxt)
                if old is None or cost < old:
                    best[nxt] = cost
                    parent[nxt] = (state, (a0, a1))
                    heapq.heappush(heap, (steps + h(res.positions), nt, nb, -steps, rng.random(), next(counter), nxt))
    raise NoBestResponse(f"no way for agent(s) {list(demo)} to reach their goals from {positions}")


class ScriptedDemonstrator:
    """Yields one heading per demonstrated agent per tick, like a person pressing keys.

    In BIBR it follows an A* plan while the world does what the plan expects and
    plans again from the current state otherwise. In joint play it looks each tick
    up in the map's exact cost-to-go table (:class:`JointValues`).
    """

    def __init__(self, world: GridMap, demonstrated: Sequence[int], others: Sequence[Policy | None], *,
                 seed: int = 0):
        self.world = world
        self.demonstrated = tuple(demonstrated)
        self.others = tuple(others)
        self.seed = seed
        self._plan: list[Actions] = []
        self._expected: list[Positions] = []
        self._k = 0
        self.replans = 0
        self._joint: JointValues | None = None

    def _make_plan(self, positions: Positions, headings: tuple[str | None, str | None]) -> None:
        self._plan = plan_best_response(self.world, positions, self.demonstrated, self.others,
                                        headings=headings, seed=self.seed + self.replans)
        self._expected = []
        pos = positions
        for acts in self._plan:
            self._expected.append(pos)
            full = tuple(acts[i] if i in self.demonstrated else
                         (None if (self.others[i] is None or pos[i] == self.world.goals[i]) else self.others[i](pos))
                         for i in (0, 1))
            pos = step(self.world, pos, full).positions  # type: ignore[arg-type]
        self._k = 0

    def headings(self, positions: Positions, current: tuple[str | None, str | None] = (None, None)) -> Actions:
        """Headings for the next tick (``None`` for agents it does not drive)."""
        if len(self.demonstrated) == 2:
            if self._joint is None:
                self._joint = JointValues.of(self.world)
            return self._joint.best_headings(positions, current, self.seed)
        if self._k >= len(self._plan) or self._expected[self._k] != positions:
            if self._plan:
                self.replans += 1
            self._make_plan(positions, current)
        acts = self._plan[self._k]
        self._k += 1
        return acts


# --- joint play: an exact cost-to-go table -------------------------------------------------------

_JOINT_VALUES: dict[tuple, "JointValues"] = {}
_ACTION_NO = {a: k for k, a in enumerate(ACTIONS)}


class JointValues:
    """The exact joint cost-to-go of a map: for every joint state, the least sum of both agents'
    remaining steps (the demonstrator's first cost) over both agents' actions.

    Joint replanning with A* costs ~0.2 s per plan on the symmetric map (the doorway conflict
    widens the search), and a noisy simulated participant replans at every late turn. This table is
    computed once per map layout (cached per process): every transition of every joint state for
    all 16 joint actions, vectorised with NumPy, with the same rules as :func:`step` (a test
    compares them), then a Dijkstra over the reversed graph (scipy.sparse.csgraph). A best response
    is then one lookup per tick.
    """

    def __init__(self, world: GridMap):
        import numpy as np
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        self.world = world
        cells = world.free_cells
        self.index = {cell: k for k, cell in enumerate(cells)}
        F = len(cells)
        nxt = np.full((F, 4), -1, dtype=np.int64)
        for k, (r, c) in enumerate(cells):
            for a, act in enumerate(ACTIONS):
                dr, dc = DELTAS[act]
                nxt[k, a] = self.index.get((r + dr, c + dc), -1)
        g0, g1 = self.index[world.goals[0]], self.index[world.goals[1]]
        i, j = np.divmod(np.arange(F * F, dtype=np.int64), F)
        valid = i != j
        i, j = i[valid], j[valid]
        src_state = i * F + j
        done0, done1 = i == g0, j == g1
        cost = (~done0).astype(np.int64) + (~done1).astype(np.int64)
        srcs, dsts, ws = [], [], []
        for a0 in range(4):
            for a1 in range(4):
                t0 = np.where(done0, -2, nxt[i, a0])
                t1 = np.where(done1, -2, nxt[j, a1])
                m0, m1 = t0 >= 0, t1 >= 0
                both = m0 & m1
                clash = both & ((t0 == t1) | ((t0 == j) & (t1 == i)))
                b0 = clash | (m0 & ~m1 & (t0 == j))
                b1 = clash | (m1 & ~m0 & (t1 == i))
                ni = np.where(m0 & ~b0, t0, i)
                nj = np.where(m1 & ~b1, t1, j)
                keep = (cost > 0) & ((ni != i) | (nj != j))
                srcs.append(src_state[keep])
                dsts.append((ni * F + nj)[keep])
                ws.append(cost[keep])
        src = np.concatenate(srcs)
        dst = np.concatenate(dsts)
        w = np.concatenate(ws)
        pairs, first = np.unique(src * (F * F) + dst, return_index=True)  # one edge per (s, s')
        src, dst, w = src[first], dst[first], w[first]
        reverse = coo_matrix((w.astype(float), (dst, src)), shape=(F * F, F * F)).tocsr()
        self.values = dijkstra(reverse, directed=True, indices=g0 * F + g1)
        self.F = F

    @classmethod
    def of(cls, world: GridMap) -> "JointValues":
        key = (world.rows, world.goals)
        hit = _JOINT_VALUES.get(key)
        if hit is None:
            hit = _JOINT_VALUES[key] = cls(world)
        return hit

    def value(self, positions: Positions) -> float:
        return float(self.values[self.index[positions[0]] * self.F + self.index[positions[1]]])

    def best_headings(self, positions: Positions, headings: tuple[str | None, str | None],
                      seed: int) -> Actions:
        """Headings for the next tick on a cheapest way home: among the joint actions that keep
        the cost-to-go optimal, the fewest turns, then the fewest bumps and collisions, then a
        draw that is fixed for (seed, state, action) — so a state always gets the same answer."""
        import math

        world = self.world
        v = self.value(positions)
        if math.isinf(v):
            raise NoBestResponse(f"no way for both agents to reach their goals from {positions}")
        c = sum(1 for i in (0, 1) if positions[i] != world.goals[i])
        choices = [ACTIONS if positions[i] != world.goals[i] else (None,) for i in (0, 1)]
        best: list[tuple[tuple, Actions]] = []
        for a0 in choices[0]:
            for a1 in choices[1]:
                res = step(world, positions, (a0, a1))
                if res.positions == positions or c + self.value(res.positions) != v:
                    continue
                turns = sum(1 for a, h in ((a0, headings[0]), (a1, headings[1]))
                            if a is not None and h is not None and a != h)
                # ints only: str hashes are salted per process, and --jobs must not change results
                draw = hash((seed, positions, _ACTION_NO.get(a0, -1), _ACTION_NO.get(a1, -1)))
                key = (turns, sum(res.bumped) + sum(res.blocked), draw)
                best.append((key, (a0, a1)))
        best.sort()
        return best[0][1]
