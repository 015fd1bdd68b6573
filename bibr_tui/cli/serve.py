"""``bibr-tui serve``: the study in web browsers, one kiosk session per tab (bibr_tui/serve.py, docs/serve.md)."""

from __future__ import annotations

import argparse

from bibr_tui.cli.common import (
    CONDITIONS,
    add_data_dir_flag,
    add_game_flags,
    add_theme_flag,
    check_condition,
    check_theme,
    check_worlds,
    ensure_data_dir,
    load_protocol,
    positive,
)
from bibr_tui.cli.session import add_layout_flags
from bibr_tui.errors import UserError


def add_parser(sub) -> None:
    p_serve = sub.add_parser("serve", help="the study in a web browser, one session per tab (extra: web)",
                             description="Serve the study to web browsers (textual-serve; needs the 'web' "
                                         "extra): every browser tab runs its own kiosk session (no data path, "
                                         "no other sessions, no resume), all saved in one data dir. Listens on "
                                         "loopback only by default; see docs/serve.md for safe remote access "
                                         "(an SSH tunnel, or a reverse proxy with authentication).")
    p_serve.add_argument("--host", default="127.0.0.1",
                         help="address to listen on (default 127.0.0.1: this machine only; any other prints a "
                              "warning)")
    p_serve.add_argument("--port", type=port, default=8000, help="TCP port (default 8000; 0: any free port)")
    p_serve.add_argument("--protocol", default="factorial", metavar="NAME|PATH",
                         help="the protocol of every session (default: factorial)")
    p_serve.add_argument("--condition", choices=CONDITIONS,
                         help="force the method of every session instead of drawing it per participant")
    add_game_flags(p_serve)
    add_data_dir_flag(p_serve, "where every session is stored (default: $BIBR_TUI_DATA_DIR or the user data folder)")
    add_theme_flag(p_serve, "Textual theme of every session")
    add_layout_flags(p_serve)
    p_serve.add_argument("--max-sessions", type=positive(int), metavar="N",
                         help="sessions at once, over which the page says the study is full (default: 2 per CPU "
                              "core, measured to keep every participant's tick as good as one alone's; "
                              "docs/serve.md)")
    p_serve.add_argument("--allow-origin", action="append", metavar="ORIGIN",
                         help="also accept the websocket of a page at ORIGIN (scheme://host[:port], e.g. a reverse "
                              "proxy's https://study.example.org); repeatable. By default only this server's own "
                              "page may open a session")
    p_serve.add_argument("--max-app-memory", type=positive(int), metavar="MB",
                         help="memory (address space) of each session's app process (default 1536, at least "
                              "768; an app peaks at about 550)")
    p_serve.set_defaults(func=run)


def port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a port number (0-65535; 0: any free port)")
    return v


def run(args: argparse.Namespace) -> int:
    """The study in a browser (bibr_tui/serve.py, docs/serve.md): checks first, then serve until Ctrl+C."""
    try:
        from bibr_tui import serve
    except ModuleNotFoundError as exc:
        raise UserError(f"'serve' needs the web extra ({exc.name} is not installed): "
                        "python -m pip install 'bibr-tui[web]'") from None
    from bibr_tui.records.store import resolve_data_dir

    protocol = load_protocol(args.protocol)
    check_condition(args.condition, protocol)
    check_worlds(protocol, args.motion)
    check_theme(args.theme)
    args.data_dir = str(ensure_data_dir(resolve_data_dir(args.data_dir)))
    return serve.run(args)  # ServeError: a BibrError, caught by main
