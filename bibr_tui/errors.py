"""One family for the errors a person can act on, all of it here.

Every error that the command line or the app shows as a one-line message is a :class:`BibrError`: the
message is its ``str()``, the exit code its ``exit_code`` (2 for bad input, the convention of argparse;
1 for a state of the world such as a busy session). Both front ends catch ``BibrError`` once and print
``error: <message>``; anything else is a bug and keeps its traceback.

The classes derive from :class:`BibrError` alone, never also from a built-in (``ValueError``,
``OSError``, …): an ``except OSError`` catches what the operating system said, never one of these, and
code that must handle both names both (``except (OSError, LockFailed)``). Each class says its exit code.

This module imports nothing of the project, so every layer may import it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any


class BibrError(Exception):
    """An error with a one-line message for a person, and the exit code of the command that hit it."""

    exit_code: int = 2

    def __init__(self, message: str = "", *, exit_code: int | None = None) -> None:
        super().__init__(message)
        if exit_code is not None:
            self.exit_code = exit_code

    @property
    def message(self) -> str:
        return str(self)


# --- bounded reads (bibr_tui.safe_io) -------------------------------------------------------------------


class UnsafeInput(BibrError):
    """A file or a text outside the bounds of :mod:`bibr_tui.safe_io`; the message says which, in one line."""

    exit_code = 2


class NotRegularFile(UnsafeInput):
    """Not a regular file: a FIFO, a device, a socket or a directory."""

    exit_code = 2


class TooLarge(UnsafeInput):
    """A file over its reader's size limit (refused from its size, before it is read)."""

    exit_code = 2

    def __init__(self, size: int, limit: int) -> None:
        super().__init__(f"{size} bytes, over the {size_words(limit)} limit")
        self.size = size
        self.limit = limit


def size_words(n: int) -> str:
    """A size limit in words: ``64 MiB`` for whole MiB, else ``1,000 bytes``."""
    return f"{n // 2**20} MiB" if n >= 2**20 and n % 2**20 == 0 else f"{n:,} bytes"


# --- the world (bibr_tui.world) -------------------------------------------------------------------------


class MapError(BibrError):
    """A map file that is not valid; carries every problem found (``PATH:LINE:COL: message`` each)."""

    exit_code = 2

    def __init__(self, problems: Sequence[object]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in problems))


class MapNotFound(BibrError):
    """No bundled map and no file of that name."""

    exit_code = 2


class MotionError(BibrError):
    """An unknown motion model, or a map it cannot take."""

    exit_code = 2


# --- learning (bibr_tui.learning) -----------------------------------------------------------------------


class NoBestResponse(BibrError):
    """The demonstrated agent(s) cannot reach their goals against the other's policy (a state of the game,
    not bad input)."""

    exit_code = 1


# --- the session record (bibr_tui.records) ---------------------------------------------------------------


class SessionBusy(BibrError):
    """Another process holds the session (a state, not bad input: exit 1)."""

    exit_code = 1


class BadId(BibrError):
    """A participant or session id that is not one (it would not be a plain file name)."""

    exit_code = 2


class BadRecord(BibrError):
    """A session file that cannot be read as a session record; the message names the file."""

    exit_code = 2


class SessionTooLarge(TooLarge):
    """A session file over its size limit (``MAX_SESSION_BYTES``): refused, not loaded."""

    exit_code = 2

    def __init__(self, path: Path, size: int, limit: int):
        super().__init__(size, limit)
        self.args = (f"{path}: larger than {limit // 2**20} MiB; not loaded",)
        self.path = path


class LockFailed(BibrError):
    """The session's lock file cannot be opened: a read-only disk, no permission, a symbolic link
    where the lock should be (never followed). A state of the data dir (exit 1); it carries the cause's
    ``errno``/``strerror``/``filename``, and the savers catch it beside ``OSError`` so that a failed first
    save still reaches the save dialog."""

    exit_code = 1

    def __init__(self, message: str, cause: OSError) -> None:
        super().__init__(message)
        self.errno, self.strerror, self.filename = cause.errno, cause.strerror, cause.filename


