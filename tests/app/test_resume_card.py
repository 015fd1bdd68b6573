"""The resume card says the learned policies were rebuilt only when the game has learned any (a
newcomer's finding: it said so before any round was learned)."""

from __future__ import annotations

from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import play
from bibr_tui.study.run import StudyRun
from bibr_tui.ui.app import resume_card
from bibr_tui.ui.autopilot import Autopilot


def test_policies_are_said_rebuilt_only_once_a_round_was_learned(tmp_path):
    run = StudyRun.new(play("symmetric", "bibr", demos_per_round=1), SessionStore(tmp_path), participant_id="p",
                       condition="bibr", seed=3)
    game = run.current_game or run.next_game(save=False)
    assert "rebuilt" not in resume_card(run)[1]
    live = game.new_demonstration()
    pilot = Autopilot(game.world, live, seed=0)
    while not live.finished:
        for key in pilot.keys():
            live.press(key, 20.0 * len(live.ticks))
        live.tick(20.0 * (len(live.ticks) + 1))
    game.add_demonstration(live.finish("complete"))
    game.apply_round(game.compute_round())
    assert game.policies[0] is not None
    assert resume_card(run)[1].endswith("The learned policies were rebuilt from the stored demonstrations.")
