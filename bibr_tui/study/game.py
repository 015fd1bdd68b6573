"""One game: Algorithm 1 (BIBR), the joint baseline and teaching by groups (``ibr``), free of any UI.

A game is a sequence of rounds (paper §V-B/C). In round ``k``:

- **who demonstrates**: joint — both agents; BIBR — agent 0 (left) in round 1,
  then alternating (Alg. 1: "Switch manipulators i ← −i");
- **what drives the other agent** during a BIBR demonstration: its current policy
  θ_{k−1}^{−i} (Alg. 1: "Use θ_{k−1}^{−i} to control other manipulator −i"), or
  holding still at its start while it has none (θ₀, "arbitrary initialisation");
- the person gives ``demos_per_round`` complete demonstrations (abandoned and
  timed-out ones are recorded but do not count and are not training data);
- the demonstrated agent(s) are trained: one Random Forest per agent on the
  current round's complete demonstrations (the paper does not aggregate rounds;
  ``aggregate_rounds=True`` trains on every round in which the agent was
  demonstrated), rows = ticks in which that agent was driven by the person;
- the learned policies are rolled out. The game ends on a successful rollout
  (when ``stop_on_success``, Experiment 2) or after ``max_rounds``.

Teaching by groups (``ibr``, docs/multilateral.md) is iterated best response on a map of N = 2–4
blocks: each round the person teaches a group of ``group_size`` blocks (1, or 2 with two hands) while
every other block follows its policy θ_{k−1} (θ₀ while untaught). The groups go through the blocks'
sequence — ``0, 1, …, N−1`` (``group_order = "round-robin"``) or a permutation drawn per participant
and game from the session seed and the game's index (``"random"``) — ``group_size`` blocks a round,
cyclically: with N = 3 and k = 2 the rounds teach {0, 1}, {0, 2}, {1, 2}, … . BIBR is the two-block,
k = 1 case and keeps its own name and rule (``bibr_first``); ``joint`` is two blocks only.
"""

from __future__ import annotations

import copy
import random
from dataclasses import dataclass, field
from typing import Any

from bibr_tui.errors import ResumeError
from bibr_tui.learning.policy import FEATURES, ForestPolicy, features, fit_policy, own_agent
from bibr_tui.learning.rollout import HORIZON_RULES, follow_policy, horizon_by_rule, rollout
from bibr_tui.study.seeds import derive
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.episode import BUMP_COUNTS, Episode, EpisodeRecorder, Tick
from bibr_tui.world.keymaps import QWERTY, Binding, KeyMap
from bibr_tui.world.maps import GridMap
from bibr_tui.world.motion import DEFAULT_MOTION, MOTIONS, World, as_world

METHODS = ("bibr", "joint", "ibr")
#: the methods of two blocks only (``ibr`` teaches 2-4)
TWO_BLOCK_METHODS = ("bibr", "joint")
#: ``ibr``: how many blocks the person teaches at once (two hands: at most 2)
GROUP_SIZES = (1, 2)
#: ``ibr``: the blocks' sequence the groups go through: 0, 1, … N−1, or a permutation per participant
#: and game
GROUP_ORDERS = ("round-robin", "random")
#: §IV-B leaves open which manipulator is taught first ("i ← 1"): the left block, the right, or a draw
#: per participant from the session seed
BIBR_FIRST = ("left", "right", "random")
#: what a block without a learned policy does (θ₀, "initialized arbitrarily", §III-B): hold still at
#: its start, or follow an arbitrary fixed policy (one action per state, drawn from the seed)
UNTRAINED = ("hold", "arbitrary")
GAME_STATUSES = ("in_progress", "succeeded", "rounds_exhausted", "abandoned")
#: the options the paper leaves open that each game's record names (docs/model.md)
RECORDED_OPTIONS = ("bump_count", "horizon_rule", "features")


