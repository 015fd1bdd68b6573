"""``bibr-tui maps``: list the bundled maps, or check map files."""

from __future__ import annotations

import argparse
from pathlib import Path

from bibr_tui.cli.common import fail
from bibr_tui.safe_io import terminal_safe


def add_parser(sub) -> None:
    p_maps = sub.add_parser("maps", help="list the bundled maps, or check map files",
                            description="List the bundled maps, or check map files (format: maps/README.md).")
    maps_sub = p_maps.add_subparsers(dest="maps_cmd", metavar="check")
    p_check = maps_sub.add_parser("check", help="validate map files",
                                  description="Validate map files. Prints PATH:LINE:COL: message per problem; "
                                              "exit 0 if all are valid, 2 otherwise.")
    p_check.add_argument("paths", nargs="+", metavar="PATH")
    p_maps.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.world import maps

    if args.maps_cmd == "check":
        problems = []
        for p in args.paths:
            problems.extend(maps.check_file(Path(p)))
        for pr in problems:
            print(terminal_safe(pr))  # the path as given, and what the file held, never drive the terminal
        if not problems:
            print(f"{len(args.paths)} map file{'s' if len(args.paths) != 1 else ''} valid")
        return 2 if problems else 0
    rows = _rows()
    if not rows:
        return fail(f"no bundled maps found in {maps.bundled_maps_dir()}")
    head = ("name", "rows x cols", "motion", "left ticks / turns", "right ticks / turns", "shortest plans", "description")
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(6)]
    for r in [head, *rows]:
        print("  ".join(r[k].ljust(widths[k]) for k in range(6)) + "  " + r[6])
    print("\nticks / turns: each block's shortest plan alone (fewest ticks, then turns); 'conflict': the two plans,"
          "\nfollowed together from the first tick, would block or collide. Bundled maps folder:"
          f"\n{maps.bundled_maps_dir()}")
    return 0


def _rows() -> list[tuple[str, ...]]:
    """One row per bundled map and motion model: its size, each block's shortest plan, whether they conflict."""
    from bibr_tui.errors import MapError, MotionError
    from bibr_tui.world import maps
    from bibr_tui.world.motion import MOTIONS, make_world
    from bibr_tui.world.paths import plans_conflict, shortest_plan

    rows = []
    for name, path in maps.bundled_map_paths().items():
        try:
            m = maps.load_map(path)
        except MapError as exc:  # a broken bundled map is a bug; say so, keep listing
            rows.append((name, "-", "-", "-", "-", "-", f"INVALID: {exc.problems[0]}"))
            continue
        for k, motion in enumerate(MOTIONS):
            label = (m.name, f"{m.height}x{m.width}") if k == 0 else ("", "")
            desc = m.description if k == 0 else ""
            try:
                w = make_world(m, motion)
            except MotionError:
                rows.append((*label, motion, "-", "-", "too large", desc))
                continue
            plans = (shortest_plan(w, 0), shortest_plan(w, 1))
            if plans[0] is None or plans[1] is None:
                rows.append((*label, motion, "-", "-", "unreachable", desc))
                continue
            cells = [f"{p.ticks} / {p.turns}" for p in plans]
            rows.append((*label, motion, *cells, "conflict" if plans_conflict(w, plans) else "no conflict", desc))
    return rows
