"""The report on a small hand-made data set whose answers were computed by hand."""

from __future__ import annotations

import csv
import io
import json

import pytest

from bibr_tui.cli import main
from bibr_tui.study import report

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


@pytest.fixture
def hand_made(data_dir):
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
    return data_dir


def test_exclusions_are_counted_and_unreadable_files_named(hand_made):
    loaded = report.load_sessions(hand_made)
    rep = report.build(loaded, motion="cells")
    assert rep["excluded"] == {"unreadable": 3, "simulated_sessions": 1, "unfinished_sessions": 1,
                               "play_sessions": 0, "other_motion_sessions": 0, "practice_games": 1,
                               "games_not_finished": 0}
    # version-1 files are the cells model: a pixel-world report counts them as another motion model
    pixels = report.build(loaded)
    assert pixels["excluded"]["other_motion_sessions"] == len(loaded.sessions) > 0
    assert pixels["included"]["between_sessions"] == pixels["included"]["within_sessions"] == 0
    reasons = {u["path"].rsplit("/", 1)[1]: u["reason"] for u in rep["unreadable"]}
    assert reasons["old.json"].startswith("schema_version 0")
    assert reasons["dir.json"] == "not a regular file"
    assert reasons["broken.json"].startswith("not valid JSON")
    assert (hand_made / "sessions" / "broken.json").read_text() == '{"schema_version": 1, "games": [', "untouched"


def test_table_1_by_hand(hand_made):
    p = report.build(report.load_sessions(hand_made), motion="cells")["pilot"]
    bd, br = p["bibr"]["demonstrations"], p["bibr"]["rollouts"]
    assert bd["count"] == 2
    assert (bd["steps"]["mean"], bd["steps"]["sem"]) == (11.0, pytest.approx(1.0))
    assert bd["steps"]["half_width"] == pytest.approx(1.96), "Table I's ± is 1.96 x SEM"
    assert br["success_percent"] == {"n": 1, "successes": 0, "mean": 0.0, "sem": 0.0, "half_width": 0.0,
                                     "interval": "1.96binomial"}
    assert p["bibr"]["subjects"] == p["joint"]["subjects"] == 1
    assert (bd["turns"]["mean"], bd["bumps"]["mean"]) == (2.0, 1.0)
    assert br["count"] == 1 and br["success_percent"]["mean"] == 0.0 and br["success_rate"]["mean"] == 0.5
    assert (br["steps"]["mean"], br["bumps"]["mean"]) == (15.0, 2.0)
    jd, jr = p["joint"]["demonstrations"], p["joint"]["rollouts"]
    assert (jd["count"], jd["steps"]["mean"], jd["turns"]["mean"], jd["bumps"]["mean"]) == (1, 25.0, 5.0, 2.0)
    assert (jr["success_percent"]["mean"], jr["success_rate"]["mean"], jr["steps"]["mean"]) == (100.0, 1.0, 23.0)


def test_figures_3_to_7_by_hand(hand_made):
    f = report.build(report.load_sessions(hand_made), motion="cells")["factorial"]["tiny"]
    b, j = f["bibr"], f["joint"]
    assert (b["subjects"], b["first_full_round"], b["first_full_round_success"], b["final_success"]) == (2, 2, 0.5, 0.5)
    assert (j["subjects"], j["first_full_round"], j["first_full_round_success"], j["final_success"]) == (2, 1, 0.5, 1.0)
    assert (b["steps"]["mean"], b["steps"]["half_width"]) == (11.0, None)
    assert j["steps"]["mean"] == 9.0 and j["steps"]["half_width"] == pytest.approx(1.96)
    assert j["turns"]["mean"] == 1.5 and j["turns"]["half_width"] == pytest.approx(0.98)
    assert b["difficulty"]["mean"] == 3.0 and b["difficulty"]["half_width"] == pytest.approx(12.7062, abs=1e-4)
    assert j["difficulty"]["mean"] == 4.0
    # coverage counts the demonstrated block(s) only: in B's BIBR round 1 only agent 0 is the person's
    # (it stays on (1,1)); agent 1's (2,1) (2,2) are not counted. A: (1,1) (1,2) (1,3); B: (1,1)
    assert b["coverage"]["pooled"] == 0.3 and j["coverage"]["pooled"] == 0.6
    assert (b["coverage"]["visited_positions"], b["coverage"]["allowable_positions"]) == (3, 10)
    assert b["coverage"]["units"] == "cells"
    assert b["coverage"]["per_subject"]["mean"] == pytest.approx(0.2)
    assert j["coverage"]["per_subject"]["mean"] == pytest.approx(0.4)
    t = f["tests"]
    assert t["first_full_round_success"]["p"] == pytest.approx(1.0)
    assert t["final_success"]["p"] == pytest.approx(1.0)
    assert t["steps"]["p"] is None, "one BIBR value: no Welch test"
    assert t["difficulty"]["u"] == 1.0


def test_heat_map_is_drawn_from_the_coverage_counts(hand_made):
    rep = report.build(report.load_sessions(hand_made), motion="cells")
    # cells model: one position per cell, the value is the number of complete demonstrations there
    assert rep["_heat"]["tiny"]["bibr"] == {(1, 1): 2, (1, 2): 1, (1, 3): 1}
    assert rep["_heat"]["tiny"]["joint"] == {(1, 1): 2, (1, 2): 1, (1, 4): 1, (1, 5): 1, (2, 1): 2, (2, 2): 1}


def test_simulated_sessions_only_when_asked(hand_made):
    rep = report.build(report.load_sessions(hand_made), include_simulated=True, motion="cells")
    assert rep["factorial"]["tiny"]["joint"]["subjects"] == 3 and rep["excluded"]["simulated_sessions"] == 0


def test_csv_is_one_tidy_row_per_episode(hand_made, capsys):
    assert main(["report", "--data-dir", str(hand_made), "--format", "csv"]) == 0
    out = capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO(out.out)))
    assert tuple(rows[0]) == report.CSV_COLUMNS
    # finished, non-simulated sessions A B C D W: episodes counted by hand
    assert len(rows) == (2 + 3) + (2 + 1) + (1 + 1) + (2 + 1 + 1) + (3 + 1 + 1 + 1)
    assert {r["practice"] for r in rows if r["session"] == "A" and r["game"] == "practice"} == {"True"}
    assert "skipped" in out.err and "broken.json" in out.err


def test_json_has_the_documented_keys(hand_made, capsys):
    assert main(["report", "--data-dir", str(hand_made), "--format", "json", "--motion", "cells"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("subjects", "first_full_round_success", "final_success"):
        assert key in rep["factorial"]["tiny"]["bibr"]
    assert set(rep["pilot"]["joint"]) == {"subjects", "demonstrations", "rollouts", "time"}
    assert {r["id"] for r in rep["paper"]} >= {"table1.learned.success_percent", "fig7.coverage.asymmetric"}


def test_text_shows_tables_and_heat_maps_and_text_literally(hand_made, capsys):
    for name in "ABCD":
        f = hand_made / "sessions" / f"{name}.json"
        f.write_text(f.read_text().replace('"map": "tiny"', '"map": "[red]tiny[/red]"'))
    assert main(["report", "--data-dir", str(hand_made), "--motion", "cells"]) == 0
    out = capsys.readouterr().out
    for title in ("Table I", "Fig. 3", "Fig. 4", "Fig. 7"):
        assert title in out
    assert "[red]tiny[/red]" in out, "names from the files are printed as they are, never as markup"
    heat = out[out.index("Fig. 7"):]
    assert "##" in heat and any(shade in heat for shade in "░▒▓█")
