"""A session record as the rows of the export's tidy tables (columns: :mod:`.dictionary`).

Pure functions of one record (as :mod:`bibr_tui.records.read` hands it out, read through the typed
views of :mod:`bibr_tui.records.views`): no file is read or written here. :func:`session_rows`
gives every table's rows of one session, so a caller streams sessions one at a time and never
holds more than one in memory.

Positions: the record's pairs are in the motion model's units and axes (pixels ``[x, y]``, cells
``[row, col]``); the tables always give ``x`` (horizontal, to the right) and ``y`` (vertical, down),
with ``units`` saying ``px`` or ``cell`` — so a cells ``[row, col]`` becomes ``x = col, y = row``
(:meth:`bibr_tui.records.views.MotionRecord.xy`).

Time: a tick's ``t_ms`` is when its move was made, from the episode's start (:func:`tick_times`):
a demonstration's as measured (from the first movement key; its first tick about ``tick_ms``), a
rollout's on the animation's schedule, ``(k + 1) × tick_ms`` for tick ``k`` — the record keeps
``k × tick_ms`` there (0 in records older than that), so every rollout is converted on read and both
kinds start at one tick period and end at their duration (docs/data-format.md).

Paths: ``sessions.protocol_source`` is the protocol file's name unless ``include_paths`` (a path
holds a user's name; docs/export.md).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import PurePath
from typing import Any

from bibr_tui.errors import BibrError
from bibr_tui.export.dictionary import TABLES
from bibr_tui.records.views import EpisodeRecord, GameRecord, KeyJSON, RoundRecord, SessionRecord
from bibr_tui.world.blocks import KEYMAP
from bibr_tui.world.episode import OTHER_KEY_OUTCOMES
from bibr_tui.world.motion import world_for_record

Row = dict[str, Any]


def session_rows(rec: dict[str, Any], *, data_dir: str = "", copies: int = 1,
                 include_paths: bool = False) -> dict[str, list[Row]]:
    """Every table's rows of one session record, keyed by table name (the order of :data:`TABLES`)."""
    out: dict[str, list[Row]] = {t.name: [] for t in TABLES}
    s = SessionRecord.of(rec)
    out["sessions"].append(_session_row(s, data_dir, copies, include_paths))
    label_game: dict[str, tuple[int, str]] = {}
    for g in s.games:
        if not g.practice:
            label_game.setdefault(g.label, (g.number, g.method))
        out["games"].append(_game_row(s.session_id, g))
        done = _home_test(g) if g.rounds else None
        for rnd in g.rounds:
            out["rounds"].append(_round_row(s.session_id, rnd))
            out["round_blocks"].extend(_round_block_rows(s.session_id, g, rnd))
            for ep in rnd.episodes:
                times = tick_times(s, g, ep)
                out["episodes"].append(_episode_row(s.session_id, g, ep, times, s.started_at))
                out["episode_blocks"].extend(_block_rows(s, g, rnd, ep, done))
                _ticks_and_keys(out, s.session_id, g, ep, times)
    if s.survey is not None:
        ratings, comments = s.survey.ratings, s.survey.comments
        for label in [*ratings, *(k for k in comments if k not in ratings)]:
            g_no, method = label_game.get(label, (None, None))
            base = {"session_id": s.session_id, "label": label, "game": g_no, "method": method}
            if label in ratings:
                out["survey"].append({**base, "item": "rating", "rating": ratings[label], "comment": None})
            if label in comments:
                out["survey"].append({**base, "item": "comment", "rating": None, "comment": comments[label]})
    return out


def episode_rows(rec: dict[str, Any]) -> list[Row]:
    """The ``episodes`` table's rows of one session record, as :func:`session_rows` gives them, without
    building the other tables (the ticks are most of a record)."""
    s = SessionRecord.of(rec)
    return [_episode_row(s.session_id, g, ep, tick_times(s, g, ep), s.started_at) for g in s.games
            for ep in g.episodes()]


def tick_times(s: SessionRecord, g: GameRecord, ep: EpisodeRecord) -> list[float]:
    """Each tick's ``t_ms``, the time of its move (module docstring): a demonstration's as recorded,
    a rollout's ``(k + 1) × tick_ms``."""
    if ep.kind == "rollout":
        period = s.tick_ms(g, ep)
        return [(k + 1) * period for k in range(len(ep.ticks))]
    return [t["t_ms"] for t in ep.ticks]


def _source(value: Any, include_paths: bool) -> Any:
    """``protocol_source``: ``bundled`` as it is, a protocol file's path as its name (unless asked)."""
    if include_paths or not isinstance(value, str) or value == "bundled":
        return value
    return PurePath(value).name or value


