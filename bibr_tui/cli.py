"""The ``bibr-tui`` command.

Sub-commands import what they need when they run: ``--version`` and ``maps``
must not pay for scikit-learn or Textual (each costs over a second to import).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from bibr_tui import __version__
from bibr_tui.errors import BibrError, UserError
from bibr_tui.safe_io import terminal_safe

PROG = "bibr-tui"


def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def cmd_maps(args: argparse.Namespace) -> int:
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

    from bibr_tui.world.motion import MOTIONS, MotionError, make_world
    from bibr_tui.world.paths import plans_conflict, shortest_plan

    rows = []
    for name, path in maps.bundled_map_paths().items():
        try:
            m = maps.load_map(path)
        except maps.MapError as exc:  # a broken bundled map is a bug; say so, keep listing
            rows.append((name, "-", "-", "-", "-", "-", f"INVALID: {exc.problems[0]}"))
            continue
        for k, motion in enumerate(MOTIONS):
            label = (m.name, f"{m.height}x{m.width}") if k == 0 else ("", "")
            desc = m.description if k == 0 else ""
            try:
                w = make_world(m, motion)
            except MotionError:
                rows.append((*label, motion, "-", "-", "too large", desc))
                continue
            plans = (shortest_plan(w, 0), shortest_plan(w, 1))
            if plans[0] is None or plans[1] is None:
                rows.append((*label, motion, "-", "-", "unreachable", desc))
                continue
            cells = [f"{p.ticks} / {p.turns}" for p in plans]
            rows.append((*label, motion, *cells, "conflict" if plans_conflict(w, plans) else "no conflict", desc))
    if not rows:
        return _fail(f"no bundled maps found in {maps.bundled_maps_dir()}")
    head = ("name", "rows x cols", "motion", "left ticks / turns", "right ticks / turns", "shortest plans", "description")
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(6)]
    for r in [head, *rows]:
        print("  ".join(r[k].ljust(widths[k]) for k in range(6)) + "  " + r[6])
    print("\nticks / turns: each block's shortest plan alone (fewest ticks, then turns); 'conflict': the two plans,"
          "\nfollowed together from the first tick, would block or collide. Bundled maps folder:"
          f"\n{maps.bundled_maps_dir()}")
    return 0


class _Parser(argparse.ArgumentParser):
    """Every usage error reads ``bibr-tui: error: …`` (also from sub-commands)."""

    def error(self, message: str):  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"{PROG}: error: {message}\n")


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if v <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be positive")
        return v
    return parse


#: the motion models (bibr_tui.world.motion.MOTIONS; not imported here to keep start-up light)
_MOTION_NAMES = ("pixels", "cells")
#: bibr_tui.study.run.MIN_TICK_MS
_MIN_TICK_MS = 5.0


def _tick_ms(text: str) -> float:
    v = _positive(float)(text)
    if v < _MIN_TICK_MS:
        raise argparse.ArgumentTypeError(f"{text} ms is too short a tick for this machine to hold; "
                                         f"use at least {_MIN_TICK_MS:g} ms")
    return v


def _add_game_flags(p: argparse.ArgumentParser) -> None:
    """The tick, the motion model and the time limit of every game (study, play, serve)."""
    p.add_argument("--tick-ms", type=_tick_ms, default=None, metavar="MS",
                   help="milliseconds per tick (default: the motion model's, 20 for pixels, 100 for cells)")
    p.add_argument("--motion", choices=_MOTION_NAMES, default=None,
                   help="motion model of every game: pixels (the paper's: 2 px per tick in 30 px cells) or "
                        "cells (one cell per tick); default: the protocol's (pixels)")
    p.add_argument("--time-limit", type=_positive(float), default=None, metavar="S",
                   help="seconds before a demonstration times out and is repeated (default: 60)")


def _add_session_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--participant", metavar="ID", help="participant id (default: a generated pseudonymous id)")
    p.add_argument("--condition", choices=("bibr", "joint"), help="force the method instead of drawing it at random")
    p.add_argument("--seed", type=int, help="seed of every random choice of the session (default: random, recorded)")
    _add_game_flags(p)
    p.add_argument("--data-dir", metavar="DIR", help="where sessions are stored (default: $BIBR_TUI_DATA_DIR or "
                                                     "the user data folder)")
    p.add_argument("--theme", metavar="NAME", help="Textual theme, e.g. ansi-dark for the terminal's 16 colours")
    p.add_argument("--kiosk", action="store_true",
                   help="a participant sees only their own session: no data path, no list of other sessions, "
                        "no resume (on when served in a browser; the researcher resumes from a terminal)")
    p.add_argument("--transport", choices=("terminal", "web"), default="terminal",
                   help="how the keys arrive, recorded with each demonstration's timing (bibr-tui serve sets web; "
                        "web also makes Ctrl+X the quit key, since browsers take Ctrl+Q)")


def _app_config(args: argparse.Namespace, protocol, *, skip_welcome: bool):
    from bibr_tui.records.store import SessionStore, resolve_data_dir, validate_participant_id
    from bibr_tui.study.run import DEFAULT_TIME_LIMIT_S
    from bibr_tui.ui.app import AppConfig

    if args.participant is not None:
        validate_participant_id(args.participant)  # BadId: a BibrError, caught by main
    data_dir = resolve_data_dir(args.data_dir)
    try:
        SessionStore(data_dir).ensure()
    except OSError as exc:
        raise UserError(f"cannot use data dir {data_dir}: {exc.strerror or exc}") from None
    return AppConfig(protocol=protocol, data_dir=data_dir, participant=args.participant, condition=args.condition,
                     seed=args.seed, tick_ms=args.tick_ms, motion=args.motion,
                     time_limit_s=args.time_limit or DEFAULT_TIME_LIMIT_S, theme=args.theme,
                     skip_welcome=skip_welcome, kiosk=args.kiosk, transport=args.transport,
                     allow_repeat=getattr(args, "allow_repeat", False))


def _run_app(config) -> int:
    from bibr_tui.ui.app import create_app

    if config.theme:
        from textual.theme import BUILTIN_THEMES

        if config.theme not in BUILTIN_THEMES:
            raise UserError(f"unknown theme {config.theme!r} (known: {', '.join(sorted(BUILTIN_THEMES))})")
    app = create_app(config)
    app.run()
    # after a SIGHUP there may be no terminal left to print to: every line below is best effort
    if app.study is not None and app.study.lock_note:
        _say(f"{PROG}: note: {app.study.lock_note}", sys.stderr)
    if app.save_error is not None:
        _say(f"{PROG}: the session could not be saved anywhere before leaving ({app.save_error}); what was "
             "recorded since its last save is lost.", sys.stderr)
    if app.rescued_to is not None:
        _say(f"{PROG}: the data dir could not be written; the session was saved in {app.rescued_to} instead "
             "(its record says it moved).", sys.stderr)
    if app.crash_report is not None:
        saved = f"Everything completed is saved in {app.study.path}. " if app.study is not None else ""
        _say(f"{PROG}: the app stopped on an unexpected error. {saved}A crash report is in {app.crash_report}; "
             "please send it to the developers.", sys.stderr)
        return 1
    if app.stopped_by is not None and app.stopped_by != "quit":
        study = app.study
        if study is not None:
            _say(f"{PROG}: stopped by {app.stopped_by}; the session is saved in {study.path} (a demonstration in "
                 f"progress is kept as abandoned). Resume it with: {PROG} study --resume "
                 f"{study.session.session_id} --data-dir {study.store.data_dir}", sys.stderr)
        # Ended by a signal: the session is saved, its lock released, the terminal restored. Leave now:
        # the interpreter's clean-up of a session's worth of objects takes another 0.3-0.4 s, and a
        # learning thread still running would be waited for.
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(app.return_code or 1)
    if app.study is not None:
        _say(f"Session saved: {app.study.path}", sys.stdout)
    return 0


def _say(line: str, stream) -> None:
    try:
        print(line, file=stream, flush=True)
    except OSError:  # the terminal is gone (SIGHUP)
        pass


def _protocol(name_or_path: str):
    from bibr_tui.study.protocol import load_protocol

    return load_protocol(name_or_path)  # ProtocolError, ProtocolNotFound: BibrErrors, caught by main


def _check_worlds(protocol, motion: str | None) -> None:
    """Every map of the protocol under its motion model (``--motion`` overrides): a map too large for
    the pixel model is an error before the first screen."""
    from bibr_tui.world import maps
    from bibr_tui.world.motion import make_world

    for spec in protocol.games:
        try:
            make_world(maps.resolve_map(spec.map), motion or spec.settings.motion)
        except BibrError as exc:  # MapError, MapNotFound, MotionError
            raise UserError(f"game {spec.label!r}: {exc}") from None


def cmd_study(args: argparse.Namespace) -> int:
    if args.resume is not None and args.kiosk:
        raise UserError("--kiosk does not resume sessions: a researcher resumes one from a terminal, without --kiosk")
    if args.resume is not None:  # `--resume ""` too: refused as no session id, never a new session
        from bibr_tui.records.store import SessionStore, resolve_data_dir
        from bibr_tui.study.run import StudyRun

        store = SessionStore(resolve_data_dir(args.data_dir))
        try:
            study = StudyRun.resume(store, args.resume)  # ResumeError, SessionBusy: BibrErrors, caught by main
        except (FileNotFoundError, ValueError) as exc:  # the session file: not there, not a session's JSON
            raise UserError(str(exc)) from None
        config = _app_config(args, study.protocol, skip_welcome=True)
        config.resume = study
        return _run_app(config)
    protocol = _protocol(args.protocol)
    if args.condition and args.condition not in protocol.conditions:
        raise UserError(f"--condition {args.condition} does not fit protocol {protocol.name!r} "
                        f"(conditions: {', '.join(protocol.conditions)})")
    _check_worlds(protocol, args.motion)
    if args.participant is not None and not args.allow_repeat:
        _refuse_repeat(args, protocol)
    return _run_app(_app_config(args, protocol, skip_welcome=False))


def _refuse_repeat(args: argparse.Namespace, protocol) -> None:
    """``study --participant P`` of an id that has a session already: one line naming it and how to resume it
    (ParticipantHasSession, exit 2), before any screen; the app checks again when the session starts."""
    from bibr_tui.records.store import resolve_data_dir, validate_participant_id
    from bibr_tui.study.participants import check_new_session, is_study

    validate_participant_id(args.participant)  # BadId: a BibrError, caught by main
    if is_study(protocol.name):
        check_new_session(resolve_data_dir(args.data_dir), args.participant)


def cmd_protocols(args: argparse.Namespace) -> int:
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


def cmd_simulate(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from bibr_tui.errors import LockFailed, SaveFailed
    from bibr_tui.records.store import SessionStore, resolve_data_dir
    from bibr_tui.study.simulate import NoiseModel, simulate

    protocol = _protocol(args.protocol)
    _check_worlds(protocol, args.motion)
    noise = _simulate_noise(args, NoiseModel)
    store = SessionStore(resolve_data_dir(args.data_dir))
    with Progress(TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  transient=False, console=None) as bar:
        task = bar.add_task("participants", total=args.participants)
        try:
            paths = simulate(protocol, store, participants=args.participants, seed=args.seed, noise=noise,
                             jobs=args.jobs, tick_ms=args.tick_ms, motion=args.motion,
                             progress=lambda _p: bar.advance(task))
        except (SaveFailed, LockFailed, OSError) as exc:  # SaveFailed after its retries, or no data dir
            print(f"{PROG}: {exc}", file=sys.stderr)
            return 1
    print(f"{len(paths)} simulated session{'s' if len(paths) != 1 else ''} in {store.sessions_dir}")
    return 0


def _simulate_noise(args: argparse.Namespace, NoiseModel):
    """The participants of ``simulate``: the first version's noise model (``--model 1``) or a population
    of the second version's (``--model 2``: ``--params`` file, then the flags; a BibrError for a value out
    of range or a bad file)."""
    from bibr_tui.study import participant as pm

    if args.model == 1:
        v2_only = [n for n in pm.NAMES if n not in ("timing_sd_ms", "wrong_turn")
                   and getattr(args, n) is not None] + (["params"] if args.params else []) \
            + (["same_participants"] if args.same_participants else [])
        if v2_only:
            raise pm.ParticipantError(f"--{v2_only[0].replace('_', '-')} is a flag of --model 2")
        if args.noise == "none":
            from bibr_tui.study.headless import NO_NOISE
            return NO_NOISE
        return NoiseModel(timing_sd_ms=30.0 if args.timing_sd_ms is None else args.timing_sd_ms,
                          reaction_ms=args.reaction_ms, wrong_turn=0.02 if args.wrong_turn is None else args.wrong_turn,
                          bimanual_window_ms=args.bimanual_window_ms, bimanual_delay_ms=args.bimanual_delay_ms,
                          mirror_intrusion=args.mirror_intrusion)
    population = pm.load_params(args.params) if args.params else pm.Population()
    if args.noise == "none":
        return pm.Population.of({n: 0.0 for n in pm.NAMES}, {n: 0.0 for n in pm.NAMES})
    means = {n: getattr(args, n) for n in pm.NAMES if getattr(args, n) is not None}
    population = pm.Population.of(dict(population.means) | means, dict(population.spreads))
    return population.without_differences() if args.same_participants else population


def cmd_clean(args: argparse.Namespace) -> int:
    from bibr_tui.records.store import find_leftovers, resolve_data_dir

    data_dir = resolve_data_dir(args.data_dir)
    if not args.leftovers:
        raise UserError("say what to clean: --leftovers (temporary files of interrupted saves)")
    found = find_leftovers(data_dir)
    if not found:
        print(f"no leftovers in {data_dir}")
        return 0
    for lo in found:
        try:
            if not args.dry_run:
                lo.path.unlink()
        except OSError as exc:
            print(f"{PROG}: cannot remove {lo.path}: {exc.strerror or exc}", file=sys.stderr)
            continue
        print(("would remove " if args.dry_run else "removed ") + lo.describe())
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from bibr_tui import report
    from bibr_tui.records.store import find_leftovers, resolve_data_dir

    data_dirs = [resolve_data_dir(d) for d in (args.data_dir or [None])]
    for d in data_dirs:
        if not d.exists():
            print(f"{PROG}: no data dir {d} (nothing read from it)", file=sys.stderr)
    if args.format == "csv" and not args.paper:
        written = report.write_episode_csv(data_dirs, sys.stdout, include_simulated=args.include_simulated)
        unreadable, sources = written.unreadable, written.sources
    else:
        built = report.build_from_dirs(data_dirs, include_simulated=args.include_simulated, motion=args.motion)
        unreadable, sources = built.unreadable, built.sources
        if args.format == "json":
            print(report.to_json(built))
        elif args.format == "csv":
            sys.stdout.write(report.paper_csv(built))
        else:
            report.print_text(built, paper=args.paper)
    for sid, paths in sources.duplicates:
        print(terminal_safe(f"{PROG}: duplicate: session {sid} is identical in {', '.join(paths)}; counted once, "
                            f"from {paths[0]}"), file=sys.stderr)
    for path, why in unreadable:
        print(f"{PROG}: skipped {terminal_safe(path)}: {terminal_safe(why)}", file=sys.stderr)
    for data_dir in data_dirs:
        leftovers = find_leftovers(data_dir)
        for lo in leftovers:
            print(f"{PROG}: leftover of an interrupted save (never read): {terminal_safe(lo.describe())}",
                  file=sys.stderr)
        if leftovers:
            print(f"{PROG}: remove leftovers with: {PROG} clean --leftovers --data-dir {data_dir}", file=sys.stderr)
    return 0


def cmd_sessions(args: argparse.Namespace) -> int:
    """The sessions of the data dir (bibr_tui/study/session_list.py); a bad file is named and skipped."""
    from bibr_tui.records.store import resolve_data_dir
    from bibr_tui.safe_io import terminal_safe
    from bibr_tui.study import session_list

    data_dir = resolve_data_dir(args.data_dir)
    if not data_dir.is_dir():
        raise UserError(f"no data dir {data_dir}")
    rows, skipped = session_list.list_sessions(data_dir)
    if args.format == "json":
        print(session_list.format_json(rows, skipped, data_dir))
    elif args.format == "csv":
        sys.stdout.write(session_list.format_csv(rows))
    else:
        sys.stdout.write(session_list.format_text(rows, data_dir))
    for path, why in skipped:
        print(f"{PROG}: skipped {terminal_safe(path)}: {terminal_safe(why)}", file=sys.stderr)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """The second participant model's population parameters from recorded key logs (docs/simulation.md)."""
    from bibr_tui.records.store import atomic_write_text, resolve_data_dir
    from bibr_tui.study.calibrate import calibrate_dirs, report_lines

    dirs = [resolve_data_dir(d) for d in (args.data_dir or [None])]
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not args.force:
        raise UserError(f"{out} exists; use --force to replace it")
    cal = calibrate_dirs(dirs, seed=args.seed, bootstrap=args.bootstrap,
                         on_skip=lambda path, why: print(f"{path}: {why}; skipped", file=sys.stderr))
    print("\n".join(report_lines(cal)))
    if out is not None:
        source = f"bibr-tui calibrate on {cal.sessions} session(s) of {', '.join(str(d) for d in dirs)}"
        atomic_write_text(out, cal.params_text(source), mode=0o644)
        print(f"written {out} (bibr-tui simulate --model 2 --params {out})")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from bibr_tui.export.command import run

    return run(args)


