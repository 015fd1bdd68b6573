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

In the pixel world (:mod:`bibr_tui.world.motion`) the demonstrator plans at the
level of cells and executes in pixels (:class:`PixelDemonstrator`): each tick it
takes the cell that holds each block's centre, asks the cell-level best response
which way to go from there (joint: the exact joint cost-to-go table; BIBR: the
shortest way around the cells the other block covers), and turns the block in
the middle of the turning window — when it is centred in its cell — as a person
aiming at the opening would. It also says how many ticks ahead each turn is due,
so that a simulated participant can be early or late (:mod:`bibr_tui.study.headless`).
"""

from __future__ import annotations

import heapq
import itertools
import random
from bisect import bisect_right
from collections.abc import Iterator, Sequence
from typing import NamedTuple

from bibr_tui.errors import NoBestResponse
from bibr_tui.learning.rollout import Policy, follow_policy
from bibr_tui.world.dynamics import ACTIONS, DELTAS, Actions, Positions, step
from bibr_tui.world.maps import Cell, GridMap
from bibr_tui.world.motion import Position, World, as_world

#: A state of the best-response search: (positions, heading of agent 0, heading of agent 1).
_State = tuple[Positions, str | None, str | None]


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
    cells = as_world(world)  # the cells model: done = at the goal cell
    dist = [world.distances_to(goals[i]) for i in (0, 1)]
    rng = random.Random(seed)
    counter = itertools.count()

    def h(pos: Positions) -> int:
        return sum(dist[i].get(pos[i], 0) for i in demo)

    start: _State = (positions, headings[0], headings[1])
    best: dict[_State, tuple[int, int, int]] = {start: (0, 0, 0)}
    parent: dict[_State, tuple[_State, Actions]] = {}
    # Entries: (f, turns, bumps, -steps, random tie-break, counter, state). Among equally good
    # entries the deepest goes first (fewer plateau expansions), then a seeded random draw.
    heap = [(h(positions), 0, 0, 0, rng.random(), next(counter), start)]
    expansions = 0
    while heap:
        f, turns, bumps, _, _, _, state = heapq.heappop(heap)
        pos = state[0]
        g = best[state]
        if (f - h(pos), turns, bumps) != g:
            continue  # stale entry
        if all(pos[i] == goals[i] for i in demo):
            return _plan_to(state, parent)
        expansions += 1
        if expansions > max_expansions:
            break
        steps = g[0] + sum(1 for i in demo if pos[i] != goals[i])
        for acts, nxt, nt, nb in _successors(world, cells, demo, others, state, turns, bumps):
            cost = (steps, nt, nb)
            old = best.get(nxt)
            if old is None or cost < old:
                best[nxt] = cost
                parent[nxt] = (state, acts)
                heapq.heappush(heap, (steps + h(nxt[0]), nt, nb, -steps, rng.random(), next(counter), nxt))
    raise NoBestResponse(f"no way for agent(s) {list(demo)} to reach their goals from {positions}")


def _plan_to(state: _State, parent: dict[_State, tuple[_State, Actions]]) -> list[Actions]:
    """The joint headings that led from the search's start to ``state``, first to last."""
    plan: list[Actions] = []
    while state in parent:
        state, acts = parent[state]
        plan.append(acts)
    plan.reverse()
    return plan


def _successors(world: GridMap, cells: World, demo: tuple[int, ...], others: Sequence[Policy | None],
                state: _State, turns: int, bumps: int) -> Iterator[tuple[Actions, _State, int, int]]:
    """Each way on from ``state``: the demonstrated agents' headings (every heading for an agent of
    ``demo`` not yet home, ``None`` for one at its goal or not demonstrated, whose policy or hold moves
    it), the state it leads to, and the running turns and bumps + collisions of ``demo``."""
    pos, h0, h1 = state
    goals = world.goals
    choices = [ACTIONS if (i in demo and pos[i] != goals[i]) else (None,) for i in (0, 1)]
    other_act = [None if j in demo else follow_policy(cells, j, others[j], pos) for j in (0, 1)]
    for a0 in choices[0]:
        for a1 in choices[1]:
            acts = (a0 if 0 in demo else other_act[0], a1 if 1 in demo else other_act[1])
            res = step(world, pos, acts)
            nt = turns + (a0 is not None and h0 is not None and a0 != h0) + (a1 is not None and h1 is not None and a1 != h1)
            nb = bumps + sum(res.bumped[i] + res.blocked[i] for i in demo)
            nh0 = a0 if a0 is not None else h0
            nh1 = a1 if a1 is not None else h1
            yield (a0, a1), (res.positions, nh0, nh1), nt, nb


