"""The atomic-write promise of bibr_tui/records/store.py, by fault injection in a real process.

records.atomic_write_text promises: "a crash leaves the old or the new file, never a mix". It writes
the new text to a temporary file in the same folder, flushes and fsyncs it, renames it over the
target with os.replace, then fsyncs the folder. Each test below runs that function in a child
process that kills itself with SIGKILL (no cleanup, no ``finally``) at one step of the write, then
reads what is on disk:

==================  =========================================================  ============
kill point          where                                                      file holds
==================  =========================================================  ============
mid_write           half of the new text written to whatever file gets it      old
temp_written        right after the fsync of the file holding the new text     old
before_rename       at os.replace, before it runs                              old
after_rename        right after os.replace                                     new
before_dir_fsync    at the fsync of the folder, before it runs                 new
==================  =========================================================  ============

A write that is not atomic is caught every time, not by luck: an in-place write (``open(path, "w")``
or ``Path.write_text``) is killed half-way through writing the target at ``mid_write`` and leaves
half a file; a write that skips a step never reaches that kill point (the child then exits normally,
and the test says the step was not taken).

The child imports the same ``bibr_tui`` as these tests (its folder is put first on PYTHONPATH).
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import bibr_tui
from bibr_tui.records.store import SessionStore, atomic_write_text

PACKAGE_ROOT = Path(bibr_tui.__file__).resolve().parents[1]

CHILD = r"""
import io, builtins, os, signal, stat, sys
from pathlib import Path

point, target, new_file = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
new = Path(new_file).read_text(encoding="utf-8")

def log(*words):  # unbuffered: survives the SIGKILL
    os.write(1, (" ".join(str(w) for w in words) + "\n").encode())

def die(where):
    log("KILLED", where)
    os.kill(os.getpid(), signal.SIGKILL)

real_fsync, real_replace, real_fdopen, real_open = os.fsync, os.replace, os.fdopen, io.open

def fsync(fd):
    st = os.fstat(fd)
    if stat.S_ISDIR(st.st_mode):
        log("fsync-dir")
        if point == "before_dir_fsync":
            die(point)
        return real_fsync(fd)
    log("fsync-file", st.st_ino)
    real_fsync(fd)
    if point == "temp_written":
        die(point)

def replace(src, dst):
    log("replace", src, dst)
    if point == "before_rename":
        die(point)
    real_replace(src, dst)
    if point == "after_rename":
        die(point)

