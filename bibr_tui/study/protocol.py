"""Study protocols: which games a participant plays, in which order, with which method.

The paper's Experiment 2 (§V-C) is :func:`factorial`: a practice round on the
symmetric layout, then the symmetric and the asymmetric game in random order,
one method per participant drawn with equal probability, 5 demonstrations per
round, at most 5 rounds, a game ending on a successful rollout, then an exit
survey. ``bibr-tui play`` uses :func:`play`: one game, no survey.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from bibr_tui.study.game import METHODS, GameSettings
from bibr_tui.study.seeds import derive

CONSENT = (
    "This is a study of how people teach two robot arms by demonstration. You will steer two "
    "blocks on a grid with the keyboard, and a computer will learn from what you do. It takes "
    "about 15 minutes. Taking part is voluntary: you may stop at any time (Ctrl+Q), and what you "
    "have done so far is kept. Only your moves, timings and survey answers are recorded, under a "
    "pseudonymous id; nothing leaves this computer."
)


@dataclass(frozen=True)
class GameSpec:
    label: str
    map: str
    #: "participant" (the session's condition), "bibr" or "joint"
    method: str = "participant"
    practice: bool = False
    settings: GameSettings = field(default_factory=GameSettings)


@dataclass(frozen=True)
class Protocol:
    name: str
    #: games played first, in this order (e.g. practice)
    fixed_games: tuple[GameSpec, ...]
    #: games played after them, in an order shuffled per participant when ``shuffle``
    games: tuple[GameSpec, ...]
    shuffle: bool = True
    survey: bool = True
    consent: str = CONSENT
    #: "random" (the paper: equal probability per participant)
    assignment: str = "random"
    conditions: tuple[str, ...] = METHODS

    def choose_condition(self, seed: int, forced: str | None = None) -> str:
        if forced is not None:
            if forced not in self.conditions:
                raise ValueError(f"condition {forced!r} is not one of {', '.join(self.conditions)}")
            return forced
        return random.Random(derive(seed, "condition")).choice(self.conditions)

    def plan(self, seed: int, condition: str) -> list[GameSpec]:
        """The games of one participant, in playing order, methods resolved."""
        rest = list(self.games)
        if self.shuffle:
            random.Random(derive(seed, "order")).shuffle(rest)
        out = []
        for spec in [*self.fixed_games, *rest]:
            method = condition if spec.method == "participant" else spec.method
            if method not in METHODS:
                raise ValueError(f"game {spec.label!r}: method {method!r} is not one of {', '.join(METHODS)}")
            out.append(GameSpec(spec.label, spec.map, method, spec.practice, spec.settings))
        return out

    @property
    def settings(self) -> GameSettings:
        """The settings of the protocol's main games (recorded in the session)."""
        return (self.games or self.fixed_games)[0].settings


def factorial() -> Protocol:
    """Experiment 2 (§V-C)."""
    main = GameSettings(demos_per_round=5, max_rounds=5, stop_on_success=True)
    practice = GameSettings(demos_per_round=5, max_rounds=1, stop_on_success=True)
    return Protocol(
        name="factorial",
        fixed_games=(GameSpec("practice", "practice", practice=True, settings=practice),),
        games=(GameSpec("symmetric", "symmetric", settings=main), GameSpec("asymmetric", "asymmetric", settings=main)),
    )


def play(map_name: str, method: str, *, label: str | None = None) -> Protocol:
    """One game on any map, no survey (``bibr-tui play``)."""
    settings = GameSettings(demos_per_round=5, max_rounds=5, stop_on_success=True)
    return Protocol(
        name="play",
        fixed_games=(GameSpec(label or map_name, map_name, method=method, settings=settings),),
        games=(),
        shuffle=False,
        survey=False,
        conditions=(method,),
    )
