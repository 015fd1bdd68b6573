"""The game as a PettingZoo ``ParallelEnv`` (optional extra ``env``: ``pip install 'bibr-tui[env]'``).

Two agents, ``"left"`` (block 0, W A S D in the app) and ``"right"`` (block 1, the arrow keys), on
any bundled map or map file, in either motion model (``"pixels"``, the paper's game and the
default, or ``"cells"``). Each ``step`` is one tick of :meth:`bibr_tui.world.motion.World.step` —
the function the app, the rollouts and the replays use — so the rules are those of docs/model.md.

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
from bibr_tui.world.spaces import ACTION_NAMES, AGENTS, N_ACTIONS, encode_actions, position_high

__all__ = ["ENV_ID", "BibrEnv", "BibrParallelEnv", "parallel_env", "recorded_actions"]

#: the Gymnasium id of :class:`BibrEnv` (the Minari datasets' ``env_spec``)
ENV_ID = "bibr_tui/Bibr-v0"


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
    """The bilateral GridWorld of Chen et al. (CASE 2017) for two agents (module docstring)."""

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
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        high = np.array(position_high(self.motion), dtype=np.int64)
        obs = spaces.Box(low=np.zeros(4, dtype=np.int64), high=high, shape=(4,), dtype=np.int64)
        # one object per agent, returned every time (PettingZoo: spaces are seeded per agent)
        self.observation_spaces = {a: obs for a in AGENTS}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in AGENTS}
        self.state_space = obs
        self.positions: Positions = self.world.starts
        self.headings: list[str | None] = [None, None]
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
        (a, b), (c, d) = self.positions
        return np.array([a, b, c, d], dtype=np.int64)

    def _home(self, i: int) -> bool:
        return self.world.done(i, self.positions[i])

    def _info(self, i: int, bumped: bool = False, blocked: bool = False) -> dict[str, Any]:
        return {"bumped": bumped, "blocked": blocked, "heading": self.headings[i], "home": self._home(i),
                "tick": self.tick}

    def _random_positions(self) -> Positions:
        w = self.world
        cand = [[p for p in w.all_positions() if not w.done(i, p)] for i in (0, 1)]
        p0 = cand[0][int(self._np_random.integers(len(cand[0])))]
        free1 = [p for p in cand[1] if not w.overlap(p, p0)]
        if not free1:
            raise BibrError(f"map {w.name!r} has no room for two blocks that are not home")
        p1 = free1[int(self._np_random.integers(len(free1)))]
        return (p0, p1)

    def _given_positions(self, given: Any) -> Positions:
        w = self.world
        try:
            (a, b), (c, d) = given
            pos: Positions = ((int(a), int(b)), (int(c), int(d)))
        except (TypeError, ValueError):
            raise BibrError(f"options['positions'] must be [[a, b], [c, d]], not {given!r}") from None
        for i in (0, 1):
            if not w.fits(pos[i]) or (w.pixels and (pos[i][0] % w.motion.step_px or pos[i][1] % w.motion.step_px)):
                raise BibrError(f"{pos[i]} is not a position of a block on map {w.name!r} ({self.motion} model)")
        if w.overlap(pos[0], pos[1]):
            raise BibrError(f"the blocks overlap at {pos[0]} and {pos[1]}")
        return pos

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
            for k, a in enumerate(AGENTS):
                self.action_spaces[a].seed(seed + k)
        options = options or {}
        if options.get("positions") is not None:
            self.positions = self._given_positions(options["positions"])
        elif self.random_start:
            self.positions = self._random_positions()
        else:
            self.positions = self.world.starts
        self.headings = [None, None]
        self.tick = 0
        self.agents = [a for i, a in enumerate(AGENTS) if not self._home(i)]
        obs = self.state()
        infos = {a: self._info(i) for i, a in enumerate(AGENTS) if a in self.agents}
        if self.render_mode == "human":
            self.render()
        return {a: obs.copy() for a in self.agents}, infos

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise BibrError("the episode is over (both blocks home, or truncated): call reset()")
        for a in actions:
            if a not in self.possible_agents:
                raise BibrError(f"unknown agent {a!r} (agents: {', '.join(self.possible_agents)})")
        live = list(self.agents)
        for a in live:
            code = actions.get(a, 0)
            if not isinstance(code, numbers.Integral) or not 0 <= int(code) < N_ACTIONS:
                raise BibrError(f"action of {a!r} must be an integer 0..{N_ACTIONS - 1}, not {code!r}")
            if int(code):
                self.headings[AGENTS.index(a)] = ACTION_NAMES[int(code)]
        moving = [self.headings[i] if AGENTS[i] in live else None for i in (0, 1)]
        result = self.world.step(self.positions, (moving[0], moving[1]))
        self.positions = result.positions
        self.tick += 1
        obs = self.state()
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for a in live:
            i = AGENTS.index(a)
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
        """The map as text: ``#`` walls, ``a``/``b`` the goals, ``A``/``B`` the cell under each
        block's centre, then one line per block (position, heading, home)."""
        w = self.world
        grid = [list(row.replace("A", ".").replace("B", ".")) for row in w.rows]
        for i, ch in ((0, "A"), (1, "B")):
            r, c = w.cell_of(self.positions[i])
            grid[r][c] = ch
        lines = ["".join(row) for row in grid]
        lines.append(f"tick {self.tick}/{self.max_cycles}")
        for i, a in enumerate(AGENTS):
            lines.append(f"{a}: {list(self.positions[i])} heading {self.headings[i] or '-'}"
                         f"{' (home)' if self._home(i) else ''}")
        return "\n".join(lines)

    def close(self) -> None:
        pass


def parallel_env(**kwargs: Any) -> BibrParallelEnv:
    """PettingZoo's conventional factory: ``parallel_env(map="symmetric", motion="pixels")``."""
    return BibrParallelEnv(**kwargs)


def recorded_actions(episode: dict[str, Any]) -> list[dict[str, int]]:
    """A recorded episode's actions as env actions, one dict per tick (``{"left": 1, "right": 0}``).

    Stepping a fresh env with them reproduces the episode's positions (tests/core/test_env.py): a
    recorded heading latches it, a recorded null (no heading yet, a block held still or home) is
    0, and a block's recorded heading never goes back to null."""
    out = []
    for t in episode["ticks"]:
        codes = encode_actions(t["actions"])
        out.append({AGENTS[0]: codes[0], AGENTS[1]: codes[1]})
    return out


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
    """Both blocks as one Gymnasium agent (module docstring): ``bibr_tui/Bibr-v0``."""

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
        high = np.array(position_high(self.inner.motion), dtype=np.int64)
        self.observation_space = spaces.Box(low=np.zeros(4, dtype=np.int64), high=high, shape=(4,), dtype=np.int64)
        self.action_space = spaces.MultiDiscrete([N_ACTIONS, N_ACTIONS])

    def _load(self, map: Any, name: str) -> None:
        self.inner = BibrParallelEnv(_grid(map, name), self.motion_name, max_cycles=self.max_cycles_arg,
                                     render_mode=self.render_mode)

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
        if len(codes) != 2:
            raise BibrError(f"an action is two codes (left, right), not {action!r}")
        live = list(self.inner.agents)
        _, rewards, terms, truncs, infos = self.inner.step({a: codes[i] for i, a in enumerate(AGENTS) if a in live})
        both_home = all(self.inner._home(i) for i in (0, 1))
        truncated = not both_home and any(truncs.values())
        return self.inner.state(), float(sum(rewards.values())), both_home, truncated, {"agents": infos}

    def render(self) -> str | None:
        return self.inner.render()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="bibr_tui.env:BibrEnv")
