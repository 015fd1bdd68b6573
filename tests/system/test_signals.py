"""SIGTERM, SIGHUP and SIGINT end the app quickly and lose nothing (issue 11, part 3).

Each test runs ``bibr-tui study`` in a real pseudo-terminal, plays into a demonstration with real key
presses, sends a real signal (or closes the terminal), and reads the record back: the demonstration in
progress is kept as abandoned, ``stopped_by`` names the signal, the lock is released, the terminal was
restored, and the session resumes.
"""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from bibr_tui.records.store import SessionStore, release_lock
from bibr_tui.study.run import StudyRun
from builders import demos, only_record
from pty_app import PtyApp

#: SIGTERM / SIGHUP / SIGINT to exit: the promise
EXIT_S = 1.0
#: what Textual writes when it gives the terminal back: leave the alternate screen, show the cursor
RESTORE = (b"\x1b[?1049l", b"\x1b[?25h")


def start_study(tmp_path: Path, data: Path) -> PtyApp:
    app = PtyApp(["study", "--protocol", "pilot", "--participant", "sig", "--seed", "5", "--keys", "qwerty",
                  "--data-dir", str(data)],
                 home=tmp_path)
    mark = app.wait_for("I agree", 60)
    app.send("\r")                              # I agree — start
    mark = app.wait_for("Begin", 30, since=mark)  # the instructions (their footer)
    app.send("\r")
    mark = app.wait_for("Press Enter to continue", 30, since=mark)  # the round card
    app.send("\r")
    mark = app.wait_for("to start", 30, since=mark)
    app.send("d")                               # the first key starts the demonstration
    time.sleep(0.6)                             # 30 ticks into it
    return app


def check_stopped(rec: dict, data: Path, name: str, n_abandoned: int = 1) -> None:
    assert rec["stopped_by"] == name and rec["stops"][-1]["by"] == name
    assert [d["status"] for d in demos(rec)] == ["abandoned"] * n_abandoned
    assert demos(rec)[-1]["ticks"], "the demonstration in progress, with its ticks"
    sid = rec["session_id"]
    assert not (data / "sessions" / f".{sid}.owner").exists(), "the lock's owner file is gone"
    # and the lock is free; released with its owner file, as the app releases it (a bare release left the
    # test's own owner file, and the resumed app's 'took over session' note covered its start prompt for 10 s)
    release_lock(SessionStore(data).lock(sid))


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_a_signal_keeps_the_demonstration_as_abandoned_and_ends_the_app_within_a_second(tmp_path, name):
    data = tmp_path / "data"
    app = start_study(tmp_path, data)
    try:
        before = len(app.output)
        took = app.kill(getattr(signal, name))
        tail = app.output[before:]
        print(f"{name}: exit {took * 1000:.0f} ms after the signal, status {app.exit_status}")
        assert took < EXIT_S
        assert app.exit_status == 128 + getattr(signal, name)
        assert all(seq in tail for seq in RESTORE), "the terminal is restored"
        assert f"stopped by {name}".encode() in tail and b"--resume" in tail
        check_stopped(only_record(data), data, name)
    finally:
        app.close()


@pytest.mark.slow
def test_a_signalled_play_session_is_saved_without_a_resume_command_that_would_fail(tmp_path):
    """``play`` sessions are not resumed (study --resume refuses them): a SIGTERM names where the session
    is and prints no resume command (it printed one that failed, a newcomer found)."""
    data = tmp_path / "data"
    app = PtyApp(["play", "symmetric", "--seed", "5", "--keys", "qwerty", "--data-dir", str(data)], home=tmp_path)
    try:
        mark = app.wait_for("Begin", 60)
        app.send("\r")
        app.wait_for("Press Enter to continue", 30, since=mark)
        before = len(app.output)
        app.kill(signal.SIGTERM)
        tail = app.output[before:]
        assert b"stopped by SIGTERM" in tail and b"the session is saved in" in tail
        assert b"--resume" not in tail and b"Resume it" not in tail
    finally:
        app.close()


def test_closing_the_terminal_is_a_sighup_and_the_session_resumes_as_before(tmp_path):
    data = tmp_path / "data"
    app = start_study(tmp_path, data)
    try:
        took = app.hang_up()
        print(f"terminal closed: exit {took * 1000:.0f} ms later, status {app.exit_status}")
        assert took < EXIT_S
        rec = only_record(data)
        check_stopped(rec, data, "SIGHUP")
    finally:
        app.close()
    # it resumes as any stopped session, in the app too
    again = PtyApp(["study", "--resume", rec["session_id"], "--data-dir", str(data)], home=tmp_path)
    try:
        mark = again.wait_for("Resuming session", 60)
        again.send("\r")
        again.wait_for("to start", 30, since=mark)
        again.send("d")
        time.sleep(0.6)
        took = again.kill(signal.SIGTERM)
        print(f"resumed, then SIGTERM: exit {took * 1000:.0f} ms later")
        assert took < EXIT_S
    finally:
        again.close()
    rec = only_record(data)
    check_stopped(rec, data, "SIGTERM", n_abandoned=2)
    assert [s["by"] for s in rec["stops"]] == ["SIGHUP", "SIGTERM"]
    StudyRun.resume(SessionStore(data), rec["session_id"]).close()


def test_a_signal_while_the_data_dir_fails_saves_in_a_rescue_folder(tmp_path):
    import subprocess

    data = tmp_path / "data"
    app = start_study(tmp_path, data)
    sessions = data / "sessions"
    try:
        subprocess.run(["mount", "--bind", str(sessions), str(sessions)], check=True)
        r = subprocess.run(["mount", "-o", "remount,bind,ro", str(sessions)], capture_output=True)
        if r.returncode != 0:
            pytest.skip(f"cannot make a read-only mount here: {r.stderr.decode().strip()}")
        before = len(app.output)
        took = app.kill(signal.SIGTERM)
        tail = app.output[before:]
        print(f"SIGTERM on a read-only data dir: exit {took * 1000:.0f} ms later")
        assert took < EXIT_S
    finally:
        app.close()
        subprocess.run(["umount", "-l", str(sessions)], capture_output=True)
    rescue = tmp_path / "bibr-tui-rescue"  # $HOME/bibr-tui-rescue (HOME is tmp_path here)
    (path,) = sorted((rescue / "sessions").glob("*.json"))
    rec = json.loads(path.read_text())
    assert rec["stopped_by"] == "SIGTERM" and rec["moves"][0]["error"] == "Read-only file system"
    assert [d["status"] for d in demos(rec)] == ["abandoned"]
    assert str(rescue) in tail.decode("utf-8", "replace")
