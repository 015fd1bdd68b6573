"""Playing games without a terminal: the scripted demonstrator at the keys.

Used by the tests now and by ``bibr-tui simulate``. It drives the same
:class:`~bibr_tui.study.game.LiveDemonstration` the app drives, key by key and
tick by tick, so a headless session file has exactly the app's shape.
"""

from __future__ import annotations

from collections.abc import Callable

from bibr_tui.learning.demonstrator import NoBestResponse, ScriptedDemonstrator
from bibr_tui.study.game import Game
from bibr_tui.study.seeds import derive
from bibr_tui.world.episode import Episode

DEFAULT_TICK_MS = 100
DEFAULT_TIME_LIMIT_S = 60.0
#: Consecutive timed-out demonstrations after which a scripted participant gives up the game.
MAX_CONSECUTIVE_TIMEOUTS = 3


def scripted_demonstration(game: Game, seed: int, *, tick_ms: float = DEFAULT_TICK_MS,
                           time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """One demonstration by the scripted demonstrator.

    Keys are logged half a tick before the tick they act on; the first key starts
    the clock at 0 and the first tick fires one tick later. If no best response
    exists (the other agent's policy blocks the way for good), the participant
    keeps its last heading until the time limit and the demonstration is
    ``timed_out``.
    """
    live = game.new_demonstration()
    demo = ScriptedDemonstrator(game.world, live.demonstrated, live.policies, seed=seed)
    max_ticks = int(time_limit_s * 1000 // tick_ms)
    stuck = False
    for k in range(1, max_ticks + 1):
        t_tick = k * tick_ms
        if not stuck:
            try:
                heads = demo.headings(live.positions, (live.headings[0], live.headings[1]))
            except NoBestResponse:
                stuck = True
                heads = (None, None)
            for i in live.demonstrated:
                if heads[i] is not None and heads[i] != live.headings[i]:
                    live.set_heading(i, heads[i], 0.0 if not live.started else t_tick - tick_ms / 2)
        if not live.started:
            # Nothing to press (stuck before the first key): a person would press something.
            agent = live.demonstrated[0]
            live.set_heading(agent, "up", 0.0)
        live.tick(t_tick)
        if live.finished:
            return live.finish("complete")
    return live.finish("timed_out")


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
