"""The game as a PettingZoo ``ParallelEnv`` (optional extra ``env``: ``pip install 'bibr-tui[env]'``).

Two agents, ``"left"`` (block 0, W A S D in the app) and ``"right"`` (block 1, the arrow keys), on
any bundled map or map file, in either motion model (``"pixels"``, the paper's game and the
default, or ``"cells"``). Each ``step`` is one tick of :meth:`bibr_tui.world.motion.World.step` —
the function the app, the rollouts and the replays use — so the rules are those of docs/model.md.
A map of three or four blocks (``C``/``D``: ``trio-doorway``, ``quad-doorway``, ``trio-cells``;
docs/multilateral.md) has that many agents, ``"block_0"`` … ``"block_3"``
(:func:`bibr_tui.world.spaces.agents_for`), with the same spaces per agent and the joint state of all
blocks as each one's observation; below, "both blocks" then reads "every block".

**Actions** ``Discrete(5)`` per agent (:data:`bibr_tui.world.spaces.ACTION_NAMES`, the datasets' too):

=====  ===========================================================
0      no key: keep the latched heading (none yet: stay still)
1–4    a key: latch ``up``, ``down``, ``left``, ``right``
=====  ===========================================================

As in the game, a heading is *latched*: a block keeps moving in its last heading every tick until
it is home (§V-A, constant speed), bumping against a wall or pushing against the other block when it
cannot go on. Action 0 is "no key pressed", not "stop"; once a block has a heading it never stands
still of its own accord. The latched headings are part of the env's state; they are not in the
observation (the learning code's features are the positions only) but in ``infos[agent]["heading"]``.

**Observations** (the same for both agents): the joint state ``[x0, y0, x1, y1]`` (pixels) or
``[row0, col0, row1, col1]`` (cells) as ``int64``, the learning code's features; the space is a
``Box`` whose bounds are those of the motion model's largest map, the same as the Minari datasets'.

**Rewards**: −1 per tick for an agent not home at the tick's start (an episode's return is the
agent's ``steps`` of Table I). **Terminations**: an agent is terminated when its block is home;
the block stays on the map, still in the other's way, and the agent leaves ``env.agents`` (both
home ends the episode). **Truncations**: every agent still live after ``max_cycles`` ticks
(default: the rollout horizon of :func:`bibr_tui.learning.rollout.horizon_for`, 1,560 ticks on
``symmetric`` in pixels). **Infos**: ``bumped`` and ``blocked`` (the tick's move was stopped by a
wall / by the other block), ``heading`` (latched, or None), ``home``, ``tick``.

``reset(seed=...)`` seeds the action spaces and, with ``random_start=True``, the draw of the start
positions (any two non-overlapping positions, neither block home); ``options={"positions": ...}``
starts from given positions. ``render_mode="ansi"`` returns the map as text (``A``/``B`` the blocks'
cells, ``a``/``b`` the goals); ``"human"`` prints it every step.

**The Gymnasium env** :class:`BibrEnv`, registered as ``bibr_tui/Bibr-v0`` when this module is
imported (``import bibr_tui.env; gymnasium.make("bibr_tui/Bibr-v0", map="asymmetric")``): one
agent that steers both blocks, with the Minari datasets' spaces (:mod:`bibr_tui.export.datasets`):
action ``MultiDiscrete([5, 5])`` (the codes above, left then right), observation the joint state.
Reward: −1 per block not home at the tick's start (a dataset step's reward); terminated when both
blocks are home; truncated after ``max_cycles`` ticks. Its kwargs ``map`` (a bundled map, a map
file, or the recorded grid as a list of rows) and ``motion``, and ``maps`` (``{name: rows}``, the
grids one may pick with ``reset(options={"map": name})``), are what the datasets' ``env_spec``
holds, so ``minari.load_dataset(...).recover_environment()`` makes the env of the dataset's maps,
and stepping it from an episode's first observation with the episode's actions reproduces the
episode's observations, rewards and terminations (tests/core/test_env.py). The PettingZoo env
does the stepping, so both have the same rules.
"""

from __future__ import annotations

import numbers
from os import PathLike
from typing import Any, ClassVar

from bibr_tui.errors import BibrError, MapError, MapNotFound, MotionError

try:
    import gymnasium
    import numpy as np
    from gymnasium import spaces
    from gymnasium.utils import seeding
    from pettingzoo import ParallelEnv
