"""The hand-made session records of the report's tests (tests/core/test_report.py, test_report_text.py):
version-1 records on the 2 x 5 map `tiny`, cells model; the answers are worked out in those tests."""

from __future__ import annotations

import json
import os
import time

ROWS = ["#######", "#A...a#", "#B...b#", "#######"]  # 10 free cells


def ep(kind, status, positions, steps=(1, 1), turns=(0, 0), bumps=(0, 0), success=None, rate=None):
    ticks = [{"t_ms": 100 * k, "positions": p, "actions": ["right", None], "controllers": ["human", "hold"],
              "bumped": [False, False], "blocked": [False, False]} for k, p in enumerate(positions[:-1])]
    d = {"kind": kind, "status": status, "start_positions": positions[0], "ticks": ticks,
         "final_positions": positions[-1],
         "metrics": {"steps": list(steps), "turns": list(turns), "bumps": list(bumps), "collisions": [0, 0]}}
    if kind == "demonstration":
        d["keys"] = []
    else:
        d.update(success=success, success_rate=rate, horizon=20, end_reason="success" if success else "loop")
    return d


def demo(cells0, cells1=None, **kw):
    """A complete demonstration in which agent 0 visits cells0 and agent 1 cells1 (same length)."""
    cells1 = cells1 or [(2, 1)] * len(cells0)
    return ep("demonstration", "complete", [[list(a), list(b)] for a, b in zip(cells0, cells1)], **kw)


FAIL = ep("rollout", "failure", [[[1, 1], [2, 1]], [[1, 1], [2, 1]]], steps=(1, 1), success=False, rate=0.0)


def rollout_ok(steps, turns):
    return ep("rollout", "success", [[[1, 1], [2, 1]], [[1, 5], [2, 5]]], steps=steps, turns=turns,
              success=True, rate=1.0)


def rnd(index, agents, demos, rollout):
    return {"index": index, "demonstrated_agents": agents, "demonstrations": demos, "rollout": rollout,
            "training": []}


def game(label, method, rounds, status, practice=False, map_name="tiny"):
    return {"label": label, "map": map_name, "map_sha256": "0" * 64, "map_rows": ROWS, "method": method,
            "practice": practice, "status": status, "rounds": rounds}


def session(sid, condition, games, *, protocol="factorial", survey=None, finished=True, simulated=False):
    return {"schema_version": 1, "session_id": sid, "participant_id": sid, "simulated": simulated,
            "protocol": protocol, "condition": condition, "seed": 1, "app_version": "t",
            "started_at": "2026-01-01T00:00:00Z", "finished_at": "2026-01-01T00:10:00Z" if finished else None,
            "settings": {"tick_ms": 100, "demos_per_round": 1, "max_rounds": 5, "n_estimators": 10},
            "games": games, "survey": survey}


def survey(rating):
    return {"ratings": {"g": rating}, "comments": {"g": ""}}


def write_hand_made(data_dir):
    """The hand-made data dir (tests/core/test_report_text.py's docstring lists what each session holds)."""
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    A = session("A", "bibr", [
        game("practice", "bibr", [rnd(1, [0], [demo([(1, 1), (1, 2)])], FAIL)], "rounds_exhausted", practice=True),
        game("g", "bibr", [rnd(1, [0], [demo([(1, 1), (1, 2), (1, 3)])], FAIL),
                           rnd(2, [1], [], rollout_ok((10, 12), (1, 3)))], "succeeded"),
    ], survey=survey(2))
    B = session("B", "bibr", [game("g", "bibr", [rnd(1, [0], [demo([(1, 1), (1, 1)], [(2, 1), (2, 2)])], FAIL),
                                                rnd(2, [1], [], FAIL)], "rounds_exhausted")], survey=survey(4))
    C = session("C", "joint", [game("g", "joint", [rnd(1, [0, 1], [demo([(1, 1), (1, 2)], [(2, 1), (2, 2)])],
                                                       rollout_ok((8, 8), (2, 2)))], "succeeded")], survey=survey(5))
    D = session("D", "joint", [game("g", "joint", [
        rnd(1, [0, 1], [demo([(1, 1), (1, 4), (1, 5)], [(2, 1), (2, 1), (2, 1)])], FAIL),
        rnd(2, [0, 1], [], FAIL),
        rnd(3, [0, 1], [], rollout_ok((9, 11), (0, 2)))], "succeeded")], survey=survey(3))
    W = session("W", "within", protocol="pilot", games=[
        game("pilot-bibr", "bibr", [rnd(1, [0], [
            demo([(1, 1), (1, 2)], steps=(10, 99), turns=(1, 0), bumps=(0, 0)),
            demo([(1, 1), (1, 2)], steps=(12, 50), turns=(3, 0), bumps=(2, 0)),
            {**demo([(1, 1), (1, 2)], steps=(5, 5)), "status": "abandoned"},
        ], ep("rollout", "failure", [[[1, 1], [2, 1]], [[1, 5], [2, 1]]], steps=(10, 20), bumps=(1, 3),
              success=False, rate=0.5))], "rounds_exhausted"),
        game("pilot-joint", "joint", [rnd(1, [0, 1], [demo([(1, 1), (1, 2)], steps=(20, 30), turns=(4, 6),
                                                           bumps=(1, 3))],
                                         ep("rollout", "success", [[[1, 1], [2, 1]], [[1, 5], [2, 5]]],
                                            steps=(22, 24), turns=(2, 2), success=True, rate=1.0))],
             "rounds_exhausted"),
    ])
    E = session("E", "joint", [game("g", "joint", [rnd(1, [0, 1], [], None)], "in_progress")], finished=False)
    F = session("F", "joint", [game("g", "joint", [rnd(1, [0, 1], [], rollout_ok((1, 1), (0, 0)))], "succeeded")],
                simulated=True)
    for s in (A, B, C, D, W, E, F):
        (folder / f"{s['session_id']}.json").write_text(json.dumps(s))
    (folder / "broken.json").write_text('{"schema_version": 1, "games": [')
    (folder / "old.json").write_text('{"schema_version": 0}')
    (folder / "dir.json").mkdir()
    (folder / ".A.json.x.tmp").write_text("{")
    # a leftover is a temporary file no save is writing: older than records.LIVE_WRITE_S
    old_enough = time.time() - 120
    os.utime(folder / ".A.json.x.tmp", (old_enough, old_enough))
    return data_dir


def tree_hashes(*roots):
    """sha256 of every file under the roots (and the names of the folders), to see that nothing changed."""
    import hashlib

    out = {}
    for root in roots:
        for p in sorted(root.rglob("*")):
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def write_two_laptops(hand_made, tmp_path):
    """laptop-1: the hand-made data dir; laptop-2: a byte-identical copy of C, a copy of D that differs
    (one more second recorded), a corrupt file and a session of its own (G, finished, between)."""
    lab = tmp_path / "lab"
    one = lab / "laptop-1"
    lab.mkdir()
    hand_made.rename(one)
    two = lab / "laptop-2" / "sessions"
    two.mkdir(parents=True)
    (two / "C.json").write_bytes((one / "sessions" / "C.json").read_bytes())
    d = json.loads((one / "sessions" / "D.json").read_text())
    d["finished_at"] = "2026-01-01T00:10:01Z"
    (two / "D.json").write_text(json.dumps(d))
    (two / "corrupt.json").write_bytes(b'{"schema_version": 1, "session_id": "X", \x00')
    g = json.loads((one / "sessions" / "C.json").read_text())
    g["session_id"] = g["participant_id"] = "G"
    (two / "G.json").write_text(json.dumps(g))
    return one, lab / "laptop-2"
