"""``bibr-tui sweep``: a grid of simulated studies on a process pool or a Dask cluster (docs/scaling.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bibr_tui.cli.common import PROG, positive


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run a grid of simulated studies (process pool or Dask)",
                       description="The cross product of a grid file's participant-model parameters x maps x "
                                   "methods x replications, simulated as tasks on a local process pool (the "
                                   "default) or a Dask cluster; one data dir per cell, a summary table (CSV, "
                                   "Parquet) and a heat map of BIBR - joint. An interrupted sweep run again "
                                   "resumes. docs/scaling.md.")
    p.add_argument("grid", metavar="GRID.toml", help="the grid file (format: docs/scaling.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="the sweep's folder (made if absent)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="run the tasks on the Dask cluster of this scheduler (pip install 'bibr-tui[cluster]')")
    where.add_argument("--dask-local", action="store_true",
                       help="run the tasks on a Dask LocalCluster of --jobs worker processes")
    p.add_argument("--jobs", type=positive(int), default=None, metavar="J",
                   help="worker processes of the pool or the LocalCluster (default 1)")
    p.add_argument("--connect-timeout", type=positive(float), default=None, metavar="S",
                   help="seconds to wait for the scheduler (default 10); a scheduler without workers is "
                        "warned about after as long")
    p.add_argument("--force", action="store_true",
                   help="replace another sweep's results in --out (a resumed sweep needs no --force)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.analysis.sweep import OutDir, load_grid
    from bibr_tui.analysis.sweep_run import CONNECT_TIMEOUT_S, Engine, run_sweep
    from bibr_tui.errors import UserError

    if args.scheduler and args.jobs is not None:
        raise UserError("--jobs sets the workers of the pool or of --dask-local; a scheduler has its own")
    if args.connect_timeout is not None and not args.scheduler:
        raise UserError("--connect-timeout is the wait for --scheduler")
    grid = load_grid(args.grid)
    engine = Engine("dask" if args.scheduler else "dask-local" if args.dask_local else "pool", args.jobs or 1,
                    args.scheduler, args.connect_timeout or CONNECT_TIMEOUT_S)
    out = Path(args.out)
    outcome = _run(grid, out, engine, args.force, run_sweep)
    for name in outcome.retried:
        print(f"{PROG}: task {name} failed once and was run again", file=sys.stderr)
    if outcome.failed:
        for name, why in outcome.failed:
            print(f"{PROG}: task {name} failed twice: {why}", file=sys.stderr)
        print(f"{PROG}: {len(outcome.failed)} task(s) failed; run the same command again to retry them "
              "(finished tasks are kept)", file=sys.stderr)
        return 1
    _results(OutDir(out, grid), outcome)
    return 0


def _run(grid, out, engine, force, run_sweep):
    """The sweep with a progress bar on stderr, shown once the engine is up (an unreachable scheduler's
    error is then the only line)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=Console(stderr=True))
    task = bar.add_task("tasks", total=None)

    def started(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)
        bar.start()

    from bibr_tui.analysis.heatmap import import_ahead

    def warn(message: str) -> None:
        bar.console.print(f"{PROG}: warning: {message}", markup=False, highlight=False, soft_wrap=True)

    try:
        return run_sweep(grid, out, engine, force=force, started=started, meanwhile=import_ahead, warn=warn,
                         progress=lambda _name, done, _total: bar.update(task, completed=done))
    finally:
        bar.stop()


def _results(od, outcome) -> None:
    from rich.console import Console

    from bibr_tui.analysis.heatmap import terminal_tables, write_results

    paths, hm = write_results(od)
    console = Console()
    for table in terminal_tables(hm):
        console.print(table)
    cpu, n = od.cpu_seconds()
    per = f", {cpu / n:.2f} s of CPU per participant" if n else ""
    print(f"{outcome.ran} task(s) run, {outcome.skipped} already done; {n} participants{per}")
    for p in paths:
        print(f"wrote {p}")
