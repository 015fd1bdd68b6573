"""The error family (bibr_tui/errors.py): every error a person can act on is a BibrError defined there,
derives from no built-in exception but through BibrError, and says its exit code."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import bibr_tui
from bibr_tui import errors
from bibr_tui.errors import BibrError, LockFailed, ParticipantHasSession, SessionTooLarge, TooLarge


def _import_the_package() -> None:
    """Every module of bibr_tui (but ``__main__``, which runs the command), so that every subclass is seen."""
    for info in pkgutil.walk_packages(bibr_tui.__path__, "bibr_tui."):
        if info.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(info.name)
        except BibrError:  # an optional extra that is not installed (bibr_tui.env says so with a BibrError)
            continue


def _family() -> list[type[BibrError]]:
    _import_the_package()
    seen: list[type[BibrError]] = []
    todo = [BibrError]
    while todo:
        for sub in todo.pop().__subclasses__():
            if sub not in seen:
                seen.append(sub)
                todo.append(sub)
    return seen


def test_the_family_is_all_there_is_more_than_a_handful_of():
    names = {c.__name__ for c in _family()}
    assert {"MapError", "SessionBusy", "LockFailed", "SessionExists", "ResumeError", "UserError",
            "SessionTooLarge", "ParticipantHasSession"} <= names
    assert len(names) >= 30


def _faults(cls: type[BibrError]) -> list[str]:
    faults = []
    if cls.__module__ != "bibr_tui.errors":
        faults.append(f"{cls.__name__} is defined in {cls.__module__}, not errors.py")
    built_in = [b.__name__ for b in cls.__mro__ if b.__module__ == "builtins" and b not in (Exception, BaseException,
                                                                                            object)]
    if built_in:
        faults.append(f"{cls.__name__} also derives from {built_in}")
    if "exit_code" not in vars(cls):
        faults.append(f"{cls.__name__} does not say its exit code")
    elif cls.exit_code not in (1, 2):
        faults.append(f"{cls.__name__}'s exit code is {cls.exit_code!r}, not 1 or 2")
    return faults


def test_every_bibr_error_is_defined_in_errors_with_no_built_in_base_and_its_exit_code():
    """One test over the whole family (the package imported when it runs, not when every xdist worker
    collects this module: a parametrize over it imported aiohttp, textual and gymnasium in each)."""
    faults = [fault for cls in _family() for fault in _faults(cls)]
    assert faults == []


class _Probe(Exception):
    """A stand-in base for the broken classes below (a subclass of BibrError here would join the family)."""


@pytest.mark.parametrize("bases, attrs, says", [
    ((_Probe,), {"exit_code": 2, "__module__": "bibr_tui.cli"}, "not errors.py"),
    ((_Probe, ValueError), {"exit_code": 2, "__module__": "bibr_tui.errors"}, "derives from ['ValueError']"),
    ((_Probe,), {"__module__": "bibr_tui.errors"}, "does not say its exit code"),
    ((_Probe,), {"exit_code": 3, "__module__": "bibr_tui.errors"}, "not 1 or 2"),
])
def test_each_rule_of_the_family_names_a_class_that_breaks_it(bases, attrs, says):
    bad = type("Broken", bases, attrs)
    (fault,) = _faults(bad)
    assert fault.startswith("Broken") and says in fault


def test_the_built_in_handlers_catch_none_of_the_family():
    lock = LockFailed("cannot open session s: its lock file is a symbolic link", OSError(40, "Too many levels"))
    for exc in (lock, SessionTooLarge(Path("s.json"), 2**27, 2**26)):
        with pytest.raises(BibrError):
            try:
                raise exc
            except (OSError, ValueError, RuntimeError, FileNotFoundError, FileExistsError):
                pytest.fail(f"{type(exc).__name__} was caught as a built-in")


def test_the_errors_keep_what_their_handlers_read():
    lock = LockFailed("cannot open session s: its lock file x is a symbolic link; nothing was written",
                      OSError(40, "Too many levels of symbolic links", "x"))
    assert (lock.errno, lock.strerror, lock.filename) == (40, "Too many levels of symbolic links", "x")
    assert str(lock) == "cannot open session s: its lock file x is a symbolic link; nothing was written"
    assert lock.exit_code == 1
    big = SessionTooLarge(Path("d/s.json"), 2**26 + 1, 2**26)
    assert isinstance(big, TooLarge) and (big.size, big.limit, big.path) == (2**26 + 1, 2**26, Path("d/s.json"))
    assert str(big) == "d/s.json: larger than 64 MiB; not loaded"
    assert str(TooLarge(10, 1000)) == "10 bytes, over the 1,000 bytes limit"

    class Prior:
        def __init__(self, resumable: bool):
            self.resumable = resumable

    first, second, third = Prior(True), Prior(True), Prior(False)
    has = ParticipantHasSession("participant p has a session already", participant_id="p",
                                prior=[first, second, third], data_dir=Path("d"))
    assert has.resumable is second and has.exit_code == 2 and has.data_dir == Path("d")


def test_errors_imports_nothing_of_the_project():
    tree = ast.parse(Path(errors.__file__).read_text(encoding="utf-8"))
    relative = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level]
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert relative == [] and [m for m in imported if m.split(".")[0] == "bibr_tui"] == []
