"""Reading session files: the one place that lists, size-checks, parses and validates them.

A *data dir* keeps its sessions as ``<data dir>/sessions/<session_id>.json`` (docs/data-format.md);
names starting with ``.`` (the temporary files of a save, locks, owner files) are never sessions.
Everything here only reads: nothing is ever written into a data dir, a file that cannot be used is
named with the reason and left as it is.

Several data dirs (a lab's laptops copied into one folder tree) are read as one set of sessions by
:func:`iter_session_sources`. A session id found in more than one of them is decided from the
listing (the file name carries the id) before any record is read:

- the copies are byte-identical (same SHA-256): a *duplicate*, used once, from the first data dir
  given; the other copies are named in ``duplicate_of``;
- they differ: a *conflict*. Every copy is skipped, each with a problem naming all the copies.
  Picking one would be a guess — a copy may be an earlier, shorter state of the same session (a
  laptop copied mid-study, or a session moved to another data dir after a failed save, see
  ``moves``), or two sessions may share an id by mistake — so the person who knows the machines
  decides (pass only the data dir that holds the copy to use).

One record is in memory at a time (with :func:`iter_prepared`'s worker processes, one in each); the
listing (paths only) and the set of session ids read so far are all that grows with the number of
sessions.

Every read is bounded (:mod:`bibr_tui.safe_io`): regular files only, at most
:data:`MAX_SESSION_BYTES`, nesting, integers and numbers bounded; and every record is checked by
:func:`check_record` against the types the readers index before any reader sees it, so a file that
is hand-edited, cut short or hostile is named with its first problem and skipped, never a crash.

Every record handed out is also in the current shape (:func:`upgrade`, the one place that knows
version 1), for the typed views of :mod:`bibr_tui.records.views`. Version 3 (games of 2-4 blocks,
``game.n_blocks``) needs no upgrade: a version-2 game is a version-3 game of two blocks, and every
reader takes a game's blocks from ``n_blocks`` (absent: 2); :func:`check_record` ties each per-block
list to it.

This module imports nothing of the project but the bounded reads and the motion models (for the
upgrade), so that both the writer (:mod:`bibr_tui.records.store`) and the readers (the report, the
export, replay) stand on it.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import hashlib
import json
import os
import re
import stat
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bibr_tui.errors import ReaderDied, SessionTooLarge, TooLarge, UnsafeInput

# the versions read, the size limit and the sessions folder (bibr_tui/records/__init__.py), named here too
from bibr_tui.records import MAX_SESSION_BYTES as MAX_SESSION_BYTES
from bibr_tui.records import READABLE_SCHEMA_VERSIONS as READABLE_SCHEMA_VERSIONS
from bibr_tui.records import SESSIONS_FOLDER as SESSIONS_FOLDER
from bibr_tui.safe_io import loads_json, read_regular
from bibr_tui.world.motion import get_motion

#: The first version whose games may have other than two blocks (``game.n_blocks``).
N_BLOCKS_VERSION = 3
#: The most blocks a game has (``bibr_tui.world.maps.MAX_BLOCKS``: maps letter them A-D; not imported, so
#: that this module stands on the bounded reads and the motion models alone; a test keeps the two equal).
MAX_BLOCKS = 4
#: How the problem of a file in conflict begins (:attr:`SessionSource.conflict`).
CONFLICT = "conflict: "


@dataclass(frozen=True)
class SessionSource:
    """One session file as read: ``record`` is the parsed, validated JSON, or None when ``problem``
    says why the file is not used (unreadable, too large, fails validation, or a conflict).
    ``duplicate_of``: the byte-identical copies of this file in other data dirs (not read again)."""

    path: Path
    data_dir: Path
    session_id: str
    record: dict | None
    problem: str | None
    duplicate_of: tuple[Path, ...] = ()

    def __post_init__(self) -> None:
        if (self.record is None) == (self.problem is None):
            raise ValueError("a session source has either a record or a problem")

    @property
    def skipped(self) -> tuple[str, str]:
        """``(path, problem)`` of a file that is not used (its record is None)."""
        return str(self.path), str(self.problem)

    @property
    def conflict(self) -> bool:
        """Skipped because another data dir holds a different file for the same session id."""
        return self.problem is not None and self.problem.startswith(CONFLICT)


def sessions_folder(data_dir: Path) -> Path:
    return Path(data_dir) / SESSIONS_FOLDER


def session_paths(data_dir: Path) -> list[Path]:
    """The candidate session files of a data dir (``*.json`` not starting with ``.``), sorted.
    Directories and other non-files named ``*.json`` are listed too, so that they are named."""
    folder = sessions_folder(data_dir)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if not p.name.startswith(".") and p.suffix == ".json")


def read_bounded(path: Path) -> bytes:
    """The bytes of a session file (:func:`bibr_tui.safe_io.read_regular`): :class:`SessionTooLarge`
    over :data:`MAX_SESSION_BYTES` (the one size check of every reader), refused from its size before
    any of it is read (or when it grew past the limit while being read);
    :class:`~bibr_tui.safe_io.NotRegularFile` for a FIFO, a device or a directory, never waited on."""
    try:
        return read_regular(path, MAX_SESSION_BYTES)
    except TooLarge as exc:
        raise SessionTooLarge(Path(path), exc.size, MAX_SESSION_BYTES) from None


def parse_record(data: bytes) -> Any:
    """The JSON of a session file within the bounds of :func:`bibr_tui.safe_io.loads_json` (nesting,
    integer digits, no NaN or Infinity): :class:`~bibr_tui.safe_io.UnsafeInput`,
    ``UnicodeDecodeError`` or ``json.JSONDecodeError`` otherwise."""
    return loads_json(data)


# --- the record's types: what every reader indexes (schema/session.schema.json, the full contract) ----------


class _Bad(Exception):
    """The first problem of a record (:func:`check_record`), already worded."""


def _show(v: Any) -> str:
    if isinstance(v, (dict, list)):
        return "an object" if isinstance(v, dict) else f"a list of {len(v)}"
    if v is None or isinstance(v, bool):
        return json.dumps(v)
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "…"


#: every whole number a reader takes fits a 64-bit integer (numpy, Parquet); a seed too
_INT64 = 2**63


def _is_int(v: Any) -> bool:
    return type(v) is int and -_INT64 <= v < _INT64  # not bool (a bool is an int to isinstance)


def _is_num(v: Any) -> bool:
    return type(v) is int or type(v) is float  # finite: loads_json refuses NaN and Infinity


def _is_str(v: Any) -> bool:
    return type(v) is str


def _is_bool(v: Any) -> bool:
    return type(v) is bool


def _one_of(*values: Any) -> Callable[[Any], bool]:
    """Equal to one of ``values`` and of its type (``True`` is not ``1``, nor ``1.0``; ``[True]`` is not ``[1]``)."""
    def same(v: Any, x: Any) -> bool:
        if type(v) is not type(x):
            return False
        return len(v) == len(x) and all(map(same, v, x)) if type(x) is list else v == x
    return lambda v: any(same(v, x) for x in values)


def _at_least(low: float, *, whole: bool = True, strict: bool = False) -> Callable[[Any], bool]:
    def test(v: Any) -> bool:
        return (_is_int(v) if whole else _is_num(v)) and (v > low if strict else v >= low)
    return test


def _optional(test: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda v: v is None or test(v)


def _list_of(test: Callable[[Any], bool], n: int | None = None) -> Callable[[Any], bool]:
    return lambda v: type(v) is list and (n is None or len(v) == n) and all(map(test, v))


_SESSION_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,119}")
_SHA256_RE = re.compile(r"[0-9a-f]{64}")
_NON_NEG_INT = _at_least(0)
_POS_INT = _at_least(1)
_NON_NEG = _at_least(0, whole=False)
_POSITIVE = _at_least(0, whole=False, strict=True)
_CELL = _list_of(_NON_NEG_INT, 2)
_STOP = _one_of("quit", "SIGTERM", "SIGHUP", "SIGINT", "exit", "crash")

#: key: (test, what it must be; "?" first: the key may be missing)
Spec = dict[str, tuple[Callable[[Any], bool], str]]
_SESSION: Spec = {
    "session_id": (lambda v: _is_str(v) and _SESSION_ID_RE.fullmatch(v) is not None,
                   "a session id (1-120 of A-Z a-z 0-9 _ -, starting with a letter or digit)"),
    "participant_id": (_is_str, "a string"),
    "simulated": (_is_bool, "true or false"),
    "protocol": (lambda v: _is_str(v) and v != "", "a protocol name"),
    "condition": (_one_of("bibr", "joint", "within"), "bibr, joint or within"),
    "seed": (_is_int, "?a whole number"),
    "app_version": (_is_str, "?a string"),
    "started_at": (_is_str, "?a time (a string)"),
    "finished_at": (_optional(_is_str), "a time (a string) or null"),
    "settings": (lambda v: type(v) is dict, "?an object"),
    "games": (lambda v: type(v) is list, "a list"),
    "survey": (lambda v: v is None or type(v) is dict, "?an object or null"),
    "stopped_by": (_optional(_STOP), "?null or how the session stopped"),
    "stops": (lambda v: type(v) is list, "?a list"),
    "moves": (lambda v: type(v) is list, "?a list"),
}
_SETTINGS: Spec = {
    "tick_ms": (_POSITIVE, "?a number > 0"),
    "demos_per_round": (_POS_INT, "?a whole number ≥ 1"),
    "max_rounds": (_POS_INT, "?a whole number ≥ 1"),
    "n_estimators": (_POS_INT, "?a whole number ≥ 1"),
    "stop_on_success": (_is_bool, "?true or false"),
    "aggregate_rounds": (_is_bool, "?true or false"),
    "time_limit_s": (_POSITIVE, "?a number > 0"),
    "horizon_per_free_cell": (_POS_INT, "?a whole number ≥ 1"),
    "motion": (_one_of("pixels", "cells"), "?pixels or cells"),
    "cell_px": (_POS_INT, "?a whole number ≥ 1"),
    "step_px": (_POS_INT, "?a whole number ≥ 1"),
    "block_px": (_POS_INT, "?a whole number ≥ 1"),
    "motion_forced": (_is_bool, "?true or false"),
    "bibr_first": (_one_of("left", "right", "random"), "?left, right or random"),
    "untrained": (_one_of("hold", "arbitrary"), "?hold or arbitrary"),
    "bump_count": (_one_of("tick", "hit"), "?tick or hit"),
    "horizon_rule": (_one_of("free_cells", "longest_demonstration"), "?free_cells or longest_demonstration"),
    "features": (_one_of("joint", "own"), "?joint or own"),
}
_MOTION: Spec = {
    "motion": (_one_of("pixels", "cells"), "pixels or cells"),
    "cell_px": (_POS_INT, "a whole number ≥ 1"),
    "step_px": (_POS_INT, "a whole number ≥ 1"),
    "block_px": (_POS_INT, "a whole number ≥ 1"),
    "position_axes": (_list_of(_is_str, 2), "?a pair of strings"),
}
_GAME: Spec = {
    "label": (lambda v: _is_str(v) and v != "", "a label"),
    "map": (lambda v: _is_str(v) and v != "", "a map name"),
    "map_sha256": (lambda v: _is_str(v) and _SHA256_RE.fullmatch(v) is not None, "a SHA-256 in hex"),
    "map_rows": (lambda v: type(v) is list and v != [] and all(map(_is_str, v)), "a list of the map's rows"),
    "method": (_one_of("bibr", "joint"), "bibr or joint"),
    "n_blocks": (_one_of(2), "?2 (a file of schema version 2 or older)"),
    "practice": (_is_bool, "true or false"),
    "status": (_one_of("in_progress", "succeeded", "rounds_exhausted", "abandoned"), "a game's status"),
    "rounds": (lambda v: type(v) is list, "a list"),
    "motion": (lambda v: type(v) is dict, "?an object"),
    "first_agent": (_one_of(0, 1), "?0 or 1"),
    "untrained": (_one_of("hold", "arbitrary"), "?hold or arbitrary"),
    "bump_count": (_one_of("tick", "hit"), "?tick or hit"),
    "horizon_rule": (_one_of("free_cells", "longest_demonstration"), "?free_cells or longest_demonstration"),
    "features": (_one_of("joint", "own"), "?joint or own"),
}
#: a session of schema version 3 may teach by groups (``ibr-k1``, ``ibr-k2``)
_SESSION_V3: Spec = {
    **_SESSION,
    "condition": (_one_of("bibr", "joint", "within", "ibr-k1", "ibr-k2"), "bibr, joint, within, ibr-k1 or ibr-k2"),
}
#: a game of schema version 3: ``n_blocks`` (2-4; absent: 2) says how long each per-block list of it is
#: (its ``first_agent`` one of them), and the method may be ``ibr`` (teaching by groups: its group size, the
#: order of the groups and the blocks' sequence they go through)
_GAME_V3: Spec = {
    **_GAME,
    "method": (_one_of("bibr", "joint", "ibr"), "bibr, joint or ibr"),
    "n_blocks": (_one_of(*range(2, MAX_BLOCKS + 1)), f"?2 to {MAX_BLOCKS} (the number of blocks)"),
    "first_agent": (_one_of(*range(MAX_BLOCKS)), f"?a block 0-{MAX_BLOCKS - 1}"),
    "group_size": (_one_of(1, 2), "?1 or 2"),
    "group_order": (_one_of("round-robin", "random"), "?round-robin or random"),
    "block_sequence": (_list_of(_is_int), "?a list of the blocks"),
}
_DEMONSTRATION: Spec = {
    "status": (_one_of("complete", "abandoned", "timed_out"), "complete, abandoned or timed_out"),
    "keys": (lambda v: type(v) is list, "a list"),
    "transport": (_one_of("terminal", "web"), "?terminal or web"),
}


@dataclass(frozen=True)
class _BlockSpecs:
    """The specs whose lists hold one value per block, for games of ``n`` blocks."""

    n: int
    round: Spec
    episode: Spec
    rollout: Spec
    metrics: Spec
    tick: Spec
    training: Spec
    key: Spec


def _pair_words(n: int, what: str) -> str:
    return f"a pair of {what}" if n == 2 else f"a list of {n} {what} (one per block)"


def _demonstrated(n: int) -> Callable[[Any], bool]:
    """A round's taught blocks: two blocks, ``[0]``, ``[1]`` or ``[0, 1]``; more, one or two of them, ascending."""
    if n == 2:
        return _one_of([0], [1], [0, 1])
    return lambda v: (type(v) is list and 1 <= len(v) <= 2 and all(_is_int(b) and 0 <= b < n for b in v)
                      and all(a < b for a, b in zip(v, v[1:])))


