"""One forest fitter for every app of a served study.

``bibr-tui serve`` runs one app process per browser, and each app that fits its own forests imports
scikit-learn, which with its SciPy and pandas imports holds about 90 MB of private memory per process
(measured: ``import sklearn`` adds 149 MB of resident and 89 MB of private memory to a Python that
has Textual and NumPy). So the server starts one *learner* process that imports scikit-learn once,
listens on a Unix socket in a private directory (mode 0700), and fits the forests of every app; the
apps find it through the environment variable :data:`ENV` and never import scikit-learn.

The learner fits with the same :func:`~bibr_tui.learning.forest.fit_forest` and sends each tree's node
arrays back as JSON (Python's JSON writes a float as its shortest round-tripping repr, so the
thresholds and leaf values arrive bit for bit), so a policy fitted there equals one fitted in the app
(tests/core/test_learner.py). An app that cannot reach the learner fits in its own process: same
result, more memory.

Frames: an 8-byte big-endian length, then UTF-8 JSON. A request is ``{"X": [[int, ...], ...], "y":
[int, ...], "random_state": int, "n_estimators": int}``; a reply is :func:`tree_data` of the fitted
forest, or ``{"error": message}``.
"""

from __future__ import annotations

import json
import os
import socket
import socketserver
import struct
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

from bibr_tui.learning.forest import LEARNER_ENV as ENV  # noqa: F401 - the socket path's variable, here too

#: the largest frame either side reads (a round's rows are a few hundred kB as JSON)
MAX_FRAME = 64 * 1024 * 1024
#: how long an app waits for a fit before it fits in its own process
TIMEOUT_S = 30.0
_HEAD = struct.Struct(">Q")


def tree_data(forest: Any) -> dict[str, Any]:
    """A fitted ``RandomForestClassifier`` as :class:`~bibr_tui.learning.policy.ForestPolicy` walks it:
    the class codes and, per tree, its nodes (feature, threshold, left, right) and leaf rows."""
    trees = []
    for est in forest.estimators_:
        t = est.tree_
        trees.append({"nodes": [list(n) for n in zip(t.feature.tolist(), t.threshold.tolist(),
                                                    t.children_left.tolist(), t.children_right.tolist())],
                      "values": [row[0] for row in t.value.tolist()]})
    return {"classes": [int(c) for c in forest.classes_], "trees": trees}


def _send(sock: socket.socket, obj: Any) -> None:
    body = json.dumps(obj, separators=(",", ":")).encode()
    sock.sendall(_HEAD.pack(len(body)) + body)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        chunk = sock.recv(min(n - got, 1 << 20))
        if not chunk:
            raise ConnectionError("the other side closed the connection mid-frame")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _recv(sock: socket.socket) -> Any:
    (n,) = _HEAD.unpack(_recv_exact(sock, _HEAD.size))
    if n > MAX_FRAME:
        raise ValueError(f"a frame of {n} bytes (at most {MAX_FRAME})")
    return json.loads(_recv_exact(sock, n))


def _request_args(req: Any) -> tuple[list[list[int]], list[int], int, int]:
    """The checked fields of a request (ValueError naming what is wrong)."""
    if not isinstance(req, dict):
        raise ValueError("a request is a JSON object")
    X, y, rs, n = req.get("X"), req.get("y"), req.get("random_state"), req.get("n_estimators")
    ints = (lambda v: isinstance(v, int) and not isinstance(v, bool))
    if not (isinstance(X, list) and X and all(isinstance(r, list) and r and all(map(ints, r)) for r in X)):
        raise ValueError("X must be a non-empty list of rows of integers")
    if len({len(r) for r in X}) != 1:
        raise ValueError("the rows of X differ in length")
    if not (isinstance(y, list) and len(y) == len(X) and all(map(ints, y))):
        raise ValueError("y must be one integer label per row of X")
    if not (ints(rs) and 0 <= rs < 2**32 and ints(n) and 1 <= n <= 1000):
        raise ValueError("random_state must be in [0, 2**32) and n_estimators in [1, 1000]")
    return X, y, rs, n


