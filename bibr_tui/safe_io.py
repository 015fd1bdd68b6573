"""Reading untrusted files and showing untrusted text: the bounds every reader shares.

Everything bibr-tui reads from a data dir, a protocol or a map file may have been written by hand,
copied half-way, or made by someone hostile. The readers stand on three rules here:

- :func:`read_regular` reads only regular files (never a FIFO, a device such as ``/dev/zero`` or a
  directory), opened without blocking, and at most ``max_bytes`` of them;
- :func:`loads_json` and :func:`loads_toml` refuse nesting deeper than :data:`MAX_DEPTH` *before*
  parsing (the parsers are recursive: 200,000 brackets raise ``RecursionError``), integers longer
  than :data:`MAX_INT_DIGITS` digits (Python refuses more than 4,300 with a ``ValueError`` deep in
  the caller) and, in JSON, ``NaN``/``Infinity`` and floats that overflow to infinity;
- :func:`terminal_safe` turns every control character (C0, DEL, C1), lone surrogate and bidirectional
  override of a text into a visible stand-in, so a text read from a file can never move the cursor,
  retitle the window or clear the screen.

Each refusal is an :class:`UnsafeInput` (a :class:`~bibr_tui.errors.BibrError`, exit 2) whose
message is one line a person can act on. This module imports nothing of the project but the errors,
so every layer may use it.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import unicodedata
from pathlib import Path
from typing import Any

from bibr_tui.errors import NotRegularFile, TooLarge, UnsafeInput

#: The deepest nesting of arrays and objects (tables) accepted in a JSON or TOML file. A session
#: record nests about 8 deep (session → games → rounds → episodes → ticks → positions → [x, y]).
MAX_DEPTH = 64
#: The most digits an integer in a file may have (a seed has at most 10; Python's own limit is 4,300).
MAX_INT_DIGITS = 64


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def read_regular(path: str | os.PathLike[str], max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    :class:`NotRegularFile` for anything else — checked on the opened descriptor (so a file swapped
    for a FIFO between a check and the open is caught), opened with ``O_NONBLOCK`` so that opening
    a FIFO with no writer does not hang; :class:`TooLarge` from the size before reading, and for a
    file that grew past the limit while being read. ``OSError`` (missing, permission, a loop of
    links) passes through for the caller to word."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = _kind(st.st_mode)
            raise NotRegularFile(f"{kind}" if kind == "not a regular file" else f"{kind}, not a regular file")
        if st.st_size > max_bytes:
            raise TooLarge(st.st_size, max_bytes)
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            data = f.read(max_bytes + 1)
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > max_bytes:
        raise TooLarge(len(data), max_bytes)
    return data


def nesting_depth(text: str, *, comments: bool = False) -> int:
    """The deepest nesting of ``[``/``{`` in ``text`` outside quoted strings (JSON's ``"…"``, and
    with ``comments`` TOML's ``'…'`` and ``#`` comments too). A linear scan: no recursion, whatever
    the input. Unbalanced closers are ignored; the parser reports those."""
    depth = deepest = 0
    quote = ""
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1
            elif ch == quote:
                quote = ""
        elif ch == '"' or (comments and ch == "'"):
            quote = ch
        elif comments and ch == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
        i += 1
    return deepest


#: JSON texts longer than this are checked with numpy (a 6.6 MB record: about 0.1 s against 1.3 s
#: for :func:`nesting_depth` and 1 s for the per-number hooks); shorter ones by :func:`json_scan_exact`
#: (no numpy import; the 41 KB record of tests/data/v1 read in 1.5 ms of CPU against 8.7 ms with the
#: Python scan and the hooks, 0.9 ms for json.loads alone),
#: TOML in Python.
_VECTOR_SCAN_BYTES = 1 << 16


def _table(pairs: dict[bytes, bytes], default: bytes) -> bytes:
    table = bytearray(default * 256)
    for chars, to in pairs.items():
        for c in chars:
            table[c] = to[0]
    return bytes(table)


#: ``bytes.translate`` tables (C speed): brackets to +1/-1 (as int8); digits to "0", an exponent's
#: letter and sign to "e" and "+"; everything else to 0 or a space.
_BRACKETS = _table({b"[{": b"\x01", b"]}": b"\xff"}, b"\x00")
_DIGITS = _table({b"0123456789": b"0"}, b" ")
_NUMBERS = _table({b"0123456789": b"0", b"eE": b"e", b"+-": b"+"}, b" ")
_LONG_RUN = b"0" * (MAX_INT_DIGITS + 1)


def json_scan(data: bytes) -> tuple[int, bool]:
    """For UTF-8 JSON bytes: the deepest nesting a parser can reach, and whether a number could break a
    bound (a run of more than :data:`MAX_INT_DIGITS` digits anywhere, or an exponent of three digits or
    more outside the strings), vectorised. A quote is unescaped after an even run of backslashes; a
    byte after an odd number of unescaped quotes is inside a string. The nesting is counted up to the
    first closer without an opener, where a parser stops anyway. (Backslashes occur only inside
    strings in valid JSON; invalid JSON stops its parser at the first one outside, before any
    nesting after it.)"""
    import numpy as np

    a = np.frombuffer(data, dtype=np.uint8)
    quotes = np.flatnonzero(a == 0x22)
    after_backslash = quotes[(quotes > 0) & (a[quotes - 1] == 0x5C)]
    if after_backslash.size:  # rare: an escaped quote; decide each by its run of backslashes
        escaped = [q for q in after_backslash.tolist() if _backslashes_before(data, q) % 2 == 1]
        quotes = np.setdiff1d(quotes, np.asarray(escaped, dtype=quotes.dtype), assume_unique=True)

    def outside(positions):
        return positions[np.searchsorted(quotes, positions) % 2 == 0]

    steps = np.frombuffer(data.translate(_BRACKETS), dtype=np.int8)
    depth = np.cumsum(steps[outside(np.flatnonzero(steps))], dtype=np.int64)
    below = np.flatnonzero(depth < 0)
    if below.size:
        depth = depth[: below[0]]
    deepest = int(depth.max()) if depth.size else 0
    return deepest, _LONG_RUN in data.translate(_DIGITS) or bool(outside(_long_exponents(np, data)).size)


def _long_exponents(np, data: bytes):
    """Where a digit is followed by ``e``/``E``, an optional sign and three digits (found with
    ``bytes.find`` on a translated copy: such places are few)."""
    numbers = data.translate(_NUMBERS)
    found = []
    for pattern in (b"0e000", b"0e+000"):
        at = numbers.find(pattern)
        while at >= 0:
            found.append(at + 1)
            at = numbers.find(pattern, at + 1)
    return np.asarray(sorted(found), dtype=np.int64)


def _backslashes_before(data: bytes, pos: int) -> int:
    run = 0
    while pos - run - 1 >= 0 and data[pos - run - 1] == 0x5C:
        run += 1
    return run


#: A quoted string as :func:`nesting_depth` reads it (``comments=False``): from a quote to the next quote
#: not taken by a backslash (a backslash takes the character after it, whatever it is), or to the end.
#: The two alternatives of the loop start differently and ``"?`` always matches: no backtracking.
_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?', re.DOTALL)
_NOT_BRACKETS = bytes(sorted(set(range(256)) - set(b"[]{}")))
#: a leaf of the nesting, an opener and its closer next to each other (as :data:`_BRACKETS` writes them)
_LEAF = b"\x01\xff"


def json_scan_exact(text: str, raw: bytes) -> tuple[int, bool]:
    """For a JSON ``text`` (``raw`` its UTF-8 bytes, lone surrogates ``surrogatepass``-ed): what
    :func:`json_scan` tells, without numpy, and with the depth exactly :func:`nesting_depth`'s
    (``comments=False``). The strings are cut out as that loop reads them (split at the quotes where
    there is no backslash, else :data:`_JSON_STRING`); the brackets left, a balanced sequence, are
    nested as deep as the number of rounds of removing every adjacent opener and closer that empties
    them (each round takes one level off every branch). Brackets that no :data:`MAX_DEPTH` + 1 rounds
    empty (deeper, unclosed, or a closer without an opener) go to :func:`nesting_depth` itself. The
    second value, whether a number could break a bound: a run of more than :data:`MAX_INT_DIGITS`
    digits anywhere, or an exponent of three digits outside the strings (every number a parser reads
    before its first error lies outside them, whole)."""
    outside = " ".join(text.split('"')[::2]) if "\\" not in text else _JSON_STRING.sub(" ", text)
    rest = outside.encode("utf-8", "surrogatepass")
    steps = rest.translate(_BRACKETS, _NOT_BRACKETS)
    deepest = 0
    while steps and deepest <= MAX_DEPTH:
        steps = steps.replace(_LEAF, b"")
        deepest += 1
    if steps:
        deepest = nesting_depth(text)
    numbers = rest.translate(_NUMBERS)
    long_number = _LONG_RUN in raw.translate(_DIGITS) or b"0e000" in numbers or b"0e+000" in numbers
    return deepest, long_number


def _check_depth(text: str, max_depth: int, *, comments: bool, depth: int | None = None) -> None:
    if depth is None:
        depth = nesting_depth(text, comments=comments)
    if depth > max_depth:
        raise UnsafeInput(f"nested {depth} deep, over the limit of {max_depth}")


def _bounded_int(digits: str) -> int:
    count = len(digits.lstrip("+-"))
    if count > MAX_INT_DIGITS:
        raise UnsafeInput(f"an integer of {count} digits, over the limit of {MAX_INT_DIGITS}")
    return int(digits)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise UnsafeInput(f"a number out of range ({text[:20]}{'…' if len(text) > 20 else ''})")
    return value


def _no_constant(name: str) -> Any:
    raise UnsafeInput(f"{name} is not a number JSON allows")


def loads_json(data: bytes | str, *, max_depth: int = MAX_DEPTH) -> Any:
    """``json.loads`` within the bounds: :class:`UnsafeInput` for deep nesting, long integers,
    ``NaN``/``Infinity`` and overflowing floats; ``UnicodeDecodeError`` for bytes that are not UTF-8
    and ``json.JSONDecodeError`` for malformed JSON, as ``json.loads`` raises them.

    The bounds are checked before parsing. A large text is scanned with numpy (:func:`json_scan`), a
    small one with :func:`json_scan_exact` (its nesting is :func:`nesting_depth`'s, so it is refused
    when and as it was before that scan), and either is parsed at C speed, with the per-number hooks
    only where a number could break a bound (tests/core/test_safe_io_scan.py holds the small path to
    the Python scan and the hooks on every number, over the fuzz corpus and hostile texts)."""
    raw = bytes(data) if isinstance(data, (bytes, bytearray)) else data.encode("utf-8", "surrogatepass")
    text = raw.decode("utf-8") if isinstance(data, (bytes, bytearray)) else data
    depth, hooks = json_scan(raw) if len(raw) > _VECTOR_SCAN_BYTES else json_scan_exact(text, raw)
    _check_depth(text, max_depth, comments=False, depth=depth)
    if not hooks:
        return json.loads(text, parse_constant=_no_constant)
    return json.loads(text, parse_int=_bounded_int, parse_float=_finite_float, parse_constant=_no_constant)


def loads_toml(text: str, *, max_depth: int = MAX_DEPTH) -> dict[str, Any]:
    """``tomllib.loads`` within the bounds: :class:`UnsafeInput` for deep nesting or an integer
    longer than :data:`MAX_INT_DIGITS` digits; ``tomllib.TOMLDecodeError`` as usual. (Ranges of
    values, ``inf`` and ``nan`` included, are the caller's to check.)"""
    import tomllib

    _check_depth(text, max_depth, comments=True)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise
    except ValueError as exc:  # tomllib's int() of more than 4,300 digits
        raise UnsafeInput(f"an integer over the limit of {MAX_INT_DIGITS} digits ({exc})"[:200]) from None
    _check_ints(data)
    return data


def _check_ints(value: Any) -> None:
    """Refuse integers longer than :data:`MAX_INT_DIGITS` in a parsed TOML value (its depth is
    already bounded; tomllib has no hook for integers)."""
    if isinstance(value, bool):
        return
    if isinstance(value, int):
        if abs(value) >= 10**MAX_INT_DIGITS:
            raise UnsafeInput(f"an integer of {len(str(abs(value)))} digits, over the limit of {MAX_INT_DIGITS}")
    elif isinstance(value, dict):
        for v in value.values():
            _check_ints(v)
    elif isinstance(value, list):
        for v in value:
            _check_ints(v)


_BIDI = frozenset(chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A), 0x200E, 0x200F, 0x061C))


def _stand_in(ch: str) -> str:
    code = ord(ch)
    if code < 0x20:
        return chr(0x2400 + code)  # the control pictures: ␛ for ESC, ␊ for LF
    if code == 0x7F:
        return "\u2421"  # ␡
    return "\ufffd"


def terminal_safe(text: Any) -> str:
    """``text`` (anything: it is ``str()``-ed) with every control character, lone surrogate and
    bidirectional override replaced by a visible stand-in: ESC becomes ``␛``, LF ``␊``, C1 controls,
    surrogates and bidi overrides ``�``. Printable text, tabs included, is unchanged but for tabs,
    which become ``␉`` too (a terminal expands a tab to a width the layout did not measure)."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(_stand_in(ch) if _unsafe(ch) else ch for ch in s)


def _unsafe(ch: str) -> bool:
    if ch.isprintable():
        return False
    if ch == " ":
        return False
    category = unicodedata.category(ch)
    if category in ("Cc", "Cs") or ch in _BIDI:
        return True
    return category in ("Zl", "Zp")


def read_json_file(path: str | os.PathLike[str], max_bytes: int, *, max_depth: int = MAX_DEPTH) -> Any:
    """:func:`read_regular` then :func:`loads_json` (the errors of both pass through)."""
    return loads_json(read_regular(Path(path), max_bytes), max_depth=max_depth)
