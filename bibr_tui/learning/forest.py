"""How a round's forest is fitted: ``RandomForestClassifier(n_estimators, random_state).fit(X, y)``, by
:func:`fast_forest` on the scikit-learn releases it reproduces, else by scikit-learn's ``fit`` — in this
process, or in a served study by its one learner process (:data:`LEARNER_ENV`,
:mod:`bibr_tui.learning.learner`), which fits with the same :func:`fit_forest`. Both the policies
(:mod:`bibr_tui.learning.policy`) and the learner import it from here, so neither imports the other to fit.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sklearn.ensemble import RandomForestClassifier

#: set by ``bibr-tui serve`` for its apps: the socket of the learner that fits their forests
LEARNER_ENV = "BIBR_TUI_LEARNER"


#: the scikit-learn releases whose forest fit :func:`fast_forest` reproduces (tests/core/test_policy.py
#: compares every tree's arrays with ``RandomForestClassifier.fit``'s); on others :func:`fit_forest` fits
#: with scikit-learn's own ``fit``
FAST_FIT_RELEASES = ("1.9",)


def fit_forest(X, y, *, random_state: int, n_estimators: int = 10) -> "RandomForestClassifier":
    """``RandomForestClassifier(n_estimators=n_estimators, random_state=random_state).fit(X, y)``: by
    :func:`fast_forest` on the scikit-learn releases of :data:`FAST_FIT_RELEASES`, else by ``fit``."""
    if fast_fit_release():
        return fast_forest(X, y, random_state=random_state, n_estimators=n_estimators)
    from sklearn.ensemble import RandomForestClassifier

    return RandomForestClassifier(n_estimators=n_estimators, random_state=random_state).fit(X, y)


def fast_fit_release() -> bool:
    """Whether the installed scikit-learn is one of :data:`FAST_FIT_RELEASES`."""
    import sklearn

    return ".".join(sklearn.__version__.split(".")[:2]) in FAST_FIT_RELEASES


#: this thread's three generators of :func:`fast_forest`, made once: each is seeded before every use (a
#: ``RandomState()`` drew its seed from the OS, 0.28 ms, and ``RandomState(seed)`` 0.15 ms, against 2 µs for
#: ``seed``: three a fit were 1 % of a simulated participant); per thread, as the learner fits in threads
_GENERATORS = threading.local()


def _generators(np) -> tuple:
    """This thread's ``(seeds, draw, split)`` generators (``numpy.random.RandomState``, to be seeded)."""
    gens = getattr(_GENERATORS, "gens", None)
    if gens is None:
        gens = _GENERATORS.gens = (np.random.RandomState(), np.random.RandomState(), np.random.RandomState())
    return gens


def fast_forest(X, y, *, random_state: int, n_estimators: int = 10) -> "RandomForestClassifier":
    """The forest ``RandomForestClassifier(n_estimators, random_state).fit(X, y)`` gives (default
    parameters: bootstrap, Gini, ``max_features="sqrt"``, depth unbounded), built by the same Cython
    tree builder with the same random numbers, without ``fit``'s per-tree overhead (parameter
    validation, estimator cloning, joblib dispatch, target checks: 90 % of the fit of a round's forest
    of 10 trees on a thousand rows). As in scikit-learn 1.9: each tree's seed is the forest's
    ``RandomState(random_state).randint(2**31 - 1)`` in turn; its bootstrap ``RandomState(seed)
    .randint(0, n, n)`` counted as sample weights; its splitter seeded by ``RandomState(seed)``; the
    labels encoded by ``numpy.unique``, the features float32. The forest is a fitted
    ``RandomForestClassifier`` (``predict`` works)."""
    import numpy as np
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.tree import DecisionTreeClassifier
    from sklearn.tree._criterion import Gini
    from sklearn.tree._splitter import BestSplitter
    from sklearn.tree._tree import DepthFirstTreeBuilder, Tree

    max_int = int(np.iinfo(np.int32).max)
    forest = RandomForestClassifier(n_estimators=n_estimators, random_state=random_state)
    Xf = np.ascontiguousarray(X, dtype=np.float32)
    n, n_features = Xf.shape
    classes, encoded = np.unique(np.asarray(y), return_inverse=True)
    yf = np.ascontiguousarray(encoded.reshape(-1, 1), dtype=np.float64)
    n_classes = np.array([classes.shape[0]], dtype=np.intp)
    max_features = max(1, int(np.sqrt(n_features)))
    seeds, draw, split = _generators(np)
    seeds.seed(random_state)  # the state of RandomState(random_state)
    forest._validate_estimator()
    trees = []
    for _ in range(n_estimators):
        seed = seeds.randint(max_int)
        draw.seed(seed)  # the same state as RandomState(seed), without seeding a new generator from the OS
        weight = np.bincount(draw.randint(0, n, n), minlength=n).astype(np.float64)
        split.seed(seed)
        tree = Tree(n_features, n_classes, 1)
        DepthFirstTreeBuilder(BestSplitter(Gini(1, n_classes), max_features, 1, 0.0, split, None),
                              2, 1, 0.0, max_int, 0.0).build(tree, Xf, yf, weight, None)
        est = DecisionTreeClassifier(max_features="sqrt", random_state=seed)
        est.n_features_in_, est.n_outputs_, est.max_features_ = n_features, 1, max_features
        est.classes_, est.n_classes_ = np.arange(classes.shape[0], dtype=np.float64), n_classes[0]
        est.tree_ = tree
        trees.append(est)
    forest.estimators_ = trees
    forest.n_features_in_, forest.n_outputs_, forest.classes_, forest.n_classes_ = n_features, 1, classes, \
        int(n_classes[0])
    forest._n_samples, forest._n_samples_bootstrap, forest._sample_weight = n, n, None
    return forest
