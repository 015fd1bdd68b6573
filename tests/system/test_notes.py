"""What the data dir's care finds is shown (issue 11, part 4): leftovers of interrupted saves on the
welcome screen and from ``report``, and the note of a lock taken over from a dead process."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import factorial
from bibr_tui.study.run import StudyRun
from helpers import make_app


def leftover(data_dir: Path, hours: float = 3) -> Path:
    sessions = data_dir / "sessions"
    sessions.mkdir(parents=True, exist_ok=True)
    tmp = sessions / ".p-1_20260101T000000Z_abcdef.json.k2j4h1xz.tmp"
    tmp.write_text('{"half": ')
    os.utime(tmp, (0, os.path.getmtime(tmp) - hours * 3600))
    return tmp


def unfinished_session(data_dir: Path) -> str:
    run = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="note", seed=3, condition="bibr")
    run.next_game()
    run.save()
    run.close()
    return run.session.session_id


def dead_owner(data_dir: Path, sid: str) -> int:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    (data_dir / "sessions" / f".{sid}.owner").write_text(
        json.dumps({"pid": pid, "host": "lab-3", "since": "2026-01-01T10:00:00Z"}))
    return pid


async def test_the_welcome_screen_lists_leftovers_with_their_age_and_how_to_remove_them(data_dir):
    tmp = leftover(data_dir)
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        text = str(app.screen.query_one("#leftovers").render())
    print(text)
    assert "1 leftover(s) of interrupted saves" in text
    assert tmp.name in text and "3 h old" in text
    assert "bibr-tui clean --leftovers" in text
    assert tmp.exists(), "listed, never removed"


def test_report_names_leftovers_on_stderr(data_dir, capsys):
    tmp = leftover(data_dir, hours=0.5)
    assert main(["report", "--data-dir", str(data_dir)]) == 0
    err = capsys.readouterr().err
    print(err)
    assert f"leftover of an interrupted save (never read): {tmp} (9 bytes, 30 min old)" in err
    assert "clean --leftovers" in err
    assert tmp.exists()


async def test_a_lock_taken_over_from_a_dead_process_is_a_notification_in_the_app(data_dir):
    sid = unfinished_session(data_dir)
    pid = dead_owner(data_dir, sid)
    study = StudyRun.resume(SessionStore(data_dir), sid)
    app = make_app(protocol=study.protocol, data_dir=data_dir, resume=study,
                               skip_welcome=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        notes = [n.message for n in app._notifications]
    study.close()
    print(notes)
    assert any(f"took over session {sid} from process {pid} on lab-3" in m for m in notes), notes


def test_a_lock_taken_over_from_a_dead_process_is_a_line_on_stderr(tmp_path):
    from pty_app import PtyApp

    data = tmp_path / "data"
    sid = unfinished_session(data)
    pid = dead_owner(data, sid)
    app = PtyApp(["study", "--resume", sid, "--data-dir", str(data)], home=tmp_path)
    try:
        app.wait_for("Resuming session", 60)
        app.kill(signal.SIGTERM)
        text = app.text()
    finally:
        app.close()
    line = next(ln for ln in text.splitlines() if "note:" in ln)
    print(line.strip())
    assert f"bibr-tui: note: took over session {sid} from process {pid} on lab-3" in line
