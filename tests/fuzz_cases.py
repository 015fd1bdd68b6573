"""Mutated session records and protocols for the fuzz tests of every reader (tests/core/test_fuzz_readers.py).

Deterministic: a case is built from a base text and a seeded choice, so a failing case is named by
its index and rebuilt the same. Two families of mutations:

- *structural*, of the file as text: nesting 200,000 deep, an integer of 5,000 digits, ``NaN`` and
  ``Infinity``, truncation, a lone surrogate (``"\\ud800"``), control characters, non-UTF-8 bytes,
  an empty file;
- *semantic*, at a key path of a real record (every key of the session, of a game, a round, an
  episode, a tick, a key press…; of lists the first and the last element): the value deleted or
  replaced by a value of another type (string, list, object, null, bool, negative, huge, float,
  deep, NaN, surrogate, control characters), or a list emptied or cut short.

Values that JSON cannot hold (``NaN``, a 5,000-digit integer, a surrogate, deep nesting) are written
into the text raw, as a hand-edited or hostile file would hold them.
"""

from __future__ import annotations

import json
import random
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

#: a raw JSON token standing for a value in a record, replaced in the text after json.dumps
_RAW = "\u0000RAW{}\u0000"

RAW_VALUES = {
    "huge_int": "9" * 5000,
    "nan": "NaN",
    "infinity": "-Infinity",
    "overflow": "1e999",
    "deep": "[" * 200_000 + "]" * 200_000,
    "surrogate": '"\\ud800x"',
    "escape": json.dumps("\x1b]0;pwned\x07\x1b[2J"),
}
#: values of another type, put at a key path
PLAIN_VALUES: dict[str, Any] = {
    "string": "x", "empty_string": "", "list": [], "list_of_str": ["x", "y"], "object": {}, "null": None,
    "true": True, "false": False, "zero": 0, "negative": -1, "big": 10**18, "float": 2.5, "neg_float": -0.5,
}
SEMANTIC_KINDS = ("delete", *PLAIN_VALUES, *RAW_VALUES, "truncate_list")
STRUCTURAL_KINDS = ("deep_file", "huge_int_file", "nan_file", "truncated", "surrogate_text", "control_text",
                    "not_utf8", "empty", "bom", "not_an_object", "top_list")


@dataclass(frozen=True)
class Case:
    """One mutated file: ``name`` says what was done where; ``data`` the bytes."""

    name: str
    data: bytes