except ImportError as _exc:  # tests/core/test_env.py hides pettingzoo to check this message
    raise BibrError(f"bibr_tui.env needs the optional extra 'env' ({_exc.name} is not installed): "
                    "pip install 'bibr-tui[env]'") from None

from bibr_tui.learning.rollout import HORIZON_PER_FREE_CELL, horizon_for
from bibr_tui.world.maps import GridMap, resolve_map
from bibr_tui.world.motion import DEFAULT_MOTION, Positions, World, make_world, world_for_record
from bibr_tui.world.spaces import ACTION_NAMES, N_ACTIONS, agents_for, encode_actions, position_high

__all__ = ["ENV_ID", "BibrEnv", "BibrParallelEnv", "parallel_env", "recorded_actions"]

#: the Gymnasium id of :class:`BibrEnv` (the Minari datasets' ``env_spec``)
ENV_ID = "bibr_tui/Bibr-v0"
_WORDS = {2: "two", 3: "three", 4: "four"}


def _world(map: str | PathLike[str] | GridMap | World, motion: str | None) -> World:
    if isinstance(map, World):
        if motion is not None and motion != map.motion.name:
            raise BibrError(f"the world given is in the {map.motion.name} motion model, not {motion}")
        return map
    try:
        grid = map if isinstance(map, GridMap) else resolve_map(str(map))
        return make_world(grid, motion or DEFAULT_MOTION)
    except MapNotFound as exc:
        raise BibrError(str(exc)) from None
    except MapError as exc:
        first = exc.problems[0] if exc.problems else "not a valid map"
        more = f" (and {len(exc.problems) - 1} more problems)" if len(exc.problems) > 1 else ""
        raise BibrError(f"{first}{more}") from None
    except MotionError as exc:
        raise BibrError(str(exc)) from None


