"""Issue 22 item 3: the choices the paper leaves open (bump count, rollout horizon, the forest's
features), each a protocol option recorded per game; worked by hand where a count is asserted."""

from __future__ import annotations

import json

import pytest

from bibr_tui.learning.policy import features, fit_policy
from bibr_tui.learning.rollout import horizon_for
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import play_game, scripted_demonstration
from bibr_tui.study.protocol import ProtocolError, parse_protocol
from bibr_tui.world.episode import Episode, EpisodeRecorder, check_replay, compute_metrics, metrics_by_tick
from bibr_tui.world.maps import parse_map, resolve_map
from bibr_tui.world.motion import make_world

#: a corridor per block, cells model: A and B start in column 1, their goals in column 4
ROOM = make_world(parse_map("name: room\n\n######\n#A..a#\n#B..b#\n######\n"), "cells")


def _episode(bump_count: str) -> Episode:
    """A recorded demonstration, chosen so that the per-tick and per-hit counts differ:

    tick  left block (A, row 1)          right block (B, row 2)
     0    up     wall above: bump, hit 1  down   wall below: bump, hit 1
     1    up     bump (same run)          down   bump (same run)
     2    up     bump (same run)          right  moves to column 2
     3    left   wall to the left: hit 2  down   bump, hit 2
     4    right  moves to column 2        down   bump (same run)
     5    up     bump, hit 3              right  moves to column 3
     6    right  moves to column 3        right  moves to the goal: done
     7    right  moves to the goal: done  -      (done)

    Per tick: A bumps 5 times (ticks 0, 1, 2, 3, 5), B 4 times (0, 1, 3, 4); per hit: A 3, B 2."""
    rec = EpisodeRecorder(ROOM, "demonstration", bump_count=bump_count)
    a = ["up", "up", "up", "left", "right", "up", "right", "right"]
    b = ["down", "down", "right", "down", "down", "right", "right", None]
    for k, (x, y) in enumerate(zip(a, b)):
        rec.tick((x, y), ("human", "human"), 100.0 * k)
    assert rec.all_done
    return rec.finish("complete")


def test_the_per_hit_bump_count_worked_by_hand():
    per_tick, per_hit = _episode("tick"), _episode("hit")
    assert [t.bumped for t in per_tick.ticks] == [t.bumped for t in per_hit.ticks], "the flags stay per tick"
    assert per_tick.metrics.bumps == (5, 4)
    assert per_hit.metrics.bumps == (3, 2)
    assert per_tick.metrics.steps == per_hit.metrics.steps == (8, 7)
    assert compute_metrics(ROOM, per_tick.ticks, bump_count="hit").bumps == (3, 2), "either count from one record"
    assert [m.bumps for m in metrics_by_tick(ROOM, per_hit.ticks, bump_count="hit")] == [
        (0, 0), (1, 1), (1, 1), (1, 1), (2, 2), (2, 2), (3, 2), (3, 2), (3, 2)]


def test_the_record_says_which_count_an_episode_used_and_replays_with_it():
    per_tick, per_hit = _episode("tick"), _episode("hit")
    assert "bump_count" not in per_tick.to_json(ROOM), "today's records are unchanged"
    d = per_hit.to_json(ROOM)
    assert d["bump_count"] == "hit" and d["metrics"]["bumps"] == [3, 2]
    back = Episode.from_json(json.loads(json.dumps(d)))
    assert back.bump_count == "hit" and check_replay(ROOM, back) == []
    old = Episode.from_json({k: v for k, v in d.items() if k != "bump_count"})
    assert old.bump_count == "tick", "an episode without the key was counted per tick"
    assert check_replay(ROOM, old) == ["stored metrics differ from those recomputed from the ticks"]
    with pytest.raises(ValueError, match="unknown bump_count 'often'"):
        compute_metrics(ROOM, per_hit.ticks, bump_count="often")


def test_a_loop_s_repeated_run_of_bumps_counts_as_one_hit():
    """A rollout that stops on a repeated state pushing into a wall: the repeated ticks up to the horizon
    are one long run against that wall (one hit), where the per-tick count adds every one of them."""
    from bibr_tui.learning.rollout import rollout

    out = (lambda pos: "up", lambda pos: "down")  # A pushes on the wall above, B on the one below
    tick, hit = (rollout(ROOM, out, horizon=40, bump_count=c) for c in ("tick", "hit"))
    assert tick.end_reason == hit.end_reason == "loop" and hit.loop_start == 0
    assert tick.metrics.bumps == (40, 40) and hit.metrics.bumps == (1, 1)


PIXELS_PILOT = make_world(resolve_map("pilot"), "pixels")


