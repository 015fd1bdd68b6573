"""Assigning a participant to a condition.

- ``random`` (the paper, §V-C: "we randomly assign each participant (with equal
  probability)"): a draw from the session seed;
- ``balanced``: permuted blocks. The data dir keeps, per protocol, a file
  ``assignment/<protocol>.json`` with the current block (each condition
  ``BLOCK_REPEATS`` times, shuffled) and how far it has been used; every new
  participant takes the next slot. The file is read and rewritten under a file
  lock (filelock), so two instances sharing a data dir never hand out the same
  slot, and after every full block each condition has been given equally often.

A slot counts once its session is *finished*. A slot whose session did not finish
and is not open in any bibr-tui (its lock is free) — a participant who quit after
the welcome screen, or part-way — is released once it is ``RELEASE_AFTER_S`` old,
and its condition goes to the next participants first, so the blocks stay
balanced over completed sessions. (A released session that a researcher later
resumes and finishes then counts on top: the log says which slots were released.)
"""

from __future__ import annotations

import json
import os
import random
import secrets
from pathlib import Path

from bibr_tui.errors import AssignmentMismatch, AssignmentStateError, BadId, BibrError, LockFailed, SessionBusy
from bibr_tui.records import MAX_SESSION_BYTES
from bibr_tui.records.store import atomic_write_text

#: the largest assignment state read (a line per participant: some 150 bytes each)
MAX_STATE_BYTES = 16 * 2**20


BLOCK_REPEATS = 2
LOCK_TIMEOUT_S = 30
#: A slot younger than this is never released (its session may not have written its first file yet).
RELEASE_AFTER_S = 15 * 60


def _is_released(data_dir: Path, entry: dict, now: float) -> bool:
    """The entry's session did not finish and nobody has it open, and it is old enough to say so."""
    from datetime import datetime

    from bibr_tui.records.store import SessionStore, release_lock

    when = entry.get("at")
    if not isinstance(when, str) or entry.get("condition") is None:
        return False
    try:
        age = now - datetime.fromisoformat(when.replace("Z", "+00:00")).timestamp()
    except ValueError:
        return False
    if age < RELEASE_AFTER_S:
        return False
    store = SessionStore(Path(data_dir))
    try:
        path = store.path_for(str(entry["session_id"]))
    except (KeyError, BadId):
        return False  # not a session id: keep the slot; a person should look at it
    if os.path.lexists(path):
        from bibr_tui.safe_io import read_json_file

        try:  # bounded (a regular file, its size, nesting, integers): a hostile file is a problem, not a crash
            rec = read_json_file(path, MAX_SESSION_BYTES)
        except (OSError, ValueError, BibrError):
            return False  # unreadable: keep the slot; a person should look at it
        if not isinstance(rec, dict) or rec.get("finished_at"):
            return False
    try:
        lock = store.lock(entry["session_id"])
    except (SessionBusy, LockFailed, BadId, OSError):
        return False  # open in a running bibr-tui (or its lock cannot be taken)
    release_lock(lock)  # and its owner file: the session was never this process's
    return True


def _read_state(path: Path) -> dict:
    """The assignment state of ``path``, read within bounds and checked; AssignmentStateError naming the file
    and the problem (it is then left as it is: nobody is assigned from a state that cannot be trusted)."""
    from bibr_tui.safe_io import read_json_file

    try:
        state = read_json_file(path, MAX_STATE_BYTES)
    except OSError as exc:
        raise AssignmentStateError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    except (ValueError, BibrError) as exc:  # not JSON, too deep, too large, not a regular file
        raise AssignmentStateError(f"{path}: {exc}; balanced assignment cannot go on until a person looks at "
                                   "it (it is left as it is)") from None
    ints = ("seed", "blocks", "position")
    if not (isinstance(state, dict) and all(type(state.get(k)) is int for k in ints)
            and isinstance(state.get("block"), list) and isinstance(state.get("assigned"), list)
            and all(isinstance(e, dict) for e in state["assigned"])
            and isinstance(state.get("reissue", []), list)):
        raise AssignmentStateError(f"{path}: not an assignment state (seed, blocks, position, block, assigned); "
                                   "balanced assignment cannot go on until a person looks at it")
    return state


def balanced_condition(data_dir: Path, protocol: str, conditions: tuple[str, ...], *, participant: str,
                       session_id: str) -> str:
    from filelock import FileLock  # only balanced protocols pay for it

    folder = Path(data_dir) / "assignment"
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = folder / f"{protocol}.json"
    with FileLock(str(path) + ".lock", timeout=LOCK_TIMEOUT_S, mode=0o600):
        if path.exists():
            state = _read_state(path)
            if state.get("conditions") != list(conditions):
                raise AssignmentMismatch(f"{path}: kept for conditions {state.get('conditions')}, not {list(conditions)}")
        else:
            state = {"protocol": protocol, "conditions": list(conditions), "seed": secrets.randbits(31),
                     "blocks": 0, "block": [], "position": 0, "assigned": []}
        import time

        from bibr_tui.records.store import utc_now

        now = time.time()
        state.setdefault("reissue", [])
        for entry in state["assigned"]:
            if not entry.get("released") and _is_released(data_dir, entry, now):
                entry["released"] = utc_now()
                state["reissue"].append(entry["condition"])
        if state["reissue"]:
            condition = state["reissue"].pop(0)
            state["assigned"].append({"participant": participant, "session_id": session_id, "condition": condition,
                                      "at": utc_now(), "reissued": True})
            atomic_write_text(path, json.dumps(state, indent=1))
            return condition
        if state["position"] >= len(state["block"]):
            block = [c for c in conditions for _ in range(BLOCK_REPEATS)]
            random.Random(f"{state['seed']}:{state['blocks']}").shuffle(block)
            state["blocks"] += 1
            state["block"] = block
            state["position"] = 0
        condition = state["block"][state["position"]]
        state["position"] += 1
        state["assigned"].append({"participant": participant, "session_id": session_id, "condition": condition,
                                  "at": utc_now()})
        atomic_write_text(path, json.dumps(state, indent=1))
    return condition