class BibrParallelEnv(ParallelEnv):
    """The bilateral GridWorld of Chen et al. (CASE 2017) for two agents, or three or four (module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"name": "bibr_v0", "render_modes": ["ansi", "human"], "is_parallelizable": True}

    def __init__(self, map: str | PathLike[str] | GridMap | World = "symmetric", motion: str | None = None, *,
                 max_cycles: int | None = None, horizon_per_free_cell: int = HORIZON_PER_FREE_CELL,
                 random_start: bool = False, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise BibrError(f"unknown render_mode {render_mode!r} (known: ansi, human)")
        self.world = _world(map, motion)
        self.motion = self.world.motion.name
        self.max_cycles = int(max_cycles) if max_cycles is not None else horizon_for(self.world, horizon_per_free_cell)
        if self.max_cycles < 1:
            raise BibrError(f"max_cycles must be at least 1, not {max_cycles}")
        self.random_start = random_start
        self.render_mode = render_mode
        self.n_blocks = self.world.n_blocks
        self.names: tuple[str, ...] = agents_for(self.n_blocks)
        self.possible_agents = list(self.names)
        self.agents: list[str] = []
        obs = observation_box(self.motion, self.n_blocks)
        # one object per agent, returned every time (PettingZoo: spaces are seeded per agent)
        self.observation_spaces = {a: obs for a in self.names}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.names}
        self.state_space = obs
        self.positions: Positions = self.world.starts
        self.headings: list[str | None] = [None] * self.n_blocks
        self.tick = 0
        self._last: dict[str, dict[str, Any]] = {}
        self._np_random, _ = seeding.np_random(None)

    @classmethod
    def from_record(cls, game: dict[str, Any], **kwargs: Any) -> BibrParallelEnv:
        """The env of a recorded game: its map (``map_rows``) and motion model, from the record alone."""
        return cls(world_for_record(game), **kwargs)

    # --- spaces -------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    # --- the episode --------------------------------------------------------------------------
    def state(self) -> np.ndarray:
        return np.array([v for p in self.positions for v in p], dtype=np.int64)

    def _home(self, i: int) -> bool:
        return self.world.done(i, self.positions[i])

    def _info(self, i: int, bumped: bool = False, blocked: bool = False) -> dict[str, Any]:
        return {"bumped": bumped, "blocked": blocked, "heading": self.headings[i], "home": self._home(i),
                "tick": self.tick}

    def _random_positions(self) -> Positions:
        """Block by block, a position drawn among those not home and overlapping no block drawn before
        (two blocks: the same draws as always)."""
        w = self.world
        out: list[tuple[int, int]] = []
        for i in range(self.n_blocks):
            free = [p for p in w.all_positions() if not w.done(i, p) and not any(w.overlap(p, q) for q in out)]
            if not free:
                raise BibrError(f"map {w.name!r} has no room for {self.n_blocks} blocks that are not home")
            out.append(free[int(self._np_random.integers(len(free)))])
        return tuple(out)

    def _given_positions(self, given: Any) -> Positions:
        w, n = self.world, self.n_blocks
        shape = "[[a, b], [c, d]]" if n == 2 else f"{n} pairs [[a, b], …]"
        try:
            pos: Positions = tuple((int(a), int(b)) for a, b in given)
        except (TypeError, ValueError):
            raise BibrError(f"options['positions'] must be {shape}, not {given!r}") from None
        if len(pos) != n:
            raise BibrError(f"options['positions'] must be {shape}, not {given!r}")
        for i in range(n):
            if not w.fits(pos[i]) or (w.pixels and (pos[i][0] % w.motion.step_px or pos[i][1] % w.motion.step_px)):
                raise BibrError(f"{pos[i]} is not a position of a block on map {w.name!r} ({self.motion} model)")
        for i in range(n):
            for j in range(i + 1, n):
                if w.overlap(pos[i], pos[j]):
                    raise BibrError(f"the blocks overlap at {pos[i]} and {pos[j]}")
        return pos

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
            for k, a in enumerate(self.names):
                self.action_spaces[a].seed(seed + k)
        options = options or {}
        if options.get("positions") is not None:
            self.positions = self._given_positions(options["positions"])
        elif self.random_start:
            self.positions = self._random_positions()
        else:
            self.positions = self.world.starts
        self.headings = [None] * self.n_blocks
        self.tick = 0
        self.agents = [a for i, a in enumerate(self.names) if not self._home(i)]
        obs = self.state()
        infos = {a: self._info(i) for i, a in enumerate(self.names) if a in self.agents}
        if self.render_mode == "human":
            self.render()
        return {a: obs.copy() for a in self.agents}, infos

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise BibrError("the episode is over (every block home, or truncated): call reset()")
        for a in actions:
            if a not in self.possible_agents:
                raise BibrError(f"unknown agent {a!r} (agents: {', '.join(self.possible_agents)})")
        live = list(self.agents)
        for a in live:
            code = actions.get(a, 0)
            if not isinstance(code, numbers.Integral) or not 0 <= int(code) < N_ACTIONS:
                raise BibrError(f"action of {a!r} must be an integer 0..{N_ACTIONS - 1}, not {code!r}")
            if int(code):
                self.headings[self.names.index(a)] = ACTION_NAMES[int(code)]
        moving = tuple(self.headings[i] if a in live else None for i, a in enumerate(self.names))
        result = self.world.step(self.positions, moving)
        self.positions = result.positions
        self.tick += 1
        obs = self.state()
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for a in live:
            i = self.names.index(a)
            home = self._home(i)
            observations[a] = obs.copy()
            rewards[a] = -1.0
            terminations[a] = home
            truncations[a] = not home and self.tick >= self.max_cycles
            infos[a] = self._info(i, result.bumped[i], result.blocked[i])
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # --- drawing ------------------------------------------------------------------------------
    def render(self) -> str | None:
        if self.render_mode is None:
            import warnings

            warnings.warn("render() without a render_mode: pass render_mode='ansi' or 'human'", stacklevel=2)
            return None
        text = self.ansi()
        if self.render_mode == "human":
            print(text)
            return None
        return text

    def ansi(self) -> str:
        """The map as text: ``#`` walls, ``a``/``b`` (``c``/``d``) the goals, ``A``/``B`` (``C``/``D``) the
        cell under each block's centre, then one line per block (position, heading, home)."""
        w = self.world
        letters = "ABCD"[:self.n_blocks]
        grid = [["." if ch in letters else ch for ch in row] for row in w.rows]
        for i, ch in enumerate(letters):
            r, c = w.cell_of(self.positions[i])
            grid[r][c] = ch
        lines = ["".join(row) for row in grid]
        lines.append(f"tick {self.tick}/{self.max_cycles}")
        for i, a in enumerate(self.names):
            lines.append(f"{a}: {list(self.positions[i])} heading {self.headings[i] or '-'}"
                         f"{' (home)' if self._home(i) else ''}")
        return "\n".join(lines)

    def close(self) -> None:
        pass


