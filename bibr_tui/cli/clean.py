"""``bibr-tui clean``: remove the leftovers of interrupted saves from the data dir."""

from __future__ import annotations

import argparse
import sys

from bibr_tui.cli.common import PROG, require_data_dir
from bibr_tui.errors import UserError


def add_parser(sub) -> None:
    p_clean = sub.add_parser("clean", help="remove leftovers of interrupted saves from the data dir",
                             description="Temporary files (.<session>.json.<random>.tmp) left in the data dir "
                                         "when a save was interrupted (kill -9, power cut) are never read as "
                                         "sessions and never removed automatically; this removes them. "
                                         "Session files are never touched.")
    p_clean.add_argument("--leftovers", action="store_true", help="remove the temporary files of interrupted saves")
    p_clean.add_argument("--dry-run", action="store_true", help="only list what would be removed")
    p_clean.add_argument("--data-dir", metavar="DIR")
    p_clean.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.records.store import find_leftovers, resolve_data_dir

    data_dir = require_data_dir(resolve_data_dir(args.data_dir))  # a missing one: exit 2
    if not args.leftovers:
        raise UserError("say what to clean: --leftovers (temporary files of interrupted saves)")
    found = find_leftovers(data_dir)
    if not found:
        print(f"no leftovers in {data_dir}")
        return 0
    for lo in found:
        try:
            if not args.dry_run:
                lo.path.unlink()
        except OSError as exc:
            print(f"{PROG}: cannot remove {lo.path}: {exc.strerror or exc}", file=sys.stderr)
            continue
        print(("would remove " if args.dry_run else "removed ") + lo.describe())
    return 0