# --- the study (bibr_tui.study) -------------------------------------------------------------------------


class FileLineError(BibrError):
    """A file that is not valid, named where: ``PATH:LINE: message`` (``path``, ``line``, ``detail``)."""

    exit_code = 2

    def __init__(self, path: str, line: int, message: str):
        self.path, self.line, self.detail = path, line, message
        super().__init__(f"{path}:{line}: {message}")


class ProtocolError(FileLineError):
    """A protocol file that is not valid: ``PATH:LINE: message``."""

    exit_code = 2


class ProtocolNotFound(BibrError):
    """No bundled protocol and no file of that name."""

    exit_code = 2


class ConditionError(BibrError):
    """A forced condition (``--condition``) that the protocol does not have."""

    exit_code = 2


class AssignmentMismatch(BibrError):
    """The data dir's assignment state was kept for other conditions of the protocol (a state, exit 1)."""

    exit_code = 1


class AssignmentStateError(BibrError):
    """The data dir's assignment state cannot be read or is not one (a state a person must look at, exit 1)."""

    exit_code = 1


class ParticipantHasSession(BibrError):
    """A participant id that has a session already (bad input for a new session: exit 2). ``prior``: the
    participant's earlier sessions (``bibr_tui.study.participants.PriorSession``), oldest first."""

    exit_code = 2

    def __init__(self, message: str, *, participant_id: str, prior: Sequence[Any], data_dir: Path):
        super().__init__(message)
        self.participant_id = participant_id
        self.prior = list(prior)
        self.data_dir = Path(data_dir)

    @property
    def resumable(self) -> Any:
        """The latest unfinished session of the participant that can be resumed, if there is one."""
        return next((p for p in reversed(self.prior) if p.resumable), None)


class ParticipantBusy(SessionBusy):
    """Another process is starting a session for the same participant id right now (exit 1)."""

    exit_code = 1


class SessionExists(BibrError):
    """A new session's id is taken in the data dir (a session file is never overwritten)."""

    exit_code = 2


class BadTick(BibrError):
    """A tick period the event loop cannot hold (``--tick-ms``)."""

    exit_code = 2


class ResumeError(BibrError):
    """A recorded session or game cannot be resumed or rebuilt exactly (e.g. another scikit-learn version)."""

    exit_code = 2


class NoiseError(BibrError):
    """A noise model's parameter out of its range (``bibr-tui simulate`` flags)."""

    exit_code = 2


class ParticipantError(BibrError):
    """A simulated participant's parameter out of its range, unknown or of the wrong type."""

    exit_code = 2


class ParamsFileError(ParticipantError, FileLineError):
    """A params file that is not valid: ``PATH:LINE: message``."""

    exit_code = 2


class SaveFailed(BibrError):
    """A simulated session could not be saved after every retry."""

    exit_code = 1


class ReaderDied(BibrError):
    """A worker process reading session files died (``report --jobs``: the out-of-memory killer, a signal)."""

    exit_code = 1


class CalibrationError(BibrError):
    """Nothing to calibrate from (a data dir with no usable sessions)."""

    exit_code = 2


# --- the exports, the replay, the front ends --------------------------------------------------------------


class MissingExtra(BibrError):
    """An optional dependency is not installed; the message names the pip command."""

    exit_code = 2


class ExportRefused(BibrError):
    """The export folder cannot be used as it is (exit 2)."""

    exit_code = 2


class ReplayError(BibrError):
    """A session or an episode that cannot be replayed: one line for the person, exit 2."""

    exit_code = 2


class ServeError(BibrError):
    """``bibr-tui serve`` cannot start (a port in use, an address that cannot be bound)."""

    exit_code = 2


class KeyMapError(BibrError):
    """An unknown keyboard layout or language name, or a key map that cannot steer both hands."""

    exit_code = 2


class UserError(BibrError):
    """A mistake of the person at the keyboard: one line, exit 2, no traceback."""

    exit_code = 2
