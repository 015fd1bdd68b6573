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
    with pytest.raises(ValueError, match="^no training rows$"):
        fit_policy([], [], random_state=0)
    # one row is enough
    assert fit_policy([[1, 1, 5, 5]], ["up"], random_state=0)(((1, 1), (5, 5))) == "up"


def test_labels_are_encoded_by_action_index_and_decoded_back():
    """The forest is fitted on integer labels (ACTION_INDEX) and ForestPolicy decodes its classes
    back to action names: four well-separated clusters of states, one per action, must each get
    their own action back, and a forest that saw only some actions names exactly those, in the
    order up, down, left, right."""
    clusters = {"up": ((1, 1), (9, 9)), "down": ((1, 8), (9, 9)), "left": ((8, 1), (9, 9)), "right": ((8, 8), (9, 9))}
    X, y = [], []
    for action, ((r, c), (r1, c1)) in clusters.items():
        for dr in (0, 1):
            for dc in (0, 1):
                X.append([r + dr, c + dc, r1, c1])
                y.append(action)
    p = fit_policy(X, y, random_state=0)
    assert p.classes == ["up", "down", "left", "right"]
    assert {a: p(state) for a, state in clusters.items()} == {a: a for a in clusters}
    assert sorted(int(c) for c in p.forest.classes_) == [0, 1, 2, 3]
    two = fit_policy([[1, 1, 9, 9], [1, 2, 9, 9], [8, 8, 9, 9], [8, 7, 9, 9]], ["right", "right", "down", "down"],
                     random_state=0)
    assert two.classes == ["down", "right"]
    assert two(((1, 1), (9, 9))) == "right" and two(((8, 8), (9, 9))) == "down"
    assert ACTION_INDEX == {"up": 0, "down": 1, "left": 2, "right": 3}, "the encoding stored in no file, but fixed"


def test_the_forest_has_the_paper_s_ten_trees_and_a_fixed_seed():
    """§V-B: "a Random Forest Classifier, composed of 10 trees"; the same seed gives the same forest."""
    X = [[r, c, 5, 5] for r in range(4) for c in range(4)]
    y = [ACTIONS[(r + c) % 4] for r in range(4) for c in range(4)]
    a, b = fit_policy(X, y, random_state=3), fit_policy(X, y, random_state=3)
    assert len(a.forest.estimators_) == 10 and a.forest.random_state == 3
    states = [((r, c), (5, 5)) for r in range(4) for c in range(4)]
    assert a.predict_many(states) == b.predict_many(states)
