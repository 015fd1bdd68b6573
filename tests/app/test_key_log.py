"""The key log is complete (issue 21, item 2): every key press that reaches the game screen during a
demonstration is logged with what became of it (docs/data-format.md, ``keys``), and a key pressed
during a pause or a countdown is never applied when it ends. Through the real app with Pilot: the
manual clock, and the real clock where the countdown needs it (the manual clock's is immediate)."""

from __future__ import annotations

import asyncio
import csv
import json
from importlib.resources import files
from pathlib import Path

import pytest
from textual import events

from bibr_tui.cli import main
from bibr_tui.records.episodes import episode_refs, find_episode
from bibr_tui.records.store import SessionStore
from bibr_tui.records.views import SessionRecord
from bibr_tui.study.game import Game
from bibr_tui.study.protocol import parse_protocol, play
from bibr_tui.study.simulate import NoiseModel, simulate
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.replay_app import ReplayApp
from bibr_tui.ui.screens import game as game_module
from bibr_tui.ui.screens.game import Hold
from bibr_tui.ui.screens.modals import CardScreen
from bibr_tui.ui.screens.replay import ReplayScreen
from bibr_tui.world.episode import KEY_OUTCOMES, Episode, check_replay
from bibr_tui.world.motion import make_world, world_for_record
from builders import LANES, session_files
from helpers import make_app
from ui_driver import play_demonstration, press, settle
from ui_driver import to_first_key as start


def play_app(data_dir, method: str, demos_per_round: int = 5, **kw):
    """``bibr-tui play symmetric --method METHOD``, seed 3."""
    return make_app(protocol=play("symmetric", method, demos_per_round=demos_per_round), data_dir=data_dir, seed=3,
                    condition=method, skip_welcome=True, participant="keys", **kw)


def logged(live) -> list[tuple[float, str, str]]:
    return [(k["t_ms"], k["key"], k["outcome"]) for k in live.recorder.keys]


async def until(condition, what: str) -> None:
    """Wait for ``condition`` on the real clock (bounded: a broken app fails, it does not hang)."""
    for _ in range(4000):
        if condition():
            return
        await asyncio.sleep(0.005)
    raise AssertionError(f"never: {what}")


def first_demonstration(data_dir) -> dict:
    return json.loads(session_files(data_dir)[0].read_text())["games"][0]["rounds"][0]["demonstrations"][0]


async def test_bibr_round_1_keys_of_the_other_block_are_logged_as_not_taught(data_dir, session_validator):
    app = play_app(data_dir, "bibr")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["left", "up"])  # before the clock starts: logged at 0 ms
        assert screen.phase == "ready" and screen.live.headings == [None, None]
        await press(pilot, app, ["d"])
        app.advance(2)
        await press(pilot, app, ["down"])
        app.advance(1)
        assert screen.live.headings == ["right", None]
        assert logged(screen.live) == [(0.0, "left", "not_taught"), (0.0, "up", "not_taught"),
                                       (0.0, "d", "applied"), (40.0, "down", "not_taught")]
        await pilot.press("r")  # the partial demonstration is saved as abandoned, its key log with it
        await settle(pilot, app)
    demo = first_demonstration(data_dir)
    assert [k["outcome"] for k in demo["keys"]] == ["not_taught", "not_taught", "applied", "not_taught", "command"]
    assert demo["keys"][-1] == {"t_ms": 60.0, "key": "r", "outcome": "command"}
    session_validator.validate(json.loads(session_files(data_dir)[0].read_text()))


async def test_a_key_during_a_pause_is_logged_as_paused_and_not_applied_when_it_ends(data_dir):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d", "left"])
        app.advance(2)
        await pilot.press("p")
        assert screen.holds.reasons == {Hold.USER}
        await press(pilot, app, ["s", "up"])  # a turn for each block while paused
        await pilot.press("p")  # resume (the manual clock's countdown is immediate)
        assert not screen.holds
        app.advance(3)
        live = screen.live
        assert live.headings == ["right", "left"], "the headings are those from before the pause"
        assert [t.actions for t in live.ticks] == [("right", "left")] * 5
        assert logged(live) == [(0.0, "d", "applied"), (0.0, "left", "applied"), (40.0, "p", "command"),
                                (40.0, "s", "paused"), (40.0, "up", "paused"), (40.0, "p", "command")]


async def test_a_too_small_terminal_holds_the_keys_too(data_dir):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d"])
        app.advance(1)
        await pilot.resize_terminal(50, 15)
        await pilot.pause()
        await press(pilot, app, ["s"])
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        app.advance(1)
        assert screen.live.headings == ["right", None]
        assert logged(screen.live)[-1] == (20.0, "s", "paused")

