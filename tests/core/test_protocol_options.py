"""The choices the paper leaves open, as protocol options, each recorded (issue: research validity)."""

from __future__ import annotations

import json

import pytest

from bibr_tui.learning.rollout import horizon_for
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import play_game, scripted_demonstration
from bibr_tui.study.protocol import ProtocolError, parse_protocol
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

PILOT = make_world(resolve_map("pilot"), "pixels")


def test_bibr_can_teach_the_right_block_first():
    g = Game(PILOT, "bibr", label="p", seed=1, index=1, settings=GameSettings(bibr_first="right"))
    assert g.current_round.demonstrated_agents == (1,)
    for k in range(5):
        g.add_demonstration(scripted_demonstration(g, k))
    g.learn()
    assert g.current_round.demonstrated_agents == (0,), "then the left one (Alg. 1: i <- -i)"
    assert g.to_json()["first_agent"] == 1


def test_a_random_first_block_is_drawn_per_participant_and_fixed_by_the_seed():
    firsts = {Game(PILOT, "bibr", label="p", seed=s, index=1, settings=GameSettings(bibr_first="random"))
              .current_round.demonstrated_agents for s in range(40)}
    assert firsts == {(0,), (1,)}
    a = Game(PILOT, "bibr", label="p", seed=7, index=1, settings=GameSettings(bibr_first="random"))
    b = Game(PILOT, "bibr", label="q", seed=7, index=2, settings=GameSettings(bibr_first="random"))
    assert a.first == b.first, "per participant: every game of a session starts with the same block"


def test_an_untrained_block_can_follow_an_arbitrary_fixed_policy_instead_of_holding():
    g = Game(PILOT, "bibr", label="p", seed=2, index=1, settings=GameSettings(untrained="arbitrary"))
    assert g.controllers() == ("human", "arbitrary")
    demo = scripted_demonstration(g, 0)
    other = [t.actions[1] for t in demo.ticks]
    assert all(a is not None for a in other) and len(set(other)) > 1, "it moves, by one action per state"
    moved_again = scripted_demonstration(g, 0)
    assert [t.actions[1] for t in moved_again.ticks] == other, "the same policy: a function of the state"
    held = Game(PILOT, "bibr", label="p", seed=2, index=1)
    assert held.controllers() == ("human", "hold")
    assert all(t.actions[1] is None for t in scripted_demonstration(held, 0).ticks)
    for k in range(5):
        g.add_demonstration(scripted_demonstration(g, k))
    g.learn()
    assert g.rounds[0].rollout.ticks[0].controllers == ("policy", "arbitrary")


def test_the_rollout_horizon_is_an_option():
    g = play_game(Game(PILOT, "joint", label="p", seed=3, index=1,
                       settings=GameSettings(horizon_per_free_cell=3, max_rounds=1)), 1)
    free = sum(row.count(".") + sum(row.count(ch) for ch in "ABab") for row in PILOT.rows)
    assert g.rounds[0].rollout.horizon == 3 * free * 15 == horizon_for(PILOT, 3)


OPTIONS = """
name = "opts"
conditions = ["bibr"]
[defaults]
bibr_first = "right"
untrained = "arbitrary"
horizon_per_free_cell = 4
[[games]]
label = "one"
map = "pilot"
"""


def test_the_options_are_recorded_in_the_session(data_dir):
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.run import StudyRun

    run = StudyRun.new(parse_protocol(OPTIONS), SessionStore(data_dir), participant_id="o", seed=1)
    run.next_game()
    rec = json.loads(run.path.read_text())
    st = rec["settings"]
    assert (st["bibr_first"], st["untrained"], st["horizon_per_free_cell"]) == ("right", "arbitrary", 4)
    assert (rec["games"][0]["first_agent"], rec["games"][0]["untrained"]) == (1, "arbitrary")
    run.close()


@pytest.mark.parametrize("line, message", [
    ('bibr_first = "middle"', "bibr_first must be one of left, right, random, not 'middle'"),
    ('untrained = "wander"', "untrained must be one of hold, arbitrary, not 'wander'"),
    ("horizon_per_free_cell = 0", "horizon_per_free_cell must be between 1 and 100, not 0"),
])
def test_unknown_option_values_are_path_line_message(tmp_path, line, message):
    text = f'name = "x"\n[defaults]\n{line}\n[[games]]\nlabel = "g"\nmap = "pilot"\n'
    with pytest.raises(ProtocolError) as info:
        parse_protocol(text, str(tmp_path / "x.toml"))
    assert str(info.value) == f"{tmp_path / 'x.toml'}:3: {message}"