def key_paths(value: Any, path: tuple = ()) -> Iterator[tuple]:
    """Every key path of ``value`` (lists: their first and last element only, so a record of
    thousands of ticks gives a few hundred paths)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield (*path, k)
            yield from key_paths(v, (*path, k))
    elif isinstance(value, list) and value:
        for i in sorted({0, len(value) - 1}):
            yield (*path, i)
            yield from key_paths(value[i], (*path, i))


def _copy(value: Any) -> Any:
    return json.loads(json.dumps(value))


def _mutation(kind: str) -> tuple[Any, dict[str, str]]:
    """What ``kind`` does to a parent (dict or list) at its key, and the raw tokens to put in."""
    raw: dict[str, str] = {}

    def change(parent: Any, last: Any) -> None:
        if kind == "delete":
            del parent[last]
        elif kind == "truncate_list":
            v = parent[last]
            parent[last] = v[: len(v) // 2] if isinstance(v, (list, str)) else []
        elif kind in RAW_VALUES:
            parent[last] = token
        else:
            parent[last] = PLAIN_VALUES[kind]

    token = _RAW.format(0)
    if kind in RAW_VALUES:
        raw[json.dumps(token)] = RAW_VALUES[kind]
    return change, raw


def _set(rec: Any, path: tuple, kind: str) -> tuple[Any, dict[str, str]]:
    """A copy of ``rec`` with the value at ``path`` mutated by ``kind``; the raw tokens to put in."""
    rec = _copy(rec)
    parent = rec
    for k in path[:-1]:
        parent = parent[k]
    change, raw = _mutation(kind)
    change(parent, path[-1])
    return rec, raw


def _dump(rec: Any, raw: dict[str, str], text: str | None = None) -> bytes:
    if text is None:
        text = json.dumps(rec, indent=1, ensure_ascii=False)
    for token, value in raw.items():
        text = text.replace(token, value)
    return text.encode("utf-8", "surrogatepass")


class _Indented:
    """``json.dumps(value, indent=1, ensure_ascii=False)`` of records that are one base record but at one
    key path, byte for byte, without encoding the whole record again for every case (Python's encoder
    with an indent, about 9 ms for a 41 KB record): each subtree off the path is encoded once and reused,
    its lines indented by its depth (a nested value's text is its own text with the depth's spaces after
    every newline; a JSON string holds no newline of its own)."""

    def __init__(self) -> None:
        self._memo: dict[int, tuple[Any, str]] = {}

    def value(self, value: Any, level: int) -> str:
        if not (isinstance(value, (dict, list)) and value):
            return json.dumps(value, ensure_ascii=False)
        held = self._memo.get(id(value))
        if held is None or held[0] is not value:
            held = self._memo[id(value)] = (value, json.dumps(value, indent=1, ensure_ascii=False))
        return held[1].replace("\n", "\n" + " " * level) if level else held[1]

    def container(self, items: list[tuple[Any, str]], is_dict: bool, level: int) -> str:
        """A dict's or list's text at ``level`` from its items' texts (keys None for a list)."""
        opener, closer = "{}" if is_dict else "[]"
        if not items:
            return opener + closer
        inner = "\n" + " " * (level + 1)
        parts = [f"{json.dumps(k, ensure_ascii=False)}: {t}" if is_dict else t for k, t in items]
        return opener + inner + ("," + inner).join(parts) + "\n" + " " * level + closer

    def along(self, node: Any, path: tuple, change: Any, level: int = 0) -> str:
        """The text of ``node`` with ``change(parent_copy)`` applied to the parent of ``path``'s last key."""
        if len(path) == 1:
            node = dict(node) if isinstance(node, dict) else list(node)
            change(node)
        is_dict = isinstance(node, dict)
        keys = list(node) if is_dict else range(len(node))
        items = [(k, self.along(node[k], path[1:], change, level + 1) if len(path) > 1 and k == path[0]
                  else self.value(node[k], level + 1)) for k in keys]
        return self.container(items, is_dict, level)


def semantic_cases(rec: dict[str, Any]) -> list[tuple[tuple, str]]:
    """Every ``(key path, kind)`` of the semantic mutations of ``rec`` (the full set; a test samples it)."""
    out = []
    for path in key_paths(rec):
        for kind in SEMANTIC_KINDS:
            if kind == "delete" and isinstance(path[-1], int):
                continue
            out.append((path, kind))
    return out


def semantic_case(rec: dict[str, Any], path: tuple, kind: str, indented: _Indented | None = None) -> Case:
    """The case of ``kind`` at ``path``; with ``indented`` (one for all the cases of a base) its text is
    made from the base's subtrees, the same bytes."""
    name = f"{kind} at {'.'.join(map(str, path))}"
    if indented is None:
        mutated, raw = _set(rec, path, kind)
        return Case(name, _dump(mutated, raw))
    change, raw = _mutation(kind)
    return Case(name, _dump(None, raw, indented.along(rec, path, lambda parent: change(parent, path[-1]))))


def structural_case(text: str, kind: str, rng: random.Random) -> Case:
    """A mutation of the whole file's text."""
    if kind == "deep_file":
        data = ("[" * 200_000 + "]" * 200_000).encode()
    elif kind == "huge_int_file":
        data = text.replace('"seed": ', '"seed": ' + "1" * 5000 + "0" * 0 + ", \"_x\": ", 1).encode()
    elif kind == "nan_file":
        data = text.replace('"t_ms": ', '"t_ms": NaN, "_x": ', 1).encode()
    elif kind == "truncated":
        data = text.encode()[: rng.randrange(1, len(text))]
    elif kind == "surrogate_text":
        data = text.replace('"participant_id": "', '"participant_id": "\\udc80', 1).encode()
    elif kind == "control_text":
        data = text.replace('"participant_id": "', '"participant_id": "\\u001b]0;x\\u0007\\u001b[2J', 1).encode()
    elif kind == "not_utf8":
        data = text.encode()[:100] + b"\xff\xfe" + text.encode()[100:]
    elif kind == "empty":
        data = b""
    elif kind == "bom":
        data = b"\xef\xbb\xbf" + text.encode()
    elif kind == "not_an_object":
        data = b'"a string"'
    else:  # top_list
        data = ("[" + text + "]").encode()
    return Case(kind, data)


