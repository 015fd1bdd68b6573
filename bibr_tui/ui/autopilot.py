"""The scripted demonstrator at the keyboard: the keys it would press, tick by tick.

One object serves both ``--autoplay`` (the game screen asks it for keys before each tick) and the
tests (tests/ui_driver.py asks it for keys and presses them through Pilot), so the two cannot
drift apart.

Planning can take longer than a tick (four blocks: a pair's way out of a doorway, tens of ms, issue
26), so ``--autoplay`` plans the whole demonstration ahead (:meth:`Autopilot.plan`, in a thread
before the demonstration's clock starts): a shadow of the live demonstration, played by the same
rules with a demonstrator of its own, gives the state the game will be in at each call and the keys
for it. A call then only looks its state up. Where the live game leaves the plan (a key held back,
or past the planned ticks) the autopilot's own demonstrator is brought to where the live calls left
it, by asking it about every state asked so far in order, and answers from then on: the keys are
those of planning at each tick, always.
"""

from __future__ import annotations

from collections.abc import Callable

from bibr_tui.errors import NoBestResponse
from bibr_tui.learning.demonstrator import ScriptedDemonstrator
from bibr_tui.study.game import LiveDemonstration
from bibr_tui.world.motion import World

#: what a call of :meth:`Autopilot.keys` sees: the blocks' positions and the latched headings
State = tuple[tuple, tuple]


class Autopilot:
    """Keys for one live demonstration, from a seeded :class:`ScriptedDemonstrator`."""

    def __init__(self, world: World, live: LiveDemonstration, *, seed: int):
        self.world = world
        self.live = live
        self.seed = seed
        self.demonstrator = self._new_demonstrator()
        #: :meth:`plan`'s (state, keys) per call, in the order the game makes them (None: not planned)
        self._plan: list[tuple[State, list[str]]] | None = None
        #: the plan is made (or failed: then every call plans on the spot)
        self.planned = False
        self._asked: list[State] = []   # the states the live calls asked about, in order
        self._fed = 0                   # how many of them self.demonstrator has been asked about
        self._on_plan = True            # every call so far was the plan's

    def _new_demonstrator(self):
        live = self.live
        return ScriptedDemonstrator(self.world, live.demonstrated, live.policies, seed=self.seed)

    def keys(self) -> list[str]:
        """The movement keys to press before the next tick (none: keep going). When no best response
        exists the blocks keep their headings, and the demonstration's time limit ends it.

        The first call off the plan catches the demonstrator up on every state asked about so far, on
        this call (seconds deep into a 4-block demonstration, a stall of the tick). ``--autoplay`` leaves
        the plan only if a key is held back while the clock runs, and no hold of the game screen does
        that (a hold stops the clock); the tests that leave it on purpose run on the manual clock."""
        live = self.live
        state = (live.positions, tuple(live.headings))
        k = len(self._asked)
        self._asked.append(state)
        plan = self._plan
        if self._on_plan and plan is not None and k < len(plan) and plan[k][0] == state:
            return list(plan[k][1])
        self._on_plan = False
        for old in self._asked[self._fed:-1]:  # off the plan: where the live calls left the demonstrator
            _keys_for(self.demonstrator, live, *old)
        self._fed = len(self._asked)
        return _keys_for(self.demonstrator, live, *state)

    def plan(self, max_ticks: int, cancelled: Callable[[], bool] = lambda: False) -> None:
        """Plan the demonstration ahead (before its first key): the calls the game screen makes — one
        for the first key, then one before each tick — on a shadow of the live demonstration (its own
        :meth:`LiveDemonstration.press` and :meth:`~LiveDemonstration.tick`), until the taught blocks
        are home, no key starts it, ``max_ticks`` ticks, or ``cancelled()``. Safe to run in a thread
        while the live demonstration waits for its first key (it only reads it)."""
        try:
            if not self.live.ticks and not self._asked:
                self._plan = self._shadow_plan(max_ticks, cancelled)
        finally:
            self.planned = True

    def _shadow_plan(self, max_ticks: int, cancelled: Callable[[], bool]) -> list[tuple[State, list[str]]]:
        shadow = self.live.shadow()
        demonstrator = self._new_demonstrator()
        plan: list[tuple[State, list[str]]] = []

        def call() -> None:
            state = (shadow.positions, tuple(shadow.headings))
            keys = _keys_for(demonstrator, shadow, *state)
            plan.append((state, keys))
            for key in keys:
                shadow.press(key, 0.0)

        call()  # the first key, which starts the clock
        ticks = 0
        while shadow.started and not shadow.finished and ticks < max_ticks and not cancelled():
            call()
            shadow.tick(0.0)
            ticks += 1
        return plan


def _keys_for(demonstrator, live: LiveDemonstration, positions: tuple, headings: tuple) -> list[str]:
    """The keys that turn the taught blocks to the demonstrator's headings for this state."""
    try:
        heads = demonstrator.headings(positions, headings)
    except NoBestResponse:
        return []
    return [live.binding.key_for(i, heads[i]) for i in live.demonstrated
            if heads[i] is not None and heads[i] != headings[i]]
