from __future__ import annotations

import json

import pytest

from bibr_tui.cli import main
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.records import SessionStore
from bibr_tui.study.simulate import NoiseModel, geometric, simulate


def strip_times(rec):
    rec = dict(rec)
    rec.pop("started_at")
    rec.pop("finished_at")
    return rec


SMALL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 2
[[games]]
label = "one"
map = "pilot"
order = "shuffle"
[[games]]
label = "two"
map = "asymmetric"
order = "shuffle"
"""


def test_jobs_2_gives_the_same_files_as_jobs_1(tmp_path, session_validator):
    from bibr_tui.study.protocol import parse_protocol

    a, b = SessionStore(tmp_path / "a"), SessionStore(tmp_path / "b")
    proto = parse_protocol(SMALL, "<protocol>")
    pa = simulate(proto, a, participants=3, seed=5, noise=NoiseModel(), jobs=1)
    pb = simulate(proto, b, participants=3, seed=5, noise=NoiseModel(), jobs=2)
    assert [p.rsplit("/", 1)[1] for p in pa] == [p.rsplit("/", 1)[1] for p in pb] == \
        ["sim-small-5-001.json", "sim-small-5-002.json", "sim-small-5-003.json"]
    for x, y in zip(pa, pb):
        rx, ry = json.loads(open(x).read()), json.loads(open(y).read())
        session_validator.validate(rx)
        assert rx["simulated"] is True and rx["survey"] is None and rx["finished_at"]
        assert strip_times(rx) == strip_times(ry)


def test_simulated_sessions_are_never_overwritten(tmp_path):
    store = SessionStore(tmp_path)
    simulate(load_protocol("factorial"), store, participants=1, seed=9, noise=NoiseModel())
    with pytest.raises(FileExistsError, match="exist already"):
        simulate(load_protocol("factorial"), store, participants=1, seed=9, noise=NoiseModel())


def test_the_noise_makes_joint_demonstrations_noisier_than_none(tmp_path):
    from bibr_tui.study.game import Game
    from bibr_tui.study.simulate import noisy_demonstration
    from bibr_tui.world.maps import resolve_map
    from bibr_tui.world.motion import make_world

    # the pilot map needs no coordination: a noiseless joint demonstration never has to wait (bump)
    w = make_world(resolve_map("pilot"), "pixels")
    quiet = [noisy_demonstration(Game(w, "joint", label="a", seed=0, index=1), k,
                                 NoiseModel(timing_sd_ms=0, reaction_ms=0, wrong_turn=0, attention=0)) for k in range(5)]
    noisy = [noisy_demonstration(Game(w, "joint", label="a", seed=0, index=1), k,
                                 NoiseModel(timing_sd_ms=60, reaction_ms=400, wrong_turn=0.2, attention=2)) for k in range(5)]
    bumps = lambda eps: sum(sum(e.metrics.bumps) for e in eps)  # noqa: E731
    assert bumps(quiet) == 0 and bumps(noisy) > 0
    assert all(e.status == "complete" for e in quiet + noisy)


def test_geometric_delays_have_the_documented_mean():
    import random

    rng = random.Random(1)
    xs = [geometric(rng, 1.5) for _ in range(20000)]
    assert abs(sum(xs) / len(xs) - 1.5) < 0.05 and geometric(rng, 0) == 0


def test_cli_simulate_then_report(tmp_path, capsys):
    d = str(tmp_path)
    assert main(["simulate", "--participants", "2", "--seed", "1", "--data-dir", d]) == 0
    assert main(["report", "--data-dir", d, "--include-simulated", "--format", "json"]) == 0
    out = capsys.readouterr().out
    rep = json.loads(out[out.index("{"):])
    assert sum(rep["factorial"][m][meth]["subjects"] for m in ("symmetric", "asymmetric")
               for meth in ("bibr", "joint")) == 4
    assert main(["report", "--data-dir", d]) == 0
    assert "2 simulated sessions" in capsys.readouterr().out.replace("\n", " ")