class ScriptedDemonstrator:
    """Yields one heading per demonstrated agent per tick, like a person pressing keys.

    In BIBR it follows an A* plan while the world does what the plan expects and
    plans again from the current state otherwise. In joint play it looks each tick
    up in the map's exact cost-to-go table (:class:`JointValues`).
    """

    def __new__(cls, world: World | GridMap, demonstrated: Sequence[int], others: Sequence[Policy | None], *,
                seed: int = 0, temperature: float = 0.0):
        if cls is ScriptedDemonstrator and as_world(world).n_blocks > 2:
            return GroupDemonstrator(as_world(world), demonstrated, others, seed=seed, temperature=temperature)
        if cls is ScriptedDemonstrator and as_world(world).pixels:
            return PixelDemonstrator(as_world(world), demonstrated, others, seed=seed, temperature=temperature)
        return super().__new__(cls)

    def __init__(self, world: World | GridMap, demonstrated: Sequence[int], others: Sequence[Policy | None], *,
                 seed: int = 0, temperature: float = 0.0):
        self.world = as_world(world).map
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
        cells = as_world(self.world)
        pos = positions
        for acts in self._plan:
            self._expected.append(pos)
            full = tuple(acts[i] if i in self.demonstrated else follow_policy(cells, i, self.others[i], pos)
                         for i in (0, 1))
            pos = step(self.world, pos, full).positions  # type: ignore[arg-type]
        self._k = 0

    def intents(self, positions: Positions, current: tuple[str | None, str | None] = (None, None)
                ) -> tuple["Intent | None", "Intent | None"]:
        """What each demonstrated block should do (cells: every heading is due this tick)."""
        acts = self.headings(positions, current)
        return tuple(Intent(acts[i], 0, True) if i in self.demonstrated and acts[i] is not None else None
                     for i in (0, 1))  # type: ignore[return-value]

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
        #: per (state, headings): the candidates of best_headings and the softmax's options, and the
        #: softmax's choices and weights at the last temperature asked (a state recurs across
        #: demonstrations, and participants)
        self._best: dict[tuple, list[tuple[int, int, str | None, str | None]]] = {}
        self._options: dict[tuple, list[tuple[float, Actions]]] = {}
        self._softmax: dict[tuple, tuple[list, list[float]] | None] = {}
        self._softmax_t: float | None = None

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
        if c == 0:
            return (None, None)
        candidates = self._best.get((positions, headings))
        if candidates is None:
            candidates = self._best[(positions, headings)] = self._best_candidates(positions, headings, v, c)
        best = []
        for turns, bumps, a0, a1 in candidates:
            # ints only: str hashes are salted per process, and --jobs must not change results
            draw = hash((seed, positions, _ACTION_NO.get(a0, -1), _ACTION_NO.get(a1, -1)))
            best.append(((turns, bumps, draw), (a0, a1)))
        best.sort()
        return best[0][1]

    def _best_candidates(self, positions: Positions, headings: tuple[str | None, str | None], v: float,
                         c: int) -> list[tuple[int, int, str | None, str | None]]:
        """The joint actions that keep the cost-to-go optimal, each with its turns and bumps + collisions."""
        world = self.world
        choices = [ACTIONS if positions[i] != world.goals[i] else (None,) for i in (0, 1)]
        out = []
        for a0 in choices[0]:
            for a1 in choices[1]:
                res = step(world, positions, (a0, a1))
                if res.positions == positions or c + self.value(res.positions) != v:
                    continue
                turns = sum(1 for a, h in ((a0, headings[0]), (a1, headings[1]))
                            if a is not None and h is not None and a != h)
                out.append((turns, sum(res.bumped) + sum(res.blocked), a0, a1))
        return out

    def softmax_headings(self, positions: Positions, headings: tuple[str | None, str | None],
                         rng: random.Random, temperature: float) -> Actions:
        """Headings drawn by :func:`softmax_pick` over every joint action that moves a block: the
        energy is the excess cost-to-go (the steps it adds to the cheapest way home, 0 on a cheapest
        way; a block that waits adds 1) plus the turns it takes. Temperature 0: :meth:`best_headings`."""
        import math

        if temperature <= 0:
            return self.best_headings(positions, headings, 0)
        world = self.world
        v = self.value(positions)
        if math.isinf(v):
            raise NoBestResponse(f"no way for both agents to reach their goals from {positions}")
        c = sum(1 for i in (0, 1) if positions[i] != world.goals[i])
        if c == 0:
            return (None, None)
        if temperature != self._softmax_t:  # one participant's temperature at a time (bounded memory)
            self._softmax, self._softmax_t = {}, temperature
        key = (positions, headings)
        table = self._softmax.get(key, False)
        if table is False:
            options = self._options.get(key)
            if options is None:
                options = self._options[key] = self._softmax_options(positions, headings, v, c)
            table = self._softmax[key] = softmax_table(options, temperature)
        return softmax_draw(table, rng)

    def _softmax_options(self, positions: Positions, headings: tuple[str | None, str | None], v: float,
                         c: int) -> list[tuple[float, Actions]]:
        """The options of :meth:`softmax_headings`: (energy, joint action), in a fixed order."""
        import math

        world = self.world
        choices = [ACTIONS if positions[i] != world.goals[i] else (None,) for i in (0, 1)]
        options = []
        for a0 in choices[0]:
            for a1 in choices[1]:
                res = step(world, positions, (a0, a1))
                nv = self.value(res.positions)
                if res.positions == positions or math.isinf(nv):
                    continue
                turns = sum(1 for a, h in ((a0, headings[0]), (a1, headings[1]))
                            if a is not None and h is not None and a != h)
                options.append((c + nv - v + turns, (a0, a1)))
        return options


def softmax_pick(options: list[tuple[float, object]], rng: random.Random, temperature: float):
    """One of ``options`` (``(energy, choice)``, in a fixed order) with probability proportional to
    exp(-(energy - least energy) / temperature): a Boltzmann (Luce) choice rule. Temperature 0 or less:
    the first option of least energy."""
    if not options:
        return None
    if temperature <= 0:
        low = min(e for e, _ in options)
        return next(c for e, c in options if e == low)
    return softmax_draw(softmax_table(options, temperature), rng)


def softmax_table(options: list[tuple[float, object]], temperature: float) -> tuple[list, list[float]] | None:
    """The choices and weights of :func:`softmax_pick` at a temperature above 0 (None: no options)."""
    import math

    if not options:
        return None
    low = min(e for e, _ in options)
    return [c for _, c in options], [math.exp(-(e - low) / temperature) for e, _ in options]


def softmax_draw(table: tuple[list, list[float]] | None, rng: random.Random):
    """One choice of a :func:`softmax_table` (None for none)."""
    if table is None:
        return None
    return rng.choices(table[0], weights=table[1])[0]


# --- the pixel world: plan in cells, execute in pixels ------------------------------------------------

class Intent(NamedTuple):
    """A heading a demonstrated block should take: ``due`` ticks from now (0: now). ``planned``: it was
    foreseeable (a turn at a cell's middle), as opposed to a correction after a surprise (a bump, a
    block that is out of line)."""

    heading: str
    due: int
    planned: bool


#: ``Intent(a, 0, True)`` of each action, made once (most ticks' answer: keep going, or turn now)
_NOW = {a: Intent(a, 0, True) for a in ACTIONS}

_SIGN = {"up": -1, "down": 1, "left": -1, "right": 1}
_CELL_STEP = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}


def _world_table(world: World, name: str) -> dict:
    """The demonstrators' table ``name`` of answers that depend on the world alone (a position's cells, a
    cell's moves), kept on the world: the demonstrations of a game share it (each had its own, refilled
    every demonstration)."""
    return world.__dict__.setdefault(f"_demonstrator_{name}", {})