def parallel_env(**kwargs: Any) -> BibrParallelEnv:
    """PettingZoo's conventional factory: ``parallel_env(map="symmetric", motion="pixels")``."""
    return BibrParallelEnv(**kwargs)


def observation_box(motion: str, n_blocks: int = 2) -> spaces.Box:
    """The joint state's space: ``2 × n_blocks`` int64 coordinates bounded by
    :func:`~bibr_tui.world.spaces.position_high` (the datasets' too)."""
    high = np.array(position_high(motion, n_blocks), dtype=np.int64)
    return spaces.Box(low=np.zeros(len(high), dtype=np.int64), high=high, shape=(len(high),), dtype=np.int64)


def recorded_actions(episode: dict[str, Any]) -> list[dict[str, int]]:
    """A recorded episode's actions as env actions, one dict per tick (``{"left": 1, "right": 0}``; three
    or four blocks: ``{"block_0": …, …}``).

    Stepping a fresh env with them reproduces the episode's positions (tests/core/test_env.py): a
    recorded heading latches it, a recorded null (no heading yet, a block held still or home) is
    0, and a block's recorded heading never goes back to null."""
    names = agents_for(len(episode["start_positions"]))
    return [dict(zip(names, encode_actions(t["actions"]), strict=True)) for t in episode["ticks"]]


def _grid(map: str | PathLike[str] | GridMap | list[str], name: str = "recorded") -> str | PathLike[str] | GridMap:
    """A map argument as :func:`_world` takes it; a list of rows is a recorded grid (``map_rows``)."""
    if isinstance(map, (list, tuple)):
        from bibr_tui.world.maps import parse_map

        try:
            return parse_map(f"name: {name}\n\n" + "\n".join(map) + "\n", f"<map {name!r}>")
        except MapError as exc:
            first = exc.problems[0] if exc.problems else "not a valid map"
            raise BibrError(first) from None
    return map


class BibrEnv(gymnasium.Env):
    """Both blocks (every block) as one Gymnasium agent (module docstring): ``bibr_tui/Bibr-v0``."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "human"]}

    def __init__(self, map: str | PathLike[str] | GridMap | list[str] = "symmetric", motion: str | None = None, *,
                 maps: dict[str, list[str]] | None = None, max_cycles: int | None = None,
                 render_mode: str | None = None):
        self.maps = {str(k): list(v) for k, v in (maps or {}).items()}
        self.motion_name = motion
        self.max_cycles_arg = max_cycles
        self.render_mode = render_mode
        self._load(self.maps[map] if isinstance(map, str) and map in self.maps else map,
                   map if isinstance(map, str) else "recorded")
        self.n_blocks = self.inner.n_blocks
        self.observation_space = observation_box(self.inner.motion, self.n_blocks)
        self.action_space = spaces.MultiDiscrete([N_ACTIONS] * self.n_blocks)

    def _load(self, map: Any, name: str) -> None:
        inner = BibrParallelEnv(_grid(map, name), self.motion_name, max_cycles=self.max_cycles_arg,
                                render_mode=self.render_mode)
        n = getattr(self, "n_blocks", inner.n_blocks)
        if inner.n_blocks != n:  # the spaces are those of the first map
            raise BibrError(f"map {name!r} has {inner.n_blocks} blocks, this env's spaces {n}")
        self.inner = inner

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        chosen = options.pop("map", None)
        if chosen is not None:
            self._load(self.maps.get(str(chosen), chosen), str(chosen))
        _, infos = self.inner.reset(seed=seed, options=options)
        return self.inner.state(), {"agents": infos}

    def step(self, action: Any):
        codes = [int(a) for a in np.asarray(action).reshape(-1)]
        if len(codes) != self.n_blocks:
            raise BibrError(f"an action is {_WORDS[self.n_blocks]} codes ({', '.join(self.inner.names)}), "
                            f"not {action!r}")
        live = list(self.inner.agents)
        _, rewards, terms, truncs, infos = self.inner.step({a: codes[i] for i, a in enumerate(self.inner.names)
                                                            if a in live})
        all_home = all(self.inner._home(i) for i in range(self.n_blocks))
        truncated = not all_home and any(truncs.values())
        return self.inner.state(), float(sum(rewards.values())), all_home, truncated, {"agents": infos}

    def render(self) -> str | None:
        return self.inner.render()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="bibr_tui.env:BibrEnv")
