"""The study app end to end, headless with Pilot and the manual clock."""

from __future__ import annotations

import json

import pytest

from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui.app import AppConfig, create_app
from bibr_tui.ui.screens.modals import CardScreen, QuitScreen
from bibr_tui.ui.screens.survey import SurveyScreen, ThanksScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen, WelcomeScreen
from ui_driver import game_screen, play_game


def config(data_dir, **kw):
    base = dict(protocol=factorial(), data_dir=data_dir, seed=3, manual_clock=True)
    return AppConfig(**{**base, **kw})


def play_app(data_dir, method="bibr", map_name="symmetric", **kw):
    """The app as `bibr-tui play MAP --method METHOD` builds it, on the manual clock."""
    return create_app(config(data_dir, protocol=play(map_name, method), condition=method, skip_welcome=True, **kw))


def session_files(data_dir):
    return sorted((data_dir / "sessions").glob("*.json"))


async def answer_survey(pilot, app, comments=("", "")):
    assert isinstance(app.screen, SurveyScreen)
    for k, comment in enumerate(comments):
        app.screen.query_one(f"#rating{k}").focus()
        await pilot.press(str(k + 2))
        app.screen.query_one(f"#comment{k}").focus()
        if comment:
            await pilot.press(*list(comment)) if all(len(c) == 1 and c.isalnum() for c in comment) else None
            app.screen.query_one(f"#comment{k}").value = comment
    await pilot.click("#submit")
    await pilot.pause()


@pytest.mark.parametrize("condition", ["bibr", "joint"])
async def test_a_whole_study_session_from_welcome_to_thank_you(condition, data_dir, session_validator):
    app = create_app(config(data_dir, condition=condition, participant="p-e2e"))
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        await pilot.click("#start")
        await pilot.pause()
        assert isinstance(app.screen, InstructionsScreen)
        await pilot.press("enter")
        await pilot.pause()
        for n in range(3):  # practice, then the two games
            await play_game(pilot, app, seed=10 * n)
            await pilot.pause()
            if n < 2:
                assert isinstance(app.screen, CardScreen), "a card names the next game"
                await pilot.press("enter")
                await pilot.pause()
        await answer_survey(pilot, app, comments=("fine", "[bold]hard[/] [link=http://x]x[/link]"))
        assert isinstance(app.screen, ThanksScreen)
        shown = app.screen.query_one("#session-path").render()
        assert str(session_files(data_dir)[0]) in str(shown)
    (path,) = session_files(data_dir)
    record = json.loads(path.read_text())
    session_validator.validate(record)
    assert record["condition"] == condition and record["protocol"] == "factorial"
    assert [g["label"] for g in record["games"]][0] == "practice"
    assert sorted(g["label"] for g in record["games"][1:]) == ["asymmetric", "symmetric"]
    assert [g["practice"] for g in record["games"]] == [True, False, False]
    assert all(g["method"] == condition for g in record["games"])
    assert len(record["games"][0]["rounds"]) == 1, "practice is one round"
    assert all(g["status"] == "succeeded" for g in record["games"][1:])
    assert record["survey"]["ratings"] == {record["games"][1]["label"]: 2, record["games"][2]["label"]: 3}
    assert "[bold]hard[/] [link=http://x]x[/link]" in record["survey"]["comments"].values()
    assert record["finished_at"] is not None


async def test_play_runs_one_game_without_survey(data_dir, session_validator):
    app = create_app(config(data_dir, protocol=play("asymmetric", "joint"), condition="joint", skip_welcome=True))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        await play_game(pilot, app)
        await pilot.pause()
        assert isinstance(app.screen, ThanksScreen)
    record = json.loads(session_files(data_dir)[0].read_text())
    session_validator.validate(record)
    assert record["protocol"] == "play" and record["survey"] is None and len(record["games"]) == 1


async def test_the_same_seed_and_keys_give_the_same_session(data_dir, tmp_path):
    records = []
    for k in range(2):
        d = tmp_path / f"d{k}"
        app = create_app(config(d, protocol=play("symmetric", "bibr"), condition="bibr", skip_welcome=True,
                                participant="same"))
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            await pilot.press("enter")
            await pilot.pause()
            await play_game(pilot, app)
        rec = json.loads(session_files(d)[0].read_text())
        for key in ("session_id", "started_at", "finished_at"):
            rec.pop(key)
        records.append(rec)
    assert records[0] == records[1]


