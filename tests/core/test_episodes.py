"""Episode records (docs/data-format.md): the JSON of a tick and of an episode, written out by hand;
reading a record back; and check_replay catching every kind of tampering."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from bibr_tui.world.episode import Episode, EpisodeRecorder, Metrics, check_replay, replay
from bibr_tui.world.motion import make_world
from builders import OPEN
from helpers import world

W = OPEN


def demo():
    rec = EpisodeRecorder(W, "demonstration")
    rec.log_key(0.0, "d")
    rec.tick(("right", None), ("human", "hold"), 100.0)
    rec.tick(("up", None), ("human", "hold"), 200.0)
    return rec.finish("abandoned", extra={"tick_ms": 100, "late_ticks": 0})


def test_a_tick_and_a_demonstration_are_recorded_as_documented():
    ep = demo()
    d = ep.to_json(W)
    assert d == {
        "kind": "demonstration",
        "status": "abandoned",
        "start_positions": [[1, 1], [1, 5]],
        "ticks": [
            {"t_ms": 100.0, "positions": [[1, 1], [1, 5]], "actions": ["right", None],
             "controllers": ["human", "hold"], "bumped": [False, False], "blocked": [False, False]},
            {"t_ms": 200.0, "positions": [[1, 2], [1, 5]], "actions": ["up", None],
             "controllers": ["human", "hold"], "bumped": [True, False], "blocked": [False, False]},
        ],
        "final_positions": [[1, 2], [1, 5]],
        "metrics": {"steps": [2, 2], "turns": [1, 0], "bumps": [1, 0], "collisions": [0, 0]},
        "keys": [{"t_ms": 0.0, "key": "d", "outcome": "applied"}],
        "tick_ms": 100,
        "late_ticks": 0,
    }
    assert ep.to_json_text(W) == json.dumps(d, ensure_ascii=False, separators=(",", ":"))


def test_a_rollout_record_has_its_outcome_and_loop_start():
    rec = EpisodeRecorder(W, "rollout")
    rec.tick(("down", None), ("policy", "hold"), 0.0)   # (1,1) -> (2,1)
    rec.tick(("up", None), ("policy", "hold"), 20.0)    # back to (1,1): the start repeats
    ep = rec.finish("failure", horizon=6, end_reason="loop", loop_start=0)
    d = ep.to_json(W)
    assert {k: d[k] for k in ("success", "success_rate", "horizon", "end_reason", "loop_start")} == {
        "success": False, "success_rate": 0, "horizon": 6, "end_reason": "loop", "loop_start": 0}
    assert "keys" not in d
    # to the horizon: down up down up down up -> 5 turns, 6 steps each
    assert d["metrics"] == {"steps": [6, 6], "turns": [5, 0], "bumps": [0, 0], "collisions": [0, 0]}
    plain = EpisodeRecorder(W, "rollout").finish("failure", horizon=3, end_reason="horizon").to_json(W)
    assert "loop_start" not in plain and plain["end_reason"] == "horizon"


@pytest.mark.parametrize("model", ["cells", "pixels"])
def test_a_record_reads_back_to_the_same_episode(model):
    w = make_world(W, model)
    rec = EpisodeRecorder(w, "rollout")
    for k in range(4):
        rec.tick(("down", "left"), ("policy", "policy"), 20.0 * k)
    ep = rec.finish("failure", horizon=9, end_reason="horizon", extra={"note": "x"})
    back = Episode.from_json(json.loads(ep.to_json_text(w)))
    assert back.to_json(w) == ep.to_json(w)
    assert (back.kind, back.status, back.horizon, back.end_reason, back.loop_start, back.extra) == (
        "rollout", "failure", 9, "horizon", None, {"note": "x"})
    assert back.ticks == ep.ticks and back.metrics == ep.metrics
    assert back.start_positions == ep.start_positions and back.final_positions == ep.final_positions
    assert check_replay(w, back) == []
    d = demo()
    again = Episode.from_json(json.loads(json.dumps(d.to_json(W))))
    assert again.keys == [{"t_ms": 0.0, "key": "d", "outcome": "applied"}] and again.extra == {"tick_ms": 100, "late_ticks": 0}


def test_replay_gives_the_positions_after_each_tick():
    assert replay(W, demo()) == [((1, 2), (1, 5)), ((1, 2), (1, 5))]


def test_check_replay_catches_each_kind_of_tampering():
    ep = demo()
    assert check_replay(W, ep) == []
    bad_flags = replace(ep, ticks=[ep.ticks[0], replace(ep.ticks[1], bumped=(False, False))])
    assert check_replay(W, bad_flags)[0].startswith("tick 1: recorded bumped/blocked")
    bad_blocked = replace(ep, ticks=[replace(ep.ticks[0], blocked=(False, True)), ep.ticks[1]])
    assert check_replay(W, bad_blocked)[0].startswith("tick 0: recorded bumped/blocked")
    bad_final = replace(ep, final_positions=((1, 3), (1, 5)))
    assert check_replay(W, bad_final) == ["final positions ((1, 3), (1, 5)) but replay gives ((1, 2), (1, 5))"]
    bad_metrics = replace(ep, metrics=Metrics((2, 2), (0, 0), (1, 0), (0, 0)))
    assert check_replay(W, bad_metrics) == ["stored metrics differ from those recomputed from the ticks"]
    bad_action = replace(ep, ticks=[replace(ep.ticks[0], actions=("down", None)), ep.ticks[1]])
    assert check_replay(W, bad_action)


def test_check_replay_catches_a_wrong_loop_start():
    rec = EpisodeRecorder(W, "rollout")
    rec.tick(("right", None), ("policy", "hold"), 0.0)
    rec.tick(("left", None), ("policy", "hold"), 20.0)
    ep = rec.finish("failure", horizon=10, end_reason="loop", loop_start=0)
    assert check_replay(W, ep) == []
    for wrong in (1, 2, -1):
        errors = check_replay(W, replace(ep, loop_start=wrong))
        assert errors == [f"loop_start {wrong}: its positions are not the final ones"]


def test_collisions_and_loop_start_read_back_as_recorded():
    """A tick refused for agent 0 only, then for agent 1 only, and a rollout ended by a loop: every flag
    and loop_start read back in place (and loop_start is no 'extra' key)."""
    rec = EpisodeRecorder(W, "rollout", ((1, 2), (1, 3)))
    rec.tick(("right", None), ("policy", "policy"), 0.0)   # agent 0 runs into agent 1: (True, False)
    rec.tick((None, "left"), ("policy", "policy"), 20.0)   # agent 1 runs into agent 0: (False, True)
    ep = rec.finish("failure", horizon=5, end_reason="loop", loop_start=0)
    assert [t.blocked for t in ep.ticks] == [(True, False), (False, True)]
    back = Episode.from_json(json.loads(ep.to_json_text(W)))
    assert [t.blocked for t in back.ticks] == [(True, False), (False, True)]
    assert [t.bumped for t in back.ticks] == [(False, False), (False, False)]
    assert back.loop_start == 0 and back.extra == {}
    assert back.to_json(W) == ep.to_json(W) and check_replay(W, back) == []


def test_a_record_is_made_for_the_world_it_is_asked_for():
    """The cached JSON of an episode belongs to one world: asked for another (other goals), the
    success flags are those of that world."""
    other = world("#######", "#A...B#", "#.....#", "#a...b#", "#######")  # the goals swapped sides
    rec = EpisodeRecorder(W, "rollout", ((3, 5), (3, 1)))  # on W's goals
    rec.tick((None, None), ("hold", "hold"), 0.0)
    ep = rec.finish("success", horizon=3, end_reason="success")
    assert json.loads(ep.to_json_text(W))["success"] is True
    assert json.loads(ep.to_json_text(other))["success"] is False
    assert json.loads(ep.to_json_text(W))["success"] is True


# --- what a finished episode holds, and its record built once (episode.EpisodeRecorder, Episode) ------

def test_a_rollout_has_no_key_log_and_reads_back_as_the_same_episode():
    """docs/data-format.md: `keys` is the raw key log of demonstrations; a rollout has none (None, not
    an empty log), so a rollout read back from its record (which has no `keys`) equals the recorded one.
    A demonstration with no key pressed has an empty log."""
    import json

    from bibr_tui.world.episode import Episode, EpisodeRecorder

    rec = EpisodeRecorder(OPEN, "rollout")
    rec.tick(("right", None), ("policy", "hold"), 0.0)
    ep = rec.finish("failure", horizon=3, end_reason="horizon")
    assert ep.keys is None
    assert Episode.from_json(json.loads(ep.to_json_text(OPEN))) == ep
    assert EpisodeRecorder(OPEN, "demonstration").finish("abandoned").keys == []


def test_a_finished_episodes_record_and_text_are_built_once_and_reused():
    """docs/data-format.md, Size: "each finished episode's JSON text is built once and reused" (a
    session file is rewritten after every demonstration). Asked twice for the same world, an episode
    gives the very same record and text objects; asked for another world, a new record."""
    from bibr_tui.world.episode import EpisodeRecorder

    rec = EpisodeRecorder(OPEN, "rollout")
    rec.tick(("right", None), ("policy", "hold"), 0.0)
    ep = rec.finish("failure", horizon=3, end_reason="horizon")
    d = ep.to_json(OPEN)
    assert ep.to_json(OPEN) is d
    text = ep.to_json_text(OPEN)
    assert ep.to_json_text(OPEN) is text
    other = make_world(OPEN, "cells")  # the same map, but another World object than OPEN itself
    assert ep.to_json(other) is not d and ep.to_json(other) == d


def test_an_episode_record_is_compact_utf8_json_text():
    """docs/data-format.md: the file is UTF-8 JSON; the episode's text is compact (no spaces after
    ',' and ':') and keeps non-ASCII characters as they are (an extra field "note": "Zürich"), written
    out literally."""
    from bibr_tui.world.episode import EpisodeRecorder

    ep = EpisodeRecorder(OPEN, "demonstration").finish("abandoned", extra={"note": "Zürich"})
    assert ep.to_json_text(OPEN) == (
        '{"kind":"demonstration","status":"abandoned","start_positions":[[1,1],[1,5]],"ticks":[],'
        '"final_positions":[[1,1],[1,5]],"metrics":{"steps":[0,0],"turns":[0,0],"bumps":[0,0],'
        '"collisions":[0,0]},"keys":[],"note":"Zürich"}')