def cmd_play(args: argparse.Namespace) -> int:
    from bibr_tui.study.protocol import play
    from bibr_tui.world import maps

    try:
        world = maps.resolve_map(args.map)
    except maps.MapError as exc:  # MapNotFound: a BibrError, caught by main
        raise UserError(f"the map is not valid:\n{exc}") from None
    method = args.method or args.condition or "bibr"
    map_ref = args.map if args.map in maps.bundled_map_paths() else str(Path(args.map).resolve())
    args.condition = method
    protocol = play(map_ref, method, label=world.name, demos_per_round=args.demos_per_round,
                    max_rounds=args.max_rounds)
    _check_worlds(protocol, args.motion)
    config = _app_config(args, protocol, skip_welcome=True)
    config.autoplay = args.autoplay
    config.exit_after = args.exit_after
    return _run_app(config)


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a port number (0-65535; 0: any free port)")
    return v


def cmd_serve(args: argparse.Namespace) -> int:
    """The study in a browser (bibr_tui/serve.py, docs/serve.md): checks first, then serve until Ctrl+C."""
    try:
        from bibr_tui import serve
    except ModuleNotFoundError as exc:
        raise UserError(f"'serve' needs the web extra ({exc.name} is not installed): "
                        "python -m pip install 'bibr-tui[web]'") from None
    from bibr_tui.records.store import SessionStore, resolve_data_dir

    protocol = _protocol(args.protocol)
    if args.condition and args.condition not in protocol.conditions:
        raise UserError(f"--condition {args.condition} does not fit protocol {protocol.name!r} "
                        f"(conditions: {', '.join(protocol.conditions)})")
    _check_worlds(protocol, args.motion)
    if args.theme:
        from textual.theme import BUILTIN_THEMES

        if args.theme not in BUILTIN_THEMES:
            raise UserError(f"unknown theme {args.theme!r} (known: {', '.join(sorted(BUILTIN_THEMES))})")
    data_dir = resolve_data_dir(args.data_dir)
    try:
        SessionStore(data_dir).ensure()
    except OSError as exc:
        raise UserError(f"cannot use data dir {data_dir}: {exc.strerror or exc}") from None
    args.data_dir = str(data_dir)
    return serve.run(args)  # ServeError: a BibrError, caught by main


