"""What the sub-commands share: the program's name, the parser, the flag types and the flags given to more
than one sub-command (each defined once here), and the checks several commands make before they start."""

from __future__ import annotations

import argparse
import sys

from bibr_tui.errors import BibrError, UserError
from bibr_tui.world.motion import MIN_TICK_MS, MOTIONS

PROG = "bibr-tui"
#: the motion models, as ``--motion`` offers them
MOTION_NAMES = tuple(MOTIONS)
#: ``--condition``: the conditions a session may be forced to (:func:`check_condition`: one of its protocol's)
CONDITIONS = ("bibr", "joint", "ibr-k1", "ibr-k2")
#: ``play --method``: BIBR and joint (two blocks), ibr (teaching by groups, 2-4 blocks, ``--group-size``)
PLAY_METHODS = ("bibr", "joint", "ibr")
THEME_HELP = "Textual theme, e.g. ansi-dark for the terminal's 16 colours"
TICK_HELP = "milliseconds per tick (default: the motion model's, 20 for pixels, 100 for cells)"
DATA_DIR_HELP = "where sessions are stored (default: $BIBR_TUI_DATA_DIR or the user data folder)"


class Parser(argparse.ArgumentParser):
    """Every usage error reads ``bibr-tui: error: …`` (also from sub-commands)."""

    #: the sub-commands' names (set by :func:`bibr_tui.cli.build_parser`)
    commands: tuple[str, ...] = ()

    def error(self, message: str):  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"{PROG}: error: {message}\n")


def fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def say(line: str, stream) -> None:
    """A line on ``stream``, best effort: after a SIGHUP there may be no terminal left to print to."""
    try:
        print(line, file=stream, flush=True)
    except OSError:  # the terminal is gone (SIGHUP)
        pass


# --- the types of flags ----------------------------------------------------------------------------------


def positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if v <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be positive")
        return v
    return parse


def tick_ms(text: str) -> float:
    v = positive(float)(text)
    if v < MIN_TICK_MS:
        raise argparse.ArgumentTypeError(f"{text} ms is too short a tick for this machine to hold; "
                                         f"use at least {MIN_TICK_MS:g} ms")
    return v


# --- the flags of more than one sub-command -----------------------------------------------------------------


def add_tick_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tick-ms", type=tick_ms, default=None, metavar="MS", help=TICK_HELP)


def add_motion_flag(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    p.add_argument("--motion", choices=MOTION_NAMES, default=default, help=help)


def add_game_flags(p: argparse.ArgumentParser) -> None:
    """The tick, the motion model and the time limit of every game (study, play, serve)."""
    add_tick_flag(p)
    add_motion_flag(p, "motion model of every game: pixels (the paper's: 2 px per tick in 30 px cells) or "
                       "cells (one cell per tick); default: the protocol's (pixels)")
    p.add_argument("--time-limit", type=positive(float), default=None, metavar="S",
                   help="seconds before a demonstration times out and is repeated (default: 60)")


def add_data_dir_flag(p: argparse.ArgumentParser, help: str | None = DATA_DIR_HELP, **kw) -> None:
    p.add_argument("--data-dir", metavar=kw.pop("metavar", "DIR"), help=help, **kw)


def add_theme_flag(p: argparse.ArgumentParser, help: str = THEME_HELP) -> None:
    p.add_argument("--theme", metavar="NAME", help=help)


# --- checks before a command starts ---------------------------------------------------------------------------


def check_theme(theme: str | None) -> None:
    """A ``--theme`` that Textual does not have: one line, exit 2 (Textual is imported only when one is given)."""
    if not theme:
        return
    from textual.theme import BUILTIN_THEMES

    if theme not in BUILTIN_THEMES:
        raise UserError(f"unknown theme {theme!r} (known: {', '.join(sorted(BUILTIN_THEMES))})")


def load_protocol(name_or_path: str):
    from bibr_tui.study.protocol import load_protocol

    return load_protocol(name_or_path)  # ProtocolError, ProtocolNotFound: BibrErrors, caught by main


def check_condition(condition: str | None, protocol) -> None:
    """A forced ``--condition`` that the protocol does not have."""
    if condition and condition not in protocol.conditions:
        raise UserError(f"--condition {condition} does not fit protocol {protocol.name!r} "
                        f"(conditions: {', '.join(protocol.conditions)})")


def check_worlds(protocol, motion: str | None) -> None:
    """Every map of the protocol under its motion model (``--motion`` overrides): a map too large for
    the pixel model, or of 3-4 blocks in a game of bibr or joint (two blocks: teach more by groups,
    method ibr), is an error before the first screen."""
    from bibr_tui.world import maps
    from bibr_tui.world.motion import make_world

    for spec in protocol.games:
        try:
            grid = maps.resolve_map(spec.map)
            make_world(grid, motion or spec.settings.motion)
        except BibrError as exc:  # MapError, MapNotFound, MotionError
            raise UserError(f"game {spec.label!r}: {exc}") from None
        two = [m for m in _methods_of(protocol, spec) if m in ("bibr", "joint")]
        if grid.n_blocks != 2 and two:
            raise UserError(f"game {spec.label!r}: map {spec.map!r} has {grid.n_blocks} blocks; {' and '.join(two)} "
                            f"{'is a game' if len(two) == 1 else 'are games'} of 2 blocks (3 or 4 blocks are taught "
                            "by groups: play --method ibr, or method = \"ibr\" in a protocol; docs/multilateral.md)")


def _methods_of(protocol, spec) -> list[str]:
    """The methods a game of the protocol is played with: its own, or each condition's (``ibr-kK``: ibr)."""
    if spec.method != "participant":
        return [spec.method]
    return ["ibr" if c.startswith("ibr-") else c for c in protocol.conditions]


def require_data_dir(data_dir):
    """A data dir that must be there to be read (report, replay, sessions, clean): a UserError (exit 2)
    naming it if it is not a folder."""
    from pathlib import Path

    if not Path(data_dir).is_dir():
        raise UserError(f"no data dir {data_dir}")
    return data_dir


def ensure_data_dir(data_dir):
    """The data dir, made if it is not there (a UserError naming it if it cannot be)."""
    from bibr_tui.records.store import SessionStore

    try:
        SessionStore(data_dir).ensure()
    except OSError as exc:
        raise UserError(f"cannot use data dir {data_dir}: {exc.strerror or exc}") from None
    return data_dir
