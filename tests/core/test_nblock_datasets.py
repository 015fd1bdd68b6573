"""Minari and .npz datasets of three and four blocks (issue 26 item 6): MultiDiscrete([5] * N) actions and
the 2N joint state, one number of blocks per dataset, and recover_environment() replaying every episode
exactly. The sessions are made with the core (tests/nblock_sessions.py) and read by the one reader."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nblock_sessions as nb
from bibr_tui.cli import main
from bibr_tui.errors import BibrError
from bibr_tui.export.datasets import export_minari, export_npz
from bibr_tui.records.read import read_session


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A data dir of a 3-block and a 4-block session (cells), and the records as the reader gives them."""
    data = tmp_path_factory.mktemp("nds") / "data"
    paths = {}
    for n, k in ((3, 1), (4, 2)):
        game = nb.nblock_game(nb.world(n, "cells"), group_size=k)
        paths[n] = nb.write_session(data, nb.nblock_session([game], session_id=f"p-n{n}_20261221T000000Z_abcdef"))
    return data, {n: read_session(p)[0] for n, p in paths.items()}


def _episodes(rec):
    return [e for r in rec["games"][0]["rounds"] for e in [*r["demonstrations"], r["rollout"]] if e["ticks"]]


@pytest.mark.parametrize("n", [3, 4])
def test_npz_arrays_hold_n_codes_and_the_2n_joint_state(lab, tmp_path, n):
    _, recs = lab
    summary = export_npz([recs[n]], tmp_path / "d.npz")
    assert summary["blocks"] == n and summary["motion"] == "cells"
    demos = np.load(tmp_path / "d.npz", allow_pickle=False)
    eps = [e for e in _episodes(recs[n]) if e["kind"] == "demonstration"]
    ticks = sum(len(e["ticks"]) for e in eps)
    assert demos["obs"].shape == (ticks + len(eps), 2 * n) and demos["acts"].shape == (ticks, n)
    assert demos["controllers"].shape == demos["bumped"].shape == demos["blocked"].shape == (ticks, n)
    first = eps[0]
    assert demos["obs"][0].tolist() == [v for p in first["start_positions"] for v in p]
    assert -demos["rews"][:len(first["ticks"])].sum() == sum(first["metrics"]["steps"])
    meta = json.loads(str(demos["episode_metadata"]))
    assert {m["n_blocks"] for m in meta} == {n} and all(len(m["home"]) == n for m in meta)


def test_a_dataset_holds_one_number_of_blocks(lab, tmp_path, capsys):
    data, recs = lab
    with pytest.raises(BibrError, match=r"the sessions mix games of 3 blocks .* and of 4 .*\(export --blocks N; blocks=N in Python\)"):
        export_npz([recs[3], recs[4]], tmp_path / "mixed.npz")
    assert not (tmp_path / "mixed.npz").exists()
    summary = export_npz([recs[3], recs[4]], tmp_path / "four.npz", blocks=4)
    assert summary["blocks"] == 4 and {s["reason"] for s in summary["skipped"]} == {"3 blocks, not 4"}
    assert main(["export", str(tmp_path / "cli"), "--data-dir", str(data), "--format", "npz", "--blocks", "3"]) == 0
    out, err = capsys.readouterr()
    assert "as npz, motion model cells, 3 blocks:" in out and "left out (4 blocks, not 3)" in err
    assert main(["export", str(tmp_path / "t"), "--data-dir", str(data), "--blocks", "3"]) == 2
    assert "--blocks applies to --format minari and npz" in capsys.readouterr().err


def test_minari_datasets_of_four_blocks_recover_an_env_that_replays_every_episode(lab, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    pytest.importorskip("pettingzoo")
    import minari
    from gymnasium import spaces

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    _, recs = lab
    summary = export_minari([recs[4]], "bibr/quad-v0")
    assert summary["blocks"] == 4
    replayed = 0
    for part in ("demos", "rollouts"):
        ds = minari.load_dataset(summary["datasets"][part]["id"])
        assert ds.action_space == spaces.MultiDiscrete([5, 5, 5, 5]) and ds.observation_space.shape == (8,)
        env = ds.recover_environment()
        assert env.observation_space == ds.observation_space and env.action_space == ds.action_space
        metas = list(ds.storage.get_episode_metadata(range(ds.total_episodes)))
        for ep, meta in zip(ds.iterate_episodes(), metas):
            assert set(ep.infos) >= {f"controller_block_{i}" for i in range(4)}
            obs, _ = env.reset(seed=0, options={"map": meta["env_map"]})
            assert obs.tolist() == ep.observations[0].tolist()
            for k, action in enumerate(ep.actions):
                obs, reward, terminated, truncated, _ = env.step(action)
                assert obs.tolist() == ep.observations[k + 1].tolist(), (meta, k)
                assert reward == ep.rewards[k] and terminated == ep.terminations[k], (meta, k)
                assert not truncated
            replayed += 1
    assert replayed == summary["datasets"]["demos"]["episodes"] + summary["datasets"]["rollouts"]["episodes"] == 6
