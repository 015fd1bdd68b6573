"""Per-agent Random Forest policies (paper §V-B: "a Random Forest Classifier,
composed of 10 trees and splitting nodes on the state").

Features are the joint state ``[row0, col0, row1, col1]`` (``features = "joint"``,
the default; with three or four blocks every block's position in block order, 2N features), or the agent's own position ``[row_i, col_i]`` (``features = "own"``,
the paper's "splitting nodes on the state (x ∈ ℝ²)" read as one block's place);
the label is that agent's action. A rollout or a best-response search asks the policy for one
state at a time, and scikit-learn's ``predict`` costs about 0.6 ms per call
(input validation and thread dispatch), while a batched ``predict`` over every
joint state costs tens of milliseconds per agent on the bundled maps. So
:class:`ForestPolicy` walks the fitted trees' node arrays directly, once per
state, and caches the answer. It reproduces ``RandomForestClassifier.predict``
bit for bit (tested on every joint state):

- each tree's leaf value is its class-probability row (scikit-learn ≥ 1.4 stores
  fractions in ``tree_.value`` and ``DecisionTreeClassifier.predict_proba``
  returns them as they are);
- the forest adds the rows in estimator order starting from zeros, divides by the
  number of trees, and takes the first maximum (``numpy.argmax``);
- features are compared as ``x <= threshold``; our features are small integers,
  exact in the float32 that scikit-learn converts them to.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from bibr_tui.world.dynamics import ACTIONS, Positions

if TYPE_CHECKING:
    from sklearn.ensemble import RandomForestClassifier

ACTION_INDEX = {a: k for k, a in enumerate(ACTIONS)}
#: what a forest splits on (module docstring)
FEATURES = ("joint", "own")


def features(positions: Positions, own: int | None = None) -> list[int]:
    """A training row: the joint state, or (``own`` = the agent) that agent's position only."""
    if own is not None:
        return [positions[own][0], positions[own][1]]
    return [v for p in positions for v in p]


def own_agent(feature_set: str, agent: int) -> int | None:
    """The ``own`` argument of :func:`features` for ``agent`` under ``feature_set`` (:data:`FEATURES`)."""
    if feature_set not in FEATURES:
        raise ValueError(f"unknown features {feature_set!r} (known: {', '.join(FEATURES)})")
    return agent if feature_set == "own" else None


class ForestPolicy:
    """Exact, cached evaluation of a fitted ``RandomForestClassifier``; ``own``: it was fitted on
    that agent's position only (it is still asked with the joint state)."""

    def __init__(self, forest: "RandomForestClassifier", own: int | None = None):
        self.forest = forest
        self.own = own
        self.classes: list[str] = [ACTIONS[int(c)] for c in forest.classes_]
        self._n_trees = len(forest.estimators_)
        self._trees = []
        for est in forest.estimators_:
            t = est.tree_
            self._trees.append((
                t.children_left.tolist(),
                t.children_right.tolist(),
                t.feature.tolist(),
                t.threshold.tolist(),
                [row[0] for row in t.value.tolist()],
            ))
        self._cache: dict[Positions, str] = {}

    def __call__(self, positions: Positions) -> str:
        hit = self._cache.get(positions)
        if hit is not None:
            return hit
        if self.own is not None:
            x: tuple[int, ...] = positions[self.own]
        elif len(positions) == 2:
            (r0, c0), (r1, c1) = positions
            x = (r0, c0, r1, c1)
        else:
            x = tuple(v for p in positions for v in p)
        acc: list[float] | None = None
        for left, right, feat, thr, value in self._trees:
            node = 0
            child = left[0]
            while child != -1:
                node = child if x[feat[node]] <= thr[node] else right[node]
                child = left[node]
            v = value[node]
            # numpy starts from zeros: 0.0 + v == v, then adds tree by tree in estimator order
            acc = list(v) if acc is None else [a + b for a, b in zip(acc, v)]
        assert acc is not None
        n = self._n_trees
        best = 0
        best_p = acc[0] / n
        for k in range(1, len(acc)):
            p = acc[k] / n
            if p > best_p:
                best, best_p = k, p
        action = self.classes[best]
        self._cache[positions] = action
        return action

    def predict_many(self, states: Sequence[Positions]) -> list[str]:
        return [self(s) for s in states]


def fit_policy(X: Sequence[Sequence[int]], y: Sequence[str], *, random_state: int,
               n_estimators: int = 10, own: int | None = None) -> ForestPolicy:
    """Fit one agent's forest on state rows ``X`` (``own``: rows of that agent's position only) and
    action labels ``y``."""
    import numpy as np
    from sklearn.ensemble import RandomForestClassifier

    if len(X) == 0:
        raise ValueError("no training rows")
    forest = RandomForestClassifier(n_estimators=n_estimators, random_state=random_state)
    forest.fit(np.asarray(X, dtype=np.int64), np.asarray([ACTION_INDEX[a] for a in y], dtype=np.int64))
    return ForestPolicy(forest, own)
