"""bibr-tui sweep's core: the grid file and what it refuses, the cells, tasks and seeds, the out dir, a
tiny sweep in this process (its summary against the report of each cell), the retry, and the heat map."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from bibr_tui.analysis import heatmap, sweep_run
from bibr_tui.analysis.sweep import OutDir, load_grid, parse_grid
from bibr_tui.analysis.sweep_run import Engine, run_sweep
from bibr_tui.errors import UserError
from builders import TINY_PROTOCOL

#: (TINY_PROTOCOL: about 0.1 s of CPU a participant)
TINY_GRID = """
seed = 7
protocol = "tiny.toml"
participants = 2
task_participants = 1
[parameters]
focus_dwell_ms = [0, 800]
"""


def write_grid(tmp_path: Path, text: str = TINY_GRID) -> Path:
    (tmp_path / "tiny.toml").write_text(TINY_PROTOCOL)
    (tmp_path / "grid.toml").write_text(text)
    return tmp_path / "grid.toml"


def test_the_example_grid_is_a_grid_of_72_cells_of_50():
    g = load_grid(Path(__file__).parents[2] / "examples" / "sweep-attention.toml")
    assert len(g.cells()) == 3 * 3 * 2 * 2 * 2 == 72
    assert len(g.tasks()) == 72 and {t.last - t.first + 1 for t in g.tasks()} == {50}
    assert [n for n, _ in g.axes] == ["focus_dwell_ms", "switch_cost_ms"]


def test_cells_tasks_and_seeds(tmp_path):
    g = load_grid(write_grid(tmp_path, TINY_GRID.replace("participants = 2", "participants = 5")
                             .replace("task_participants = 1", "task_participants = 2")))
    cells = g.cells()
    assert [c.name for c in cells] == ["focus_dwell_ms-0_symmetric_bibr_r0", "focus_dwell_ms-0_symmetric_joint_r0",
                                       "focus_dwell_ms-800_symmetric_bibr_r0", "focus_dwell_ms-800_symmetric_joint_r0"]
    # 5 participants in tasks of at most 2: 1-2, 3-4, 5
    assert [(t.first, t.last) for t in g.tasks()[:3]] == [(1, 2), (3, 4), (5, 5)]
    seeds = [c.seed(7) for c in cells]
    assert len(set(seeds)) == 4 and all(0 <= s < 2**31 for s in seeds)
    assert seeds == [c.seed(7) for c in load_grid(tmp_path / "grid.toml").cells()]  # stable
    assert seeds != [c.seed(8) for c in cells]
    # a cell's seed is its values', not its place: another value added before it leaves it alone
    wider = load_grid(write_grid(tmp_path, TINY_GRID.replace("[0, 800]", "[100, 0, 800]")))
    assert [c.seed(7) for c in wider.cells()][2:] == seeds
    assert g.population(cells[2]).mean("focus_dwell_ms") == 800.0
    assert g.map_protocol("symmetric").name == "tiny-symmetric"


BAD = [
    ("colour = 1\n", "unknown key 'colour'"),
    ("[parameters]\nfocus_dwel_ms = [1]\n", "unknown parameter 'focus_dwel_ms'"),
    ("[fixed]\nnope = 1\n[parameters]\nfocus_dwell_ms = [1]\n", "unknown parameter 'nope'"),
    ("[parameters]\n", "empty grid: [parameters] names no parameter"),
    ("[parameters]\nfocus_dwell_ms = []\n", "empty grid: parameters.focus_dwell_ms"),
    ("[parameters]\nfocus_dwell_ms = [1, 1.0]\n", "inconsistent grid: parameters.focus_dwell_ms holds a value twice"),
    ("[parameters]\nfocus_dwell_ms = [1]\n[fixed]\nfocus_dwell_ms = 2\n", "inconsistent grid: focus_dwell_ms is both"),
    ("[parameters]\nfocus_dwell_ms = [-5]\n", "focus_dwell_ms must be a number in [0, 5000]"),
    ("[parameters]\nfocus_dwell_ms = ['a']\n", "values must be numbers"),
    ("[parameters]\nfocus_dwell_ms = [1]\nswitch_cost_ms = [1]\ntemperature = [1]\n", "at most 2"),
    ("maps = []\n[parameters]\nfocus_dwell_ms = [1]\n", "empty grid: maps is empty"),
    ("maps = ['pilot']\n[parameters]\nfocus_dwell_ms = [1]\n", "unknown map 'pilot' in maps"),
    ("methods = ['bibr']\n[parameters]\nfocus_dwell_ms = [1]\n", "inconsistent grid: methods must hold bibr and joint"),
    ("methods = ['bibr', 'bibr', 'joint']\n[parameters]\nfocus_dwell_ms = [1]\n", "names one method twice"),
    ("replications = 0\n[parameters]\nfocus_dwell_ms = [1]\n", "replications must be a whole number"),
    ("motion = 'warp'\n[parameters]\nfocus_dwell_ms = [1]\n", "motion must be one of"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_a_bad_grid_is_refused_naming_the_file_and_the_fault(tmp_path, text, message):
    path = write_grid(tmp_path, "seed = 1\nprotocol = 'tiny.toml'\n" + text)
    with pytest.raises(UserError, match=None) as info:
        load_grid(path)
    assert str(info.value).startswith(str(path) + ": ") and message in str(info.value)
    assert info.value.exit_code == 2


def test_a_grid_without_a_seed_or_with_a_within_protocol_is_refused(tmp_path):
    with pytest.raises(UserError, match="missing key 'seed'"):
        parse_grid({"parameters": {"focus_dwell_ms": [1]}})
    with pytest.raises(UserError, match="does not assign participants to bibr and joint"):
        parse_grid({"seed": 1, "protocol": "pilot", "parameters": {"focus_dwell_ms": [1]}})
    with pytest.raises(UserError, match="no grid file"):
        load_grid(tmp_path / "absent.toml")
    (tmp_path / "bad.toml").write_text("seed = [")
    with pytest.raises(UserError, match="not a grid file"):
        load_grid(tmp_path / "bad.toml")


def session_files(root: Path) -> dict[str, dict]:
    """Every session file of a sweep by its path under the out dir, its two timestamps left out."""
    out = {}
    for p in sorted(root.glob("cells/*/sessions/*.json")):
        rec = json.loads(p.read_text())
        rec.pop("started_at"), rec.pop("finished_at")
        out[str(p.relative_to(root))] = rec
    return out


def test_a_tiny_sweep_in_this_process_its_summary_and_a_resumed_run(tmp_path):
    grid = load_grid(write_grid(tmp_path))
    out = tmp_path / "out"
    outcome = run_sweep(grid, out, Engine("pool", 1))
    assert (outcome.ran, outcome.skipped, outcome.failed) == (8, 0, [])
    files = session_files(out)
    assert len(files) == 8 and all(r["simulated"] and r["condition"] in ("bibr", "joint") for r in files.values())
    od = OutDir(out, grid)
    paths, hm = heatmap.write_results(od)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["focus_dwell_ms"] for r in rows] == ["0", "800"]
    for r, cell_values in zip(rows, (0.0, 800.0)):
        for method in ("bibr", "joint"):  # the markers' sums against the report over the cell's data dir
            cell = [c for c in grid.cells() if c.values == (("focus_dwell_ms", cell_values),) and c.method == method][0]
            s = heatmap.cell_success(od, cell)
            assert (int(r[f"{method}_participants"]), int(r[f"{method}_successes"])) == (s.participants, s.successes)
            assert s.participants == 2
        assert float(r["bibr_minus_joint_pp"]) == pytest.approx(float(r["bibr_percent"]) - float(r["joint_percent"]))
    import pyarrow.parquet as pq

    table = pq.read_table(out / "summary.parquet").to_pylist()
    assert [t["bibr_successes"] for t in table] == [int(r["bibr_successes"]) for r in rows]
    assert (out / "heatmap.svg").read_text().startswith("<svg") and hm.values["symmetric"][0][0] is not None
    # run again: every task done, nothing simulated, the files as they were
    again = run_sweep(grid, out, Engine("pool", 1))
    assert (again.ran, again.skipped) == (0, 8) and session_files(out) == files


def test_an_out_dir_of_another_sweep_is_refused_without_force(tmp_path):
    grid = load_grid(write_grid(tmp_path))
    other = load_grid(write_grid(tmp_path, TINY_GRID.replace("seed = 7", "seed = 8")))
    out = tmp_path / "out"
    OutDir(out, grid).prepare(force=False)
    (out / "cells" / "x").mkdir(parents=True)
    with pytest.raises(UserError, match="holds another sweep's results"):
        OutDir(out, other).prepare(force=False)
    OutDir(out, other).prepare(force=True)
    assert not (out / "cells").exists() and json.loads((out / "sweep.json").read_text())["grid"]["seed"] == 8
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(UserError, match="holds no sweep"):
        OutDir(tmp_path / "mine", grid).prepare(force=True)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"


def test_a_failing_task_is_run_again_once_then_named(tmp_path, monkeypatch):
    grid = load_grid(write_grid(tmp_path, TINY_GRID.replace("[0, 800]", "[0]")))
    out = tmp_path / "out"
    OutDir(out, grid).prepare(force=False)
    bad = OutDir(out, grid).cell_dir(grid.cells()[0])
    bad.mkdir(parents=True)
    (bad / "sessions").write_text("a file where the sessions folder goes")  # every attempt fails for real
    calls: list[str] = []
    real = sweep_run.run_task

    def counting(spec):
        calls.append(spec.name)
        return real(spec)

    monkeypatch.setattr(sweep_run, "run_task", counting)
    outcome = run_sweep(grid, out, Engine("pool", 1))
    failing = {t.name for t in grid.tasks() if t.cell == grid.cells()[0]}
    assert {n for n, _ in outcome.failed} == failing and set(outcome.retried) == failing
    assert all("FileExistsError" in why or "NotADirectory" in why for _, why in outcome.failed)
    assert sorted(calls) == sorted([*failing, *failing, *(t.name for t in grid.tasks() if t.name not in failing)])
    assert outcome.ran == 2


def test_the_heat_map_pools_the_replications():
    from types import SimpleNamespace

    g = SimpleNamespace(axes=(("a", (1.0, 2.0)), ("b", (5.0,))), maps=("m",))
    rows = [{"map": "m", "a": a, "b": 5.0, "bibr_successes": bs, "bibr_participants": 10, "joint_successes": js,
             "joint_participants": 10} for a, bs, js in ((1.0, 6, 4), (1.0, 8, 4), (2.0, 0, 10), (2.0, 1, 9))]
    hm = heatmap.heat_map(g, rows)
    assert hm.values["m"] == [[pytest.approx(100 * 14 / 20 - 100 * 8 / 20)], [pytest.approx(5 - 95)]]
    svg = heatmap.heat_svg(hm, "t")
    assert "+30.0" in svg and "-90.0" in svg and svg.count("<rect") == 2
