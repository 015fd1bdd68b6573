"""Games taught by groups played by hand-made best responses (tests of issue 26): a breadth-first
search of the taught group's headings against the others' policies, pressed as keys; the study's own
game of teaching by groups in the cells model (:func:`cells_game`)."""

from __future__ import annotations

import itertools
from collections import deque

from bibr_tui.learning.rollout import follow_policy
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

#: the cells model, two demonstrations a round, at most six rounds
CELLS = GameSettings(motion="cells", demos_per_round=2, max_rounds=6)


def cells_game(map_name: str = "trio-cells", k: int = 1, order: str = "round-robin", seed: int = 3, **kw) -> Game:
    """The study's game taught by groups of ``k`` (``order`` of the blocks) on ``map_name``, cells model."""
    settings = GameSettings(**{**CELLS.__dict__, "group_size": k, "group_order": order, **kw})
    return Game(make_world(resolve_map(map_name), "cells"), "ibr", label="g", seed=seed, index=1, settings=settings)


def best_response(game: Game, live) -> list[tuple[str | None, ...]]:
    """The fewest ticks' headings of the taught blocks that bring them all home while every other block
    follows what drives it (breadth first over joint positions; the others' policies are functions of
    the positions, so the positions are the whole state)."""
    w, taught = game.world, live.demonstrated
    start = live.positions
    parent: dict = {start: None}
    todo = deque([start])
    while todo:
        pos = todo.popleft()
        if all(w.done(i, pos[i]) for i in taught):
            plan = []
            while parent[pos] is not None:
                pos, acts = parent[pos]
                plan.append(acts)
            return plan[::-1]
        for choice in itertools.product(ACTIONS, repeat=len(taught)):
            mine = dict(zip(taught, choice))
            acts = tuple(None if w.done(i, pos[i]) else mine[i] if i in mine
                         else follow_policy(w, i, live.policies[i], pos) for i in range(w.n_blocks))
            nxt = w.step(pos, acts).positions
            if nxt not in parent:
                parent[nxt] = (pos, tuple(mine.get(i) for i in range(w.n_blocks)))
                todo.append(nxt)
    raise AssertionError("no best response")


def demonstrate_best(game: Game):
    """One complete demonstration: the best response pressed as keys (a heading set every tick)."""
    live = game.new_demonstration()
    plan = best_response(game, live)
    for n, acts in enumerate(plan):
        for i, a in enumerate(acts):
            if a is not None and not live.recorder.done(i):
                live.set_heading(i, a, n * game.tick_ms)
        live.tick(n * game.tick_ms)
    ep = live.finish("complete")
    game.add_demonstration(ep)
    return ep


def play(game: Game) -> None:
    while not game.over:
        while game.demonstrations_needed:
            demonstrate_best(game)
        game.learn()