@functools.cache
def _block_specs(n: int) -> _BlockSpecs:
    """The per-block specs of a game of ``n`` blocks (2: exactly those of schema version 2)."""
    cells, ints = _list_of(_CELL, n), _list_of(_NON_NEG_INT, n)
    bools = _list_of(_is_bool, n)
    blocks = f"0-{n - 1}"
    rates = tuple(k / n for k in range(n + 1))
    rates_text = "0, 0.5 or 1" if n == 2 else f"a share of {n} blocks ({', '.join(f'{r:g}' for r in rates)})"
    positions = (cells, _pair_words(n, "[x, y] (whole numbers ≥ 0)"))
    round_: Spec = {
        "index": (_POS_INT, "a whole number ≥ 1"),
        "demonstrated_agents": (_demonstrated(n), "[0], [1] or [0, 1]" if n == 2 else
                                f"a list of 1 or 2 of the blocks {blocks}, ascending"),
        "demonstrations": (lambda v: type(v) is list, "a list"),
        "rollout": (lambda v: v is None or type(v) is dict, "an object or null"),
        "training": (lambda v: type(v) is list, "?a list"),
    }
    episode: Spec = {
        "kind": (_one_of("demonstration", "rollout"), "demonstration or rollout"),
        "start_positions": positions,
        "ticks": (lambda v: type(v) is list, "a list"),
        "final_positions": positions,
        "metrics": (lambda v: type(v) is dict, "an object"),
        "stalls": (lambda v: type(v) is list, "?a list"),
        "tick_ms": (_POSITIVE, "?a number > 0"),
        "late_ticks": (_NON_NEG_INT, "?a whole number ≥ 0"),
        "bump_count": (_one_of("tick", "hit"), "?tick or hit"),
    }
    rollout: Spec = {
        "status": (_one_of("success", "failure"), "success or failure"),
        "success": (_is_bool, "true or false"),
        "success_rate": (lambda v: _is_num(v) and v in rates, rates_text),
        "horizon": (_POS_INT, "a whole number ≥ 1"),
        "end_reason": (_one_of("success", "loop", "horizon"), "?success, loop or horizon"),
        "loop_start": (_NON_NEG_INT, "?a whole number ≥ 0"),
    }
    metrics: Spec = {name: (ints, _pair_words(n, "whole numbers ≥ 0"))
                     for name in ("steps", "turns", "bumps", "collisions")}
    tick: Spec = {
        "t_ms": (_NON_NEG, "a number ≥ 0"),
        "positions": positions,
        "actions": (_list_of(_one_of("up", "down", "left", "right", None), n),
                    _pair_words(n, "actions (up, down, left, right or null)")),
        "controllers": (_list_of(_one_of("human", "policy", "arbitrary", "hold", "done"), n),
                        _pair_words(n, "controllers")),
        "bumped": (bools, _pair_words(n, "true / false")),
        "blocked": (bools, _pair_words(n, "true / false")),
    }
    return _BlockSpecs(n, round_, episode, rollout, metrics, tick, *_training_and_key_specs(n))


