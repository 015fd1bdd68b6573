"""The small-file scan of ``loads_json`` (``safe_io.json_scan_exact``, C speed) against the pure-Python
one it replaced (``nesting_depth`` then ``json.loads`` with a Python hook per number): for every input
the same outcome, the value read (its ``repr``: types, order, ``-0.0``) or the same refusal, of the same
class with the same message.

The inputs: the readers' fuzz corpus (tests/fuzz_cases.py) of the two version-1 records, the two
version-3 records and the two report goldens of tests/data (every structural kind, and semantic
mutations at random key paths), each case whole (its first 64 KiB if longer: the small files this
path reads) and cut to a random length; random texts over the
characters that matter to the two scans (brackets, quotes, backslashes, digits, exponents, signs, a
lone surrogate); and hand-made hostile ones. The old path is run with the pieces of ``safe_io`` it was
made of, so a change to a bound changes both sides. Each test counts its cases.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzz_cases
from bibr_tui import safe_io
from bibr_tui.safe_io import MAX_DEPTH, json_scan_exact, loads_json, nesting_depth

DATA = Path(__file__).parents[1] / "data"
BASES = [DATA / "v1" / "sim-tiny-v1-3-001.json", DATA / "v1" / "sim-tiny-v1-3-002.json",
         DATA / "v3" / "sim-tiny-multi-4-001.json", DATA / "v3" / "sim-tiny-multi-k2-4-001.json",
         DATA / "golden" / "report" / "report.json", DATA / "golden" / "report" / "paper-rows.json"]
SMALL = 1 << 16  # the texts loads_json scans without numpy


def old_loads_json(data: bytes | str, max_depth: int = MAX_DEPTH):
    """``loads_json`` as it read a text of at most 64 KiB before the exact scan: the Python scan of the
    nesting, then every number through its hook."""
    text = bytes(data).decode("utf-8") if isinstance(data, (bytes, bytearray)) else data
    safe_io._check_depth(text, max_depth, comments=False)
    return json.loads(text, parse_int=safe_io._bounded_int, parse_float=safe_io._finite_float,
                      parse_constant=safe_io._no_constant)


def outcome(read, data):
    try:
        return "value", repr(read(data))
    except RecursionError:  # neither may recurse: the depth is checked first
        return "recursion", ""
    except Exception as exc:  # noqa: BLE001 (the class and message are compared)
        return type(exc).__name__, str(exc)


@pytest.fixture(autouse=True)
def _small_path_for_every_size(monkeypatch):
    """Every text through the small-file path, whatever its length (the corpus holds files of 400 KB)."""
    monkeypatch.setattr(safe_io, "_VECTOR_SCAN_BYTES", 1 << 30)


def differences(inputs) -> tuple[int, list[str]]:
    n, bad = 0, []
    for name, data in inputs:
        n += 1
        new, old = outcome(loads_json, data), outcome(old_loads_json, data)
        if new != old:
            bad.append(f"{name}: new {new[0]} {new[1][:80]!r}, old {old[0]} {old[1][:80]!r}")
    return n, bad


def corpus(bases, per_base: int):
    rng = random.Random(23)
    for k, path in enumerate(bases):
        rec = json.loads(path.read_text())
        if isinstance(rec, list):
            rec = {"rows": rec}
        for case in fuzz_cases.record_cases(rec, per_base, seed=k):
            data = case.data
            if len(data) > SMALL:  # a 200,000-deep value: its first 64 KiB, as a small file holds it
                data = data[:rng.randrange(SMALL // 2, SMALL)]
            yield f"{path.name} {case.name}", data
            if len(data) > 1:
                cut = rng.randrange(1, len(data))
                yield f"{path.name} {case.name} cut at {cut}", data[:cut]


@pytest.mark.parametrize("bases, per_base, count", [
    pytest.param(BASES[:1], 40, 79, id="one record"),
    pytest.param(BASES, 60, 714, id="every file", marks=pytest.mark.slow),
])
def test_the_fuzz_corpus_reads_the_same(bases, per_base, count):
    """The first case is in the README's line (about 1 s); the second, six times the bases and half as
    many cases again (12 CPU s), is ``slow``: the same test on more of the corpus."""
    n, bad = differences(corpus(bases, per_base))
    assert n == count and not bad, f"{len(bad)} of {n} cases differ:\n" + "\n".join(bad[:20])


HOSTILE = [
    "", " ", "[", "]", "][", "]]]" + "[" * 70, "[" * 65 + "]" * 65, "[" * 64 + "]" * 64, "[" * 66,
    "[" * 64 + "]" * 70 + "[" * 64, "{" * 40 + "[" * 25 + "]" * 25 + "}" * 40, '"' + "[" * 100,
    '\\"' + "[" * 70, '["\\\\"' + "[" * 70 + "]" * 70 + "]", '["\\"' + "[" * 70 + '"]', '"\\',
    '["a\\\\\\"' + "[" * 70 + '"]', '[1e999]', '[1E+308]', '[1.5e300]', '[-2.5e99]', '[1e99, 2e-999]',
    "[" + "1" * 64 + "]", "[" + "1" * 65 + "]", "[-" + "9" * 65 + "]", "[0." + "1" * 65 + "]",
    '["' + "1" * 80 + '", 1e5]', '["e999", 1"x"e999]', '[1e' + "9" * 70 + ']', "[NaN]", "[-Infinity]",
    '{"a": [Infinity]}', '{"a": 1} 1e999', '[1, 1e999 "x"', '[1,,1e999]', "\ufeff[1]", '"\ud800"',
    '["\ud800", ' + "[" * 70 + "]" * 70 + "]", "[\ud800" + "[" * 70, '["\\ud800x"]', "[\x00]",
    '["\x1b]0;x\x07"]', "[1]]]]" + "[" * 80, '{"k": "' + "[" * 100 + '\\"", "v": ' + "[" * 70 + "]" * 70 + "}",
]


def test_hostile_texts_read_the_same():
    cases = [(f"hostile {k}", t) for k, t in enumerate(HOSTILE)]
    cases += [(f"hostile {k} as bytes", t.encode("utf-8", "surrogatepass")) for k, t in enumerate(HOSTILE)]
    n, bad = differences(cases)
    assert n == 2 * len(HOSTILE) and not bad, "\n".join(bad)


@settings(max_examples=1500, deadline=None, database=None)
@given(st.text(alphabet='[]{}"\\ 019e+-.,:aE\ud800', max_size=120))
def test_random_texts_read_the_same(s):
    assert outcome(loads_json, s) == outcome(old_loads_json, s)
    raw = s.encode("utf-8", "surrogatepass")
    assert json_scan_exact(s, raw)[0] == nesting_depth(s)


@settings(max_examples=300, deadline=None, database=None)
@given(st.integers(0, 2**32), st.integers(1, 8))
def test_mutated_json_reads_the_same(seed, edits):
    """A valid JSON text with a few characters inserted, deleted or replaced (brackets, quotes,
    backslashes, digits): depths near the bound, numbers near theirs."""
    rng = random.Random(seed)
    depth = rng.choice((3, 20, MAX_DEPTH - 1, MAX_DEPTH, MAX_DEPTH + 1))
    value: object = [rng.choice((1, -0.0, 1.5e99, "a\\\"[", "e", 10**63))]
    for _ in range(depth - 1):
        value = {"k": value} if rng.random() < 0.5 else [value, rng.choice(('"', "\\", "]", 7))]
    chars = list(json.dumps(value))
    for _ in range(edits):
        at = rng.randrange(len(chars) + 1)
        op = rng.choice(("insert", "delete", "replace"))
        new = rng.choice('[]{}"\\9e-')
        if op == "insert":
            chars.insert(at, new * rng.choice((1, 1, 3, 70)))
        elif chars:
            at = min(at, len(chars) - 1)
            chars[at:at + 1] = [] if op == "delete" else [new]
    text = "".join(chars)
    assert outcome(loads_json, text) == outcome(old_loads_json, text)
    assert json_scan_exact(text, text.encode("utf-8", "surrogatepass"))[0] == nesting_depth(text)
