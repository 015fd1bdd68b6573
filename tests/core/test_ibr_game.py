"""Teaching by groups (``ibr``, issue 26 item 2): the rounds' groups, the keys, and whole games of 3-4
blocks played with hand-made best responses (a breadth-first search of the taught group's headings
against the others' policies), recorded and rebuilt."""

from __future__ import annotations

import json

import pytest

from bibr_tui.errors import ResumeError
from bibr_tui.study.game import (
    Game,
    GameSettings,
    block_sequence,
    check_method,
    demonstrated_agents,
    ibr_group,
    sweep_rounds,
)
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from ibr_builders import cells_game, demonstrate_best, play

# --- the rounds' groups -------------------------------------------------------------------------------


def test_round_robin_groups_go_through_the_blocks_cyclically():
    seq3, seq4 = (0, 1, 2), (0, 1, 2, 3)
    assert [ibr_group(seq3, 1, r) for r in range(1, 5)] == [(0,), (1,), (2,), (0,)]
    assert [ibr_group(seq4, 2, r) for r in range(1, 5)] == [(0, 1), (2, 3), (0, 1), (2, 3)]
    assert [ibr_group(seq3, 2, r) for r in range(1, 5)] == [(0, 1), (0, 2), (1, 2), (0, 1)]
    assert ibr_group((2, 0, 3, 1), 2, 2) == (1, 3), "a group is the sequence's next blocks, listed ascending"
    assert demonstrated_agents("ibr", 2, sequence=seq4, group_size=2) == (2, 3)
    assert demonstrated_agents("bibr", 2) == (1,) and demonstrated_agents("joint", 3) == (0, 1)
    assert [sweep_rounds(4, 1), sweep_rounds(4, 2), sweep_rounds(3, 2), sweep_rounds(3, 1)] == [4, 2, 2, 3]
    with pytest.raises(ValueError, match="a group of 3"):
        ibr_group(seq4, 3, 1)


def test_a_random_order_is_a_permutation_per_participant_from_the_seed():
    s = GameSettings(group_order="random")
    orders = {block_sequence(s, seed, 4, 1) for seed in range(40)}
    assert all(sorted(o) == [0, 1, 2, 3] for o in orders) and len(orders) > 10
    assert block_sequence(s, 7, 4, 1) == block_sequence(s, 7, 4, 1)
    assert block_sequence(GameSettings(), 7, 4, 1) == (0, 1, 2, 3)
    g = cells_game("quad-doorway", k=1, order="random", seed=7)
    assert g.sequence == block_sequence(s, 7, 4, 1) and g.current_round.demonstrated_agents == (g.sequence[0],)
    assert g.first == g.sequence[0]


def test_a_random_order_is_drawn_per_game_of_a_participant():
    """Two games of one participant (one session seed, game indexes 2 and 3) draw their orders apart:
    random.Random(derive(seed, "ibr-order", index, N)).shuffle of 0 … N−1 (docs/multilateral.md)."""
    import random

    from bibr_tui.study.seeds import derive

    s = GameSettings(group_order="random")
    for seed in range(20):
        expected = list(range(4))
        random.Random(derive(seed, "ibr-order", 3, 4)).shuffle(expected)
        assert block_sequence(s, seed, 4, 3) == tuple(expected)
    differ = [seed for seed in range(20) if block_sequence(s, seed, 4, 2) != block_sequence(s, seed, 4, 3)]
    assert len(differ) >= 15, "two games of a participant got the same order (the game index is ignored)"
    world = make_world(resolve_map("quad-doorway"), "cells")
    second, third = (Game(world, "ibr", label="g", seed=11, index=i, settings=s) for i in (2, 3))
    assert second.sequence == block_sequence(s, 11, 4, 2) and third.sequence == block_sequence(s, 11, 4, 3)
    assert second.sequence != third.sequence


def test_methods_that_cannot_be_played_are_refused_in_words():
    trio = resolve_map("trio-doorway")
    for method in ("bibr", "joint"):
        with pytest.raises(ValueError, match=f"method {method} is for maps of 2 blocks, not 3"):
            Game(trio, method, label="t", seed=1, index=1)
    with pytest.raises(ValueError, match="group_size must be 1 or 2"):
        GameSettings(group_size=3)
    with pytest.raises(ValueError, match="unknown group_order"):
        GameSettings(group_order="alphabetical")
    with pytest.raises(ValueError, match="more than the map's 1 blocks"):
        check_method("ibr", 1, 2)
    check_method("ibr", 2, 2)  # ibr on two blocks is allowed (k = 1 is BIBR's rule from block 0)
    with pytest.raises(ValueError, match="unknown method"):
        check_method("sideways", 2)


# --- the keys -----------------------------------------------------------------------------------------


def test_the_taught_group_takes_the_left_hand_then_the_right():
    g = cells_game("quad-doorway", k=2)
    live = g.new_demonstration()
    assert live.demonstrated == (0, 1) and g.controllers() == ("human", "human", "hold", "hold")
    assert live.press("w", 0) == "applied" and live.press("left", 10) == "applied"
    assert live.headings == ["up", "left", None, None]
    assert g.binding(2).resolve("w") == (2, "up") and g.binding(2).resolve("down") == (3, "down")
    with pytest.raises(KeyError):
        live.press("x", 20)


