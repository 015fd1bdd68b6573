"""Regenerate docs/screenshot.svg: a rollout in the pixel world with its fading trails, 80x24 (run from the repo
root)."""

import asyncio
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from bibr_tui.study.protocol import play  # noqa: E402
from bibr_tui.ui.app import AppConfig, create_app  # noqa: E402
from ui_driver import game_screen, play_demonstration, settle  # noqa: E402


async def main() -> None:
    app = create_app(AppConfig(protocol=play("asymmetric", "joint"), data_dir=Path(tempfile.mkdtemp()), seed=2,
                               manual_clock=True, participant="demo", condition="joint", skip_welcome=True))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        while screen.phase == "ready":
            await play_demonstration(pilot, app, 0)
        await settle(pilot, app)
        # about two thirds of the rollout: the blocks past the doorway, the trails light to dark behind them
        app.advance(2 * len(screen.rollout_ep.ticks) // 3)
        await pilot.pause()
        app.save_screenshot("docs/screenshot.svg")


asyncio.run(main())