def _training_and_key_specs(n: int) -> tuple[Spec, Spec]:
    """A forest's and a key press's specs in a game of ``n`` blocks (both name a block)."""
    blocks = f"0-{n - 1}"
    training: Spec = {
        "agent": (_one_of(*range(n)), "0 or 1" if n == 2 else f"a block {blocks}"),
        "random_state": (_NON_NEG_INT, "a whole number ≥ 0"),
        "rows": (_POS_INT, "a whole number ≥ 1"),
        "classes": (_list_of(_one_of("up", "down", "left", "right")), "a list of actions"),
    }
    key: Spec = {
        "t_ms": (_NON_NEG, "a number ≥ 0"),
        "key": (_is_str, "a string"),
        "block": (_optional(_one_of(*range(n))), f"?null or a block {blocks}"),
        # the keyboard's own words for the press (ui/keyinput.key_details): what it typed, where it is
        "typed": (_is_str, "?a string"),
        "physical": (_is_str, "?a string"),
    }
    return training, key


_STALL: Spec = {"t_ms": (_NON_NEG, "a number ≥ 0"), "length_ms": (_NON_NEG, "a number ≥ 0")}
_STOP_ENTRY: Spec = {"at": (_is_str, "a time (a string)"), "by": (_STOP, "how the session stopped")}
_MOVE: Spec = {k: (_is_str, "a string") for k in ("at", "from", "to", "error")}
_SURVEY: Spec = {"ratings": (lambda v: type(v) is dict, "?an object"),
                 "comments": (lambda v: type(v) is dict, "?an object")}


