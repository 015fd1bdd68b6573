"""scripts/mutation/run.py's own arithmetic and its list of equivalent mutants (issue #15).

The mutation run itself is made by hand (docs/testing.md); these check, without mutmut, the parts of
the script whose mistakes would misstate its score: the fixed sample, the estimate from samples, and
the rule that an equivalent entry applies only to the mutation it was written for.
"""

from __future__ import annotations

import configparser
import importlib.util
import tomllib
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "scripts" / "mutation"


@pytest.fixture(scope="module")
def run():
    spec = importlib.util.spec_from_file_location("bibr_mutation_run", SCRIPTS / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_sample_is_fixed_by_the_name_and_has_the_asked_size(run):
    names = [f"bibr_tui.world.maps.x__bfs__mutmut_{i}" for i in range(1, 10_001)]
    picked = [n for n in names if run.in_sample(n, 0.25)]
    assert picked == [n for n in reversed(names) if run.in_sample(n, 0.25)][::-1], "order does not matter"
    # 10,000 draws at p = 0.25: standard deviation 43; the sample is fixed, so this is exact every run
    assert 2_350 < len(picked) < 2_650
    assert not any(run.in_sample(n, 0.0) for n in names) and all(run.in_sample(n, 1.0) for n in names)
    assert set(picked) <= {n for n in names if run.in_sample(n, 0.5)}, "a larger sample contains a smaller one"


def test_the_stratified_estimate_by_hand(run):
    """A: 100 mutants, all checked, 90 killed, 10 alive. B: 200 mutants, 40 checked: 30 killed, 8 alive,
    2 equivalent. B's non-equivalent share 38/40, so it weighs 200 x 38/40 = 190; its score 30/38.
    Estimate (100 x 0.9 + 190 x 30/38) / 290 = 240/290 = 0.82759. Variance: A is checked in full (no
    term); B: (190/290)^2 x (30/38 x 8/38) / 37 x (1 - 40/200) = 0.429251 x 0.166205 / 37 x 0.8
    = 0.00154256; half width 1.959964 x 0.0392755 = 0.0769786."""
    by_file = {"A": Counter(mutants=100, killed=90, alive=10),
               "B": Counter(mutants=200, killed=30, alive=8, equivalent=2, **{"not checked": 160})}
    est, low, high = run.stratified(by_file)
    assert est == pytest.approx(240 / 290, abs=1e-9)
    assert (low, high) == (pytest.approx(0.82759 - 0.07698, abs=2e-5), pytest.approx(0.82759 + 0.07698, abs=2e-5))
    est, low, high = run.stratified({"A": by_file["A"]})
    assert (est, low, high) == (0.9, 0.9, 0.9), "a module checked in full is no estimate"


def test_the_interval_of_one_module_is_clopper_pearson(run):
    # 8 killed of 10: the exact 95 % interval is 0.44390 to 0.97479 (the textbook value)
    low, high = run.interval(8, 10)
    assert (round(low, 5), round(high, 5)) == (0.44390, 0.97479)


def test_an_equivalent_entry_holds_only_for_its_own_mutation(run, monkeypatch, tmp_path):
    (tmp_path / "equivalent.toml").write_text(
        '[equivalent]\n'
        '"m.x_f__mutmut_1" = { why = "same", mutation = "- a = 1 / + a = 2" }\n'
        '"m.x_f__mutmut_2" = { why = "renumbered since", mutation = "- b = 1 / + b = 2" }\n', encoding="utf-8")
    monkeypatch.setattr(run, "HERE", tmp_path)
    monkeypatch.setattr(run, "mutation_of", lambda work, name: {"m.x_f__mutmut_1": "- a = 1 / + a = 2",
                                                               "m.x_f__mutmut_2": "- c = 1 / + c = 0",
                                                               "m.x_f__mutmut_3": "- d / + e"}[name])
    eq, stale = run.load_equivalent(tmp_path, ["m.x_f__mutmut_1", "m.x_f__mutmut_2", "m.x_f__mutmut_3"])
    assert eq == {"m.x_f__mutmut_1": "same"} and stale == ["m.x_f__mutmut_2"]


def test_every_equivalent_entry_gives_a_reason_and_its_mutation():
    table = tomllib.loads((SCRIPTS / "equivalent.toml").read_text(encoding="utf-8"))["equivalent"]
    assert table, "the list is not empty"
    for name, entry in table.items():
        assert name.startswith(("bibr_tui.world.", "bibr_tui.learning.", "bibr_tui.records.", "bibr_tui.report.",
                                "bibr_tui.study.")), name
        assert "__mutmut_" in name, name
        assert set(entry) == {"why", "mutation"}, name
        assert len(entry["why"]) > 10, name
        assert entry["mutation"].startswith("- ") and " / + " in entry["mutation"], name


def test_every_test_file_and_deselected_test_of_setup_cfg_exists():
    """run.py keeps only the listed test files that exist in the copied tests/ (an older ``--tests-rev``
    may lack some), so a list left behind by a move of the test files would quietly select fewer tests.
    Every file it lists is a test file of this tree, and every ``--deselect`` names a test that is there."""
    sec = configparser.ConfigParser()
    sec.read(SCRIPTS / "setup.cfg")
    mutmut = sec["mutmut"]
    files = mutmut["pytest_add_cli_args_test_selection"].split()
    assert len(files) >= 30 and len(set(files)) == len(files)
    assert [f for f in files if not (REPO / f).is_file() or not Path(f).name.startswith("test_")] == []
    deselected = [a.split("=", 1)[1] for a in mutmut["pytest_add_cli_args"].split() if a.startswith("--deselect=")]
    assert len(deselected) == 7
    for node in deselected:
        path, _, name = node.partition("::")
        assert path in files and f"def {name}(" in (REPO / path).read_text(encoding="utf-8"), node


def test_write_config_names_the_test_files_it_leaves_out(run, tmp_path, capsys):
    """A tests/ tree with one of two listed files: the config keeps that one and says which it left out;
    with none of them there is nothing to run, and run.py says so instead of running no tests."""
    (tmp_path / "tests" / "core").mkdir(parents=True)
    (tmp_path / "tests" / "core" / "test_a.py").write_text("")
    kept = run.write_config(tmp_path, "smoke", ["tests/core/test_a.py", "tests/core/test_b.py"])
    assert kept == ["tests/core/test_a.py"]
    assert "left out: tests/core/test_b.py" in capsys.readouterr().err
    written = configparser.ConfigParser()
    written.read(tmp_path / "setup.cfg")
    assert written["mutmut"]["pytest_add_cli_args_test_selection"].split() == ["tests/core/test_a.py"]
    assert written["mutmut"]["only_mutate"].split() == ["bibr_tui/learning/rollout.py"]
    with pytest.raises(SystemExit, match="none of the listed test files"):
        run.write_config(tmp_path, "smoke", ["tests/core/test_b.py"])
