"""A session record as the rows of the export's tidy tables (columns: :mod:`.dictionary`).

Pure functions of one record (a dict as in docs/data-format.md, schema 1 or 2): no file is read or
written here. :func:`session_rows` gives every table's rows of one session, so a caller streams
sessions one at a time and never holds more than one in memory.

Positions: the record's pairs are in the motion model's units and axes (pixels ``[x, y]``, cells
``[row, col]``); the tables always give ``x`` (horizontal, to the right) and ``y`` (vertical, down),
with ``units`` saying ``px`` or ``cell`` — so a cells ``[row, col]`` becomes ``x = col, y = row``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from bibr_tui.export.dictionary import TABLES
from bibr_tui.world.blocks import KEYMAP

Row = dict[str, Any]

#: the motion model of games recorded before motion models (schema 1)
_V1_MOTION = {"motion": "cells", "cell_px": 1, "step_px": 1, "block_px": 1, "position_axes": ["row", "col"]}
_UNITS = {"pixels": "px", "cells": "cell"}


def game_motion(game: dict[str, Any]) -> dict[str, Any]:
    """The game's motion model, with its ``position_axes`` (schema 1: the cells model)."""
    m = game.get("motion") or _V1_MOTION
    axes = m.get("position_axes") or (["x", "y"] if m.get("motion") == "pixels" else ["row", "col"])
    return {**_V1_MOTION, **m, "position_axes": list(axes)}


def session_motion(rec: dict[str, Any]) -> dict[str, Any]:
    st = rec.get("settings") or {}
    if "motion" not in st:
        return dict(_V1_MOTION)
    return {"motion": st["motion"], "position_axes": st.get("position_axes")}


def units(motion: str) -> str:
    return _UNITS.get(motion, motion)


def xy(position: list[Any] | tuple[Any, Any], axes: list[str]) -> tuple[Any, Any]:
    """``(x, y)`` of a recorded position whose axes are ``axes`` (``["x", "y"]`` or ``["row", "col"]``)."""
    if axes == ["row", "col"]:
        return position[1], position[0]
    if axes == ["x", "y"]:
        return position[0], position[1]
    raise ValueError(f"unknown position_axes {axes!r}")


def episodes_of(rnd: dict[str, Any]) -> Iterator[tuple[int, int, dict[str, Any]]]:
    """``(episode, attempt, record)`` of a round: its demonstrations in order, then its rollout."""
    n = 0
    for attempt, ep in enumerate(rnd["demonstrations"], 1):
        n += 1
        yield n, attempt, ep
    if rnd.get("rollout"):
        yield n + 1, 1, rnd["rollout"]


def session_rows(rec: dict[str, Any], *, data_dir: str = "", copies: int = 1) -> dict[str, list[Row]]:
    """Every table's rows of one session record, keyed by table name (the order of :data:`TABLES`)."""
    out: dict[str, list[Row]] = {t.name: [] for t in TABLES}
    sid = rec["session_id"]
    st = rec.get("settings") or {}
    sm = session_motion(rec)
    survey = rec.get("survey")
    out["sessions"].append({
        "session_id": sid, "participant_id": rec["participant_id"], "simulated": rec["simulated"],
        "protocol": rec["protocol"], "condition": rec["condition"], "seed": rec.get("seed"),
        "schema_version": rec.get("schema_version"), "app_version": rec.get("app_version"),
        "started_at": rec.get("started_at"), "finished_at": rec.get("finished_at"),
        "finished": bool(rec.get("finished_at")), "protocol_source": rec.get("protocol_source"),
        "assignment": rec.get("assignment"), "motion": sm["motion"], "units": units(sm["motion"]),
        "tick_ms": st.get("tick_ms"), "demos_per_round": st.get("demos_per_round"),
        "max_rounds": st.get("max_rounds"), "n_estimators": st.get("n_estimators"),
        "time_limit_s": st.get("time_limit_s"), "stop_on_success": st.get("stop_on_success"),
        "aggregate_rounds": st.get("aggregate_rounds"), "horizon_per_free_cell": st.get("horizon_per_free_cell"),
        "stopped_by": rec.get("stopped_by"), "n_stops": len(rec.get("stops") or []),
        "n_moves": len(rec.get("moves") or []), "n_games": len(rec["games"]),
        "has_survey": isinstance(survey, dict), "data_dir": data_dir, "copies": copies,
    })
    label_game: dict[str, tuple[int, str]] = {}
    for g_no, g in enumerate(rec["games"], 1):
        gm = game_motion(g)
        motion, axes = gm["motion"], gm["position_axes"]
        u = units(motion)
        if not g["practice"]:
            label_game.setdefault(g["label"], (g_no, g["method"]))
        rows = g["map_rows"]
        out["games"].append({
            "session_id": sid, "game": g_no, "label": g["label"], "map": g["map"],
            "map_sha256": g.get("map_sha256"), "map_rows": len(rows), "map_cols": max((len(r) for r in rows), default=0),
            "motion": motion, "units": u, "cell_px": gm["cell_px"], "step_px": gm["step_px"],
            "block_px": gm["block_px"], "method": g["method"], "practice": g["practice"], "status": g["status"],
            "n_rounds": len(g["rounds"]),
        })
        for rnd in g["rounds"]:
            r_no = rnd["index"]
            demonstrated = set(rnd.get("demonstrated_agents") or [])
            trained = {t["agent"]: t for t in rnd.get("training") or []}
            rollout = rnd.get("rollout")
            out["rounds"].append({
                "session_id": sid, "game": g_no, "round": r_no,
                "demonstrated_0": 0 in demonstrated, "demonstrated_1": 1 in demonstrated,
                "n_demonstrations": len(rnd["demonstrations"]),
                "n_complete": sum(d["status"] == "complete" for d in rnd["demonstrations"]),
                "has_rollout": bool(rollout),
                "rollout_status": rollout["status"] if rollout else None,
                "rollout_success_rate": rollout.get("success_rate") if rollout else None,
                **{f"training_rows_{i}": trained[i].get("rows") if i in trained else None for i in (0, 1)},
                **{f"training_random_state_{i}": trained[i].get("random_state") if i in trained else None
                   for i in (0, 1)},
            })
            for e_no, attempt, ep in episodes_of(rnd):
                _episode_rows(out, ep, sid, g_no, r_no, e_no, attempt, motion, u, axes)
    if isinstance(survey, dict):
        ratings = survey.get("ratings") or {}
        comments = survey.get("comments") or {}
        for label in [*ratings, *(k for k in comments if k not in ratings)]:
            g_no, method = label_game.get(label, (None, None))
            base = {"session_id": sid, "label": label, "game": g_no, "method": method}
            if label in ratings:
                out["survey"].append({**base, "item": "rating", "rating": ratings[label], "comment": None})
            if label in comments:
                out["survey"].append({**base, "item": "comment", "rating": None, "comment": comments[label]})
    return out


