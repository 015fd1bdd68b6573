"""bibr_tui.env: the PettingZoo ParallelEnv of the game (docs/datasets.md).

Recorded episodes (simulated sessions of both motion models and both methods, and the version-1
fixtures) replayed through the env reproduce their positions, bumps and collisions tick by tick."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test

import builders
from bibr_tui.env import BibrParallelEnv, recorded_actions
from bibr_tui.errors import BibrError
from bibr_tui.learning.rollout import horizon_for
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

V1 = Path(__file__).parents[1] / "data" / "v1"



def simulated_sessions(root: Path, motion: str) -> list[dict]:
    return builders.simulated_sessions(root, motion, seed=11)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("env-sessions")
    return {m: simulated_sessions(root, m) for m in ("pixels", "cells")}


def key_presses(episode: dict) -> list[dict[str, int]]:
    """The recorded actions as key presses: a code when a block's heading changes, else 0 (no key)."""
    last = {"left": 0, "right": 0}
    out = []
    for acts in recorded_actions(episode):
        out.append({a: (c if c != last[a] else 0) for a, c in acts.items()})
        last.update({a: c for a, c in acts.items() if c})
    return out


def replay_through_env(game: dict, episode: dict, *, presses_only: bool = False) -> dict[str, int]:
    """Step a fresh env with the episode's recorded actions (or only its heading changes, which
    the env's latching must turn into the same moves); count what matches the record."""
    env = BibrParallelEnv.from_record(game, max_cycles=len(episode["ticks"]) + 1)
    env.reset(seed=0)
    assert env.positions == tuple(map(tuple, episode["start_positions"]))
    counts = {"ticks": 0, "positions": 0, "bumped_blocked": 0}
    actions = key_presses(episode) if presses_only else recorded_actions(episode)
    for t, acts in zip(episode["ticks"], actions):
        assert [list(p) for p in env.positions] == t["positions"]
        counts["positions"] += 1
        live = {a: c for a, c in acts.items() if a in env.agents}
        # a block without a live agent is home: it has no action (the record's is null)
        assert all(c == 0 for a, c in acts.items() if a not in env.agents)
        infos = env.step(live)[4]
        for i, a in enumerate(("left", "right")):
            if a in infos:
                assert infos[a]["bumped"] == t["bumped"][i] and infos[a]["blocked"] == t["blocked"][i]
            else:
                assert not t["bumped"][i] and not t["blocked"][i]
        counts["bumped_blocked"] += 1
        counts["ticks"] += 1
    assert [list(p) for p in env.positions] == episode["final_positions"]
    home = [env.world.done(i, env.positions[i]) for i in (0, 1)]
    assert env.agents == [a for i, a in enumerate(("left", "right")) if not home[i]]
    return counts


def episodes_of(session: dict):
    for g in session["games"]:
        for r in g["rounds"]:
            for e in r["demonstrations"]:
                yield g, e
            if r["rollout"] is not None:
                yield g, r["rollout"]


@pytest.mark.parametrize("presses_only", [False, True], ids=["headings", "key-presses"])
@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_recorded_episodes_replay_exactly_through_the_env(sessions, motion, presses_only):
    n_eps = n_ticks = 0
    kinds = set()
    for s in sessions[motion]:
        for g, e in episodes_of(s):
            assert (g["motion"]["motion"]) == motion
            c = replay_through_env(g, e, presses_only=presses_only)
            assert c["positions"] == c["ticks"] == len(e["ticks"])
            n_eps += 1
            n_ticks += c["ticks"]
            kinds.add((g["method"], e["kind"], e.get("end_reason") or e["status"]))
    # both methods, demonstrations and rollouts, successes and loops were replayed
    assert {k[0] for k in kinds} == {"bibr", "joint"}
    assert {k[1] for k in kinds} == {"demonstration", "rollout"}
    assert n_eps >= 12 and n_ticks > (3000 if motion == "pixels" else 200)
    print(f"{motion} ({'key presses' if presses_only else 'headings'}): {n_eps} episodes, {n_ticks} ticks "
          "replayed, all equal")


@pytest.mark.parametrize("name", sorted(p.name for p in V1.glob("*.json")))
def test_version_1_fixtures_replay_exactly_in_the_cells_model(name):
    s = json.loads((V1 / name).read_text())
    assert s["schema_version"] == 1
    n = 0
    for g, e in episodes_of(s):
        env = BibrParallelEnv.from_record(g)
        assert env.motion == "cells"
        for presses_only in (False, True):
            c = replay_through_env(g, e, presses_only=presses_only)
            assert c["positions"] == len(e["ticks"])
        n += 1
    assert n > 0


