"""The HUD's running count (:class:`MetricsCounter`) equals the metrics of all ticks so far, however
the ticks come in (issue 27 item 1: no recount over all ticks per HUD update)."""

from __future__ import annotations

import random

import pytest

from bibr_tui.world.episode import EpisodeRecorder, compute_metrics, metrics_counter
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import ACTIONS, make_world


@pytest.mark.parametrize("bump_count", ["tick", "hit"])
@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_the_running_count_equals_the_count_of_every_prefix(bump_count, motion):
    w = make_world(resolve_map("symmetric"), motion)
    rng = random.Random(7)
    rec = EpisodeRecorder(w, "demonstration", bump_count=bump_count)
    heads = [None, None]
    for k in range(400):
        if rng.random() < 0.08:
            heads[rng.randrange(2)] = rng.choice(ACTIONS)
        rec.tick(tuple(heads), ("human", "human"), 20.0 * (k + 1))
    ticks = rec.ticks
    assert any(any(t.bumped) for t in ticks) and any(t.actions[0] for t in ticks)
    counter = metrics_counter(w, bump_count=bump_count)
    n = 0
    while n < len(ticks):
        n = min(len(ticks), n + rng.randrange(0, 17))
        got = counter.extend(ticks[counter.n_ticks:n])
        assert counter.n_ticks == n
        assert got == compute_metrics(w, ticks[:n], bump_count=bump_count)
