"""Playing games without a terminal: the scripted demonstrator at the keys.

Used by the tests, the benchmarks and ``bibr-tui simulate``. It drives the same
:class:`~bibr_tui.study.game.LiveDemonstration` the app drives, key by key and
tick by tick, so a headless session file has exactly the app's shape. Keys are
logged half a tick before the tick they act on; the first key starts the clock
at 0 and the first tick fires one tick later. If no best response exists (the
other agent's policy blocks the way for good), the participant keeps its
heading until the time limit and the demonstration is ``timed_out``.

The noise model (docs/simulation.md) acts on the key presses the demonstrator
wants, in milliseconds, so it means the same at any tick and in either motion
model. The demonstrator says, per block, which heading it wants and in how many
ticks it is due (:class:`~bibr_tui.learning.demonstrator.Intent`):

1. **timing of a planned turn** — a turn the participant sees coming (at the
   middle of a cell's turning window in the pixel world; every heading change in
   the cells model) is pressed at its due time plus an error drawn from
   N(0, ``timing_sd_ms``): early presses push the block into the corner's wall
   (bumps), late ones overshoot the opening;
2. **reaction to a surprise** — a correction nobody planned (after an early or
   late turn, a bump, the other block in the way) waits a reaction time,
   geometric in ticks with mean ``reaction_ms``;
3. **wrong turn** — with probability ``wrong_turn``, a planned turn first goes
   one of the two other ways for one tick, then is corrected;
4. **divided attention** (joint play only, the paper's bilateral deficit, §I–II)
   — with strength ``attention`` ≥ 0, the timing spread, the reaction time and
   the wrong-turn probability are multiplied by ``1 + attention``, and when both
   hands must press in the same tick the second waits a further reaction time of
   mean ``attention × reaction_ms``.

The first key of a demonstration is not delayed: the clock starts with it. After
any deviation the demonstrator decides again from where the blocks really are.
The parameters are flags; none was tuned to the paper's numbers.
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
    #: spread (SD) of the press of a planned turn around its due moment
    timing_sd_ms: float = 30.0
    #: mean delay of an unplanned correction
    reaction_ms: float = 250.0
    wrong_turn: float = 0.03
    attention: float = 1.0

    def __post_init__(self) -> None:
        if self.timing_sd_ms < 0 or self.reaction_ms < 0 or not 0 <= self.wrong_turn <= 1 or self.attention < 0:
            raise ValueError("noise: timing_sd_ms >= 0, reaction_ms >= 0, 0 <= wrong_turn <= 1, attention >= 0")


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
    scale = 1 + noise.attention if joint else 1.0
    sd_ticks = noise.timing_sd_ms * scale / tick_ms
    reaction_ticks = noise.reaction_ms * scale / tick_ms
    p_wrong = min(1.0, noise.wrong_turn * scale)
    # per block: the presses still to come [(tick, heading)], and the heading they aim at
    queue: dict[int, list[tuple[int, str]]] = {i: [] for i in live.demonstrated}
    aim: dict[int, str | None] = {i: None for i in live.demonstrated}
    max_ticks = int(time_limit_s * 1000 // tick_ms)
    stuck = False
    for k in range(1, max_ticks + 1):
        t_key = 0.0 if not live.started else (k - 0.5) * tick_ms
        # the participant's intention (what it has decided to press) breaks ties, not the heading
        # still latched while its reaction is under way
        intended = (aim.get(0) or live.headings[0], aim.get(1) or live.headings[1])
        if stuck:
            wants: tuple = (None, None)
        else:
            try:
                wants = demo.intents(live.positions, intended)
            except NoBestResponse:  # the other block's policy blocks the way for good: the time limit ends it
                stuck, wants = True, (None, None)
        n_new = 0
        for i in live.demonstrated:
            it = wants[i]
            if it is None or it.heading == aim[i]:
                continue
            aim[i] = it.heading
            if live.headings[i] == it.heading:
                queue[i] = []
                continue
            if live.headings[i] is None:
                d = 0  # the first key starts the clock
            elif it.planned:
                d = max(0, it.due + round(rng.gauss(0.0, sd_ticks))) if sd_ticks > 0 else it.due
            else:
                d = geometric(rng, reaction_ticks)
            if joint and n_new == 1:  # one key at a time: the second hand waits
                d += geometric(rng, noise.attention * noise.reaction_ms / tick_ms)
            n_new += 1
            presses = []
            if it.planned and live.headings[i] is not None and rng.random() < p_wrong:
                wrong = rng.choice([a for a in ACTIONS if a not in (it.heading, live.headings[i])])
                presses.append((k + d, wrong))
                d += 1
            presses.append((k + d, it.heading))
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


NOISELESS = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=0.0, attention=0.0)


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