async def test_p_does_not_resume_the_blocks_while_the_terminal_is_too_small(data_dir):
    """Found when the pause reasons became a set: p, then the terminal made too small, then p again resumed
    the blocks behind the too-small notice (the pause had one reason, and p's replaced the resize's)."""
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d"])
        app.advance(1)
        await pilot.press("p")
        await pilot.resize_terminal(50, 15)
        await pilot.pause()
        await pilot.press("p")
        at = len(screen.live.ticks)
        app.advance(3)
        assert screen.ticker.paused and len(screen.live.ticks) == at, "held while the maze is not shown"
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        app.advance(3)  # (the manual clock skips the countdown)
        assert len(screen.live.ticks) == at + 3
        await pilot.press("r")
        await settle(pilot, app)


@pytest.mark.parametrize("cause", ["p", "stall"])
async def test_a_key_during_the_countdown_is_logged_and_not_applied_when_it_ends(data_dir, monkeypatch, cause):
    """The real clock (the countdown of ``p`` and of a stall are the same). The stall is made as the
    ticker makes one — it pauses itself and calls ``on_stall`` (tests/system/test_stalls.py blocks the loop
    for a real one)."""
    monkeypatch.setattr(game_module, "COUNTDOWN_STEP_S", 0.15)
    app = play_app(data_dir, "joint", manual_clock=False)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d", "left"])
        await until(lambda: len(screen.live.ticks) >= 2, "two ticks")
        if cause == "p":
            await pilot.press("p")
            await pilot.press("p")
        else:
            screen.ticker.pause()
            screen._on_stall(screen.ticker.now_ms(), 150.0)
        assert screen.holds.reasons == {Hold.COUNTDOWN} and screen.ticker.paused
        at = len(screen.live.ticks)
        await press(pilot, app, ["s", "up"])
        await until(lambda: not screen.holds, "the countdown ends")
        await until(lambda: len(screen.live.ticks) >= at + 2, "two ticks after the countdown")
        live = screen.live
        assert live.headings == ["right", "left"], "the headings are those from before the countdown"
        assert {t.actions for t in live.ticks} == {("right", "left")}
        held = [k for k in live.recorder.keys if k["key"] in ("s", "up")]
        assert [k["outcome"] for k in held] == ["countdown", "countdown"]
        await pilot.press("r")
        await settle(pilot, app)


async def test_a_key_just_after_a_demonstration_is_logged_as_settle(data_dir, monkeypatch):
    monkeypatch.setattr(game_module, "SETTLE_S", 60.0)  # (0.6 s in the app: long enough for any machine here)
    app = play_app(data_dir, "joint", manual_clock=False)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d"])
        await pilot.press("r")
        await settle(pilot, app)
        assert screen.phase == "ready"
        await press(pilot, app, ["s"])
        assert screen.phase == "ready" and screen.live.headings == [None, None]
        assert logged(screen.live) == [(0.0, "s", "settle")]


async def test_other_keys_are_logged_by_name_and_ctrl_shortcuts_are_not(data_dir, session_validator):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["x", "ctrl+y"])
        await press(pilot, app, ["d"])
        app.advance(1)
        # a lone surrogate (a browser can send one) would make the file unwritable as UTF-8: escaped
        await press(pilot, app, ["escape", "tab", "f5", "\ud800", "ctrl+z"])
        assert logged(screen.live) == [(0.0, "x", "unknown"), (0.0, "d", "applied"), (20.0, "escape", "unknown"),
                                       (20.0, "tab", "unknown"), (20.0, "f5", "unknown"),
                                       (20.0, "\\ud800", "unknown")]
        assert screen.live.headings == ["right", None]
        await pilot.press("r")
        await settle(pilot, app)
    rec = json.loads(session_files(data_dir)[0].read_text(encoding="utf-8"))
    session_validator.validate(rec)
    assert [k["key"] for k in rec["games"][0]["rounds"][0]["demonstrations"][0]["keys"]] == [
        "x", "d", "escape", "tab", "f5", "\\ud800", "r"]


async def test_the_help_key_is_logged_as_a_command(data_dir):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d"])
        app.advance(1)
        await pilot.press("question_mark")
        assert app.screen is not screen and screen.holds.reasons == {Hold.MODAL}
        await pilot.press("escape")  # closes the help, on the help screen: not the game's key
        await pilot.pause()
        assert app.screen is screen
        assert logged(screen.live) == [(0.0, "d", "applied"), (20.0, "question_mark", "command")]


