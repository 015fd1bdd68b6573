"""bibr_tui.export.datasets: Minari datasets and imitation's .npz, read back with the real libraries
and compared episode by episode with the session records (docs/datasets.md)."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import builders
from bibr_tui.errors import BibrError
from bibr_tui.export import datasets
from bibr_tui.export.datasets import (
    export_minari,
    export_npz,
    rollouts_path,
)
from bibr_tui.records.read import read_session
from bibr_tui.world.motion import world_for_record
from bibr_tui.world.spaces import ACTION_CODES

V1 = Path(__file__).parents[1] / "data" / "v1"



def simulated_sessions(root: Path, motion: str) -> list[dict]:
    return builders.simulated_sessions(root, motion, seed=21)


def with_odd_episodes(sessions: list[dict]) -> list[dict]:
    """A copy whose first BIBR session has an abandoned half demonstration and an empty one added
    to its first round (as the app records them), so truncation and skipping are exercised."""
    out = copy.deepcopy(sessions)
    s = next(s for s in out if s["condition"] == "bibr")
    rnd = s["games"][0]["rounds"][0]
    full = rnd["demonstrations"][0]
    half = copy.deepcopy(full)
    n = len(full["ticks"]) // 2
    half["status"] = "abandoned"
    half["final_positions"] = full["ticks"][n]["positions"]
    half["ticks"] = full["ticks"][:n]
    empty = copy.deepcopy(half)
    empty["ticks"] = []
    empty["final_positions"] = empty["start_positions"]
    rnd["demonstrations"][:0] = [empty, half]
    return out


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("dataset-sessions")
    return {m: with_odd_episodes(simulated_sessions(root, m)) for m in ("pixels", "cells")}


def recorded(sessions: list[dict]) -> dict[tuple, tuple[dict, dict, dict, dict]]:
    """(session, game, round, kind, number) -> (session, game, round, episode) of every episode."""
    out = {}
    for s in sessions:
        for gn, g in enumerate(s["games"], start=1):
            for r in g["rounds"]:
                for k, e in enumerate(r["demonstrations"], start=1):
                    out[(s["session_id"], gn, r["index"], "demonstration", k)] = (s, g, r, e)
                if r["rollout"] is not None:
                    out[(s["session_id"], gn, r["index"], "rollout", 1)] = (s, g, r, r["rollout"])
    return out


def expected(s: dict, g: dict, r: dict, e: dict) -> dict:
    """What one dataset episode must hold, worked out from the record alone."""
    done = world_for_record(g).done
    ticks = e["ticks"]
    home = [done(i, tuple(e["final_positions"][i])) for i in (0, 1)]
    return {
        "obs": [[*t["positions"][0], *t["positions"][1]] for t in ticks]
        + [[*e["final_positions"][0], *e["final_positions"][1]]],
        "acts": [[ACTION_CODES[a] for a in t["actions"]] for t in ticks],
        "rews": [-float((not done(0, tuple(t["positions"][0]))) + (not done(1, tuple(t["positions"][1]))))
                 for t in ticks],
        "terminal": all(home),
        # one convention (docs/data-format.md): the time of the tick's move; a rollout records k × tick_ms
        "t_ms": [t["t_ms"] for t in ticks] if e["kind"] == "demonstration"
        else [(k + 1) * s["settings"].get("tick_ms", 100) for k in range(len(ticks))],
        "controllers": [t["controllers"] for t in ticks],
        "bumped": [t["bumped"] for t in ticks],
        "blocked": [t["blocked"] for t in ticks],
        "meta": {"session": s["session_id"], "participant": s["participant_id"], "method": g["method"],
                 "map": g["map"], "round": r["index"], "status": e["status"], "kind": e["kind"],
                 "home": home, "ticks": len(ticks), "condition": s["condition"],
                 "end_reason": e.get("end_reason")},
    }


def check_minari(dataset_id: str, part: str, sessions: list[dict]) -> dict[str, int]:
    import minari

    ds = minari.load_dataset(dataset_id)
    rec = recorded(sessions)
    kind = "demonstration" if part == "demos" else "rollout"
    want = {k for k, v in rec.items() if k[3] == kind and v[3]["ticks"]}
    seen = set()
    counts = {"episodes": 0, "steps": 0, "terminated": 0, "truncated": 0}
    metas = list(ds.storage.get_episode_metadata(range(ds.total_episodes)))
    for ep, meta in zip(ds.iterate_episodes(), metas):
        key = (meta["session"], meta["game"], meta["round"], meta["kind"], meta["number"])
        assert key not in seen
        seen.add(key)
        x = expected(*rec[key])
        assert ep.observations.tolist() == x["obs"]
        assert ep.actions.tolist() == x["acts"]
        assert ep.rewards.tolist() == x["rews"]
        n = len(x["acts"])
        assert ep.terminations.tolist() == [False] * (n - 1) + [x["terminal"]]
        assert ep.truncations.tolist() == [False] * (n - 1) + [not x["terminal"]]
        # infos[k] describes tick k; the last entry, the final observation's
        assert ep.infos["t_ms"][:-1].tolist() == x["t_ms"]
        assert ep.infos["controller_left"][:-1].tolist() == [c[0] for c in x["controllers"]]
        assert ep.infos["controller_right"][:-1].tolist() == [c[1] for c in x["controllers"]]
        last = ["done" if h else "none" for h in x["meta"]["home"]]
        assert [ep.infos["controller_left"][-1], ep.infos["controller_right"][-1]] == last
        assert ep.infos["bumped"][:-1].tolist() == x["bumped"] and ep.infos["blocked"][:-1].tolist() == x["blocked"]
        assert {k: meta[k] for k in x["meta"]} == x["meta"]
        assert ds.observation_space.contains(ep.observations[0]) and ds.action_space.contains(ep.actions[0])
        counts["episodes"] += 1
        counts["steps"] += n
        counts["terminated" if x["terminal"] else "truncated"] += 1
    assert seen == want
    assert ds.total_episodes == len(want) and ds.total_steps == counts["steps"]
    return counts


@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_minari_datasets_hold_every_episode_of_the_records(sessions, motion, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    summary = export_minari(sessions[motion], "bibr/study-v0")
    assert summary["motion"] == motion
    assert summary["skipped"] == [{"session": sessions[motion][0]["session_id"], "game": 1, "round": 1,
                                   "kind": "demonstration", "number": 1, "reason": "no ticks"}]
    d, r = summary["datasets"]["demos"], summary["datasets"]["rollouts"]
    assert (d["id"], r["id"]) == ("bibr/study-demos-v0", "bibr/study-rollouts-v0")
    cd = check_minari(d["id"], "demos", sessions[motion])
    cr = check_minari(r["id"], "rollouts", sessions[motion])
    assert (cd["episodes"], cd["steps"]) == (d["episodes"], d["steps"])
    assert (cr["episodes"], cr["steps"]) == (r["episodes"], r["steps"])
    # joint demonstrations end with both home; BIBR ones with the automatic block still away, and
    # the abandoned one, are truncated; rollouts: successes terminate, loops are truncated
    assert cd["terminated"] and cd["truncated"] and cr["terminated"] and cr["truncated"]
    print(f"{motion}: demos {cd}, rollouts {cr}")


def test_minari_without_rollouts_and_into_a_given_root(sessions, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    summary = export_minari(sessions["cells"], "only", include_rollouts=False, root=tmp_path / "r")
    assert set(summary["datasets"]) == {"demos"}
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == ["only-demos-v0"]
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "r"))
    assert check_minari("only-demos-v0", "demos", sessions["cells"])["episodes"] == summary["datasets"]["demos"]["episodes"]


def test_an_existing_minari_dataset_is_never_written_over(sessions, tmp_path):
    pytest.importorskip("minari")
    root = tmp_path / "m"
    export_minari(sessions["cells"], "again", root=root)
    before = {p: p.stat().st_mtime_ns for p in root.rglob("*")}
    with pytest.raises(BibrError, match="again-demos-v0 exists already"):
        export_minari(sessions["cells"], "again", root=root)
    assert {p: p.stat().st_mtime_ns for p in root.rglob("*")} == before


@pytest.mark.parametrize("name", ["", "bad name", "-v1", "a/b/c", "/abs", "x/"])
def test_bad_dataset_names(name):
    with pytest.raises(BibrError, match="bad dataset name"):
        datasets.dataset_ids(name)


def test_dataset_names_get_their_parts_and_keep_a_version():
    assert datasets.dataset_ids("study") == {"demos": "study-demos-v0", "rollouts": "study-rollouts-v0"}
    assert datasets.dataset_ids("bibr/study-v2") == {"demos": "bibr/study-demos-v2",
                                                     "rollouts": "bibr/study-rollouts-v2"}


def test_mixed_motion_models_are_refused_unless_one_is_chosen(sessions, tmp_path):
    pytest.importorskip("minari")
    mixed = [sessions["pixels"][0], sessions["cells"][0]]
    with pytest.raises(BibrError, match="mix motion models"):
        export_minari(mixed, "mixed", root=tmp_path)
    assert not (tmp_path / "mixed-demos-v0").exists()
    summary = export_npz(mixed, tmp_path / "cells.npz", motion="cells")
    assert summary["motion"] == "cells"
    n_pixels = sum(1 for k in recorded([sessions["pixels"][0]]))
    assert [s["reason"] for s in summary["skipped"]].count("motion model pixels, not cells") == n_pixels
    assert {s["reason"] for s in summary["skipped"]} == {"motion model pixels, not cells", "no ticks"}


def test_version_1_sessions_export_in_the_cells_model(tmp_path, monkeypatch):
    pytest.importorskip("minari")
    v1 = [read_session(p)[0] for p in sorted(V1.glob("*.json"))]  # as every reader gets them: upgraded
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    summary = export_minari(v1, "v1")
    assert summary["motion"] == "cells" and summary["datasets"]["demos"]["episodes"] > 0
    check_minari("v1-demos-v0", "demos", v1)
    check_minari("v1-rollouts-v0", "rollouts", v1)


def test_a_missing_extra_names_the_pip_command(monkeypatch, sessions):
    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(BibrError, match=r"pip install 'bibr-tui\[datasets\]'"):
        export_minari(sessions["cells"], "nothing")


# --- .npz ----------------------------------------------------------------------------------------

def split_like_imitation(data) -> list[dict]:
    """What ``imitation.data.serialize.load`` does with an .npz (its code, restated)."""
    n = len(data["indices"]) + 1 if len(data["terminal"]) else 0
    assert n == len(data["terminal"])
    obs = np.split(data["obs"], data["indices"] + np.arange(n - 1) + 1)
    acts = np.split(data["acts"], data["indices"])
    infos = np.split(data["infos"], data["indices"])
    rews = np.split(data["rews"], data["indices"])
    return [{"obs": o, "acts": a, "infos": i, "terminal": t, "rews": r}
            for o, a, i, t, r in zip(obs, acts, infos, data["terminal"], rews)]


@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_npz_in_imitations_layout_holds_every_episode(sessions, motion, tmp_path):
    summary = export_npz(sessions[motion], tmp_path / "bibr")
    demos, rolls = summary["files"]["demos"], summary["files"]["rollouts"]
    assert demos["path"] == str(tmp_path / "bibr.npz") and rolls["path"] == str(tmp_path / "bibr-rollouts.npz")
    rec = recorded(sessions[motion])
    for part, info in (("demonstration", demos), ("rollout", rolls)):
        with np.load(info["path"], allow_pickle=True) as data:
            trajs = split_like_imitation(data)
            metas = json.loads(str(data["episode_metadata"]))
            assert len(trajs) == len(metas) == info["episodes"]
            assert data["episode_kind"].tolist() == [part] * len(metas)
            steps = 0
            for k, (tr, meta) in enumerate(zip(trajs, metas)):
                x = expected(*rec[(meta["session"], meta["game"], meta["round"], meta["kind"], meta["number"])])
                assert tr["obs"].tolist() == x["obs"] and tr["acts"].tolist() == x["acts"]
                assert tr["rews"].tolist() == x["rews"] and bool(tr["terminal"]) == x["terminal"]
                assert bool(data["truncated"][k]) == (not x["terminal"])
                assert [i["controllers"] for i in tr["infos"]] == x["controllers"]
                assert [i["t_ms"] for i in tr["infos"]] == x["t_ms"]
                assert [i["bumped"] for i in tr["infos"]] == x["bumped"]
                assert {kk: meta[kk] for kk in x["meta"]} == x["meta"]
                assert data["episode_session"][k] == meta["session"] and data["episode_round"][k] == meta["round"]
                steps += len(tr["acts"])
            assert steps == info["steps"] == len(data["t_ms"]) == len(data["controllers"])
        # numpy alone, without pickle, reads everything but the infos dicts
        with np.load(info["path"], allow_pickle=False) as data:
            assert data["obs"].dtype == np.int64 and data["controllers"].dtype.kind == "U"
            with pytest.raises(ValueError):
                data["infos"]
    print(f"{motion}: npz demos {demos['episodes']} episodes / {demos['steps']} steps, "
          f"rollouts {rolls['episodes']} / {rolls['steps']}")


def test_npz_files_are_never_written_over(sessions, tmp_path):
    target = tmp_path / "d.npz"
    export_npz(sessions["cells"], target)
    before = (target.read_bytes(), rollouts_path(target).read_bytes())
    with pytest.raises(BibrError, match="exists already"):
        export_npz(sessions["cells"], target)
    rollouts_path(target).unlink()
    with pytest.raises(BibrError, match="d.npz exists already"):
        export_npz(sessions["cells"], target)
    assert target.read_bytes() == before[0] and not rollouts_path(target).exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_npz_loads_with_imitations_own_loader(sessions, tmp_path):
    """In-process when ``imitation`` is installed here; else with the interpreter named by
    ``BIBR_IMITATION_PYTHON`` (a venv that has it); else skipped."""
    export_npz(sessions["pixels"], tmp_path / "t.npz")
    with np.load(tmp_path / "t.npz", allow_pickle=True) as data:
        want = [(tr["obs"].tolist(), tr["acts"].tolist(), bool(tr["terminal"])) for tr in split_like_imitation(data)]
    code = ("import json, sys, warnings; warnings.simplefilter('ignore')\n"
            "from imitation.data import serialize\n"
            "t = serialize.load(sys.argv[1])\n"
            "print(json.dumps([[type(x).__name__, x.obs.tolist(), x.acts.tolist(), bool(x.terminal), "
            "x.infos[0]['controllers']] for x in t]))\n")
    try:
        import imitation  # noqa: F401
        out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "t.npz")], capture_output=True,
                             text=True, check=True).stdout
    except ImportError:
        py = os.environ.get("BIBR_IMITATION_PYTHON")
        if not py:
            pytest.skip("imitation is not installed (set BIBR_IMITATION_PYTHON to a python that has it)")
        out = subprocess.run([py, "-c", code, str(tmp_path / "t.npz")], capture_output=True, text=True,
                             check=True).stdout
    got = json.loads(out)
    assert {g[0] for g in got} == {"TrajectoryWithRew"}
    assert [(g[1], g[2], g[3]) for g in got] == want
    assert all(g[4][0] in ("human", "policy", "hold", "arbitrary") for g in got)


def test_dataset_actions_replay_through_the_env(sessions, tmp_path):
    """The datasets' action codes, stepped through bibr_tui.env, give the datasets' observations."""
    pytest.importorskip("pettingzoo")
    from bibr_tui.env import BibrParallelEnv

    export_npz(sessions["pixels"], tmp_path / "e.npz")
    rec = recorded(sessions["pixels"])
    n = 0
    for name in ("e.npz", "e-rollouts.npz"):
        with np.load(tmp_path / name, allow_pickle=True) as data:
            for tr, meta in zip(split_like_imitation(data), json.loads(str(data["episode_metadata"]))):
                game = rec[(meta["session"], meta["game"], meta["round"], meta["kind"], meta["number"])][1]
                env = BibrParallelEnv.from_record(game)
                env.reset()
                got = [env.state().tolist()]
                for a0, a1 in tr["acts"].tolist():
                    env.step({a: c for a, c in (("left", a0), ("right", a1)) if a in env.agents})
                    got.append(env.state().tolist())
                assert got == tr["obs"].tolist()
                n += 1
    assert n > 10


def replay_recovered(dataset_id: str) -> int:
    """Every episode of a Minari dataset stepped through ``recover_environment()``'s env from its map's
    starts with its actions: the same observations, rewards and terminations; returns the episodes."""
    import minari

    ds = minari.load_dataset(dataset_id)
    env = ds.recover_environment()
    assert env.spec.id == "bibr_tui/Bibr-v0"
    assert env.observation_space == ds.observation_space and env.action_space == ds.action_space
    metas = list(ds.storage.get_episode_metadata(range(ds.total_episodes)))
    n = 0
    for ep, meta in zip(ds.iterate_episodes(), metas):
        obs, _ = env.reset(seed=0, options={"map": meta["env_map"]})
        assert obs.tolist() == ep.observations[0].tolist(), meta
        for k, action in enumerate(ep.actions):
            obs, reward, terminated, truncated, _ = env.step(action)
            assert obs.tolist() == ep.observations[k + 1].tolist(), (meta, k)
            assert reward == ep.rewards[k] and terminated == ep.terminations[k], (meta, k)
            # the env's limit is no shorter than the longest episode: it truncates only on the last step of an
            # episode as long as the limit (a demonstration timed out at 60 s), which the dataset truncates too
            assert not truncated or (k == len(ep.actions) - 1 and ep.truncations[k]), (meta, k)
        n += 1
    return n


@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_recover_environment_replays_every_episode_exactly(sessions, motion, tmp_path, monkeypatch):
    """issue 25: the datasets carry their env (bibr_tui/Bibr-v0 with the games' maps and motion model);
    recover_environment() makes it, and it replays the dataset's episodes step by step."""
    pytest.importorskip("minari")
    pytest.importorskip("pettingzoo")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    summary = export_minari(sessions[motion], "bibr/study-v0")
    for part in ("demos", "rollouts"):
        d = summary["datasets"][part]
        assert replay_recovered(d["id"]) == d["episodes"] > 0
    import minari

    spec = minari.load_dataset(summary["datasets"]["demos"]["id"]).env_spec
    assert spec.kwargs["motion"] == motion and set(spec.kwargs["maps"]) == {"pilot", "asymmetric"}


def test_minari_metadata_says_who_made_the_data(sessions, tmp_path, monkeypatch, capsys):
    """algorithm_name and description name human or simulated demonstrators and the methods; the author,
    e-mail and code permalink come from the flags; requirements name what the env needs."""
    pytest.importorskip("minari")
    import minari

    from bibr_tui import __version__
    from bibr_tui.cli import main

    data = tmp_path / "data" / "sessions"
    data.mkdir(parents=True)
    for s in sessions["cells"]:
        (data / f"{s['session_id']}.json").write_text(json.dumps(s))
    assert main(["export", str(tmp_path / "m"), "--data-dir", str(data.parent), "--include-simulated", "--format",
                 "minari", "--name", "sim", "--author", "A. Person", "--author-email", "a@example.org",
                 "--code-permalink", "https://example.org/study"]) == 0
    person = copy.deepcopy(next(s for s in sessions["cells"] if s["condition"] == "joint"))
    person.update(simulated=False, session_id="p-1_20260101T000000Z_000001")
    (data / "only").mkdir()
    (data / "only" / "sessions").mkdir()
    (data / "only" / "sessions" / f"{person['session_id']}.json").write_text(json.dumps(person))
    assert main(["export", str(tmp_path / "m"), "--force", "--data-dir", str(data / "only"), "--format", "minari",
                 "--name", "people"]) == 0
    capsys.readouterr()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "m"))
    sim_demos, sim_roll = minari.load_dataset("sim-demos-v0"), minari.load_dataset("sim-rollouts-v0")
    assert sim_demos.storage.metadata["algorithm_name"] == "simulated demonstrations (BIBR and joint)"
    assert sim_roll.storage.metadata["algorithm_name"] == \
        "Random Forest policies (BIBR and joint) learned from simulated demonstrations"
    assert "simulated participants" in sim_demos.storage.metadata["description"]
    assert (sim_demos.storage.metadata["author"], sim_demos.storage.metadata["author_email"],
            sim_demos.storage.metadata["code_permalink"]) == \
        ({"A. Person"}, {"a@example.org"}, "https://example.org/study")
    assert sim_demos.storage.metadata["requirements"] == [f"bibr-tui=={__version__}", "gymnasium>=1.0,<2",
                                                          "pettingzoo>=1.24,<2"]
    people = minari.load_dataset("people-demos-v0").storage.metadata
    assert people["algorithm_name"] == "human demonstrations (joint)" and people.get("author") is None
    assert minari.load_dataset("people-rollouts-v0").storage.metadata["algorithm_name"] == \
        "Random Forest policies (joint) learned from human demonstrations"


def test_author_flags_belong_to_minari_only(sessions, tmp_path, capsys):
    from bibr_tui.cli import main

    assert main(["export", str(tmp_path / "e"), "--author", "A. Person"]) == 2
    assert "--author apply to --format minari only" in capsys.readouterr().err
