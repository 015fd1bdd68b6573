"""Assigning a participant to a condition.

- ``random`` (the paper, §V-C: "we randomly assign each participant (with equal
  probability)"): a draw from the session seed;
- ``balanced``: permuted blocks. The data dir keeps, per protocol, a file
  ``assignment/<protocol>.json`` with the current block (each condition
  ``BLOCK_REPEATS`` times, shuffled) and how far it has been used; every new
  participant takes the next slot. The file is read and rewritten under a file
  lock (filelock), so two instances sharing a data dir never hand out the same
  slot, and after every full block each condition has been given equally often.
"""

from __future__ import annotations

import json
import random
import secrets
from pathlib import Path

from bibr_tui.study.records import atomic_write_text

BLOCK_REPEATS = 2
LOCK_TIMEOUT_S = 30


def balanced_condition(data_dir: Path, protocol: str, conditions: tuple[str, ...], *, participant: str,
                       session_id: str) -> str:
    from filelock import FileLock  # only balanced protocols pay for it

    folder = Path(data_dir) / "assignment"
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = folder / f"{protocol}.json"
    with FileLock(str(path) + ".lock", timeout=LOCK_TIMEOUT_S):
        if path.exists():
            state = json.loads(path.read_text(encoding="utf-8"))
            if state.get("conditions") != list(conditions):
                raise ValueError(f"{path}: kept for conditions {state.get('conditions')}, not {list(conditions)}")
        else:
            state = {"protocol": protocol, "conditions": list(conditions), "seed": secrets.randbits(31),
                     "blocks": 0, "block": [], "position": 0, "assigned": []}
        if state["position"] >= len(state["block"]):
            block = [c for c in conditions for _ in range(BLOCK_REPEATS)]
            random.Random(f"{state['seed']}:{state['blocks']}").shuffle(block)
            state["blocks"] += 1
            state["block"] = block
            state["position"] = 0
        condition = state["block"][state["position"]]
        state["position"] += 1
        state["assigned"].append({"participant": participant, "session_id": session_id, "condition": condition})
        atomic_write_text(path, json.dumps(state, indent=1))
    return condition
