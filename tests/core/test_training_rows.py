"""Algorithm 1's training rows, on hand-made games whose rows per round are written out here.

Paper §V-B, Alg. 1: in round k the person demonstrates agent i (BIBR: agent 0 in round 1, then
alternating; joint: both), the other agent is driven by its current policy θ_{k−1}^{−i} (or holds at
its start while it has none), and agent i's forest is trained on the state–action pairs of *this
round's* complete demonstrations, rows being the ticks in which the person drove it. With
``aggregate_rounds`` every round in which the agent was demonstrated counts.

Every expected row below is worked out from the map and the documented geometry, not from the code:

- cells model: a position is the cell (row, col); a block moves one cell per tick;
- pixels model: 30 px cells, 18 px blocks centred in their start cell (offset 6 px), 2 px a tick;
  a block is done when all of it lies inside its goal cell, so one coming from the side is done when
  its left (right) edge has entered the goal cell: x ≥ 30·col (x ≤ 30·col + 12).

The map: agent 0 (A) runs right along row 1 to its goal a, agent 1 (B) left along row 2 to b;
their lanes never touch (rows 30 px apart, blocks 18 px tall), so each block's positions follow
from its own keys (or its policy) alone.

    #######
    #A...a#      A = (1, 1), a = (1, 5)
    #b...B#      B = (2, 5), b = (2, 1)
    #######

Cells: A is done after 4 "right" ticks. Pixels: A starts at x = 36, y = 36 and is done at
x ≥ 150, after (150 − 36) / 2 = 57 ticks; B starts at x = 156, y = 66 and is done at x ≤ 42, after
(156 − 42) / 2 = 57 ticks. A block pressed "up" (A) or "down" (B) first: in cells it bumps at once
(the wall is next to it); in pixels it moves 6 px (36 → 30, resp. 66 → 72), flush against the wall,
then bumps.

Single-class forests answer their class everywhere, so a policy trained only on "right" rows (or
"left" rows) is "always right" ("always left"): the positions of a policy-driven block are known too.
"""

from __future__ import annotations

import hashlib

import pytest

from bibr_tui.study.game import Game, GameSettings, TrainingInfo
from bibr_tui.world.motion import make_world
from builders import LANES

GRID = LANES


class Geometry:
    """The documented geometry of the lanes map, per motion model (numbers from the docstring)."""

    def __init__(self, motion: str):
        self.motion = motion
        if motion == "cells":
            self.a_start, self.b_start = (1, 1), (2, 5)
            self.run = 4  # ticks from start to goal
            self.a_step, self.b_step = (0, 1), (0, -1)  # one cell right / left
            self.a_up = [(1, 1), (1, 1)]  # positions at the start of 2 "up" ticks: both bumps
            self.b_down = [(2, 5), (2, 5)]
            self.a_flush, self.b_flush = (1, 1), (2, 5)
        else:
            self.a_start, self.b_start = (36, 36), (156, 66)
            self.run = 57
            self.a_step, self.b_step = (2, 0), (-2, 0)
            # 5 "up" ticks: at y = 36, 34, 32 it moves; at y = 30 it is flush with the wall and bumps twice
            self.a_up = [(36, 36), (36, 34), (36, 32), (36, 30), (36, 30)]
            self.b_down = [(156, 66), (156, 68), (156, 70), (156, 72), (156, 72)]
            self.a_flush, self.b_flush = (36, 30), (156, 72)

    def a_at(self, k: int, start=None) -> tuple[int, int]:
        """A after k "right" ticks (it stops when done)."""
        s = start or self.a_start
        k = min(k, self.run)
        return (s[0] + k * self.a_step[0], s[1] + k * self.a_step[1])

    def b_at(self, k: int, start=None) -> tuple[int, int]:
        s = start or self.b_start
        k = min(k, self.run)
        return (s[0] + k * self.b_step[0], s[1] + k * self.b_step[1])


def row(p0, p1) -> list[int]:
    return [p0[0], p0[1], p1[0], p1[1]]