def _episode(text: str) -> int | str:
    """``--episode``: a number from 1, or ``rollout``."""
    return text if text == "rollout" else _positive(int)(text)


def cmd_replay(args: argparse.Namespace) -> int:
    """A recorded episode drawn again (bibr_tui/ui/screens/replay.py, docs/replay.md); only reads."""
    from bibr_tui.ui.screens.replay import check_selection, load_session

    record, _path = load_session(args.session, args.data_dir)  # ReplayError: a BibrError, caught by main
    check_selection(record, args.game, args.round, args.episode)
    if args.theme:
        from textual.theme import BUILTIN_THEMES

        if args.theme not in BUILTIN_THEMES:
            raise UserError(f"unknown theme {args.theme!r} (known: {', '.join(sorted(BUILTIN_THEMES))})")
    from bibr_tui.ui.replay_app import ReplayApp

    ReplayApp(record, game=args.game, round=args.round, episode=args.episode, theme=args.theme).run()
    return 0


def _add_maps_parser(sub) -> None:
    """The sub-command ``maps`` and ``maps check``."""
    p_maps = sub.add_parser("maps", help="list the bundled maps, or check map files",
                            description="List the bundled maps, or check map files (format: maps/README.md).")
    maps_sub = p_maps.add_subparsers(dest="maps_cmd", metavar="check")
    p_check = maps_sub.add_parser("check", help="validate map files",
                                  description="Validate map files. Prints PATH:LINE:COL: message per problem; "
                                              "exit 0 if all are valid, 2 otherwise.")
    p_check.add_argument("paths", nargs="+", metavar="PATH")
    p_maps.set_defaults(func=cmd_maps)


