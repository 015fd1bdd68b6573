"""``bibr-tui calibrate``: the second participant model's population parameters from recorded key logs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bibr_tui.cli.common import positive
from bibr_tui.errors import UserError


def add_parser(sub) -> None:
    p = sub.add_parser("calibrate", help="estimate the simulated participant's parameters from key logs",
                       description="Estimate the second participant model's population parameters (docs/"
                                   "simulation.md) from the key logs of recorded sessions, people's or "
                                   "simulated, each with a 90 %% interval; write them as a params file for "
                                   "bibr-tui simulate --model 2 --params.")
    p.add_argument("--data-dir", action="append", metavar="DIR", help="a data dir (more than once: several)")
    p.add_argument("--out", metavar="FILE", help="write the estimates as a params file (TOML)")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the bootstrap (default 0)")
    from bibr_tui.study.calibrate import BOOTSTRAP  # light: no scikit-learn, numpy or Textual

    p.add_argument("--bootstrap", type=positive(int), default=BOOTSTRAP, metavar="B",
                   help=f"bootstrap resamples of the participants for the intervals (default {BOOTSTRAP})")
    p.add_argument("--jobs", type=positive(int), default=1, metavar="J",
                   help="processes simulating the attention fit's joint play (default 1; the same estimates)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """The second participant model's population parameters from recorded key logs (docs/simulation.md)."""
    from bibr_tui.records.store import atomic_write_text, resolve_data_dir
    from bibr_tui.study.calibrate import calibrate_dirs, report_lines

    dirs = [resolve_data_dir(d) for d in (args.data_dir or [None])]
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not args.force:
        raise UserError(f"{out} exists; use --force to replace it")
    cal = calibrate_dirs(dirs, seed=args.seed, bootstrap=args.bootstrap, jobs=args.jobs,
                         on_skip=lambda path, why: print(f"{path}: {why}; skipped", file=sys.stderr),
                         on_part=lambda path, what: print(f"{path}: {what}", file=sys.stderr))
    print("\n".join(report_lines(cal)))
    if out is not None:
        source = f"bibr-tui calibrate on {cal.sessions} session(s) of {', '.join(str(d) for d in dirs)}"
        atomic_write_text(out, cal.params_text(source), mode=0o644)
        print(f"written {out} (bibr-tui simulate --model 2 --params {out})")
    return 0
