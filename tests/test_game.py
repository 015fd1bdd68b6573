"""Algorithm 1 (BIBR) and the joint baseline, played headless by the scripted demonstrator."""

from __future__ import annotations

import json

import pytest

from bibr_tui.learning.rollout import rollout
from bibr_tui.study.game import Game, GameSettings, demonstrated_agents
from bibr_tui.study.headless import play_game, scripted_demonstration
from bibr_tui.study.records import Session, SessionStore
from bibr_tui.world.episode import Episode, check_replay
from bibr_tui.world.maps import resolve_map, parse_map


def test_bibr_demonstrates_the_left_agent_first_then_alternates():
    assert [demonstrated_agents("bibr", k) for k in range(1, 6)] == [(0,), (1,), (0,), (1,), (0,)]
    assert all(demonstrated_agents("joint", k) == (0, 1) for k in range(1, 6))


def test_bibr_round_1_the_right_agent_holds_round_2_it_is_taught_while_the_left_follows_its_policy():
    w = resolve_map("symmetric")
    g = Game(w, "bibr", label="s", seed=1, index=1)
    assert g.controllers() == ("human", "hold")
    for n in range(5):
        ep = scripted_demonstration(g, seed=n)
        assert ep.status == "complete"
        assert {t.controllers[1] for t in ep.ticks} == {"hold"}
        assert {t.actions[1] for t in ep.ticks} == {None}
        g.add_demonstration(ep)
    g.learn()
    assert g.policies[0] is not None and g.policies[1] is None
    r1 = g.rounds[0].rollout
    assert r1.status == "failure" and r1.to_json(w)["success_rate"] == 0.5, "the untaught agent holds: half a success"
    assert g.controllers() == ("policy", "human")
    ep = scripted_demonstration(g, seed=9)
    left_actions = [t.actions[0] for t in ep.ticks if t.controllers[0] == "policy"]
    assert left_actions and all(a == g.policies[0](t.positions) for a, t in zip(left_actions, ep.ticks))


def test_training_rows_are_the_persons_ticks_of_complete_demonstrations_of_this_round():
    w = resolve_map("asymmetric")
    g = Game(w, "bibr", label="a", seed=2, index=1)
    good = scripted_demonstration(g, seed=0)
    g.add_demonstration(good)
    live = g.new_demonstration()
    live.press("d", 0)
    live.tick(100)
    g.add_demonstration(live.finish("abandoned"))
    X, y = g.training_rows(0)
    assert len(X) == good.metrics.steps[0] == len([t for t in good.ticks if t.actions[0]])
    assert g.training_rows(1) == ([], []), "agent 1 is not demonstrated in round 1"


def test_the_game_ends_after_max_rounds_when_it_never_stops_on_success():
    w = resolve_map("pilot")
    g = Game(w, "joint", label="p", seed=0, index=1,
             settings=GameSettings(demos_per_round=2, max_rounds=3, stop_on_success=False))
    play_game(g, seed=0)
    assert g.status == "rounds_exhausted" and len(g.rounds) == 3
    assert all(r.rollout is not None for r in g.rounds)


def test_aggregation_trains_on_every_round_the_agent_was_demonstrated():
    w = resolve_map("pilot")
    g = Game(w, "joint", label="p", seed=0, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=2, stop_on_success=False, aggregate_rounds=True))
    play_game(g, seed=0)
    rows = [r.training[0].rows for r in g.rounds]
    assert rows[1] == 2 * rows[0]


def test_forest_seeds_derive_from_the_session_seed_and_are_recorded():
    w = resolve_map("pilot")
    a = play_game(Game(w, "joint", label="p", seed=7, index=1), seed=7)
    b = play_game(Game(w, "joint", label="p", seed=7, index=1), seed=7)
    c = Game(w, "joint", label="p", seed=8, index=1)
    assert a.to_json() == b.to_json()
    assert a.rounds[0].training[0].random_state == a.forest_seed(1, 0) != c.forest_seed(1, 0)


def save(session, store) -> dict:
    path = store.save(session)
    return json.loads(path.read_text())


@pytest.mark.parametrize("map_name", ["symmetric", "asymmetric"])
@pytest.mark.parametrize("method", ["joint", "bibr"])
def test_a_headless_game_succeeds_within_5_rounds_with_a_valid_session_file(
        map_name, method, data_dir, session_validator):
    w = resolve_map(map_name)
    store = SessionStore(data_dir)
    session = Session(session_id=f"sim-1_{map_name}_{method}", participant_id="sim-1", protocol="test",
                      condition=method, seed=11, simulated=True,
                      settings={"tick_ms": 100, "demos_per_round": 5, "max_rounds": 5, "n_estimators": 10})
    game = Game(w, method, label=map_name, seed=11, index=1)
    session.games.append(game)
    saves = []
    play_game(game, seed=11, on_change=lambda: saves.append(save(session, store)))
    assert game.status == "succeeded" and len(game.rounds) <= 5
    n_demos = sum(len(r.demonstrations) for r in game.rounds)
    assert len(saves) == n_demos + len(game.rounds), "saved after every demonstration and every rollout"
    record = saves[-1]
    session_validator.validate(record)
    # Replaying every recorded episode from the file reproduces its positions and metrics.
    g = record["games"][0]
    rw = parse_map(f"name: {g['map']}\n\n" + "\n".join(g["map_rows"]) + "\n")
    assert rw.sha256 == w.sha256 == g["map_sha256"]
    for rnd in g["rounds"]:
        for ep in [*rnd["demonstrations"], rnd["rollout"]]:
            assert check_replay(rw, Episode.from_json(ep)) == []


def test_the_rollout_in_the_file_is_what_the_stored_policies_do():
    w = resolve_map("symmetric")
    g = play_game(Game(w, "bibr", label="s", seed=4, index=1), seed=4)
    again = rollout(w, tuple(g.policies))
    assert again.to_json(w) == g.rounds[-1].rollout.to_json(w)