def _add_study_parser(sub) -> None:
    """The sub-command ``study``."""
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
    _add_session_flags(p_study)
    p_study.set_defaults(func=cmd_study)


def _add_play_parser(sub) -> None:
    """The sub-command ``play``."""
    p_play = sub.add_parser("play", help="play one game on any map, no survey",
                            description="Play one game on a bundled map or a map file; recorded with protocol 'play'.")
    p_play.add_argument("map", metavar="MAP", help="a bundled map name (see 'bibr-tui maps') or a map file")
    p_play.add_argument("--method", choices=("bibr", "joint"), help="BIBR (one block at a time, the default) or joint")
    p_play.add_argument("--autoplay", action="store_true",
                        help="the scripted demonstrator plays through the real UI at the real tick (a demo for "
                             "lab screens, the load of the benchmarks); cards turn by themselves")
    p_play.add_argument("--exit-after", action="store_true", help="leave when the game is over (for scripts)")
    p_play.add_argument("--demos-per-round", type=_positive(int), default=5, metavar="N",
                        help="demonstrations per round (default 5, as in the paper)")
    p_play.add_argument("--max-rounds", type=_positive(int), default=5, metavar="K",
                        help="rounds at most (default 5)")
    _add_session_flags(p_play)
    p_play.set_defaults(func=cmd_play)