def _fields(obj: Any, spec: Spec, where: str) -> Any:
    """``obj`` if it is an object whose keys meet ``spec``; else :class:`_Bad` naming the first problem."""
    if type(obj) is not dict:
        raise _Bad(f"{where or 'the file'} is {_show(obj)}, not an object")
    for key, (test, what) in spec.items():
        optional = what.startswith("?")
        if key not in obj:
            if optional:
                continue
            raise _Bad(f"{where + ': ' if where else ''}missing {key!r}")
        if not test(obj[key]):
            raise _Bad(f"{where + '.' if where else ''}{key} is {_show(obj[key])}, not {what.lstrip('?')}")
    return obj


def _each(items: list, spec: Spec, where: str) -> None:
    for k, item in enumerate(items):
        _fields(item, spec, f"{where}[{k}]")


_ACTION_SET = frozenset(("up", "down", "left", "right"))
_CONTROLLER_SET = frozenset(("human", "policy", "arbitrary", "hold", "done"))
#: an action or none: a JSON value is in it exactly when it is null or one of the four strings (a number or
#: a bool never equals a string; a list or an object is unhashable: ``TypeError``)
_ACTION_OR_NONE = frozenset((None, *_ACTION_SET))


def _cell_ok(c: Any) -> bool:
    return (type(c) is list and len(c) == 2 and type(c[0]) is int and type(c[1]) is int
            and 0 <= c[0] < _INT64 and 0 <= c[1] < _INT64)


def _ticks_ok(ticks: list) -> bool:
    """Every tick meets the tick spec of two blocks (``_block_specs(2).tick``), written out: an episode has
    thousands of ticks, and this is most of the time :func:`check_record` takes. One loop, no call per
    tick; a missing key, a value that does not unpack into two, or an unhashable action or controller
    ends it (False) through the exception. Only the leaves' types are tested where that implies the
    containers' (two ints unpacked from a cell: it was a list of two ints, as JSON has no other pair
    of ints); ``actions`` and ``controllers`` are tested as lists (an object's two keys would unpack)."""
    actions, controllers, top = _ACTION_OR_NONE, _CONTROLLER_SET, _INT64
    try:
        for t in ticks:
            tm, pos, act, ctl = t["t_ms"], t["positions"], t["actions"], t["controllers"]
            (x0, y0), (x1, y1) = pos
            a0, a1 = act
            c0, c1 = ctl
            b0, b1 = t["bumped"]
            k0, k1 = t["blocked"]
            if not ((type(tm) is int or type(tm) is float) and tm >= 0
                    and type(x0) is int and type(y0) is int and type(x1) is int and type(y1) is int
                    and 0 <= (x0 | y0 | x1 | y1) < top  # all in [0, 2**63) iff their bitwise or is
                    and type(act) is list and a0 in actions and a1 in actions
                    and type(ctl) is list and c0 in controllers and c1 in controllers
                    and type(b0) is bool and type(b1) is bool and type(k0) is bool and type(k1) is bool
                    and type(t) is dict and type(pos) is list):
                return False
    except (KeyError, TypeError, ValueError):
        return False
    return True


