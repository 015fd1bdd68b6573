"""The moving frame, frame by frame: what the screen shows at every tick of two recorded joint
demonstrations (and the rollout after them) equals the frames recorded before the repaint was made
cheaper (issue 27 item 1), and the bytes sent for them are no more than then.

The demonstrations are a fixed key script (tests/data/frames/joint_symmetric_keys.json: the keys
the scripted demonstrator pressed, by tick), so a change to the demonstrator does not move them.
Re-record (only for an intended change of the picture, then look at the frames):
``BIBR_RECORD_FRAMES=1 python -m pytest tests/app/test_moving_frames.py``.
"""

from __future__ import annotations

import json
import os

import pytest

from bibr_tui.study.protocol import play
from helpers import make_app
from screen_frames import DATA, load_frames, recording, save_frames
from ui_driver import game_screen, press, settle

KEYS = DATA / "joint_symmetric_keys.json"
RECORD = bool(os.environ.get("BIBR_RECORD_FRAMES"))


async def _frames(tmp_path, size: tuple[int, int], rollout: bool) -> tuple[list, int, set[int]]:
    """The frames after each tick, the bytes sent for them (the ticks' own updates: not the cards' or
    the learning indicator's, which pulses as long as learning takes), and the frames that depend on
    timing (a demonstration's last: "Demo 2/2", "Learning" or "Rollout" in the title, the HUD's counts,
    the maze, as fast as learning goes in its thread)."""
    script = json.loads(KEYS.read_text())
    # bumps per tick, as when the frames were recorded (`play` counts per hit since): the HUD's figures
    app = make_app(protocol=play("symmetric", "joint", demos_per_round=len(script), max_rounds=1,
                                 bump_count="tick"),
                   data_dir=tmp_path, seed=5, participant="frames", condition="joint", skip_welcome=True)
    frames = []
    sent = 0
    racy: set[int] = set()
    async with app.run_test(size=size) as pilot:
        with recording(app, *size) as term:
            await pilot.pause()
            await pilot.press("enter", "enter")
            await pilot.pause()
            screen = game_screen(app)
            for demo in script:
                live, keys = screen.live, {int(k): v for k, v in demo.items()}
                k = 0
                while screen.live is live:
                    before = term.bytes
                    if k in keys:
                        await press(pilot, app, keys[k])
                    app.advance(1)
                    await pilot.pause()
                    frames.append(term.frame())
                    sent += term.bytes - before
                    k += 1
                    if screen.live is not live:  # the last tick: the screen races with learning's thread
                        # (the title, the HUD's counts or the rollout's "auto: 0", the maze cleared or not)
                        racy.add(len(frames) - 1)
                await settle(pilot, app)
            if rollout:
                assert screen.phase == "rollout"
                # the session saved and the rollout's first frame on screen before its ticks are counted
                # (otherwise the first frame caught the title as it was while learning, or not, by timing)
                await app.saved()
                await pilot.pause()
                await pilot.pause()
                while screen.phase == "rollout":
                    before = term.bytes
                    app.advance(1)
                    await pilot.pause()
                    frames.append(term.frame())
                    sent += term.bytes - before
    return frames, sent, racy


# 160x48 is slow (docs/testing.md, "Markers"): 80x24 holds the same rule in the README's line
@pytest.mark.parametrize(("size", "rollout"), [pytest.param((80, 24), True, id="80x24"),
                                             pytest.param((160, 48), False, id="160x48", marks=pytest.mark.slow)])
async def test_every_frame_equals_the_recorded_one(tmp_path, monkeypatch, size, rollout):
    # the learning indicator's dots pulse with the wall clock: stopped, so a frame is the same every run
    monkeypatch.setattr("textual.widgets._loading_indicator.time", lambda: 0.0)
    frames, sent, racy = await _frames(tmp_path, size, rollout)
    golden = DATA / f"joint_symmetric_{size[0]}x{size[1]}.json.gz"
    if RECORD:
        save_frames(golden, frames, bytes=sent)
    want = load_frames(golden)
    assert len(frames) == len(want["frames"])
    assert len(racy) == 2, racy  # one per demonstration (two): the only frames not compared
    for i, (got, exp) in enumerate(zip(frames, want["frames"])):
        if i in racy:  # a demonstration's last tick: title, HUD and maze race with learning's thread
            continue
        if got != exp:
            j = next(j for j, (a, b) in enumerate(zip(got, exp)) if a != b)
            what = "text" if j % 2 == 0 else "styles"
            pytest.fail(f"frame {i}, line {j // 2} ({what}) differs:\n{got[j]}\nwas\n{exp[j]}")
    # The bytes vary with timing: Textual's screen also repaints on its own timer, which splits a tick's
    # changes into one update or two (about 1 % on a quiet machine; a clean clone's loaded CI sent 47 %
    # more at 160x48). Bytes per second are a benchmark's (bytes_per_s_moving, docs/benchmarks.md); here
    # only a gross regression fails, such as the whole screen sent every tick (several times the recording).
    assert sent <= want["bytes"] * 2, f"{sent} bytes sent, {want['bytes']} when recorded"