def _add_protocols_parser(sub) -> None:
    """The sub-command ``protocols`` and ``protocols check``."""
    p_prot = sub.add_parser("protocols", help="list the bundled protocols, or check protocol files",
                            description="List the bundled protocols, or check protocol files (docs/protocols.md).")
    prot_sub = p_prot.add_subparsers(dest="protocols_cmd", metavar="check")
    p_pc = prot_sub.add_parser("check", help="validate protocol files (PATH:LINE: message; exit 2 if any)")
    p_pc.add_argument("paths", nargs="+", metavar="PATH")
    p_prot.set_defaults(func=cmd_protocols)


def _add_simulate_parser(sub) -> None:
    """The sub-command ``simulate``."""
    p_sim = sub.add_parser("simulate", help="run simulated participants headless",
                           description="Simulated participants (the scripted demonstrator with the noise model of "
                                       "docs/simulation.md) run a protocol and record session files "
                                       "(simulated: true, ids sim-SEED-N).")
    p_sim.add_argument("--participants", type=_positive(int), required=True, metavar="N")
    p_sim.add_argument("--seed", type=int, required=True, metavar="S")
    p_sim.add_argument("--protocol", default="factorial", metavar="NAME|PATH")
    p_sim.add_argument("--data-dir", metavar="DIR")
    p_sim.add_argument("--jobs", type=_positive(int), default=1, metavar="J", help="parallel processes (default 1)")
    p_sim.add_argument("--tick-ms", type=_tick_ms, default=None, metavar="MS",
                       help="milliseconds per tick (default: the motion model's, 20 for pixels, 100 for cells)")
    p_sim.add_argument("--motion", choices=_MOTION_NAMES, default=None,
                       help="motion model of every game (default: the protocol's, pixels)")
    p_sim.add_argument("--noise", choices=("model", "none"), default="model",
                       help="model: the participant model of docs/simulation.md (its flags below); none: the "
                            "scripted optimum, every key on time")
    p_sim.add_argument("--model", type=int, choices=(1, 2), default=1,
                       help="the participant model: 1 (the first version, the default) or 2 (divided attention, "
                            "human timing, varied routes, participants that differ; docs/simulation.md)")
    p_sim.add_argument("--timing-sd-ms", type=float, default=None, metavar="MS",
                       help="spread (SD) of a planned turn's key press around its moment, in ms (default 30; "
                            "model 2: one-handed, the population's mean)")
    p_sim.add_argument("--reaction-ms", type=float, default=250.0, metavar="MS",
                       help="mean delay of an unplanned correction (after a bump or a missed turn), in ms "
                            "(default 250)")
    p_sim.add_argument("--wrong-turn", type=float, default=None, metavar="P",
                       help="probability that a planned turn starts with a wrong key (default 0.02)")
    p_sim.add_argument("--bimanual-window-ms", type=float, default=100.0, metavar="MS",
                       help="joint play: two presses closer than this are one two-handed act (default 100)")
    p_sim.add_argument("--bimanual-delay-ms", type=float, default=150.0, metavar="MS",
                       help="joint play: mean extra delay of the later of two different (not mirror-image) "
                            "presses (default 150)")
    p_sim.add_argument("--mirror-intrusion", type=float, default=0.1, metavar="P",
                       help="joint play: probability that the later of two different presses first copies the "
                            "other hand's mirror image (default 0.1)")
    _add_model2_flags(p_sim)
    p_sim.set_defaults(func=cmd_simulate)


