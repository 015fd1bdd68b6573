"""docs/export.md's recipes, run as written with pandas on an export, print the numbers of
``bibr-tui report --format json`` (Table I, Fig. 4/5); and the Parquet types it promises pandas
(``dtype_backend="pyarrow"``: integers stay integers, ``~success`` is a boolean not)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate
from builders import recipe, run_recipe

# (found, not imported: every xdist worker collects this module and one of them runs it; pandas and pyarrow
# took 0.7 CPU s to import in each)
for _name in ("pandas", "pyarrow"):
    if importlib.util.find_spec(_name) is None:
        pytest.skip(f"could not import {_name!r} (in the test extra)", allow_module_level=True)

#: the cells model: the same recipes, a tenth of the ticks of pixels (docs/export.md's output is of pixels)
MOTION = "cells"

WITHIN = """
name = "within-small"
conditions = ["within"]
[defaults]
demos_per_round = 2
max_rounds = 2
stop_on_success = false
bump_count = "hit"
[[games]]
label = "practice"
map = "practice"
method = "joint"
practice = true
max_rounds = 1
[[games]]
label = "pilot-bibr"
map = "pilot-disjoint"
method = "bibr"
[[games]]
label = "pilot-joint"
map = "pilot-disjoint"
method = "joint"
"""

BETWEEN = """
name = "between-small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 3
bump_count = "hit"
[[games]]
label = "one"
map = "symmetric"
[[games]]
label = "two"
map = "asymmetric"
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """People's sessions (simulated ones marked as people's, so that the recipes' filter keeps them):
    2 within, 2 BIBR and 2 joint; exported as Parquet and CSV, and the report's JSON of them."""
    root = tmp_path_factory.mktemp("recipes")
    made = []
    for k, (text, condition) in enumerate(((WITHIN, "within"), (WITHIN, "within"), (BETWEEN, "bibr"),
                                           (BETWEEN, "joint"), (BETWEEN, "bibr"), (BETWEEN, "joint"))):
        made += simulate(parse_protocol(text, "<protocol>"), SessionStore(root / f"sim{k}"), participants=1,
                         seed=20 + k, noise=NoiseModel(), condition=condition, motion=MOTION)
    data = root / "data" / "sessions"
    data.mkdir(parents=True)
    for k, path in enumerate(made):
        rec = json.loads(Path(path).read_text())
        rec.update(simulated=False, session_id=f"p-{k}_20260101T000000Z_00000{k}", participant_id=f"p-{k}")
        (data / f"{rec['session_id']}.json").write_text(json.dumps(rec))
    assert main(["export", str(root / "results"), "--data-dir", str(data.parent), "--format", "parquet"]) == 0
    assert main(["export", str(root / "csv" / "results"), "--data-dir", str(data.parent)]) == 0
    return root


@pytest.fixture(scope="module")
def report(exported):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["report", "--data-dir", str(exported / "data"), "--format", "json", "--motion", MOTION]) == 0
    return json.loads(buf.getvalue())


def test_the_pandas_recipes_print_the_reports_table_i_and_fig_4_5(exported, report, monkeypatch):
    code = recipe("import pandas as pd")
    demos, rollouts, last = run_recipe(code, exported, monkeypatch)
    pilot = report["pilot"]
    for m in ("bibr", "joint"):
        row = demos.loc[(MOTION, m)]
        for k in ("steps", "turns", "bumps"):
            assert float(row[k]) == pytest.approx(pilot[m]["demonstrations"][k]["mean"], abs=0.005), (m, k)
        ro = rollouts.loc[(MOTION, m)]
        assert float(ro["success"]) * 100 == pytest.approx(pilot[m]["rollouts"]["success_percent"]["mean"], abs=0.005)
        assert float(ro["home"]) == pytest.approx(pilot[m]["rollouts"]["success_rate"]["mean"], abs=5e-5)
        for k in ("steps", "turns", "bumps"):
            assert float(ro[k]) == pytest.approx(pilot[m]["rollouts"][k]["mean"], abs=5e-5), (m, k)
    found = 0
    for (motion, map_name, m), row in last.iterrows():
        fig = report["factorial"][map_name][m]
        assert motion == MOTION
        assert float(row["steps"]) == pytest.approx(fig["steps"]["mean"], abs=0.005), (map_name, m)
        assert float(row["turns"]) == pytest.approx(fig["turns"]["mean"], abs=0.005), (map_name, m)
        found += 1
    succeeded = sum(report["factorial"][mp][m]["steps"]["n"] > 0 for mp in report["factorial"] for m in ("bibr", "joint"))
    assert found == succeeded > 0


def test_the_csv_read_gives_the_same_numbers(exported, monkeypatch):
    import pandas as pd

    code = recipe("import pandas as pd")
    parquet = run_recipe(code, exported, monkeypatch)
    csv_code = code.replace('pd.read_parquet("results/episode_blocks.parquet", dtype_backend="pyarrow")',
                            'pd.read_csv("results/episode_blocks.csv", dtype_backend="pyarrow")')
    assert csv_code != code
    from_csv = run_recipe(csv_code, exported / "csv", monkeypatch)
    for a, b in zip(parquet, from_csv):
        pd.testing.assert_frame_equal(a.astype(float), b.astype(float))


def test_parquet_read_with_pyarrow_types_keeps_integers_booleans_and_times(exported):
    import pandas as pd

    eps = pd.read_parquet(exported / "results" / "episodes.parquet", dtype_backend="pyarrow")
    rollouts = eps[eps.kind == "rollout"]
    failures = int((rollouts.status == "failure").sum())
    assert failures > 0
    assert str(rollouts.success.dtype) == "bool[pyarrow]" and str(eps.n_keys.dtype) == "int64[pyarrow]"
    assert int((~rollouts.success).sum()) == failures  # pandas' default (object) gives a negative number here
    sessions = pd.read_parquet(exported / "results" / "sessions.parquet", dtype_backend="pyarrow")
    assert str(sessions.started_at.dtype) == "timestamp[us, tz=UTC][pyarrow]"
    csv_times = pd.read_csv(exported / "csv" / "results" / "sessions.csv").started_at
    assert [t.isoformat().replace("+00:00", "Z") for t in sessions.started_at] == csv_times.tolist()
