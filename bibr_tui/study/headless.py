"""Playing games without a terminal: the scripted demonstrator at the keys.

Used by the tests, the benchmarks and ``bibr-tui simulate``. It drives the same
:class:`~bibr_tui.study.game.LiveDemonstration` the app drives, key by key and
tick by tick, so a headless session file has exactly the app's shape. Keys are
logged half a tick before the tick they act on; the first key starts the clock
at 0 and the first tick fires one tick later. If no best response exists (the
other agent's policy blocks the way for good), the participant keeps its
heading until the time limit and the demonstration is ``timed_out``.

The noise model (docs/simulation.md) acts on the *heading changes* the
demonstrator wants. Whenever the best response asks agent ``i`` to take a new
heading:

1. **reaction delay** — the key is pressed ``d`` ticks late, ``d`` geometric
   with mean ``reaction_ticks`` (P(d = k) = (1 − q) qᵏ, q = m / (1 + m)); the
   block keeps going the old way meanwhile (a late turn, often a bump);
2. **wrong turn** — with probability ``wrong_turn``, the participant first
   presses one of the other directions for one tick, then corrects;
3. **divided attention** (joint play only, the paper's bilateral deficit, §I–II)
   — with strength ``attention`` ≥ 0, the mean delay becomes
   ``reaction_ticks × (1 + attention)``, the wrong-turn probability
   ``wrong_turn × (1 + attention)``, and when both hands must change heading in
   the same tick the second waits a further geometric delay of mean
   ``attention`` ticks (one key at a time).

After any deviation the demonstrator plans again from where the blocks really
are. The parameters are flags; none was tuned to the paper's numbers.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass

from bibr_tui.learning.demonstrator import NoBestResponse, ScriptedDemonstrator
from bibr_tui.study.game import Game
from bibr_tui.study.run import DEFAULT_TICK_MS, DEFAULT_TIME_LIMIT_S
from bibr_tui.study.seeds import derive
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.episode import Episode

#: Consecutive timed-out demonstrations after which a scripted participant gives up the game.
MAX_CONSECUTIVE_TIMEOUTS = 3


@dataclass(frozen=True)
class NoiseModel:
    reaction_ticks: float = 0.5
    wrong_turn: float = 0.03
    attention: float = 1.0

    def __post_init__(self) -> None:
        if self.reaction_ticks < 0 or not 0 <= self.wrong_turn <= 1 or self.attention < 0:
            raise ValueError("noise: reaction_ticks >= 0, 0 <= wrong_turn <= 1, attention >= 0")


def geometric(rng: random.Random, mean: float) -> int:
    if mean <= 0:
        return 0
    q = mean / (1 + mean)
    k = 0
    while rng.random() < q:
        k += 1
    return k


def noisy_demonstration(game: Game, seed: int, noise: NoiseModel, *, tick_ms: float = DEFAULT_TICK_MS,
                        time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """One demonstration by a simulated participant (module docstring)."""
    rng = random.Random(seed)
    live = game.new_demonstration()
    demo = ScriptedDemonstrator(game.world, live.demonstrated, live.policies, seed=seed)
    joint = len(live.demonstrated) == 2
    mean_delay = noise.reaction_ticks * (1 + noise.attention if joint else 1)
    p_wrong = min(1.0, noise.wrong_turn * (1 + noise.attention if joint else 1))
    # per agent: list of (tick, heading) presses still to come, and the heading they aim at
    queue: dict[int, list[tuple[int, str]]] = {i: [] for i in live.demonstrated}
    aim: dict[int, str | None] = {i: None for i in live.demonstrated}
    max_ticks = int(time_limit_s * 1000 // tick_ms)
    stuck = False
    for k in range(1, max_ticks + 1):
        t_key = 0.0 if not live.started else (k - 0.5) * tick_ms
        if not stuck:
            try:
                # the participant's intention (what it has decided to press) breaks ties, not the
                # heading still latched while its reaction is under way
                intended = tuple(aim.get(i) or live.headings[i] for i in (0, 1))
                want = demo.headings(live.positions, intended)
            except NoBestResponse:
                stuck = True
                want = (None, None)
            changes = [i for i in live.demonstrated if want[i] is not None and want[i] != aim[i]]
            for n, i in enumerate(changes):
                aim[i] = want[i]
                if live.headings[i] == want[i]:
                    queue[i] = []
                    continue
                # the first heading of a demonstration has no reaction delay: the clock starts at the key
                d = 0 if live.headings[i] is None else geometric(rng, mean_delay)
                if joint and n == 1:
                    d += geometric(rng, noise.attention)
                presses = []
                if live.headings[i] is not None and rng.random() < p_wrong:
                    wrong = rng.choice([a for a in ACTIONS if a not in (want[i], live.headings[i])])
                    presses.append((k + d, wrong))
                    d += 1
                presses.append((k + d, want[i]))
                queue[i] = presses
        for i in live.demonstrated:
            while queue[i] and queue[i][0][0] <= k:
                _, heading = queue[i].pop(0)
                live.set_heading(i, heading, t_key)
        if not live.started:
            live.set_heading(live.demonstrated[0], "up", 0.0)
        live.tick(k * tick_ms)
        if live.finished:
            return live.finish("complete", extra={"tick_ms": tick_ms, "late_ticks": 0})
    return live.finish("timed_out", extra={"tick_ms": tick_ms, "late_ticks": 0})


NOISELESS = NoiseModel(reaction_ticks=0.0, wrong_turn=0.0, attention=0.0)


def scripted_demonstration(game: Game, seed: int, *, tick_ms: float = DEFAULT_TICK_MS,
                           time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """One demonstration by the noiseless scripted demonstrator (keys pressed on time)."""
    return noisy_demonstration(game, seed, NOISELESS, tick_ms=tick_ms, time_limit_s=time_limit_s)


def play_game(game: Game, seed: int, *, on_change: Callable[[], object] | None = None,
              tick_ms: float = DEFAULT_TICK_MS,
              demonstrate: Callable[[Game, int], Episode] | None = None) -> Game:
    """Play a whole game: ``demonstrate(game, seed)`` gives each demonstration (default: the
    noiseless scripted demonstrator); ``on_change`` runs after every demonstration and every
    rollout (where the app saves the session). After ``MAX_CONSECUTIVE_TIMEOUTS`` time-outs in a
    row the participant gives the game up."""
    if demonstrate is None:
        def demonstrate(g: Game, s: int) -> Episode:
            return scripted_demonstration(g, s, tick_ms=tick_ms)
    timeouts = 0
    n = 0
    while not game.over:
        while game.demonstrations_needed and not game.over:
            n += 1
            ep = demonstrate(game, derive(seed, "demonstrator", game.index, n))
            game.add_demonstration(ep)
            timeouts = timeouts + 1 if ep.status == "timed_out" else 0
            if timeouts >= MAX_CONSECUTIVE_TIMEOUTS:
                game.abandon()
            if on_change:
                on_change()
        if game.over:
            break
        game.learn()
        if on_change:
            on_change()
    return game
