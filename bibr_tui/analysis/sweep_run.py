"""Running a sweep's tasks: on a local process pool (the default), on a Dask cluster (a scheduler's
address) or on a Dask ``LocalCluster``. Each engine gives the same files (:mod:`.sweep`); a task that
fails is submitted once more, then named among the sweep's failures.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from bibr_tui.analysis.sweep import Grid, OutDir, Task, TaskResult, run_task
from bibr_tui.errors import MissingExtra, UserError

#: the default connect timeout to a Dask scheduler, in seconds
CONNECT_TIMEOUT_S = 10.0
#: how many times a failed task is submitted again before it is named a failure
RETRIES = 1


@dataclass
class SweepOutcome:
    """What a run of a sweep did: the tasks it ran and skipped, and the ones that failed twice (name,
    the last error)."""

    ran: int = 0
    skipped: int = 0
    retried: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)


@dataclass(frozen=True)
class Engine:
    """Where the tasks run: ``kind`` "pool" (``jobs`` processes), "dask-local" (a LocalCluster of
    ``jobs`` one-thread worker processes) or "dask" (the scheduler at ``address``)."""

    kind: str = "pool"
    jobs: int = 1
    address: str | None = None
    connect_timeout_s: float = CONNECT_TIMEOUT_S


def run_sweep(grid: Grid, out: Path, engine: Engine, *, force: bool = False,
              progress: Callable[[str, int, int], None] | None = None,
              started: Callable[[int, int], None] | None = None,
              meanwhile: Callable[[], None] | None = None,
              warn: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run the grid's tasks not done yet into ``out``: ``started(done, total)`` once the engine is up (a
    scheduler reached), ``progress(task name, done, total)`` after each task; ``meanwhile()`` once every
    task is submitted (work of this process that can overlap the workers', e.g. the summary's imports);
    ``warn(message)`` when a scheduler has had no worker for ``engine.connect_timeout_s`` (the tasks wait
    for one: said once per stretch without workers)."""
    od = OutDir(out, grid)
    od.prepare(force)
    tasks = grid.tasks()
    todo = [t for t in tasks if not od.is_done(t)]
    outcome = SweepOutcome(skipped=len(tasks) - len(todo))
    if not todo:
        return outcome
    with _submitter(engine, warn, len(todo)) as (submit, wait_first):
        if started:
            started(outcome.skipped, len(tasks))
        _drive(todo, od, submit, wait_first, outcome,
               lambda name: progress and progress(name, outcome.skipped + outcome.ran, len(tasks)), meanwhile)
    return outcome


def _drive(todo: list[Task], od: OutDir, submit, wait_first, outcome: SweepOutcome, step, meanwhile=None) -> None:
    """Submit every task, mark each as it finishes, submit a failed one again (``RETRIES`` times)."""
    attempts = {t.name: 0 for t in todo}
    pending = {submit(od.spec(t), t.name, 0): t for t in todo}
    if meanwhile:
        meanwhile()
    while pending:
        for fut in wait_first(list(pending)):
            task = pending.pop(fut)
            try:
                result: TaskResult = fut.result()
            except Exception as exc:  # anything a worker raised, or a worker lost: retried, then named
                error = _retry(task, exc, attempts, od, submit, pending)
                if error is not None:
                    outcome.failed.append((task.name, error))
                else:
                    outcome.retried.append(task.name)
                continue
            od.mark_done(task, result)
            outcome.ran += 1
            step(task.name)


def _retry(task: Task, exc: BaseException, attempts: dict[str, int], od: OutDir, submit, pending: dict) -> str | None:
    """Submit a failed task again if it has attempts left (None), else its error in words."""
    if attempts[task.name] < RETRIES:
        attempts[task.name] += 1
        try:
            pending[submit(od.spec(task), task.name, attempts[task.name])] = task
            return None
        except Exception as again:  # a pool that broke cannot take it again
            exc = again
    return f"{type(exc).__name__}: {exc}"