def _add_model2_flags(p_sim) -> None:
    """``simulate``'s flags of the second participant model: one per parameter (the population's mean),
    a params file, and participants that do not differ."""
    from bibr_tui.study.participant import SPECS

    g = p_sim.add_argument_group("model 2 (docs/simulation.md; each flag sets the population's mean)")
    g.add_argument("--params", metavar="FILE", help="population means and spreads from a params file (TOML, "
                                                    "as bibr-tui calibrate writes it); flags override it")
    g.add_argument("--same-participants", action="store_true",
                   help="every participant has the population's means (no differences between participants)")
    for name, spec in SPECS.items():
        if name in ("timing_sd_ms", "wrong_turn"):
            continue
        g.add_argument("--" + name.replace("_", "-"), type=float, default=None, dest=name,
                       metavar=spec.unit.upper().replace(" ", "_") or "X",
                       help=f"{spec.help} (default {spec.mean:g}; off: 0)")


def _add_report_parser(sub) -> None:
    """The sub-command ``report``."""
    p_rep = sub.add_parser("report", help="the paper's tables and figures from the session files",
                           description="Table I and Fig. 3-7 of the paper from every session file of the data "
                                       "dir(s), read one file at a time (definitions: docs/report.md).")
    p_rep.add_argument("--data-dir", metavar="DIR", action="append",
                       help="a data dir to read (default: $BIBR_TUI_DATA_DIR, else the platform's); give it more "
                            "than once for several (a lab's laptops): a session found in several is counted once "
                            "if the copies are identical, and skipped, every copy named, if they differ")
    p_rep.add_argument("--include-simulated", action="store_true", help="also use simulated sessions")
    p_rep.add_argument("--format", choices=("text", "csv", "json"), default="text",
                       help="text: rich tables and heat maps (default); csv: one row per episode (with --paper: "
                            "one row per figure); json: every figure, the paper's beside them, and 'sources' (the "
                            "data dirs, duplicates, conflicts, skipped files)")
    p_rep.add_argument("--motion", choices=_MOTION_NAMES, default="pixels",
                       help="report the sessions of this motion model (default pixels; sessions recorded before "
                            "motion models, schema 1, are cells); CSV has every session, with a motion column")
    p_rep.add_argument("--paper", action="store_true",
                       help="every figure the paper publishes beside the same figure from the data dir, with n, "
                            "the paper's ± and whether the BIBR-vs-joint direction agrees (text; with --format csv "
                            "one row per figure; JSON always has it under 'paper')")
    p_rep.set_defaults(func=cmd_report)


