from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bibr_tui import __version__
from bibr_tui.cli import main

REPO = Path(__file__).resolve().parents[2]


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "bibr_tui", *args], capture_output=True, text=True, cwd=cwd)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"bibr-tui {__version__}"


def test_maps_lists_the_bundled_maps_from_any_folder(tmp_path):
    r = run("maps", cwd=tmp_path)
    assert r.returncode == 0
    lines = r.stdout.splitlines()
    table = lines[1:lines.index("")]
    names = [line.split()[0] for line in table if not line.startswith(" ")]
    assert names == ["asymmetric-large", "asymmetric", "pilot-disjoint", "pilot-large", "pilot-spiral", "pilot",
                     "practice", "symmetric-large", "symmetric"]
    rows = {(line.split()[0], line.split()[1]): line for line in table if not line.startswith(" ")}
    # each map's first row is the pixel model: the paper's maps conflict but for the pilot's
    assert "204 / 4" in rows[("symmetric", "8x10")] and "  conflict" in rows[("symmetric", "8x10")]
    assert "no conflict" in rows[("pilot-disjoint", "8x10")] and "  conflict" in rows[("pilot", "8x10")]
    assert "too large" in rows[("pilot-large", "13x33")]


def test_maps_check_bundled_is_ok(capsys):
    paths = sorted(str(p) for p in (REPO / "maps").glob("*.txt"))
    assert main(["maps", "check", *paths]) == 0
    assert capsys.readouterr().out.strip() == f"{len(paths)} map files valid"


def test_maps_check_bad_exits_2_with_one_line_per_problem(capsys):
    bad = REPO / "tests" / "data" / "bad_maps" / "ragged.txt"
    assert main(["maps", "check", str(bad)]) == 2
    assert capsys.readouterr().out == f"{bad}:5:5: ragged row: 4 cells, the first row has 5\n"


def test_usage_errors_exit_2_without_traceback():
    r = run("maps", "check")
    assert r.returncode == 2 and "bibr-tui: error:" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("args", [["--version"], ["maps"]])
def test_light_commands_import_neither_sklearn_nor_textual(args):
    code = ("import sys, runpy; sys.argv=['bibr-tui', *%r]\n"
            "try:\n    runpy.run_module('bibr_tui', run_name='__main__')\n"
            "except SystemExit: pass\n"
            "bad=[m for m in sys.modules if m.split('.')[0] in ('sklearn','textual','numpy','scipy')]\n"
            "print('HEAVY', bad)") % (args,)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "HEAVY []" in r.stdout, r.stdout + r.stderr


def test_a_reader_that_leaves_the_pipe_early_gets_no_traceback():
    """`bibr-tui maps | head -3`: the pipe is closed when it writes; the command ends quietly with
    141 (128 + SIGPIPE, what a shell shows for a writer that a closed pipe ended), no traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "bibr_tui", "maps"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader has left (as head does) before the first line is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
