"""A whole multilateral session through the app (issue 26), headless with Pilot on the manual clock: the
welcome screen, the instructions, a 3-block game (trio-cells, the cells model) taught two blocks a round
under the condition ``ibr-k2`` — every round's card, its demonstration by the scripted demonstrator's keys,
the rollout of the three forests and the result card — the survey and the thank-you screen; then the
record (schema 3, each round's taught blocks, the rollouts of N policies) and ``bibr-tui report`` reading
it (the multilateral section)."""

from __future__ import annotations

import json

import pytest

from bibr_tui.cli import main
from bibr_tui.study.game import GameSettings, ibr_group
from bibr_tui.study.protocol import GameSpec, Protocol
from bibr_tui.ui.screens.modals import CardScreen
from bibr_tui.ui.screens.survey import SurveyScreen, ThanksScreen
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from builders import session_files
from helpers import make_app
from ui_driver import game_screen, play_game, welcome_to_first_card

ROUNDS = 2


def groups_protocol() -> Protocol:
    """One trio-cells game in the participant's condition (ibr-k1 or ibr-k2), one complete demonstration a
    round, two rounds (k = 2: the first full sweep), every round played (no early stop), the survey on."""
    settings = GameSettings(motion="cells", demos_per_round=1, max_rounds=ROUNDS, stop_on_success=False)
    return Protocol("groups", (GameSpec("trio", "trio-cells", "participant", settings=settings),),
                    conditions=("ibr-k1", "ibr-k2"))


@pytest.mark.slow
async def test_a_whole_multilateral_session_from_welcome_to_thank_you(data_dir, session_validator, capsys):
    app = make_app(protocol=groups_protocol(), data_dir=data_dir, seed=4, condition="ibr-k2", participant="p-ml")
    async with app.run_test(size=(80, 24)) as pilot:
        await welcome_to_first_card(pilot, app)
        screen = game_screen(app)
        assert screen.game.n_blocks == 3 and screen.game.method == "ibr" and screen.game.settings.group_size == 2
        assert not screen.maze.world.pixels and screen.ticker.period_ms == screen.study.tick_ms
        cards = []
        original = app.push_screen

        def remember(s, *a, **kw):  # every card pushed: the round cards and the result cards
            if isinstance(s, CardScreen):
                cards.append(s)
            return original(s, *a, **kw)

        app.push_screen = remember
        await play_game(pilot, app, seed=3)
        await pilot.pause()
        assert screen.phase == "over" and len(screen.game.rounds) == ROUNDS
        assert isinstance(app.screen, SurveyScreen)
        app.screen.query_one("#rating0").focus()
        await pilot.press("3")
        await pilot.click("#submit")
        await pilot.pause()
        assert isinstance(app.screen, ThanksScreen)
    assert len(cards) >= 2 * ROUNDS - 1, "a round card and a result card a round (the first card came before)"

    (path,) = session_files(data_dir)
    rec = json.loads(path.read_text())
    session_validator.validate(rec)
    assert rec["schema_version"] == 3 and rec["condition"] == "ibr-k2" and rec["finished_at"]
    (game,) = rec["games"]
    assert (game["n_blocks"], game["method"], game["group_size"], game["group_order"]) == (3, "ibr", 2, "round-robin")
    assert game["block_sequence"] == [0, 1, 2] and game["status"] == "rounds_exhausted"
    world = make_world(resolve_map("trio-cells"), "cells")
    taught = [tuple(ibr_group((0, 1, 2), 2, r)) for r in range(1, ROUNDS + 1)]
    assert taught == [(0, 1), (0, 2)]
    assert [tuple(r["demonstrated_agents"]) for r in game["rounds"]] == taught
    for r, group in zip(game["rounds"], taught, strict=True):
        demos = [d for d in r["demonstrations"] if d["status"] == "complete"]
        assert len(demos) == 1
        for d in r["demonstrations"]:
            assert all(len(t["positions"]) == 3 and len(t["actions"]) == 3 for t in d["ticks"])
            drove = {i for t in d["ticks"] for i, c in enumerate(t["controllers"]) if c == "human"}
            assert drove <= set(group), "the person steered the round's group only"
            assert all(k["block"] in group for k in d["keys"] if "block" in k)
        assert sorted(t["agent"] for t in r["training"]) == list(group), "one forest per taught block"
        roll = r["rollout"]
        assert roll is not None and all(len(t["positions"]) == 3 for t in roll["ticks"])
        home = sum(world.done(i, tuple(p)) for i, p in enumerate(roll["final_positions"]))
        assert roll["success_rate"] == home / 3 and roll["success"] == (home == 3)
    # round 1: A and B on their new forests, C holds (never taught); round 2: all three on forests
    first, second = (r["rollout"]["ticks"][0]["controllers"] for r in game["rounds"])
    assert first[:2] == ["policy", "policy"] and first[2] != "policy"
    assert second == ["policy", "policy", "policy"], "the rollout of N forests"

    capsys.readouterr()
    assert main(["report", "--data-dir", str(data_dir), "--motion", "cells", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (group,) = out["multilateral"]["groups"]
    assert (group["map"], group["n_blocks"], group["group_size"], group["games"]) == ("trio-cells", 3, 2, 1)
    assert main(["report", "--data-dir", str(data_dir), "--motion", "cells"]) == 0
    text = capsys.readouterr().out
    assert "Teaching by groups — trio-cells, 3 blocks, two blocks a round (round-robin): 1" in text
