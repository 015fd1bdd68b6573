"""A study session from its first to its last screen, without any UI.

:class:`StudyRun` owns the :class:`~bibr_tui.study.records.Session`, creates
the games of the protocol's plan one after the other, and saves the session
file whenever something was recorded. The app, the simulator and the tests all
go through it, so they write the same files.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bibr_tui.learning.rollout import HORIZON_PER_FREE_CELL
from bibr_tui.study.game import Game
from bibr_tui.study.protocol import GameSpec, Protocol
from bibr_tui.study.records import Session, SessionStore, new_participant_id, new_session_id, utc_now
from bibr_tui.world.maps import GridMap, resolve_map

DEFAULT_TICK_MS = 100
DEFAULT_TIME_LIMIT_S = 60.0


@dataclass(frozen=True)
class GameSummary:
    label: str
    map: str
    method: str
    practice: bool
    status: str
    rounds_used: int
    success: bool
    steps: tuple[int, int] | None
    turns: tuple[int, int] | None
    bumps: tuple[int, int] | None


class StudyRun:
    def __init__(self, protocol: Protocol, store: SessionStore, *, participant_id: str | None = None,
                 condition: str | None = None, seed: int | None = None, tick_ms: float = DEFAULT_TICK_MS,
                 time_limit_s: float = DEFAULT_TIME_LIMIT_S, simulated: bool = False):
        self.protocol = protocol
        self.store = store
        self.seed = int(seed) if seed is not None else secrets.randbits(31)
        self.condition = protocol.choose_condition(self.seed, condition)
        self.plan: list[GameSpec] = protocol.plan(self.seed, self.condition)
        # Load every map now: a broken map is an error before the participant starts.
        self.worlds: list[GridMap] = [resolve_map(spec.map) for spec in self.plan]
        self.tick_ms = tick_ms
        self.time_limit_s = time_limit_s
        pid = participant_id or new_participant_id()
        s = protocol.settings
        self.session = Session(
            session_id=new_session_id(pid),
            participant_id=pid,
            protocol=protocol.name,
            condition=self.condition,
            seed=self.seed,
            simulated=simulated,
            settings={
                "tick_ms": tick_ms,
                "demos_per_round": s.demos_per_round,
                "max_rounds": s.max_rounds,
                "n_estimators": s.n_estimators,
                "stop_on_success": s.stop_on_success,
                "aggregate_rounds": s.aggregate_rounds,
                "time_limit_s": time_limit_s,
                "horizon_per_free_cell": HORIZON_PER_FREE_CELL,
            },
        )
        self._next = 0

    # --- games ------------------------------------------------------------------
    @property
    def games(self) -> list[Game]:
        return self.session.games

    @property
    def current_game(self) -> Game | None:
        return self.games[-1] if self.games else None

    @property
    def games_total(self) -> int:
        return len(self.plan)

    def next_game(self) -> Game | None:
        """Start the next game of the plan (None when all are played)."""
        if self._next >= len(self.plan):
            return None
        spec = self.plan[self._next]
        self._next += 1
        game = Game(self.worlds[self._next - 1], spec.method, label=spec.label, seed=self.seed,
                    index=self._next, practice=spec.practice, settings=spec.settings)
        self.games.append(game)
        self.save()
        return game

    # --- recording ----------------------------------------------------------------
    @property
    def path(self) -> Path:
        return self.store.path_for(self.session.session_id)

    def save(self) -> Path:
        return self.store.save(self.session)

    @property
    def survey_labels(self) -> list[str]:
        return [spec.label for spec in self.plan if not spec.practice]

    def set_survey(self, ratings: dict[str, int], comments: dict[str, str]) -> None:
        labels = self.survey_labels
        missing = [lbl for lbl in labels if lbl not in ratings]
        if missing:
            raise ValueError(f"a difficulty rating is required for {', '.join(missing)}")
        for lbl, r in ratings.items():
            if lbl not in labels or not (isinstance(r, int) and 1 <= r <= 5):
                raise ValueError(f"rating for {lbl!r} must be 1-5")
        self.session.survey = {"ratings": dict(ratings), "comments": {k: str(v) for k, v in comments.items()}}
        self.save()

    def finish(self) -> Path:
        self.session.finished_at = utc_now()
        return self.save()

    def abandon_current(self) -> None:
        g = self.current_game
        if g is not None and not g.over:
            g.abandon()
            self.save()

    # --- summaries ----------------------------------------------------------------
    def summaries(self) -> list[GameSummary]:
        out = []
        for g in self.games:
            last = next((r.rollout for r in reversed(g.rounds) if r.rollout is not None), None)
            m = last.metrics if last else None
            out.append(GameSummary(
                label=g.label, map=g.world.name, method=g.method, practice=g.practice, status=g.status,
                rounds_used=sum(1 for r in g.rounds if r.rollout is not None),
                success=bool(last and last.status == "success"),
                steps=m.steps if m else None, turns=m.turns if m else None, bumps=m.bumps if m else None,
            ))
        return out

    def describe(self) -> dict[str, Any]:
        return {"session_id": self.session.session_id, "path": str(self.path), "condition": self.condition}
