"""Playing games without a terminal: the scripted demonstrator at the keys.

Used by the tests, the benchmarks and ``bibr-tui simulate``. It drives the same
:class:`~bibr_tui.study.game.LiveDemonstration` the app drives, key by key and
tick by tick, so a headless session file has exactly the app's shape. Keys are
logged half a tick before the tick they act on; the first key starts the clock
at 0 and the first tick fires one tick later. If no best response exists (the
other agent's policy blocks the way for good), the participant keeps its
heading until the time limit and the demonstration is ``timed_out``.

The noise model (docs/simulation.md, where every default has its source) acts
on the key presses the demonstrator wants, in milliseconds, so it means the same
at any tick and in either motion model. The demonstrator says, per block, which
heading it wants and in how many ticks it is due
(:class:`~bibr_tui.learning.demonstrator.Intent`):

1. **timing of a planned turn** — a turn the participant sees coming (at the
   middle of a cell's turning window in the pixel world; every heading change in
   the cells model) is pressed at its due time plus an error drawn from
   N(0, ``timing_sd_ms``): early presses push the block into the corner's wall
   (bumps), late ones overshoot the opening;
2. **reaction to a surprise** — a correction nobody planned (after an early or
   late turn, a bump, the other block in the way) waits a reaction time,
   geometric in ticks with mean ``reaction_ms``;
3. **wrong key** — with probability ``wrong_turn``, a planned turn first goes one
   of the two other ways for one tick, then is corrected;
4. **two hands at once** (joint play only) — the cost depends on what the hands
   do, as the bimanual-coordination literature finds: when both hands must press
   within ``bimanual_window_ms`` of each other, mirror-symmetric presses (left
   hand ``a`` with right hand ``→``, ``w`` with ``↑`` …: homologous fingers) are
   grouped at no cost; different ones interfere: the later press waits a further
   delay, geometric with mean ``bimanual_delay_ms``, and with probability
   ``mirror_intrusion`` the hand first presses the mirror image of the other
   hand's key (an assimilation error), corrected after a reaction time.

The first key of a demonstration is not delayed: the clock starts with it. After
any deviation the demonstrator decides again from where the blocks really are.
Nothing here was tuned to the paper's numbers; :data:`NO_NOISE` is the scripted
optimum.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass

from bibr_tui.errors import NoBestResponse, NoiseError
from bibr_tui.learning.demonstrator import Intent, ScriptedDemonstrator
from bibr_tui.study.game import Game, LiveDemonstration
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
    #: probability that a planned turn starts with a wrong key
    wrong_turn: float = 0.02
    #: two presses closer than this are one bimanual act
    bimanual_window_ms: float = 100.0
    #: mean extra delay of the later of two different (non-mirror) presses
    bimanual_delay_ms: float = 150.0
    #: probability that the later of two different presses first copies the other hand's mirror image
    mirror_intrusion: float = 0.1

    def __post_init__(self) -> None:
        if min(self.timing_sd_ms, self.reaction_ms, self.bimanual_window_ms, self.bimanual_delay_ms) < 0 \
                or not 0 <= self.wrong_turn <= 1 or not 0 <= self.mirror_intrusion <= 1:
            raise NoiseError("noise: times >= 0 ms, 0 <= wrong_turn <= 1, 0 <= mirror_intrusion <= 1")


#: Keys of homologous fingers (WASD and the arrows): a press of one hand and its mirror image of the other.
MIRROR = {"left": "right", "right": "left", "up": "up", "down": "down"}


def geometric(rng: random.Random, mean: float) -> int:
    if mean <= 0:
        return 0
    q = mean / (1 + mean)
    k = 0
    while rng.random() < q:
        k += 1
    return k


def _later_press(rng: random.Random, presses: list[tuple[int, str]], other_heading: str, heading_now: str | None,
                 noise: NoiseModel, tick_ms: float) -> list[tuple[int, str]]:
    """The later of two different presses of one bimanual act (``presses``: the hand's presses to come,
    its intended key last) when the other hand presses ``other_heading``: they wait a further delay,
    and may first go the mirror image of the other hand's key, corrected after a reaction time."""
    delay = geometric(rng, noise.bimanual_delay_ms / tick_ms)
    out = [(t + delay, h) for t, h in presses]
    if rng.random() < noise.mirror_intrusion and MIRROR[other_heading] != heading_now:
        correction = max(1, geometric(rng, noise.reaction_ms / tick_ms))
        out = [(out[0][0], MIRROR[other_heading])] + [(t + correction, h) for t, h in out]
    return out


class _Hands:
    """The simulated participant's hands, per demonstrated block: the presses still to come
    ``[(tick, heading)]`` (``queue``), the heading they aim at (``aim``), the tick and heading of the
    last press decided, to come or made (``decided``), and of the last press made (``pressed``)."""

    def __init__(self, blocks: tuple[int, ...]):
        self.queue: dict[int, list[tuple[int, str]]] = {i: [] for i in blocks}
        self.aim: dict[int, str | None] = {i: None for i in blocks}
        self.decided: dict[int, tuple[int, str] | None] = {i: None for i in blocks}
        self.pressed: dict[int, tuple[int, str] | None] = {i: None for i in blocks}


