"""The shared bounds of every reader (bibr_tui/safe_io.py): regular files only, bounded size,
bounded nesting and integers, and text that cannot drive a terminal."""

from __future__ import annotations

import json
import os
import threading
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bibr_tui.safe_io import (
    MAX_DEPTH,
    NotRegularFile,
    TooLarge,
    UnsafeInput,
    loads_json,
    loads_toml,
    nesting_depth,
    read_regular,
    terminal_safe,
)


def test_a_regular_file_is_read_whole(tmp_path):
    p = tmp_path / "a.json"
    p.write_bytes(b"x" * 100)
    assert read_regular(p, 100) == b"x" * 100


def test_a_file_over_the_limit_is_refused_from_its_size(tmp_path):
    p = tmp_path / "a.json"
    p.write_bytes(b"x" * 101)
    with pytest.raises(TooLarge) as exc:
        read_regular(p, 100)
    assert exc.value.size == 101 and "101 bytes, over the 100 bytes limit" in str(exc.value)


def test_dev_zero_is_refused_at_once_not_read_forever():
    # /dev/zero is a character device: the old maps reader read 2.4 GB of it in 4 s
    with pytest.raises(NotRegularFile, match="a device, not a regular file"):
        read_regular("/dev/zero", 1024)


def test_a_fifo_with_no_writer_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "p.json"
    os.mkfifo(fifo)
    result: list[BaseException] = []

    def attempt():
        try:
            read_regular(fifo, 1024)
        except BaseException as exc:  # noqa: BLE001 (the test inspects it)
            result.append(exc)

    t = threading.Thread(target=attempt, daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), "opening a FIFO hung"
    assert isinstance(result[0], NotRegularFile) and "a FIFO" in str(result[0])


def test_a_directory_is_refused(tmp_path):
    with pytest.raises((NotRegularFile, IsADirectoryError)):
        read_regular(tmp_path, 1024)


def test_deep_json_is_refused_before_parsing():
    deep = "[" * 200_000 + "]" * 200_000
    with pytest.raises(UnsafeInput, match="nested 200000 deep, over the limit of 64"):
        loads_json(deep)


def test_nesting_at_the_limit_is_read():
    ok = "[" * MAX_DEPTH + "]" * MAX_DEPTH
    assert loads_json(ok) is not None
    with pytest.raises(UnsafeInput):
        loads_json("[" + ok + "]")


def test_brackets_inside_strings_do_not_count():
    text = json.dumps({"note": "[" * 500 + '\\"{{{'})
    assert nesting_depth(text) == 1
    assert loads_json(text)["note"].startswith("[[[")


def test_long_integers_and_non_numbers_are_refused():
    with pytest.raises(UnsafeInput, match="an integer of 5000 digits"):
        loads_json('{"seed": ' + "9" * 5000 + "}")
    with pytest.raises(UnsafeInput, match="NaN"):
        loads_json("[NaN]")
    with pytest.raises(UnsafeInput, match="Infinity"):
        loads_json('{"a": -Infinity}')
    with pytest.raises(UnsafeInput, match="out of range"):
        loads_json("[1e999]")
    assert loads_json("[12345678901234567890, 1.5e300, -3]") == [12345678901234567890, 1.5e300, -3]


def test_malformed_json_still_raises_the_parsers_error():
    with pytest.raises(json.JSONDecodeError):
        loads_json("{")
    with pytest.raises(UnicodeDecodeError):
        loads_json(b"\xff\xfe")


def test_toml_bounds():
    with pytest.raises(UnsafeInput, match="nested"):
        loads_toml("a = " + "[" * 5000 + "]" * 5000)
    with pytest.raises(UnsafeInput, match="integer"):
        loads_toml("a = " + "1" * 5000)
    with pytest.raises(UnsafeInput, match="integer of 70 digits"):
        loads_toml("a = " + "1" * 70)
    # a table header, comments and quoted brackets are not nesting
    text = "# [[[[[[\n[game]\nname = 'x[[[['\nlist = [[1, 2], [3]]\n"
    assert loads_toml(text) == {"game": {"name": "x[[[[", "list": [[1, 2], [3]]}}
    with pytest.raises(tomllib.TOMLDecodeError):
        loads_toml("a = ")


def test_control_characters_become_visible():
    hostile = "p1\x1b]0;owned\x07\x1b[2J\u202eevil\ud800\x85"
    shown = terminal_safe(hostile)
    assert shown == "p1\u241b]0;owned\u2407\u241b[2J\ufffdevil\ufffd\ufffd"
    assert terminal_safe("plain text, ünïcödé 日本") == "plain text, ünïcödé 日本"
    assert terminal_safe(42) == "42"


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_no_control_character_survives(text):
    shown = terminal_safe(text)
    assert not any(ord(c) < 0x20 or 0x7F <= ord(c) < 0xA0 or 0xD800 <= ord(c) < 0xE000 for c in shown)
    shown.encode("utf-8")  # no lone surrogate left


# --- the vectorised path for large JSON texts (over 64 KiB) -------------------------------------
PAD = b" " * 70_000


@pytest.mark.parametrize("text, words", [
    (b"[" + b"1" * 70 + b"]", "an integer of 70 digits"),
    (b'{"a": -2.5e999}', "out of range"),
    (b'{"a": [NaN]}', "NaN"),
    (b"[" * 65 + b"]" * 65, "nested 65 deep"),
    (b'{"k": "' + b"[" * 100 + b'\\"", "v": ' + b"[" * 70 + b"]" * 70 + b"}", "nested 71 deep"),
])
def test_large_texts_keep_every_bound(text, words):
    with pytest.raises(UnsafeInput, match=words):
        loads_json(PAD + text + PAD)


def test_large_texts_with_bound_like_strings_are_read():
    # digits, exponents and brackets inside strings are text: a sha256 such as "…1e666…" included
    text = b'{"sha": "ab1e6663' + b"7" * 80 + b'", "b": "[[[[", "n": [1.5e300, 12, -3]}'
    assert loads_json(PAD + text)["n"] == [1.5e300, 12, -3]


def _reference_depth(s: str) -> int | None:
    """The nesting a parser reaches: None where a backslash stands outside a string (the parser stops
    there, and the vectorised scan makes no claim past it)."""
    depth = best = 0
    quote = False
    i = 0
    while i < len(s):
        c = s[i]
        if quote:
            if c == "\\":
                i += 1
            elif c == '"':
                quote = False
        elif c == "\\":
            return None
        elif c == '"':
            quote = True
        elif c in "[{":
            depth += 1
            best = max(best, depth)
        elif c in "]}":
            depth -= 1
            if depth < 0:
                break
        i += 1
    return best


@settings(max_examples=500, deadline=None)
@given(st.text(alphabet='[]{}"\\ a1,:e', max_size=60))
def test_the_vectorised_scan_agrees_with_the_reference(s):
    from bibr_tui.safe_io import json_scan

    ref = _reference_depth(s)
    if ref is not None:
        assert json_scan(s.encode())[0] == ref
