"""Shared fixtures. Every test runs with its own data dir: nothing touches the user's real one.

Under pytest-xdist (the README's test line: ``-n 2 --dist loadgroup``) the unit of work is a module: each
goes whole to one worker, so a module-scoped fixture (a simulated data dir, a calibration) is built once,
not once per worker. The two Chromium modules are one unit: each drives a headless browser against a server,
its waits bounded in wall time, and two at once would take that margin from each other. The longest
units (LONGEST, measured) are handed out first, then the units holding a ``slow`` test, then the rest in
collection order: the longest start at once, beside the others, instead of ending the run alone on one
worker. A serial run keeps pytest's own order."""

from __future__ import annotations

import gc
import itertools
import json
import os
import re
import sys
from importlib.resources import files

import pytest


@pytest.fixture(autouse=True)
def _private_data_dir(tmp_path, monkeypatch):
    data = tmp_path / "bibr-data"
    monkeypatch.setenv("BIBR_TUI_DATA_DIR", str(data))
    monkeypatch.setenv("BIBR_TUI_CACHE_DIR", str(tmp_path / "bibr-cache"))  # nor the user's cache dir
    return data


@pytest.fixture(autouse=True)
def _english_on_qwerty():
    """The participant's language and key map are the process's (set once per session: bibr_tui/i18n.py,
    ui/keyinput.py); a test that plays a French or AZERTY session must not leave them to the next test
    of its worker (under xdist, a 4-block text test then read 'Press Z Q S D')."""
    yield
    import sys

    if "bibr_tui.i18n" in sys.modules:
        sys.modules["bibr_tui.i18n"].set_language("en")
    if "bibr_tui.ui.keyinput" in sys.modules:
        from bibr_tui.world.keymaps import QWERTY

        sys.modules["bibr_tui.ui.keyinput"].set_keymap(QWERTY)


@pytest.fixture(autouse=True)
def _steady_cursor(request, monkeypatch):
    """In a snapshot test, an input's cursor stays shown: its blink toggles it every 0.5 s, and on a
    loaded machine the screenshot came after the first toggle (the welcome snapshot mismatched on the
    participant id's cursor alone)."""
    if "snap_compare" in request.fixturenames:
        from textual.widgets import Input

        monkeypatch.setattr(Input, "_toggle_cursor", lambda self: None)


@pytest.fixture
def data_dir(_private_data_dir):
    return _private_data_dir


@pytest.fixture(scope="session")
def session_validator():
    import jsonschema

    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.fixture
def screens_built(monkeypatch):
    """``ReplayApp.run`` builds the screen of every episode (and the list) instead of running the app:
    the data path of each screen, in-process and fast (the readers' fuzz: tests/fuzz_harness.py). Returns
    the list of sessions built."""
    from bibr_tui.records.episodes import episode_refs
    from bibr_tui.records.views import SessionRecord
    from bibr_tui.ui import replay_app
    from bibr_tui.ui.screens import replay

    built: list[str] = []

    def run_app(self, *args, **kwargs):
        replay.EpisodeListScreen(self.record)
        for ref in episode_refs(SessionRecord.of(self.record)):
            screen = replay.ReplayScreen(self.record, ref.game, ref.round, ref.episode, manual_clock=True)
            screen.title_text()
        built.append(self.record["session_id"])

    monkeypatch.setattr(replay_app.ReplayApp, "run", run_app)
    return built


#: modules that must not run beside each other under xdist, by group (see the module docstring)
GROUPS = {"test_browser.py": "chromium", "test_browser_reentry.py": "chromium"}

#: modules whose tests hold the real clock to a deadline (a 20 ms tick in a browser, an app that must end
#: within a second of a signal, a stall of a given length): every test of them marked ``realtime``; the
#: README's line runs them in a phase of their own, after the parallel one, with no other test beside them.
#: A module with only some such tests marks those itself (tests/system/test_serve.py: a served app played
#: at the real tick or held to leaving after a signal; its other tests need processes only;
#: tests/system/test_stalls.py: its rollout-stall record needs no clock)
REALTIME = {"test_browser.py", "test_browser_reentry.py", "test_signals.py", "test_ticker_realtime.py"}


