"""One family for the errors a person can act on.

Every error that the command line or the app shows as a one-line message derives from
:class:`BibrError`: the message is its ``str()``, the exit code its ``exit_code`` (2 for bad input,
the convention of argparse; 1 for a state of the world such as a busy session). Both front ends
catch ``BibrError`` once and print ``error: <message>``; anything else is a bug and keeps its
traceback. The subclasses keep the built-in base they had (``ValueError``, ``RuntimeError``, …)
so existing ``except ValueError`` code still works.

This module imports nothing of the project, so every layer may import it.
"""

from __future__ import annotations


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


class ReplayError(BibrError, ValueError):
    """A session or an episode that cannot be replayed: one line for the person, exit 2."""
