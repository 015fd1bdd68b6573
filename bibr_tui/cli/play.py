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
    p_play.add_argument("--method", choices=PLAY_METHODS, help="BIBR (one block at a time, the default) or joint")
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
    method = args.method or args.condition or "bibr"
    map_ref = args.map if args.map in maps.bundled_map_paths() else str(Path(args.map).resolve())
    args.condition = method
    protocol = play(map_ref, method, label=world.name, demos_per_round=args.demos_per_round,
                    max_rounds=args.max_rounds)
    check_worlds(protocol, args.motion)
    config = app_config(args, protocol, skip_welcome=True)
    config.autoplay = args.autoplay
    config.exit_after = args.exit_after
    return run_app(config)