def _tick_ok_n(n: int) -> Callable[[Any], bool]:
    """One tick of ``n`` blocks against the tick spec (``_block_specs(n).tick``), written out."""
    def ok(t: Any) -> bool:
        if type(t) is not dict:
            return False
        tm, pos, act, ctl = t.get("t_ms"), t.get("positions"), t.get("actions"), t.get("controllers")
        bump, block = t.get("bumped"), t.get("blocked")
        return ((type(tm) is int or type(tm) is float) and tm >= 0
                and type(pos) is list and len(pos) == n and all(map(_cell_ok, pos))
                and type(act) is list and len(act) == n
                and all((a is None or (type(a) is str and a in _ACTION_SET)) for a in act)
                and type(ctl) is list and len(ctl) == n and all(type(c) is str and c in _CONTROLLER_SET for c in ctl)
                and type(bump) is list and len(bump) == n and all(type(b) is bool for b in bump)
                and type(block) is list and len(block) == n and all(type(b) is bool for b in block))
    return ok


def _ticks_ok_n(n: int) -> Callable[[list], bool]:
    ok = _tick_ok_n(n)
    return lambda ticks: all(map(ok, ticks))


#: blocks -> whether a list of ticks meets the tick spec (fast; the spec walk only words the first problem)
_TICKS_OK = {2: _ticks_ok, **{n: _ticks_ok_n(n) for n in range(3, MAX_BLOCKS + 1)}}


def _check_ticks(ticks: list, where: str, specs: _BlockSpecs) -> None:
    if not _TICKS_OK[specs.n](ticks):  # the slow walk below only to word the first problem
        _each(ticks, specs.tick, where)


def _keys_ok(keys: list, n: int) -> bool:
    """Every key press of a demonstration meets the key spec of a game of ``n`` blocks
    (``_block_specs(n).key``), written out as :func:`_ticks_ok` (a demonstration logs a hundred or more)."""
    try:
        for k in keys:
            tm, key, block = k["t_ms"], k["key"], k.get("block")
            if not ((type(tm) is int or type(tm) is float) and tm >= 0 and type(key) is str
                    and (block is None or (type(block) is int and 0 <= block < n))
                    and type(k.get("typed", "")) is str and type(k.get("physical", "")) is str):
                return False
    except (KeyError, TypeError):
        return False
    return True


def _check_episode(ep: Any, where: str, kind: str, specs: _BlockSpecs) -> None:
    _fields(ep, specs.episode, where)
    if ep["kind"] != kind:
        raise _Bad(f"{where}.kind is {_show(ep['kind'])}, not {kind}")
    _fields(ep, _DEMONSTRATION if kind == "demonstration" else specs.rollout, where)
    _fields(ep["metrics"], specs.metrics, f"{where}.metrics")
    _check_ticks(ep["ticks"], f"{where}.ticks", specs)
    _each(ep.get("stalls", ()), _STALL, f"{where}.stalls")
    if kind == "demonstration":
        if not _keys_ok(ep["keys"], specs.n):  # the spec walk only to word the first problem
            _each(ep["keys"], specs.key, f"{where}.keys")
    elif ep.get("loop_start", 0) > len(ep["ticks"]):
        raise _Bad(f"{where}.loop_start is {ep['loop_start']}, after its {len(ep['ticks'])} ticks")


def _check_game(g: Any, where: str, version: int) -> None:
    _fields(g, _GAME_V3 if version >= N_BLOCKS_VERSION else _GAME, where)
    n = g.get("n_blocks", 2)
    specs = _block_specs(n)
    if g.get("first_agent", 0) >= n:
        raise _Bad(f"{where}.first_agent is {g['first_agent']}, not a block of its {n}")
    if g["method"] in ("bibr", "joint") and n != 2:  # the writer never makes one: the report would take it
        raise _Bad(f"{where}.method is {g['method']}, a game of 2 blocks, but the game has {n}")
    if "block_sequence" in g and sorted(g["block_sequence"]) != list(range(n)):
        raise _Bad(f"{where}.block_sequence is {_show(g['block_sequence'])}, not an order of its {n} blocks")
    if "motion" in g:
        _fields(g["motion"], _MOTION, f"{where}.motion")
    for r, rnd in enumerate(g["rounds"]):
        at = f"{where}.rounds[{r}]"
        _fields(rnd, specs.round, at)
        for d, demo in enumerate(rnd["demonstrations"]):
            _check_episode(demo, f"{at}.demonstrations[{d}]", "demonstration", specs)
        if rnd["rollout"] is not None:
            _check_episode(rnd["rollout"], f"{at}.rollout", "rollout", specs)
        _each(rnd.get("training", ()), specs.training, f"{at}.training")


def _check_survey(survey: dict[str, Any]) -> None:
    _fields(survey, _SURVEY, "survey")
    for k, v in survey.get("ratings", {}).items():
        if not (_is_int(v) and 1 <= v <= 5):
            raise _Bad(f"survey.ratings.{k} is {_show(v)}, not a rating of 1-5")
    for k, v in survey.get("comments", {}).items():
        if not _is_str(v):
            raise _Bad(f"survey.comments.{k} is {_show(v)}, not a string")


def check_record(rec: Any) -> str | None:
    """The first problem of a session record (None: usable), in one line that names where it is
    (``games[0].rounds[1].demonstrations[2].ticks[5].positions is …, not …``). Checks the types and
    ranges of every value that a reader indexes (report, export, replay, resume), as
    ``schema/session.schema.json`` gives them — a bool is not a number here, nor a number a bool — so
    a record that passes is safe to read; keys it does not know are left alone (a newer bibr-tui may
    add some). It walks the record once, without recursion from the data (its depth is bounded)."""
    if type(rec) is not dict:
        return "not a JSON object"
    version = rec.get("schema_version")
    if not (_is_int(version) and version in READABLE_SCHEMA_VERSIONS):
        return (f"schema_version {_show(version) if 'schema_version' in rec else 'missing'}, this bibr-tui reads "
                f"{', '.join(map(str, READABLE_SCHEMA_VERSIONS))}")
    try:
        _fields(rec, _SESSION_V3 if version >= N_BLOCKS_VERSION else _SESSION, "")
        settings = _fields(rec.get("settings", {}), _SETTINGS, "settings")
        if "motion" in settings:  # version 2: the motion model's constants beside its name
            _fields(settings, _MOTION, "settings")
        for g, game in enumerate(rec["games"]):
            _check_game(game, f"games[{g}]", version)
        if rec.get("survey") is not None:
            _check_survey(rec["survey"])
        _each(rec.get("stops", ()), _STOP_ENTRY, "stops")
        _each(rec.get("moves", ()), _MOVE, "moves")
    except _Bad as exc:
        return str(exc)
    return None


