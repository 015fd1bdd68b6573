"""Rules of bibr_tui/world (motion models, the tick, episodes and their metrics, the blocks' words) that
the mutation run of issue #15 found unpinned. Every expected value is worked out by hand in the test's
docstring or comments: from docs/model.md, docs/data-format.md, the module docstrings, or the geometry
of a small hand-made map (cells: the cell (row, col); pixels: 30 px cells, 18 px blocks centred in
their cell at an offset of 6 px, 2 px a tick)."""

from __future__ import annotations

from bibr_tui.world.blocks import keys_text
from bibr_tui.world.motion import make_world
from builders import OPEN

# --- the blocks' vocabulary (bibr_tui/world/blocks.py) -----------------------------------------------

def test_the_keys_of_the_demonstrated_blocks_are_named_in_block_order_joined_by_and():
    """blocks.keys_text's documented words: block 0 (left) "W A S D", block 1 (right) "the arrow keys"
    (README: "Left block (blue): W A S D. Right block (yellow): arrow keys"); both: "W A S D and the
    arrow keys", left first whatever order the agents come in."""
    assert keys_text([0]) == "W A S D"
    assert keys_text({1}) == "the arrow keys"
    assert keys_text([0, 1]) == "W A S D and the arrow keys"
    assert keys_text((1, 0)) == "W A S D and the arrow keys"


# --- the replay's counters at every tick (episode.metrics_by_tick) -----------------------------------

def test_the_counters_after_each_tick_start_at_zero_and_follow_the_metric_definitions():
    """A hand-made record on builders.OPEN (cells model; agent 0 starts at (1,1), its goal a is (3,5);
    agent 1 starts at (1,5), its goal b is (3,1)), three ticks, flags written by hand from the rules:

    - tick 0: right / left, both move ((1,2) and (1,4)): one step each, nothing else;
    - tick 1: up / left: agent 0 runs into the wall above (1,2), a bump; agent 1 moves to (1,3);
      agent 0's up after right is a turn, agent 1 keeps its heading;
    - tick 2: right / left from (1,2) and (1,3): a swap, both refused by the other, a collision each;
      agent 0's right after up is its second turn;
    - tick 3: right / none from the same places: agent 0 runs into agent 1, which stays: a collision
      for agent 0 only (right after right: no turn).

    docs/model.md / the episode module: steps = ticks at whose start the agent was not done (neither
    ever is here), turns = a non-null action differing from the previous one, bumps = wall, collisions
    = the other block. The list holds the counters after 0, 1, 2, 3 and 4 ticks."""
    from bibr_tui.world.episode import Metrics, Tick, metrics_by_tick

    hh = ("human", "human")
    ticks = [
        Tick(0.0, ((1, 1), (1, 5)), ("right", "left"), hh, (False, False), (False, False)),
        Tick(100.0, ((1, 2), (1, 4)), ("up", "left"), hh, (True, False), (False, False)),
        Tick(200.0, ((1, 2), (1, 3)), ("right", "left"), hh, (False, False), (True, True)),
        Tick(300.0, ((1, 2), (1, 3)), ("right", None), hh, (False, False), (True, False)),
    ]
    assert metrics_by_tick(OPEN, ticks) == [
        Metrics(steps=(0, 0), turns=(0, 0), bumps=(0, 0), collisions=(0, 0)),
        Metrics(steps=(1, 1), turns=(0, 0), bumps=(0, 0), collisions=(0, 0)),
        Metrics(steps=(2, 2), turns=(1, 0), bumps=(1, 0), collisions=(0, 0)),
        Metrics(steps=(3, 3), turns=(2, 0), bumps=(1, 0), collisions=(1, 1)),
        Metrics(steps=(4, 4), turns=(2, 0), bumps=(1, 0), collisions=(2, 1)),
    ]
    assert metrics_by_tick(OPEN, []) == [Metrics((0, 0), (0, 0), (0, 0), (0, 0))], "no tick: the zero counters"
    # pixels: agent 0's goal a = cell (3,5) holds the block for x in 150..162, y in 90..102. From
    # (148, 96) one 2 px move right puts it at (150, 96), done: tick 1 starts with it done, no step.
    # Agent 1 holds at its centred start (36, 36) (not done) and steps both ticks.
    pixels = make_world(OPEN, "pixels")
    ticks = [
        Tick(0.0, ((148, 96), (36, 36)), ("right", None), ("human", "hold"), (False, False), (False, False)),
        Tick(20.0, ((150, 96), (36, 36)), (None, None), ("done", "hold"), (False, False), (False, False)),
    ]
    assert [m.steps for m in metrics_by_tick(pixels, ticks)] == [(0, 0), (1, 1), (1, 2)]


