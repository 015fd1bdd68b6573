"""Algorithm 1 (BIBR) and the joint baseline, played headless by the scripted demonstrator."""

from __future__ import annotations

import json

import pytest

from bibr_tui.learning.rollout import rollout
from bibr_tui.records.store import Session, SessionStore
from bibr_tui.study.game import GAME_STATUSES, ArbitraryPolicy, Game, GameSettings, ResumeError, demonstrated_agents
from bibr_tui.study.headless import play_game, scripted_demonstration
from bibr_tui.world.episode import Episode, check_replay
from bibr_tui.world.maps import parse_map, resolve_map
from bibr_tui.world.motion import make_world
from builders import LANES, demonstrate, world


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
    # docs/model.md: random_state of agent i in round k of game g is the first four bytes of
    # SHA-256 of "seed:forest:g:k:i", masked to 31 bits
    import hashlib

    def documented(seed, g, k, i):
        return int.from_bytes(hashlib.sha256(f"{seed}:forest:{g}:{k}:{i}".encode()).digest()[:4], "big") & 0x7FFF_FFFF

    for rnd in a.rounds:
        assert [t.random_state for t in rnd.training] == [documented(7, 1, rnd.index, t.agent) for t in rnd.training]
    assert a.rounds[0].training[0].random_state != c.forest_seed(1, 0) == documented(8, 1, 1, 0)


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
    again = rollout(w, tuple(g.policies), tick_ms=g.tick_ms)
    assert again.to_json(w) == g.rounds[-1].rollout.to_json(w)


# --- resume: a recorded game rebuilt from its record (Game.from_record) -------------------------------

SMALL = GameSettings(demos_per_round=1, max_rounds=3, stop_on_success=False)


def lanes_game(method="bibr", motion="cells"):
    """Two rounds learned and one demonstration of round 3 given (cells: 4 ticks per run)."""
    w = make_world(LANES, motion)
    g = Game(w, method, label="lanes", seed=5, index=1, settings=SMALL)
    for _ in range(2):
        demonstrate(g, t_ms=lambda k: 100.0 * k)
        g.learn()
    return w, g


@pytest.mark.parametrize("motion", ["cells", "pixels"])
@pytest.mark.parametrize("method", ["bibr", "joint"])
def test_from_record_rebuilds_the_game_and_its_policies(method, motion):
    w, g = lanes_game(method, motion)
    rec = json.loads(json.dumps(g.to_json()))
    assert json.loads(g.to_json_text()) == g.to_json(), "the cached text is the record"
    back = Game.from_record(w, rec, seed=5, index=1, settings=SMALL)
    assert back.to_json() == g.to_json()
    assert back.status == "in_progress" and back.current_round.index == 3
    assert back.controllers() == g.controllers()
    assert back.settings == SMALL and back.demonstrations_needed == g.demonstrations_needed == 1
    assert (back.label, back.method, back.practice, back.seed, back.index) == ("lanes", method, False, 5, 1)
    states = [(a, b) for a in w.all_positions()[::7] for b in w.all_positions()[::5] if not w.overlap(a, b)]
    for old, new in zip(g.policies, back.policies):
        assert old is not None and new is not None
        assert old.predict_many(states) == new.predict_many(states)