def _add_calibrate_parser(sub) -> None:
    """The sub-command ``calibrate``."""
    p = sub.add_parser("calibrate", help="estimate the simulated participant's parameters from key logs",
                       description="Estimate the second participant model's population parameters (docs/"
                                   "simulation.md) from the key logs of recorded sessions, people's or "
                                   "simulated, each with a 90 %% interval; write them as a params file for "
                                   "bibr-tui simulate --model 2 --params.")
    p.add_argument("--data-dir", action="append", metavar="DIR", help="a data dir (more than once: several)")
    p.add_argument("--out", metavar="FILE", help="write the estimates as a params file (TOML)")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the bootstrap (default 0)")
    p.add_argument("--bootstrap", type=_positive(int), default=200, metavar="B",
                   help="bootstrap resamples of the participants for the intervals (default 200)")
    p.set_defaults(func=cmd_calibrate)


def _add_export_parser(sub) -> None:
    """The sub-command ``export`` (bibr_tui/export/command.py)."""
    from bibr_tui.export.command import add_export_parser

    add_export_parser(sub).set_defaults(func=cmd_export)


def _add_sessions_parser(sub) -> None:
    """The sub-command ``sessions``."""
    p_ses = sub.add_parser("sessions", help="list the sessions of the data dir, to find the one to resume",
                           description="List the sessions of the data dir, the latest save last: participant, "
                                       "protocol, condition, where each stands (game, round, demonstration; "
                                       "survey; finished), its last save, whether a bibr-tui has it open "
                                       "elsewhere, simulated or not. A file that cannot be read is named on "
                                       "stderr and skipped. Only reads.")
    p_ses.add_argument("--data-dir", metavar="DIR", help="where sessions are stored (default: $BIBR_TUI_DATA_DIR "
                                                         "or the user data folder)")
    p_ses.add_argument("--format", choices=("text", "csv", "json"), default="text",
                       help="text: two lines per session (default); csv: one row per session; json: the sessions "
                            "and the skipped files")
    p_ses.set_defaults(func=cmd_sessions)


def _add_clean_parser(sub) -> None:
    """The sub-command ``clean``."""
    p_clean = sub.add_parser("clean", help="remove leftovers of interrupted saves from the data dir",
                             description="Temporary files (.<session>.json.<random>.tmp) left in the data dir "
                                         "when a save was interrupted (kill -9, power cut) are never read as "
                                         "sessions and never removed automatically; this removes them. "
                                         "Session files are never touched.")
    p_clean.add_argument("--leftovers", action="store_true", help="remove the temporary files of interrupted saves")
    p_clean.add_argument("--dry-run", action="store_true", help="only list what would be removed")
    p_clean.add_argument("--data-dir", metavar="DIR")
    p_clean.set_defaults(func=cmd_clean)


