"""The house's guards, run as CI runs them: the import contracts (``[tool.importlinter]`` in
pyproject.toml: the layers import only downward, and world, learning and study never import Textual
or the UI) and ruff (``[tool.ruff]``: syntax errors, pyflakes, sorted imports).

Each check runs the real tool in a subprocess and fails with its output. The last tests plant a
violation in a copy of the package and show that the contract catches it, so the guard cannot pass
by checking nothing (a contract naming a module that does not exist, a config that is not read).
"""

from __future__ import annotations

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
])
def test_the_contracts_catch_a_planted_violation(package_copy, where, line, found):
    """A module of the core that imports Textual or the UI (even inside a function), or a layer that
    imports one above it, breaks a contract and names the import."""
    (package_copy / "bibr_tui" / where).write_text(line)
    res = lint_copy(package_copy)
    assert res.returncode != 0, res.stdout
    assert "BROKEN" in res.stdout and found in res.stdout, res.stdout
