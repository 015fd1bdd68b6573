"""Episodes (demonstrations and rollouts), their per-tick record, and metrics.

The metric definitions (paper §V-A and Table I), per agent ``i``, computed from
the per-tick record only:

- ``steps[i]``: ticks at whose start agent ``i`` was not done ("we count a step
  for each agent every 20 milliseconds before it reaches its goal");
- ``turns[i]``: ticks whose action for ``i`` is not null and differs from
  ``i``'s previous non-null action ("a turn for each agent when it changes its
  direction"); the first heading is not a turn;
- ``bumps[i]``: ticks in which ``i``'s move was blocked by a wall or the map edge (``bump_count =
  "tick"``, the default); or, with ``bump_count = "hit"``, hits: a run of consecutive such ticks with
  the same action counts once ("when the agents hit the wall", Table I), a new heading into a wall is
  a new hit. The per-tick flags (``bumped``) are recorded either way, so both counts can be computed;
- ``collisions[i]``: ticks in which ``i``'s move was blocked by the other agent.

A tick's ``positions`` are those before its moves; the next tick's positions
(or the episode's ``final_positions``) are those after them.

A rollout that ends early on a repeated state (``end_reason = "loop"``) records
its ticks up to the repeat and ``loop_start``, the tick whose positions the final
ones repeat. The policies are deterministic, so from there it would cycle
through ticks ``loop_start … end`` until its horizon; its metrics count that
whole trajectory up to the horizon, as if it had run (the paper's learned
trajectories are measured whole).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import ACTIONS, Actions, Positions, World, as_world

CONTROLLERS = ("human", "policy", "arbitrary", "hold", "done")
#: what became of a key press of a demonstration (docs/data-format.md, ``keys``): it set its block's
#: heading; or it did not, because its block follows its policy this round (BIBR), is already home, the
#: game was held (paused: ``p``, a resize or a too small terminal, a dialog, the focus lost, a stall) or
#: counting down to go on, the previous demonstration had just ended (a held key must not start the
#: next), the scripted demonstrator had the keys (``--autoplay``); or it was a command of the game
#: screen (``p``, ``r``, ``?``, F1, Enter) or a key the game does not use
KEY_OUTCOMES = ("applied", "not_taught", "done", "paused", "countdown", "settle", "autoplay", "command",
                "unknown")
#: outcomes of a key that is no movement key of the session's map: its ``key`` is its own name, never a
#: role (on AZERTY, ``w`` with one of these is the key typed w, not the left hand's up)
OTHER_KEY_OUTCOMES = ("command", "unknown")
DEMO_STATUSES = ("complete", "abandoned", "timed_out")
ROLLOUT_STATUSES = ("success", "failure")
#: how ``metrics.bumps`` counts (module docstring): every refused tick, or once per run of them (a hit)
BUMP_COUNTS = ("tick", "hit")
#: :meth:`EpisodeRecorder.log_key` without a ``block``: the entry has none
_UNRECORDED: Any = object()


@dataclass(frozen=True, slots=True)
class Tick:
    t_ms: float
    positions: Positions
    actions: Actions
    controllers: tuple[str, ...]
    bumped: tuple[bool, ...]
    blocked: tuple[bool, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "t_ms": self.t_ms,
            "positions": [list(p) for p in self.positions],
            "actions": list(self.actions),
            "controllers": list(self.controllers),
            "bumped": list(self.bumped),
            "blocked": list(self.blocked),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "Tick":
        p = d["positions"]
        n = len(p)
        return cls(
            t_ms=d["t_ms"],
            positions=tuple((q[0], q[1]) for q in p),
            actions=tuple(d["actions"][i] for i in range(n)),
            controllers=tuple(d["controllers"][i] for i in range(n)),
            bumped=tuple(bool(d["bumped"][i]) for i in range(n)),
            blocked=tuple(bool(d["blocked"][i]) for i in range(n)),
        )


def _tick_setters():
    """The slots' setters of :class:`Tick` (frozen: its ``__init__`` goes through ``object.__setattr__``
    field by field)."""
    return tuple(Tick.__dict__[f].__set__ for f in Tick.__slots__)


_SET_TICK = _tick_setters()


def _new_tick(t_ms, positions, actions, controllers, bumped, blocked) -> Tick:
    """``Tick(t_ms, positions, actions, controllers, bumped, blocked)``, its slots set directly (the
    recorder makes one a tick)."""
    t = object.__new__(Tick)
    s0, s1, s2, s3, s4, s5 = _SET_TICK
    s0(t, t_ms)
    s1(t, positions)
    s2(t, actions)
    s3(t, controllers)
    s4(t, bumped)
    s5(t, blocked)
    return t


#: the JSON text of the strings a tick holds (actions, controllers) and of null, true and false
_WORDS = {**{w: json.dumps(w) for w in (*ACTIONS, *CONTROLLERS)}, None: "null"}
_BOOL = {True: "true", False: "false"}


#: the text of a float ``t_ms`` seen before (a tick's times are multiples of the tick: the same few
#: thousand in every session, and ``repr`` of a float was a third of a tick's text); keyed by floats only
_MS_TEXT: dict[float, str] = {}
_MS_TEXT_MAX = 100_000


def _tick_text(t: Tick) -> str | None:
    """``json.dumps(t.to_json(), ensure_ascii=False, separators=(",", ":"))`` for a tick of the types the
    recorder makes (a float or int ``t_ms``, int coordinates, known words, bools); None for another."""
    ms = t.t_ms
    if type(ms) is float and ms - ms == 0:
        ms_text = _MS_TEXT.get(ms) if ms else None  # 0.0 and -0.0 are one key but not one text
        if ms_text is None:
            ms_text = float.__repr__(ms)
            if ms and len(_MS_TEXT) < _MS_TEXT_MAX:
                _MS_TEXT[ms] = ms_text
    elif type(ms) is int:
        ms_text = int.__repr__(ms)
    else:
        return None
    fast = _two_block_text(t, ms_text) if len(t.positions) == 2 else None
    if fast is not None:
        return fast
    words = _WORDS
    if any(type(v) is not int for p in t.positions for v in p) or any(len(p) != 2 for p in t.positions) \
            or any(type(b) is not bool for b in (*t.bumped, *t.blocked)):
        return None
    try:
        actions = ",".join([words[a] for a in t.actions])
        controllers = ",".join([words[c] for c in t.controllers])
    except (KeyError, TypeError):
        return None
    positions = ",".join([f"[{x},{y}]" for x, y in t.positions])
    bumped = ",".join(["true" if b else "false" for b in t.bumped])
    blocked = ",".join(["true" if b else "false" for b in t.blocked])
    return (f'{{"t_ms":{ms_text},"positions":[{positions}],"actions":[{actions}],'
            f'"controllers":[{controllers}],"bumped":[{bumped}],"blocked":[{blocked}]}}')


def _two_block_text(t: Tick, ms_text: str) -> str | None:
    """:func:`_tick_text` of a two-block tick, unrolled (most ticks); None for anything unusual."""
    words, flag = _WORDS, _BOOL
    try:
        (x0, y0), (x1, y1) = t.positions
        b0, b1 = t.bumped
        c0, c1 = t.blocked
        a0, a1 = words[t.actions[0]], words[t.actions[1]]
        h0, h1 = words[t.controllers[0]], words[t.controllers[1]]
    except (KeyError, TypeError, ValueError):
        return None
    if not (int is type(x0) is type(y0) is type(x1) is type(y1) and bool is type(b0) is type(b1) is type(c0)
            is type(c1)) or len(t.actions) != 2 or len(t.controllers) != 2:
        return None
    return (f'{{"t_ms":{ms_text},"positions":[[{x0},{y0}],[{x1},{y1}]],"actions":[{a0},{a1}],'
            f'"controllers":[{h0},{h1}],"bumped":[{flag[b0]},{flag[b1]}],"blocked":[{flag[c0]},{flag[c1]}]}}')


def ticks_json_text(ticks: list[Tick] | tuple[Tick, ...]) -> str:
    """The ticks' records as compact JSON, comma-separated: :func:`_tick_text` of each, or ``json.dumps``
    of its :meth:`Tick.to_json` where that gives None. The usual tick (two blocks, a float time whose text
    is kept, the recorder's types) goes to :func:`_two_block_text` directly: a call a tick less."""
    out = []
    append, kept = out.append, _MS_TEXT
    for t in ticks:
        ms = t.t_ms
        if type(ms) is float and ms and (ms_text := kept.get(ms)) is not None \
                and (text := _two_block_text(t, ms_text)) is not None:
            append(text)
            continue
        text = _tick_text(t)
        append(text if text is not None else json.dumps(t.to_json(), ensure_ascii=False, separators=(",", ":")))
    return ",".join(out)


@dataclass(frozen=True)
class Metrics:
    """Per block (two, or three or four), in block order."""

    steps: tuple[int, ...]
    turns: tuple[int, ...]
    bumps: tuple[int, ...]
    collisions: tuple[int, ...]

    def to_json(self) -> dict[str, list[int]]:
        return {k: list(getattr(self, k)) for k in ("steps", "turns", "bumps", "collisions")}


def _check_bump_count(bump_count: str) -> bool:
    """True for per-hit counting; ValueError for an unknown way."""
    if bump_count not in BUMP_COUNTS:
        raise ValueError(f"unknown bump_count {bump_count!r} (known: {', '.join(BUMP_COUNTS)})")
    return bump_count == "hit"


class MetricsCounter:
    """The metrics of the module docstring counted tick by tick: :meth:`extend` with the next ticks gives
    the metrics of all ticks so far (a running count, as the HUD shows it, without a recount from the
    first tick)."""

    def __init__(self, done, n: int = 2, per_hit: bool = False, boxes: tuple | None = None):
        self.done, self.per_hit = done, per_hit
        #: two pixel blocks' goal boxes (:attr:`World.goal_boxes`): ``done`` tested inline (it is the world's)
        self.boxes = boxes if n == 2 and boxes is not None and len(boxes) == 2 else None
        self.steps = [0] * n
        self.turns = [0] * n
        self.bumps = [0] * n
        self.collisions = [0] * n
        self.last: list[str | None] = [None] * n
        #: the action of the run of refused moves block i is in (None: none)
        self.pushing: list[str | None] = [None] * n
        #: how many ticks have been counted
        self.n_ticks = 0

    def metrics(self) -> Metrics:
        return Metrics(tuple(self.steps), tuple(self.turns), tuple(self.bumps), tuple(self.collisions))

    def extend(self, seq, every: list[Metrics] | None = None) -> Metrics:
        """Count the ticks ``seq`` (those after the ones counted so far); with ``every``, the metrics after
        each tick are appended to it too."""
        if every is None and len(self.steps) == 2:
            return self._extend_two(seq)
        done, per_hit = self.done, self.per_hit
        steps, turns, bumps, collisions, last, pushing = (self.steps, self.turns, self.bumps, self.collisions,
                                                          self.last, self.pushing)
        blocks = range(len(steps))
        k = 0
        for t in seq:
            k += 1
            for i in blocks:
                if not done(i, t.positions[i]):
                    steps[i] += 1
                a = t.actions[i]
                if a is not None:
                    if last[i] is not None and a != last[i]:
                        turns[i] += 1
                    last[i] = a
                if t.bumped[i]:
                    bumps[i] += not per_hit or pushing[i] != a
                    pushing[i] = a
                else:
                    pushing[i] = None
                collisions[i] += t.blocked[i]
            if every is not None:
                every.append(Metrics(tuple(steps), tuple(turns), tuple(bumps), tuple(collisions)))
        self.n_ticks += k
        return self.metrics()

    def _extend_two(self, seq) -> Metrics:
        """:meth:`extend` of two blocks' ticks, unrolled (every finished episode is counted so; the same
        counts: tests/core/test_motion_fast.py)."""
        done, per_hit, boxes = self.done, self.per_hit, self.boxes
        (gx0, gy0, gx1, gy1), (hx0, hy0, hx1, hy1) = boxes or ((0, 0, 0, 0), (0, 0, 0, 0))
        s0, s1 = self.steps
        u0, u1 = self.turns
        b0, b1 = self.bumps
        k0, k1 = self.collisions
        l0, l1 = self.last
        q0, q1 = self.pushing
        k = 0
        for t in seq:
            k += 1
            p0, p1 = t.positions
            a0, a1 = t.actions
            x0, x1 = t.bumped
            c0, c1 = t.blocked
            if boxes is None:
                if not done(0, p0):
                    s0 += 1
                if not done(1, p1):
                    s1 += 1
            else:  # World.done, inline
                if not (gx0 <= p0[0] <= gx1 and gy0 <= p0[1] <= gy1):
                    s0 += 1
                if not (hx0 <= p1[0] <= hx1 and hy0 <= p1[1] <= hy1):
                    s1 += 1
            if a0 is not None:
                if l0 is not None and a0 != l0:
                    u0 += 1
                l0 = a0
            if a1 is not None:
                if l1 is not None and a1 != l1:
                    u1 += 1
                l1 = a1
            if x0:
                b0 += not per_hit or q0 != a0
                q0 = a0
            else:
                q0 = None
            if x1:
                b1 += not per_hit or q1 != a1
                q1 = a1
            else:
                q1 = None
            k0 += c0
            k1 += c1
        self.steps[:], self.turns[:], self.bumps[:], self.collisions[:] = (s0, s1), (u0, u1), (b0, b1), (k0, k1)
        self.last[:], self.pushing[:] = (l0, l1), (q0, q1)
        self.n_ticks += k
        return self.metrics()


def _count(done, seq, every: list[Metrics] | None = None, per_hit: bool = False, n: int = 2,
           boxes: tuple | None = None) -> Metrics:
    """The one counting loop of the metrics (module docstring) over the ticks ``seq`` of ``n`` blocks;
    with ``every``, the metrics after each tick are appended to it too; ``per_hit``: bumps counted once
    per hit; ``boxes``: ``done``'s goal boxes, when it is a pixel world's (:class:`MetricsCounter`)."""
    return MetricsCounter(done, n, per_hit, boxes).extend(seq, every)


def compute_metrics(world: World | GridMap, ticks: list[Tick] | tuple[Tick, ...], *,
                    horizon: int | None = None, loop_start: int | None = None, bump_count: str = "tick") -> Metrics:
    """The metrics of the module docstring, from the per-tick record. With ``loop_start`` (a rollout
    ended on a repeated state), ticks ``loop_start …`` repeat until ``horizon`` ticks are counted."""
    w = as_world(world)
    per_hit = _check_bump_count(bump_count)
    seq: list[Tick] | tuple[Tick, ...] = ticks
    if loop_start is not None and horizon is not None and len(ticks) < horizon:
        n = len(ticks)
        cycle = n - loop_start
        if not 0 <= loop_start < n:
            raise ValueError(f"loop_start {loop_start} outside the {n} recorded ticks")
        seq = [*ticks, *(ticks[loop_start + (j - n) % cycle] for j in range(n, horizon))]
    return _count(w.done, seq, per_hit=per_hit, n=_blocks_of(w, ticks), boxes=w.goal_boxes)


def _blocks_of(world: World, ticks) -> int:
    """How many blocks the ticks are of (the world's, when there are none)."""
    return len(ticks[0].positions) if ticks else world.n_blocks


def metrics_by_tick(world: World | GridMap, ticks: list[Tick] | tuple[Tick, ...], *,
                    bump_count: str = "tick") -> list[Metrics]:
    """The metrics after 0, 1, …, len(ticks) ticks (a replay's counters at every tick)."""
    w = as_world(world)
    n = _blocks_of(w, ticks)
    zero = (0,) * n
    out = [Metrics(zero, zero, zero, zero)]
    _count(w.done, ticks, out, _check_bump_count(bump_count), n)
    return out


def metrics_counter(world: World | GridMap, *, bump_count: str = "tick") -> MetricsCounter:
    """A :class:`MetricsCounter` for the world's blocks: :meth:`~MetricsCounter.extend` it with the ticks as
    they come; its metrics equal :func:`compute_metrics` of all ticks so far."""
    w = as_world(world)
    return MetricsCounter(w.done, w.n_blocks, _check_bump_count(bump_count))


@dataclass
class Episode:
    """A demonstration or a rollout, as recorded."""

    kind: str
    status: str
    start_positions: Positions
    ticks: list[Tick]
    final_positions: Positions
    metrics: Metrics
    keys: list[dict[str, Any]] | None = None  # demonstrations: raw key log [{t_ms, key, outcome}]
    horizon: int | None = None  # rollouts
    end_reason: str | None = None  # rollouts: "success" | "loop" | "horizon"
    extra: dict[str, Any] = field(default_factory=dict)
    loop_start: int | None = None  # rollouts ended by "loop": the tick the final positions repeat
    #: how ``metrics.bumps`` counts (:data:`BUMP_COUNTS`); recorded only when it is not "tick"
    bump_count: str = "tick"

    def success_flags(self, world: World | GridMap) -> tuple[bool, ...]:
        w = as_world(world)
        return tuple(w.done(i, p) for i, p in enumerate(self.final_positions))

    def to_json_text(self, world: World | GridMap) -> str:
        """:meth:`to_json` as compact JSON text, built once (a session file is rewritten after every
        demonstration, and at a 20 ms tick its episodes are most of its megabytes). The ticks' text is
        written by :func:`ticks_json_text` (the same bytes, without a dict a tick)."""
        cached = self.__dict__.get("_text")
        if cached is not None and cached[0] is world:
            return cached[1]
        text = json.dumps(self._record(world, []), ensure_ascii=False, separators=(",", ":"))
        # "ticks" follows kind, status and start_positions, whose text cannot hold '"ticks":[]'
        text = text.replace('"ticks":[]', '"ticks":[' + ticks_json_text(self.ticks) + "]", 1)
        self.__dict__["_text"] = (world, text)
        return text

    def to_json(self, world: World | GridMap) -> dict[str, Any]:
        """The record of this episode. Episodes do not change once finished, so the dict is
        built once and reused: the session file is rewritten after every demonstration."""
        cached = self.__dict__.get("_json")
        if cached is not None and cached[0] is world:
            return cached[1]
        d = self._record(world, [t.to_json() for t in self.ticks])
        self.__dict__["_json"] = (world, d)
        return d

    def _record(self, world: World | GridMap, ticks: list) -> dict[str, Any]:
        """:meth:`to_json`'s dict with ``ticks`` as its ticks."""
        d: dict[str, Any] = {
            "kind": self.kind,
            "status": self.status,
            "start_positions": [list(p) for p in self.start_positions],
            "ticks": ticks,
            "final_positions": [list(p) for p in self.final_positions],
            "metrics": self.metrics.to_json(),
        }
        if self.kind == "demonstration":
            d["keys"] = list(self.keys or [])
        else:
            flags = self.success_flags(world)
            d["success"] = all(flags)
            d["success_rate"] = sum(flags) / len(flags)  # the share of blocks home
            d["horizon"] = self.horizon
            d["end_reason"] = self.end_reason
            if self.loop_start is not None:
                d["loop_start"] = self.loop_start
        if self.bump_count != "tick":
            d["bump_count"] = self.bump_count
        d.update(self.extra)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "Episode":
        sp, fp = d["start_positions"], d["final_positions"]
        m = d["metrics"]
        known = {"kind", "status", "start_positions", "ticks", "final_positions", "metrics", "keys",
                 "success", "success_rate", "horizon", "end_reason", "loop_start", "bump_count"}
        return cls(
            kind=d["kind"],
            status=d["status"],
            start_positions=tuple((p[0], p[1]) for p in sp),
            ticks=[Tick.from_json(t) for t in d["ticks"]],
            final_positions=tuple((p[0], p[1]) for p in fp),
            metrics=Metrics(*(tuple(m[k]) for k in ("steps", "turns", "bumps", "collisions"))),  # type: ignore[arg-type]
            keys=d.get("keys"),
            horizon=d.get("horizon"),
            end_reason=d.get("end_reason"),
            extra={k: v for k, v in d.items() if k not in known},
            loop_start=d.get("loop_start"),
            bump_count=d.get("bump_count", "tick"),
        )


class EpisodeRecorder:
    """Builds an :class:`Episode` tick by tick through the rules of :mod:`dynamics`.

    The only way ticks are made, so every recorded position follows from the
    recorded actions (replay equality holds by construction, and is tested).
    """

    def __init__(self, world: World | GridMap, kind: str, start: Positions | None = None, *,
                 bump_count: str = "tick"):
        if kind not in ("demonstration", "rollout"):
            raise ValueError(f"unknown episode kind {kind!r}")
        _check_bump_count(bump_count)
        self.bump_count = bump_count
        world = as_world(world)
        self.world = world
        self.kind = kind
        self.start: Positions = start if start is not None else world.starts
        self.positions: Positions = self.start
        self.ticks: list[Tick] = []
        self.keys: list[dict[str, Any]] = []
        #: the two pixel blocks' goal boxes (:attr:`World.goal_boxes`), tested inline; None: ``World.done``
        boxes = world.goal_boxes
        self._boxes = boxes if boxes is not None and len(boxes) == 2 == len(self.start) else None

    def done(self, agent: int) -> bool:
        if self._boxes is not None:
            (x, y), (x0, y0, x1, y1) = self.positions[agent], self._boxes[agent]
            return x0 <= x <= x1 and y0 <= y <= y1
        return self.world.done(agent, self.positions[agent])

    @property
    def all_done(self) -> bool:
        if len(self.positions) == 2:
            done, (p0, p1) = self.world.done, self.positions
            return done(0, p0) and done(1, p1)
        return all(self.done(i) for i in range(len(self.positions)))

    def tick(self, actions: Actions, controllers: tuple[str, ...], t_ms: float) -> Tick:
        """Record one tick: done agents get a null action and the controller ``done``."""
        if len(self.positions) == 2 and len(actions) == 2 and len(controllers) == 2:
            return self._tick_two(actions, controllers, t_ms)
        acts = list(actions)
        ctrl = list(controllers)
        for i in range(len(self.positions)):
            if self.done(i):
                acts[i] = None
                ctrl[i] = "done"
            elif acts[i] is not None and acts[i] not in ACTIONS:
                raise ValueError(f"unknown action {acts[i]!r}")
        acts_t = tuple(acts)
        result = self.world.step(self.positions, acts_t)
        t = Tick(
            t_ms=t_ms,
            positions=self.positions,
            actions=acts_t,
            controllers=tuple(ctrl),
            bumped=result.bumped,
            blocked=result.blocked,
        )
        self.ticks.append(t)
        self.positions = result.positions
        return t

    def _tick_two(self, actions: Actions, controllers: tuple[str, ...], t_ms: float) -> Tick:
        """:meth:`tick` of two blocks, unrolled (every tick of a two-block game; the same ticks:
        tests/core/test_motion_fast.py)."""
        pos = self.positions
        a0, a1 = actions
        c0, c1 = controllers
        boxes = self._boxes
        if boxes is not None:  # World.done of two pixel blocks, inline
            (x, y), (u, v) = pos
            (gx0, gy0, gx1, gy1), (hx0, hy0, hx1, hy1) = boxes
            done0, done1 = gx0 <= x <= gx1 and gy0 <= y <= gy1, hx0 <= u <= hx1 and hy0 <= v <= hy1
        else:
            done0, done1 = self.world.done(0, pos[0]), self.world.done(1, pos[1])
        if done0:
            a0, c0 = None, "done"
        elif a0 is not None and a0 not in ACTIONS:
            raise ValueError(f"unknown action {a0!r}")
        if done1:
            a1, c1 = None, "done"
        elif a1 is not None and a1 not in ACTIONS:
            raise ValueError(f"unknown action {a1!r}")
        acts = (a0, a1)
        result = self.world._step_two_pixels(pos, acts) if boxes is not None else self.world.step(pos, acts)
        t = _new_tick(t_ms, pos, acts, (c0, c1), result[1], result[2])
        self.ticks.append(t)
        self.positions = result[0]
        return t

    def log_key(self, t_ms: float, key: str, outcome: str = "applied", *, block: Any = _UNRECORDED,
                **details: Any) -> None:
        """One entry of the key log: a key press and what became of it (one of :data:`KEY_OUTCOMES`); with
        ``block``, the block the key steered (None: none), as games of 3 or 4 blocks record it (their
        keys steer the round's taught blocks; a two-block game's key map says it, and its log leaves it out)."""
        if outcome not in KEY_OUTCOMES:
            raise ValueError(f"unknown key outcome {outcome!r}")
        entry: dict[str, Any] = {"t_ms": t_ms, "key": key, "outcome": outcome}
        if block is not _UNRECORDED:
            entry["block"] = block
        # the character typed and the physical key, where they say more than ``key`` (bibr_tui/ui/keyinput.py)
        entry.update((k, v) for k, v in details.items() if v is not None)
        self.keys.append(entry)

    def finish(self, status: str, *, horizon: int | None = None, end_reason: str | None = None,
               extra: dict[str, Any] | None = None, loop_start: int | None = None) -> Episode:
        allowed = DEMO_STATUSES if self.kind == "demonstration" else ROLLOUT_STATUSES
        if status not in allowed:
            raise ValueError(f"status {status!r} is not one of {allowed} for a {self.kind}")
        return Episode(
            kind=self.kind,
            status=status,
            start_positions=self.start,
            ticks=list(self.ticks),
            final_positions=self.positions,
            metrics=compute_metrics(self.world, self.ticks, horizon=horizon, loop_start=loop_start,
                                    bump_count=self.bump_count),
            keys=list(self.keys) if self.kind == "demonstration" else None,
            horizon=horizon,
            end_reason=end_reason,
            extra=dict(extra or {}),
            loop_start=loop_start,
            bump_count=self.bump_count,
        )


def replay(world: World | GridMap, episode: Episode) -> list[Positions]:
    """Positions after each tick, recomputed from the recorded actions alone."""
    w = as_world(world)
    pos = episode.start_positions
    out = []
    for t in episode.ticks:
        pos = w.step(pos, t.actions).positions
        out.append(pos)
    return out


def check_replay(world: World | GridMap, episode: Episode) -> list[str]:
    """Differences between the record and a replay of its actions (empty: consistent)."""
    world = as_world(world)
    errors = []
    pos = episode.start_positions
    for n, t in enumerate(episode.ticks):
        if t.positions != pos:
            errors.append(f"tick {n}: recorded positions {t.positions} but replay gives {pos}")
            pos = t.positions
        r = world.step(pos, t.actions)
        if r.bumped != t.bumped or r.blocked != t.blocked:
            errors.append(f"tick {n}: recorded bumped/blocked {t.bumped}/{t.blocked}, replay {r.bumped}/{r.blocked}")
        pos = r.positions
    if pos != episode.final_positions:
        errors.append(f"final positions {episode.final_positions} but replay gives {pos}")
    if episode.loop_start is not None:
        if not 0 <= episode.loop_start < len(episode.ticks) or \
                episode.ticks[episode.loop_start].positions != episode.final_positions:
            errors.append(f"loop_start {episode.loop_start}: its positions are not the final ones")
            return errors
    if compute_metrics(world, episode.ticks, horizon=episode.horizon, loop_start=episode.loop_start,
                       bump_count=episode.bump_count) != episode.metrics:
        errors.append("stored metrics differ from those recomputed from the ticks")
    return errors
