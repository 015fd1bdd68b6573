"""ForestPolicy must equal RandomForestClassifier.predict on every joint state."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bibr_tui.learning.forest import fast_fit_release, fast_forest  # noqa: F401 (the skipif strings read it, at setup)
from bibr_tui.learning.policy import ACTION_INDEX, features, fit_policy
from bibr_tui.study.game import Game
from bibr_tui.study.headless import play_game
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.maps import resolve_map
from builders import round_ready_game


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


# --- the fast fit (issue 27 item 4): the very forest RandomForestClassifier.fit gives ----------------------
def sklearn_forest(X, y, random_state, n_estimators=10):
    from sklearn.ensemble import RandomForestClassifier

    return RandomForestClassifier(n_estimators=n_estimators, random_state=random_state).fit(
        np.asarray(X, dtype=np.int64), np.asarray(y, dtype=np.int64))


TREE_ARRAYS = ("children_left", "children_right", "feature", "threshold", "value", "impurity", "n_node_samples",
               "weighted_n_node_samples", "missing_go_to_left")


def assert_same_forest(fast, slow, X):
    assert len(fast.estimators_) == len(slow.estimators_)
    for a, b in zip(fast.estimators_, slow.estimators_):
        assert a.get_params() == b.get_params()  # the tree's seed among them
        assert set(vars(a)) == set(vars(b))
        assert a.tree_.node_count == b.tree_.node_count and a.tree_.max_depth == b.tree_.max_depth
        for name in TREE_ARRAYS:
            x, y = getattr(a.tree_, name), getattr(b.tree_, name)
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        assert np.array_equal(a.classes_, b.classes_) and a.classes_.dtype == b.classes_.dtype
        assert a.n_classes_ == b.n_classes_ and type(a.n_classes_) is type(b.n_classes_)
        assert (a.n_features_in_, a.n_outputs_, a.max_features_) == (b.n_features_in_, b.n_outputs_, b.max_features_)
    assert set(vars(fast)) == set(vars(slow)) and fast.get_params() == slow.get_params()
    assert np.array_equal(fast.classes_, slow.classes_) and fast.classes_.dtype == slow.classes_.dtype
    assert fast.n_classes_ == slow.n_classes_ and type(fast.n_classes_) is type(slow.n_classes_)
    assert np.array_equal(fast.predict(X), slow.predict(X))
    assert np.array_equal(fast.predict_proba(X), slow.predict_proba(X))


@pytest.mark.skipif("not fast_fit_release()", reason="this scikit-learn release is fitted by its own fit")
@pytest.mark.parametrize("n_features, n_rows, labels, seed, trees", [
    (4, 1200, 4, 0, 10), (4, 400, 4, 7, 10), (2, 300, 4, 3, 10),  # joint and own features
    (8, 900, 4, 11, 10), (6, 500, 3, 5, 10),  # four and three blocks
    (4, 1, 1, 2, 10), (4, 5, 2, 9, 3), (4, 60, 1, 4, 10),  # one row, a few, one class
])
def test_the_fast_fit_is_the_forest_of_sklearn_s_fit(n_features, n_rows, labels, seed, trees):
    rng = np.random.default_rng(seed)
    X = rng.integers(0, 300, (n_rows, n_features))
    X[: n_rows // 2] = X[0]  # repeated rows, as a block waiting gives: ties in every split
    y = rng.choice(rng.permutation(4)[:labels], n_rows)  # some actions absent: classes not 0..k-1
    fast = fast_forest(X, y, random_state=seed, n_estimators=trees)
    assert_same_forest(fast, sklearn_forest(X, y, seed, trees), X)


@pytest.mark.skipif("not fast_fit_release()", reason="this scikit-learn release is fitted by its own fit")
@pytest.mark.parametrize("map_name, motion", [("symmetric", "pixels"), ("asymmetric", "pixels"),
                                              ("pilot", "cells"), ("symmetric", "cells")])
def test_a_round_s_forests_are_sklearn_s_on_the_bundled_maps(map_name, motion):
    g = round_ready_game(map_name, 1, motion)
    for agent in (0, 1):
        X, y = g.training_rows(agent)
        labels = [ACTION_INDEX[a] for a in y]
        rs = g.forest_seed(1, agent)
        fast = fit_policy(X, y, random_state=rs).forest
        assert_same_forest(fast, sklearn_forest(X, labels, rs), np.asarray(X))