# --- the one upgrade: older records in the current shape ---------------------------------------------


def _motion_json(name: str) -> dict[str, Any]:
    """A motion model as schema 2 records it beside its name (``settings``, ``game.motion``)."""
    return get_motion(name).to_json()


def upgrade(rec: dict[str, Any]) -> dict[str, Any]:
    """A checked record (:func:`check_record`) in the current shape, in place, and returned: the one
    place that knows older versions, so that no reader does (the typed views of
    :mod:`bibr_tui.records.views` take the current shape only).

    Version 1 (before motion models) is the cells model at 100 ms: its ``settings`` and every game
    get the cells model's ``motion`` and constants; a version-2 record that leaves them out (written
    by hand) is read the same way. A motion model recorded without ``position_axes`` gets its
    model's. Nothing else changes: ``schema_version`` stays the file's (the export's tables give
    it), a value the file does not have (``tick_ms``) is not invented, and the record is never
    written back (:func:`bibr_tui.records.store.SessionStore.load` reads it raw, for resuming)."""
    settings = rec.setdefault("settings", {})
    if "motion" not in settings:
        settings.update(_motion_json("cells"))
    elif "position_axes" not in settings:
        settings["position_axes"] = _motion_json(settings["motion"])["position_axes"]
    for game in rec["games"]:
        motion = game.get("motion")
        if motion is None:
            game["motion"] = _motion_json("cells")
        elif "position_axes" not in motion:
            motion["position_axes"] = _motion_json(motion["motion"])["position_axes"]
    return rec


