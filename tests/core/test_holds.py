"""The clock's holds and their countdown (bibr_tui/ui/holds.py), without an app: a clock that counts its
pauses and resumes, the message line as a list, the countdown's steps caught instead of timed."""

from __future__ import annotations

import pytest

from bibr_tui.ui.holds import HOLD_TEXT, Hold, Holds


class Clock:
    def __init__(self):
        self.paused = False
        self.resumes = 0

    def pause(self):
        self.paused = True

    def resume(self):
        if self.paused:
            self.resumes += 1
        self.paused = False


def holds(*, countdown: bool = True, steps: int = 3):
    clock, said, pending = Clock(), [], []
    h = Holds(clock, say=said.append, later=lambda s, step: pending.append((s, step)), steps=steps, step_s=0.5,
              countdown=countdown)
    return h, clock, said, pending


def run_steps(pending) -> int:
    """Fire the pending countdown steps, and the steps they schedule, in order; how many fired."""
    fired = 0
    while pending:
        _, step = pending.pop(0)
        step()
        fired += 1
    return fired


def test_p_holds_the_clock_and_p_again_counts_down_before_it_goes_on():
    h, clock, said, pending = holds()
    h.hold(Hold.USER)
    assert clock.paused and h.reasons == {Hold.USER} and said == [HOLD_TEXT[Hold.USER]]
    assert h.key_outcome() == "paused"
    h.release(Hold.USER)
    assert h.reasons == {Hold.COUNTDOWN} and clock.paused and h.key_outcome() == "countdown"
    assert said[-1] == "Moving again in 3…" and h.countdown == 2 and [s for s, _ in pending] == [0.5]
    run_steps(pending)
    assert said[1:] == ["Moving again in 3…", "Moving again in 2…", "Moving again in 1…", ""]
    assert not h and not clock.paused and clock.resumes == 1 and h.key_outcome() is None


def test_the_clock_goes_on_only_once_the_last_reason_has_ended():
    h, clock, said, pending = holds()
    h.hold(Hold.USER)
    h.hold(Hold.MODAL)
    h.hold(Hold.RESIZE)
    h.release(Hold.MODAL)
    h.release(Hold.USER)
    assert h.reasons == {Hold.RESIZE} and clock.paused and not pending
    assert said[-1] == "", "p's words are gone with it (a resize has none)"
    h.release(Hold.RESIZE)
    assert Hold.COUNTDOWN in h and run_steps(pending) == 3 and not clock.paused


def test_a_reason_with_words_keeps_them_when_another_ends():
    h, _, said, _ = holds()
    h.hold(Hold.BLUR)
    h.hold(Hold.USER)
    assert said[-1] == HOLD_TEXT[Hold.USER], "p's words come first"
    h.release(Hold.USER)
    assert said[-1] == HOLD_TEXT[Hold.BLUR] and h.reasons == {Hold.BLUR}
    h.hold(Hold.MODAL)
    n = len(said)
    h.release(Hold.MODAL)  # the focus still lost: its words again, no countdown
    assert said[n:] == [HOLD_TEXT[Hold.BLUR]] and Hold.COUNTDOWN not in h


def test_releasing_a_reason_that_does_not_hold_does_nothing():
    h, clock, said, pending = holds()
    h.release(Hold.MODAL)
    assert not h and not said and not pending and not clock.paused


def test_a_hold_during_the_countdown_ends_it_and_its_pending_step_counts_no_more():
    h, clock, said, pending = holds()
    h.hold(Hold.USER)
    h.release(Hold.USER)
    h.hold(Hold.BLUR)  # the window lost the focus during the countdown
    assert h.reasons == {Hold.BLUR} and h.countdown == 0
    assert run_steps(pending) == 1 and clock.paused, "the old step fired and did nothing"
    h.release(Hold.BLUR)
    assert h.reasons == {Hold.COUNTDOWN} and run_steps(pending) == 3 and not clock.paused


def test_a_countdown_begun_again_ends_the_earlier_ones_steps():
    h, clock, said, pending = holds()
    h.hold(Hold.USER)
    h.release(Hold.USER)
    first = pending.pop()
    h.hold(Hold.MODAL)
    h.release(Hold.MODAL)  # (a dialog opened and closed within a step)
    assert h.countdown == 2 and len(pending) == 1
    first[1]()
    assert h.countdown == 2 and len(pending) == 1, "only the new countdown counts"
    run_steps(pending)
    assert not h and not clock.paused and clock.resumes == 1


def test_a_stall_counts_down_from_a_clock_that_paused_itself():
    h, clock, said, pending = holds()
    clock.paused = True  # (the ticker pauses itself on a stall)
    assert h.key_outcome() == "paused"
    h.count_down()
    assert h.reasons == {Hold.COUNTDOWN} and run_steps(pending) == 3 and not clock.paused


def test_without_a_countdown_the_clock_goes_on_at_once():
    h, clock, said, pending = holds(countdown=False)
    h.hold(Hold.USER)
    h.release(Hold.USER)
    assert not h and not clock.paused and not pending and said[-1] == ""


def test_the_end_of_the_clock_clears_every_reason_and_a_countdown_under_way():
    h, clock, said, pending = holds()
    h.hold(Hold.RESIZE)
    h.release(Hold.RESIZE)
    h.end()
    assert not h and h.key_outcome() == "paused", "the clock stays as it was stopped"
    n = len(said)
    run_steps(pending)
    assert len(said) == n and clock.resumes == 0, "the countdown's pending step does nothing"


@pytest.mark.parametrize("steps", [1, 5])
def test_the_countdown_has_its_steps(steps):
    h, clock, said, pending = holds(steps=steps)
    h.count_down()
    assert run_steps(pending) == steps
    assert said == [f"Moving again in {k}…" for k in range(steps, 0, -1)] + [""]
