"""Drive the real app with Pilot, pressing only keys the scripted demonstrator would press."""

from __future__ import annotations

from textual import events

from bibr_tui.learning.demonstrator import KEYS, ScriptedDemonstrator
from bibr_tui.ui.screens.game import GameScreen
from bibr_tui.ui.screens.modals import CardScreen


def game_screen(app) -> GameScreen:
    for s in reversed(app.screen_stack):
        if isinstance(s, GameScreen):
            return s
    raise AssertionError(f"no game screen in {app.screen_stack}")


async def press(pilot, app, keys) -> None:
    """Key presses through the terminal driver, exactly as Pilot sends them, but one wait for all
    of a tick's keys instead of two per key (Pilot's press waits ≥ 40 ms per key)."""
    for key in keys:
        app._driver.send_message(events.Key(key, key if len(key) == 1 else None))
    await pilot.pause()


async def settle(pilot, app) -> None:
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


async def play_demonstration(pilot, app, seed: int = 0) -> None:
    screen = game_screen(app)
    live = screen.live
    assert live is not None and screen.phase == "ready"
    demo = ScriptedDemonstrator(screen.world, live.demonstrated, live.policies, seed=seed)
    while screen.live is live:
        heads = demo.headings(live.positions, (live.headings[0], live.headings[1]))
        keys = [KEYS[i][heads[i]] for i in live.demonstrated if heads[i] is not None and heads[i] != live.headings[i]]
        if keys:
            await press(pilot, app, keys)
        app.advance(1)
    await settle(pilot, app)


async def play_round(pilot, app, seed: int = 0) -> None:
    """From a round card to the result card dismissed."""
    screen = game_screen(app)
    assert isinstance(app.screen, CardScreen)
    await pilot.press("enter")
    n = 0
    while screen.phase == "ready":
        await play_demonstration(pilot, app, seed + n)
        n += 1
    await settle(pilot, app)
    assert screen.phase == "rollout", screen.phase
    while screen.phase == "rollout":
        app.advance(1)
    await pilot.pause()
    assert isinstance(app.screen, CardScreen)  # the result card
    await pilot.press("enter")
    await pilot.pause()


async def play_game(pilot, app, seed: int = 0) -> None:
    screen = game_screen(app)
    k = 0
    while screen.phase != "over":
        await play_round(pilot, app, seed + 100 * k)
        k += 1