def read_session(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """One session file: ``(record, None)``, or ``(None, why it cannot be used)`` in one line. Never
    writes, never waits on a FIFO, never raises for what the file holds. The record is checked
    (:func:`check_record`) and in the current shape (:func:`upgrade`)."""
    try:
        if not path.is_file():
            return None, "not a regular file"
        rec = parse_record(read_bounded(path))
    except SessionTooLarge as exc:
        return None, f"{exc.size} bytes, over the {MAX_SESSION_BYTES // 2**20} MiB limit"
    except UnsafeInput as exc:  # nesting, integer digits, NaN; a file swapped for a FIFO since is_file
        return None, str(exc)
    except UnicodeDecodeError:
        return None, "not UTF-8"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON ({exc.msg} at line {exc.lineno})"
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    problem = check_record(rec)
    return (None, problem) if problem else (upgrade(rec), None)


def file_sha256(path: Path) -> str | None:
    """The SHA-256 of a file, read in chunks (None: not a readable regular file)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO put in its place is not waited on
    except OSError:
        return None
    with os.fdopen(fd, "rb") as f:
        try:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                return None
            return hashlib.file_digest(f, "sha256").hexdigest()
        except OSError:
            return None


def _size(path: Path) -> int | None:
    try:
        return path.stat().st_size
    except OSError:
        return None


@contextlib.contextmanager
def gc_paused():
    """Session records are trees (no reference cycles): reference counting frees each one. The
    cyclic collector would otherwise rescan every half-parsed record many times (json.loads of a
    1.6 MB pixel-world session: 2x slower with it)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def distinct_data_dirs(data_dirs: Sequence[Path]) -> list[Path]:
    """The data dirs in the order given, a dir given twice (by any spelling) kept once."""
    seen: set[str] = set()
    out = []
    for d in data_dirs:
        key = os.path.realpath(d)
        if key not in seen:
            seen.add(key)
            out.append(Path(d))
    return out


def _listing(data_dirs: Sequence[Path]) -> dict[str, list[tuple[Path, Path]]]:
    """session id (the file name) -> [(data dir, path)], in the order of the dirs, then of the names."""
    by_id: dict[str, list[tuple[Path, Path]]] = {}
    for d in data_dirs:
        for p in session_paths(d):
            by_id.setdefault(p.stem, []).append((d, p))
    return by_id


def _read_one(data_dir: Path, path: Path, duplicate_of: tuple[Path, ...] = ()) -> SessionSource:
    rec, problem = read_session(path)
    return SessionSource(path, data_dir, path.stem, rec, problem, duplicate_of)


def _read_copies(sid: str, copies: list[tuple[Path, Path]]) -> list[SessionSource]:
    """Several files for one session id: one source if they are byte-identical, else a conflict."""
    same_size = len({_size(p) for _, p in copies}) == 1
    hashes = [file_sha256(p) for _, p in copies] if same_size else [None]
    if None not in hashes and len(set(hashes)) == 1:
        (d, first), *rest = copies
        return [_read_one(d, first, tuple(p for _, p in rest))]
    paths = [p for _, p in copies]
    problem = (f"{CONFLICT}session {sid} is in {len(paths)} data dirs with different content "
               f"({', '.join(map(str, paths))}); every copy skipped")
    return [SessionSource(p, d, sid, None, problem) for d, p in copies]


def iter_session_sources(data_dirs: Sequence[Path], *, include_simulated: bool = True) -> Iterator[SessionSource]:
    """Every session file of the data dirs, one record in memory at a time (module docstring: how
    duplicates and conflicts are decided). Files come in the order of the dirs given, then of their
    names; a session found in several dirs comes where it is first found. ``include_simulated``
    False: simulated sessions are not yielded (files with a problem always are). A record whose
    ``session_id`` was already read from another file (a renamed copy) is skipped with a problem, so
    that no session counts twice."""
    dirs = distinct_data_dirs(data_dirs)
    seen: dict[str, Path] = {}  # session id in the record -> the file it was read from
    for sid, copies in _listing(dirs).items():
        sources = [_read_one(*copies[0])] if len(copies) == 1 else _read_copies(sid, copies)
        while sources:
            src = _once(sources.pop(0), seen)
            if src.record is None or include_simulated or not src.record["simulated"]:
                yield src
            del src


class PreparedSource:
    """A session file as :func:`iter_prepared` hands it out: what its ``prepare`` made of the record
    (``value``), or, as :class:`SessionSource` says it, the ``problem`` why the file is not used. (A
    plain class, not a dataclass: this module is imported before the app's first frame, and making a
    dataclass runs its generated methods' code, about 1 ms each.)"""

    __slots__ = ("path", "data_dir", "session_id", "value", "problem", "duplicate_of")

    def __init__(self, path: Path, data_dir: Path, session_id: str, value: Any, problem: str | None,
                 duplicate_of: tuple[Path, ...] = ()):
        self.path, self.data_dir, self.session_id = path, data_dir, session_id
        self.value, self.problem, self.duplicate_of = value, problem, duplicate_of

    def __repr__(self) -> str:
        return f"PreparedSource({self.path!r}, problem={self.problem!r})"

    skipped = SessionSource.skipped
    conflict = SessionSource.conflict


#: :func:`iter_prepared` reads in worker processes from this many files on (fewer: the start is not repaid)
PARALLEL_FILES = 32
#: sessions a worker process reads, about, before it is replaced by a fresh one (a pool of J workers reads
#: J x this many and is replaced: a fast worker may take a few more than this, a slow one fewer): a worker's heap, left with the
#: few objects each record's figures keep between the freed records, made later parses slower (json.loads
#: and the free of a 1.3 MB record about 1.3x and 1.5x after 150 records, docs/benchmarks.md)
TASKS_PER_WORKER = 25


def _prepared_task(task: tuple[str, list[tuple[Path, Path]], Callable[[dict], Any]]) -> list[tuple]:
    """One listed session id read (its copies decided as :func:`iter_session_sources` does) and each
    record prepared: ``(PreparedSource, (session id, simulated) of the record or None)``."""
    sid, copies, prepare = task
    sources = [_read_one(*copies[0])] if len(copies) == 1 else _read_copies(sid, copies)
    out = []
    for src in sources:
        rec = src.record
        head = None if rec is None else (rec["session_id"], rec["simulated"])
        value = None if rec is None else prepare(rec)
        out.append((PreparedSource(src.path, src.data_dir, src.session_id, value, src.problem, src.duplicate_of),
                    head))
        del src, rec
    return out


def _worker_start(parent: int) -> None:
    """A worker leaves Ctrl+C to the reading process (which ends the workers as it stops), writes
    nothing to the command's output (no traceback of each worker under the command's one line, and no
    copy of what the parent had buffered for stdout when it forked flushed a second time at the worker's
    exit: ``sys.__stdout__`` keeps the copy's buffer, unflushed), and ends when the reading process
    ``parent`` is gone (killed on its own: ``kill PID``, the out-of-memory killer): a concurrent.futures
    worker would wait on its task queue for ever, holding the command's output open."""
    import signal
    import sys
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.stdout = None

    def watch() -> None:
        while os.getppid() == parent:
            threading.Event().wait(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="bibr-reader-parent", daemon=True).start()


def _prepared_tasks(tasks: Iterator, jobs: int) -> Iterator[list[tuple]]:
    """:func:`_prepared_task` of each task in order: in this process, or (after the first) in ``jobs``
    worker processes, forked (the parent's modules already imported; their CPU time is the parent's
    children's, as the benchmarks read it), in batches of ``jobs`` x :data:`TASKS_PER_WORKER` sessions,
    each batch in a fresh pool (a worker's heap slows its later parses; at most one batch's values wait
    in this process when the consumer is slow). A worker that dies (the out-of-memory killer, a signal)
    ends the read with :class:`~bibr_tui.errors.ReaderDied`, not a wait for a result that never comes."""
    if jobs > 1:
        import multiprocessing

        # (a daemon, a pool's worker, has no children; where processes cannot fork, Windows, in this one)
        if not multiprocessing.current_process().daemon and "fork" in multiprocessing.get_all_start_methods():
            # the first here: what reading and preparing import on first use (numpy, for one) is then
            # imported once, before the workers are forked, not again in each fresh worker
            first = next(tasks, None)
            if first is None:
                return
            yield _prepared_task(first)
            yield from _in_workers(tasks, jobs, multiprocessing.get_context("fork"))
            return
    yield from map(_prepared_task, tasks)


def _in_workers(tasks: Iterator, jobs: int, context) -> Iterator[list[tuple]]:
    """The tasks' results in order, each batch of ``jobs`` x :data:`TASKS_PER_WORKER` in a fresh process
    pool forked from this thread (concurrent.futures: a worker's death breaks the pool at once)."""
    import itertools
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    while batch := list(itertools.islice(tasks, jobs * TASKS_PER_WORKER)):
        pool = ProcessPoolExecutor(jobs, mp_context=context, initializer=_worker_start, initargs=(os.getpid(),))
        done = False
        try:
            yield from pool.map(_prepared_task, batch)
            done = True
        except BrokenProcessPool as broken:
            raise ReaderDied(f"a worker process reading the session files died ({broken}); the reading "
                             "stopped there: run again, or with --jobs 1") from None
        finally:
            _close_pool(pool, done)


def _close_pool(pool, done: bool) -> None:
    """A batch's pool shut down: waited for when its work is done; else (Ctrl+C, an error, a consumer that
    went) its sessions not begun dropped and its workers ended at once (one forked before a Ctrl+C let the
    pool start its manager would otherwise never be told to stop, and this process would wait for it at
    exit). ``_processes`` is the pool's own table of its workers (CPython 3.11-3.13)."""
    workers = [] if done else list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=done, cancel_futures=not done)
    for worker in workers:
        worker.terminate()
    for worker in workers:
        worker.join(5)