def _add_serve_parser(sub) -> None:
    """The sub-command ``serve``."""
    p_serve = sub.add_parser("serve", help="the study in a web browser, one session per tab (extra: web)",
                             description="Serve the study to web browsers (textual-serve; needs the 'web' "
                                         "extra): every browser tab runs its own kiosk session (no data path, "
                                         "no other sessions, no resume), all saved in one data dir. Listens on "
                                         "loopback only by default; see docs/serve.md for safe remote access "
                                         "(an SSH tunnel, or a reverse proxy with authentication).")
    p_serve.add_argument("--host", default="127.0.0.1",
                         help="address to listen on (default 127.0.0.1: this machine only; any other prints a "
                              "warning)")
    p_serve.add_argument("--port", type=_port, default=8000, help="TCP port (default 8000; 0: any free port)")
    p_serve.add_argument("--protocol", default="factorial", metavar="NAME|PATH",
                         help="the protocol of every session (default: factorial)")
    p_serve.add_argument("--condition", choices=("bibr", "joint"),
                         help="force the method of every session instead of drawing it per participant")
    _add_game_flags(p_serve)
    p_serve.add_argument("--data-dir", metavar="DIR", help="where every session is stored (default: "
                                                           "$BIBR_TUI_DATA_DIR or the user data folder)")
    p_serve.add_argument("--theme", metavar="NAME", help="Textual theme of every session")
    p_serve.add_argument("--max-sessions", type=_positive(int), metavar="N",
                         help="sessions at once, over which the page says the study is full (default: 2 per CPU "
                              "core, measured to keep every participant's tick as good as one alone's; "
                              "docs/serve.md)")
    p_serve.add_argument("--allow-origin", action="append", metavar="ORIGIN",
                         help="also accept the websocket of a page at ORIGIN (scheme://host[:port], e.g. a reverse "
                              "proxy's https://study.example.org); repeatable. By default only this server's own "
                              "page may open a session")
    p_serve.add_argument("--max-app-memory", type=_positive(int), metavar="MB",
                         help="memory (address space) of each session's app process (default 1536, at least "
                              "768; an app peaks at about 550)")
    p_serve.set_defaults(func=cmd_serve)


def _add_replay_parser(sub) -> None:
    """The sub-command ``replay``."""
    p_replay = sub.add_parser("replay", help="watch a recorded demonstration or rollout again",
                              description="Draw a recorded episode of a session again, in the game's maze, at "
                                          "its recorded speed: pause, step tick by tick, x0.25-x4, the counters "
                                          "and trails at every tick (docs/replay.md). Without --game, --round "
                                          "and --episode, a list of the session's episodes to choose from. "
                                          "Only reads the session file.")
    p_replay.add_argument("session", metavar="SESSION",
                          help="a session id of the data dir (or the start of one), or the path of a session file")
    p_replay.add_argument("--game", type=_positive(int), metavar="G", help="the game, 1-based in the order played")
    p_replay.add_argument("--round", type=_positive(int), metavar="R", help="the round of that game")
    p_replay.add_argument("--episode", type=_episode, metavar="E",
                          help="the round's episode: its demonstrations 1..n in the order recorded (also "
                               "abandoned and timed-out ones), then the rollout n+1 (or 'rollout')")
    p_replay.add_argument("--data-dir", metavar="DIR", help="where sessions are stored (default: "
                                                            "$BIBR_TUI_DATA_DIR or the user data folder)")
    p_replay.add_argument("--theme", metavar="NAME",
                          help="Textual theme, e.g. ansi-dark for the terminal's 16 colours")
    p_replay.set_defaults(func=cmd_replay)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        epilog="Without a COMMAND, bibr-tui runs 'study' (the flags of 'bibr-tui study --help' apply).",
        description="Teach two agents a bilateral GridWorld task by demonstration: jointly (both "
                    "hands) or by Bilateral Iterated Best Response (one agent at a time).",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_maps_parser(sub)
    _add_study_parser(sub)
    _add_play_parser(sub)
    _add_protocols_parser(sub)
    _add_simulate_parser(sub)
    _add_calibrate_parser(sub)
    _add_report_parser(sub)
    _add_export_parser(sub)
    _add_clean_parser(sub)
    _add_serve_parser(sub)
    _add_replay_parser(sub)
    _add_sessions_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(argv if argv is not None else sys.argv[1:])
    commands = {"maps", "study", "play", "protocols", "simulate", "calibrate", "report", "clean", "serve", "export",
                "replay",
                "sessions"}
    if not argv or (argv[0] not in commands and argv[0] not in ("-h", "--help", "--version")):
        # `bibr-tui [study flags]` runs a study session with the default protocol.
        argv = ["study", *argv]
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except BibrError as exc:  # every error a person can act on: one line, its exit code, no traceback
        # a path or an id from a file in the message never drives the terminal (each line made safe)
        print(f"{PROG}: error: " + "\n".join(map(terminal_safe, str(exc).split("\n"))), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader of stdout left (`bibr-tui maps | head`): no traceback; stdout is pointed at
        # /dev/null so that the interpreter's final flush does not fail again (Python's signal docs)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a pipe's writer ended by it
