"""``bibr-tui export``: tidy tables and learning datasets of the sessions (bibr_tui/export/command.py)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    from bibr_tui.export.command import add_export_parser

    add_export_parser(sub).set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bibr_tui.export import command

    return command.run(args)