@contextmanager
def _submitter(engine: Engine, warn: Callable[[str], None] | None = None,
               tasks: int = 0) -> Iterator[tuple[Callable, Callable]]:
    """``submit(spec, name, attempt)`` giving a future, and ``wait_first(futures)`` giving the done ones."""
    if engine.kind == "pool" and engine.jobs == 1:  # in this process, one task at a time, in order
        yield (lambda spec, name, attempt: _Later(spec), _Later.run_first)
        return
    if engine.kind == "pool":
        import concurrent.futures as cf
        import multiprocessing as mp

        pool = cf.ProcessPoolExecutor(max_workers=engine.jobs, mp_context=mp.get_context("spawn"))
        try:
            yield (lambda spec, name, attempt: pool.submit(run_task, spec),
                   lambda fs: cf.wait(fs, return_when=cf.FIRST_COMPLETED).done)
        except BaseException:  # Ctrl+C: the tasks not started are dropped, not run before the command ends
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        # every task's result is in: the workers exit while this process writes the summary (the
        # interpreter joins them at its exit; waiting here made their teardown a serial step)
        pool.shutdown(wait=False)
        return
    distributed = _distributed()
    with _client(distributed, engine) as client:
        watch = _NoWorkers(client, engine, warn, tasks)
        yield (lambda spec, name, attempt: client.submit(run_task, spec, key=f"sweep-{name}-{attempt}", pure=False),
               lambda fs: watch.wait_first(distributed, fs))


class _NoWorkers:
    """Waits on Dask futures, and says so when the scheduler has no worker: without one its tasks wait
    at 0/N for ever, which looks like a hang. Checked each ``connect_timeout_s`` that nothing finished."""

    def __init__(self, client, engine: Engine, warn: Callable[[str], None] | None, tasks: int):
        self.client, self.engine, self.warn, self.tasks = client, engine, warn, tasks
        self.warned = False
        self.done = 0

    def wait_first(self, distributed, fs: list) -> set:
        while True:
            try:
                done = distributed.wait(fs, timeout=self.engine.connect_timeout_s, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                self.check()
                continue
            self.done += len(done)
            return done

    def check(self) -> None:
        workers = len(self.client.nthreads())
        if workers and self.warned:
            self.warned = False  # a worker came: a later stretch without any is said again
        elif not workers and not self.warned and self.warn:
            self.warned = True
            self.warn(f"the Dask scheduler at {self.engine.address or 'the local cluster'} has no workers: "
                      f"{self.done}/{self.tasks} tasks done, the rest wait until one joins "
                      f"(dask worker {self.engine.address or 'ADDRESS'})")


class _Later:
    """A task of ``--jobs 1``: run in this process when it is waited for (so each finished task is marked
    before the next starts, as with the pool)."""

    def __init__(self, spec):
        import concurrent.futures as cf

        self.spec, self.future = spec, cf.Future()

    def result(self):
        return self.future.result()

    @staticmethod
    def run_first(fs: list[_Later]) -> list[_Later]:
        first = fs[0]
        try:
            first.future.set_result(run_task(first.spec))
        except Exception as exc:
            first.future.set_exception(exc)
        return [first]


def _distributed():
    try:
        import distributed
    except ImportError:
        raise MissingExtra("Dask is not installed: pip install 'bibr-tui[cluster]'") from None
    return distributed


@contextmanager
def _client(distributed, engine: Engine):
    """A Dask client of the scheduler at ``engine.address`` (an unreachable one: a UserError naming it after
    the connect timeout), or of a LocalCluster of ``engine.jobs`` one-thread worker processes."""
    if engine.kind == "dask-local":
        with distributed.LocalCluster(n_workers=engine.jobs, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            yield client
        return
    try:
        client = distributed.Client(engine.address, timeout=f"{engine.connect_timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UserError(f"cannot reach the Dask scheduler at {engine.address} within "
                        f"{engine.connect_timeout_s:g} s ({reason})") from None
    with client:
        yield client
