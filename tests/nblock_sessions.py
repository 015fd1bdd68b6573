"""Session records of three and four blocks, built with the core (issue 26 item 6's tests).

Until the study's :class:`~bibr_tui.study.game.Game` plays N-block games end to end, these records are
made from real episodes — :class:`~bibr_tui.world.episode.EpisodeRecorder` over a 3- or 4-block
:class:`~bibr_tui.world.motion.World`, forests fitted with :func:`~bibr_tui.learning.policy.fit_policy`,
rollouts by :func:`~bibr_tui.learning.rollout.rollout` — and written by the records' own writer
(:class:`~bibr_tui.records.store.Session`, :class:`~bibr_tui.records.store.SessionStore`), so every
position follows from the recorded actions and the file is what the app would write.

Teaching by groups, as docs/multilateral.md describes it: round ``r`` teaches the next group of
``group_size`` blocks (round-robin); in a demonstration the taught blocks follow their shortest plans
one after the other while every other block follows its policy (``None`` before its first round: it
holds); the round's forests are fitted on the taught blocks' rows, then all blocks roll out.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from bibr_tui.learning.policy import features, fit_policy
from bibr_tui.learning.rollout import follow_policy, rollout
from bibr_tui.records.store import Session, SessionStore
from bibr_tui.world.episode import Episode, EpisodeRecorder
from bibr_tui.world.keymaps import QWERTY, hands_for
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import World, make_world
from bibr_tui.world.paths import shortest_plan

#: the bundled map of each block count (trio-cells: the cells-model map of three blocks)
MAPS = {3: "trio-doorway", 4: "quad-doorway"}


def world(n: int, motion: str = "cells", name: str | None = None) -> World:
    return make_world(resolve_map(name or MAPS[n]), motion)


class RecordedGame:
    """A game made of recorded rounds, with the ``to_json`` / ``to_json_text`` of a study game (the same
    head: study/game.py's ``Game._head``)."""

    def __init__(self, w: World, label: str, rounds: list[dict[str, Any]], *, method: str = "ibr",
                 practice: bool = False, status: str = "rounds_exhausted"):
        self.world, self.label, self.rounds, self.method = w, label, rounds, method
        self.practice, self.status = practice, status

    def to_json(self) -> dict[str, Any]:
        w = self.world
        head = {"label": self.label, "map": w.name, "map_sha256": w.sha256, "map_rows": list(w.rows),
                "motion": w.motion.to_json(), "method": self.method,
                **({"n_blocks": w.n_blocks} if w.n_blocks != 2 else {}),
                "first_agent": 0, "untrained": "hold", "bump_count": "tick", "horizon_rule": "free_cells",
                "features": "joint", "practice": self.practice, "status": self.status}
        return {**head, "rounds": [
            {"index": r["index"], "demonstrated_agents": list(r["taught"]), "training": r["training"],
             "demonstrations": [e.to_json(w) for e in r["demonstrations"]],
             "rollout": r["rollout"].to_json(w) if r["rollout"] is not None else None}
            for r in self.rounds]}

    def to_json_text(self) -> str:
        return json.dumps(self.to_json(), ensure_ascii=False, separators=(",", ":"))


def _demonstration(w: World, taught: tuple[int, ...], policies: dict[int, Any], tick_ms: float) -> Episode:
    """The taught blocks along their shortest plans, one after the other (the first taught block's key
    starts the clock), the others on their policies or holding; a key press logged at every new heading."""
    n = w.n_blocks
    rec = EpisodeRecorder(w, "demonstration")
    hands = hands_for(n, taught)
    heading: dict[int, str | None] = {i: None for i in taught}
    for i in taught:
        for a in shortest_plan(w, i).headings:
            if rec.done(i):
                break
            if heading[i] != a:
                rec.log_key(len(rec.ticks) * tick_ms, QWERTY.hands[hands[i]].key_for(a), "applied", block=i)
                heading[i] = a
            acts = [heading.get(j) if j in taught else follow_policy(w, j, policies.get(j), rec.positions)
                    for j in range(n)]
            ctl = tuple("human" if j in taught else "policy" if policies.get(j) is not None else "hold"
                        for j in range(n))
            rec.tick(tuple(acts), ctl, (len(rec.ticks) + 1) * tick_ms)
    rec.log_key(len(rec.ticks) * tick_ms, "x", "unknown", block=None)
    return rec.finish("complete" if all(rec.done(i) for i in taught) else "timed_out")


def _round(w: World, index: int, taught: tuple[int, ...], policies: dict[int, Any], demos: int,
           tick_ms: float) -> dict[str, Any]:
    episodes = [_demonstration(w, taught, policies, tick_ms) for _ in range(demos)]
    training = []
    for i in taught:
        X = [features(t.positions) for e in episodes for t in e.ticks if t.actions[i] is not None]
        y = [t.actions[i] for e in episodes for t in e.ticks if t.actions[i] is not None]
        if X:
            seed = 1000 * index + i
            policies[i] = fit_policy(X, y, random_state=seed)
            training.append({"agent": i, "random_state": seed, "rows": len(X),
                             "classes": sorted(set(y), key=("up", "down", "left", "right").index)})
    ro = rollout(w, tuple(policies.get(i) for i in range(w.n_blocks)), tick_ms=tick_ms)
    return {"index": index, "taught": taught, "demonstrations": episodes, "rollout": ro, "training": training}


def nblock_game(w: World, *, group_size: int = 1, rounds: int | None = None, demos: int = 2,
                label: str = "multilateral", tick_ms: float = 100.0) -> RecordedGame:
    """A game of teaching by groups on ``w``: ``rounds`` rounds (default: one sweep of every block)."""
    n = w.n_blocks
    rounds = rounds or -(-n // group_size)
    policies: dict[int, Any] = {}
    out = []
    for r in range(1, rounds + 1):
        taught = tuple(sorted(((r - 1) * group_size + j) % n for j in range(group_size)))
        out.append(_round(w, r, taught, policies, demos, tick_ms))
    return RecordedGame(w, label, out)


def nblock_session(games: list[Any], *, session_id: str = "p-nblock_20261221T000000Z_abcdef",
                   simulated: bool = False, tick_ms: float = 100.0) -> Session:
    motion = games[0].world.motion
    settings = {**motion.to_json(), "tick_ms": tick_ms, "demos_per_round": 2, "max_rounds": 4, "n_estimators": 10,
                "stop_on_success": False, "aggregate_rounds": True, "time_limit_s": 60.0,
                "horizon_per_free_cell": 2}
    return Session(session_id=session_id, participant_id=session_id.split("_")[0], protocol="multilateral",
                   condition="within", seed=7, settings=settings, simulated=simulated, games=list(games),
                   started_at="2026-12-21T00:00:00Z", finished_at="2026-12-21T00:10:00Z")


def write_session(data_dir: Path, session: Session) -> Path:
    return SessionStore(data_dir).save(session)
