"""Why the clock of a demonstration or a rollout is held, and the countdown that lets it go on.

Several reasons may hold the clock at once (``p``, a dialog over the game, a resize, the window out of
focus): it goes on only once the last has ended, and then not at once but after a countdown ("Moving
again in 3…", one step every ``step_s``), so that nobody is surprised by blocks that move again. A new
hold during the countdown ends it; the countdown begins again once nothing holds. A stall of the clock
(:class:`~bibr_tui.ui.clock.Ticker` paused itself) goes on the same way, with a countdown that fits the
stall (:func:`stall_steps`: a tenth of a second's hiccup is not followed by a second and a half of
waiting), its note before the countdown on the one message line.

:class:`Holds` is the state of that, apart from the screen: it pauses and resumes a clock, says what to
show on the message line through ``say``, and has its countdown's next step called through ``later``
(the screen's ``set_timer``). No Textual: tests give it a list for ``say`` and collect ``later``'s steps.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from typing import Protocol

from bibr_tui.i18n import N_, _


class Hold(StrEnum):
    """Why the clock of a demonstration or a rollout is held. Several may hold at once; the countdown
    begins when the last of the others ends, and the clock goes on when it has counted down."""

    USER = "user"              #: ``p``
    MODAL = "modal"            #: a dialog is over the screen
    RESIZE = "resize"          #: the terminal was resized (and holds while it is too small)
    BLUR = "blur"              #: the window or tab lost the focus
    COUNTDOWN = "countdown"    #: about to go on (after the others, or a stall)


#: what the message line says while a hold holds (the first of these that does)
HOLD_TEXT = {Hold.USER: N_("Paused. Press p to resume."),
             Hold.BLUR: N_("Paused: this window is not in front. Click it (or switch back) to go on.")}


def stall_steps(length_ms: float, steps: int, step_s: float) -> int:
    """The countdown's steps after a stall of ``length_ms``: the stall's length in steps, rounded up, at
    least one (the blocks never move again unannounced) and at most a full countdown's ``steps``."""
    import math

    return max(1, min(steps, math.ceil(length_ms / (1000 * step_s))))


class Clock(Protocol):
    """What :class:`Holds` needs of a clock (:class:`~bibr_tui.ui.clock.Ticker` has it)."""

    paused: bool

    def pause(self) -> None: ...

    def resume(self) -> None: ...


class Holds:
    """The reasons holding ``clock`` and its countdown. ``say(text)`` puts a text on the message line
    (``""`` clears it); ``later(seconds, step)`` calls ``step`` once, that much later. Without
    ``countdown`` (the manual clock of tests) the clock goes on as soon as nothing holds it."""

    def __init__(self, clock: Clock, *, say: Callable[[str], object],
                 later: Callable[[float, Callable[[], None]], object],
                 steps: int, step_s: float, countdown: bool = True):
        self.clock = clock
        self.say = say
        self.later = later
        self.steps = steps
        self.step_s = step_s
        self.with_countdown = countdown
        #: why the clock is held (empty: it is not)
        self.reasons: set[Hold] = set()
        #: the countdown's steps still to show
        self.countdown = 0
        #: which countdown's steps may run (a newer countdown ends an older one's)
        self._generation = 0
        #: said before the countdown's steps (why the clock stopped: a stall), until the clock goes on
        self.note = ""

    def __bool__(self) -> bool:
        return bool(self.reasons)

    def __contains__(self, why: Hold) -> bool:
        return why in self.reasons

    def hold(self, why: Hold) -> None:
        """Hold the clock for ``why``; a countdown under way ends (it begins again once nothing holds)."""
        self.clock.pause()
        self.reasons.discard(Hold.COUNTDOWN)
        self.reasons.add(why)
        self.countdown = 0
        self.note = ""
        self._say_why()

    def release(self, why: Hold) -> None:
        """``why`` holds no more: once nothing does, the countdown."""
        if why not in self.reasons:
            return
        self.reasons.discard(why)
        if not self.reasons:
            self.count_down()
        elif not self._say_why() and why in HOLD_TEXT:
            self.say("")

    def count_down(self, steps: int | None = None, note: str = "") -> None:
        """The countdown (``steps`` of it, else the full one), then the clock goes on (once nothing holds
        it, or after a stall); ``note`` is said before each step."""
        if not self.with_countdown:
            self._go_on()
            return
        self.countdown = self.steps if steps is None else steps
        self.note = note
        self.reasons.add(Hold.COUNTDOWN)  # (nothing else holds)
        # a new countdown ends the steps of any earlier one still pending (p p p p, a dialog during one):
        # two chains of steps would count down at twice the speed
        self._generation += 1
        self._step(self._generation)

    def end(self) -> None:
        """The clock has stopped for good (a demonstration or rollout ended): nothing holds it any more,
        and a countdown under way ends."""
        self.reasons.clear()
        self._generation += 1

    def key_outcome(self) -> str | None:
        """What a movement key pressed now becomes for the holds: ``"countdown"``, ``"paused"`` (also a
        clock paused by itself), or None (it may reach the blocks)."""
        if Hold.COUNTDOWN in self.reasons:
            return "countdown"
        if self.reasons or self.clock.paused:
            return "paused"
        return None

    def _say_why(self) -> bool:
        """Say why the clock is held, if a hold has words for it (:data:`HOLD_TEXT`); True if one has."""
        why = next((h for h in HOLD_TEXT if h in self.reasons), None)
        if why is not None:
            self.say(_(HOLD_TEXT[why]))
        return why is not None

    def _step(self, generation: int) -> None:
        if Hold.COUNTDOWN not in self.reasons or generation != self._generation:
            return
        if self.countdown <= 0:
            self._go_on()
            return
        self.say(self.note + _("Moving again in {n}…").format(n=self.countdown))
        self.countdown -= 1
        self.later(self.step_s, lambda: self._step(generation))

    def _go_on(self) -> None:
        self.reasons.clear()
        self.note = ""
        self.say("")
        self.clock.resume()