def test_from_record_refuses_a_record_it_cannot_rebuild_exactly():
    w, g = lanes_game()
    good = g.to_json()

    def tampered(change):
        rec = json.loads(json.dumps(good))
        change(rec)
        return rec

    def refuse(rec, match, world=w):
        with pytest.raises(ResumeError, match=match):
            Game.from_record(world, rec, seed=5, index=1, settings=SMALL)

    refuse(tampered(lambda r: r["motion"].update(motion="pixels")), "played in the pixels motion model, not cells")
    refuse(good, "played in the cells motion model, not pixels", world=make_world(LANES, "pixels"))
    refuse(tampered(lambda r: r.update(map_sha256="0" * 64)), "another version of map 'lanes'")
    refuse(tampered(lambda r: r["rounds"][1].update(demonstrated_agents=[0])), "round 2 of 'lanes' names the wrong")
    refuse(tampered(lambda r: r["rounds"][0]["training"][0].update(rows=3)), "round 1 of 'lanes': retraining does not")
    refuse(tampered(lambda r: r["rounds"][0]["training"][0].update(random_state=1)), "retraining does not match")

    def other_rollout(r):
        r["rounds"][1]["rollout"]["ticks"][0]["actions"][1] = "up"
    refuse(tampered(other_rollout), "round 2 of 'lanes': the retrained policies roll out differently")
    refuse(tampered(lambda r: r.update(status="paused")), "unknown game status 'paused'")
    refuse(tampered(lambda r: r["rounds"][0].pop("training")), "round 1 of 'lanes': retraining does not match")
    practice = tampered(lambda r: r.update(practice=True))
    assert Game.from_record(w, practice, seed=5, index=1, settings=SMALL).practice is True
    # a version-1 record has no motion: the cells model
    v1 = tampered(lambda r: r.pop("motion"))
    assert Game.from_record(w, v1, seed=5, index=1, settings=SMALL).to_json()["motion"]["motion"] == "cells"
    for status in GAME_STATUSES:
        assert Game.from_record(w, tampered(lambda r: r.update(status=status)), seed=5, index=1,
                                settings=SMALL).status == status


def test_abandon_ends_a_game_in_progress_only():
    _, g = lanes_game()
    g.abandon()
    assert g.status == "abandoned" and g.over
    with pytest.raises(RuntimeError, match="over"):
        g.new_demonstration()
    _, done = lanes_game()
    done.status = "succeeded"
    done.abandon()
    assert done.status == "succeeded", "a finished game stays as it ended"


def test_a_full_round_asks_to_learn_and_a_complete_demonstration_needs_its_agents_home():
    _, g = lanes_game()
    live = g.new_demonstration()
    live.press("d", 0.0)
    live.tick(100.0)
    with pytest.raises(ValueError, match="complete only when"):
        live.finish("complete")
    assert live.press("left", 10.0) == "not_taught", "in round 3 of BIBR the right agent's keys are not the person's"
    g.add_demonstration(live.finish("abandoned"))
    with pytest.raises(ValueError, match="^not a demonstration$"):
        g.add_demonstration(g.rounds[0].rollout)
    w = make_world(LANES, "cells")
    g2 = Game(w, "bibr", label="x", seed=1, index=1, settings=SMALL)
    demonstrate(g2, ("d",))
    with pytest.raises(RuntimeError, match="learn first"):
        g2.new_demonstration()


def test_the_game_ends_on_the_first_successful_rollout_when_it_stops_on_success():
    w = make_world(LANES, "cells")
    g = Game(w, "joint", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=1, max_rounds=3))
    demonstrate(g)
    g.learn()
    # both single-class forests ("always right", "always left") bring the blocks home
    assert g.rounds[0].rollout.status == "success" and g.status == "succeeded" and len(g.rounds) == 1


@pytest.mark.parametrize("bad", [dict(demos_per_round=0), dict(max_rounds=0), dict(n_estimators=0),
                                 dict(motion="hexagons")])
def test_settings_out_of_range_are_refused(bad):
    with pytest.raises(ValueError):
        GameSettings(**bad)


def test_unknown_methods_are_refused():
    with pytest.raises(ValueError, match="unknown method"):
        demonstrated_agents("solo", 1)
    with pytest.raises(ValueError, match="unknown method"):
        Game(LANES, "solo", label="x", seed=1, index=1)


# --- the headless player (study/headless.py) ---------------------------------------------------------------