#: the modules that take longest in the README's first phase, longest first (the wall of each in a phase-1
#: run at ``-n 2`` on 2026-12-21, 06:03 UTC, load 4-6: 76 s for test_app.py down to 22 s for
#: test_reliability.py, of 1,130 s in all). Only the order they are handed out in: a module missing here
#: (renamed, or grown since) is handed out in collection order, and a name here that no longer exists does
#: nothing. In collection order tests/system comes last, and with it test_serve.py (25 CPU s) and
#: test_save_failures.py: a long unit handed out last ends the run on one worker while the others idle
LONGEST = ("test_app.py", "test_export.py", "test_fuzz_readers.py", "test_key_log.py", "test_save_failures.py",
           "test_moving_frames.py", "test_serve.py", "test_snapshots.py", "test_power.py",
           "test_nblock_demonstrator.py", "test_maze.py", "test_frames_bytes.py", "test_kiosk.py",
           "test_screens.py", "test_nblock_fuzz.py", "test_nblock_dynamics.py", "test_reliability.py")


#: the names a mark expression may use besides ``and``/``or``/``not`` and parentheses (pytest's own idents)
_MARK_NAME = re.compile(r"[\w:+\-.\[\]\\/]+")


def _may_select(markexpr: str, realtime: bool) -> bool:
    """Whether ``-m markexpr`` can select a test whose ``realtime`` mark is ``realtime``, whatever its
    other marks: the expression evaluated for every truth of the other names it uses. True when in
    doubt (an expression pytest cannot compile, or keyword arguments in it)."""
    from _pytest.mark.expression import Expression

    if "=" in markexpr:
        return True
    names = sorted(set(_MARK_NAME.findall(markexpr)) - {"and", "or", "not", "realtime"})
    if len(names) > 8:
        return True
    try:
        expr = Expression.compile(markexpr)
    except Exception:  # noqa: BLE001 (pytest reports a bad expression itself)
        return True
    for bits in itertools.product((False, True), repeat=len(names)):
        truth = {**dict(zip(names, bits)), "realtime": realtime}
        if expr.evaluate(lambda name, /, **_kw: truth.get(name, False)):
            return True
    return False


def pytest_ignore_collect(collection_path, config):
    """Under ``-m``, a test module none of whose tests the expression can select is not imported: the
    README's second phase (``-m 'realtime and not slow'``) imports the modules that may hold a
    ``realtime`` test only (importing all of them took as long as that phase's fastest half), and its first
    phase leaves out the modules that are ``realtime`` whole. A module may hold ``realtime`` tests if it
    is one of REALTIME or marks tests ``realtime`` itself (its text names ``mark.realtime``). Files named
    on the command line are always collected (pytest does not ask this hook about them)."""
    markexpr = config.getoption("markexpr", "")
    name = collection_path.name
    if not markexpr or not (name.startswith("test_") and name.endswith(".py")):
        return None
    if name in REALTIME:
        return None if _may_select(markexpr, realtime=True) else True
    if _may_select(markexpr, realtime=False):
        return None
    try:
        marks_realtime = "mark.realtime" in collection_path.read_text(encoding="utf-8")
    except OSError:
        return None
    return None if marks_realtime else True


