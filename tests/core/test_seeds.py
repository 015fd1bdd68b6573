"""Every random number of a session derives from its one recorded seed (bibr_tui/study/seeds.py).

The values below are the promise that a recorded session's seed gives the same forests, demonstrator
and order on any machine and in any later version: each was worked out with coreutils, not with
Python, from the documented rule (SHA-256 of "seed:purpose:path…", its first 4 bytes big-endian, the
top bit cleared)::

    printf '%s' '2026:forest:1:2' | sha256sum   # b0a9ac19… -> 0x30a9ac19 = 816426009
"""

from __future__ import annotations

import pytest

from bibr_tui.study.seeds import PURPOSES, derive


@pytest.mark.parametrize("args, expected", [
    ((2026, "forest", 1, 2), 816426009),     # sha256 b0a9ac19…: 0xb0a9ac19 & 0x7fffffff = 0x30a9ac19
    ((0, "demonstrator"), 1493737908),       # sha256 d908a1b4…: 0x5908a1b4
    ((7, "theta0", 3), 2137050385),          # sha256 ff60cd11…: 0x7f60cd11
])
def test_a_seed_is_the_documented_hash_on_every_machine(args, expected):
    assert derive(*args) == expected


def test_a_derived_seed_fits_scikit_learn_s_random_state():
    """31 bits: 0 <= seed < 2**31 (the top bit cleared), whatever the hash."""
    values = [derive(s, p, i) for s in range(20) for p in PURPOSES for i in range(3)]
    assert all(0 <= v < 2 ** 31 for v in values)
    assert max(values) >= 2 ** 30  # the 31st bit is used: not a narrower hash


def test_an_unknown_purpose_is_an_error_that_names_it():
    """A misspelt purpose would silently share a random stream with nothing (or, worse, collide):
    it is refused, with the tag in the message."""
    with pytest.raises(ValueError, match="unknown seed purpose 'forrest'"):
        derive(1, "forrest", 0)


def test_purposes_and_paths_give_independent_seeds():
    """The same session seed, another purpose or another path: another seed (the hash of another text)."""
    seeds = {derive(5, p, g, r) for p in PURPOSES for g in range(3) for r in range(5)}
    assert len(seeds) == len(PURPOSES) * 3 * 5
    assert derive(5, "forest", 1, 2) != derive(5, "forest", 12)  # "1:2" is not "12"