def seed_of(seed: int, game: int, rnd: int, agent: int) -> int:
    """docs/model.md: the first four bytes of SHA-256 of "seed:forest:g:k:i", masked to 31 bits."""
    digest = hashlib.sha256(f"{seed}:forest:{game}:{rnd}:{agent}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFF_FFFF


def demonstrate(game: Game, presses: dict[int, list[str]], *, status: str = "complete", ticks: int | None = None):
    """Press ``presses[k]`` (keys) before tick k (0-based), tick until the demonstrated blocks are done
    (or ``ticks`` ticks), and record the demonstration with ``status``."""
    live = game.new_demonstration()
    k = 0
    while (not live.finished if ticks is None else k < ticks):
        for key in presses.get(k, []):
            live.press(key, k * 20.0)
        live.tick((k + 1) * 20.0)
        k += 1
        assert k < 1000, "the demonstration never finished"
    ep = live.finish(status)
    game.add_demonstration(ep)
    return ep


def straight(key: str) -> dict[int, list[str]]:
    return {0: [key]}


def detour(first: str, n_first: int, then: str) -> dict[int, list[str]]:
    return {0: [first], n_first: [then]}


@pytest.fixture(params=["cells", "pixels"])
def geo(request):
    return Geometry(request.param)


def new_game(geo: Geometry, method: str, *, aggregate: bool = False, rounds: int = 3) -> Game:
    w = make_world(GRID, geo.motion)
    return Game(w, method, label="lanes", seed=41, index=2,
                settings=GameSettings(demos_per_round=2, max_rounds=rounds, stop_on_success=False,
                                      aggregate_rounds=aggregate, motion=geo.motion))


def bibr_rounds(geo: Geometry):
    """The BIBR game of the tests below, round by round: (agent, expected X, expected y)."""
    n, g = geo.run, geo
    # Round 1: A demonstrated (straight right, twice), B holds at its start (θ0). An abandoned and a
    # timed-out demonstration in between are recorded but are no training data.
    r1_x = [row(g.a_at(k), g.b_start) for k in range(n)] * 2
    r1_y = ["right"] * (2 * n)
    # Round 2: B demonstrated (straight left, twice); A is driven by its round-1 policy ("always right")
    # and moves at the same time.
    r2_x = [row(g.a_at(k), g.b_at(k)) for k in range(n)] * 2
    r2_y = ["left"] * (2 * n)
    # Round 3: A demonstrated again while B follows its round-2 policy ("always left"):
    # once straight, once first "up" into the wall, then right. B is done after n ticks and stays.
    u = len(g.a_up)
    r3_x = [row(g.a_at(k), g.b_at(k)) for k in range(n)]
    r3_x += [row(g.a_up[k], g.b_at(k)) for k in range(u)]
    r3_x += [row(g.a_at(k, g.a_flush), g.b_at(u + k)) for k in range(n)]
    r3_y = ["right"] * n + ["up"] * u + ["right"] * n
    return (0, r1_x, r1_y), (1, r2_x, r2_y), (0, r3_x, r3_y)


def play_bibr(game: Game, geo: Geometry, check) -> None:
    """Play the three rounds of :func:`bibr_rounds`; ``check(round_index, game)`` runs before each learn."""
    demonstrate(game, straight("d"))
    demonstrate(game, straight("d"), status="abandoned", ticks=3)
    demonstrate(game, straight("w"), status="timed_out", ticks=5)
    demonstrate(game, straight("d"))
    check(1, game)
    game.learn()
    for _ in range(2):
        demonstrate(game, straight("left"))
    check(2, game)
    game.learn()
    demonstrate(game, straight("d"))
    demonstrate(game, detour("w", len(geo.a_up), "d"))
    check(3, game)
    game.learn()


def test_bibr_trains_each_round_on_that_round_s_complete_demonstrations_only(geo):
    game = new_game(geo, "bibr")
    expected = bibr_rounds(geo)

    def check(k, g):
        agent, X, y = expected[k - 1]
        other = 1 - agent
        assert g.current_round.demonstrated_agents == (agent,)
        got_x, got_y = g.training_rows(agent)
        assert got_y == y, f"round {k}: labels"
        assert got_x == X, f"round {k}: states"
        assert g.training_rows(other) == ([], []), f"round {k}: agent {other} is not demonstrated"

    play_bibr(game, geo, check)
    n = geo.run
    assert [len(expected[k][1]) for k in range(3)] == [2 * n, 2 * n, 2 * n + len(geo.a_up)]
    classes = [["right"], ["left"], ["up", "right"]]
    for k, (rnd, (agent, X, _)) in enumerate(zip(game.rounds, expected), start=1):
        assert [t.to_json() for t in rnd.training] == [
            TrainingInfo(agent, seed_of(41, 2, k, agent), len(X), classes[k - 1]).to_json()]


def test_bibr_with_aggregation_trains_on_every_round_the_agent_was_demonstrated(geo):
    game = new_game(geo, "bibr", aggregate=True)
    (_, x1, y1), (_, x2, y2), (_, x3, y3) = bibr_rounds(geo)

    def check(k, g):
        if k == 1:
            assert g.training_rows(0) == (x1, y1) and g.training_rows(1) == ([], [])
        elif k == 2:
            assert g.training_rows(1) == (x2, y2)
            assert g.training_rows(0) == (x1, y1), "round 2 is not a demonstration of agent 0"
        else:
            assert g.training_rows(0) == (x1 + x3, y1 + y3)
            assert g.training_rows(1) == (x2, y2), "the policy-driven ticks of round 3 are not rows of agent 1"

    play_bibr(game, geo, check)
    assert [r.training[0].rows for r in game.rounds] == [len(x1), len(x2), len(x1) + len(x3)]


def joint_rounds(geo: Geometry):
    """The joint game: both blocks demonstrated every round. Round 1: both straight, twice. Round 2:
    once straight, once A straight while B first presses "down" into the wall, then left."""
    n, g = geo.run, geo
    r1 = ([row(g.a_at(k), g.b_at(k)) for k in range(n)] * 2, ["right"] * (2 * n),
          [row(g.a_at(k), g.b_at(k)) for k in range(n)] * 2, ["left"] * (2 * n))
    u = len(g.b_down)
    # second demonstration of round 2: A runs right from tick 0 and is done after n ticks; B spends u
    # ticks going down, then n ticks left. Rows of A: its n ticks; rows of B: its u + n ticks.
    b2 = [*g.b_down, *(g.b_at(k, g.b_flush) for k in range(n))]
    a2 = [g.a_at(k) for k in range(u + n)]
    straight_a = [row(g.a_at(k), g.b_at(k)) for k in range(n)]
    r2 = (straight_a + [row(a2[k], b2[k]) for k in range(n)], ["right"] * (2 * n),
          straight_a + [row(a2[k], b2[k]) for k in range(u + n)], ["left"] * n + ["down"] * u + ["left"] * n)
    return r1, r2


def play_joint(game: Game, geo: Geometry, check) -> None:
    for _ in range(2):
        demonstrate(game, {0: ["d", "left"]})
    check(1, game)
    game.learn()
    demonstrate(game, {0: ["d", "left"]})
    demonstrate(game, {0: ["d", "down"], len(geo.b_down): ["left"]})
    check(2, game)
    game.learn()


@pytest.mark.parametrize("aggregate", [False, True])
def test_joint_trains_both_agents_on_this_round_or_on_every_round(geo, aggregate):
    game = new_game(geo, "joint", aggregate=aggregate, rounds=2)
    r1, r2 = joint_rounds(geo)

    def check(k, g):
        assert g.current_round.demonstrated_agents == (0, 1)
        want = r1 if k == 1 or not aggregate else tuple(a + b for a, b in zip(r1, r2))
        if k == 2 and not aggregate:
            want = r2
        assert g.training_rows(0) == (want[0], want[1]), f"round {k}: agent 0"
        assert g.training_rows(1) == (want[2], want[3]), f"round {k}: agent 1"

    play_joint(game, geo, check)
    n, u = geo.run, len(geo.b_down)
    rows = [[t.rows for t in r.training] for r in game.rounds]
    if aggregate:
        assert rows == [[2 * n, 2 * n], [4 * n, 4 * n + u]]
    else:
        assert rows == [[2 * n, 2 * n], [2 * n, 2 * n + u]]
    assert [t.classes for t in game.rounds[1].training] == [["right"], ["down", "left"]]
    assert [t.random_state for r in game.rounds for t in r.training] == [
        seed_of(41, 2, k, i) for k in (1, 2) for i in (0, 1)]


def test_a_round_without_enough_complete_demonstrations_does_not_learn(geo):
    game = new_game(geo, "bibr")
    demonstrate(game, straight("d"))
    demonstrate(game, straight("d"), status="abandoned", ticks=2)
    assert game.demonstrations_needed == 1
    with pytest.raises(RuntimeError, match="needs 1 more"):
        game.learn()
