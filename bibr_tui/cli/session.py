"""What ``study`` and ``play`` share: the flags of a session, the app's configuration from them, and the
run of the app with what it says when it ends."""

from __future__ import annotations

import argparse
import os
import sys

from bibr_tui.cli.common import (
    CONDITIONS,
    PROG,
    add_data_dir_flag,
    add_game_flags,
    add_theme_flag,
    check_theme,
    ensure_data_dir,
    say,
)


def layout_name(text: str) -> str:
    """``--keys``: a bundled keyboard layout's name."""
    from bibr_tui.errors import KeyMapError
    from bibr_tui.world.keymaps import layout

    try:
        return layout(text).name
    except KeyMapError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def language_name(text: str) -> str:
    """``--lang``: a language the participant's screens can be shown in."""
    from bibr_tui.errors import KeyMapError
    from bibr_tui.i18n import check_language

    try:
        return check_language(text)
    except KeyMapError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_layout_flags(p: argparse.ArgumentParser) -> None:
    """``--keys`` and ``--lang`` (docs/app.md, "Keyboard layouts" and "Languages")."""
    p.add_argument("--keys", type=layout_name, metavar="LAYOUT",
                   help="the keyboard layout: qwerty, azerty, qwertz or dvorak; the left hand's keys are the four "
                        "at QWERTY's W A S D places (default: the protocol's; where neither names one, the "
                        "participant is asked to press their four keys first, unless the terminal reports "
                        "physical keys)")
    p.add_argument("--lang", type=language_name, metavar="LANG",
                   help="the language of the participant's screens: en, fr or de (default: the protocol's, "
                        "else en); this command line stays English")


def add_session_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--participant", metavar="ID", help="participant id (default: a generated pseudonymous id)")
    p.add_argument("--condition", choices=CONDITIONS, help="force the method instead of drawing it at random")
    p.add_argument("--seed", type=int, help="seed of every random choice of the session (default: random, recorded)")
    add_game_flags(p)
    add_data_dir_flag(p)
    add_theme_flag(p)
    add_layout_flags(p)
    p.add_argument("--kiosk", action="store_true",
                   help="a participant sees only their own session: no data path, no list of other sessions, "
                        "no resume (on when served in a browser; the researcher resumes from a terminal)")
    p.add_argument("--transport", choices=("terminal", "web"), default="terminal",
                   help="how the keys arrive, recorded with each demonstration's timing (bibr-tui serve sets web; "
                        "web also makes Ctrl+X the quit key, since browsers take Ctrl+Q)")


def app_config(args: argparse.Namespace, protocol, *, skip_welcome: bool):
    from bibr_tui.records.store import resolve_data_dir, validate_participant_id
    from bibr_tui.study.run import DEFAULT_TIME_LIMIT_S
    from bibr_tui.ui.app import AppConfig

    if args.participant is not None:
        validate_participant_id(args.participant)  # BadId: a BibrError, caught by main
    check_theme(args.theme)  # a bad flag is refused before the data dir is made
    data_dir = ensure_data_dir(resolve_data_dir(args.data_dir))
    return AppConfig(protocol=protocol, data_dir=data_dir, participant=args.participant, condition=args.condition,
                     seed=args.seed, tick_ms=args.tick_ms, motion=args.motion,
                     time_limit_s=args.time_limit or DEFAULT_TIME_LIMIT_S, theme=args.theme,
                     skip_welcome=skip_welcome, kiosk=args.kiosk, transport=args.transport,
                     allow_repeat=getattr(args, "allow_repeat", False), keys=_keymap(args),
                     language=getattr(args, "lang", None))


def _keymap(args: argparse.Namespace):
    from bibr_tui.world.keymaps import layout

    name = getattr(args, "keys", None)
    return None if name is None else layout(name)


def run_app(config) -> int:
    from bibr_tui.cli import resume_collector
    from bibr_tui.ui.app import create_app

    check_theme(config.theme)
    app = create_app(config)
    resume_collector()  # the app runs as always, with the garbage collector (bibr_tui.cli.main)
    app.run()
    # after a SIGHUP there may be no terminal left to print to: every line below is best effort
    if app.study is not None and app.study.lock_note:
        say(f"{PROG}: note: {app.study.lock_note}", sys.stderr)
    if app.save_error is not None:
        say(f"{PROG}: the session could not be saved anywhere before leaving ({app.save_error}); what was "
            "recorded since its last save is lost.", sys.stderr)
    if app.rescued_to is not None:
        say(f"{PROG}: the data dir could not be written; the session was saved in {app.rescued_to} instead "
            "(its record says it moved).", sys.stderr)
    if app.crash_report is not None:
        saved = f"Everything completed is saved in {app.study.path}. " if app.study is not None else ""
        say(f"{PROG}: the app stopped on an unexpected error. {saved}A crash report is in {app.crash_report}; "
            "please send it to the developers.", sys.stderr)
        return 1
    if app.stopped_by is not None and app.stopped_by != "quit":
        _leave_after_a_signal(app, config.theme)
    if app.study is not None:
        say(f"Session saved: {app.study.path}", sys.stdout)
        if resumable(app.study):
            # the command on a line of its own: copied whole, never wrapped into the middle of the id
            say(f"It is not finished. Resume it with:\n  {resume_command(app.study, config.theme)}", sys.stdout)
    return 0


def resumable(study) -> bool:
    """An unfinished session that ``study --resume`` continues (a ``play`` session is not resumed)."""
    from bibr_tui.study.participants import is_study

    return not study.session.finished_at and is_study(study.protocol.name)


def resume_command(study, theme: str | None = None) -> str:
    """The command that continues ``study`` where it stopped (in the same ``--theme``, if one was given:
    the theme is the terminal's, not the session's, so the record does not keep it)."""
    import shlex

    return (f"{PROG} study --resume {shlex.quote(study.session.session_id)} "
            f"--data-dir {shlex.quote(str(study.store.data_dir))}"
            + (f" --theme {shlex.quote(theme)}" if theme else ""))


def _leave_after_a_signal(app, theme: str | None) -> None:
    """Ended by a signal: the session is saved, its lock released, the terminal restored. Say where the
    session is and leave now: the interpreter's clean-up of a session's worth of objects takes another
    0.3-0.4 s, and a learning thread still running would be waited for."""
    study = app.study
    if study is not None:
        say(f"{PROG}: stopped by {app.stopped_by}; the session is saved in {study.path} (a demonstration in "
            f"progress is kept as abandoned)." + (f" Resume it with:\n  {resume_command(study, theme)}"
                                                   if resumable(study) else ""), sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(app.return_code or 1)