def noisy_demonstration(game: Game, seed: int, noise: NoiseModel, *, tick_ms: float = DEFAULT_TICK_MS,
                        time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """One demonstration by a simulated participant (module docstring)."""
    rng = random.Random(seed)
    live = game.new_demonstration()
    demo = ScriptedDemonstrator(game.world, live.demonstrated, live.policies, seed=seed)
    hands = _Hands(tuple(live.demonstrated))
    stuck = False
    k = 0
    while True:
        k += 1
        t_key = 0.0 if not live.started else (k - 0.5) * tick_ms
        # the participant's intention (what it has decided to press) breaks ties, not the heading
        # still latched while its reaction is under way
        aim, headings = hands.aim, live.headings
        if len(headings) == 2:
            intended: tuple = (aim.get(0) or headings[0], aim.get(1) or headings[1])
        else:
            intended = tuple(aim.get(i) or h for i, h in enumerate(headings))
        if stuck:
            wants: tuple = (None,) * len(intended)
        else:
            try:
                wants = demo.intents(live.positions, intended)
            except NoBestResponse:  # the other block's policy blocks the way for good: the time limit ends it
                stuck, wants = True, (None,) * len(intended)
        for i in live.demonstrated:
            it = wants[i]
            if it is not None and it.heading != hands.aim[i]:
                _decide_presses(rng, live, hands, i, it, k, noise, tick_ms)
        for i in live.demonstrated:
            while hands.queue[i] and hands.queue[i][0][0] <= k:
                hands.pressed[i] = hands.queue[i].pop(0)
                live.set_heading(i, hands.pressed[i][1], t_key)
        ended = tick_or_end(live, k, tick_ms, time_limit_s)
        if ended is not None:
            return ended


def _press_delay(rng: random.Random, it: Intent, first_key: bool, noise: NoiseModel, tick_ms: float) -> int:
    """Ticks from now to the press of a new intention: none for the first key (it starts the clock),
    the turn's due time give or take the timing spread for a planned turn, a reaction time for a
    correction."""
    if first_key:
        return 0
    sd_ticks = noise.timing_sd_ms / tick_ms
    if it.planned:
        return max(0, it.due + round(rng.gauss(0.0, sd_ticks))) if sd_ticks > 0 else it.due
    return geometric(rng, noise.reaction_ms / tick_ms)


def _decide_presses(rng: random.Random, live: LiveDemonstration, hands: _Hands, i: int, it: Intent, k: int,
                    noise: NoiseModel, tick_ms: float) -> None:
    """Block ``i``'s hand takes up a new intention ``it`` at tick ``k``: the presses it will make (a
    wrong key first, sometimes), and in joint play the bimanual cost when the other hand presses a
    different key at about the same time (module docstring)."""
    hands.aim[i] = it.heading
    if live.headings[i] == it.heading:
        # the block goes that way already: the presses still to come are called off, and the
        # other hand no longer has them to coordinate with
        hands.queue[i] = []
        hands.decided[i] = hands.pressed[i]
        return
    first_key = live.headings[i] is None
    d = _press_delay(rng, it, first_key, noise, tick_ms)
    j = next((b for b in live.demonstrated if b != i), 1 - i)  # the other hand's block (two taught)
    other = hands.decided.get(j)
    joint = len(live.demonstrated) == 2
    if joint and not first_key and other is not None and abs(k + d - other[0]) <= noise.bimanual_window_ms / tick_ms \
            and MIRROR[it.heading] != other[1]:
        # two different presses at once: the later waits, and may first copy the other's mirror image
        if k + d >= other[0]:
            hands.queue[i] = _later_press(rng, [(k + d, it.heading)], other[1], live.headings[i], noise, tick_ms)
            hands.decided[i] = hands.queue[i][-1]
            return
        # the other hand's press, still to come (a press made is never later than now), is the later
        hands.queue[j] = _later_press(rng, hands.queue[j], it.heading, live.headings[j], noise, tick_ms)
        hands.decided[j] = hands.queue[j][-1]
    presses = []
    if it.planned and not first_key and rng.random() < noise.wrong_turn:
        wrong = rng.choice([a for a in ACTIONS if a not in (it.heading, live.headings[i])])
        presses.append((k + d, wrong))
        d += 1
    presses.append((k + d, it.heading))
    hands.queue[i] = presses
    hands.decided[i] = (k + d, it.heading)


NO_NOISE = NoiseModel(timing_sd_ms=0.0, reaction_ms=0.0, wrong_turn=0.0, bimanual_window_ms=0.0,
                      bimanual_delay_ms=0.0, mirror_intrusion=0.0)


def tick_or_end(live: LiveDemonstration, k: int, tick_ms: float, time_limit_s: float) -> Episode | None:
    """Tick ``k`` of a simulated demonstration, after its keys: the clock starts (with an "up" of the
    taught block) if no key has yet, the world ticks, and the episode ends ``complete`` when the taught
    blocks are home or ``timed_out`` at the first tick at or past the limit (the app's rule); else None."""
    if not live.started:
        live.set_heading(live.demonstrated[0], "up", 0.0)
    live.tick(k * tick_ms)
    if live.finished:
        return live.finish("complete", extra={"tick_ms": tick_ms, "late_ticks": 0})
    if k * tick_ms >= time_limit_s * 1000:
        return live.finish("timed_out", extra={"tick_ms": tick_ms, "late_ticks": 0})
    return None


def scripted_demonstration(game: Game, seed: int, *, tick_ms: float = DEFAULT_TICK_MS,
                           time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """One demonstration by the noiseless scripted demonstrator (keys pressed on time)."""
    return noisy_demonstration(game, seed, NO_NOISE, tick_ms=tick_ms, time_limit_s=time_limit_s)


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
