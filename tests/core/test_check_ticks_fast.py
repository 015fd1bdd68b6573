"""check_record's fast tests of an episode's ticks and of a demonstration's key presses
(bibr_tui/records/read.py, ``_TICKS_OK`` and ``_keys_ok``) decide exactly what the specs decide
(``_block_specs(n).tick`` and ``.key``, walked by ``_fields``): the fast test is what lets a record through,
the spec walk only words the first problem, so a tick the spec refuses and the fast test passed would hand
a reader a value it indexes wrongly. Every tick (key press) here is one key of a valid one replaced by a
JSON value of a catalogue (or removed, or one element of a list replaced), for 2, 3 and 4 blocks; and a
hypothesis search over arbitrary JSON values."""

from __future__ import annotations

import copy

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bibr_tui.records.read import _TICKS_OK, _Bad, _block_specs, _fields, _keys_ok

#: JSON values of every type, near each bound the spec has (0, 2**63, the actions, the controllers, pairs)
CATALOGUE = [None, True, False, 0, 1, -1, 0.0, -0.5, 2.5, 2**63 - 1, 2**63, -(2**63), "", "up", "u", "ab",
             "human", "done", "hold", [], {}, [0], [0, 1], [1, 2, 3], [True, 0], [0, 1.0], [[0, 0]],
             [[0, 0], [1, 1]], [[0, 0], [1, 1], [2, 2]], [[0, True], [1, 1]], [[0, -1], [1, 1]],
             [[2**63, 0], [1, 1]], [2**63 - 1, 0], [0, 2**63], [-1, 0], [2**62, 2**62], [[0, 0], "ab"], ["up", None], [None, None], ["up", "down", "left"],
             ["human", "policy"], ["human", None], [True, False], [False, 1], {"up": 1, "down": 2},
             {"human": 1, "policy": 2}, {"ab": 1, "cd": 2}, [["up"], "down"], [{"a": 1}, "up"]]


def _tick(n: int) -> dict:
    return {"t_ms": 20.0, "positions": [[k, k + 1] for k in range(n)], "actions": ["up", *[None] * (n - 1)],
            "controllers": ["human", *["policy"] * (n - 1)], "bumped": [False] * n, "blocked": [True] * n}


def _spec_passes(tick, n: int, spec: str = "tick") -> bool:
    try:
        _fields(tick, getattr(_block_specs(n), spec), "t")
    except _Bad:
        return False
    return True


def _variants(n: int):
    base = _tick(n)
    yield base
    for key in base:
        gone = dict(base)
        del gone[key]
        yield gone
        for v in CATALOGUE:
            yield {**base, key: copy.deepcopy(v)}
        for k in range(n if type(base[key]) is list else 0):
            for v in CATALOGUE:
                changed = copy.deepcopy(base)
                changed[key][k] = copy.deepcopy(v)
                yield changed
    yield from (copy.deepcopy(v) for v in CATALOGUE)  # a tick that is no object
    yield {**base, "extra": [1]}  # keys the spec does not know are left alone


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_fast_tick_test_decides_as_the_spec(n):
    checked = 0
    for tick in _variants(n):
        assert _TICKS_OK[n]([tick]) is _spec_passes(tick, n), tick
        assert _TICKS_OK[n]([_tick(n), tick, _tick(n)]) is _spec_passes(tick, n), tick
        checked += 1
    assert checked > 700
    assert _TICKS_OK[n]([]) is True


_json = st.recursive(st.none() | st.booleans() | st.integers(-(2**64), 2**64) | st.floats(allow_nan=False)
                     | st.sampled_from(["up", "down", "left", "right", "human", "policy", "arbitrary", "hold",
                                        "done", "x"]),
                     lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=2), inner,
                                                                                 max_size=2), max_leaves=8)
_keys = ["t_ms", "positions", "actions", "controllers", "bumped", "blocked"]


@settings(max_examples=400, deadline=None)
@given(st.integers(2, 4), st.dictionaries(st.sampled_from(_keys), _json), st.booleans())
def test_any_json_tick_is_decided_as_the_spec_decides_it(n, changes, drop):
    tick = {**_tick(n), **changes}
    if drop and changes:
        del tick[next(iter(changes))]
    assert _TICKS_OK[n]([tick]) is _spec_passes(tick, n)


def _key(n: int) -> dict:
    return {"t_ms": 12.5, "key": "w", "block": n - 1, "typed": "w", "physical": "w"}


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_fast_key_test_decides_as_the_spec(n):
    base = _key(n)
    variants = [base, {"t_ms": 0, "key": ""}, *(copy.deepcopy(v) for v in CATALOGUE)]
    for key in base:
        variants.append({k: v for k, v in base.items() if k != key})
        variants += [{**base, key: copy.deepcopy(v)} for v in CATALOGUE + [n, n - 1, 0.0, -0.0, 3, "block"]]
    for press in variants:
        want = _spec_passes(press, n, "key")
        assert _keys_ok([press], n) is want, press
        assert _keys_ok([_key(n), press], n) is want, press
    assert _keys_ok([], n) is True


_key_keys = ["t_ms", "key", "block", "typed", "physical"]


@settings(max_examples=300, deadline=None)
@given(st.integers(2, 4), st.dictionaries(st.sampled_from(_key_keys), _json), st.booleans())
def test_any_json_key_press_is_decided_as_the_spec_decides_it(n, changes, drop):
    press = {**_key(n), **changes}
    if drop and changes:
        del press[next(iter(changes))]
    assert _keys_ok([press], n) is _spec_passes(press, n, "key")