async def test_help_opened_during_a_countdown_holds_the_game_until_it_is_closed(data_dir, monkeypatch):
    """Found in review: the countdown (after p, a resize, a stall) went on under the help screen, and the game
    ran there unseen (51 ticks in 1 s), the keys going to the help, not into the key log."""
    # a countdown of 3 × 0.3 s: long beside a key press under load (a CI run missed one of 3 × 0.05 s)
    monkeypatch.setattr(game_module, "COUNTDOWN_STEP_S", 0.3)
    app = play_app(data_dir, "joint", manual_clock=False)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d", "left"])
        await until(lambda: len(screen.live.ticks) >= 2, "two ticks")
        await pilot.press("p")
        await pilot.press("p")
        assert screen.holds.reasons == {Hold.COUNTDOWN}
        await pilot.press("question_mark")
        await pilot.pause()
        at = len(screen.live.ticks)
        await asyncio.sleep(1.5)  # longer than the whole countdown
        assert app.screen is not screen and screen.ticker.paused and screen.holds.reasons == {Hold.MODAL}
        assert len(screen.live.ticks) == at, "no tick under the help screen"
        await pilot.press("escape")
        await until(lambda: screen.holds.reasons == {Hold.COUNTDOWN}, "a countdown again, the game in view")
        await until(lambda: not screen.holds and len(screen.live.ticks) > at, "the game goes on")
        assert screen.live.headings == ["right", "left"]
        await pilot.press("r")
        await settle(pilot, app)

async def test_losing_the_focus_during_a_countdown_holds_the_game_until_it_is_back(data_dir, monkeypatch):
    """Found when the pause reasons became a set: the window lost the focus during a countdown (after p, a
    resize, a stall), and the countdown ran on and the game went on unseen, its keys going elsewhere."""
    monkeypatch.setattr(game_module, "COUNTDOWN_STEP_S", 0.3)
    app = play_app(data_dir, "joint", manual_clock=False)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        message = screen.query_one("#message")
        await press(pilot, app, ["d", "left"])
        await until(lambda: len(screen.live.ticks) >= 2, "two ticks")
        await pilot.press("p")
        await pilot.press("p")
        assert "Moving again in" in str(message.render())
        app.post_message(events.AppBlur())
        await pilot.pause()
        at = len(screen.live.ticks)
        await asyncio.sleep(1.5)  # longer than the whole countdown
        assert screen.ticker.paused and len(screen.live.ticks) == at, "no tick while the window is not in front"
        assert "not in front" in str(message.render())
        app.post_message(events.AppFocus())
        await until(lambda: "Moving again in" in str(message.render()), "a countdown, the window in front")
        await until(lambda: not screen.ticker.paused and len(screen.live.ticks) > at, "the game goes on")
        await pilot.press("r")
        await settle(pilot, app)


async def test_a_rollout_skipped_while_paused_leaves_no_pause_behind(data_dir):
    """Found when the round flow became one coroutine: p during a rollout, then Enter to skip it: the pause
    outlived the rollout, and every key of the next round's first demonstration was logged as paused, none
    applied (under a start prompt that did not say so)."""
    app = play_app(data_dir, "bibr", demos_per_round=1)  # (one a round: the rule is the pause's, not the policy's)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        n = 0
        while screen.phase == "ready":
            await play_demonstration(pilot, app, seed=n)
            n += 1
        assert screen.phase == "rollout"
        app.advance(2)
        await pilot.press("p")
        assert screen.ticker.paused
        await pilot.press("enter")  # skip the rest: the result card
        await pilot.pause()
        assert isinstance(app.screen, CardScreen) and not screen.game.over
        await pilot.press("enter")  # the result card
        await pilot.pause()
        await pilot.press("enter")  # round 2's card: the right block's turn
        await pilot.pause()
        assert screen.phase == "ready" and screen.game.current_round.index == 2
        await press(pilot, app, ["left"])
        assert logged(screen.live) == [(0.0, "left", "applied")]
        assert screen.phase == "running"
        await pilot.press("r")
        await settle(pilot, app)


def test_a_key_of_a_block_already_home_is_logged_as_done():
    """Core: joint on LANES (cells), the left block home after 4 ticks right."""
    g = Game(make_world(LANES, "cells"), "joint", label="x", seed=1, index=1)
    live = g.new_demonstration()
    assert live.press("d", 0.0) == "applied"
    for k in range(1, 5):
        live.tick(100.0 * k)
    assert live.recorder.done(0)
    assert live.press("s", 450.0) == "done"
    assert live.headings[0] == "right" and live.recorder.keys[-1] == {"t_ms": 450.0, "key": "s", "outcome": "done"}
    with pytest.raises(ValueError, match="press"):
        live.note("d", 460.0, "applied")


def test_the_schema_names_every_outcome():
    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text())
    keys = schema["$defs"]["demonstration"]["properties"]["keys"]
    assert tuple(keys["items"]["properties"]["outcome"]["enum"]) == KEY_OUTCOMES


# --- records from before the outcome -----------------------------------------------------------------

