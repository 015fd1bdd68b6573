"""Simulated participants: the scripted demonstrator plus a documented noise model.

A simulated participant runs a protocol headless through the same
:class:`~bibr_tui.study.run.StudyRun`, :class:`~bibr_tui.study.game.Game` and
:class:`~bibr_tui.study.game.LiveDemonstration` as the app, and records the same
session files (``simulated: true``, ``survey: null``, participant ids
``sim-<seed>-<n>``, session ids ``sim-<protocol>-<seed>-<n>``).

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
from dataclasses import asdict, dataclass
from pathlib import Path

from bibr_tui.learning.demonstrator import NoBestResponse, ScriptedDemonstrator
from bibr_tui.study.game import Game
from bibr_tui.study.headless import play_game
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.records import SessionStore
from bibr_tui.study.run import DEFAULT_TICK_MS, DEFAULT_TIME_LIMIT_S, StudyRun
from bibr_tui.study.seeds import derive
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.episode import Episode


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


def simulate_participant(protocol: Protocol, store: SessionStore, seed: int, number: int, noise: NoiseModel, *,
                         tick_ms: float = DEFAULT_TICK_MS, condition: str | None = None) -> Path:
    """Run participant ``number`` of a simulation with seed ``seed``; return its session file."""
    pseed = derive(seed, "participant", number)
    pid = f"sim-{seed}-{number:03d}"
    sid = session_id_for(protocol, seed, number)
    if condition is None and protocol.assignment == "balanced" and len(protocol.conditions) > 1:
        # permuted blocks, computed in-process so that --jobs cannot change who gets what
        block_no, pos = divmod(number - 1, 2 * len(protocol.conditions))
        block = [c for c in protocol.conditions for _ in range(2)]
        random.Random(derive(seed, "assignment", block_no)).shuffle(block)
        condition = block[pos]
    run = StudyRun(protocol, store, participant_id=pid, session_id=sid, condition=condition, seed=pseed,
                   tick_ms=tick_ms, simulated=True, balanced_in_process=True)
    run.session.settings["noise"] = asdict(noise)
    while (game := run.next_game()) is not None:
        play_noisy_game(game, derive(pseed, "noise", game.index), noise, on_change=run.save, tick_ms=tick_ms)
    return run.finish()


def session_id_for(protocol: Protocol, seed: int, number: int) -> str:
    return f"sim-{protocol.name}-{seed}-{number:03d}"


def play_noisy_game(game: Game, seed: int, noise: NoiseModel, *, on_change: Callable[[], object],
                    tick_ms: float = DEFAULT_TICK_MS) -> None:
    """A whole game by a simulated participant (the headless player with noisy demonstrations)."""
    play_game(game, seed, on_change=on_change, tick_ms=tick_ms,
              demonstrate=lambda g, s: noisy_demonstration(g, s, noise, tick_ms=tick_ms))


def _worker(args: tuple) -> str:
    protocol, data_dir, seed, number, noise, tick_ms, condition = args
    return str(simulate_participant(protocol, SessionStore(Path(data_dir)), seed, number, noise,
                                    tick_ms=tick_ms, condition=condition))


def simulate(protocol: Protocol, store: SessionStore, *, participants: int, seed: int, noise: NoiseModel,
             jobs: int = 1, tick_ms: float = DEFAULT_TICK_MS, condition: str | None = None,
             progress: Callable[[str], None] | None = None) -> list[str]:
    """Simulate ``participants`` participants; ``jobs`` processes give the same files as one."""
    store.ensure()
    clash = [session_id_for(protocol, seed, n) for n in range(1, participants + 1)
             if store.path_for(session_id_for(protocol, seed, n)).exists()]
    if clash:
        raise FileExistsError(f"{len(clash)} simulated session(s) with seed {seed} exist already in "
                              f"{store.sessions_dir} (e.g. {clash[0]}); use another --seed or --data-dir")
    tasks = [(protocol, str(store.data_dir), seed, n, noise, tick_ms, condition) for n in range(1, participants + 1)]
    out: list[str] = []
    if jobs <= 1:
        for t in tasks:
            out.append(_worker(t))
            if progress:
                progress(out[-1])
        return out
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
        for path in pool.map(_worker, tasks):
            out.append(path)
            if progress:
                progress(path)
    return out
