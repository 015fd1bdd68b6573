"""``bibr-tui maps``: list the bundled maps, or check map files."""

from __future__ import annotations

import argparse
import os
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
    model with each block's shortest plan and the pairs whose plans conflict (from the plan cache when
    it holds this map file's content: :func:`map_entry`)."""
    from bibr_tui.errors import MapError
    from bibr_tui.world import maps

    cache = plan_cache_dir()
    out = []
    for name, path in maps.bundled_map_paths().items():
        try:
            entry = map_entry(path, cache)
        except MapError as exc:  # a broken bundled map is a bug; say so, keep listing
            out.append(f"{name}  INVALID: {exc.problems[0]}")
            continue
        out.append(entry["title"])
        out.extend(textwrap.wrap(entry["description"], WIDTH, initial_indent="    ", subsequent_indent="    "))
        for motion in _MOTION_NAMES:
            out.extend(textwrap.wrap(_motion_line(entry["n_blocks"], motion, entry["plans"][motion]), WIDTH,
                                     subsequent_indent=" " * 10))
    return out


_MOTION_NAMES = ("pixels", "cells")


def _motion_line(n_blocks: int, motion: str, plans: dict) -> str:
    """``  pixels  A 204 / 4  B 204 / 4  conflict``: each block's shortest plan and the conflicts."""
    head = f"  {motion:<6}  "
    if plans["status"] != "ok":
        return head + plans["status"]
    cells = "  ".join(f"{'ABCD'[i]} {len(h)} / {_turns(h)}" for i, h in enumerate(plans["headings"]))
    pairs = plans["pairs"]
    if not pairs:
        verdict = "no conflict"
    elif n_blocks == 2:
        verdict = "conflict"
    else:
        verdict = "conflict " + " ".join(f"{'ABCD'[i]}-{'ABCD'[j]}" for i, j in pairs)
    return f"{head}{cells}  {verdict}"


def _turns(headings: str) -> int:
    """The turns of a plan written one letter a heading (:func:`compute_plans`), as :attr:`Plan.turns`."""
    return sum(1 for a, b in zip(headings, headings[1:]) if a != b)


# --- the plan cache ---------------------------------------------------------------------------------
#: overrides the plan cache's folder (tests); the default is platformdirs' user cache dir for bibr-tui
ENV_CACHE_DIR = "BIBR_TUI_CACHE_DIR"
#: the first letter of each heading, as a plan is stored in the cache
_LETTER = {"up": "u", "down": "d", "left": "l", "right": "r"}
#: what a motion model's entry says: plans found, or why there are none
_STATUSES = ("ok", "too large for this motion model", "unreachable")


def plan_cache_dir() -> Path:
    """Where the plans of ``bibr-tui maps`` are cached: ``$BIBR_TUI_CACHE_DIR``, or the user cache dir."""
    env = os.environ.get(ENV_CACHE_DIR)
    if env:
        return Path(env).expanduser() / "plans"
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("bibr-tui", appauthor=False)) / "plans"


def compute_plans(m) -> dict[str, dict]:
    """Per motion model, the map's shortest plans (headings one letter each: u d l r) and the pairs
    whose plans conflict; ``status`` says when there are none (too large, unreachable)."""
    from bibr_tui.errors import MotionError
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import conflicting_pairs, shortest_plan

    out: dict[str, dict] = {}
    for motion in _MOTION_NAMES:
        try:
            w = make_world(m, motion)
        except MotionError:
            out[motion] = {"status": "too large for this motion model"}
            continue
        plans = tuple(shortest_plan(w, i) for i in range(m.n_blocks))
        if any(p is None for p in plans):
            out[motion] = {"status": "unreachable"}
            continue
        out[motion] = {"status": "ok", "headings": ["".join(_LETTER[h] for h in p.headings) for p in plans],
                       "pairs": [list(pr) for pr in conflicting_pairs(w, plans)]}  # type: ignore[arg-type]
    return out


def _cache_key(path: Path) -> str:
    """The map file's content hash, with its name and the code that parses it and computes its plans: a
    changed map file, or a changed parser or planner, is another key (a cached answer is never stale)."""
    import hashlib

    h = hashlib.sha256(path.read_bytes())
    h.update(path.name.encode())
    h.update(_code_digest())
    return h.hexdigest()


_CODE_DIGEST: list[bytes] = []


def _code_digest() -> bytes:
    """The package version and the source of what an entry depends on, hashed once per process."""
    if not _CODE_DIGEST:
        import hashlib

        from bibr_tui import __version__

        h = hashlib.sha256(__version__.encode())
        world = Path(__file__).resolve().parent.parent / "world"
        for name in ("paths.py", "motion.py", "maps.py", "dynamics.py"):
            h.update((world / name).read_bytes())
        _CODE_DIGEST.append(h.digest())
    return _CODE_DIGEST[0]


def compute_entry(path: Path) -> dict:
    """What the listing shows of the map file at ``path``: its title line, description, blocks and
    :func:`compute_plans`; :class:`~bibr_tui.errors.MapError` for a map that is not valid."""
    from bibr_tui.world import maps

    m = maps.load_map(path)
    return {"title": f"{m.name}  {m.height}x{m.width}  {m.n_blocks} blocks", "description": m.description,
            "n_blocks": m.n_blocks, "plans": compute_plans(m)}


def map_entry(path: Path, cache: Path) -> dict:
    """:func:`compute_entry`, cached in ``cache`` by the file's content (:func:`_cache_key`): a cache file
    that cannot be read or does not hold an entry's shape is ignored and rewritten; a folder that cannot
    be written leaves the answer uncached (never an error). A map that is not valid is never cached."""
    import json

    try:
        key = _cache_key(path)
    except OSError:
        return compute_entry(path)
    file = cache / f"{key}.json"
    try:
        held = json.loads(file.read_text(encoding="utf-8"))
        if _well_formed(held):
            return held
    except (OSError, ValueError):
        pass
    entry = compute_entry(path)
    _write_atomic(file, json.dumps(entry, separators=(",", ":")))
    return entry


def _well_formed(held) -> bool:
    """Whether a cache file holds an entry of :func:`compute_entry`'s shape."""
    if not (isinstance(held, dict) and set(held) == {"title", "description", "n_blocks", "plans"}
            and isinstance(held["title"], str) and isinstance(held["description"], str)
            and held["n_blocks"] in (2, 3, 4) and isinstance(held["plans"], dict)
            and set(held["plans"]) == set(_MOTION_NAMES)):
        return False
    return all(_well_formed_plans(v, held["n_blocks"]) for v in held["plans"].values())


def _well_formed_plans(v, n: int) -> bool:
    """One motion model's entry of :func:`compute_plans` for a map of ``n`` blocks."""
    if not isinstance(v, dict) or v.get("status") not in _STATUSES:
        return False
    if v["status"] != "ok":
        return set(v) == {"status"}
    heads, pairs = v.get("headings"), v.get("pairs")
    return (isinstance(heads, list) and len(heads) == n
            and all(isinstance(h, str) and h and set(h) <= set("udlr") for h in heads)
            and isinstance(pairs, list)
            and all(isinstance(p, list) and len(p) == 2 and all(type(i) is int and 0 <= i < n for i in p)
                    for p in pairs))


def _write_atomic(file: Path, text: str) -> None:
    """Write a cache file whole or not at all (a temporary file renamed over it); any OSError: uncached."""
    import tempfile

    tmp = None
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{file.name}.", suffix=".tmp", dir=file.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, file)
    except OSError:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
