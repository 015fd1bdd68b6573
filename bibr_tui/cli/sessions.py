"""``bibr-tui sessions``: the sessions of the data dir, to find the one to resume (only reads)."""

from __future__ import annotations

import argparse
import sys

from bibr_tui.cli.common import PROG, add_data_dir_flag, require_data_dir
from bibr_tui.safe_io import terminal_safe


def add_parser(sub) -> None:
    p_ses = sub.add_parser("sessions", help="list the sessions of the data dir, to find the one to resume",
                           description="List the sessions of the data dir, the latest save last: participant, "
                                       "protocol, condition, where each stands (game, round, demonstration; "
                                       "survey; finished), its last save, whether a bibr-tui has it open "
                                       "elsewhere, simulated or not. A file that cannot be read is named on "
                                       "stderr and skipped. Only reads.")
    add_data_dir_flag(p_ses)
    p_ses.add_argument("--format", choices=("text", "csv", "json"), default="text",
                       help="text: two lines per session (default); csv: one row per session; json: the sessions "
                            "and the skipped files")
    p_ses.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """The sessions of the data dir (bibr_tui/study/session_list.py); a bad file is named and skipped."""
    from bibr_tui.records.store import resolve_data_dir
    from bibr_tui.study import session_list

    data_dir = require_data_dir(resolve_data_dir(args.data_dir))
    rows, skipped = session_list.list_sessions(data_dir)
    if args.format == "json":
        print(session_list.format_json(rows, skipped, data_dir))
    elif args.format == "csv":
        sys.stdout.write(session_list.format_csv(rows))
    else:
        sys.stdout.write(session_list.format_text(rows, data_dir))
    for path, why in skipped:
        print(f"{PROG}: skipped {terminal_safe(path)}: {terminal_safe(why)}", file=sys.stderr)
    return 0
