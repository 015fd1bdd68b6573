"""The scripted demonstrator and the simulated participants for 3 and 4 blocks (issue 26 item 4): the taught
group's best response against the other blocks' predicted paths (learning/demonstrator.py's
GroupDemonstrator)."""

from __future__ import annotations

import pytest

from bibr_tui.learning.demonstrator import GroupDemonstrator, PixelDemonstrator, ScriptedDemonstrator
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import NoiseModel, noisy_demonstration, play_game, scripted_demonstration
from bibr_tui.study.participant import Person, person_demonstration
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world


def _game(name: str, motion: str = "pixels", *, k: int = 1, rounds: int = 6) -> Game:
    w = make_world(resolve_map(name), motion)
    return Game(w, "ibr", label="n", seed=3, index=1,
                settings=GameSettings(group_size=k, motion=motion, max_rounds=rounds, stop_on_success=False))


def test_a_world_of_three_or_four_blocks_gets_the_group_demonstrator():
    for name, n in (("trio-doorway", 3), ("quad-doorway", 4), ("symmetric", 2)):
        g = _game(name) if n > 2 else Game(make_world(resolve_map(name), "pixels"), "bibr", label="s", seed=3, index=1)
        live = g.new_demonstration()
        demo = ScriptedDemonstrator(g.world, live.demonstrated, live.policies, seed=1)
        assert isinstance(demo, GroupDemonstrator) == (n > 2)
        assert isinstance(demo, PixelDemonstrator)
        assert len(demo.intents(live.positions, tuple(live.headings))) == n


@pytest.mark.parametrize("name, motion, n", [
    ("trio-doorway", "pixels", 3),
    # slow (10 CPU s, 8 rounds of 5 demonstrations and their forests): the same rule as trio-doorway's case
    # on four blocks; a four-block game is played through in the README's line by
    # test_simulate_runs_the_multilateral_protocol and test_noisy_participants_of_both_models_finish_…
    pytest.param("quad-doorway", "pixels", 4, marks=pytest.mark.slow),
    ("trio-cells", "cells", 3)])
def test_one_block_at_a_time_every_demonstration_of_the_first_sweeps_reaches_home(name, motion, n):
    """k = 1: each round's block is driven home around the others (holding while untaught, then on their
    learned policies), every demonstration of two sweeps complete, and the first sweep's rollouts bring
    one more block home a round (all home after it). (The second sweep may lose ground: on quad-doorway
    with this seed its rollouts bring 0, 1, 1, 2 blocks home: a retrained policy meets joint states its
    demonstrations never had.)"""
    g = play_game(_game(name, motion, rounds=2 * n), 7)
    assert [r.demonstrated_agents for r in g.rounds] == [(i,) for i in range(n)] * 2
    for r in g.rounds:
        assert [e.status for e in r.demonstrations] == ["complete"] * 5
        for e in r.demonstrations:
            assert all(g.world.done(i, e.final_positions[i]) for i in r.demonstrated_agents)
    home = [sum(r.rollout.success_flags(g.world)) for r in g.rounds]
    assert home[:n] == list(range(1, n + 1))


@pytest.mark.parametrize("name", ["trio-doorway", "quad-doorway"])
def test_two_blocks_at_a_time_the_first_round_s_demonstrations_reach_home(name):
    """k = 2 (two hands): the first round's pair is driven home together, each of its five demonstrations
    complete with both taught blocks home and no collision between them."""
    g = _game(name, k=2, rounds=1)
    for s in range(5):
        ep = scripted_demonstration(g, s)
        assert ep.status == "complete"
        assert all(g.world.done(i, ep.final_positions[i]) for i in (0, 1))
        g.add_demonstration(ep)
    assert g.current_round.demonstrated_agents == (0, 1)


def test_the_demonstrator_is_deterministic_for_a_seed():
    a = scripted_demonstration(_game("quad-doorway"), 4)
    b = scripted_demonstration(_game("quad-doorway"), 4)
    assert a.ticks == b.ticks and a.status == "complete"


@pytest.mark.parametrize("k", [1, 2])
def test_noisy_participants_of_both_models_finish_a_four_block_demonstration(k):
    """The participant models on 4 blocks: model 2's attention over the taught group (divided between
    two blocks with k = 2, like joint play's two hands), model 1's bimanual cost between the group's two
    hands; their demonstrations complete, with keys pressed for the taught blocks only."""
    for demonstrate in (lambda g, s: person_demonstration(g, s, Person(), n=1),
                        lambda g, s: noisy_demonstration(g, s, NoiseModel())):
        g = _game("quad-doorway", k=k, rounds=1)
        ep = demonstrate(g, 2)
        taught = g.current_round.demonstrated_agents
        assert ep.status == "complete"
        assert all(g.world.done(i, ep.final_positions[i]) for i in taught)
        applied = [e for e in ep.keys if e["outcome"] == "applied"]
        assert applied and len(ep.ticks) > 100
        for t in ep.ticks:
            assert all(t.controllers[j] != "human" for j in range(4) if j not in taught)


def test_simulate_runs_the_multilateral_protocol(tmp_path):
    """``simulate --protocol multilateral``: a simulated participant plays the practice, the 3-block and
    the 4-block game, taught by groups, into a session file that reads back."""
    import json

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.simulate import simulate

    [path] = simulate(load_protocol("multilateral"), SessionStore(tmp_path), participants=1, seed=1,
                      noise=NoiseModel())
    rec = json.loads(open(path, encoding="utf-8").read())
    assert rec["simulated"] is True and rec["condition"] in ("ibr-k1", "ibr-k2")
    blocks = sorted(len(g["rounds"][0]["demonstrations"][0]["start_positions"]) for g in rec["games"])
    assert blocks == [2, 3, 4]
    for g in rec["games"]:
        assert g["method"] == "ibr"
        assert any(e["status"] == "complete" for r in g["rounds"] for e in r["demonstrations"])