class PixelDemonstrator:
    """The scripted demonstrator of the pixel world (module docstring).

    Per tick and demonstrated block: the cell ``C`` of its centre; the cell-level heading ``a`` from
    ``C`` (cached per situation, so a lookup happens when a block changes cell); then, in pixels:

    - the block must be *in line* with ``C`` across ``a`` (its cross coordinate within the 12 px
      band of ``C``) to go that way; if it is and it is already moving across, the turn is due when
      it is centred in ``C`` (the middle of the turning window);
    - if it is not in line and its heading brings it into line, the turn is due at the centre too;
      otherwise (pushed into a wall after an early turn, or past the opening after a late one) the
      correction is to head back towards the centre of ``C`` — unplanned;
    - in its goal cell, it heads on until it lies inside.
    """

    def __init__(self, world: World, demonstrated: Sequence[int], others: Sequence[Policy | None], *,
                 seed: int = 0, temperature: float = 0.0):
        self.world = world
        self.grid = world.map
        #: the softmax temperature of route choices (cell steps of cost-to-go; 0: the cheapest, as always)
        self.temperature = temperature
        self._rng = random.Random(f"softmax:{seed}")  # a stream of its own (the participant draws from seed)
        self._visits: dict[tuple, int] = {}
        self._held: dict[object, int] = {}  # ticks the current visit of each chooser has lasted
        # functions of the world alone, kept in tables of the world (shared by a game's demonstrations)
        self._moves_of: dict[Cell, list[tuple[str, Cell]]] = _world_table(world, "moves_of")
        self._under: dict[Position, frozenset[Cell]] = _world_table(world, "under")  # the cells a block covers
        #: of those, not this block's cell
        self._blocked: dict[tuple[Position, Cell], frozenset[Cell]] = _world_table(world, "blocked")
        self._last: dict[object, tuple] = {}
        self.demonstrated = tuple(demonstrated)
        self.others = tuple(others)
        self.seed = seed
        self.replans = 0
        m = world.motion
        self._cp, self._step = m.cell_px, m.step_px
        self._slack = m.cell_px - m.block_px
        self._centre = self._slack // 2
        #: a drawn route choice holds for at most two cell steps' time: a block crosses a cell in one, so
        #: only a wait lasts longer, and a wait for a block that never moves must not last for good
        self._hold_ticks = 2 * -(-m.cell_px // m.step_px)
        self._cache: dict[tuple, tuple[str | None, str | None]] = {}
        self._joint: JointValues | None = None
        #: GroupDemonstrator: the others' predicted cells per (positions, group), and the cells a set of
        #: blocks covers per their positions
        self._predictions: dict[tuple, tuple[list[set[Cell]], frozenset[Cell]]] = {}
        self._covers: dict[tuple[Position, ...], frozenset[Cell]] = {}

    # --- cell level ------------------------------------------------------------------------------
    def _cell_actions(self, positions: Positions, current: tuple[str | None, str | None],
                      cells: tuple[Cell, Cell] | None = None, done: tuple[bool, bool] | None = None
                      ) -> tuple[str | None, str | None]:
        """The cell-level step of each demonstrated block (``cells``, ``done``: the blocks' cells and
        whether each is home, when the caller has them: :meth:`intents`)."""
        w = self.world
        if cells is None or done is None:
            cells = (w.cell_of(positions[0]), w.cell_of(positions[1]))
            done = (w.done(0, positions[0]), w.done(1, positions[1]))
        if len(self.demonstrated) == 2 and cells[0] != cells[1]:
            first = self._first_visit("joint", (cells, done))
            key = ("joint", cells, done, None if first else current, first)
            hit = self._cache.get(key)
            if hit is None:
                if self._joint is None:
                    self._joint = JointValues.of(self.grid)
                try:
                    if first:
                        hit = self._joint.softmax_headings(cells, current, self._rng, self.temperature)
                    else:
                        hit = self._joint.best_headings(cells, current, self.seed)
                except NoBestResponse:
                    hit = (current[0], current[1])
                self._cache[key] = hit
            return hit
        out: list[str | None] = [None, None]
        for i in self.demonstrated:
            other = 1 - i
            if self.others[other] is not None and not done[other]:
                # the other block moves by its policy: plan around where it will be
                first = self._first_visit(i, (cells[i], cells[other]))
                key = ("bibr", i, cells[i], cells[other], None if first else current[i], first)
                hit = self._cache.get(key)
                if hit is None:
                    hit = (self._space_time_step(i, positions, cells[i], current[i], first), None)
                    self._cache[key] = hit
                out[i] = hit[0]
                continue
            blocked = self._blocked.get((positions[other], cells[i]))
            if blocked is None:  # the cells the other block covers, but this block's own
                blocked = self._blocked[(positions[other], cells[i])] = frozenset(
                    c for c in w.cells_under(positions[other]) if c != cells[i])
            first = self._first_visit(i, (cells[i], blocked))
            key = ("solo", i, cells[i], blocked, None if first else current[i], first)
            hit = self._cache.get(key)
            if hit is None:
                step = self._solo_softmax if first else self._solo_step
                hit = (step(i, cells[i], blocked, current[i]), None)
                self._cache[key] = hit
            out[i] = hit[0]
        return (out[0], out[1])

    def _first_visit(self, who: object, state: tuple) -> bool:
        """Whether a softmax route choice is due for ``who`` in ``state``: the temperature is above 0 and
        this is the demonstration's first visit of the state (a visit lasts while the state stays, for at
        most two cell steps' time: then it counts as visited again). A state visited again gets the
        cheapest way, so a demonstration never loops, nor waits, for good."""
        if self.temperature <= 0:
            return False
        visits, key = self._visits, (who, state)
        if self._last.get(who) != state:
            self._last[who] = state
            visits[key] = visits.get(key, 0) + 1
            held = 1
        else:
            held = self._held[who] + 1
        if held > self._hold_ticks:  # held too long (a wait for a block that stays put):
            visits[key] += 1         # the state counts as visited again: the cheapest way
            held = 0
        self._held[who] = held
        return visits[key] == 1

    def _solo_softmax(self, i: int, cell: Cell, blocked: frozenset[Cell], heading: str | None) -> str | None:
        """One cell step drawn by :func:`softmax_pick` over the neighbouring cells: the energy of a step
        is its excess cost-to-go (1 + the neighbour's distance - this cell's, in cell steps) plus 1 for
        a turn."""
        goal = self.grid.goals[i]
        if cell == goal:
            return None
        dist = self.grid.distances_to(goal, blocked)
        here = dist.get(cell)
        if here is None:
            return heading
        options = []
        for a, (dr, dc) in _CELL_STEP.items():
            d = dist.get((cell[0] + dr, cell[1] + dc))
            if d is not None:
                options.append((1 + d - here + (heading is not None and a != heading), a))
        return softmax_pick(options, self._rng, self.temperature)

    #: how far ahead (in cells crossed) the BIBR demonstrator foresees the other block
    LOOKAHEAD_CELLS = 10

    def _space_time_step(self, i: int, positions: Positions, cell: Cell, heading: str | None,
                         softmax: bool = False) -> str | None:
        """The first cell step of the quickest way to the goal around the other block's *predicted*
        path: its policy rolled forward while this block stays where it is (the policy is fixed,
        §IV-A), cell by cell in time; waiting is pushing against a wall of the current cell. Beyond
        the look-ahead the other block is taken to stay where the prediction leaves it. ``softmax``:
        the first step is drawn by :func:`softmax_pick`, the energy of each being the ticks of cells it
        adds to the quickest arrival plus 1 for a turn (a wait counts as keeping the heading)."""
        goal = self.grid.goals[i]
        if cell == goal:
            return None
        if not softmax:
            first = self._quickest_first(i, positions, cell, goal)
        else:
            occupied, rest = self._predicted(i, positions, cell)
            options = [(a, n) for a, n in self._moves(cell) if n not in occupied[1]]
            arrive = self._arrivals_from([n for _, n in options], occupied, rest, goal)
            moves = [(arrive[n], a) for a, n in options if n in arrive]
            here = self.grid.distances_to(goal).get(cell)
            if min((t for t, a in moves if a != "wait"), default=None) == here:
                moves = [(t, a) for t, a in moves if a != "wait"]  # the way is clear: nothing to wait for
            options = [(t + (heading is not None and a not in (heading, "wait")), a) for t, a in moves]
            first = softmax_pick(options, self._rng, self.temperature)
        if first is None:
            return self._solo_step(i, cell, frozenset(), heading)
        if first != "wait":
            return first
        # wait: push against a wall of this cell (the current heading first)
        free = self.grid.free
        walls = [a for a, (dr, dc) in _CELL_STEP.items() if (cell[0] + dr, cell[1] + dc) not in free]
        return heading if heading in walls else walls[0]

    def _quickest_first(self, i: int, positions: Positions, cell: Cell, goal: Cell) -> str | None:
        """The first step of :meth:`_arrival`'s quickest way from ``cell`` around the prediction (None: no
        way), kept for the other block's forest with the prediction (:meth:`_predicted`)."""
        def first() -> str | None:
            best = self._arrival({cell: None}, 0, *self._predicted(i, positions, cell), goal)
            return None if best is None else best[1]

        return self._kept(i, ("first", i, positions, self.LOOKAHEAD_CELLS), first)

    def _kept(self, i: int, key: tuple, compute):
        """``compute()``, kept in :meth:`_look_ahead_table` under ``key`` when there is one."""
        table = self._look_ahead_table(i)
        if table is None:
            return compute()
        if key not in table:
            table[key] = compute()
        return table[key]

    def _look_ahead_table(self, i: int) -> dict | None:
        """The look-ahead's answers around the other block's policy, when it is a forest: functions of the
        policy, the positions and the map alone (the forest is a fixed function of the joint state), so
        the demonstrations of a game that meet a state again share them (about 60 % of a BIBR
        participant's look-aheads). None for another policy (a callable is not known to be one)."""
        policy = self.others[1 - i]
        if getattr(policy, "region", None) is None:
            return None
        tables = _world_table(self.world, "look_ahead")
        hit = tables.get(id(policy))
        if hit is None or hit[0] is not policy:  # the policy held in the entry: its id is not reused
            hit = tables[id(policy)] = (policy, {})
        return hit[1]

    def _predicted(self, i: int, positions: Positions, cell: Cell) -> tuple[list[set[Cell]], dict[Cell, int]]:
        """The cells the other block covers around each cell-step T of the look-ahead, and the grid
        distances to block ``i``'s goal around where the prediction leaves it (do not mutate: kept for the
        other block's forest, :meth:`_look_ahead_table`)."""
        return self._kept(i, ("predicted", i, positions, self.LOOKAHEAD_CELLS),
                          lambda: self._predict(i, positions, cell))

    def _predict(self, i: int, positions: Positions, cell: Cell) -> tuple[list[set[Cell]], dict[Cell, int]]:
        """:meth:`_predicted`, computed."""
        w = self.world
        span = w.motion.ticks_per_cell
        horizon = self.LOOKAHEAD_CELLS * span
        path = self._other_path(i, positions, horizon)
        under = self._under
        # the path as runs of ticks that cover the same cells (a block crosses a cell in 15 ticks): each
        # run's first tick and its cells; a cell-step's cells are the union of the runs its ticks meet
        starts: list[int] = []
        runs: list[frozenset[Cell]] = []
        prev = None
        for k, p in enumerate(path):
            c = under.get(p)
            if c is None:
                c = under[p] = frozenset(w.cells_under(p))
            if c != prev:
                starts.append(k)
                runs.append(c)
                prev = c
        occupied: list[set[Cell]] = []
        for T in range(self.LOOKAHEAD_CELLS + 1):
            lo, hi = max(0, (T - 1) * span), min(horizon, (T + 1) * span)
            occupied.append(set().union(*runs[bisect_right(starts, lo) - 1:bisect_right(starts, hi)]))
        final = frozenset(c for c in runs[-1] if c != cell)
        return occupied, self.grid.distances_to(self.grid.goals[i], final)

    def _other_path(self, i: int, positions: Positions, horizon: int) -> list[Position]:
        """The other block's positions over ``horizon`` ticks from ``positions``, its policy rolled forward
        while block ``i`` stays where it is (:meth:`World.step`'s rules for one mover: a move that does
        not fit, or that would overlap block ``i``, is refused). The policy is a function of the joint
        state and block ``i`` stays: once a tick leaves the other block where it was, so does every
        later one."""
        w = self.world
        other = 1 - i
        policy = self.others[other]
        if getattr(policy, "region", None) is not None:
            return self._other_path_by_regions(i, positions, horizon)
        mine = positions[i]
        pos = list(positions)
        p = positions[other]
        path = [p]
        for _ in range(horizon):
            a = follow_policy(w, other, policy, (pos[0], pos[1]))
            if a is not None:
                t = w.moved(p, a)
                if w.fits(t) and not w.overlap(t, mine):
                    p = pos[other] = t
                    path.append(p)
                    continue
            path.extend([p] * (horizon + 1 - len(path)))  # refused or holding: the same from now on
            break
        return path

    def _other_path_by_regions(self, i: int, positions: Positions, horizon: int) -> list[Position]:
        """:meth:`_other_path` for a :class:`~bibr_tui.learning.policy.ForestPolicy`: the forest is asked
        again only when the other block leaves the box of states its last answer holds for
        (:meth:`~bibr_tui.learning.policy.ForestPolicy.region`; only the other block's features change)."""
        w = self.world
        other = 1 - i
        policy = self.others[other]
        mine = positions[i]
        p = positions[other]
        path = [p]
        k = 0 if policy.own is not None else 2 * other  # the other block's features in the forest's row
        a, lo0, lo1, hi0, hi1 = None, 0.0, 0.0, -1.0, -1.0  # an empty box: the first tick asks
        done, moved, fits, region = w.done, w.moved, w.fits, policy.region
        b, (mx, my) = w.motion.block_px, mine  # World.overlap of two pixel blocks, inline
        box = w.goal_boxes[other] if w.goal_boxes is not None else None  # and World.done
        for _ in range(horizon):
            if (box[0] <= p[0] <= box[2] and box[1] <= p[1] <= box[3]) if box is not None else done(other, p):
                break
            if not (lo0 < p[0] <= hi0 and lo1 < p[1] <= hi1):
                a, lo, hi = region((mine, p) if other == 1 else (p, mine))
                lo0, lo1, hi0, hi1 = lo[k], lo[k + 1], hi[k], hi[k + 1]
            t = moved(p, a)
            if not fits(t) or (abs(t[0] - mx) < b and abs(t[1] - my) < b):
                break
            p = t
            path.append(p)
        path.extend([p] * (horizon + 1 - len(path)))  # refused or holding: the same from now on
        return path

    def _moves(self, c: Cell) -> list[tuple[str, Cell]]:
        """The options from cell ``c``: wait (if a wall is there to push against), then each free neighbour
        (cached: a map's cells do not change)."""
        hit = self._moves_of.get(c)
        if hit is not None:
            return hit
        free = self.grid.free
        options = self._moves_of[c] = []
        if any((c[0] + dr, c[1] + dc) not in free for dr, dc in _CELL_STEP.values()):
            options.append(("wait", c))
        for a, (dr, dc) in _CELL_STEP.items():
            n = (c[0] + dr, c[1] + dc)
            if n in free:
                options.append((a, n))
        return options

    def _arrivals_from(self, starts: list[Cell], occupied: list[set[Cell]], rest: dict[Cell, int],
                       goal: Cell) -> dict[Cell, int]:
        """The earliest arrival at ``goal`` from each cell of ``starts`` at cell-step 1: the cell-step at
        which a way first reaches the goal before the look-ahead's end, or at its end the end plus the
        grid distance ``rest`` beyond it (the same rules as :meth:`_arrival`). One forward pass over
        the time-expanded cells for every start at once, each start a bit of a mask per cell; a start
        that reaches the goal is dropped from the masks (any later way costs more)."""
        L = self.LOOKAHEAD_CELLS
        layer: dict[Cell, int] = {}
        for k, n in enumerate(starts):
            layer[n] = layer.get(n, 0) | 1 << k
        out: dict[Cell, int] = {}
        settled = 0
        moves = self._moves_of
        for T in range(1, L):
            m = layer.pop(goal, 0) & ~settled
            if m:
                settled |= m
                for k, n in enumerate(starts):
                    if m >> k & 1:
                        out[n] = T
            blocked = occupied[T + 1]
            nxt: dict[Cell, int] = {}
            for c, m in layer.items():
                m &= ~settled
                if not m:
                    continue
                options = moves.get(c) or self._moves(c)
                for _, n in options:
                    if n not in blocked:
                        nxt[n] = nxt.get(n, 0) | m
            layer = nxt
        for c, m in layer.items():  # at the look-ahead's end: beyond it the grid distance
            d = rest.get(c)
            m &= ~settled
            if d is None or not m:
                continue
            for k, n in enumerate(starts):
                if m >> k & 1 and (n not in out or L + d < out[n]):
                    out[n] = L + d
        return out

    def _arrival(self, layer: dict[Cell, str | None], T0: int, occupied: list[set[Cell]], rest: dict[Cell, int],
                 goal: Cell) -> tuple[int, str | None] | None:
        """Layered BFS over (cell, T) from ``layer`` at cell-step ``T0`` (each cell: the first step that
        reached it): the earliest arrival at ``goal`` and its first step, or None."""
        best: tuple[int, str | None] | None = None
        for T in range(T0, self.LOOKAHEAD_CELLS + 1):
            if goal in layer:
                return (T, layer[goal])
            if T == self.LOOKAHEAD_CELLS:
                # beyond the look-ahead the other block stays where the prediction leaves it
                for c, first in sorted(layer.items()):
                    d = rest.get(c)
                    if d is not None and (best is None or T + d < best[0]):
                        best = (T + d, first)
                break
            nxt: dict[Cell, str | None] = {}
            blocked, moves = occupied[T + 1], self._moves_of
            for c, first in sorted(layer.items()):
                for a, n in moves.get(c) or self._moves(c):
                    if n in blocked or n in nxt:
                        continue
                    nxt[n] = first if first is not None else a
            layer = nxt
            if not layer:
                break
        return best

    def _solo_step(self, i: int, cell: Cell, blocked: frozenset[Cell], heading: str | None) -> str | None:
        """One cell step on a shortest way around ``blocked``; the current heading first, then a draw
        fixed by (seed, cell). ``None``: at the goal cell, or no way (keep going: a push or a wait)."""
        goal = self.grid.goals[i]
        if cell == goal:
            return None
        dist = self.grid.distances_to(goal, blocked)
        here = dist.get(cell)
        if here is None:
            return heading
        best = []
        for a, (dr, dc) in _CELL_STEP.items():
            n = (cell[0] + dr, cell[1] + dc)
            if dist.get(n) == here - 1:
                best.append((a != heading, hash((self.seed, cell, ACTIONS.index(a))), a))
        return min(best)[2] if best else heading

    # --- pixel level -----------------------------------------------------------------------------
    def intents(self, positions: Positions, current: tuple[str | None, str | None] = (None, None)
                ) -> tuple[Intent | None, Intent | None]:
        w = self.world
        p0, p1 = positions
        cells = (w.cell_of(p0), w.cell_of(p1))
        boxes = w.goal_boxes
        if boxes is not None and len(boxes) == 2:  # World.done of two pixel blocks, inline
            (gx0, gy0, gx1, gy1), (hx0, hy0, hx1, hy1) = boxes
            done = (gx0 <= p0[0] <= gx1 and gy0 <= p0[1] <= gy1, hx0 <= p1[0] <= hx1 and hy0 <= p1[1] <= hy1)
        else:
            done = (w.done(0, p0), w.done(1, p1))
        acts = self._cell_actions(positions, current, cells, done)
        out: list[Intent | None] = [None, None]
        for i in self.demonstrated:
            if done[i]:
                continue
            out[i] = self._execute(i, positions[i], cells[i], acts[i], current[i])
        return (out[0], out[1])

    def _execute(self, i: int, pos: tuple[int, int], cell: Cell, a: str | None, h: str | None) -> Intent | None:
        cp, step, slack, centre = self._cp, self._step, self._slack, self._centre
        x, y = pos
        lo_x, lo_y = cell[1] * cp, cell[0] * cp
        if a is None:
            # in the goal cell: head on until the block lies inside it
            if cell != self.grid.goals[i]:
                return None if h is None else Intent(h, 0, False)
            for coord, lo, neg, posd in ((x, lo_x, "left", "right"), (y, lo_y, "up", "down")):
                if coord < lo:
                    return Intent(posd, 0, h != posd)
                if coord > lo + slack:
                    return Intent(neg, 0, h != neg)
            return None
        horizontal = a in ("left", "right")
        cross, lo = (y, lo_y) if horizontal else (x, lo_x)
        cross_moves = (h in ("up", "down")) if horizontal else (h in ("left", "right"))
        to_centre = lo + centre - cross
        if h == a:
            if self.world.fits(self.world.moved(pos, a)) or lo <= cross <= lo + slack:
                return _NOW[a]
            # pushing into a wall out of line (an early turn): back towards the middle of the cell
            return Intent(self._towards(horizontal, to_centre), 0, False)
        if h is None or not cross_moves:
            return _NOW[a]  # the first key, or a reversal
        # moving across ``a``'s direction: turn in the middle of the window
        if to_centre != 0 and (to_centre > 0) == (_SIGN[h] > 0):
            return Intent(a, abs(to_centre) // step, True)
        if lo <= cross <= lo + slack:
            return _NOW[a]
        # past the opening (a late turn): back towards it
        return Intent(self._towards(horizontal, to_centre), 0, False)

    @staticmethod
    def _towards(horizontal: bool, delta: int) -> str:
        if horizontal:  # the cross coordinate is y
            return "down" if delta > 0 else "up"
        return "right" if delta > 0 else "left"

    def headings(self, positions: Positions, current: tuple[str | None, str | None] = (None, None)) -> Actions:
        """Noiseless key presses: each intent at the tick it is due (else the current heading)."""
        out: list[str | None] = [None, None]
        for i, it in enumerate(self.intents(positions, current)):
            if it is not None:
                out[i] = it.heading if it.due == 0 else current[i]
        return (out[0], out[1])


# --- three and four blocks: the taught group against the others' predicted paths -------------------------

#: the arrival of a block with no way home (more cell-steps than any way has)
NO_WAY = 10 ** 6


class GroupDemonstrator(PixelDemonstrator):
    """The scripted demonstrator of a world of 3 or 4 blocks (issue 26; both motion models): a best
    response of the round's taught group (one block, or two: one per hand) against the predicted paths
    of the other blocks, each following its learned policy or holding while untaught (θ₀).

    Per tick and cell-level situation (every block's cell and whether it is home; cached as in two-block
    BIBR): the other blocks are rolled forward together by :meth:`World.step` for
    ``LOOKAHEAD_CELLS`` cell-steps with the taught blocks holding (their policies are functions of the
    joint state, so once a tick leaves them all where they are, so does every later one), and each
    taught block takes the first step of its quickest way home around the cells they cover, cell by
    cell in time (:meth:`_space_time_path`, the two-block look-ahead's layered search with the path
    kept); beyond the look-ahead the others stay where the prediction leaves them. A group of two is
    planned one block after the other: the second around the others *and* the first's planned cells;
    both orders are tried and the one with the fewer total cell-steps home kept (ties: the group's
    order). That is a prioritised plan, not the exact joint best response of two-block joint play (its
    cost-to-go table over the joint states of two blocks has no room for moving others). The pixel
    world executes the cell steps as two-block play does (:meth:`PixelDemonstrator._execute`); in the
    cells model every step is due at once. With a temperature (model 2's varied routes) each taught
    block's first step at a first visit is drawn by :func:`softmax_pick` over its options' arrivals, in
    the group's order."""

    def intents(self, positions: Positions, current: tuple[str | None, ...] = ()) -> tuple[Intent | None, ...]:
        w = self.world
        current = tuple(current) or (None,) * len(positions)
        acts = self._group_actions(positions, current)
        out: list[Intent | None] = [None] * len(positions)
        banned = dict(self._touching(positions, self.demonstrated, current)) if w.pixels else {}
        for i in self.demonstrated:
            if w.done(i, positions[i]):
                continue
            if w.pixels:
                it = self._execute(i, positions[i], w.cell_of(positions[i]), acts[i], current[i])
                ban = banned.get(i, frozenset())
                if it is not None and (it.heading if it.due == 0 else current[i]) in ban:
                    it = self._back_off(ban)  # the turn its plan wants is not due yet: out of the way first
                out[i] = it
            elif acts[i] is not None:
                out[i] = Intent(acts[i], 0, True)
        return tuple(out)

    def _can_move(self, positions: Positions, j: int, heading: str) -> bool:
        """Whether block ``j`` moves with ``heading`` while every other block holds."""
        acts = tuple(heading if k == j else None for k in range(len(positions)))
        return self.world.step(tuple(positions), acts).positions[j] != positions[j]

    @staticmethod
    def _back_off(banned: frozenset[str]) -> Intent | None:
        """Away from a block that touches it, at once: the opposite of a banned step (none when both ways
        along that axis are banned: it holds its heading)."""
        for a, back in (("left", "right"), ("right", "left"), ("up", "down"), ("down", "up")):
            if a in banned and back not in banned:
                return Intent(back, 0, False)
        return None

    def headings(self, positions: Positions, current: tuple[str | None, ...] = ()) -> Actions:
        current = tuple(current) or (None,) * len(positions)
        out: list[str | None] = [None] * len(positions)
        for i, it in enumerate(self.intents(positions, current)):
            if it is not None:
                out[i] = it.heading if it.due == 0 else current[i]
        return tuple(out)

    def _group_actions(self, positions: Positions, current: tuple[str | None, ...]) -> tuple[str | None, ...]:
        """The cell-level heading of each taught block not yet home (None for every other block)."""
        w = self.world
        cells = tuple(w.cell_of(p) for p in positions)
        done = tuple(w.done(i, p) for i, p in enumerate(positions))
        group = tuple(i for i in self.demonstrated if not done[i])
        if not group:
            return (None,) * len(positions)
        first = self._first_visit("group", (cells, done))
        banned = self._touching(positions, group, current)
        key = (cells, done, None if first else tuple(current[i] for i in group), first, banned)
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = self._plan_group(positions, cells, group, current, first, dict(banned))
        return hit

    def _touching(self, positions: Positions, group: tuple[int, ...], current: tuple[str | None, ...] = ()
                  ) -> tuple[tuple[int, frozenset[str]], ...]:
        """Pixels: per taught block, the steps into another block that touches it (less than a step away,
        side by side) and is not heading away that way: the cell-level plan sees cells, and two blocks in
        one cell (or in a doorway, head on) would each plan through the other, both refused, the same way
        every tick. Such a step is no block's first step (it may be again once the other has moved), and
        a block about to take it backs off instead (:meth:`intents`). Nothing in the cells model."""
        w = self.world
        if not w.pixels:
            return ()
        b, s = w.motion.block_px, w.motion.step_px
        out = []
        for i in group:
            xi, yi = positions[i]
            ban = set()
            for j, (xj, yj) in enumerate(positions):
                if j == i:
                    continue
                away = current[j] if j < len(current) else None
                if away is not None and not self._can_move(positions, j, away):
                    away = None  # heading away but pushing a wall (or held): it stays
                if abs(yj - yi) < b:
                    if 0 <= xi - (xj + b) < s and away != "left":
                        ban.add("left")
                    if 0 <= xj - (xi + b) < s and away != "right":
                        ban.add("right")
                if abs(xj - xi) < b:
                    if 0 <= yi - (yj + b) < s and away != "up":
                        ban.add("up")
                    if 0 <= yj - (yi + b) < s and away != "down":
                        ban.add("down")
            if ban:
                out.append((i, frozenset(ban)))
        return tuple(out)

    def _plan_group(self, positions: Positions, cells: tuple[Cell, ...], group: tuple[int, ...],
                    current: tuple[str | None, ...], softmax: bool,
                    banned: dict[int, frozenset[str]] | None = None) -> tuple[str | None, ...]:
        banned = banned or {}
        occupied, final = self._predicted_others(positions, group)
        orders = [group] if softmax or len(group) == 1 else [group, group[::-1]]
        best: tuple[int, dict[int, str | None], tuple[int, ...], set[int]] | None = None
        L = self.LOOKAHEAD_CELLS
        for order in orders:
            planned: list[set[Cell]] = [set() for _ in range(L + 1)]  # the cells of the group's plans so far
            occ = [set(s) for s in occupied]
            rest_cells = set(final)
            acts: dict[int, str | None] = {}
            stuck: set[int] = set()
            total = 0
            for i in order:
                ban = banned.get(i, frozenset())
                a, arrive, path = self._block_step(i, cells[i], current[i], occ, rest_cells - {cells[i]}, softmax,
                                                   ban)
                if arrive >= NO_WAY:
                    a, arrive, path = self._make_way(i, positions, group, cells[i], current[i], planned,
                                                     (a, arrive, path), soon=frozenset(occ[1]), banned=ban)
                if arrive >= NO_WAY:
                    stuck.add(i)
                    if a in ban:
                        a = self._aside(i, positions, cells[i], ban)
                acts[i] = a
                total += arrive
                # the block's planned cells, a cell-step either side (a moving block covers two), join
                # what the next block plans around; after its arrival it stays
                for T in range(L + 1):
                    c = path[min(T, len(path) - 1)]
                    for u in (T - 1, T, T + 1):
                        if 0 <= u <= L:
                            occ[u].add(c)
                            planned[u].add(c)
                rest_cells.add(path[-1])
            if best is None or total < best[0]:
                best = (total, acts, order, stuck)
        _total, acts, order, stuck = best  # type: ignore[misc]
        self._untangle(cells, order, acts, stuck)
        out: list[str | None] = [None] * len(positions)
        for i, a in acts.items():
            out[i] = a
        return tuple(out)

    def _aside(self, i: int, positions: Positions, cell: Cell, banned: frozenset[str]) -> str | None:
        """A block with no way home whose shortest way is into a block touching it (pixels): a step aside
        instead, into the free neighbour under no other block nearest its goal, else a push against a
        wall of its cell (a wait); with neither, no step (it keeps its heading)."""
        taken = set().union(*(self._under_of(p) for j, p in enumerate(positions) if j != i))
        dist = self.grid.distances_to(self.grid.goals[i])
        options = [(dist.get(n, NO_WAY), a) for a, n in self._moves(cell)
                   if a != "wait" and a not in banned and n not in taken]
        if options:
            return min(options)[1]
        free = self.grid.free
        walls = [b for b, (dr, dc) in _CELL_STEP.items() if (cell[0] + dr, cell[1] + dc) not in free]
        return walls[0] if walls else None

    def _next_cell(self, cell: Cell, a: str | None) -> Cell:
        if a is None or a == "wait":
            return cell
        dr, dc = _CELL_STEP[a]
        n = (cell[0] + dr, cell[1] + dc)
        return n if n in self.grid.free else cell

    def _untangle(self, cells: tuple[Cell, ...], order: tuple[int, ...], acts: dict[int, str | None],
                  stuck: set[int]) -> None:
        """Two taught blocks whose steps contend (both into one cell, or swapping) are both refused by the
        dynamics, and the same situation plans the same steps again: a block without a way home takes the
        shortest way regardless of the others, also into its partner's next cell (a jam that never ends).
        The one without a way home (both or neither: the later planned) waits instead, pushing against a
        wall of its cell (in an open cell, with no wall, it keeps its step)."""
        if len(order) < 2:
            return
        i, j = order
        ni, nj = self._next_cell(cells[i], acts[i]), self._next_cell(cells[j], acts[j])
        if (ni == cells[i] and nj == cells[j]) or (ni != nj and (ni, nj) != (cells[j], cells[i])):
            return
        y = i if i in stuck and j not in stuck else j
        free = self.grid.free
        walls = [b for b, (dr, dc) in _CELL_STEP.items() if (cells[y][0] + dr, cells[y][1] + dc) not in free]
        if walls:
            acts[y] = acts[y] if acts[y] in walls else walls[0]

    def _predicted_others(self, positions: Positions, group: tuple[int, ...]) -> tuple[list[set[Cell]], frozenset[Cell]]:
        """The cells the blocks outside ``group`` cover around each cell-step T of the look-ahead (their
        policies rolled forward together, the group holding), and the cells they cover at its end.
        Kept per (positions, group) for the demonstration (callers never change them): one plan asks
        again for both of a pair's orders, and a way out's places recur from tick to tick."""
        key = (positions, group)
        hit = self._predictions.get(key)
        if hit is not None:
            return hit
        w = self.world
        n = len(positions)
        span = w.motion.ticks_per_cell
        horizon = self.LOOKAHEAD_CELLS * span
        trail = self._others_trail(tuple(positions), group, horizon)
        under = self._under
        covers = self._covers
        ticks_cells: list[frozenset[Cell]] = []
        for joint in trail:
            outside = tuple(joint[j] for j in range(n) if j not in group)
            covered = covers.get(outside)
            if covered is None:
                cells: set[Cell] = set()
                for p in outside:
                    c = under.get(p)
                    if c is None:
                        c = under[p] = frozenset(w.cells_under(p))
                    cells |= c
                covered = covers[outside] = frozenset(cells)
            ticks_cells.append(covered)
        ticks_cells.extend([ticks_cells[-1]] * (horizon + 1 - len(ticks_cells)))
        occupied = []
        for T in range(self.LOOKAHEAD_CELLS + 1):
            lo, hi = max(0, (T - 1) * span), min(horizon, (T + 1) * span)
            occupied.append(set().union(*ticks_cells[lo:hi + 1]))
        hit = self._predictions[key] = (occupied, ticks_cells[-1])
        return hit

    def _others_trail(self, pos: Positions, group: tuple[int, ...], horizon: int) -> list[Positions]:
        """The joint positions of :meth:`_predicted_others`' roll-forward, up to the tick after which nobody
        moves (or ``horizon`` ticks): each block outside ``group`` on :func:`follow_policy`, one tick of
        :meth:`World.step` at a time (whose rules take every move at once in a tick where no move meets
        another block, :meth:`World.moves_free`: most of a roll-forward's)."""
        w = self.world
        n = len(pos)
        movers = [j for j in range(n) if j not in group and self.others[j] is not None]
        policies = self.others
        trail = [pos]
        for _ in range(horizon):
            acts: list[str | None] = [None] * n
            for j in movers:
                acts[j] = follow_policy(w, j, policies[j], pos)
            nxt = w.step(pos, tuple(acts)).positions
            if nxt == pos:
                break  # nobody moves: the same from now on
            pos = nxt
            trail.append(pos)
        return trail

    def _block_step(self, i: int, cell: Cell, heading: str | None, occupied: list[set[Cell]],
                    final: set[Cell], softmax: bool, banned: frozenset[str] = frozenset()
                    ) -> tuple[str | None, int, list[Cell]]:
        """Block ``i``'s heading from ``cell``, its arrival (cell-steps home, a large number when there
        is no way) and its planned cells from now (the quickest way around ``occupied``, the cells
        ``final`` blocked beyond the look-ahead; never a first step in ``banned``)."""
        goal = self.grid.goals[i]
        if cell == goal:
            return None, 0, [cell]
        rest = self.grid.distances_to(goal, frozenset(final))
        first = None
        if softmax:
            options = [(a, n) for a, n in self._moves(cell) if n not in occupied[1] and a not in banned]
            arrive = self._arrivals_from([n for _, n in options], occupied, rest, goal)
            moves = [(arrive[n], a) for a, n in options if n in arrive]
            here = self.grid.distances_to(goal).get(cell)
            if min((t for t, a in moves if a != "wait"), default=None) == here:
                moves = [(t, a) for t, a in moves if a != "wait"]
            first = softmax_pick([(t + (heading is not None and a not in (heading, "wait")), a) for t, a in moves],
                                 self._rng, self.temperature)
        found = self._space_time_path(cell, occupied, rest, goal, first, banned)
        if found is None:
            return self._solo_step(i, cell, frozenset(), heading), NO_WAY, [cell]
        arrival, actions, path = found
        a = actions[0] if actions else None
        if a == "wait":  # push against a wall of this cell (the current heading first)
            free = self.grid.free
            walls = [b for b, (dr, dc) in _CELL_STEP.items() if (cell[0] + dr, cell[1] + dc) not in free]
            a = heading if heading in walls else walls[0]
        return a, arrival, path

    #: how far (cells) a block with no way home looks for a place to let the others by
    MAKE_WAY_CELLS = 4

    def _make_way(self, i: int, positions: Positions, group: tuple[int, ...], cell: Cell, heading: str | None,
                  planned: list[set[Cell]], stuck: tuple[str | None, int, list[Cell]],
                  soon: frozenset[Cell] = frozenset(), banned: frozenset[str] = frozenset()
                  ) -> tuple[str | None, int, list[Cell]]:
        """No way home around the others as they go while block ``i`` holds (they may be waiting for it:
        their policies see it, and in a doorway two blocks may meet head on): each cell within
        ``MAKE_WAY_CELLS`` steps of free cells, with the others predicted again with block ``i`` there,
        and the quickest way home from it; the first step towards the place of the quickest (``stuck``,
        the shortest way regardless of the others, when there is none). ``planned``: the cells of the
        group's blocks planned before this one, per cell-step; ``soon``: the cells the others (and those
        blocks) cover around the first cell-step, never the first step of a way out (a block on its
        policy stepping into the same cell would refuse both, the same way every tick)."""
        w, goal = self.world, self.grid.goals[i]
        taken = set().union(*(self._under_of(p) for j, p in enumerate(positions) if j != i))
        first_step: dict[Cell, tuple[str, int]] = {cell: ("", 0)}
        layer = [cell]
        for depth in range(1, self.MAKE_WAY_CELLS + 1):
            nxt = []
            for c in sorted(layer):
                for a, n in self._moves(c):
                    if a == "wait" or n in first_step or n in taken or (depth == 1 and (n in soon or a in banned)):
                        continue
                    first_step[n] = (first_step[c][0] or a, depth)
                    nxt.append(n)
            layer = nxt
        best = stuck
        home = self.grid.distances_to(goal)
        for n, (a, depth) in first_step.items():
            if n == cell:
                continue
            d = home.get(n)
            if d is None or depth + d >= best[1]:
                continue  # no way from n beats the best: a way home is never shorter than the grid's distance
            moved = tuple(w.position_in(n) if j == i else p for j, p in enumerate(positions))
            occupied, final = self._predicted_others(moved, group)
            occupied = [o | p for o, p in zip(occupied, planned)]
            found = self._space_time_path(n, occupied, self.grid.distances_to(goal, frozenset(final - {n})), goal)
            if found is not None and depth + found[0] < best[1]:
                best = (a, depth + found[0], [cell, *found[2]])
        return best

    def _under_of(self, pos: Position) -> frozenset[Cell]:
        hit = self._under.get(pos)
        if hit is None:
            hit = self._under[pos] = frozenset(self.world.cells_under(pos))
        return hit

    def _space_time_path(self, cell: Cell, occupied: list[set[Cell]], rest: dict[Cell, int], goal: Cell,
                         first: str | None = None, banned: frozenset[str] = frozenset()
                         ) -> tuple[int, list[str], list[Cell]] | None:
        """The layered search of :meth:`_arrival` over (cell, T) from ``cell`` at cell-step 0 (``first``:
        the first step fixed), with each cell's step kept: the earliest arrival, the steps and the cells
        of that way (at the look-ahead's end, to the cell with the fewest cell-steps home beyond it)."""
        L = self.LOOKAHEAD_CELLS
        layer: dict[Cell, tuple[Cell, str] | None] = {cell: None}
        layers = [layer]
        end: tuple[int, Cell, int] | None = None
        for T in range(L + 1):
            if goal in layer:
                end = (T, goal, T)
                break
            if T == L:
                for c in sorted(layer):
                    d = rest.get(c)
                    if d is not None and (end is None or T + d < end[0]):
                        end = (T + d, c, T)
                break
            nxt: dict[Cell, tuple[Cell, str] | None] = {}
            for c in sorted(layer):
                for a, n in self._moves(c):
                    if (T == 0 and ((first is not None and a != first) or a in banned)) or n in occupied[T + 1] \
                            or n in nxt:
                        continue
                    nxt[n] = (c, a)
            if not nxt:
                break
            layer = nxt
            layers.append(layer)
        if end is None:
            return None
        arrival, c, last = end
        steps: list[str] = []
        path = [c]
        for T in range(last, 0, -1):
            prev, a = layers[T][c]  # type: ignore[misc]
            steps.append(a)
            path.append(prev)
            c = prev
        steps.reverse()
        path.reverse()
        return arrival, steps, path