@dataclass(frozen=True)
class GameSettings:
    demos_per_round: int = 5
    max_rounds: int = 5
    stop_on_success: bool = True
    aggregate_rounds: bool = False
    n_estimators: int = 10
    #: the motion model (bibr_tui.world.motion): "pixels" (the paper's game) or "cells"
    motion: str = DEFAULT_MOTION
    bibr_first: str = "left"
    untrained: str = "hold"
    #: the rollout horizon: this many times (free cells) × (ticks to cross a cell)
    horizon_per_free_cell: int = 2
    #: how the metrics count bumps: every refused tick ("tick") or once per hit ("hit"); docs/model.md
    bump_count: str = "tick"
    #: the rollout horizon's rule: "free_cells" (horizon_per_free_cell) or "longest_demonstration"
    horizon_rule: str = "free_cells"
    #: what the forests split on: the joint state ("joint") or the agent's own position ("own")
    features: str = "joint"
    #: ``ibr`` only: the blocks taught per round (1 or 2) and the sequence the groups go through
    group_size: int = 1
    group_order: str = "round-robin"

    def __post_init__(self) -> None:
        if self.demos_per_round < 1 or self.max_rounds < 1 or self.n_estimators < 1 or self.horizon_per_free_cell < 1:
            raise ValueError("demos_per_round, max_rounds, n_estimators and horizon_per_free_cell must be at least 1")
        if self.bibr_first not in BIBR_FIRST:
            raise ValueError(f"unknown bibr_first {self.bibr_first!r} (known: {', '.join(BIBR_FIRST)})")
        if self.untrained not in UNTRAINED:
            raise ValueError(f"unknown untrained {self.untrained!r} (known: {', '.join(UNTRAINED)})")
        if self.motion not in MOTIONS:
            raise ValueError(f"unknown motion model {self.motion!r} (known: {', '.join(MOTIONS)})")
        for name, known in (("bump_count", BUMP_COUNTS), ("horizon_rule", HORIZON_RULES), ("features", FEATURES),
                            ("group_order", GROUP_ORDERS)):
            if getattr(self, name) not in known:
                raise ValueError(f"unknown {name} {getattr(self, name)!r} (known: {', '.join(known)})")
        if self.group_size not in GROUP_SIZES:
            raise ValueError(f"group_size must be 1 or 2 (two hands), not {self.group_size!r}")


def demonstrated_agents(method: str, round_index: int, first: int = 0, *, sequence: tuple[int, ...] = (0, 1),
                        group_size: int = 1) -> tuple[int, ...]:
    """Who the person drives in round ``round_index`` (1-based): in BIBR block ``first`` starts; in
    ``ibr`` the round's group of ``group_size`` blocks of ``sequence`` (:func:`ibr_group`)."""
    if method == "joint":
        return (0, 1)
    if method == "bibr":
        return (first,) if round_index % 2 == 1 else (1 - first,)
    if method == "ibr":
        return ibr_group(sequence, group_size, round_index)
    raise ValueError(f"unknown method {method!r} (known: {', '.join(METHODS)})")


