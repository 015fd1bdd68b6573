"""The house's guards, run as CI runs them: the import contracts (``[tool.importlinter]`` in
pyproject.toml: the layers import only downward, and world, learning and study never import Textual
or the UI) and ruff (``[tool.ruff]``: syntax errors, pyflakes, sorted imports).

Each check runs the real tool in a subprocess and fails with its output. The last tests plant a
violation in a copy of the package and show that the contract catches it, so the guard cannot pass
by checking nothing (a contract naming a module that does not exist, a config that is not read).
"""

from __future__ import annotations

import ast
import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: ``lint-imports`` through the interpreter that runs the tests (the script may not be on PATH)
LINT_IMPORTS = [sys.executable, "-c",
                "import sys; from importlinter.cli import lint_imports_command; "
                "sys.exit(lint_imports_command(['--no-cache']))"]


def run(cmd: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, **env})


def test_the_import_contracts_hold():
    """pyproject.toml's contracts: the layers import only downward; the pure core never imports textual."""
    res = run(LINT_IMPORTS, ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Contracts: 2 kept, 0 broken." in res.stdout, res.stdout


def test_ruff_finds_nothing():
    res = run([sys.executable, "-m", "ruff", "check", "--no-cache", "bibr_tui", "tests", "benchmarks", "scripts"], ROOT)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.fixture
def package_copy(tmp_path) -> Path:
    """bibr_tui and pyproject.toml copied to a folder that comes first on the import path."""
    shutil.copytree(ROOT / "bibr_tui", tmp_path / "bibr_tui", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def lint_copy(root: Path) -> subprocess.CompletedProcess[str]:
    return run(LINT_IMPORTS, root, PYTHONPATH=str(root))


def test_an_unchanged_copy_of_the_package_keeps_the_contracts(package_copy):
    """The planted tests below fail because of what they plant, not because the copy is read wrong."""
    res = lint_copy(package_copy)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize(("where", "line", "found"), [
    ("world/planted_textual.py", "import textual\n", "bibr_tui.world.planted_textual -> textual"),
    ("learning/planted_ui.py", "from bibr_tui.ui import app\n", "bibr_tui.learning.planted_ui -> bibr_tui.ui"),
    ("study/planted_textual.py", "def later():\n    from textual.widgets import Static\n",
     "bibr_tui.study.planted_textual -> textual"),
    ("world/planted_upward.py", "from bibr_tui.study import game\n",
     "bibr_tui.world.planted_upward -> bibr_tui.study.game"),
    # the record's home never reads the study that writes it; the report and the export never import it
    ("records/planted_study.py", "from bibr_tui.study import run\n",
     "bibr_tui.records.planted_study -> bibr_tui.study.run"),
    ("report/planted_study.py", "from bibr_tui.study import game\n",
     "bibr_tui.report.planted_study -> bibr_tui.study.game"),
    ("export/planted_study.py", "from bibr_tui.study import game\n",
     "bibr_tui.export.planted_study -> bibr_tui.study.game"),
    ("export/planted_report.py", "from bibr_tui.report import paper\n",
     "bibr_tui.export.planted_report -> bibr_tui.report.paper"),
    ("report/planted_textual.py", "import textual\n", "bibr_tui.report.planted_textual -> textual"),
])
def test_the_contracts_catch_a_planted_violation(package_copy, where, line, found):
    """A module of the core that imports Textual or the UI (even inside a function), or a layer that
    imports one above it, breaks a contract and names the import."""
    (package_copy / "bibr_tui" / where).write_text(line)
    res = lint_copy(package_copy)
    assert res.returncode != 0, res.stdout
    assert "BROKEN" in res.stdout and found in res.stdout, res.stdout


#: The house's limit on a function's length, from its ``def`` line to its last (docstring included).
MAX_FUNCTION_LINES = 60


def long_functions(package: Path) -> list[str]:
    """Every function or method in ``package`` (nested ones too) over :data:`MAX_FUNCTION_LINES`, as
    ``path:line name (N lines)``."""
    found = []
    for path in sorted(package.rglob("*.py")):
        rel = str(path.relative_to(package.parent))
        found += [f"{rel}:{line} {name} ({lines} lines)"
                  for line, name, lines in _long_in(path.read_text(encoding="utf-8"), rel)]
    return found


@functools.lru_cache(maxsize=None)
def _long_in(text: str, filename: str) -> tuple[tuple[int, str, int], ...]:
    """The functions of one module's ``text`` over the limit: (line, name, length). By text: a copy of the
    package (the planted tests below) is parsed once with the package itself, not again (1.5 CPU s a time)."""
    return tuple((node.lineno, node.name, node.end_lineno - node.lineno + 1)
                 for node in ast.walk(ast.parse(text, filename=filename))
                 if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                 and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES)


def test_no_function_in_the_package_is_over_60_lines():
    offenders = long_functions(ROOT / "bibr_tui")
    assert not offenders, f"functions over {MAX_FUNCTION_LINES} lines (split them): " + "; ".join(offenders)


@pytest.mark.parametrize(("length", "named"), [(61, True), (60, False)])
def test_the_length_guard_names_a_planted_long_function(package_copy, length, named):
    """A planted method of 61 lines (its def, 59 assignments, a return) is named with its file, line and
    length; one of exactly 60 is not."""
    body = "".join(f"        x{n} = {n}\n" for n in range(length - 2))
    (package_copy / "bibr_tui" / "world" / "planted_long.py").write_text(
        "class Planted:\n    @staticmethod\n    async def long_one():\n" + body + "        return None\n")
    expected = [f"bibr_tui/world/planted_long.py:3 long_one ({length} lines)"] if named else []
    assert long_functions(package_copy / "bibr_tui") == expected


def _imported(node: ast.AST) -> list[str]:
    """The modules an ``import`` or ``from … import`` statement names (none for any other node)."""
    if isinstance(node, ast.ImportFrom):
        return [node.module or ""]
    return [a.name for a in node.names] if isinstance(node, ast.Import) else []


#: libraries a test module imports where its tests run, never at its top: every xdist worker collects every
#: module (importing scikit-learn took 1.8 CPU s, statsmodels 2.1, SciPy's stats 1.0, pandas with pyarrow 0.7)
HEAVY_AT_COLLECTION = ("scipy", "sklearn", "statsmodels", "pandas", "pyarrow", "dask", "distributed")


def test_no_test_module_imports_a_heavy_library_at_its_top(tmp_path):
    """A module's top-level statements run when each of the four workers collects it; its tests run in one.
    What only some tests need is imported in them (or found with ``importlib.util.find_spec``, to skip).
    The check names a planted top-level import, and passes one inside a function."""
    def at_top(root: Path) -> list[str]:
        found = []
        for path in sorted(root.rglob("test_*.py")):
            todo = list(ast.parse(path.read_text(encoding="utf-8")).body)
            while todo:  # the module's statements and what they hold, but not the bodies of functions and classes
                node = todo.pop(0)
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
                    continue
                todo += list(ast.iter_child_nodes(node))
                skips = [node.args[0].value] if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr == "importorskip" and node.args and isinstance(node.args[0], ast.Constant) else []
                found += [f"{path.relative_to(root)} imports {n}" for n in _imported(node) + skips
                          if n.split(".")[0] in HEAVY_AT_COLLECTION]
        return found

    assert at_top(ROOT / "tests") == []
    (tmp_path / "test_a.py").write_text("from scipy.stats import t\nimport json\n")
    (tmp_path / "test_b.py").write_text("import pytest\npd = pytest.importorskip('pandas')\n")
    (tmp_path / "test_c.py").write_text("def test_x():\n    import sklearn\n")
    assert at_top(tmp_path) == ["test_a.py imports scipy.stats", "test_b.py imports pandas"]


def test_no_test_module_imports_another(tmp_path):
    """The tests' own rule (docs/testing.md, Layout): what several test modules share is in the builders
    beside the folders, never imported from another test module (five calibrate tests had come to import
    ``test_calibrate``, ``test_calibrate_nblocks`` and ``test_calibrate_rate``). The check itself names a
    planted one."""
    def importers(root: Path) -> list[str]:
        found = []
        for path in sorted(root.rglob("test_*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                found += [f"{path.relative_to(root)} imports {n}" for n in _imported(node)
                          if n.split(".")[0].startswith("test_")]
        return found

    assert importers(ROOT / "tests") == []
    (tmp_path / "core").mkdir()
    (tmp_path / "core" / "test_a.py").write_text("from test_b import shared\n")
    (tmp_path / "core" / "test_c.py").write_text("import test_b\nimport json\n")
    assert importers(tmp_path) == ["core/test_a.py imports test_b", "core/test_c.py imports test_b"]
