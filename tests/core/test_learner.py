"""learning/learner: the served study's one forest fitter gives the very policy an app fits itself."""

import json
import os
import random
import socket
import struct

import numpy as np
import pytest

from bibr_tui.learning import learner as L
from bibr_tui.learning.forest import LEARNER_ENV, fit_forest
from bibr_tui.learning.policy import ACTION_INDEX, ForestPolicy, fit_policy
from bibr_tui.world.dynamics import ACTIONS


def rows(seed: int, n: int = 300, width: int = 4):
    rng = random.Random(seed)
    X = [[rng.randrange(0, 240, 2) for _ in range(width)] for _ in range(n)]
    y = [rng.choice(ACTIONS[:3]) if r[0] < 120 else rng.choice(ACTIONS) for r in X]
    return X, y


def states(seed: int, n: int = 2000):
    rng = random.Random(seed)
    return [((rng.randrange(0, 240, 2), rng.randrange(0, 240, 2)), (rng.randrange(0, 240, 2), rng.randrange(0, 240, 2)))
            for _ in range(n)]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_trees_through_json_are_the_same_policy(seed):
    X, y = rows(seed)
    forest = fit_forest(np.asarray(X), np.asarray([ACTION_INDEX[a] for a in y]), random_state=seed, n_estimators=10)
    here = ForestPolicy(forest)
    there = ForestPolicy(None, data=json.loads(json.dumps(L.tree_data(forest))))
    assert there._trees == here._trees and there.classes == here.classes
    assert [there(s) for s in states(seed)] == [here(s) for s in states(seed)]


@pytest.fixture(scope="module")
def learner():
    lrn = L.Learner()
    try:
        assert lrn.ready(), "the learner did not start"
        yield lrn
    finally:
        lrn.stop()


def test_a_served_app_fits_through_the_learner_with_the_same_result(learner, monkeypatch):
    X, y = rows(7)
    alone = fit_policy(X, y, random_state=11, n_estimators=10)
    monkeypatch.setenv(LEARNER_ENV, learner.path)
    served = fit_policy(X, y, random_state=11, n_estimators=10)
    assert served.forest is None and alone.forest is not None   # fitted there, not here
    assert served._trees == alone._trees and served.classes == alone.classes
    monkeypatch.delenv(LEARNER_ENV)
    own_alone = fit_policy([r[2:] for r in X], y, random_state=3, own=1)
    monkeypatch.setenv(LEARNER_ENV, learner.path)
    own = fit_policy([r[2:] for r in X], y, random_state=3, own=1)
    assert own.own == 1 and own.forest is None and own._trees == own_alone._trees


def test_without_a_learner_the_app_fits_itself(monkeypatch, tmp_path):
    X, y = rows(8)
    monkeypatch.setenv(LEARNER_ENV, str(tmp_path / "no-such.sock"))
    p = fit_policy(X, y, random_state=1)
    assert p.forest is not None
    assert p._trees == ForestPolicy(p.forest)._trees


def test_bad_requests_are_answered_or_dropped_and_the_learner_keeps_working(learner):
    """A bounded fuzz of frames (valid JSON of wrong shapes, garbage, oversized heads, truncated
    bodies): every one is answered with an error or its connection dropped, and a good fit follows."""
    rng = random.Random(5)
    shapes = [[], {}, {"X": []}, {"X": [[1, 2]], "y": [0, 1]}, {"X": [[1, 2], [1]], "y": [0, 1]},
              {"X": [[1, True]], "y": [0], "random_state": 1, "n_estimators": 1},
              {"X": [[1, 2]], "y": [0], "random_state": -1, "n_estimators": 1},
              {"X": [[1, 2]], "y": [0], "random_state": 1, "n_estimators": 10**6}, "x", 3, None]
    cases = 0
    for shape in shapes:
        with socket.socket(socket.AF_UNIX) as s:
            s.settimeout(10)
            s.connect(learner.path)
            L._send(s, shape)
            assert "error" in L._recv(s)
        cases += 1
    for _ in range(40):
        with socket.socket(socket.AF_UNIX) as s:
            s.settimeout(10)
            s.connect(learner.path)
            kind = rng.randrange(3)
            if kind == 0:
                body = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64)))
                s.sendall(struct.pack(">Q", len(body)) + body)
            elif kind == 1:
                s.sendall(struct.pack(">Q", L.MAX_FRAME + 1))
            else:
                s.sendall(struct.pack(">Q", 100) + b"{")
                s.shutdown(socket.SHUT_WR)
            try:
                s.recv(1)
            except OSError:
                pass
        cases += 1
    assert cases == len(shapes) + 40
    X, y = rows(9, n=50)
    got = L.remote_fit(learner.path, X, [ACTION_INDEX[a] for a in y], random_state=2, n_estimators=3)
    assert got is not None and len(got["trees"]) == 3


def test_the_learner_directory_is_private(learner):
    assert os.stat(learner.dir).st_mode & 0o077 == 0


def test_a_learner_that_does_not_answer_is_given_up_after_one_timeout(tmp_path, monkeypatch):
    """A hung learner (here: a socket that is listened on and never answered) costs one timeout, then the
    app fits in its own process at once for the rest of its life."""
    import time

    monkeypatch.setattr(L, "_given_up", set())
    path = str(tmp_path / "hung.sock")
    with socket.socket(socket.AF_UNIX) as hung:
        hung.bind(path)
        hung.listen(8)
        X, y = rows(3, n=20)
        t = time.monotonic()
        assert L.remote_fit(path, X, [ACTION_INDEX[a] for a in y], random_state=1, n_estimators=2,
                            timeout_s=0.3) is None
        assert time.monotonic() - t >= 0.3
        assert path in L._given_up

        def no_socket(*a, **k):
            raise AssertionError("a given-up learner was asked again")

        monkeypatch.setattr(L.socket, "socket", no_socket)
        assert L.remote_fit(path, X, [ACTION_INDEX[a] for a in y], random_state=1, n_estimators=2,
                            timeout_s=0.3) is None
        monkeypatch.undo()
    # one that is only not listening yet is asked again
    missing = str(tmp_path / "later.sock")
    assert L.remote_fit(missing, X, [0] * len(X), random_state=1, n_estimators=2) is None
    assert missing not in L._given_up
