"""``bibr-tui protocols``: list the bundled protocols, or check protocol files."""

from __future__ import annotations

import argparse

from bibr_tui.safe_io import terminal_safe


def add_parser(sub) -> None:
    p_prot = sub.add_parser("protocols", help="list the bundled protocols, or check protocol files",
                            description="List the bundled protocols, or check protocol files (docs/protocols.md).")
    prot_sub = p_prot.add_subparsers(dest="protocols_cmd", metavar="check")
    p_pc = prot_sub.add_parser("check", help="validate protocol files (PATH:LINE: message; exit 2 if any)")
    p_pc.add_argument("paths", nargs="+", metavar="PATH")
    p_prot.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.errors import ProtocolError, ProtocolNotFound
    from bibr_tui.study.protocol import bundled_protocol_paths, load_protocol

    if args.protocols_cmd == "check":
        bad = 0
        for p in args.paths:
            try:
                load_protocol(p)
            except (ProtocolError, ProtocolNotFound) as exc:
                print(terminal_safe(exc if isinstance(exc, ProtocolError) else f"{p}:1: {exc}"))
                bad += 1
        if not bad:
            print(f"{len(args.paths)} protocol file{'s' if len(args.paths) != 1 else ''} valid")
        return 2 if bad else 0
    for name, path in bundled_protocol_paths().items():
        pr = load_protocol(str(path))
        games = ", ".join(f"{g.label}{' (practice)' if g.practice else ''}" for g in pr.games)
        print(f"{name:10s}  {'/'.join(pr.conditions):10s}  {games}")
        print(f"{'':10s}  {pr.description}")
    return 0