def check_method(method: str, n_blocks: int, group_size: int = 1) -> None:
    """ValueError, in words, when ``method`` cannot be played on ``n_blocks`` blocks in groups of
    ``group_size``: bibr and joint are two blocks; ibr's group is 1 or 2 and at most N."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(METHODS)})")
    if method in TWO_BLOCK_METHODS and n_blocks != 2:
        raise ValueError(f"method {method} is for maps of 2 blocks, not {n_blocks}: teach 3 or 4 blocks with "
                         "method ibr (group_size 1 or 2)")
    if method == "ibr" and group_size > n_blocks:
        raise ValueError(f"group_size {group_size} is more than the map's {n_blocks} blocks")


def ibr_group(sequence: tuple[int, ...], group_size: int, round_index: int) -> tuple[int, ...]:
    """The blocks taught in round ``round_index`` (1-based), ascending: the next ``group_size`` blocks of
    ``sequence``, cyclically (N = 3, k = 2, sequence 0 1 2: {0, 1}, {0, 2}, {1, 2}, {0, 1}, …)."""
    n = len(sequence)
    if not 1 <= group_size <= min(2, n):
        raise ValueError(f"a group of {group_size} of {n} blocks: 1 to {min(2, n)}")
    start = (round_index - 1) * group_size
    return tuple(sorted(sequence[(start + j) % n] for j in range(group_size)))


def block_sequence(settings: "GameSettings", seed: int, n_blocks: int, index: int) -> tuple[int, ...]:
    """``ibr``'s sequence of blocks: 0 … N−1, or a permutation drawn per participant and game (``random``:
    from the session seed and the game's index in the session, so two games of one participant draw two
    orders)."""
    order = list(range(n_blocks))
    if settings.group_order == "random":
        random.Random(derive(seed, "ibr-order", index, n_blocks)).shuffle(order)
    return tuple(order)


def sweep_rounds(n_blocks: int, group_size: int) -> int:
    """The rounds of ``ibr``'s first full sweep: every block taught at least once (ceil(N / k))."""
    return -(-n_blocks // group_size)


def first_agent(settings: "GameSettings", seed: int) -> int:
    """The block BIBR teaches first: left (0), right (1), or a draw per participant."""
    if settings.bibr_first == "random":
        return derive(seed, "bibr-first") & 1
    return 0 if settings.bibr_first == "left" else 1


class ArbitraryPolicy:
    """θ₀ = an arbitrary fixed policy (§III-B, "Both policies are initialized arbitrarily"): one action
    per joint state, drawn from a seed (ints only: str hashes are salted per process)."""

    def __init__(self, seed: int):
        self.seed = seed

    def __call__(self, positions) -> str:
        return ACTIONS[hash((self.seed, positions)) % len(ACTIONS)]


@dataclass
class TrainingInfo:
    agent: int
    random_state: int
    rows: int
    classes: list[str]

    def to_json(self) -> dict[str, Any]:
        return {"agent": self.agent, "random_state": self.random_state, "rows": self.rows, "classes": self.classes}


@dataclass
class Round:
    index: int
    demonstrated_agents: tuple[int, ...]
    demonstrations: list[Episode] = field(default_factory=list)
    rollout: Episode | None = None
    training: list[TrainingInfo] = field(default_factory=list)

    @property
    def complete(self) -> list[Episode]:
        return [e for e in self.demonstrations if e.status == "complete"]


@dataclass
class RoundResult:
    """What learning produced at the end of a round (computed off the UI thread)."""

    policies: dict[int, ForestPolicy]
    training: list[TrainingInfo]
    rollout: Episode


class LiveDemonstration:
    """A demonstration in progress: latched headings, ticks and the key log.

    The person's key sets the heading of the agent it belongs to (the round's
    :class:`~bibr_tui.world.keymaps.Binding`: key → hand → block); every tick,
    each agent moves one cell in its latched heading (§V-A: constant speed).
    Several keys inside one tick: the last one per agent wins. The clock
    (``t_ms``) starts at the first movement key of a demonstrated agent.

    The key log keeps every key press the game is told of, with its outcome
    (:data:`~bibr_tui.world.episode.KEY_OUTCOMES`): :meth:`press` for a movement
    key the game listens to, :meth:`note` for one it holds back or does not use.
    A press before the clock starts is logged at 0 ms (the log's order keeps the
    sequence).
    """

    def __init__(self, game: "Game"):
        self.world = game.world
        self.demonstrated = game.current_round.demonstrated_agents
        #: this round's keys: which block each movement key steers
        self.binding = game.binding()
        self.controllers = game.controllers()
        self.policies = [game.acting(i) for i in range(game.n_blocks)]
        self.recorder = EpisodeRecorder(self.world, "demonstration", bump_count=game.settings.bump_count)
        self.headings: list[str | None] = [None] * game.n_blocks
        self.started = False
        #: the wall-clock time of the clock's start (the first movement key), recorded as the episode's
        #: ``started_at`` when the game has a wall clock (people's sessions; docs/data-format.md)
        self._wall_clock = game.wall_clock
        self.started_at: str | None = None

    @property
    def positions(self):
        return self.recorder.positions

    @property
    def ticks(self) -> list[Tick]:
        return self.recorder.ticks

    def press(self, key: str, t_ms: float, **details) -> str:
        """A movement key while the game listens: logged, and its outcome returned — ``applied`` (the
        heading is latched), ``not_taught`` (the block follows its policy this round, or with 3-4 blocks
        the key's hand steers no block this round) or ``done`` (the block is home). The first key of a
        demonstrated block starts the clock. KeyError for a key that is no movement key."""
        found = self.binding.resolve(key)
        if found is None and self.binding.keymap.hand_of(key) is None:
            raise KeyError(key)
        agent, action = found if found is not None else (None, None)
        taught = agent in self.demonstrated
        if taught and not self.started:
            self.started = True
            t_ms = 0.0
            if self._wall_clock is not None:
                self.started_at = self._wall_clock()
        outcome = "not_taught" if not taught else "done" if self.recorder.done(agent) else "applied"
        self.recorder.log_key(t_ms if self.started else 0.0, key, outcome, **self._block_of(key), **details)
        if outcome == "applied":
            self.headings[agent] = action
        return outcome

    def shadow(self) -> "LiveDemonstration":
        """A copy to play ahead on (the autopilot's plan, ui/autopilot.py): its own recorder from the
        positions now, its own headings, no wall clock (it records no start time); it shares the rest
        (world, binding, policies), so pressing and ticking it leave this one as it was."""
        twin = copy.copy(self)
        twin.recorder = EpisodeRecorder(self.world, "demonstration", start=self.positions,
                                        bump_count=self.recorder.bump_count)
        twin.headings = list(self.headings)
        twin._wall_clock = None
        return twin

    def note(self, key: str, t_ms: float, outcome: str, **details) -> None:
        """A key press that moves nothing (``outcome``: ``paused``, ``countdown``, ``settle``, ``autoplay``,
        ``command``, ``unknown``): logged only, under :func:`key_log_name`."""
        if outcome in ("applied", "not_taught", "done"):
            raise ValueError(f"a key with outcome {outcome!r} goes through press()")
        self.recorder.log_key(t_ms if self.started else 0.0, key_log_name(key), outcome, **self._block_of(key),
                              **details)

    def _block_of(self, key: str) -> dict[str, Any]:
        """``{"block": the block the key is for this round, or None}`` in a game of 3 or 4 blocks, whose keys
        steer the round's taught blocks (schema 3, docs/data-format.md); nothing with two (the key map says it)."""
        if len(self.headings) == 2:
            return {}
        found = self.binding.resolve(key)
        return {"block": found[0] if found is not None else None}

    def set_heading(self, agent: int, action: str, t_ms: float) -> None:
        """Latch a heading as the key for it would (used by scripted participants)."""
        self.press(self.binding.key_for(agent, action), t_ms)

    def tick(self, t_ms: float) -> Tick:
        pos = self.recorder.positions
        if len(self.headings) == 2:  # unrolled: every tick of a two-block demonstration
            h0, h1 = self.headings
            demonstrated = self.demonstrated
            if 0 not in demonstrated:
                h0 = follow_policy(self.world, 0, self.policies[0], pos)
            if 1 not in demonstrated:
                h1 = follow_policy(self.world, 1, self.policies[1], pos)
            return self.recorder.tick((h0, h1), self.controllers, t_ms)
        acts = tuple(self.headings[i] if i in self.demonstrated else follow_policy(self.world, i, self.policies[i], pos)
                     for i in range(len(self.headings)))
        return self.recorder.tick(acts, self.controllers, t_ms)

    @property
    def finished(self) -> bool:
        """All demonstrated agents are done (§V-B: "until the goal is reached")."""
        demonstrated, done = self.demonstrated, self.recorder.done
        if len(demonstrated) == 1:  # BIBR: one taught block, every tick
            return done(demonstrated[0])
        if len(demonstrated) == 2:  # joint play
            return done(demonstrated[0]) and done(demonstrated[1])
        return all(self.recorder.done(i) for i in self.demonstrated)

    def finish(self, status: str, extra: dict[str, Any] | None = None) -> Episode:
        if status == "complete" and not self.finished:
            raise ValueError("a demonstration is complete only when its demonstrated agents are done")
        if self.started_at is not None:
            extra = {**(extra or {}), "started_at": self.started_at}
        return self.recorder.finish(status, extra=extra)


#: the longest key name the key log keeps (Textual's names are at most a dozen characters)
KEY_NAME_MAX = 32


def key_log_name(key: str) -> str:
    """A key's name as the key log keeps it: as given when it is printable text, else escaped to ASCII
    (``\\x1b``, ``\\ud800``: a lone surrogate, which a browser can send, could not be written as UTF-8
    and would make every save of the session fail), at most :data:`KEY_NAME_MAX` characters."""
    name = key if key.isprintable() else key.encode("unicode_escape").decode("ascii")
    return name[:KEY_NAME_MAX]


def wall_clock_ms() -> str:
    """Now, UTC, as ISO 8601 to the millisecond (``2026-01-01T10:00:00.123Z``)."""
    from datetime import datetime, timezone

    return datetime.now(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class Game:
    #: stamps each demonstration's ``started_at``; None: not recorded (simulated sessions, whose files
    #: stay reproducible and whose time is the simulator's). :class:`~bibr_tui.study.run.StudyRun` sets it
    wall_clock = None

    def __init__(self, world: World | GridMap, method: str, *, label: str, seed: int, index: int,
                 practice: bool = False, settings: GameSettings | None = None, tick_ms: float | None = None,
                 keymap: KeyMap = QWERTY):
        world = as_world(world)
        settings = settings or GameSettings()
        check_method(method, world.n_blocks, settings.group_size)
        self.world = world
        self.n_blocks = world.n_blocks
        #: the keyboard's keys per hand (the round's :meth:`binding` gives each hand its block)
        self.keymap = keymap
        #: the session's tick: a rollout's t_ms is its animation schedule, k × tick_ms
        self.tick_ms = float(tick_ms) if tick_ms is not None else world.motion.tick_ms
        self.method = method
        self.label = label
        self.seed = seed
        self.index = index
        self.practice = practice
        self.settings = settings
        n = self.n_blocks
        #: the learned policies (None: not taught yet)
        self.policies: list[ForestPolicy | None] = [None] * n
        #: ``ibr``: the blocks' sequence the groups go through (bibr and joint: 0, 1)
        self.sequence = block_sequence(settings, seed, n, index) if method == "ibr" else tuple(range(n))
        #: the block taught first (BIBR: ``bibr_first``; ibr: the sequence's first)
        self.first = self.sequence[0] if method == "ibr" else first_agent(settings, seed)
        #: θ₀ of each block: what it does before it is taught (None: hold still)
        self.initial = [ArbitraryPolicy(derive(seed, "theta0", index, i)) if settings.untrained == "arbitrary"
                        else None for i in range(n)]
        self.rounds: list[Round] = [Round(1, self.taught(1))]
        self.status = "in_progress"

    def taught(self, round_index: int) -> tuple[int, ...]:
        """The blocks the person teaches in round ``round_index`` (1-based), ascending."""
        return demonstrated_agents(self.method, round_index, self.first, sequence=self.sequence,
                                   group_size=self.settings.group_size)

    def binding(self, round_index: int | None = None) -> Binding:
        """The keys of a round (default: the current one): two blocks keep block i on hand i; with 3-4
        the taught blocks take the left hand, then the right (:func:`~bibr_tui.world.keymaps.hands_for`)."""
        taught = self.current_round.demonstrated_agents if round_index is None else self.taught(round_index)
        return Binding.of(self.keymap, self.n_blocks, taught)

    @property
    def sweep_rounds(self) -> int:
        """The rounds until every block has been taught once (bibr: 2, joint: 1, ibr: ceil(N / k))."""
        if self.method == "ibr":
            return sweep_rounds(self.n_blocks, self.settings.group_size)
        return 1 if self.method == "joint" else 2

    def acting(self, agent: int):
        """The policy that drives ``agent`` when the person does not: learned, else θ₀ (None: hold)."""
        learned = self.policies[agent]
        return learned if learned is not None else self.initial[agent]

    def controller_of(self, agent: int) -> str:
        if self.policies[agent] is not None:
            return "policy"
        return "arbitrary" if self.initial[agent] is not None else "hold"

    # --- where the game stands -------------------------------------------------
    @property
    def current_round(self) -> Round:
        return self.rounds[-1]

    @property
    def over(self) -> bool:
        return self.status != "in_progress"

    def controllers(self) -> tuple[str, ...]:
        demo = self.current_round.demonstrated_agents
        return tuple("human" if i in demo else self.controller_of(i) for i in range(self.n_blocks))

    @property
    def demonstrations_needed(self) -> int:
        return max(0, self.settings.demos_per_round - len(self.current_round.complete))

    # --- demonstrations --------------------------------------------------------
    def new_demonstration(self) -> LiveDemonstration:
        if self.over:
            raise RuntimeError("the game is over")
        if self.demonstrations_needed == 0:
            raise RuntimeError("this round has all its demonstrations; learn first")
        return LiveDemonstration(self)

    def add_demonstration(self, episode: Episode) -> None:
        if episode.kind != "demonstration":
            raise ValueError("not a demonstration")
        self.current_round.demonstrations.append(episode)

    # --- learning and rollout ---------------------------------------------------
    def training_rows(self, agent: int) -> tuple[list[list[int]], list[str]]:
        rounds = self.rounds if self.settings.aggregate_rounds else [self.current_round]
        X: list[list[int]] = []
        y: list[str] = []
        own = own_agent(self.settings.features, agent)
        for rnd in rounds:
            if agent not in rnd.demonstrated_agents:
                continue
            for ep in rnd.complete:
                for t in ep.ticks:
                    a = t.actions[agent]
                    if a is not None and t.controllers[agent] == "human":
                        X.append(features(t.positions, own))
                        y.append(a)
        return X, y

    def forest_seed(self, round_index: int, agent: int) -> int:
        return derive(self.seed, "forest", self.index, round_index, agent)

    def compute_round(self) -> RoundResult:
        """Train the demonstrated agents and roll out. Pure: mutates nothing."""
        rnd = self.current_round
        if self.demonstrations_needed:
            raise RuntimeError(f"round {rnd.index} needs {self.demonstrations_needed} more demonstrations")
        new: dict[int, ForestPolicy] = {}
        info = []
        for agent in rnd.demonstrated_agents:
            X, y = self.training_rows(agent)
            rs = self.forest_seed(rnd.index, agent)
            new[agent] = fit_policy(X, y, random_state=rs, n_estimators=self.settings.n_estimators,
                                    own=own_agent(self.settings.features, agent))
            info.append(TrainingInfo(agent, rs, len(X), sorted(set(y), key=ACTIONS.index)))
        policies = tuple(new.get(i, self.acting(i)) for i in range(self.n_blocks))
        controllers = tuple("policy" if i in new else self.controller_of(i) for i in range(self.n_blocks))
        s = self.settings
        horizon = horizon_by_rule(self.world, s.horizon_rule, per_free_cell=s.horizon_per_free_cell,
                                  demonstrations=rnd.complete)
        ep = rollout(self.world, policies, horizon=horizon, controllers=controllers, tick_ms=self.tick_ms,
                     bump_count=s.bump_count)
        return RoundResult(new, info, ep)

    def apply_round(self, result: RoundResult) -> None:
        """Store a round's result, then end the game or open the next round."""
        rnd = self.current_round
        for agent, pol in result.policies.items():
            self.policies[agent] = pol
        rnd.training = result.training
        rnd.rollout = result.rollout
        if result.rollout.status == "success" and self.settings.stop_on_success:
            self.status = "succeeded"
        elif rnd.index >= self.settings.max_rounds:
            self.status = "rounds_exhausted"
        else:
            self.rounds.append(Round(rnd.index + 1, self.taught(rnd.index + 1)))

    def learn(self) -> RoundResult:
        result = self.compute_round()
        self.apply_round(result)
        return result

    def abandon(self) -> None:
        if not self.over:
            self.status = "abandoned"

    # --- resume ---------------------------------------------------------------
    @classmethod
    def from_record(cls, world: World | GridMap, rec: dict[str, Any], *, seed: int, index: int,
                    settings: GameSettings, tick_ms: float | None = None, keymap: KeyMap = QWERTY) -> "Game":
        """Rebuild a recorded game; every learned round is retrained from its stored
        demonstrations with its stored seeds, and must reproduce the stored training
        and rollout exactly, so the policies are those before the interruption."""
        world = as_world(world)
        recorded = (rec.get("motion") or {}).get("motion", "cells")
        if recorded != world.motion.name:
            raise ResumeError(f"game {rec['label']!r} was played in the {recorded} motion model, "
                              f"not {world.motion.name}")
        if rec["map_sha256"] != world.sha256:
            raise ResumeError(f"game {rec['label']!r} was played on another version of map {rec['map']!r}")
        for key in RECORDED_OPTIONS:  # a record without them: today's rules (GameSettings' defaults)
            if rec.get(key, getattr(GameSettings, key)) != getattr(settings, key):
                raise ResumeError(f"game {rec['label']!r} was played with {key} = {rec.get(key)!r}, "
                                  f"the protocol says {getattr(settings, key)!r}")
        if rec["method"] == "ibr":
            for key in ("group_size", "group_order"):
                if rec.get(key) != getattr(settings, key):
                    raise ResumeError(f"game {rec['label']!r} was played with {key} = {rec.get(key)!r}, "
                                      f"the protocol says {getattr(settings, key)!r}")
        g = cls(world, rec["method"], label=rec["label"], seed=seed, index=index, practice=rec["practice"],
                settings=settings, tick_ms=tick_ms, keymap=keymap)
        if rec["method"] == "ibr" and rec.get("block_sequence") != list(g.sequence):
            raise ResumeError(f"game {rec['label']!r}: its block sequence {rec.get('block_sequence')!r} is not "
                              f"the one its seed gives ({list(g.sequence)})")
        g.rounds = []
        for r in rec["rounds"]:
            rnd = Round(r["index"], tuple(r["demonstrated_agents"]),
                        [Episode.from_json(e) for e in r["demonstrations"]])
            if rnd.demonstrated_agents != g.taught(rnd.index):
                raise ResumeError(f"round {rnd.index} of {rec['label']!r} names the wrong demonstrator")
            g.rounds.append(rnd)
            if r.get("rollout") is not None:
                result = g.compute_round()
                stored = [TrainingInfo(**t) for t in r.get("training", [])]
                if [t.to_json() for t in result.training] != [t.to_json() for t in stored]:
                    raise ResumeError(f"round {rnd.index} of {rec['label']!r}: retraining does not match the record")
                if result.rollout.to_json(world) != r["rollout"]:
                    raise ResumeError(f"round {rnd.index} of {rec['label']!r}: the retrained policies roll out "
                                      "differently than recorded (another scikit-learn version?)")
                for agent, pol in result.policies.items():
                    g.policies[agent] = pol
                rnd.training = result.training
                rnd.rollout = result.rollout
        if rec["status"] not in GAME_STATUSES:
            raise ResumeError(f"unknown game status {rec['status']!r}")
        g.status = rec["status"]
        return g

    # --- record ---------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        w = self.world
        return {
            **self._head(),
            "rounds": [
                {
                    **self._round_head(r),
                    "demonstrations": [e.to_json(w) for e in r.demonstrations],
                    "rollout": r.rollout.to_json(w) if r.rollout is not None else None,
                }
                for r in self.rounds
            ],
        }

    def to_json_text(self) -> str:
        """``json.dumps(self.to_json())`` (compact), reusing each finished episode's text."""
        w = self.world
        rounds = []
        for r in self.rounds:
            demos = ",".join(e.to_json_text(w) for e in r.demonstrations)
            roll = r.rollout.to_json_text(w) if r.rollout is not None else "null"
            rounds.append(_dumps(self._round_head(r))[:-1] + f',"demonstrations":[{demos}],"rollout":{roll}}}')
        return _dumps(self._head())[:-1] + ',"rounds":[' + ",".join(rounds) + "]}"

    def _head(self) -> dict[str, Any]:
        w = self.world
        return {
            "label": self.label,
            "map": w.name,
            "map_sha256": w.sha256,
            "map_rows": list(w.rows),
            "motion": w.motion.to_json(),
            "method": self.method,
            **({"n_blocks": w.n_blocks} if w.n_blocks != 2 else {}),  # schema 3 (records/store.py); absent: 2
            "first_agent": self.first,
            "untrained": self.settings.untrained,
            "bump_count": self.settings.bump_count,
            "horizon_rule": self.settings.horizon_rule,
            "features": self.settings.features,
            **self._groups(),
            "practice": self.practice,
            "status": self.status,
        }

    def _groups(self) -> dict[str, Any]:
        """``ibr``'s record of its groups (absent from bibr and joint games, whose records stay as they were)."""
        if self.method != "ibr":
            return {}
        return {"group_size": self.settings.group_size, "group_order": self.settings.group_order,
                "block_sequence": list(self.sequence)}

    @staticmethod
    def _round_head(r: Round) -> dict[str, Any]:
        return {"index": r.index, "demonstrated_agents": list(r.demonstrated_agents),
                "training": [t.to_json() for t in r.training]}


def _dumps(obj: Any) -> str:
    import json

    return json.dumps(obj, ensure_ascii=False, separators=(",", ":"))
