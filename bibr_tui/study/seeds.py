"""Every random number of a session derives from its one recorded ``seed``.

``derive(seed, purpose, *path)`` hashes the session seed, a purpose tag and a
path (game index, round index, agent, ...) with SHA-256 and returns a 31-bit
integer: stable across Python and NumPy versions and machines, independent
between purposes, and small enough for scikit-learn's ``random_state``.
"""

from __future__ import annotations

import hashlib

PURPOSES = ("forest", "demonstrator", "order", "condition", "noise", "participant", "assignment", "bibr-first",
            "theta0", "replication", "pool", "ibr-order")


def derive(seed: int, purpose: str, *path: int) -> int:
    if purpose not in PURPOSES:
        raise ValueError(f"unknown seed purpose {purpose!r}")
    text = ":".join([str(int(seed)), purpose, *(str(int(p)) for p in path)])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "big") & 0x7FFF_FFFF
