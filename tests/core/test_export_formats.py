"""bibr-tui export --format minari / npz: the command hands the same sessions as the tables to the
exporters of bibr_tui/export/datasets.py (tested on their own in test_datasets.py); here, what the
command wrote is read back with numpy and Minari and compared with the exported tables."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study.headless import NO_NOISE
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate

SMALL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 2
[[games]]
label = "one"
map = "symmetric"
"""


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> Path:
    """2 simulated participants in pixels, 1 in cells."""
    store = SessionStore(tmp_path_factory.mktemp("mixed") / "data")
    proto = parse_protocol(SMALL, "<protocol>")
    simulate(proto, store, participants=2, seed=3, noise=NoiseModel())
    simulate(proto, store, participants=1, seed=4, noise=NO_NOISE, motion="cells")
    return store.data_dir


def export(*argv) -> int:
    return main(["export", *map(str, argv)])


def episode_rows(folder: Path, motion: str) -> list[dict]:
    with open(folder / "episodes.csv", encoding="utf-8", newline="") as f:
        return [r for r in csv.DictReader(f) if r["motion"] == motion and int(r["n_ticks"]) > 0]


def test_mixed_motion_models_need_motion_for_a_dataset(mixed, tmp_path, capsys):
    assert export(tmp_path / "n", "--data-dir", mixed, "--include-simulated", "--format", "npz") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mix motion models" in err


def test_npz_holds_the_episodes_of_the_tables(mixed, tmp_path, capsys):
    import numpy as np

    assert export(tmp_path / "t", "--data-dir", mixed, "--include-simulated") == 0
    assert export(tmp_path / "n", "--data-dir", mixed, "--include-simulated", "--format", "npz",
                  "--motion", "pixels", "--name", "lab") == 0
    out, err = capsys.readouterr()
    assert "episodes left out (motion model cells, not pixels) of 1 session: sim-small-4-001" in err
    rows = episode_rows(tmp_path / "t", "pixels")
    demos = [r for r in rows if r["kind"] == "demonstration"]
    rollouts = [r for r in rows if r["kind"] == "rollout"]
    for path, part in ((tmp_path / "n" / "lab.npz", demos), (tmp_path / "n" / "lab-rollouts.npz", rollouts)):
        with np.load(path, allow_pickle=False) as z:
            assert len(z["terminal"]) == len(part)
            assert len(z["acts"]) == sum(int(r["n_ticks"]) for r in part)
            meta = json.loads(str(z["episode_metadata"]))
            assert [(m["session"], m["round"], m["kind"]) for m in meta] == \
                [(r["session_id"], int(r["round"]), r["kind"]) for r in part]
    assert f"{len(demos):>6,} episodes" in out


def test_minari_datasets_under_dir(mixed, tmp_path, monkeypatch):
    import minari

    assert export(tmp_path / "t", "--data-dir", mixed, "--include-simulated") == 0
    assert export(tmp_path / "m", "--data-dir", mixed, "--include-simulated", "--format", "minari",
                  "--motion", "cells", "--name", "lab/small", "--no-rollouts") == 0
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "m"))
    ds = minari.load_dataset("lab/small-demos-v0")
    demos = [r for r in episode_rows(tmp_path / "t", "cells") if r["kind"] == "demonstration"]
    assert ds.total_episodes == len(demos)
    assert ds.total_steps == sum(int(r["n_ticks"]) for r in demos)
    assert not (tmp_path / "m" / "lab" / "small-rollouts-v0").exists()


def test_a_bad_dataset_name_is_refused_before_anything_is_written(mixed, tmp_path, capsys):
    assert export(tmp_path / "m", "--data-dir", mixed, "--format", "minari", "--name", "bad name-v0") == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "m").exists()


def test_dataset_flags_are_refused_for_tables(mixed, tmp_path, capsys):
    assert export(tmp_path / "t", "--data-dir", mixed, "--motion", "cells") == 2
    assert "apply to --format minari and npz" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
