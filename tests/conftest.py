"""Shared fixtures. Every test runs with its own data dir: nothing touches the user's real one.

Under pytest-xdist (the README's test line: ``-n 2 --dist loadgroup``) the unit of work is a module: each
goes whole to one worker, so a module-scoped fixture (a simulated data dir, a calibration) is built once,
not once per worker. The two Chromium modules are one unit: each drives a headless browser against a server,
its waits bounded in wall time, and two at once would take that margin from each other. The units holding a ``slow`` test are handed out first, in collection
order: the longest tests start at once, beside the others, instead of ending the run alone on one worker.
A serial run keeps pytest's own order."""

from __future__ import annotations

import json
import os
from importlib.resources import files

import pytest


@pytest.fixture(autouse=True)
def _private_data_dir(tmp_path, monkeypatch):
    data = tmp_path / "bibr-data"
    monkeypatch.setenv("BIBR_TUI_DATA_DIR", str(data))
    monkeypatch.setenv("BIBR_TUI_CACHE_DIR", str(tmp_path / "bibr-cache"))  # nor the user's cache dir
    return data


@pytest.fixture
def data_dir(_private_data_dir):
    return _private_data_dir


@pytest.fixture(scope="session")
def session_validator():
    import jsonschema

    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


#: modules that must not run beside each other under xdist, by group (see the module docstring)
GROUPS = {"test_browser.py": "chromium", "test_browser_reentry.py": "chromium"}

#: modules whose tests hold the real clock to a deadline (a 20 ms tick in a browser or a served app, an app
#: that must end within a second of a signal, a stall of a given length): marked ``realtime``; the README's
#: line runs them in a phase of their own, after the parallel one, with no other test beside them
REALTIME = {"test_browser.py", "test_browser_reentry.py", "test_serve.py", "test_signals.py", "test_stalls.py",
            "test_ticker_realtime.py"}


def pytest_configure(config):
    # the slow units first (below), not xdist's default of the units with the most tests first
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Every test of a REALTIME module marked ``realtime`` (before ``-m`` selects: tryfirst). In an xdist worker: every test in the group of its module (or of GROUPS), and the groups holding a
    ``slow`` test first, in collection order (every worker orders its identical collection the same way,
    as xdist requires)."""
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
    items.sort(key=lambda item: group[item] not in slow)  # stable: the order within each part is kept
