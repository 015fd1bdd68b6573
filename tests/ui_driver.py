"""Drive the real app with Pilot, pressing only keys the scripted demonstrator would press (or a
fixed key script), on the manual clock."""

from __future__ import annotations

import math

from textual import events

from bibr_tui.ui.animation import rollout_stride
from bibr_tui.ui.app import FLOW
from bibr_tui.ui.autopilot import Autopilot
from bibr_tui.ui.screens.game import ROUNDS, GameScreen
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
        app.post_message(events.Key(key, key if len(key) == 1 else None))
    await pilot.pause()


async def settle(pilot, app) -> None:
    """Wait until the app is idle: every worker done but the study flow's and a game's round flow (which
    run to the end)."""
    await pilot.pause()
    others = [w for w in app.workers if w.group not in (FLOW, ROUNDS)]
    if others:  # (an empty list would mean every worker to wait_for_complete)
        await app.workers.wait_for_complete(others)
    await pilot.pause()


#: the most ticks :func:`play_demonstration` runs (5 minutes of 20 ms ticks): a demonstration whose keys
#: never start it (keys its map does not know) has no time limit on the manual clock, and would run forever
MAX_DEMO_TICKS = 15_000


async def play_demonstration(pilot, app, seed: int = 0) -> None:
    screen = game_screen(app)
    live = screen.live
    assert live is not None and screen.phase == "ready"
    autopilot = Autopilot(screen.world, live, seed=seed)
    for _ in range(MAX_DEMO_TICKS):
        if screen.live is not live:
            break
        keys = autopilot.keys()
        if keys:
            await press(pilot, app, keys)
        app.advance(1)
    else:
        raise AssertionError(f"the demonstration did not end in {MAX_DEMO_TICKS} ticks (started: {live.started}; "
                             "do the scripted demonstrator's QWERTY keys steer on this key map?)")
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
    await play_rollout(pilot, app)
    assert isinstance(app.screen, CardScreen)  # the result card
    await pilot.press("enter")
    await pilot.pause()


async def play_game(pilot, app, seed: int = 0) -> None:
    screen = game_screen(app)
    k = 0
    while screen.phase != "over":
        await play_round(pilot, app, seed + 100 * k)
        k += 1


async def play_rollout(pilot, app) -> int:
    """Run the rollout animation to its result card; returns the clock ticks it took, which must be
    the rollout's ticks shown ``rollout_stride`` at a time."""
    screen = game_screen(app)
    assert screen.phase == "rollout", screen.phase
    n = len(screen.rollout_ep.ticks)
    already = screen.ticker.k
    frames = 0
    while screen.phase == "rollout":
        app.advance(1)
        frames += 1
    assert already + frames == math.ceil(n / rollout_stride(n, screen.study.tick_ms)), (already, frames, n)
    await pilot.pause()
    return frames


#: The left block's shortest way on ``symmetric`` in the pixel world, as (key, ticks): right along
#: row 0 to column 3 (x 6 → 96), down to row 3, right to column 6, down to row 7, right into the goal
#: (7, 7), which it is inside of after 12 of the last 15 ticks: 207 ticks, 4 turns.
LEFT_PATH_SYMMETRIC = [("d", 45), ("s", 45), ("d", 45), ("s", 60), ("d", 15)]


async def play_keys(pilot, app, script) -> None:
    """Press each key of ``script`` and run its number of ticks (fewer if the demonstration ends)."""
    screen = game_screen(app)
    live = screen.live
    for key, ticks in script:
        await press(pilot, app, [key])
        for _ in range(ticks):
            if screen.live is not live:
                break
            app.advance(1)
    await settle(pilot, app)


async def welcome_to_first_card(pilot, app) -> None:
    """From the welcome screen (its suggested participant id) through the instructions to the first
    round's card."""
    from bibr_tui.ui.screens.welcome import InstructionsScreen, WelcomeScreen

    await pilot.pause()
    assert isinstance(app.screen, WelcomeScreen)
    await pilot.click("#start")
    await pilot.pause()
    assert isinstance(app.screen, InstructionsScreen)
    await pilot.press("enter")
    await pilot.pause()
    assert isinstance(app.screen, CardScreen), "the first round's card"


async def to_first_key(pilot, app):
    """From the instructions through the round card to a demonstration waiting for its first key."""
    await pilot.pause()
    await pilot.press("enter")  # instructions
    await pilot.pause()
    await pilot.press("enter")  # round card
    await pilot.pause()
    screen = game_screen(app)
    assert screen.phase == "ready"
    return screen


async def halfway_between_cells(pilot):
    """Joint play on symmetric: the left block right to column 3 (45 ticks of 2 px), then 8 ticks
    down, the right block 8 ticks left: both are halfway between two cells (16 px of 30 over),
    the left one across rows 0 and 1, the right one across columns 8 and 9 (the keys are the same
    letters on QWERTY and AZERTY: d, s)."""
    await pilot.pause()
    await pilot.press("enter", "enter")
    await pilot.pause()
    await pilot.press("d")
    pilot.app.advance(45)
    await pilot.press("s", "left")
    pilot.app.advance(8)
    await pilot.pause()
    assert game_screen(pilot.app).live.positions == ((96, 22), (260, 6))
