"""Simulated participants: the scripted demonstrator plus a documented noise model.

A simulated participant runs a protocol headless through the same
:class:`~bibr_tui.study.run.StudyRun`, :class:`~bibr_tui.study.game.Game` and
:class:`~bibr_tui.study.game.LiveDemonstration` as the app, and records the same
session files (``simulated: true``, ``survey: null``, participant ids
``sim-<seed>-<n>``, session ids ``sim-<protocol>-<seed>-<n>``).

The first version's participant and its noise model are in :mod:`bibr_tui.study.headless`, the second
version (divided attention, human timing, varied routes, participants that differ) in
:mod:`bibr_tui.study.participant`.
"""

from __future__ import annotations

import functools
import os
import random
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict
from pathlib import Path

from bibr_tui.errors import LockFailed, SaveFailed, SessionExists
from bibr_tui.records.store import SessionStore
from bibr_tui.study.game import Game
from bibr_tui.study.headless import NoiseModel, noisy_demonstration, play_game
from bibr_tui.study.participant import Population, participant_record, play_person_game
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.run import DEFAULT_TICK_MS, StudyRun
from bibr_tui.study.seeds import derive


def simulate_participant(protocol: Protocol, store: SessionStore, seed: int, number: int,
                         noise: NoiseModel | Population, *, tick_ms: float | None = None,
                         condition: str | None = None, motion: str | None = None) -> Path:
    """Run participant ``number`` of a simulation with seed ``seed``; return its session file. ``noise``:
    the first version's noise model, or a population of the second version's participants (one is drawn
    from it, by the participant's seed, and recorded in ``settings.participant``)."""
    pseed = derive(seed, "participant", number)
    pid = f"sim-{seed}-{number:03d}"
    sid = session_id_for(protocol, seed, number)
    assigned_by = None
    if condition is None and protocol.assignment == "balanced" and len(protocol.conditions) > 1:
        # permuted blocks, computed in-process so that --jobs cannot change who gets what
        block_no, pos = divmod(number - 1, 2 * len(protocol.conditions))
        block = [c for c in protocol.conditions for _ in range(2)]
        random.Random(derive(seed, "assignment", block_no)).shuffle(block)
        condition, assigned_by = block[pos], "balanced"
    run = StudyRun.new(protocol, store, participant_id=pid, session_id=sid, condition=condition, seed=pseed,
                       tick_ms=tick_ms, simulated=True, motion=motion, assigned_by=assigned_by)
    person = None
    if isinstance(noise, Population):
        person = noise.draw(random.Random(derive(pseed, "participant", 0)))
        run.session.settings["participant"] = participant_record(noise, person)
    else:
        run.session.settings["noise"] = asdict(noise)

    def save() -> None:
        retrying_save(run.save, run.path)

    demonstrations = [0]  # the session's demonstrations so far (the practice effect)
    # saved when the first game starts (the file is there: the seed is taken) and when the session ends:
    # nobody watches a simulated session between (a save after every demonstration and rollout, as the
    # app makes, was 10-20 % of the CPU: the whole session serialised and fsynced ~45 times)
    while (game := run.next_game(save=False)) is not None:
        if game.index == 1:
            save()
        gseed = derive(pseed, "noise", game.index)
        if person is None:
            play_noisy_game(game, gseed, noise, on_change=None, tick_ms=run.tick_ms)  # type: ignore[arg-type]
        else:
            play_person_game(game, gseed, person, on_change=None, tick_ms=run.tick_ms, counter=demonstrations)
    return retrying_save(run.finish, run.path)


#: Pauses between the attempts of a failing save of a simulated session (then it gives up).
SAVE_RETRY_S = (0.2, 0.5, 1.0, 2.0)


def retrying_save(save: Callable[[], Path], path: Path) -> Path:
    """``save()``, tried again after each pause of ``SAVE_RETRY_S`` on an OSError (a full disk, a data dir
    that went away); then :class:`SaveFailed` naming the path. What was recorded stays in memory meanwhile."""
    import time

    for pause in (*SAVE_RETRY_S, None):
        try:
            return save()
        except (OSError, LockFailed) as exc:
            if pause is None:
                raise SaveFailed(f"cannot save {path}: {exc.strerror or exc}") from exc
            time.sleep(pause)
    raise AssertionError("unreachable")


def session_id_for(protocol: Protocol, seed: int, number: int) -> str:
    return f"sim-{protocol.name}-{seed}-{number:03d}"


def play_noisy_game(game: Game, seed: int, noise: NoiseModel, *, on_change: Callable[[], object] | None,
                    tick_ms: float = DEFAULT_TICK_MS) -> None:
    """A whole game by a simulated participant (the headless player with noisy demonstrations)."""
    play_game(game, seed, on_change=on_change, tick_ms=tick_ms,
              demonstrate=lambda g, s: noisy_demonstration(g, s, noise, tick_ms=tick_ms))


#: what the workers' server imports once (``forkserver``): the simulator and the forest fit's scikit-learn
#: (with SciPy and pandas, which scikit-learn imports: about 3 s of CPU, which ``spawn`` paid in every worker)
PRELOAD = ("bibr_tui.study.simulate", "bibr_tui.learning.policy", "sklearn.ensemble", "sklearn.tree._tree",
           "sklearn.tree._splitter", "sklearn.tree._criterion")