@pytest.mark.parametrize("motion", ["pixels", "cells"])
def test_parallel_api_test_passes(motion, capsys):
    env = BibrParallelEnv("symmetric", motion, render_mode="ansi")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=3000)
    assert "Passed Parallel API test" in capsys.readouterr().out
    parallel_seed_test(lambda: BibrParallelEnv("asymmetric", motion, random_start=True))


def test_a_key_latches_its_heading_and_the_block_bumps_at_the_edge():
    env = BibrParallelEnv("symmetric", "pixels")
    env.reset()
    assert env.positions[0] == (6, 6)
    _, rew, _, _, infos = env.step({"left": 1, "right": 0})  # up, once
    assert env.positions[0] == (6, 4) and infos["left"]["heading"] == "up" and rew["left"] == -1.0
    seen = []
    for _ in range(4):  # no key: the heading stays latched
        _, _, _, _, infos = env.step({"left": 0, "right": 0})
        seen.append((env.positions[0], infos["left"]["bumped"]))
    assert seen == [((6, 2), False), ((6, 0), False), ((6, 0), True), ((6, 0), True)]
    assert env.positions[1] == (276, 6)  # no key yet: the right block stays still
    env.step({"left": 4})  # right; a missing agent's action is 0 (no key)
    assert env.positions[0] == (8, 0) and env.headings == ["right", None]


def test_the_blocks_collide_and_a_home_block_leaves_the_agents_but_stays_in_the_way():
    env = BibrParallelEnv("symmetric", "cells")
    # symmetric: row 3 is open from wall to wall; put the blocks side by side there
    env.reset(options={"positions": [[3, 4], [3, 5]]})
    _, _, _, _, infos = env.step({"left": 4, "right": 3})  # swap: both refused
    assert infos["left"]["blocked"] and infos["right"]["blocked"] and env.positions == ((3, 4), (3, 5))
    w = env.world
    goal = w.map.goals[0]
    near = next(p for p in ((goal[0] - 1, goal[1]), (goal[0] + 1, goal[1]), (goal[0], goal[1] - 1),
                            (goal[0], goal[1] + 1)) if w.fits(p))
    heading = {(-1, 0): 2, (1, 0): 1, (0, -1): 4, (0, 1): 3}[(near[0] - goal[0], near[1] - goal[1])]
    env.reset(options={"positions": [list(near), [3, 5]]})
    _, _, term, trunc, _ = env.step({"left": heading, "right": 0})
    assert term == {"left": True, "right": False} and trunc == {"left": False, "right": False}
    assert env.agents == ["right"] and env.positions[0] == goal


def test_truncation_at_the_rollout_horizon_by_default():
    env = BibrParallelEnv("symmetric")
    assert env.max_cycles == horizon_for(make_world(resolve_map("symmetric"), "pixels")) == 1560
    env = BibrParallelEnv("pilot", "cells", max_cycles=3)
    env.reset()
    for k in range(3):
        _, _, term, trunc, _ = env.step({"left": 0, "right": 0})
    assert trunc == {"left": True, "right": True} and term == {"left": False, "right": False}
    assert env.agents == []
    with pytest.raises(BibrError, match="call reset"):
        env.step({})


def test_seeded_reset_and_random_starts():
    env = BibrParallelEnv("asymmetric", random_start=True)
    a = env.reset(seed=3)[0]["left"].tolist()
    b = env.reset(seed=3)[0]["left"].tolist()
    c = env.reset(seed=4)[0]["left"].tolist()
    assert a == b != c
    for seed in range(20):
        env.reset(seed=seed)
        p0, p1 = env.positions
        assert env.world.fits(p0) and env.world.fits(p1) and not env.world.overlap(p0, p1)
        assert env.agents == ["left", "right"]
        assert env.observation_space("left").contains(env.state())
    env.reset(seed=5)
    s1 = [env.action_space("left").sample() for _ in range(5)]
    env.reset(seed=5)
    assert s1 == [env.action_space("left").sample() for _ in range(5)]


def test_render_ansi_and_map_files(tmp_path):
    f = tmp_path / "tiny.txt"
    f.write_text("name: tiny\n\n#####\n#A.b#\n#B.a#\n#####\n")
    env = BibrParallelEnv(str(f), "cells", render_mode="ansi")
    env.reset()
    assert env.render().splitlines()[:4] == ["#####", "#A.b#", "#B.a#", "#####"]
    env.step({"left": 4, "right": 4})
    text = env.render()
    assert text.splitlines()[1:3] == ["#.Ab#", "#.Ba#"] and "tick 1/" in text
    assert "left: [1, 2] heading right" in text


