"""The ``bibr-tui`` command.

Sub-commands import what they need when they run: ``--version`` and ``maps``
must not pay for scikit-learn or Textual (each costs over a second to import).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from bibr_tui import __version__

PROG = "bibr-tui"


class UserError(Exception):
    """A mistake of the person at the keyboard: one line, exit 2, no traceback."""


def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def cmd_maps(args: argparse.Namespace) -> int:
    from bibr_tui.world import maps

    if args.maps_cmd == "check":
        problems = []
        for p in args.paths:
            problems.extend(maps.check_file(Path(p)))
        for pr in problems:
            print(pr)
        if not problems:
            print(f"{len(args.paths)} map file{'s' if len(args.paths) != 1 else ''} valid")
        return 2 if problems else 0

    rows = []
    for name, path in maps.bundled_map_paths().items():
        try:
            m = maps.load_map(path)
        except maps.MapError as exc:  # a broken bundled map is a bug; say so, keep listing
            rows.append((name, "-", "-", f"INVALID: {exc.problems[0]}"))
            continue
        dist = [m.distances_to(m.goals[i])[m.starts[i]] for i in (0, 1)]
        rows.append((m.name, f"{m.height}x{m.width}", f"{dist[0]}/{dist[1]}", m.description))
    if not rows:
        return _fail(f"no bundled maps found in {maps.bundled_maps_dir()}")
    head = ("name", "rows x cols", "shortest (left/right)", "description")
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(3)]
    for r in [head, *rows]:
        print("  ".join(r[k].ljust(widths[k]) for k in range(3)) + "  " + r[3])
    print(f"\nBundled maps folder: {maps.bundled_maps_dir()}")
    return 0


class _Parser(argparse.ArgumentParser):
    """Every usage error reads ``bibr-tui: error: …`` (also from sub-commands)."""

    def error(self, message: str):  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"{PROG}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description="Teach two agents a bilateral GridWorld task by demonstration: jointly (both "
                    "hands) or by Bilateral Iterated Best Response (one agent at a time).",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p_maps = sub.add_parser("maps", help="list the bundled maps, or check map files",
                            description="List the bundled maps, or check map files (format: maps/README.md).")
    maps_sub = p_maps.add_subparsers(dest="maps_cmd", metavar="check")
    p_check = maps_sub.add_parser("check", help="validate map files",
                                  description="Validate map files. Prints PATH:LINE:COL: message per problem; "
                                              "exit 0 if all are valid, 2 otherwise.")
    p_check.add_argument("paths", nargs="+", metavar="PATH")
    p_maps.set_defaults(func=cmd_maps)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except UserError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return 130
