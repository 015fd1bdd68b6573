"""Kiosk mode, the web transport and the pause when the window or tab loses the focus (issue: the
study in a browser). The server itself is tested in test_serve.py / test_browser.py."""

from __future__ import annotations

import json
from pathlib import Path

from textual import events

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import factorial, play
from bibr_tui.study.run import StudyRun
from bibr_tui.ui.screens.game import Hold
from bibr_tui.ui.screens.welcome import WelcomeScreen
from builders import session_files
from helpers import make_app
from ui_driver import LEFT_PATH_SYMMETRIC, game_screen, press, settle


def unfinished_session(data_dir) -> str:
    run = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="someone-else", seed=1, condition="joint")
    run.next_game()
    run.save()
    run.close()
    return run.session.session_id


async def test_kiosk_welcome_shows_nothing_of_other_sessions(data_dir):
    sid = unfinished_session(data_dir)
    for kiosk in (False, True):
        app = make_app(protocol=factorial(), data_dir=data_dir, kiosk=kiosk)
        async with app.run_test(size=(100, 40)) as pilot:
            await pilot.pause()
            assert isinstance(app.screen, WelcomeScreen)
            shown = app.screen.export_screenshot() if hasattr(app.screen, "export_screenshot") else \
                app.export_screenshot()
            shown = shown.replace("&#160;", " ")
            assert ("someone-else" in shown) is (not kiosk), "the other participant's session is listed"
            assert bool(app.screen.query("#unfinished")) is (not kiosk)
            assert bool(app.screen.query("#resume")) is (not kiosk)
            assert bool(app.screen.query("#data-dir")) is (not kiosk)
            assert (str(data_dir) in shown) is (not kiosk), "the data path is shown"
    assert sid


def test_kiosk_refuses_resume_by_id(data_dir, capsys):
    sid = unfinished_session(data_dir)
    assert main(["study", "--kiosk", "--resume", sid, "--data-dir", str(data_dir)]) == 2
    assert "--kiosk does not resume" in capsys.readouterr().err


async def test_web_transport_quits_with_ctrl_x_and_records_the_transport(data_dir):
    app = make_app(protocol=play("symmetric", "joint"), data_dir=data_dir, skip_welcome=True,
                   condition="joint", participant="web", seed=2, transport="web")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")  # the instructions, the round card
        await settle(pilot, app)
        footer = app.export_screenshot().replace("&#160;", " ")
        assert "^x" in footer and "^q" not in footer, "the browser-safe quit key is the one shown"
        screen = game_screen(app)
        await press(pilot, app, ["d", "right"])
        for _ in range(5):
            app.advance(1)
        await pilot.press("r")  # restart: the partial demonstration is kept (and saved) as abandoned
        await settle(pilot, app)
        await pilot.press("ctrl+x")
        await pilot.pause()
        assert type(app.screen).__name__ == "QuitScreen"
        await pilot.press("n")
        await pilot.pause()
        assert screen.phase == "ready"
    (path,) = session_files(data_dir)
    (ep,) = json.loads(path.read_text())["games"][0]["rounds"][0]["demonstrations"]
    assert ep["status"] == "abandoned" and ep["transport"] == "web"


async def test_terminal_transport_is_recorded_too(data_dir):
    app = make_app(protocol=play("symmetric", "joint"), data_dir=data_dir, skip_welcome=True,
                   condition="joint", participant="term", seed=2)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")  # the instructions, the round card
        await settle(pilot, app)
        await press(pilot, app, ["d"])
        app.advance(3)
        await pilot.press("r")
        await settle(pilot, app)
    (ep,) = json.loads(session_files(data_dir)[0].read_text())["games"][0]["rounds"][0]["demonstrations"]
    assert ep["transport"] == "terminal"


async def test_losing_the_focus_pauses_the_blocks_and_coming_back_resumes(data_dir):
    app = make_app(protocol=play("symmetric", "bibr"), data_dir=data_dir, skip_welcome=True,
                   condition="bibr", participant="blur", seed=2)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")  # the instructions, the round card
        await settle(pilot, app)
        screen = game_screen(app)
        key, _ = LEFT_PATH_SYMMETRIC[0]
        await press(pilot, app, [key])
        app.advance(4)
        before = screen.live.positions
        app.post_message(events.AppBlur())
        await pilot.pause()
        assert screen.ticker.paused and screen.holds.reasons == {Hold.BLUR}
        assert "not in front" in str(screen.query_one("#message").render())
        app.advance(10)  # the clock is held: no tick reaches the blocks
        assert screen.live.positions == before
        app.post_message(events.AppFocus())
        await pilot.pause()
        assert not screen.ticker.paused and not screen.holds  # (the manual clock skips the countdown)
        app.advance(1)
        assert screen.live.positions != before