@pytest.mark.parametrize("call, message", [
    (lambda: BibrParallelEnv("no-such-map"), "no bundled map or file named"),
    (lambda: BibrParallelEnv("symmetric", "hexes"), "unknown motion model"),
    (lambda: BibrParallelEnv("symmetric-large", "pixels"), "cells model"),
    (lambda: BibrParallelEnv("symmetric", render_mode="rgb_array"), "render_mode"),
])
def test_bad_arguments_are_one_line_errors(call, message):
    with pytest.raises(BibrError, match=message) as exc:
        call()
    assert "\n" not in str(exc.value)


def test_bad_actions_and_positions_are_refused():
    env = BibrParallelEnv("symmetric", "pixels")
    env.reset()
    for bad in ({"left": 5}, {"left": -1}, {"left": "up"}, {"middle": 1}):
        with pytest.raises(BibrError):
            env.step(bad)
    for pos in ([[-2, 6], [276, 6]], [[120, 6], [276, 6]], [[7, 6], [276, 6]], [[6, 6], [12, 6]], "here"):
        with pytest.raises(BibrError):
            env.reset(options={"positions": pos})


def test_a_missing_extra_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "pettingzoo", None)
    monkeypatch.delitem(sys.modules, "bibr_tui.env", raising=False)
    with pytest.raises(BibrError, match=r"pip install 'bibr-tui\[env\]'"):
        importlib.import_module("bibr_tui.env")


def test_the_env_imports_no_textual():
    code = "import sys, bibr_tui.env; print(sorted(m for m in sys.modules if m.split('.')[0] in ('textual', 'bibr_tui') and (m.startswith('textual') or m.startswith('bibr_tui.ui'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_env_and_the_datasets_share_one_definition_of_actions_and_observations():
    """world/spaces.py holds the action codes and the observation bounds; the env takes them from
    there, not from the export (Minigrid keeps its actions in its core)."""
    code = "import sys, bibr_tui.env; print(sorted(m for m in sys.modules if m.startswith('bibr_tui.export')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    from bibr_tui import env
    from bibr_tui.export import datasets
    from bibr_tui.world import spaces

    assert env.ACTION_NAMES is spaces.ACTION_NAMES == (None, "up", "down", "left", "right")
    assert datasets.position_high is env.position_high is spaces.position_high
    assert spaces.encode_actions([None, "up"]) == [0, 1] and spaces.N_ACTIONS == 5
    with pytest.raises(BibrError, match="unknown recorded action 'jump'"):
        spaces.encode_actions(["jump", None])


def test_the_gymnasium_env_is_registered_and_passes_gymnasiums_checker():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    from bibr_tui.env import ENV_ID, BibrEnv

    env = gymnasium.make(ENV_ID, map="asymmetric", motion="cells")
    assert isinstance(env.unwrapped, BibrEnv) and env.spec.kwargs == {"map": "asymmetric", "motion": "cells"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # render_fps is not declared: the env draws text, not frames
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    world = make_world(resolve_map("asymmetric"), "cells")
    assert obs.tolist() == [*world.starts[0], *world.starts[1]]
    obs, reward, terminated, truncated, info = env.step([4, 0])  # left block right; the right one has no heading
    assert reward == -2.0 and not terminated and not truncated
    assert obs.tolist()[2:] == list(world.starts[1]) and info["agents"]["left"]["heading"] == "right"


def test_the_gymnasium_env_takes_recorded_grids_and_picks_a_map_at_reset():
    from bibr_tui.env import BibrEnv

    rows = ["#######", "#A...a#", "#B...b#", "#######"]
    env = BibrEnv(rows, "cells", maps={"lanes": rows, "other": ["######", "#A..a#", "#B..b#", "######"]})
    obs, _ = env.reset()
    assert obs.tolist() == [1, 1, 2, 1]
    steps, terminated = 0, False
    while not terminated:
        obs, reward, terminated, truncated, _ = env.step([4, 4])
        steps += 1
    assert steps == 4 and obs.tolist() == [1, 5, 2, 5] and reward == -2.0
    obs, _ = env.reset(options={"map": "other"})
    for _ in range(3):
        obs, reward, terminated, truncated, _ = env.step([4, 4])
    assert terminated and obs.tolist() == [1, 4, 2, 4]
    with pytest.raises(BibrError, match="two codes"):
        env.step([1, 2, 3])