def iter_prepared(data_dirs: Sequence[Path], prepare: Callable[[dict], Any], *, include_simulated: bool = True,
                  jobs: int = 1) -> Iterator[PreparedSource]:
    """:func:`iter_session_sources` with each record handed to ``prepare`` where it is read, in order:
    the same files, duplicates, conflicts, problems and order, each with ``prepare(record)`` as ``value``
    (a record skipped as another file's session or as simulated is prepared too, and its value dropped).
    ``jobs`` > 1 and at least :data:`PARALLEL_FILES` files: read in that many worker processes, each
    holding one record at a time (``prepare`` must then be picklable, a module's function or a
    :func:`functools.partial` of one, and its value small: it is sent back)."""
    listing = _listing(distinct_data_dirs(data_dirs))
    if len(listing) < PARALLEL_FILES:
        jobs = 1
    seen: dict[str, Path] = {}
    tasks = ((sid, copies, prepare) for sid, copies in listing.items())
    for sources in _prepared_tasks(tasks, jobs):
        for src, head in sources:
            if head is not None:
                inner, simulated = head
                if inner in seen:
                    src = PreparedSource(src.path, src.data_dir, src.session_id, None,
                                         f"holds session {inner}, already read from {seen[inner]}; skipped",
                                         src.duplicate_of)
                else:
                    seen[inner] = src.path
            if src.problem is not None or include_simulated or not simulated:
                yield src


def _once(src: SessionSource, seen: dict[str, Path]) -> SessionSource:
    """``src``, or a problem if its record's session was already read from another file."""
    if src.record is None:
        return src
    inner = src.record["session_id"]
    if inner in seen:
        return replace(src, record=None,
                       problem=f"holds session {inner}, already read from {seen[inner]}; skipped")
    seen[inner] = src.path
    return src


# --- what was read, for the reports ---------------------------------------------------------------


@dataclass(frozen=True)
class SourcesSummary:
    """What the data dirs held: per dir its session files; the sessions found in several dirs
    (duplicates: counted once; conflicts: skipped); every file skipped, with the reason."""

    data_dirs: tuple[tuple[str, int], ...]
    files: int
    sessions_read: int
    duplicates: tuple[tuple[str, tuple[str, ...]], ...]
    conflicts: tuple[tuple[str, tuple[str, ...]], ...]
    skipped: tuple[tuple[str, str], ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "data_dirs": [{"path": p, "files": n} for p, n in self.data_dirs],
            "files": self.files,
            "sessions_read": self.sessions_read,
            "duplicates": [{"session_id": sid, "used": paths[0], "copies": list(paths[1:])}
                           for sid, paths in self.duplicates],
            "conflicts": [{"session_id": sid, "paths": list(paths)} for sid, paths in self.conflicts],
            "skipped": [{"path": p, "reason": why} for p, why in self.skipped],
        }


@dataclass
class SourceLog:
    """Tallies the :class:`SessionSource` s of one read (:meth:`add` each), for
    :meth:`summary`. Keeps counts, and only the duplicates, conflicts and skipped files by name."""

    data_dirs: Sequence[Path]
    _files: dict[Path, int] = field(default_factory=dict)
    _used: int = 0
    _duplicates: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)
    _conflicts: dict[str, list[str]] = field(default_factory=dict)
    _skipped: list[tuple[str, str]] = field(default_factory=list)

    def add(self, src: SessionSource) -> None:
        for p in (src.path, *src.duplicate_of):
            d = p.parent.parent
            self._files[d] = self._files.get(d, 0) + 1
        if src.duplicate_of:
            self._duplicates.append((src.session_id, tuple(map(str, (src.path, *src.duplicate_of)))))
        if src.problem is not None:
            self._skipped.append((str(src.path), src.problem))
            if src.conflict:
                self._conflicts.setdefault(src.session_id, []).append(str(src.path))
        else:
            self._used += 1

    def summary(self) -> SourcesSummary:
        dirs = distinct_data_dirs(self.data_dirs)
        return SourcesSummary(
            data_dirs=tuple((str(d), self._files.get(d, 0)) for d in dirs),
            files=sum(self._files.values()),
            sessions_read=self._used,
            duplicates=tuple(self._duplicates),
            conflicts=tuple((sid, tuple(paths)) for sid, paths in self._conflicts.items()),
            skipped=tuple(self._skipped),
        )


# --- the records in memory (callers that want them all) --------------------------------------------


@dataclass
class Loaded:
    """Session records in memory, the files that could not be used, and what the data dirs held."""

    sessions: list[dict[str, Any]] = field(default_factory=list)
    unreadable: list[tuple[str, str]] = field(default_factory=list)
    sources: SourcesSummary | None = None


def load_sessions(data_dir: Path | Sequence[Path]) -> Loaded:
    """Every session record of a data dir (or several) in memory; the files that cannot be used are
    named with the reason, never touched."""
    dirs = [Path(data_dir)] if isinstance(data_dir, (str, os.PathLike)) else [Path(d) for d in data_dir]
    out = Loaded()
    log = SourceLog(dirs)
    for src in iter_session_sources(dirs):
        log.add(src)
        if src.record is None:
            out.unreadable.append(src.skipped)
        else:
            out.sessions.append(src.record)
    out.sources = log.summary()
    return out
