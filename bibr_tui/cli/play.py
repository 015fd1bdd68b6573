"""``bibr-tui play``: one game on any map, recorded with protocol ``play``, no survey."""

from __future__ import annotations

import argparse
from pathlib import Path

from bibr_tui.cli.common import PLAY_METHODS, check_worlds, positive
from bibr_tui.cli.session import add_session_flags, app_config, run_app
from bibr_tui.errors import MapError, UserError


def add_parser(sub) -> None:
    p_play = sub.add_parser("play", help="play one game on any map, no survey",
                            description="Play one game on a bundled map or a map file; recorded with protocol 'play'.")
    p_play.add_argument("map", metavar="MAP", help="a bundled map name (see 'bibr-tui maps') or a map file")
    p_play.add_argument("--method", choices=PLAY_METHODS,
                        help="bibr (one block at a time, the default on two blocks), joint (both at once), or ibr: "
                             "teaching by groups on maps of 2-4 blocks (the default there; docs/multilateral.md)")
    p_play.add_argument("--group-size", type=int, choices=(1, 2), default=None, metavar="K",
                        help="ibr: the blocks taught each round, 1 or 2 (two hands; default 1)")
    p_play.add_argument("--autoplay", action="store_true",
                        help="the scripted demonstrator plays through the real UI at the real tick (a demo for "
                             "lab screens, the load of the benchmarks); cards turn by themselves")
    p_play.add_argument("--exit-after", action="store_true", help="leave when the game is over (for scripts)")
    p_play.add_argument("--demos-per-round", type=positive(int), default=5, metavar="N",
                        help="demonstrations per round (default 5, as in the paper)")
    p_play.add_argument("--max-rounds", type=positive(int), default=5, metavar="K",
                        help="rounds at most (default 5)")
    add_session_flags(p_play)
    p_play.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.study.protocol import play
    from bibr_tui.world import maps

    try:
        world = maps.resolve_map(args.map)
    except MapError as exc:  # MapNotFound: a BibrError, caught by main
        raise UserError(f"the map is not valid:\n{exc}") from None
    if args.method and args.condition and args.condition.split("-k")[0] != args.method:
        raise UserError(f"--method {args.method} and --condition {args.condition} disagree: give one of them")
    method = args.method or args.condition or ("bibr" if world.n_blocks == 2 else "ibr")
    if method.startswith("ibr-k"):  # --condition ibr-k2
        method, args.group_size = "ibr", args.group_size or int(method[len("ibr-k"):])
    if args.group_size is not None and method != "ibr":
        raise UserError(f"--group-size is for --method ibr, not {method}")
    group_size = args.group_size or 1
    map_ref = args.map if args.map in maps.bundled_map_paths() else str(Path(args.map).resolve())
    protocol = play(map_ref, method, label=world.name, demos_per_round=args.demos_per_round,
                    max_rounds=args.max_rounds, group_size=group_size)
    args.condition = protocol.conditions[0]
    check_worlds(protocol, args.motion)
    config = app_config(args, protocol, skip_welcome=True)
    config.autoplay = args.autoplay
    config.exit_after = args.exit_after
    return run_app(config)