SMALL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 1
[[games]]
label = "one"
map = "pilot"
"""


def read_csv(path: Path) -> list[dict]:
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture()
def old_and_new(tmp_path) -> tuple[Path, dict, dict]:
    """A simulated session as this version writes it, and a copy without ``outcome`` (an older record)."""
    store = SessionStore(tmp_path / "data")
    [path] = simulate(parse_protocol(SMALL, "<protocol>"), store, participants=1, seed=2, noise=NoiseModel(),
                      condition="bibr")
    new = json.loads(Path(path).read_text())
    old = json.loads(Path(path).read_text())
    old.update(session_id="old_20250101T000000Z_abcdef", participant_id="old")
    for g in old["games"]:
        for r in g["rounds"]:
            for d in r["demonstrations"]:
                for k in d["keys"]:
                    k.pop("outcome", None)
    (store.sessions_dir / f"{old['session_id']}.json").write_text(json.dumps(old), encoding="utf-8")
    return store.data_dir, old, new


def test_export_carries_the_outcome_and_an_older_record_exports_without_it(old_and_new, tmp_path, session_validator):
    data, old, new = old_and_new
    session_validator.validate(old)
    assert main(["export", str(tmp_path / "out"), "--data-dir", str(data), "--include-simulated"]) == 0
    keys = read_csv(tmp_path / "out" / "keys.csv")
    by_session = {sid: [k for k in keys if k["session_id"] == sid] for sid in (old["session_id"], new["session_id"])}
    n_new = sum(len(d["keys"]) for g in new["games"] for r in g["rounds"] for d in r["demonstrations"])
    assert len(by_session[old["session_id"]]) == len(by_session[new["session_id"]]) == n_new > 0
    assert {k["outcome"] for k in by_session[old["session_id"]]} == {""}, "an older record: no outcome"
    assert {k["outcome"] for k in by_session[new["session_id"]]} == {"applied"}
    episodes = [e for e in read_csv(tmp_path / "out" / "episodes.csv") if e["kind"] == "demonstration"]
    assert {e["n_keys_applied"] for e in episodes if e["session_id"] == old["session_id"]} == {""}
    assert all(e["n_keys_applied"] == e["n_keys"] for e in episodes if e["session_id"] == new["session_id"])


async def test_an_older_record_replays_tick_for_tick(old_and_new):
    _, old, _ = old_and_new
    refs = [ref for ref in episode_refs(SessionRecord.of(old)) if ref.kind == "demonstration"]
    for ref in refs:
        game, _rnd, ep = find_episode(SessionRecord.of(old), ref.game, ref.round, ref.episode)
        assert check_replay(world_for_record(game.raw), Episode.from_json(ep.raw)) == []
    ref = refs[0]
    game, _rnd, ep = find_episode(SessionRecord.of(old), ref.game, ref.round, ref.episode)
    episode = Episode.from_json(ep.raw)
    app = ReplayApp(old, game=ref.game, round=ref.round, episode=ref.episode, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        assert isinstance(screen, ReplayScreen)
        for k in range(1, len(episode.ticks) + 1):
            screen.action_step(1)
            expected = episode.ticks[k].positions if k < len(episode.ticks) else episode.final_positions
            assert screen.frame == k and screen.query_one(MazeView).positions == expected, k


async def test_a_countdown_begun_again_ends_the_earlier_ones_steps(data_dir, monkeypatch):
    """The help opened and closed within one step of a countdown: the countdown begins again, and the first
    one's pending step must not count too (before, both chains ran and the new countdown ended in half its
    time). The steps' timers are caught, not waited for."""
    app = play_app(data_dir, "joint", manual_clock=False)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start(pilot, app)
        await press(pilot, app, ["d", "left"])
        await until(lambda: len(screen.live.ticks) >= 2, "two ticks")
        steps = []
        monkeypatch.setattr(screen, "set_timer", lambda delay, callback: steps.append(callback))
        await pilot.press("p", "p")  # paused, then a countdown: its first step shown, the next one pending
        await pilot.press("question_mark")
        await pilot.press("escape")  # the help closed before the first countdown's next step
        await pilot.pause()
        assert app.screen is screen and screen.holds.reasons == {Hold.COUNTDOWN} and len(steps) == 2
        assert screen.holds.countdown == game_module.COUNTDOWN_STEPS - 1
        steps[0]()  # the first countdown's step comes due: it must not count
        assert screen.holds.countdown == game_module.COUNTDOWN_STEPS - 1 and len(steps) == 2, "only the new countdown counts"
        steps[1]()
        assert screen.holds.countdown == game_module.COUNTDOWN_STEPS - 2 and len(steps) == 3
        monkeypatch.undo()
        await pilot.press("r")
        await settle(pilot, app)