# --- a rollout ended by a loop, measured to its horizon (episode.compute_metrics) ---------------------

def _looping_rollout():
    """A hand-made rollout on builders.OPEN (cells), 4 recorded ticks, whose final positions repeat
    those at the start of tick 1 (loop_start = 1, a cycle of 3 ticks). Agent 0 (goal (3,5)) from (1,1):

    - t0: right -> (1,2); agent 1 (goal (3,1)), at its start (1,5), pushes up into the wall: a bump,
      the only tick in which agent 1 acts;
    - t1: up into the wall above (1,2): a bump, stays at (1,2);
    - t2: down -> (2,2);
    - t3: up -> (1,2): the positions at the start of t1 again ((1,2), (1,5)).
    """
    from bibr_tui.world.episode import Tick

    pp, ph = ("policy", "policy"), ("policy", "hold")
    return [
        Tick(0.0, ((1, 1), (1, 5)), ("right", "up"), pp, (False, True), (False, False)),
        Tick(20.0, ((1, 2), (1, 5)), ("up", None), ph, (True, False), (False, False)),
        Tick(40.0, ((1, 2), (1, 5)), ("down", None), ph, (False, False), (False, False)),
        Tick(60.0, ((2, 2), (1, 5)), ("up", None), ph, (False, False), (False, False)),
    ]


def test_a_loop_repeats_its_cycle_from_loop_start_in_order_up_to_the_horizon():
    """docs/model.md / data-format.md: ticks loop_start ... end repeat, in order, until the horizon.
    Horizon 8: the counted ticks are t0 t1 t2 t3, then the cycle t1 t2 t3 and t1 again:
    agent 0's actions R U D U | U D U U -> turns R>U, U>D, D>U, U>D, D>U = 5; its bumps are the three
    t1s = 3. Agent 1 acts only in t0 (up, a bump): 1 bump, no turn, and t0 is never repeated.
    Neither block reaches its goal: 8 steps each.
    (A cycle walked backwards, t1 t0 t3 t1, would count agent 1's bump twice; one started at the
    wrong place, t3 t1 t2 t3, would count agent 0's bumps as 2.)"""
    from bibr_tui.world.episode import Metrics, compute_metrics

    m = compute_metrics(OPEN, _looping_rollout(), horizon=8, loop_start=1)
    assert m == Metrics(steps=(8, 8), turns=(5, 0), bumps=(3, 1), collisions=(0, 0))


def test_loop_start_is_only_read_when_the_record_is_shorter_than_its_horizon():
    """A record that already has its horizon's ticks (4 of 4) is measured as recorded, whatever its
    loop_start says (nothing is to be repeated): R U D U -> 3 turns for agent 0; bumps t1 (agent 0) and
    t0 (agent 1); 4 steps each. Its loop_start is not used, so not checked either (an out-of-range one
    is an error only when the cycle would be repeated: tests/core/test_metrics.py)."""
    from bibr_tui.world.episode import Metrics, compute_metrics

    expected = Metrics(steps=(4, 4), turns=(3, 0), bumps=(1, 1), collisions=(0, 0))
    assert compute_metrics(OPEN, _looping_rollout(), horizon=4, loop_start=1) == expected
    assert compute_metrics(OPEN, _looping_rollout(), horizon=4, loop_start=4) == expected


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