def _episode_rows(out: dict[str, list[Row]], ep: dict[str, Any], sid: str, g_no: int, r_no: int, e_no: int,
                  attempt: int, motion: str, u: str, axes: list[str]) -> None:
    kind = ep["kind"]
    ticks = ep["ticks"]
    keys = ep.get("keys")
    stalls = ep.get("stalls") or []
    m = ep["metrics"]
    is_rollout = kind == "rollout"
    row: Row = {
        "session_id": sid, "game": g_no, "round": r_no, "episode": e_no, "kind": kind, "attempt": attempt,
        "status": ep["status"], "motion": motion, "units": u, "n_ticks": len(ticks),
        "duration_ms": ticks[-1]["t_ms"] if ticks else None,
        "n_keys": None if is_rollout else len(keys or []),
        "n_keys_applied": None if is_rollout else _applied(keys or []),
        "success": ep.get("success") if is_rollout else None,
        "success_rate": ep.get("success_rate") if is_rollout else None,
        "horizon": ep.get("horizon") if is_rollout else None,
        "end_reason": ep.get("end_reason") if is_rollout else None,
        "loop_start": ep.get("loop_start"),
        "transport": ep.get("transport"), "late_ticks": ep.get("late_ticks"),
        "n_stalls": len(stalls), "stalled_ms": sum(s["length_ms"] for s in stalls),
    }
    for stem, pair in (("start", ep["start_positions"]), ("final", ep["final_positions"])):
        for i in (0, 1):
            row[f"{stem}_x_{i}"], row[f"{stem}_y_{i}"] = xy(pair[i], axes)
    for name in ("steps", "turns", "bumps", "collisions"):
        for i in (0, 1):
            row[f"{name}_{i}"] = m[name][i]
    out["episodes"].append(row)
    ticks_out = out["ticks"]
    for t_no, t in enumerate(ticks):
        pos, actions, ctrl, bumped, blocked, t_ms = (t["positions"], t["actions"], t["controllers"], t["bumped"],
                                                     t["blocked"], t["t_ms"])
        for i in (0, 1):
            x, y = xy(pos[i], axes)
            ticks_out.append({
                "session_id": sid, "game": g_no, "round": r_no, "episode": e_no, "kind": kind, "tick": t_no,
                "block": i, "motion": motion, "units": u, "x": x, "y": y, "action": actions[i],
                "controller": ctrl[i], "bumped": bumped[i], "blocked": blocked[i], "t_ms": t_ms,
            })
    for k_no, k in enumerate(keys or []):
        block, heading = KEYMAP.get(k["key"], (None, None))
        out["keys"].append({
            "session_id": sid, "game": g_no, "round": r_no, "episode": e_no, "key_index": k_no,
            "t_ms": k["t_ms"], "key": k["key"], "block": block, "heading": heading, "outcome": k.get("outcome"),
        })


def _applied(keys: list[dict[str, Any]]) -> int | None:
    """The presses that set a heading; None for a log from before outcomes were recorded."""
    if any("outcome" not in k for k in keys):
        return None
    return sum(k["outcome"] == "applied" for k in keys)
