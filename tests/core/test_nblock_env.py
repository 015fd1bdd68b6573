"""The env of three and four blocks (issue 26 item 6): PettingZoo's parallel API test with N agents, the
Gymnasium env's MultiDiscrete([5] * N) and 2N observation, and recorded N-block episodes (made with the
core: tests/nblock_sessions.py) replayed exactly through it."""

from __future__ import annotations

import json
import warnings

import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test

import nblock_sessions as nb
from bibr_tui.env import BibrParallelEnv, recorded_actions
from bibr_tui.errors import BibrError
from bibr_tui.world import spaces

MAPS = [("trio-doorway", "pixels", 3), ("quad-doorway", "pixels", 4), ("quad-doorway", "cells", 4),
        ("trio-cells", "cells", 3)]


@pytest.mark.parametrize("name, motion, n", MAPS)
def test_parallel_api_test_passes_with_n_agents(name, motion, n, capsys):
    env = BibrParallelEnv(name, motion, render_mode="ansi")
    assert env.possible_agents == [f"block_{i}" for i in range(n)] == list(spaces.agents_for(n))
    assert env.observation_space("block_0").shape == (2 * n,)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=1000)
    assert "Passed Parallel API test" in capsys.readouterr().out
    parallel_seed_test(lambda: BibrParallelEnv(name, motion, random_start=True))


def test_the_gymnasium_env_of_four_blocks_has_its_spaces_and_passes_gymnasiums_checker():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("bibr_tui/Bibr-v0", map="quad-doorway", motion="cells")
    inner = env.unwrapped
    assert inner.action_space == gymnasium.spaces.MultiDiscrete([5, 5, 5, 5])
    assert inner.observation_space.shape == (8,)
    assert inner.observation_space.high.tolist() == list(spaces.position_high("cells", 4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # render_fps is not declared: the env draws text, not frames
        check_env(inner, skip_render_check=True)
    obs, _ = env.reset(seed=2)
    assert obs.tolist() == [v for p in nb.world(4, "cells").starts for v in p]
    with pytest.raises(BibrError, match=r"an action is four codes \(block_0, block_1, block_2, block_3\)"):
        env.step([1, 2])
    with pytest.raises(BibrError, match="map 'symmetric' has 2 blocks, this env's spaces 4"):
        env.reset(options={"map": "symmetric"})


@pytest.mark.parametrize("n, motion, k", [(3, "cells", 1), (4, "pixels", 2)])
def test_recorded_n_block_episodes_replay_exactly_through_the_env(tmp_path, n, motion, k):
    game = nb.nblock_game(nb.world(n, motion), group_size=k)
    rec = json.loads(nb.write_session(tmp_path, nb.nblock_session([game])).read_text())
    g = rec["games"][0]
    names = spaces.agents_for(n)
    eps = [e for r in g["rounds"] for e in [*r["demonstrations"], r["rollout"]]]
    ticks = 0
    for e in eps:
        env = BibrParallelEnv.from_record(g, max_cycles=len(e["ticks"]) + 1)
        env.reset(seed=0)
        for t, acts in zip(e["ticks"], recorded_actions(e)):
            assert [list(p) for p in env.positions] == t["positions"]
            assert all(c == 0 for a, c in acts.items() if a not in env.agents)  # a block home has no action
            infos = env.step({a: c for a, c in acts.items() if a in env.agents})[4]
            for i, a in enumerate(names):
                got = (infos[a]["bumped"], infos[a]["blocked"]) if a in infos else (False, False)
                assert got == (t["bumped"][i], t["blocked"][i])
            ticks += 1
        assert [list(p) for p in env.positions] == e["final_positions"]
    assert ticks > 50


def test_n_block_positions_and_the_text_drawing():
    env = BibrParallelEnv("trio-cells", "cells", render_mode="ansi")
    starts = env.world.starts
    env.reset(options={"positions": [list(p) for p in starts]})
    text = env.render()
    for ch in "ABCabc":
        assert ch in text
    assert text.splitlines()[-1].startswith("block_2: ")
    with pytest.raises(BibrError, match=r"options\['positions'\] must be 3 pairs"):
        env.reset(options={"positions": [list(p) for p in starts[:2]]})
    with pytest.raises(BibrError, match="the blocks overlap"):
        env.reset(options={"positions": [list(starts[0]), list(starts[0]), list(starts[2])]})
    env = BibrParallelEnv("quad-doorway", "pixels", random_start=True)
    for seed in range(5):
        env.reset(seed=seed)
        pos = env.positions
        assert len(pos) == 4 and not any(env.world.overlap(pos[i], pos[j]) for i in range(4) for j in range(i))
        assert not any(env.world.done(i, p) for i, p in enumerate(pos))


def test_the_version_3_fixtures_replay_exactly_through_the_env():
    from pathlib import Path

    v3 = Path(__file__).parents[1] / "data" / "v3"
    n_eps = 0
    for path in sorted(v3.glob("*.json")):
        for g in json.loads(path.read_text(encoding="utf-8"))["games"]:
            names = spaces.agents_for(g["n_blocks"])
            for e in (e for r in g["rounds"] for e in [*r["demonstrations"], r["rollout"]] if e is not None):
                env = BibrParallelEnv.from_record(g, max_cycles=len(e["ticks"]) + 1)
                env.reset(seed=0)
                for t, acts in zip(e["ticks"], recorded_actions(e)):
                    assert [list(p) for p in env.positions] == t["positions"]
                    infos = env.step({a: c for a, c in acts.items() if a in env.agents})[4]
                    assert [infos[a]["blocked"] if a in infos else False for a in names] == t["blocked"]
                assert [list(p) for p in env.positions] == e["final_positions"]
                n_eps += 1
    assert n_eps >= 20