def fit_reply(req: Any) -> dict[str, Any]:
    """The learner's answer to one request: the fitted forest's :func:`tree_data`, or an error."""
    import numpy as np

    from bibr_tui.learning.forest import fit_forest

    try:
        X, y, rs, n = _request_args(req)
    except ValueError as exc:
        return {"error": str(exc)}
    forest = fit_forest(np.asarray(X, dtype=np.int64), np.asarray(y, dtype=np.int64), random_state=rs,
                        n_estimators=n)
    return tree_data(forest)


class _Handler(socketserver.BaseRequestHandler):
    def handle(self) -> None:
        sock: socket.socket = self.request
        try:
            while True:
                try:
                    req = _recv(sock)
                except (ConnectionError, struct.error):
                    return
                _send(sock, fit_reply(req))
        except (OSError, ValueError):  # a broken or oversized frame: drop this connection only
            return


class _Server(socketserver.ThreadingMixIn, socketserver.UnixStreamServer):
    daemon_threads = True


#: learners that timed out in this process: asked no more (a hung learner would cost every later fit
#: the whole timeout); one that is not listening yet is asked again next time
_given_up: set[str] = set()


def remote_fit(path: str, X: list[list[int]], y: list[int], *, random_state: int, n_estimators: int,
               timeout_s: float = TIMEOUT_S) -> dict[str, Any] | None:
    """The learner's :func:`tree_data` for this fit, or None when it cannot be had (no learner at
    ``path``, a timeout, an error reply): the caller then fits in its own process. After a timeout
    this process does not ask that learner again."""
    if path in _given_up:
        return None
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(timeout_s)
            sock.connect(path)
            _send(sock, {"X": X, "y": y, "random_state": random_state, "n_estimators": n_estimators})
            reply = _recv(sock)
    except TimeoutError:
        _given_up.add(path)
        return None
    except (OSError, ValueError, struct.error):
        return None
    if not isinstance(reply, dict) or "error" in reply or "trees" not in reply:
        return None
    return reply


def serve_forever(path: str, *, parent: int | None = None) -> None:
    """Listen on ``path`` until the process is stopped or (``parent``) that process is gone."""
    import sklearn.ensemble  # noqa: F401 - once, before the first request, so no fit waits for it

    server = _Server(path, _Handler)
    if parent is not None:
        def watch() -> None:
            while os.getppid() == parent:
                threading.Event().wait(1.0)
            server.shutdown()
        threading.Thread(target=watch, daemon=True).start()
    try:
        server.serve_forever(poll_interval=0.5)
    finally:
        server.server_close()
        here = os.path.dirname(path)
        if parent is not None and os.getppid() != parent and os.path.basename(here).startswith("bibr-learner-"):
            import shutil  # the server died without stopping us (SIGKILL): its directory is ours to remove

            shutil.rmtree(here, ignore_errors=True)


class Learner:
    """The server's learner process: started in a private temporary directory, its socket path put in
    the environment (:data:`ENV`) for the apps the server starts after it; :meth:`stop` ends it."""

    def __init__(self) -> None:
        import subprocess

        self.dir = Path(tempfile.mkdtemp(prefix="bibr-learner-"))  # mode 0700: only this user connects
        self.path = str(self.dir / "learner.sock")
        self.process = subprocess.Popen([sys.executable, "-m", "bibr_tui.learning.learner", self.path,
                                         str(os.getpid())], stdin=subprocess.DEVNULL)

    def ready(self, timeout_s: float = 30.0) -> bool:
        """Wait until the learner answers (it imports scikit-learn first); False when it died or is slow."""
        import time

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self.process.poll() is None:
            if os.path.exists(self.path):
                return True
            time.sleep(0.05)
        return False

    def stop(self) -> None:
        import shutil

        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a learner that will not stop is killed
                self.process.kill()
        shutil.rmtree(self.dir, ignore_errors=True)


if __name__ == "__main__":
    serve_forever(sys.argv[1], parent=int(sys.argv[2]) if len(sys.argv) > 2 else None)