def pool_context():
    """The workers' start method: on Linux ``forkserver``, with :data:`PRELOAD` imported once in its
    server, each worker a fork of it (not of this process, whose progress bar runs a thread); ``spawn``
    elsewhere (macOS's default: its system libraries may start threads, and a fork of a process with
    threads is not safe there, Python's docs say). Either way a worker starts from no session's state,
    so the files are the same as one process makes."""
    import multiprocessing as mp
    import sys

    if not sys.platform.startswith("linux") or "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def worker_pool(jobs: int, ctx):
    """The pool of ``jobs`` workers of :func:`simulate`: each freezes its imports as it starts
    (:func:`freeze_imports`)."""
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=freeze_imports)


def _worker(args: tuple) -> str:
    protocol, data_dir, seed, number, noise, tick_ms, condition, motion = args
    return str(simulate_participant(protocol, SessionStore(Path(data_dir)), seed, number, noise,
                                    tick_ms=tick_ms, condition=condition, motion=motion))


def simulate(protocol: Protocol, store: SessionStore, *, participants: int, seed: int,
             noise: NoiseModel | Population,
             jobs: int = 1, tick_ms: float | None = None, condition: str | None = None,
             progress: Callable[[str], None] | None = None, motion: str | None = None) -> list[str]:
    """Simulate ``participants`` participants; ``jobs`` processes give the same files as one."""
    store.ensure()
    clash = [session_id_for(protocol, seed, n) for n in range(1, participants + 1)
             if store.path_for(session_id_for(protocol, seed, n)).exists()]
    if clash:
        raise SessionExists(f"{len(clash)} simulated session(s) with seed {seed} exist already in "
                            f"{store.sessions_dir} (e.g. {clash[0]}); use another --seed or --data-dir")
    tasks = [(protocol, str(store.data_dir), seed, n, noise, tick_ms, condition, motion)
             for n in range(1, participants + 1)]
    out: list[str] = []
    for path in participant_map(_worker, tasks, jobs):
        out.append(path)
        if progress:
            progress(path)
    return out


def participant_map(fn: Callable, tasks: Iterable, jobs: int) -> Iterator:
    """``fn`` of each task (simulated participants), in order: in this process with its imports frozen
    (:func:`freeze_imports`; unfrozen when done), or in ``jobs`` workers of :func:`worker_pool` (forks of
    one forkserver that imported them, on Linux), the server stopped when done. ``fn`` must be a module's
    function (it is pickled by name). :func:`simulate` and ``replicate`` run their participants so."""
    import itertools

    it = iter(tasks)
    first = next(it, None)
    if first is None:  # (no participant: nothing to import, nothing to start)
        return
    tasks = itertools.chain([first], it)
    run = functools.partial(collector_off, fn)
    if jobs <= 1:
        froze = freeze_imports()
        try:
            yield from map(run, tasks)
        finally:
            if froze:
                import gc

                gc.unfreeze()
        return
    ctx = pool_context()
    try:
        with worker_pool(jobs, ctx) as pool:
            yield from pool.map(run, tasks)
    finally:
        _stop_server(ctx)


def collector_off(fn: Callable, task):
    """``fn(task)`` (a simulated participant) with the cyclic garbage collector off, on again after (unless
    it was off before). A participant makes no cyclic garbage (``gc.collect()`` after one found 0 objects,
    10 participants of model 1, 8 of model 2), so the collector only walked its live objects again and
    again (the episodes' ticks, growing): 7 % of a model-1 participant's CPU, 10 % of a model-2 one's
    (participant by participant on and off in one process). What becomes garbage is freed as before, by
    reference counting; a cycle, if one were made, waits for the collections after the participant. What is
    computed is the same: the collector frees memory, it decides nothing."""
    import gc

    if not gc.isenabled():
        return fn(task)
    gc.disable()
    try:
        return fn(task)
    finally:
        gc.enable()


def freeze_imports() -> bool:
    """Import what a participant needs (:data:`PRELOAD`) and move every object there is to the cyclic
    garbage collector's permanent generation (``gc.freeze``), unless something is frozen already; whether
    it froze. The imports (scikit-learn, SciPy, pandas) are some 130,000 objects that live as long as the
    process, and each full collection walked them all again: 0.15-0.2 s each, about one a participant of
    model 2 (a fifth of its CPU) and one every fourth participant of model 1. A pool's worker freezes
    once, as it starts, for good; :func:`simulate` with one job unfreezes when it is done (its caller's
    objects back in the collector's sight). Frozen objects that become garbage in a cycle meanwhile stay
    until then (the imports' and the caller's: a participant's own objects come after the freeze). What
    is computed is the same: the collector frees memory, it decides nothing."""
    import gc
    import importlib

    for name in PRELOAD:
        importlib.import_module(name)
    if gc.get_freeze_count():
        return False
    gc.freeze()
    return True


def _stop_server(ctx) -> None:
    """Stop the workers' forkserver and wait for it, as a pool's workers are waited for: else it outlives
    the simulation (until this process exits), and as nobody waits for it, neither its CPU nor its
    workers' (its children, waited by it) is counted among this process's children (``time``,
    ``getrusage(RUSAGE_CHILDREN)``, the benchmarks: `simulate --jobs 2` showed 0.38 s of CPU for 3.9 s of
    two workers' wall). Its workers have been joined, so it has nothing left to do: SIGTERM ends it at once
    (closing its pipe, the polite way, had it shut its interpreter down, scikit-learn's modules and all:
    0.55 s more of the command's wall). Python has no public call for this; ``_stop`` is the one its own
    tests use, and without it the server is left as before."""
    if ctx.get_start_method() != "forkserver":
        return
    import signal
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    stop = getattr(server, "_stop", None)
    if stop is None:
        return
    pid = getattr(server, "_forkserver_pid", None)
    if pid is not None:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass
    stop()  # waits for it and forgets it: a later pool starts a new one
