"""``bibr-tui report``: the paper's tables and figures from the session files (bibr_tui/report/)."""

from __future__ import annotations

import argparse
import os
import sys

from bibr_tui.cli.common import MOTION_NAMES, PROG, positive
from bibr_tui.errors import UserError
from bibr_tui.safe_io import terminal_safe


def add_parser(sub) -> None:
    p_rep = sub.add_parser("report", help="the paper's tables and figures from the session files",
                           description="Table I and Fig. 3-7 of the paper from every session file of the data "
                                       "dir(s), read one file at a time (definitions: docs/report.md).")
    p_rep.add_argument("--data-dir", metavar="DIR", action="append",
                       help="a data dir to read (default: $BIBR_TUI_DATA_DIR, else the platform's); give it more "
                            "than once for several (a lab's laptops): a session found in several is counted once "
                            "if the copies are identical, and skipped, every copy named, if they differ")
    p_rep.add_argument("--include-simulated", action="store_true", help="also use simulated sessions")
    p_rep.add_argument("--format", choices=("text", "csv", "json"), default="text",
                       help="text: rich tables and heat maps (default); csv: one row per episode (with --paper: "
                            "one row per figure); json: every figure, the paper's beside them, and 'sources' (the "
                            "data dirs, duplicates, conflicts, skipped files)")
    p_rep.add_argument("--motion", choices=MOTION_NAMES, default="pixels",
                       help="report the sessions of this motion model (default pixels; sessions recorded before "
                            "motion models, schema 1, are cells); CSV has every session, with a motion column")
    p_rep.add_argument("--paper", action="store_true",
                       help="every figure the paper publishes beside the same figure from the data dir, with n, "
                            "the paper's ± and whether the BIBR-vs-joint direction agrees (text; with --format csv "
                            "one row per figure; JSON always has it under 'paper')")
    p_rep.add_argument("--replications", metavar="DIR",
                       help="with --paper: every figure over the replications of bibr-tui replicate --out DIR (the "
                            "median and 95 %% interval of BIBR - joint, the shares agreeing and significant, a "
                            "verdict; docs/report.md); --data-dir is not read")
    p_rep.add_argument("--jobs", type=positive(int), default=None, metavar="J",
                       help="read the session files in J processes (default: the CPUs this process may use, at "
                            "most 4; a data dir of fewer than 32 files is read in this one); the same report")
    p_rep.set_defaults(func=run)


def default_jobs() -> int:
    """``--jobs`` when not given: the CPUs this process may use, at most 4."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on Linux)
        cpus = os.cpu_count() or 1
    return max(1, min(4, cpus))


def run(args: argparse.Namespace) -> int:
    if args.replications:
        from bibr_tui.cli.replicate import report_replications

        return report_replications(args)
    from bibr_tui import report
    from bibr_tui.records.store import find_leftovers, resolve_data_dir

    data_dirs = [resolve_data_dir(d) for d in (args.data_dir or [None])]
    for d in data_dirs if len(data_dirs) > 1 else ():  # (one dir: the error below names it, once)
        if not d.exists():
            print(f"{PROG}: no data dir {d} (nothing read from it)", file=sys.stderr)
    if not any(d.is_dir() for d in data_dirs):
        raise UserError("no data dir to read" if len(data_dirs) > 1 else f"no data dir {data_dirs[0]}")  # exit 2
    if args.format == "csv" and not args.paper:
        written = report.write_episode_csv(data_dirs, sys.stdout, include_simulated=args.include_simulated,
                                           jobs=args.jobs or default_jobs())
        unreadable, sources = written.unreadable, written.sources
    else:
        built = report.build_from_dirs(data_dirs, include_simulated=args.include_simulated, motion=args.motion,
                                       jobs=args.jobs or default_jobs())
        unreadable, sources = built.unreadable, built.sources
        if args.format == "json":
            print(report.to_json(built))
        elif args.format == "csv":
            sys.stdout.write(report.paper_csv(built))
        else:
            report.print_text(built, paper=args.paper)
    for sid, paths in sources.duplicates:
        print(terminal_safe(f"{PROG}: duplicate: session {sid} is identical in {', '.join(paths)}; counted once, "
                            f"from {paths[0]}"), file=sys.stderr)
    for path, why in unreadable:
        print(f"{PROG}: skipped {terminal_safe(path)}: {terminal_safe(why)}", file=sys.stderr)
    for data_dir in data_dirs:
        leftovers = find_leftovers(data_dir)
        for lo in leftovers:
            print(f"{PROG}: leftover of an interrupted save (never read): {terminal_safe(lo.describe())}",
                  file=sys.stderr)
        if leftovers:
            print(f"{PROG}: remove leftovers with: {PROG} clean --leftovers --data-dir {data_dir}", file=sys.stderr)
    return 0