def _session_row(s: SessionRecord, data_dir: str, copies: int, include_paths: bool = False) -> Row:
    st, motion = s.settings, s.settings.motion
    return {
        "session_id": s.session_id, "participant_id": s.participant_id, "simulated": s.simulated,
        "protocol": s.protocol, "condition": s.condition, "seed": s.seed,
        "schema_version": s.schema_version, "app_version": s.app_version,
        "started_at": s.started_at, "finished_at": s.finished_at,
        "finished": s.finished, "protocol_source": _source(s.protocol_source, include_paths),
        "assignment": s.assignment, "motion": motion.name, "units": motion.units,
        "tick_ms": st.tick_ms, "demos_per_round": st.demos_per_round,
        "max_rounds": st.max_rounds, "n_estimators": st.n_estimators,
        "time_limit_s": st.time_limit_s, "stop_on_success": st.stop_on_success,
        "aggregate_rounds": st.aggregate_rounds, "horizon_per_free_cell": st.horizon_per_free_cell,
        "stopped_by": s.stopped_by, "n_stops": len(s.stops),
        "n_moves": len(s.moves), "n_games": len(s.games),
        "has_survey": s.survey is not None, "data_dir": data_dir, "copies": copies,
    }


def _game_row(sid: str, g: GameRecord) -> Row:
    rows, m = g.map_rows, g.motion
    return {
        "session_id": sid, "game": g.number, "label": g.label, "map": g.map,
        "map_sha256": g.map_sha256, "map_rows": len(rows), "map_cols": max((len(r) for r in rows), default=0),
        "motion": m.name, "units": m.units, "cell_px": m.cell_px, "step_px": m.step_px,
        "block_px": m.block_px, "n_blocks": g.n_blocks, "method": g.method,
        "group_size": g.raw.get("group_size"), "group_order": g.raw.get("group_order"),
        "block_sequence": " ".join(map(str, seq)) if (seq := g.raw.get("block_sequence")) is not None else None,
        "practice": g.practice, "status": g.status, "n_rounds": len(g.rounds),
    }


def _round_row(sid: str, rnd: RoundRecord) -> Row:
    trained = {t["agent"]: t for t in rnd.training}
    rollout = rnd.rollout
    return {
        "session_id": sid, "game": rnd.game, "round": rnd.index,
        "demonstrated_0": 0 in rnd.demonstrated_agents, "demonstrated_1": 1 in rnd.demonstrated_agents,
        "n_demonstrations": len(rnd.demonstrations),
        "n_complete": sum(d.status == "complete" for d in rnd.demonstrations),
        "has_rollout": rollout is not None,
        "rollout_status": rollout.status if rollout else None,
        "rollout_success_rate": rollout.success_rate if rollout else None,
        **{f"training_rows_{i}": trained[i]["rows"] if i in trained else None for i in (0, 1)},
        **{f"training_random_state_{i}": trained[i]["random_state"] if i in trained else None for i in (0, 1)},
    }


#: the order ``round_blocks.training_classes`` lists a forest's headings in
_HEADING_ORDER = ("up", "down", "left", "right")


def _round_block_rows(sid: str, g: GameRecord, rnd: RoundRecord) -> list[Row]:
    """The ``round_blocks`` rows of a round: one per block of its game."""
    trained = {t["agent"]: t for t in rnd.training}
    out = []
    for i in g.blocks:
        t = trained.get(i)
        classes = None if t is None else " ".join(h for h in _HEADING_ORDER if h in t["classes"])
        out.append({"session_id": sid, "game": rnd.game, "round": rnd.index, "block": i,
                    "demonstrated": i in rnd.demonstrated_agents, "trained": t is not None,
                    "training_rows": None if t is None else t["rows"],
                    "training_random_state": None if t is None else t["random_state"],
                    "training_classes": classes})
    return out


def _since(start: Any, then: Any) -> float | None:
    """Seconds from ``start`` to ``then`` (ISO 8601 times with a zone); None when either is missing or
    not such a time (the export's type check then names the bad one)."""
    try:
        a, b = datetime.fromisoformat(start), datetime.fromisoformat(then)
        return (b - a).total_seconds() if a.tzinfo and b.tzinfo else None
    except (TypeError, ValueError):
        return None


def _episode_row(sid: str, g: GameRecord, ep: EpisodeRecord, times: list[float], session_start: Any = None) -> Row:
    motion = g.motion
    keys = ep.keys
    m = ep.metrics
    started = ep.raw.get("started_at")
    row: Row = {
        "session_id": sid, "game": ep.game, "round": ep.round, "episode": ep.number, "kind": ep.kind,
        "attempt": ep.attempt, "status": ep.status, "motion": motion.name, "units": motion.units,
        "started_at": started, "started_s": _since(session_start, started),
        "n_ticks": len(ep.ticks), "duration_ms": times[-1] if times else None,
        "n_keys": None if keys is None else len(keys),
        "n_keys_applied": None if keys is None else _applied(keys),
        "success": ep.success, "success_rate": ep.success_rate, "horizon": ep.horizon,
        "end_reason": ep.end_reason, "loop_start": ep.loop_start,
        "transport": ep.transport, "late_ticks": ep.late_ticks,
        "n_stalls": len(ep.stalls), "stalled_ms": sum(s["length_ms"] for s in ep.stalls),
    }
    for stem, pair in (("start", ep.start_positions), ("final", ep.final_positions)):
        for i in (0, 1):
            row[f"{stem}_x_{i}"], row[f"{stem}_y_{i}"] = motion.xy(pair[i])
    for name, counts in (("steps", m.steps), ("turns", m.turns), ("bumps", m.bumps), ("collisions", m.collisions)):
        for i in (0, 1):
            row[f"{name}_{i}"] = counts[i]
    return row


