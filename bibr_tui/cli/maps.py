"""``bibr-tui maps``: list the bundled maps, or check map files."""

from __future__ import annotations

import argparse
import textwrap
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
    lines = _listing()
    if not lines:
        return fail(f"no bundled maps found in {maps.bundled_maps_dir()}")
    for line in lines:
        print(line)
    print()
    for line in textwrap.wrap(
            "A 204 / 4: block A's shortest plan alone on the map, in ticks and turns (fewest ticks, then turns); "
            "'conflict': the two plans, followed together from the first tick, would block or collide "
            "('conflict A-B B-C': on a map of 3 or 4 blocks, the pairs whose plans do, each pair alone on the "
            "map). Bundled maps folder:", WIDTH):
        print(line)
    print(maps.bundled_maps_dir())
    return 0


#: the listing fits a terminal of 80 columns (issue 25 item 6); only the folder's path may be longer
WIDTH = 80


def _listing() -> list[str]:
    """Per bundled map: its name, size and blocks, its description wrapped, and one line per motion
    model with each block's shortest plan and the pairs whose plans conflict."""
    from bibr_tui.errors import MapError
    from bibr_tui.world import maps

    out = []
    for name, path in maps.bundled_map_paths().items():
        try:
            m = maps.load_map(path)
        except MapError as exc:  # a broken bundled map is a bug; say so, keep listing
            out.append(f"{name}  INVALID: {exc.problems[0]}")
            continue
        out.append(f"{m.name}  {m.height}x{m.width}  {m.n_blocks} blocks")
        out.extend(textwrap.wrap(m.description, WIDTH, initial_indent="    ", subsequent_indent="    "))
        for motion in _MOTION_NAMES:
            out.extend(textwrap.wrap(_motion_line(m, motion), WIDTH, subsequent_indent=" " * 10))
    return out


_MOTION_NAMES = ("pixels", "cells")


def _motion_line(m, motion: str) -> str:
    """``  pixels  A 204 / 4  B 204 / 4  conflict``: each block's shortest plan and the conflicts."""
    from bibr_tui.errors import MotionError
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import conflicting_pairs, shortest_plan

    head = f"  {motion:<6}  "
    try:
        w = make_world(m, motion)
    except MotionError:
        return head + "too large for this motion model"
    plans = tuple(shortest_plan(w, i) for i in range(m.n_blocks))
    if any(p is None for p in plans):
        return head + "unreachable"
    cells = "  ".join(f"{'ABCD'[p.agent]} {p.ticks} / {p.turns}" for p in plans)  # type: ignore[union-attr]
    pairs = conflicting_pairs(w, plans)  # type: ignore[arg-type]
    if not pairs:
        verdict = "no conflict"
    elif m.n_blocks == 2:
        verdict = "conflict"
    else:
        verdict = "conflict " + " ".join(f"{'ABCD'[i]}-{'ABCD'[j]}" for i, j in pairs)
    return f"{head}{cells}  {verdict}"
