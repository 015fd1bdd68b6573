"""The record's one upgrade (records/read.py) and its typed views (records/views.py)."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest

from bibr_tui.records.read import check_record, read_session, upgrade
from bibr_tui.records.views import SessionRecord
from bibr_tui.world.motion import CELLS, PIXELS
from builders import simulated_sessions

V1 = Path(__file__).parent.parent / "data" / "v1"
CELLS_JSON = {"motion": "cells", "cell_px": 1, "step_px": 1, "block_px": 1, "position_axes": ["row", "col"]}


def _v1(tmp_path, name="sim-tiny-v1-3-001.json") -> tuple[dict, dict]:
    """(the file's JSON as it is, the record read_session hands out) of a version-1 file."""
    path = tmp_path / name
    shutil.copy(V1 / name, path)
    raw = json.loads(path.read_text())
    rec, problem = read_session(path)
    assert problem is None
    return raw, rec


def test_a_version_1_record_is_read_in_the_current_shape_with_its_own_version(tmp_path):
    """Version 1 is the cells model at 100 ms (docs/data-format.md): its settings and every game get
    the cells model; the version stays the file's, nothing else is added or changed."""
    raw, rec = _v1(tmp_path)
    assert "motion" not in raw["settings"] and all("motion" not in g for g in raw["games"])
    assert rec["schema_version"] == 1
    assert rec["settings"] == {**raw["settings"], **CELLS_JSON}
    assert [g["motion"] for g in rec["games"]] == [CELLS_JSON] * len(raw["games"])
    for g_raw, g in zip(raw["games"], rec["games"]):
        assert {k: v for k, v in g.items() if k != "motion"} == g_raw
    assert {k: v for k, v in rec.items() if k not in ("settings", "games")} == \
        {k: v for k, v in raw.items() if k not in ("settings", "games")}
    assert check_record(rec) is None, "the upgraded record is a valid record"


def test_a_current_record_is_left_as_it_is_and_the_upgrade_is_idempotent(tmp_path):
    (rec,) = simulated_sessions(tmp_path, "pixels", seed=3)[:1]
    assert rec["schema_version"] == 2
    before = copy.deepcopy(rec)
    assert upgrade(rec) is rec and rec == before
    _raw, v1 = _v1(tmp_path)
    once = copy.deepcopy(v1)
    assert upgrade(v1) == once


def test_a_motion_model_without_position_axes_gets_its_models():
    rec = {"settings": {"motion": "pixels", "cell_px": 30, "step_px": 2, "block_px": 18},
           "games": [{"motion": {"motion": "cells", "cell_px": 1, "step_px": 1, "block_px": 1}}, {}]}
    upgrade(rec)
    assert rec["settings"]["position_axes"] == ["x", "y"]
    assert [g["motion"]["position_axes"] for g in rec["games"]] == [["row", "col"], ["row", "col"]]
    bare = upgrade({"games": []})
    assert bare["settings"] == CELLS_JSON, "no settings at all: the cells model, and nothing invented"


def test_the_views_number_episodes_as_replay_and_the_export_do(tmp_path):
    _raw, rec = _v1(tmp_path)
    s = SessionRecord.of(rec)
    assert (s.schema_version, s.session_id, s.finished) == (1, "sim-tiny-v1-3-001", True)
    assert [g.number for g in s.games] == list(range(1, len(rec["games"]) + 1))
    for g, g_raw in zip(s.games, rec["games"]):
        for r, r_raw in zip(g.rounds, g_raw["rounds"]):
            n = len(r_raw["demonstrations"])
            assert [(e.kind, e.number, e.attempt) for e in r.episodes] == \
                [("demonstration", k, k) for k in range(1, n + 1)] + [("rollout", n + 1, 1)] * (r_raw["rollout"] is not None)
            assert all((e.game, e.round) == (g.number, r.index) for e in r.episodes)
            assert r.episodes[0].ticks is r_raw["demonstrations"][0]["ticks"], "ticks are the record's own list"
    rollout = s.games[0].rounds[0].rollout
    assert rollout is not None and rollout.keys is None and rollout.end_reason == "loop"
    demo = s.games[0].rounds[0].demonstrations[0]
    assert demo.success is None and demo.horizon is None and len(demo.keys) == 5
    assert demo.metrics.steps == tuple(rec["games"][0]["rounds"][0]["demonstrations"][0]["metrics"]["steps"])
    assert len(s.episodes()) == sum(len(g.episodes()) for g in s.games)


def test_positions_and_units_of_the_two_motion_models():
    cells = SessionRecord.of(upgrade(_tiny()))
    m = cells.games[0].motion
    assert (m.name, m.units, m.xy([2, 5]), m.model_tick_ms) == ("cells", "cell", (5, 2), CELLS.tick_ms)
    pixels = {**PIXELS.to_json()}
    p = SessionRecord.of(upgrade(_tiny(motion=pixels))).games[0].motion
    assert (p.name, p.units, p.xy([31, 60]), p.model_tick_ms) == ("pixels", "px", (31, 60), PIXELS.tick_ms)
    odd = SessionRecord.of(upgrade(_tiny(motion={**pixels, "position_axes": ["a", "b"]}))).games[0].motion
    with pytest.raises(ValueError, match=r"unknown position_axes \['a', 'b'\]"):
        odd.xy([1, 2])


def test_the_tick_period_is_the_episodes_then_the_sessions_then_the_motion_models():
    """A demonstration records its tick_ms; a rollout does not (the session's); a file that says
    neither has its motion model's (20 ms pixels, 100 ms cells: version 1 too)."""
    rec = upgrade(_tiny(settings_tick=40, demo_tick=25))
    s = SessionRecord.of(rec)
    g = s.games[0]
    demo, rollout = g.rounds[0].episodes
    assert (s.tick_ms(g, demo), s.tick_ms(g, rollout), s.tick_ms()) == (25.0, 40.0, 40.0)
    bare = SessionRecord.of(upgrade(_tiny()))
    assert bare.tick_ms(bare.games[0], bare.games[0].rounds[0].rollout) == 100.0
    px = SessionRecord.of(upgrade(_tiny(motion=PIXELS.to_json())))
    assert px.tick_ms(px.games[0], px.games[0].rounds[0].rollout) == 20.0
    assert isinstance(s.tick_ms(g, demo), float)


def test_a_record_that_was_not_upgraded_is_refused_by_the_views(tmp_path):
    raw, _rec = _v1(tmp_path)
    with pytest.raises(KeyError):
        SessionRecord.of(raw)


def _tiny(*, motion: dict | None = None, settings_tick: float | None = None, demo_tick: float | None = None) -> dict:
    """A small record: one game, one round, one demonstration and its rollout (no motion: cells)."""
    tick = {"t_ms": 0, "positions": [[1, 1], [1, 3]], "actions": ["right", None], "controllers": ["human", "hold"],
            "bumped": [False, False], "blocked": [False, False]}
    metrics = {k: [1, 0] for k in ("steps", "turns", "bumps", "collisions")}
    ep = {"start_positions": [[1, 1], [1, 3]], "ticks": [tick], "final_positions": [[1, 2], [1, 3]],
          "metrics": metrics}
    demo = {**ep, "kind": "demonstration", "status": "complete", "keys": [{"t_ms": 0, "key": "d"}]}
    if demo_tick is not None:
        demo["tick_ms"] = demo_tick
    rollout = {**ep, "kind": "rollout", "status": "failure", "success": False, "success_rate": 0, "horizon": 9}
    game = {"label": "g", "map": "m", "map_sha256": "0" * 64, "map_rows": ["#####", "#...#", "#####"],
            "method": "joint", "practice": False, "status": "rounds_exhausted",
            "rounds": [{"index": 1, "demonstrated_agents": [0, 1], "demonstrations": [demo], "rollout": rollout}]}
    settings: dict = {} if settings_tick is None else {"tick_ms": settings_tick}
    if motion is not None:
        game["motion"] = motion
        settings.update(motion)
    rec = {"schema_version": 2, "session_id": "s1", "participant_id": "p1", "simulated": True, "protocol": "t",
           "condition": "joint", "finished_at": None, "settings": settings, "games": [game], "survey": None}
    assert check_record(rec) is None, check_record(rec)
    return rec
