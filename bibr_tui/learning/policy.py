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

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

from bibr_tui.learning.forest import LEARNER_ENV, fit_forest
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
    if len(positions) == 2:  # the usual case, without the nested comprehension (a round makes thousands)
        (r0, c0), (r1, c1) = positions
        return [r0, c0, r1, c1]
    return [v for p in positions for v in p]


def own_agent(feature_set: str, agent: int) -> int | None:
    """The ``own`` argument of :func:`features` for ``agent`` under ``feature_set`` (:data:`FEATURES`)."""
    if feature_set not in FEATURES:
        raise ValueError(f"unknown features {feature_set!r} (known: {', '.join(FEATURES)})")
    return agent if feature_set == "own" else None


class ForestPolicy:
    """Exact, cached evaluation of a fitted ``RandomForestClassifier``; ``own``: it was fitted on
    that agent's position only (it is still asked with the joint state)."""

    def __init__(self, forest: "RandomForestClassifier | None", own: int | None = None, *,
                 data: dict | None = None):
        #: the fitted forest (None for one fitted by the served study's learner: ``data`` holds its trees)
        self.forest = forest
        self.own = own
        # per tree: per node (feature, threshold, left child, right child), a leaf's left child -1; and
        # the leaves' class-probability rows (walking one list of tuples: a lookup a node, not four)
        if data is not None:  # learner.tree_data's form
            self.classes: list[str] = [ACTIONS[int(c)] for c in data["classes"]]
            self._trees = [([tuple(n) for n in t["nodes"]], t["values"]) for t in data["trees"]]
        else:
            self.classes = [ACTIONS[int(c)] for c in forest.classes_]
            self._trees = []
            for est in forest.estimators_:
                t = est.tree_
                self._trees.append((list(zip(t.feature.tolist(), t.threshold.tolist(), t.children_left.tolist(),
                                             t.children_right.tolist())),
                                    t.value[:, 0, :].tolist()))  # (nodes, 1, classes): the rows
        self._n_trees = len(self._trees)
        self._cache: dict[Positions, str] = {}
        self._regions: dict[Positions, tuple[str, tuple[float, ...], tuple[float, ...]]] = {}
        self._votes: dict[tuple[int, ...], str] = {}
        #: the last region :meth:`__call__` walked (None: none yet)
        self._box: tuple[str, tuple[float, ...], tuple[float, ...]] | None = None

    def __call__(self, positions: Positions) -> str:
        """The forest's action for ``positions``. A state not asked before is first tried against the box of
        the last one that was walked (:meth:`region`: every state inside it gets its action), then walked,
        its box kept: a block that follows the policy moves a step a tick, and nine in ten new states of a
        simulated participant lie in the last box (a walk is ten trees' paths, the box eight comparisons)."""
        hit = self._cache.get(positions)
        if hit is not None:
            return hit
        x = self._x(positions)
        box = self._box
        if box is not None:
            action, lo, hi = box
            if len(x) == 4:
                inside = lo[0] < x[0] <= hi[0] and lo[1] < x[1] <= hi[1] and lo[2] < x[2] <= hi[2] \
                    and lo[3] < x[3] <= hi[3]
            else:
                inside = all(lo[f] < v <= hi[f] for f, v in enumerate(x))
            if inside:
                self._cache[positions] = action
                return action
        box = self._box = self.region(positions)
        return box[0]

    def walk(self, positions: Positions) -> str:
        """The forest's action for ``positions`` by walking every tree (what :meth:`__call__` gives; not
        cached: the plain computation the tests compare with)."""
        x = self._x(positions)
        leaves = []
        for nodes, _ in self._trees:
            node = 0
            f, t, left, right = nodes[0]
            while left != -1:
                node = left if x[f] <= t else right
                f, t, left, right = nodes[node]
            leaves.append(node)
        return self._vote(tuple(leaves))

    def _vote(self, leaves: tuple[int, ...]) -> str:
        """The forest's answer for one leaf of each tree (cached: the states of a region share their
        leaves, and adding up the class probabilities is most of a walk's cost)."""
        hit = self._votes.get(leaves)
        if hit is not None:
            return hit
        rows = [value[node] for (_, value), node in zip(self._trees, leaves)]
        # numpy starts from zeros and adds tree by tree in estimator order: sum() does the same (0 + v == v)
        n = self._n_trees
        best = 0
        best_p = -1.0
        for k, col in enumerate(zip(*rows)):
            p = sum(col) / n
            if p > best_p:
                best, best_p = k, p
        action = self._votes[leaves] = self.classes[best]
        return action

    def predict_many(self, states: Sequence[Positions]) -> list[str]:
        return [self(s) for s in states]

    def region(self, positions: Positions) -> tuple[str, tuple[float, ...], tuple[float, ...]]:
        """The action for ``positions`` and the box of feature vectors around it that every tree sends to
        the same leaf: each feature ``x[f]`` with ``lo[f] < x[f] <= hi[f]`` (the splits on the way down,
        ``x <= threshold`` left). Any state whose features lie in the box gets this action, so a caller
        that moves a block step by step (the demonstrator's look-ahead) asks again only when it leaves
        the box. The features are those of :func:`features` (``own``: the agent's position)."""
        hit = self._regions.get(positions)
        if hit is not None:
            return hit
        x = self._x(positions)
        inf = float("inf")
        lo, hi = [-inf] * len(x), [inf] * len(x)
        leaves = []
        for nodes, _ in self._trees:
            node = 0
            f, t, left, right = nodes[0]
            while left != -1:
                if x[f] <= t:
                    if t < hi[f]:
                        hi[f] = t
                    node = left
                else:
                    if t > lo[f]:
                        lo[f] = t
                    node = right
                f, t, left, right = nodes[node]
            leaves.append(node)
        action = self._cache.get(positions)
        if action is None:
            action = self._cache[positions] = self._vote(tuple(leaves))
        hit = self._regions[positions] = (action, tuple(lo), tuple(hi))
        return hit

    def _x(self, positions: Positions) -> tuple[int, ...]:
        if self.own is not None:
            return positions[self.own]
        if len(positions) == 2:
            (r0, c0), (r1, c1) = positions
            return (r0, c0, r1, c1)
        return tuple(v for p in positions for v in p)


def fit_policy(X: Sequence[Sequence[int]], y: Sequence[str], *, random_state: int,
               n_estimators: int = 10, own: int | None = None) -> ForestPolicy:
    """Fit one agent's forest on state rows ``X`` (``own``: rows of that agent's position only) and
    action labels ``y``: ``RandomForestClassifier(n_estimators, random_state=random_state).fit``, the
    very forest (:func:`fit_forest`)."""
    if len(X) == 0:
        raise ValueError("no training rows")
    learner = os.environ.get(LEARNER_ENV)
    if learner:  # a served study: its one learner process fits (bibr_tui.learning.learner)
        from bibr_tui.learning.learner import remote_fit

        data = remote_fit(learner, [list(map(int, r)) for r in X], [ACTION_INDEX[a] for a in y],
                          random_state=random_state, n_estimators=n_estimators)
        if data is not None:
            return ForestPolicy(None, own, data=data)
    import numpy as np

    return ForestPolicy(fit_forest(np.asarray(X, dtype=np.int64),
                                   np.asarray([ACTION_INDEX[a] for a in y], dtype=np.int64),
                                   random_state=random_state, n_estimators=n_estimators), own)