def test_three_timed_out_demonstrations_in_a_row_give_the_game_up():
    """headless.play_game: after MAX_CONSECUTIVE_TIMEOUTS (3) time-outs in a row the participant gives
    up; a complete demonstration in between starts the count again. on_change runs after every
    demonstration (and every rollout)."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=2, max_rounds=2))
    script = iter(["timed_out", "timed_out", "complete", "timed_out", "timed_out", "timed_out", "complete"])
    changes = []

    def demonstrate(game, seed):
        live = game.new_demonstration()
        live.press("d", 0.0)
        status = next(script)
        while status == "complete" and not live.finished or not live.ticks:
            live.tick(100.0 * (len(live.ticks) + 1))
        return live.finish(status)

    play_game(g, seed=1, demonstrate=demonstrate, on_change=lambda: changes.append(g.status))
    assert g.status == "abandoned"
    assert [d.status for d in g.rounds[0].demonstrations] == [
        "timed_out", "timed_out", "complete", "timed_out", "timed_out", "timed_out"]
    assert len(changes) == 6 and changes[-1] == "abandoned"


@pytest.mark.parametrize("limit_s, status, ticks", [(0.3, "timed_out", 3), (0.4, "complete", 4)])
def test_a_scripted_demonstration_keeps_the_time_limit_and_the_tick_schedule(limit_s, status, ticks):
    """Lanes, cells model at 100 ms: agent 0 needs 4 ticks. The first key is at 0 ms and starts the
    clock, tick k is at k × 100 ms; a 0.3 s limit allows 3 ticks."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1, settings=SMALL)
    ep = scripted_demonstration(g, seed=0, tick_ms=100.0, time_limit_s=limit_s)
    assert ep.status == status and len(ep.ticks) == ticks
    assert [t.t_ms for t in ep.ticks] == [100.0 * (k + 1) for k in range(ticks)]
    assert ep.keys == [{"t_ms": 0.0, "key": "d", "outcome": "applied"}]
    assert ep.extra == {"tick_ms": 100.0, "late_ticks": 0}
    assert [t.actions[0] for t in ep.ticks] == ["right"] * ticks


def test_play_game_saves_after_every_demonstration_and_every_rollout():
    w = make_world(LANES, "cells")
    g = Game(w, "joint", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=2, max_rounds=2))
    events = []
    play_game(g, seed=3, tick_ms=100.0,
              on_change=lambda: events.append("rollout" if g.current_round.rollout or g.over else "demo"))
    # joint, both single-class forests bring the blocks home: one round, two demonstrations, one rollout
    assert g.status == "succeeded" and len(g.rounds) == 1
    assert events == ["demo", "demo", "rollout"]


def test_the_clock_of_a_demonstration_starts_at_its_first_movement_key():
    """LiveDemonstration: the first key accepted is logged at 0 ms whatever the caller's clock says;
    later keys keep their time. press() says what became of the key (the other block's is logged too)."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1, settings=SMALL)
    live = g.new_demonstration()
    assert live.press("left", 500.0) == "not_taught", "agent 1 is not demonstrated in round 1: not applied"
    assert live.press("d", 740.0) == "applied"
    assert live.press("s", 790.0) == "applied"
    assert live.recorder.keys == [{"t_ms": 0.0, "key": "left", "outcome": "not_taught"},
                                  {"t_ms": 0.0, "key": "d", "outcome": "applied"},
                                  {"t_ms": 790.0, "key": "s", "outcome": "applied"}]
    assert live.headings == ["down", None]


def test_the_number_of_trees_is_the_game_s_setting():
    w = make_world(LANES, "cells")
    g = Game(w, "joint", label="x", seed=1, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=1, n_estimators=3))
    demonstrate(g)
    g.learn()
    assert [len(p.forest.estimators_) for p in g.policies] == [3, 3]


def test_arbitrary_policies_of_different_seeds_differ():
    """θ₀ is "drawn from a seed": two seeds give two policies, so over 50 joint states seeds 1 and 2
    disagree somewhere (a policy that ignored its seed would agree everywhere)."""
    states = [((x, 0), (0, y)) for x in range(5) for y in range(10)]
    a, b = ArbitraryPolicy(1), ArbitraryPolicy(2)
    assert any(a(s) != b(s) for s in states)
    assert ArbitraryPolicy(1).seed == 1


# --- game.py / headless.py: a game on the two-lane map --------------------------------------------

def test_a_bibr_game_teaching_the_right_block_first_resumes():
    """bibr_first="right": round 1 demonstrates block 1 (§IV-B "i <- 1" left open; game.py BIBR_FIRST).
    The record names that demonstrator, and Game.from_record accepts it (checking against the
    left-first order, block 0, would refuse round 1)."""
    w = make_world(LANES, "cells")
    st = GameSettings(demos_per_round=1, max_rounds=1, stop_on_success=False, bibr_first="right")
    g = play_game(Game(w, "bibr", label="r", seed=5, index=1, settings=st), seed=5, tick_ms=100.0)
    rec = g.to_json()
    assert [r["demonstrated_agents"] for r in rec["rounds"]] == [[1]]
    back = Game.from_record(w, rec, seed=5, index=1, settings=st)
    assert [r.demonstrated_agents for r in back.rounds] == [(1,)]


def test_an_unfinished_demonstration_cannot_be_complete_exact_message():
    """The researcher-facing text of the refusal, pinned exactly."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=2, stop_on_success=False))
    live = g.new_demonstration()
    live.press("d", 0.0)
    live.tick(100.0)  # one tick: block 0 is 1 cell of 4 along its lane, not home
    with pytest.raises(ValueError) as e:
        live.finish("complete")
    assert str(e.value) == "a demonstration is complete only when its demonstrated agents are done"


