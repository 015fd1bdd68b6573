"""``bibr-tui study`` (also ``bibr-tui`` without a command): a study session, or the resume of one."""

from __future__ import annotations

import argparse

from bibr_tui.cli.common import check_condition, check_worlds, load_protocol
from bibr_tui.cli.session import add_session_flags, app_config, run_app
from bibr_tui.errors import UserError


def add_parser(sub) -> None:
    p_study = sub.add_parser("study", help="run a study session (the default: Experiment 2, factorial)",
                             description="Run a study session: welcome and consent, instructions, the "
                                         "protocol's games, the exit survey.")
    p_study.add_argument("--protocol", default="factorial", metavar="NAME|PATH",
                         help="a bundled protocol (factorial, pilot; see 'bibr-tui protocols') or a TOML file "
                              "(default: factorial)")
    p_study.add_argument("--resume", metavar="SESSION_ID", help="continue an unfinished session of the data dir")
    p_study.add_argument("--allow-repeat", action="store_true",
                         help="let a participant id that has a session in the data dir start another (refused "
                              "otherwise: one participant, one condition); the new session records the sessions "
                              "it repeats (settings.repeat_of) and keeps their condition unless --condition")
    add_session_flags(p_study)
    p_study.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.resume is not None and args.kiosk:
        raise UserError("--kiosk does not resume sessions: a researcher resumes one from a terminal, without --kiosk")
    if args.resume is not None:  # `--resume ""` too: refused as no session id, never a new session
        return _resume(args)
    protocol = load_protocol(args.protocol)
    check_condition(args.condition, protocol)
    check_worlds(protocol, args.motion)
    if args.participant is not None and not args.allow_repeat:
        _refuse_repeat(args, protocol)
    return run_app(app_config(args, protocol, skip_welcome=False))


def _resume(args: argparse.Namespace) -> int:
    from bibr_tui.records.store import SessionStore, resolve_data_dir
    from bibr_tui.study.run import StudyRun

    store = SessionStore(resolve_data_dir(args.data_dir))
    try:
        study = StudyRun.resume(store, args.resume)  # ResumeError, SessionBusy: BibrErrors, caught by main
    except (FileNotFoundError, ValueError) as exc:  # the session file: not there, not a session's JSON
        raise UserError(str(exc)) from None
    config = app_config(args, study.protocol, skip_welcome=True)
    config.resume = study
    return run_app(config)


def _refuse_repeat(args: argparse.Namespace, protocol) -> None:
    """``study --participant P`` of an id that has a session already: one line naming it and how to resume it
    (ParticipantHasSession, exit 2), before any screen; the app checks again when the session starts."""
    from bibr_tui.records.store import resolve_data_dir, validate_participant_id
    from bibr_tui.study.participants import check_new_session, is_study

    validate_participant_id(args.participant)  # BadId: a BibrError, caught by main
    if is_study(protocol.name):
        check_new_session(resolve_data_dir(args.data_dir), args.participant)
