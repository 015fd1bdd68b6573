"""Builders shared by the tests of every folder (no test module imports another): the hand-made maps
several tests play on, a demonstration given by key presses, a study run played up to a number of
demonstrations, a game ready for its first round's learning, simulated sessions, session files read
back as the tests check them, and docs/export.md's recipes run as written."""

from __future__ import annotations

import json
import re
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


def round_ready_game(map_name, seed, motion):
    """A game with its first round's 5 noisy demonstrations (as benchmarks/run.py's learning bench)."""
    from bibr_tui.study.simulate import NoiseModel, noisy_demonstration
    from bibr_tui.world.maps import resolve_map
    from bibr_tui.world.motion import get_motion, make_world

    g = Game(make_world(resolve_map(map_name), motion), "joint", label=map_name, seed=seed, index=1)
    for k in range(5):
        g.add_demonstration(noisy_demonstration(g, k, NoiseModel(), tick_ms=get_motion(motion).tick_ms))
    return g


#: docs/export.md, whose Python blocks (the pandas recipes) the export tests run as written
EXPORT_DOC = Path(__file__).parents[1] / "docs" / "export.md"


def recipe(name_start: str) -> str:
    """The docs' first Python block that begins with ``name_start``."""
    for block in re.findall(r"```python\n(.*?)```", EXPORT_DOC.read_text(encoding="utf-8"), re.S):
        if block.startswith(name_start):
            return block
    raise AssertionError(f"no python block beginning {name_start!r} in {EXPORT_DOC}")


def run_recipe(code: str, folder: Path, monkeypatch) -> list:
    """The recipe run in ``folder`` (which holds ``results/``); what it prints, as the objects printed."""
    monkeypatch.chdir(folder)
    printed: list = []
    exec(compile(code, str(EXPORT_DOC), "exec"), {"print": printed.append})
    return printed


def strip_times(rec: dict) -> dict:
    """A session record without its wall-clock times (started_at, finished_at): what two runs of one seed share."""
    rec = dict(rec)
    rec.pop("started_at")
    rec.pop("finished_at")
    return rec


def child_pids() -> set[int]:
    """This process's children now (Linux: /proc), after starting multiprocessing's resource tracker: the
    tracker is a child for the rest of the process's life once any pool has started it (by design), so a
    test that looks for what a pool left behind counts it in its "before" whatever ran before it."""
    import glob
    import os
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    kids: set[int] = set()
    for f in glob.glob(f"/proc/{os.getpid()}/task/*/children"):
        kids |= {int(x) for x in open(f).read().split()}
    return kids