def test_play_game_records_demonstrations_at_its_tick():
    """play_game(tick_ms=100): the default scripted demonstrations tick at 100 ms: ticks at 100, 200,
    300, 400 ms (lanes, cells: 4 cells to go) and extra tick_ms 100 (not the 20 ms default)."""
    w = make_world(LANES, "cells")
    g = Game(w, "joint", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=1, max_rounds=1))
    play_game(g, seed=3, tick_ms=100.0)
    ep = g.rounds[0].demonstrations[0]
    assert ep.extra == {"tick_ms": 100.0, "late_ticks": 0}
    assert [t.t_ms for t in ep.ticks] == [100.0, 200.0, 300.0, 400.0]


def test_play_game_gives_each_demonstration_its_own_seed_and_returns_an_abandoned_game():
    """Three time-outs in a row give the game up (MAX_CONSECUTIVE_TIMEOUTS = 3): play_game still
    returns the game; the three demonstrations got three different seeds (one seed per demonstration,
    so a retried demonstration is not a copy of the last)."""
    w = make_world(LANES, "cells")
    g = Game(w, "bibr", label="x", seed=1, index=1, settings=GameSettings(demos_per_round=5, max_rounds=2))
    seeds = []

    def demonstrate(game, seed):
        seeds.append(seed)
        live = game.new_demonstration()
        live.press("d", 0.0)
        live.tick(100.0)
        return live.finish("timed_out")

    assert play_game(g, seed=1, demonstrate=demonstrate) is g
    assert g.status == "abandoned"
    assert len(seeds) == 3 and len(set(seeds)) == 3


def test_a_demonstrator_with_no_way_home_starts_the_clock_and_times_out():
    """headless docstring: "the first key starts the clock at 0 ... If no best response exists (the
    other agent's policy blocks the way for good), the participant keeps its heading until the time
    limit and the demonstration is timed_out".  Map (cells):

        #######
        #A...a#      A (agent 0, demonstrated in BIBR round 1) must go right along row 1
        ##B#b##      B's policy is made "up": it steps into row 1 at column 2 and stays there

    so A has no way to a.  0.3 s at 100 ms -> ticks at 100, 200, 300 ms, timed_out; one key, at 0 ms
    (the clock must start even though no turn is wanted: the code presses "up", WASD "w")."""
    m = world("#######", "#A...a#", "##B#b##", "#######", name="blocked")
    g = Game(make_world(m, "cells"), "bibr", label="x", seed=1, index=1,
             settings=GameSettings(demos_per_round=1, max_rounds=2, stop_on_success=False))
    g.policies[1] = lambda pos: "up"
    ep = scripted_demonstration(g, seed=0, tick_ms=100.0, time_limit_s=0.3)
    assert ep.status == "timed_out"
    assert [t.t_ms for t in ep.ticks] == [100.0, 200.0, 300.0]
    assert ep.keys == [{"t_ms": 0.0, "key": "w", "outcome": "applied"}]