def record_cases(rec: dict[str, Any], n: int, seed: int, prefix: str = "m") -> list[Case]:
    """``n`` cases of ``rec`` (fewer if it has fewer mutations): every structural kind once and a
    few truncations, then semantic mutations drawn with ``seed``. Case ``k`` holds the session id
    ``<prefix><k>`` (unless its mutation is of the id), so that a reader of many cases at once reads
    each as its own session."""
    rng = random.Random(seed)
    pool = semantic_cases(rec)
    kinds = [*STRUCTURAL_KINDS, *["truncated"] * 4]
    chosen = rng.sample(pool, min(len(pool), max(0, n - len(kinds))))
    out = []
    indented = _Indented()
    for k, kind in enumerate(kinds):
        text = indented.along({**rec, "session_id": None}, ("session_id",),
                              lambda parent, k=k: parent.update(session_id=f"{prefix}{k}"))
        out.append(structural_case(text, kind, rng))
    for k, (path, kind) in enumerate(chosen, len(kinds)):
        out.append(semantic_case({**rec, "session_id": f"{prefix}{k}"}, path, kind, indented))
    return out[:n]


# --- protocols -----------------------------------------------------------------------------------

#: TOML values that may stand at a key; raw text, put after ``key = ``
TOML_VALUES = {
    "string": '"x"', "newline_name": '"pilot\\n"', "control": '"\\u001b]0;x\\u0007"', "empty": '""',
    "int": "3", "zero": "0", "negative": "-1", "huge_int": "9" * 5000, "big": "99999999999", "float": "2.5",
    "inf": "inf", "nan": "nan", "bool": "true", "array": "[1, 2]", "empty_array": "[]", "table": "{ a = 1 }",
    "deep": "[" * 100_000 + "]" * 100_000, "date": "1979-05-27", "long_string": '"' + "a" * 200 + '"',
}


def _toml_keys(text: str) -> list[int]:
    """The lines of ``text`` that are ``key = value`` lines on one line."""
    out = []
    for k, line in enumerate(text.splitlines()):
        s = line.strip()
        if "=" in s and not s.startswith(("#", "[")) and s.count('"""') == 0:
            out.append(k)
    return out


def protocol_cases(text: str, n: int, seed: int) -> list[Case]:
    """``n`` mutations of a protocol's text: a value replaced by another kind, a line deleted or
    duplicated, a table header repeated or removed, the file truncated, a deep or huge value in a
    new key; drawn with ``seed``."""
    rng = random.Random(seed)
    lines = text.splitlines()
    keys = _toml_keys(text)
    tables = [k for k, line in enumerate(lines) if line.strip().startswith("[")]
    out = [Case("deep_file", ("x = " + "[" * 200_000 + "]" * 200_000).encode()),
           Case("huge_int_file", ("demos = " + "9" * 5000).encode()),
           Case("not_utf8", text.encode()[:50] + b"\xff" + text.encode()[50:]),
           Case("empty", b"")]
    while len(out) < n:
        op = rng.choice(("value", "value", "value", "delete", "duplicate", "table", "truncate"))
        new = list(lines)
        if op == "value" and keys:
            k = rng.choice(keys)
            vkind = rng.choice(list(TOML_VALUES))
            key = new[k].split("=", 1)[0]
            new[k] = f"{key}= {TOML_VALUES[vkind]}"
            name = f"{vkind} at line {k + 1} ({key.strip()})"
        elif op == "delete":
            k = rng.randrange(len(new))
            del new[k]
            name = f"line {k + 1} deleted"
        elif op == "duplicate":
            k = rng.randrange(len(new))
            new.insert(k, new[k])
            name = f"line {k + 1} twice"
        elif op == "table" and tables:
            k = rng.choice(tables)
            new[k] = rng.choice(("[games]", "[[defaults]]", "[survey.x]", "[[games.x]]", ""))
            name = f"table at line {k + 1} changed to {new[k]!r}"
        else:
            cut = rng.randrange(1, len(text))
            out.append(Case(f"truncated at {cut}", text[:cut].encode()))
            continue
        out.append(Case(name, ("\n".join(new) + "\n").encode()))
    return out