def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (the README's line): two workers a core, not one. Phase 1's tests wait a third to a half of
    their wall time (Pilot's ``pause`` sleeps rounds of 20 ms until the app is idle; tests poll pty and
    served apps and subprocesses), so one worker a core left the cores idle that much
    (docs/testing.md, "In parallel"). A run whose ``-m`` can select only ``realtime`` tests (the README's
    second phase) gets one worker a core: each of its tests, which mostly wait on the real clock, has a
    core of its own, and none runs beside a CPU-bound test. ``PYTEST_XDIST_AUTO_NUM_WORKERS`` still
    decides when set."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None  # xdist's own hook reads it
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    markexpr = config.getoption("markexpr", "")
    return cores if markexpr and not _may_select(markexpr, realtime=False) else 2 * cores


#: the cyclic collector's thresholds in a test process (Python's are 700, 10, 10): a young collection every
#: 10,000 new container objects instead of 700, so the old generation, which holds every module, class
#: and module-scoped fixture of the worker, is walked about 14 times less often. Measured on
#: test_screens, test_key_log and test_export in one process (71 tests; 2026-12-21, load 5-6): with the
#: cache cleared below, 28.1 -> 25.1 CPU s, the collector's share 7.3 -> 3.7 s (5,383 -> 299 young
#: collections, 44 -> 13 full ones). Only when a collection runs changes: what is garbage, and what the
#: package's own gc calls do (cli's pause and freeze, the game screen's collection), do not
TEST_GC_THRESHOLD = (10_000, 10, 10)


def pytest_configure(config):
    # the longest and the slow units first (below), not xdist's default of the units with the most tests first
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False
    gc.set_threshold(*TEST_GC_THRESHOLD)
    _closing_collections(config)
    if getattr(config.option, "numprocesses", None) and not os.environ.get("PYTEST_XDIST_WORKER"):
        _rewrite_ahead(config)


#: full collections pytest runs when a process's session ends, to find objects whose ``__del__`` raised
#: (pytest 8.4's unraisableexception plugin: 5, "determined experimentally by the Trio project"). In each
#: phase-1 worker the first collected 3,600-224,000 objects and the other four none, at 0.25 CPU s and
#: 0.45 s of wall each (2026-12-21 23:37 UTC, a quiet run: the five took 2.2-2.4 s a worker, after its last test);
#: the second is kept for objects a finalizer let go.
CLOSING_COLLECTIONS = 2


def _closing_collections(config) -> None:
    """The number of pytest's closing collections (:data:`CLOSING_COLLECTIONS`), through the stash key its
    own pytester sets; nothing where pytest's internals differ."""
    try:
        from _pytest.unraisableexception import gc_collect_iterations_key
    except ImportError:
        return
    config.stash[gc_collect_iterations_key] = CLOSING_COLLECTIONS


def _rewrite_ahead(config) -> None:
    """In the controller of an xdist run, before its workers start: every test module and conftest of
    tests/ whose assert-rewritten bytecode pytest has not cached yet (a fresh clone) is rewritten and cached
    once, as pytest's import hook would (its own functions, its own file names), instead of by every worker
    at once: collecting phase 1 in one process took 13.8 CPU s with the tests' cache empty and 7.0 s with it
    (2026-12-21, load 4), and each of the four workers collects. Nothing when the cache is there (a stat of
    each file) or cannot be written (PYTHONDONTWRITEBYTECODE), or where pytest's internals differ."""
    if sys.dont_write_bytecode or config.getoption("assertmode", "rewrite") != "rewrite":
        return
    from pathlib import Path

    try:
        from _pytest.assertion import rewrite

        state = config.stash[rewrite.assertstate_key]
        for fn in sorted(Path(__file__).parent.rglob("*.py")):
            if not (fn.name.startswith("test_") or fn.name == "conftest.py"):
                continue
            cache_dir = rewrite.get_cache_dir(fn)
            if not rewrite.try_makedirs(cache_dir):
                return
            pyc = cache_dir / (fn.name[:-3] + rewrite.PYC_TAIL)
            if rewrite._read_pyc(fn, pyc, state.trace) is None:
                source_stat, code = rewrite._rewrite_test(fn, config)
                rewrite._write_pyc(state, code, source_stat, pyc)
    except (ImportError, AttributeError, KeyError, TypeError, SyntaxError, OSError):
        return  # the workers rewrite for themselves, as without this


def pytest_runtest_teardown(item, nextitem):
    """Textual's ``StylesCache.get_inner_outer`` is an ``lru_cache`` of 1,024 entries on a method (textual
    8.2: ``@lru_cache(1024) def get_inner_outer(cls, ...)`` without ``classmethod``), so its key holds the
    widget's StylesCache, and with it every line that widget last drew (Strips, each with its own caches):
    after each app test, the widgets of up to 1,024 closed apps' styles stayed alive, and every full
    collection walked them. In one process over test_screens, test_key_log and test_export the objects
    alive after a test grew from 118,000 to 458,000 with it, and stay near 190,000 with it cleared after
    each test; 38.7 -> 28.1 CPU s, the collector's share 11.5 -> 7.3 s. A cache of two colours' styles:
    clearing it changes nothing drawn."""
    styles_cache = sys.modules.get("textual._styles_cache")
    if styles_cache is not None:
        styles_cache.StylesCache.get_inner_outer.cache_clear()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Every test of a REALTIME module marked ``realtime`` (before ``-m`` selects: tryfirst). In an xdist
    worker: every test in the group of its module (or of GROUPS); the groups of LONGEST first, in its
    order, then the groups holding a ``slow`` test, then the rest, each part in collection order (every
    worker orders its identical collection the same way, as xdist requires)."""
    for item in items:
        if item.path.name in REALTIME:
            item.add_marker(pytest.mark.realtime)
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    for item in items:
        if not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(GROUPS.get(item.path.name, item.path.name)))
    group = {item: item.get_closest_marker("xdist_group").args[0] for item in items}
    slow = {group[item] for item in items if item.get_closest_marker("slow")}
    rank = {name: i for i, name in enumerate(LONGEST)}

    def part(item) -> tuple[int, int]:
        if item.path.name in rank and group[item] == item.path.name:
            return 0, rank[item.path.name]
        return (1 if group[item] in slow else 2), 0

    items.sort(key=part)  # stable: the order within each part is kept