def test_with_one_block_taught_the_right_hand_steers_nothing():
    g = cells_game("trio-cells", k=1)
    live = g.new_demonstration()
    assert live.press("up", 0) == "not_taught" and not live.started, "an unbound hand does not start the clock"
    assert live.press("d", 5) == "applied" and live.headings == ["right", None, None]
    assert [k["outcome"] for k in live.recorder.keys] == ["not_taught", "applied"]
    assert [k["key"] for k in live.recorder.keys] == ["up", "d"]
    live.set_heading(0, "down", 10)
    assert live.recorder.keys[-1]["key"] == "s"


def test_two_blocks_keep_block_i_on_hand_i():
    g = Game(resolve_map("symmetric"), "bibr", label="s", seed=1, index=1, settings=GameSettings(bibr_first="right"))
    live = g.new_demonstration()
    assert live.demonstrated == (1,)
    assert live.press("w", 0) == "not_taught" and live.press("up", 1) == "applied"
    assert live.headings == [None, "up"]


# --- whole games --------------------------------------------------------------------------------------


def test_a_round_teaches_its_group_against_the_others_policies_and_trains_only_the_group():
    g = cells_game("trio-cells", k=1)
    ep = demonstrate_best(g)
    assert {t.controllers[1] for t in ep.ticks} == {"hold"} and {t.actions[2] for t in ep.ticks} == {None}
    demonstrate_best(g)
    result = g.learn()
    assert [t.agent for t in result.training] == [0] and g.policies[1] is None and g.policies[2] is None
    assert [t.controllers for t in result.rollout.ticks][0] == ("policy", "hold", "hold")
    assert g.current_round.demonstrated_agents == (1,) and g.controllers() == ("policy", "human", "hold")
    ep = demonstrate_best(g)
    policy_ticks = [t for t in ep.ticks if t.controllers[0] == "policy"]
    assert policy_ticks and all(t.actions[0] == g.policies[0](t.positions) for t in policy_ticks)


def test_a_whole_game_of_three_blocks_records_its_groups_and_is_rebuilt_from_its_record():
    g = cells_game("trio-cells", k=1)
    play(g)
    assert [r.demonstrated_agents for r in g.rounds][:3] == [(0,), (1,), (2,)]
    assert all(r.rollout is not None for r in g.rounds)
    rec = json.loads(g.to_json_text())
    assert rec == g.to_json()
    assert (rec["method"], rec["group_size"], rec["group_order"], rec["block_sequence"]) == \
        ("ibr", 1, "round-robin", [0, 1, 2])
    assert all(len(t["positions"]) == 3 for r in rec["rounds"] for t in r["rollout"]["ticks"][:1])
    again = Game.from_record(g.world, rec, seed=g.seed, index=1, settings=g.settings)
    assert again.to_json() == rec and again.status == g.status
    with pytest.raises(ResumeError, match="group_size"):
        Game.from_record(g.world, rec, seed=g.seed, index=1, settings=GameSettings(**{**g.settings.__dict__,
                                                                                        "group_size": 2}))
    with pytest.raises(ResumeError, match="block sequence"):
        Game.from_record(g.world, {**rec, "block_sequence": [2, 1, 0]}, seed=g.seed, index=1, settings=g.settings)


def test_a_game_of_four_blocks_in_pairs():
    g = cells_game("quad-doorway", k=2, max_rounds=1)
    play(g)
    assert [r.demonstrated_agents for r in g.rounds] == [(0, 1)] and g.status == "rounds_exhausted"
    assert g.binding(2).resolve("a") == (2, "left") and g.taught(2) == (2, 3)
    first = g.rounds[0]
    assert [t.agent for t in first.training] == [0, 1]
    assert first.rollout.ticks[0].controllers == ("policy", "policy", "hold", "hold")
    assert g.sweep_rounds == 2


def test_two_block_records_have_no_group_keys():
    g = Game(resolve_map("symmetric"), "bibr", label="s", seed=1, index=1)
    assert list(g.to_json()) == ["label", "map", "map_sha256", "map_rows", "motion", "method", "first_agent",
                                 "untrained", "bump_count", "horizon_rule", "features", "practice", "status",
                                 "rounds"]


def test_a_session_taught_by_groups_is_resumed_where_it_stopped(tmp_path):
    """A session of schema version 3 (games of 3-4 blocks) resumes: its game retrained from its record."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import GameSpec, Protocol
    from bibr_tui.study.run import StudyRun

    settings = GameSettings(motion="cells", demos_per_round=2, max_rounds=4)
    p = Protocol("groups", (GameSpec("trio", "trio-cells", "participant", settings=settings),), survey=False,
                 conditions=("ibr-k1", "ibr-k2"))
    run = StudyRun.new(p, SessionStore(tmp_path), seed=5, simulated=True, condition="ibr-k2")
    g = run.next_game()
    demonstrate_best(g)
    demonstrate_best(g)
    g.learn()
    demonstrate_best(g)
    run.save()
    run.close()
    assert json.loads(run.path.read_text())["schema_version"] == 3
    again = StudyRun.resume(SessionStore(tmp_path), run.session.session_id, p)
    game = again.games[0]
    assert game.to_json() == g.to_json() and game.current_round.demonstrated_agents == (0, 2)
    assert game.settings.group_size == 2 and game.demonstrations_needed == 1
    again.close()
