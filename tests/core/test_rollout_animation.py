"""The rollout animation (bibr_tui/ui/animation.py) without an app: the frames of a rollout on the OPEN
room, where both blocks move in each of its 6 ticks (the left block down, right x4, down; the right one
left x4, down x2)."""

from __future__ import annotations

import pytest

from bibr_tui.learning.rollout import rollout
from bibr_tui.ui.animation import RolloutAnimation, rollout_stride, trails_between
from builders import OPEN

GO_LEFT_BLOCK = lambda pos: "down" if pos[0][0] == 1 or pos[0][1] == 5 else "right"  # noqa: E731
GO_RIGHT_BLOCK = lambda pos: "left" if pos[1][1] > 1 else "down"  # noqa: E731
#: where each block is before each of the 6 ticks, counted on the map (row, column)
LEFT = [(1, 1), (2, 1), (2, 2), (2, 3), (2, 4), (2, 5)]
RIGHT = [(1, 5), (1, 4), (1, 3), (1, 2), (1, 1), (2, 1)]


@pytest.fixture
def ep():
    ep = rollout(OPEN, (GO_LEFT_BLOCK, GO_RIGHT_BLOCK), tick_ms=20.0)
    assert ep.status == "success" and [t.positions for t in ep.ticks] == list(zip(LEFT, RIGHT, strict=True))
    return ep


def test_each_tick_leaves_a_trail_where_each_block_was_shaded_by_its_third(ep):
    # 6 ticks: ticks 0-1 light, 2-3 medium, 4-5 dark
    assert trails_between(ep, 0, 6) == [(i, (LEFT, RIGHT)[i][j], j // 2) for j in range(6) for i in (0, 1)]
    assert trails_between(ep, 2, 3) == [(0, (2, 2), 1), (1, (1, 3), 1)]
    assert trails_between(ep, 4, 4) == []


def test_a_block_that_does_not_move_in_a_tick_leaves_no_trail():
    ep = rollout(OPEN, (lambda pos: "right", None), horizon=3)
    assert [i for i, _, _ in trails_between(ep, 0, 3)] == [0, 0, 0]


def test_a_short_rollout_is_shown_a_tick_a_frame_then_ends_on_its_final_positions(ep):
    anim = RolloutAnimation(ep, 20.0)
    assert anim.stride == 1
    f = anim.frame(1)
    assert f.trails == [(0, (1, 1), 0), (1, (1, 5), 0)] and f.positions == ep.ticks[1].positions
    assert f.shown == 1 and not f.done
    frames = [anim.frame(k) for k in range(2, 7)]
    assert [f.shown for f in frames] == [2, 3, 4, 5, 6] and [f.done for f in frames] == [False] * 4 + [True]
    assert frames[-1].positions == ep.final_positions == OPEN.goals


def test_a_long_rollout_is_shown_stride_ticks_a_frame_none_skipped(ep):
    anim = RolloutAnimation(ep, 2000.0)  # 6 ticks of 2 s: 12 s, over ROLLOUT_MAX_S
    assert anim.stride == rollout_stride(6, 2000.0) == 2
    frames = [anim.frame(k) for k in (1, 2, 3)]
    assert [f.shown for f in frames] == [2, 4, 6] and frames[-1].done
    assert [t for f in frames for t in f.trails] == trails_between(ep, 0, 6)
    assert frames[0].positions == ep.ticks[2].positions


def test_the_rest_is_every_tick_not_shown_yet(ep):
    anim = RolloutAnimation(ep, 20.0)
    anim.frame(2)
    rest = anim.rest()
    assert rest.done and rest.shown == 6 and rest.trails == trails_between(ep, 2, 6)
    assert rest.positions == ep.final_positions
    assert anim.frame(7).trails == [] and anim.shown == 6, "nothing is shown twice"


def test_the_counts_are_the_ticks_so_far_and_at_the_end_the_whole_rollouts():
    ep = rollout(OPEN, (lambda pos: "right", None), horizon=8, tick_ms=20.0)  # right into the wall: a loop
    assert ep.end_reason == "loop" and ep.metrics.steps[0] == 8, "a loop is measured to its horizon"
    anim = RolloutAnimation(ep, 20.0)
    n = len(ep.ticks)
    assert anim.counts(0).controllers == ("policy", "policy") and anim.counts(0).t_ms == 0.0
    mid = anim.counts(2)
    assert mid.ticks == ep.ticks[:2] and mid.t_ms == 40.0 and mid.controllers == ("policy", "hold")
    assert mid.metrics is None
    end = anim.counts(n)
    assert end.ticks == ep.ticks and end.t_ms == n * 20.0 and end.metrics is ep.metrics


def test_a_stall_is_noted_at_the_tick_shown_and_handed_over_once(ep):
    anim = RolloutAnimation(ep, 20.0)
    anim.frame(3)
    anim.stall(812.5)
    anim.frame(4)
    anim.stall(90.0)
    assert anim.take_stalls() == [{"t_ms": 60.0, "length_ms": 812.5}, {"t_ms": 80.0, "length_ms": 90.0}]
    assert anim.take_stalls() == []
