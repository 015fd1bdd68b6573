"""The time-out notice and the wrong-block hint are said on the message line, under the map, never in a
notice box over it (a newcomer's finding: the box covered a block)."""

from __future__ import annotations

from bibr_tui.study.protocol import play
from helpers import make_app
from ui_driver import game_screen, press, settle


def message(screen) -> str:
    return str(screen.query_one("#message").render())


async def test_a_timed_out_demonstration_is_said_with_the_next_start_prompt(tmp_path):
    app = make_app(protocol=play("symmetric", "bibr"), data_dir=tmp_path, seed=5, participant="t",
                   condition="bibr", skip_welcome=True, time_limit_s=0.2)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        live = screen.live
        await press(pilot, app, ["d"])
        while screen.live is live:
            app.advance(1)
        await settle(pilot, app)
        assert live.recorder.ticks and screen.phase == "ready"
        assert message(screen) == "Time is up (0.2 s), one more try. Press W A S D to start."
        assert list(app._notifications) == []


async def test_the_wrong_blocks_hint_goes_and_the_start_prompt_comes_back(tmp_path):
    app = make_app(protocol=play("symmetric", "bibr"), data_dir=tmp_path, seed=5, participant="t",
                   condition="bibr", skip_welcome=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        await press(pilot, app, ["left"])
        assert message(screen) == "The right block moves by itself this round. Steer with W A S D."
        assert list(app._notifications) == []
        await pilot.pause(2.2)
        assert message(screen) == "Press W A S D to start."
