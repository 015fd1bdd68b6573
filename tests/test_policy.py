"""ForestPolicy must equal RandomForestClassifier.predict on every joint state."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bibr_tui.learning.policy import ACTION_INDEX, features, fit_policy
from bibr_tui.study.game import Game
from bibr_tui.study.headless import play_game
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.maps import resolve_map


def all_joint_states(w):
    return [(a, b) for a, b in itertools.product(w.free_cells, repeat=2) if a != b]


def assert_equals_predict(policy, states):
    X = np.asarray([features(s) for s in states])
    expected = [ACTIONS[int(k)] for k in policy.forest.predict(X)]
    got = policy.predict_many(states)
    mismatches = [(s, g, e) for s, g, e in zip(states, got, expected) if g != e]
    assert not mismatches, f"{len(mismatches)} of {len(states)} states differ, e.g. {mismatches[:3]}"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forest_on_noisy_random_labels_matches_predict_everywhere(seed):
    # Random labels make many near-ties between classes: the hardest case for exactness.
    w = resolve_map("symmetric")
    rng = np.random.default_rng(seed)
    states = all_joint_states(w)
    rows = [states[k] for k in rng.choice(len(states), 400)]
    y = [ACTIONS[k] for k in rng.integers(0, 4, len(rows))]
    policy = fit_policy([features(s) for s in rows], y, random_state=seed)
    assert_equals_predict(policy, states)


@pytest.mark.parametrize("method", ["bibr", "joint"])
def test_forests_trained_on_real_demonstrations_match_predict_everywhere(method):
    w = resolve_map("asymmetric")
    g = play_game(Game(w, method, label="a", seed=3, index=1), seed=3)
    states = all_joint_states(w)
    for p in g.policies:
        assert p is not None
        assert_equals_predict(p, states)


def test_a_single_class_forest_always_answers_that_class():
    p = fit_policy([[1, 1, 1, 5], [1, 2, 1, 5]], ["right", "right"], random_state=0)
    assert p(((3, 3), (1, 1))) == "right"


def test_fit_without_rows_is_refused():
    with pytest.raises(ValueError):
        fit_policy([], [], random_state=0)


def test_labels_are_encoded_by_action_index():
    assert [ACTION_INDEX[a] for a in ACTIONS] == [0, 1, 2, 3]