async def test_the_welcome_list_and_the_thank_you_screen_open_the_replay(data_dir):
    from bibr_tui.ui.screens.replay import EpisodeListScreen

    unfinished_session(data_dir)
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        app.screen.query_one("#unfinished").highlighted = 0
        await pilot.click("#replay")
        await pilot.pause()
        assert isinstance(app.screen, EpisodeListScreen)
        assert app.screen.record["participant_id"] == "someone-else"
        await pilot.press("escape")
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
    app = make_app(protocol=factorial(), data_dir=data_dir, participant="thanks")
    async with app.run_test(size=(100, 40)) as pilot:
        app.start_flow(at="thanks", participant="thanks")
        await pilot.pause()
        await pilot.pause()
        assert type(app.screen).__name__ == "ThanksScreen"
        await pilot.press("v")
        await pilot.pause()
        assert isinstance(app.screen, EpisodeListScreen)
        assert app.screen.record["participant_id"] == "thanks"


async def test_an_exit_the_app_did_not_ask_for_keeps_the_demonstration_in_progress(data_dir, session_validator):
    """textual-serve's page sends a quit message when its tab closes; Textual posts ExitApp for it."""
    from textual.messages import ExitApp

    app = make_app(protocol=play("symmetric", "joint"), data_dir=data_dir, skip_welcome=True,
                   condition="joint", participant="gone", seed=2, transport="web")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await settle(pilot, app)
        await press(pilot, app, ["d", "left"])
        app.advance(7)
        app.post_message(ExitApp())
        await pilot.pause()
    rec = json.loads(session_files(data_dir)[0].read_text())
    session_validator.validate(rec)
    (ep,) = rec["games"][0]["rounds"][0]["demonstrations"]
    assert ep["status"] == "abandoned" and len(ep["ticks"]) == 7
    assert rec["stopped_by"] == "exit" and rec["stops"][-1]["by"] == "exit"


async def test_a_finished_session_is_not_marked_stopped_by_its_own_exit(data_dir):
    app = make_app(protocol=factorial(), data_dir=data_dir, participant="done", exit_after=False)
    async with app.run_test(size=(100, 40)) as pilot:
        app.start_flow(at="thanks", participant="done")
        await pilot.pause()
        await pilot.pause()
        await pilot.press("q")
        await pilot.pause()
    rec = json.loads(session_files(data_dir)[0].read_text())
    assert rec["finished_at"] and rec["stopped_by"] is None


async def test_a_failed_save_in_the_kiosk_asks_for_the_researcher_shows_no_path_and_logs_it_for_the_server(
        data_dir, tmp_path, monkeypatch, capfd):
    """A browser participant's failed save: "please call the researcher", no path, no home folder, no
    "Save elsewhere…"; the retries go on; the path and the error go to stderr, which bibr-tui serve passes
    on to its console (tests/system/test_serve.py). A terminal's dialog is unchanged (tests/system/test_save_failures.py)."""
    import errno

    from bibr_tui.ui import app as app_module
    from bibr_tui.ui.screens.modals import SaveFailedScreen
    from ui_driver import play_demonstration

    monkeypatch.setattr(app_module, "SAVE_RETRY_S", 0.2)
    app = make_app(protocol=play("symmetric", "joint"), data_dir=data_dir, skip_welcome=True, condition="joint",
                   participant="kiosk-disk", seed=2, transport="web", kiosk=True)
    async with app.run_test(size=(100, 36)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await settle(pilot, app)
        study = app.study
        real_save, failing = study.save, [True]

        def save():
            if failing[0]:
                raise OSError(errno.ENOSPC, "No space left on device")
            return real_save()

        monkeypatch.setattr(study, "save", save)
        await play_demonstration(pilot, app)
        screen = app.screen
        assert isinstance(screen, SaveFailedScreen)
        shown = app.export_screenshot().replace("&#160;", " ")
        assert "call the researcher" in shown
        for private in (str(data_dir), str(study.path), "bibr-tui-rescue", str(Path.home()), "elsewhere", "FOLDER"):
            assert private not in shown, private
        assert not screen.query("#save-folder") and not screen.query("#elsewhere")
        await pilot.press("e")  # the researcher's key does nothing here
        await pilot.pause()
        assert not app.screen.query("Input")
        outside = tmp_path / "made-by-a-participant"
        assert app.save_elsewhere(str(outside)) is False and not outside.exists()
        await pilot.pause(0.7)  # the automatic retries go on
        assert isinstance(app.screen, SaveFailedScreen) and screen.attempts >= 3
        failing[0] = False
        await pilot.pause(0.5)
        assert not isinstance(app.screen, SaveFailedScreen)
    err = capfd.readouterr().err
    assert f"bibr-tui: cannot save {study.path}: No space left on device; the participant was asked to call you" in err
    assert f"bibr-tui: saved {study.path} again, after" in err
    (ep,) = json.loads(study.path.read_text())["games"][0]["rounds"][0]["demonstrations"]
    assert ep["status"] == "complete"