async def start_play(pilot, app):
    await pilot.pause()
    await pilot.press("enter")  # instructions
    await pilot.pause()
    await pilot.press("enter")  # round card
    await pilot.pause()
    return game_screen(app)


async def test_bibr_keys_of_the_automatic_agent_only_show_a_hint(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("left", "up")
        await pilot.pause()
        assert screen.phase == "ready" and screen.live.headings == [None, None]
        assert any("moves by itself" in n.message for n in app._notifications)
        await pilot.press("D")  # Shift / Caps Lock work too
        assert screen.phase == "running" and screen.live.headings[0] == "right"


async def test_the_last_key_inside_a_tick_wins_and_there_is_no_queue(data_dir):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d", "s", "d", "down", "left")
        app.advance(1)
        t = screen.live.ticks[0]
        assert t.actions == ("right", "left")
        app.advance(1)
        assert screen.live.ticks[1].actions == ("right", "left"), "headings stay latched"


async def test_restart_keeps_the_partial_demonstration_as_abandoned(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(3)
        await pilot.press("r")
        await pilot.pause()
        demos = screen.game.current_round.demonstrations
        assert [d.status for d in demos] == ["abandoned"] and len(demos[0].ticks) == 3
        assert screen.phase == "ready" and screen.game.demonstrations_needed == 5
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["games"][0]["rounds"][0]["demonstrations"][0]["status"] == "abandoned"


async def test_a_demonstration_over_the_time_limit_times_out_and_is_repeated(data_dir):
    app = play_app(data_dir, tick_ms=100, time_limit_s=1.0)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("w")  # push against the wall
        app.advance(10)
        await pilot.pause()
        demos = screen.game.current_round.demonstrations
        assert [d.status for d in demos] == ["timed_out"] and demos[0].metrics.bumps[0] == 10
        assert screen.phase == "ready" and screen.game.demonstrations_needed == 5


async def test_pause_stops_the_clock(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(2)
        await pilot.press("p")
        app.advance(5)
        assert len(screen.live.ticks) == 2
        await pilot.press("p")
        app.advance(1)
        assert len(screen.live.ticks) == 3


async def test_quit_asks_first_and_keeps_the_partial_demonstration(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(2)
        await pilot.press("ctrl+q")
        await pilot.pause()
        assert isinstance(app.screen, QuitScreen)
        await pilot.press("n")
        await pilot.pause()
        assert app.screen is screen
        await pilot.press("ctrl+q")
        await pilot.pause()
        await pilot.press("y")
        await pilot.pause()
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["games"][0]["rounds"][0]["demonstrations"][0]["status"] == "abandoned"
    assert record["finished_at"] is None


async def test_a_too_small_terminal_says_what_size_is_needed_and_pauses(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(1)
        await pilot.resize_terminal(50, 15)
        await pilot.pause()
        assert screen.ticker.paused
        text = str(screen.query_one("#too-small").render())
        assert "66 x 17" in text and "50 x 15" in text
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert not screen.ticker.paused, "manual clock: the countdown is immediate"
        app.advance(1)
        assert len(screen.live.ticks) == 2


async def test_larger_terminals_get_larger_cells(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(200, 50)) as pilot:
        screen = await start_play(pilot, app)
        assert screen.maze.cell_size == (6, 3)
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert screen.maze.cell_size == (2, 1)


async def test_participant_ids_with_markup_are_refused_and_shown_literally(data_dir):
    app = create_app(config(data_dir))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        inp = app.screen.query_one("#participant")
        inp.value = "[bold]x[/]"
        await pilot.click("#start")
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        assert "That id cannot be used" in str(app.screen.query_one("#pid-error").render())
        assert session_files(data_dir) == []


async def test_survey_text_with_markup_is_shown_and_stored_literally(data_dir):
    app = create_app(config(data_dir, participant="lit"))
    literal = "[bold]hard[/] [link=https://example.org]x[/link]"
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        app.start_run("lit")
        await pilot.pause()
        app.after_games()
        await pilot.pause()
        survey = app.screen
        for k in range(2):
            survey.query_one(f"#rating{k}").focus()
            await pilot.press("4")
        box = survey.query_one("#comment0")
        box.focus()
        box.value = literal
        await pilot.pause()
        shown = app.export_screenshot().replace("&#160;", " ")
        assert "[bold]hard[/]" in shown
        await pilot.click("#submit")
        await pilot.pause()
    record = json.loads(session_files(data_dir)[0].read_text())
    assert literal in record["survey"]["comments"].values()