def _home_test(g: GameRecord):
    """``done(block, position)`` of the game's recorded map, or None when the map cannot be rebuilt
    (``episode_blocks.home`` is then empty)."""
    try:
        return world_for_record(g.raw).done
    except BibrError:
        return None


#: a tick's controller → the block's driver in ``episode_blocks``
DRIVERS = {"human": "person", "policy": "policy", "hold": "waiting", "arbitrary": "arbitrary"}


def _driver(ep: EpisodeRecord, i: int) -> str | None:
    """Who drove block ``i``: the controller of its first tick not home (None: home from the start)."""
    for t in ep.ticks:
        c = t["controllers"][i]
        if c != "done":
            return DRIVERS[c]
    return None


def _block_rows(s: SessionRecord, g: GameRecord, rnd: RoundRecord, ep: EpisodeRecord, done) -> list[Row]:
    """The ``episode_blocks`` rows of one episode, one per block (``done``: the game's world's home test)."""
    m, motion = ep.metrics, g.motion
    base = {"session_id": s.session_id, "game": ep.game, "round": ep.round, "episode": ep.number,
            "kind": ep.kind, "status": ep.status, "participant_id": s.participant_id, "protocol": s.protocol,
            "condition": s.condition,
            "simulated": s.simulated, "finished": s.finished, "map": g.map, "method": g.method,
            "practice": g.practice, "n_blocks": g.n_blocks, "motion": motion.name, "units": motion.units,
            "bump_count": ep.bump_count, "success": ep.success}
    out = []
    for i in g.blocks:
        start, final = motion.xy(ep.start_positions[i]), motion.xy(ep.final_positions[i])
        out.append({**base, "block": i, "driver": _driver(ep, i), "demonstrated": i in rnd.demonstrated_agents,
                    "start_x": start[0], "start_y": start[1], "final_x": final[0], "final_y": final[1],
                    "steps": m.steps[i], "turns": m.turns[i], "bumps": m.bumps[i], "collisions": m.collisions[i],
                    "home": None if done is None else bool(done(i, tuple(ep.final_positions[i])))})
    return out


def _ticks_and_keys(out: dict[str, list[Row]], sid: str, g: GameRecord, ep: EpisodeRecord,
                    times: list[float]) -> None:
    motion = g.motion
    name, u, xy = motion.name, motion.units, motion.xy
    g_no, r_no, e_no, kind = ep.game, ep.round, ep.number, ep.kind
    ticks_out = out["ticks"]
    blocks = g.blocks
    for t_no, t in enumerate(ep.ticks):
        pos, actions, ctrl, bumped, blocked, t_ms = (t["positions"], t["actions"], t["controllers"], t["bumped"],
                                                     t["blocked"], times[t_no])
        for i in blocks:
            x, y = xy(pos[i])
            ticks_out.append({
                "session_id": sid, "game": g_no, "round": r_no, "episode": e_no, "kind": kind, "tick": t_no,
                "block": i, "motion": name, "units": u, "x": x, "y": y, "action": actions[i],
                "controller": ctrl[i], "bumped": bumped[i], "blocked": blocked[i], "t_ms": t_ms,
            })
    for k_no, k in enumerate(ep.keys or []):
        block, heading = KEYMAP.get(k["key"], (None, None))
        if k.get("outcome") in OTHER_KEY_OUTCOMES:  # no movement key of the session's map (AZERTY's w): no role
            block, heading = None, None
        if "block" in k or g.n_blocks != 2:  # 3 or 4 blocks: the key's block is the recorded one
            block = k.get("block")
        out["keys"].append({
            "session_id": sid, "game": g_no, "round": r_no, "episode": e_no, "key_index": k_no,
            "t_ms": k["t_ms"], "key": k["key"], "block": block, "heading": heading, "outcome": k.get("outcome"),
            "typed": k.get("typed"), "physical": k.get("physical"),
        })


def _applied(keys: list[KeyJSON]) -> int | None:
    """The presses that set a heading; None for a log from before outcomes were recorded."""
    if any("outcome" not in k for k in keys):
        return None
    return sum(k["outcome"] == "applied" for k in keys)
