"""Builders shared by the tests of every folder (no test module imports another): the hand-made maps
several tests play on, a demonstration given by key presses, a study run played up to a number of
demonstrations, simulated sessions, and session files read back as the tests check them."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path

from bibr_tui.study.game import Game
from bibr_tui.world.episode import Episode
from helpers import world

#: an open room: the blocks start in the top corners, each goal is in the bottom corner below the other
#: block's start (5 x 3 floor cells)
OPEN = world(
    "#######",
    "#A...B#",
    "#.....#",
    "#b...a#",
    "#######",
)
#: two lanes, one per block: the left block runs right to its goal, the right block left (4 cells each)
LANES = world("#######", "#A...a#", "#b...B#", "#######", name="lanes")

#: a short protocol for simulated sessions: two shuffled games of at most two rounds of two demonstrations
SMALL_PROTOCOL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 2
[[games]]
label = "one"
map = "pilot"
order = "shuffle"
[[games]]
label = "two"
map = "asymmetric"
order = "shuffle"
"""

#: the sweep's tests' protocol: one game on the symmetric map in the cell world, two rounds of two
#: demonstrations, forests of 3 trees, no survey (a simulated participant in well under a second)
TINY_PROTOCOL = """
name = "tiny"
conditions = ["bibr", "joint"]
survey.enabled = false
[defaults]
demos_per_round = 2
max_rounds = 2
n_estimators = 3
motion = "cells"
[[games]]
label = "one"
map = "symmetric"
"""


def demonstrate(game: Game, keys: Iterable[str] = ("d", "left"), *,
                t_ms: Callable[[int], float] = lambda k: 100.0) -> Episode:
    """One complete demonstration of ``game``'s current round, added to the game: ``keys`` pressed at
    0 ms, then ticks (tick ``k`` at ``t_ms(k)``, from 1) until the demonstrated blocks are home. On
    :data:`LANES` the default keys bring both blocks straight home."""
    live = game.new_demonstration()
    for key in keys:
        live.press(key, 0.0)
    while not live.finished:
        live.tick(t_ms(len(live.ticks) + 1))
    episode = live.finish("complete")
    game.add_demonstration(episode)
    return episode


def session_files(data_dir: Path) -> list[Path]:
    """The session files of a data dir, by name."""
    return sorted((Path(data_dir) / "sessions").glob("*.json"))


def read_record(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def only_record(data_dir: Path) -> dict:
    """The record of the data dir's one session file (fails when there is not exactly one)."""
    (path,) = session_files(data_dir)
    return read_record(path)


def demos(rec: dict) -> list[dict]:
    """Every demonstration of a session record, in the order played."""
    return [d for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]


def simulated_sessions(root: Path, motion: str, *, seed: int) -> list[dict]:
    """One simulated BIBR and one joint session (noisy participants, SMALL_PROTOCOL) in ``motion``,
    as their records; seeds ``seed`` and ``seed + 1``."""
    import json

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import NoiseModel, simulate

    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    out = []
    for k, condition in enumerate(("bibr", "joint")):
        paths = simulate(proto, SessionStore(Path(root) / f"{motion}-{condition}"), participants=1, seed=seed + k,
                         noise=NoiseModel(), condition=condition, motion=motion)
        out += [json.loads(Path(p).read_text()) for p in paths]
    return out


def play_until(run, demos_total):
    """Play noisy demonstrations (learning when a round is full, saving after each step) of a
    :class:`~bibr_tui.study.run.StudyRun` until ``demos_total`` are recorded; the current game."""
    from bibr_tui.study.simulate import NoiseModel, noisy_demonstration

    n = 0
    game = run.next_game()
    while n < demos_total:
        if game.over:
            game = run.next_game()
        if game.demonstrations_needed == 0:
            game.learn()
            run.save()
            continue
        game.add_demonstration(noisy_demonstration(game, n, NoiseModel(timing_sd_ms=40.0, reaction_ms=300.0)))
        run.save()
        n += 1
    return game
