"""tests/conftest.py's choice of modules under ``-m`` (docs/testing.md, "Markers"): a test module is left
unimported only when the mark expression can select none of its tests, whatever their other marks."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

CONFTEST = Path(__file__).parents[1] / "conftest.py"


@pytest.fixture(scope="module")
def suite():
    """tests/conftest.py as a plain module (pytest's own instance is not importable by name)."""
    spec = importlib.util.spec_from_file_location("suite_conftest_under_test", CONFTEST)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("expr, plain, realtime", [
    ("realtime and not slow", False, True),      # the README's second phase
    ("not slow and not realtime", True, False),  # its first phase
    ("slow and realtime", False, True),          # .ci/run's last phase
    ("slow and not realtime", True, False),
    ("not slow", True, True),
    ("slow or realtime", True, True),            # slow may be true of a plain module's test
    ("realtime and (slow and not slow)", False, False),
    ("not (realtime or snapshot)", True, False),  # a name no test has may still be true of some
])
def test_an_expression_may_select_a_module_when_some_truth_of_its_other_names_selects(suite, expr, plain, realtime):
    assert suite._may_select(expr, realtime=False) is plain
    assert suite._may_select(expr, realtime=True) is realtime


@pytest.mark.parametrize("expr", ["realtime and foo(x=1)", "realtime and (", "a or b or c or d or e or f or g or h or i"])
def test_in_doubt_a_module_is_collected(suite, expr):
    """Keyword arguments, an expression pytest cannot compile (it reports that itself), more than 8 names."""
    assert suite._may_select(expr, realtime=False) is True


def _ignored(suite, path: Path, markexpr: str):
    config = SimpleNamespace(getoption=lambda name, default=None: markexpr if name == "markexpr" else default)
    return suite.pytest_ignore_collect(path, config)


@pytest.mark.parametrize("markexpr, per_core", [
    ("not slow and not realtime", 2),  # the README's first phase: its tests wait a third to a half of the time
    ("realtime and not slow", 1),      # its second: a core for each real-clock test
    ("slow and realtime", 1),
    ("", 2),
    ("not slow", 2),                   # may select a plain test: two a core
])
def test_auto_gives_one_worker_a_core_only_to_a_run_of_realtime_tests(suite, monkeypatch, markexpr, per_core):
    monkeypatch.delenv("PYTEST_XDIST_AUTO_NUM_WORKERS", raising=False)
    monkeypatch.setattr(suite.os, "sched_getaffinity", lambda pid: {0, 1, 2}, raising=False)
    config = SimpleNamespace(getoption=lambda name, default=None: markexpr if name == "markexpr" else default)
    assert suite.pytest_xdist_auto_num_workers(config) == 3 * per_core
    monkeypatch.setenv("PYTEST_XDIST_AUTO_NUM_WORKERS", "5")
    assert suite.pytest_xdist_auto_num_workers(config) is None  # xdist's own hook reads the variable


def test_a_module_is_skipped_only_when_no_test_of_it_can_be_selected(suite, tmp_path):
    plain = tmp_path / "test_plain.py"
    plain.write_text("def test_x():\n    pass\n")
    marked = tmp_path / "test_some_realtime.py"
    # (spelt in two parts, so that this module does not itself read as one that marks tests realtime)
    marked.write_text("import pytest\n\n@pytest.mark." + "realtime\ndef test_x():\n    pass\n")
    whole = tmp_path / sorted(suite.REALTIME)[0]
    whole.write_text("def test_x():\n    pass\n")
    helper = tmp_path / "builders.py"
    helper.write_text("")
    second = "realtime and not slow"
    assert _ignored(suite, plain, second) is True
    assert _ignored(suite, marked, second) is None and _ignored(suite, whole, second) is None
    first = "not slow and not realtime"
    assert _ignored(suite, whole, first) is True
    assert _ignored(suite, plain, first) is None and _ignored(suite, marked, first) is None
    for path in (plain, marked, whole, helper):
        assert _ignored(suite, path, "") is None  # no -m: everything as pytest does it
    assert _ignored(suite, helper, second) is None  # not a test module: not this hook's to judge


class _Item:
    """What tests/conftest.py's ordering reads of a collected test: its file and its marks."""

    def __init__(self, name: str, *marks: str):
        self.path = Path("tests") / name
        self.marks = {m: SimpleNamespace(args=()) for m in marks}

    def get_closest_marker(self, name):
        return self.marks.get(name)

    def add_marker(self, mark):
        self.marks[mark.name] = SimpleNamespace(args=mark.args)


def test_an_xdist_worker_hands_out_the_longest_modules_first_then_the_slow_ones_then_the_rest(suite, monkeypatch):
    """The groups of LONGEST in its order (not the collection's), then the groups holding a slow test, then the
    others; the order of each module's own tests is kept. A serial run keeps the collection's order."""
    first, second = suite.LONGEST[0], suite.LONGEST[1]
    names = ["test_a.py", second, "test_b.py", first, second, "test_s.py", "test_a.py"]
    items = [_Item(n, "slow") if n == "test_s.py" else _Item(n) for n in names]
    for i, item in enumerate(items):
        item.index = i
    serial = list(items)
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    suite.pytest_collection_modifyitems(None, serial)
    assert serial == items
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw0")
    suite.pytest_collection_modifyitems(None, items)
    assert [(item.path.name, item.index) for item in items] == [
        (first, 3), (second, 1), (second, 4), ("test_s.py", 5), ("test_a.py", 0), ("test_b.py", 2), ("test_a.py", 6)]
    assert [item.get_closest_marker("xdist_group").args[0] for item in items] == [i.path.name for i in items]


def test_the_closing_collections_are_the_conftests_number(suite, request):
    """pytest's unraisableexception plugin reads its number of closing collections from this stash key
    (5 by default): tests/conftest.py sets :data:`CLOSING_COLLECTIONS` there, for this very run."""
    key = pytest.importorskip("_pytest.unraisableexception").gc_collect_iterations_key
    assert request.config.stash.get(key, 5) == suite.CLOSING_COLLECTIONS == 2