class HalfWriter:
    # a file object whose first write of the new text stops half-way: flushed to disk, then SIGKILL
    def __init__(self, f):
        self._f = f
    def write(self, s):
        if point == "mid_write" and s == new:
            self._f.write(s[: len(s) // 2])
            self._f.flush()
            die(point)
        return self._f.write(s)
    def __enter__(self):
        self._f.__enter__()
        return self
    def __exit__(self, *exc):
        return self._f.__exit__(*exc)
    def __getattr__(self, name):
        return getattr(self._f, name)

def writing(a, k):
    mode = k.get("mode", a[1] if len(a) > 1 else "r")
    return any(c in mode for c in "wax+")

def fdopen(*a, **k):
    f = real_fdopen(*a, **k)
    return HalfWriter(f) if writing(a, k) else f

def open_(*a, **k):
    f = real_open(*a, **k)
    return HalfWriter(f) if writing(a, k) else f

os.fsync, os.replace, os.fdopen = fsync, replace, fdopen
io.open = builtins.open = open_

from bibr_tui.records.store import atomic_write_text
atomic_write_text(target, new)
log("DONE")
"""

POINTS = {
    "mid_write": "old",
    "temp_written": "old",
    "before_rename": "old",
    "after_rename": "new",
    "before_dir_fsync": "new",
}


def texts() -> tuple[str, str]:
    """Two session-like JSON texts of ~200 kB that differ everywhere (a mix would show)."""
    old = json.dumps({"version": "old", "ticks": [{"t_ms": 20 * k, "a": "left"} for k in range(6000)]})
    new = json.dumps({"version": "new", "ticks": [{"t_ms": 20 * k, "a": "right"} for k in range(6000)]})
    assert len(old) > 100_000 and len(new) > 100_000 and old != new
    return old, new


def which(text: str, old: str, new: str) -> str:
    """"old", "new" or what else the file holds (never compare 200 kB strings in an assert: pytest
    would diff them)."""
    if text == old:
        return "old"
    if text == new:
        return "new"
    return f"neither: {len(text)} characters, starting {text[:40]!r}"


def run_child(point: str, target: Path, new: str) -> subprocess.CompletedProcess:
    new_file = target.parent.parent / "new.txt"
    new_file.write_text(new, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PACKAGE_ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", CHILD, point, str(target), str(new_file)],
                          capture_output=True, text=True, env=env, timeout=60)


@pytest.fixture
def session_file(tmp_path):
    """A session file in a sessions folder, first written (in this process) with the old text."""
    store = SessionStore(tmp_path / "data")
    store.ensure()
    target = store.path_for("p-1_20260101T000000Z_abcdef")
    old, new = texts()
    atomic_write_text(target, old)
    assert which(target.read_text(encoding="utf-8"), old, new) == "old"
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    return store, target


@pytest.mark.parametrize("point", sorted(POINTS))
def test_a_kill_at_each_step_of_the_write_leaves_the_old_or_the_new_file_whole(point, session_file):
    store, target = session_file
    old, new = texts()
    r = run_child(point, target, new)
    assert r.returncode == -signal.SIGKILL, (
        f"the write never reached {point!r} (child exit {r.returncode}):\n{r.stdout}{r.stderr}")
    assert f"KILLED {point}" in r.stdout
    on_disk = target.read_text(encoding="utf-8")
    assert which(on_disk, old, new) == POINTS[point], f"killed at {point}"
    json.loads(on_disk)
    # a crash may leave the temporary file behind; it is never taken for a session
    assert store.session_files() == [target]
    leftovers = [p for p in target.parent.iterdir() if p != target]
    assert all(p.name.startswith(f".{target.name}.") and p.name.endswith(".tmp") for p in leftovers), leftovers
    if POINTS[point] == "new":
        assert stat.S_IMODE(target.stat().st_mode) == 0o600, "the new file is private from the moment it appears"


def test_the_steps_come_in_the_promised_order(session_file):
    """Not killed: the new text is fsynced in the file that is then renamed over the target (a
    temporary file in the same folder), before the rename; the folder is fsynced after it."""
    _, target = session_file
    _, new = texts()
    r = run_child("none", target, new)
    assert r.returncode == 0, r.stderr
    events = r.stdout.split("\n")
    assert events[-2:] == ["DONE", ""]
    kinds = [e.split()[0] for e in events if e and e != "DONE"]
    assert kinds == ["fsync-file", "replace", "fsync-dir"]
    fsynced_inode = int(events[0].split()[1])
    _, src, dst = (Path(p) for p in events[1].split())
    assert dst == target, "renamed over the target"
    assert src.parent == target.parent, "the temporary file is in the target's folder (a rename is atomic there)"
    assert src.name.startswith(f".{target.name}.") and src.name.endswith(".tmp"), "never matched by *.json"
    assert target.stat().st_ino == fsynced_inode, "the file fsynced is the one renamed over the target"
    assert which(target.read_text(encoding="utf-8"), *texts()) == "new"
    assert [p.name for p in target.parent.iterdir()] == [target.name], "no temporary file left"


def test_an_in_place_write_is_what_the_mid_write_kill_catches(tmp_path):
    """The harness itself: the same kill point, applied to an in-place write, leaves half a file."""
    target = tmp_path / "data" / "x.json"
    target.parent.mkdir(parents=True)
    old, new = texts()
    target.write_text(old, encoding="utf-8")
    script = CHILD.replace("from bibr_tui.records.store import atomic_write_text\natomic_write_text(target, new)",
                           "target.write_text(new, encoding='utf-8')")
    assert script != CHILD
    (tmp_path / "new.txt").write_text(new, encoding="utf-8")
    r = subprocess.run([sys.executable, "-c", script, "mid_write", str(target), str(tmp_path / "new.txt")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == -signal.SIGKILL
    assert which(target.read_text(encoding="utf-8"), old, new).startswith("neither")
