"""``bibr-tui replay``: a recorded episode drawn again (bibr_tui/ui/screens/replay.py, docs/replay.md)."""

from __future__ import annotations

import argparse
import sys

from bibr_tui.cli.common import PROG, add_data_dir_flag, add_theme_flag, check_theme, positive, require_data_dir
from bibr_tui.safe_io import terminal_safe


def add_parser(sub) -> None:
    p_replay = sub.add_parser("replay", help="watch a recorded demonstration or rollout again",
                              description="Draw a recorded episode of a session again, in the game's maze, at "
                                          "its recorded speed: pause, step tick by tick, x0.25-x4, the counters "
                                          "and trails at every tick (docs/replay.md). Without --game, --round "
                                          "and --episode, a list of the session's episodes to choose from. "
                                          "Without SESSION, or with one the data dir does not have, the "
                                          "sessions there are listed. Only reads the session file.")
    p_replay.add_argument("session", metavar="SESSION", nargs="?",
                          help="a session id of the data dir (or the start of one), or the path of a session file "
                               "(without it: the list of the data dir's sessions)")
    p_replay.add_argument("--game", type=positive(int), metavar="G", help="the game, 1-based in the order played")
    p_replay.add_argument("--round", type=positive(int), metavar="R", help="the round of that game")
    p_replay.add_argument("--episode", type=episode, metavar="E",
                          help="the round's episode: its demonstrations 1..n in the order recorded (also "
                               "abandoned and timed-out ones), then the rollout n+1 (or 'rollout')")
    add_data_dir_flag(p_replay)
    add_theme_flag(p_replay)
    p_replay.set_defaults(func=run)


def episode(text: str) -> int | str:
    """``--episode``: a number from 1, or ``rollout``."""
    return text if text == "rollout" else positive(int)(text)


def run(args: argparse.Namespace) -> int:
    """A recorded episode drawn again; only reads."""
    from bibr_tui.errors import ReplayError
    from bibr_tui.records.store import resolve_data_dir
    from bibr_tui.ui.screens.replay import check_selection, is_path, load_session, session_path

    if args.session is None or not is_path(args.session):
        data_dir = require_data_dir(resolve_data_dir(args.data_dir))
        if args.session is None:
            return list_sessions(data_dir, "say which session to replay")
        try:
            session_path(args.session, data_dir)
        except ReplayError as exc:  # an id the data dir does not have (or has several of)
            return list_sessions(data_dir, str(exc))
    record, _path = load_session(args.session, args.data_dir)  # ReplayError: a BibrError, caught by main
    check_selection(record, args.game, args.round, args.episode)
    check_theme(args.theme)
    from bibr_tui.ui.replay_app import ReplayApp

    ReplayApp(record, game=args.game, round=args.round, episode=args.episode, theme=args.theme).run()
    return 0


def list_sessions(data_dir, why: str) -> int:
    """No session named, or one the data dir does not have: the error, then its sessions to choose from
    (on stderr, as a usage error's lines are), exit 2."""
    from bibr_tui.study import session_list

    rows, _skipped = session_list.list_sessions(data_dir)
    print(f"{PROG}: error: {terminal_safe(why)}", file=sys.stderr)
    sys.stderr.write(session_list.format_text(rows, data_dir))
    if rows:
        print(f"Replay one with: {PROG} replay SESSION_ID --data-dir {terminal_safe(str(data_dir))}", file=sys.stderr)
    return 2
