"""A save that fails in the app pauses the study and loses nothing (issue 11, part 1).

Every case runs the real app under Pilot on a real small filesystem (a tmpfs mounted for the test; the
tests are skipped where the machine does not allow mounting): the disk fills up, is remounted read-only,
the data dir is removed, or its disk is unmounted, in the middle of a session.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from bibr_tui.study.protocol import play
from bibr_tui.ui import app as app_module
from bibr_tui.ui.screens.modals import CardScreen, SaveFailedScreen
from builders import demos, read_record
from helpers import fill_disk, make_app, mount_tmpfs
from ui_driver import game_screen, play_demonstration, play_rollout, settle


@pytest.fixture
def small_disk(tmp_path):
    """A real 4 MiB filesystem (tmpfs): room for the session of these tests, and a filler to fill it."""
    mnt = tmp_path / "disk"
    mount_tmpfs(mnt, "4m")
    yield mnt
    for m in (mnt / "data" / "sessions", mnt):
        subprocess.run(["umount", "-l", str(m)], capture_output=True)


async def start(pilot, app):
    await pilot.pause()
    await pilot.press("enter")        # instructions
    await settle(pilot, app)
    assert isinstance(app.screen, CardScreen)
    await pilot.press("enter")        # the round card
    await settle(pilot, app)
    assert game_screen(app).phase == "ready"


def new_app(data_dir: Path, **kw):
    return make_app(protocol=play("symmetric", "joint", demos_per_round=2, max_rounds=1),
                                data_dir=data_dir, skip_welcome=True, condition="joint",
                                participant="disk", seed=3, **kw)


async def test_a_full_disk_holds_the_study_in_a_dialog_until_a_retry_saves_everything(small_disk, monkeypatch):
    monkeypatch.setattr(app_module, "SAVE_RETRY_S", 0.2)
    app = new_app(small_disk / "data")
    async with app.run_test(size=(80, 24)) as pilot:
        await start(pilot, app)
        path = app.study.path
        filler = fill_disk(small_disk)
        await play_demonstration(pilot, app)
        screen = app.screen
        assert isinstance(screen, SaveFailedScreen), app.screen_stack
        sentence = str(screen.query_one("#save-error").render())
        print("dialog:", sentence)
        assert sentence == f"bibr-tui cannot save {path}: No space left on device."
        gs = game_screen(app)
        assert gs.phase == "saving" and gs.live is None, "the study waits: no next demonstration yet"
        assert len(gs.game.current_round.demonstrations) == 1, "the demonstration is kept in memory"
        assert demos(read_record(path)) == [], "… and not on disk yet"
        await pilot.press("d")            # a movement key does nothing while the dialog is up
        await pilot.pause(0.7)            # automatic retries (every 0.2 s here) fail too
        assert isinstance(app.screen, SaveFailedScreen) and screen.attempts >= 3, screen.attempts
        print("attempts before space came back:", screen.attempts)
        filler.unlink()
        await pilot.pause(0.5)            # the next automatic retry saves
        assert not isinstance(app.screen, SaveFailedScreen)
        assert gs.phase == "ready", gs.phase
        (d,) = demos(read_record(path))
        assert d["status"] == "complete"
        # the Retry key, with the automatic retry out of the way
        monkeypatch.setattr(app_module, "SAVE_RETRY_S", 3600)
        filler = fill_disk(small_disk)
        await play_demonstration(pilot, app, seed=1)
        assert isinstance(app.screen, SaveFailedScreen)
        await pilot.press("r")
        await pilot.pause()
        assert isinstance(app.screen, SaveFailedScreen) and app.screen.attempts == 2
        assert "Attempt 2" in str(app.screen.query_one("#save-status").render())
        filler.unlink()
        await pilot.press("r")
        await settle(pilot, app)
        assert not isinstance(app.screen, SaveFailedScreen)
        assert gs.phase == "learning" or gs.phase in ("rollout", "result", "saving"), gs.phase
        await settle(pilot, app)
        assert len(demos(read_record(path))) == 2
        assert not list(path.parent.glob(".*.tmp")), "failed writes leave no temporary file"


async def test_a_read_only_disk_and_save_elsewhere_the_session_goes_on_in_the_new_folder(small_disk, tmp_path,
                                                                                          session_validator):
    app = new_app(small_disk / "data")
    elsewhere = tmp_path / "usb stick" / "bibr-data"
    async with app.run_test(size=(80, 24)) as pilot:
        await start(pilot, app)
        old = app.study.path
        before = old.read_bytes()
        # read-only from now on: a read-only view of the disk over it (a remount of the tmpfs itself is
        # refused while the session lock is open for writing; the kernel's EROFS is the same)
        sessions = old.parent
        subprocess.run(["mount", "--bind", str(sessions), str(sessions)], check=True)
        subprocess.run(["mount", "-o", "remount,bind,ro", str(sessions)], check=True)
        await play_demonstration(pilot, app)
        assert isinstance(app.screen, SaveFailedScreen)
        sentence = str(app.screen.query_one("#save-error").render())
        print("dialog:", sentence)
        assert sentence == f"bibr-tui cannot save {old}: Read-only file system."
        await pilot.press("e")
        box = app.screen.query_one("#save-folder")
        assert box.has_focus
        box.value = ""
        await pilot.press(*str(elsewhere))  # typed: 'r' and 'e' go into the box, not to the bindings
        assert box.value == str(elsewhere)
        await pilot.press("enter")
        await settle(pilot, app)
        assert not isinstance(app.screen, SaveFailedScreen)
        new = elsewhere / "sessions" / old.name
        assert app.study.path == new and new.is_file()
        rec = read_record(new)
        (move,) = rec["moves"]
        assert move["from"] == str(old.parent) and move["to"] == str(new.parent)
        assert move["error"] == "Read-only file system"
        assert len(demos(rec)) == 1
        assert old.read_bytes() == before, "the old file is left as it was"
        subprocess.run(["umount", str(sessions)], check=True)
        # the rest of the game goes to the new folder: the second demonstration, the rollout, the end
        await play_demonstration(pilot, app, seed=5)
        await settle(pilot, app)
        await play_rollout(pilot, app)
        await pilot.press("enter")
        await settle(pilot, app)
    rec = read_record(new)
    session_validator.validate(rec)
    assert len(demos(rec)) == 2 and rec["games"][0]["rounds"][0]["rollout"] is not None
    assert rec["finished_at"] is not None and rec["stopped_by"] is None


async def test_a_removed_data_dir_is_named_and_can_be_made_again(small_disk):
    app = new_app(small_disk / "data")
    async with app.run_test(size=(80, 24)) as pilot:
        await start(pilot, app)
        path = app.study.path
        shutil.rmtree(small_disk / "data")
        await play_demonstration(pilot, app)
        assert isinstance(app.screen, SaveFailedScreen)
        sentence = str(app.screen.query_one("#save-error").render())
        print("dialog:", sentence)
        assert sentence == f"bibr-tui cannot save {path}: the sessions folder is gone (removed, or its disk unmounted)."
        await pilot.press("r")
        await pilot.pause()
        assert isinstance(app.screen, SaveFailedScreen), "a retry does not silently make a new folder"
        assert not (small_disk / "data").exists()
        await pilot.press("e")
        box = app.screen.query_one("#save-folder")
        box.value = str(small_disk / "data")  # the same folder again: the researcher's explicit choice
        await pilot.press("enter")
        await settle(pilot, app)
        assert not isinstance(app.screen, SaveFailedScreen)
        rec = read_record(path)
        assert len(demos(rec)) == 1 and rec["moves"] == [], "made again in place: not a move"


async def test_an_unmounted_disk_is_named_and_the_session_moves_elsewhere(tmp_path):
    disk = tmp_path / "stick"
    mount_tmpfs(disk, "4m")
    try:
        app = new_app(disk / "data")
        async with app.run_test(size=(80, 24)) as pilot:
            await start(pilot, app)
            path = app.study.path
            # the lock file is open on it: a lazy unmount, as a pulled USB stick or a dropped network share
            subprocess.run(["umount", "-l", str(disk)], check=True)
            await play_demonstration(pilot, app)
            assert isinstance(app.screen, SaveFailedScreen)
            print("dialog:", str(app.screen.query_one("#save-error").render()))
            assert "the sessions folder is gone" in str(app.screen.query_one("#save-error").render())
            assert not (disk / "data").exists(), "nothing was written on the disk underneath"
            app.screen.action_elsewhere()
            app.screen.query_one("#save-folder").value = str(tmp_path / "rescue")
            await pilot.press("enter")
            await settle(pilot, app)
            new = tmp_path / "rescue" / "sessions" / path.name
            assert app.study.path == new and len(demos(read_record(new))) == 1
            assert read_record(new)["moves"][0]["error"] == "the sessions folder is gone (removed, or its disk unmounted)"
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


async def test_quitting_while_a_save_fails_waits_for_the_save(small_disk, monkeypatch):
    monkeypatch.setattr(app_module, "SAVE_RETRY_S", 3600)
    app = new_app(small_disk / "data")
    async with app.run_test(size=(80, 24)) as pilot:
        await start(pilot, app)
        path = app.study.path
        filler = fill_disk(small_disk)
        await pilot.press("d")
        app.advance(5)
        await pilot.press("ctrl+q")
        await pilot.press("y")
        await pilot.pause()
        assert app.is_running and isinstance(app.screen, SaveFailedScreen), "quitting waits for the save"
        filler.unlink()
        await pilot.press("r")
        await pilot.pause()
    rec = read_record(path)
    assert [d["status"] for d in demos(rec)] == ["abandoned"]
    assert rec["stopped_by"] == "quit" and [s["by"] for s in rec["stops"]] == ["quit"]
    assert not (path.parent / f".{rec['session_id']}.owner").exists(), "the lock is released"


def test_a_permission_taken_away_shows_the_dialog_and_a_retry_saves_once_it_is_back(tmp_path, session_validator):
    """A real process in a pty, as root without the capability to override file permissions (setpriv), so
    that a folder's mode applies to it as to any user; the folder's write permission is taken away during
    a demonstration and given back while the dialog is up."""
    from pty_app import PtyApp

    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("setpriv is not installed")
    prefix = [setpriv, "--bounding-set", "-dac_override,-dac_read_search"]
    probe = subprocess.run([*prefix, "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"setpriv cannot drop capabilities here: {probe.stderr.decode().strip()}")
    data = tmp_path / "data"
    app = PtyApp(["play", "symmetric", "--autoplay", "--method", "joint", "--data-dir", str(data),
                  "--participant", "perm", "--seed", "2"], home=tmp_path, prefix=prefix)
    sessions = data / "sessions"
    try:
        mark = app.wait_for("Demo 1/5", 60)
        sessions.chmod(0o500)  # read and enter, no more writing
        mark = app.wait_for("Permission denied", 30, since=mark)
        (path,) = sorted(sessions.glob("*.json"))
        assert json.loads(path.read_text())["games"][0]["rounds"][0]["demonstrations"] == []
        screen = app.text()
        assert "cannot save" in screen and "Nothing is lost" in screen
        sessions.chmod(0o700)
        deadline = time.monotonic() + 10  # the automatic retry, every 3 s
        while time.monotonic() < deadline:
            rec = json.loads(path.read_text())
            if rec["games"][0]["rounds"][0]["demonstrations"]:
                break
            time.sleep(0.1)
        took = 10 - (deadline - time.monotonic())
        (d,) = rec["games"][0]["rounds"][0]["demonstrations"]
        print(f"permission back: saved by the automatic retry {took:.1f} s later; demonstration {d['status']}")
        assert d["status"] == "complete"
        app.kill(__import__("signal").SIGTERM)
    finally:
        sessions.chmod(0o700)
        app.close()
    rec = json.loads(path.read_text())
    session_validator.validate(rec)
    assert rec["stopped_by"] == "SIGTERM"


async def test_a_save_that_succeeds_under_another_dialog_lets_the_study_go_on_when_it_closes(small_disk, monkeypatch):
    from bibr_tui.ui.screens.modals import QuitScreen

    monkeypatch.setattr(app_module, "SAVE_RETRY_S", 0.2)
    app = new_app(small_disk / "data")
    async with app.run_test(size=(80, 24)) as pilot:
        await start(pilot, app)
        filler = fill_disk(small_disk)
        await play_demonstration(pilot, app)
        dialog = app.screen
        assert isinstance(dialog, SaveFailedScreen)
        await pilot.press("ctrl+q")
        assert isinstance(app.screen, QuitScreen)
        filler.unlink()
        await pilot.pause(0.5)  # the automatic retry saves while the quit dialog is on top
        assert isinstance(app.screen, QuitScreen) and dialog.saved_meanwhile
        await pilot.press("n")  # stay
        await settle(pilot, app)
        assert not isinstance(app.screen, (SaveFailedScreen, QuitScreen)), app.screen_stack
        assert game_screen(app).phase == "ready"
        assert len(demos(read_record(app.study.path))) == 1
