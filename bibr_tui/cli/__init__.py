"""The ``bibr-tui`` command: one module per sub-command (``add_parser`` and ``run`` each), what they share
in :mod:`bibr_tui.cli.common` (and :mod:`bibr_tui.cli.session` for ``study`` and ``play``).

Sub-commands import what they need when they run: ``--version`` and ``maps`` must not pay for
scikit-learn or Textual (each costs over a second to import).
"""

from __future__ import annotations

import gc
import importlib
import os
import sys
from collections.abc import Sequence

from bibr_tui import __version__

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (``--version`` imports nothing it need not)
if TYPE_CHECKING:
    from bibr_tui.cli.common import Parser

__all__ = ["PROG", "build_parser", "main"]
#: the program's name (:data:`bibr_tui.cli.common.PROG`, spelt here so that ``--version`` imports nothing)
PROG = "bibr-tui"

#: the sub-commands, in the order ``bibr-tui --help`` lists them; each is the module ``bibr_tui.cli.NAME``
COMMANDS = ("maps", "study", "play", "protocols", "simulate", "replicate", "power", "calibrate", "report", "export",
            "clean", "serve", "replay", "sessions", "sweep")


def build_parser(only: str | None = None) -> Parser:
    """The parser of every sub-command; ``only``: of that one alone (``bibr-tui NAME …`` parses the same
    with it, and does not import the other sub-commands' modules or what their flags need)."""
    from bibr_tui.cli.common import Parser

    parser = Parser(
        prog=PROG,
        epilog="Without a COMMAND, bibr-tui runs 'study' (the flags of 'bibr-tui study --help' apply).",
        description="Teach two agents a bilateral GridWorld task by demonstration: jointly (both "
                    "hands) or by Bilateral Iterated Best Response (one agent at a time).",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS if only is None else (only,):
        importlib.import_module(f"bibr_tui.cli.{name}").add_parser(sub)
    parser.commands = COMMANDS
    return parser


#: the sub-commands that run the app (:func:`main` pauses the garbage collector while they start it)
APP_COMMANDS = ("study", "play")
#: :func:`main` paused the cyclic garbage collector for the app's start-up (:func:`resume_collector`)
_collector_paused = False
#: :func:`resume_collector` froze what the start-up made (:func:`main` unfreezes it when the command ends)
_collector_frozen = False


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(argv if argv is not None else sys.argv[1:])
    if argv == ["--version"]:  # what argparse's version action prints, without building the parser
        print(f"{PROG} {__version__}")
        return 0
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        # a mistyped command is refused whatever follows it (`bibr-tui reprot --help` is not the study's help)
        return unknown_command(argv[0], COMMANDS)
    if not argv or (argv[0] not in COMMANDS and argv[0] not in ("-h", "--help", "--version")):
        # `bibr-tui [study flags]` runs a study session with the default protocol.
        argv = ["study", *argv]
    # study and play: no cyclic garbage collection while the app is imported and set up (the modules,
    # classes and settings made then live as long as the process, and a collection every 700 new objects
    # walked all of them: about a tenth of the start-up's CPU); on again as the app starts to run
    # (cli.session.run_app), with what was made until then out of its sight (resume_collector), and in
    # any case when the command ends
    global _collector_paused
    _collector_paused = argv[0] in APP_COMMANDS and gc.isenabled()
    if _collector_paused:
        gc.disable()
    try:
        return _run(argv)
    finally:
        _end_pause()


def resume_collector() -> None:
    """End :func:`main`'s pause of the garbage collector (nothing if it made none). What the set-up made
    (modules, classes, the app) is frozen first (:func:`gc.freeze`): left in the youngest generation, it
    made the app's first two collections walk all of it, about 100 ms of CPU before the first frame (issue
    27 item 4); frozen, no collection looks at it while the app runs. :func:`main` unfreezes it when the
    command ends."""
    global _collector_paused, _collector_frozen
    if _collector_paused:
        _collector_paused = False
        gc.freeze()
        _collector_frozen = True
        gc.enable()


def _end_pause() -> None:
    """The collector as :func:`main` found it: on again if the command ended before the app ran, and
    what :func:`resume_collector` froze back in the collector's sight (a caller of :func:`main` in the
    same process, the tests, keeps collecting it)."""
    global _collector_paused, _collector_frozen
    if _collector_frozen:
        _collector_frozen = False
        gc.unfreeze()
    if _collector_paused:
        _collector_paused = False
        gc.enable()


def _run(argv: list[str]) -> int:
    from bibr_tui.errors import BibrError
    from bibr_tui.safe_io import terminal_safe

    args = build_parser(argv[0] if argv[0] in COMMANDS else None).parse_args(argv)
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


def unknown_command(name: str, commands: Sequence[str]) -> int:
    """``bibr-tui NAME …`` where NAME is no command: one line with the commands (and the nearest), exit 2."""
    import difflib

    from bibr_tui.safe_io import terminal_safe

    near = difflib.get_close_matches(name, commands, n=1)
    hint = f" (did you mean {near[0]}?)" if near else ""
    print(f"{PROG}: error: unknown command {terminal_safe(name)!r}{hint}; the commands are: {', '.join(commands)} "
          f"(see {PROG} --help)", file=sys.stderr)
    return 2