def test_the_longest_demonstration_horizon_is_the_round_s_longest_complete_demonstration():
    g = Game(PIXELS_PILOT, "joint", label="p", seed=3, index=1,
             settings=GameSettings(horizon_rule="longest_demonstration", max_rounds=1))
    play_game(g, 1)
    rnd = g.rounds[0]
    longest = max(len(e.ticks) for e in rnd.complete)
    assert rnd.rollout.horizon == longest < horizon_for(PIXELS_PILOT)
    if rnd.rollout.status == "failure":
        assert max(rnd.rollout.metrics.steps) == longest, "a failed rollout is as long as the longest demonstration"
    assert g.to_json()["horizon_rule"] == "longest_demonstration"


def test_own_position_features_fit_and_predict_on_the_block_s_own_place():
    import numpy as np

    g = Game(PIXELS_PILOT, "bibr", label="p", seed=2, index=1, settings=GameSettings(features="own"))
    for k in range(5):
        g.add_demonstration(scripted_demonstration(g, k))
    X, y = g.training_rows(0)
    assert X and all(len(row) == 2 for row in X), "the paper's x in R^2: the block's own [x, y]"
    g.learn()
    policy = g.policies[0]
    assert policy.own == 0
    states = [t.positions for t in g.rounds[0].rollout.ticks][:200]
    want = policy.forest.predict(np.asarray([features(s, 0) for s in states]))
    assert policy.predict_many(states) == [policy.classes[list(policy.forest.classes_).index(c)] for c in want]
    moved = [((s[0][0], s[0][1]), (s[1][0] + 2, s[1][1])) for s in states]
    assert policy.predict_many(moved) == policy.predict_many(states), "the other block's place is not looked at"
    assert fit_policy([[1, 1], [1, 2]], ["right", "right"], random_state=0, own=1)(((9, 9), (1, 1))) == "right"


OPTIONS = """name = "opts"
conditions = ["bibr"]
[defaults]
bump_count = "hit"
horizon_rule = "longest_demonstration"
features = "own"
[[games]]
label = "one"
map = "pilot"
[[games]]
label = "two"
map = "pilot"
bump_count = "tick"
"""


def test_the_options_are_recorded_per_game_and_in_the_settings(data_dir):
    from bibr_tui.records.read import check_record
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.run import StudyRun

    run = StudyRun.new(parse_protocol(OPTIONS), SessionStore(data_dir), participant_id="o", seed=1)
    run.next_game()
    run.next_game()
    rec = json.loads(run.path.read_text())
    assert [(g["bump_count"], g["horizon_rule"], g["features"]) for g in rec["games"]] == [
        ("hit", "longest_demonstration", "own"), ("tick", "longest_demonstration", "own")]
    st = rec["settings"]
    assert (st["bump_count"], st["horizon_rule"], st["features"]) == ("hit", "longest_demonstration", "own")
    assert check_record(rec) is None
    bad = {**rec, "games": [{**rec["games"][0], "bump_count": "often"}]}
    assert check_record(bad) == "games[0].bump_count is 'often', not tick or hit"
    run.close()


@pytest.mark.parametrize("line, message", [
    ('bump_count = "often"', "bump_count must be one of tick, hit, not 'often'"),
    ('horizon_rule = "forever"', "horizon_rule must be one of free_cells, longest_demonstration, not 'forever'"),
    ('features = "all"', "features must be one of joint, own, not 'all'"),
    ("features = 2", "features must be a string, not 2"),
])
def test_bad_option_values_are_path_line_message(tmp_path, line, message):
    text = f'name = "x"\n[defaults]\n{line}\n[[games]]\nlabel = "g"\nmap = "pilot"\n'
    with pytest.raises(ProtocolError) as info:
        parse_protocol(text, str(tmp_path / "x.toml"))
    assert str(info.value) == f"{tmp_path / 'x.toml'}:3: {message}"


def test_a_game_recorded_without_the_options_resumes_under_today_s_rules():
    from bibr_tui.errors import ResumeError

    g = play_game(Game(PIXELS_PILOT, "joint", label="p", seed=3, index=1, settings=GameSettings(max_rounds=1)), 1)
    rec = json.loads(json.dumps(g.to_json()))
    old = {k: v for k, v in rec.items() if k not in ("bump_count", "horizon_rule", "features")}
    back = Game.from_record(PIXELS_PILOT, old, seed=3, index=1, settings=GameSettings(max_rounds=1))
    assert back.to_json() == rec
    with pytest.raises(ResumeError, match="bump_count"):
        Game.from_record(PIXELS_PILOT, old, seed=3, index=1, settings=GameSettings(max_rounds=1, bump_count="hit"))
