"""Nothing recorded is lost; bad input gets a clear error; hostile text stays text (issue #6)."""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import random
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from textual import events

from bibr_tui.errors import SessionTooLarge
from bibr_tui.records.store import SessionBusy, SessionStore
from bibr_tui.study.protocol import factorial, play
from bibr_tui.study.run import StudyRun
from bibr_tui.ui.screens.game import GameScreen
from builders import session_files
from helpers import make_app
from ui_driver import settle

REPO = Path(__file__).resolve().parents[2]


# 1. kill -9 -------------------------------------------------------------------------------------------

def test_kill_9_at_random_moments_loses_nothing_saved(tmp_path):
    sys.path.insert(0, str(REPO / "scripts"))
    from kill9 import run_trials

    res = run_trials(4, seed=7, data_dir=tmp_path)  # scripts/kill9.py runs the full count
    assert res["failures"] == []


# 2. unexpected exceptions ------------------------------------------------------------------------------

async def test_an_unexpected_exception_keeps_the_data_and_writes_a_crash_report(data_dir, monkeypatch):
    def boom(self, k, t_ms, late):
        if k == 3:
            raise RuntimeError("a bug")
        return original(self, k, t_ms, late)

    original = GameScreen._on_tick
    monkeypatch.setattr(GameScreen, "_on_tick", boom)
    app = make_app(protocol=play("symmetric", "bibr"), data_dir=data_dir, skip_welcome=True, condition="bibr", participant="crash")
    with pytest.raises(RuntimeError, match="a bug"):
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            await pilot.press("enter", "enter")
            await pilot.pause()
            await pilot.press("d")
            app.advance(3)
            await pilot.pause()
    (report,) = sorted((data_dir / "logs").glob("crash-*.txt"))
    text = report.read_text()
    assert "RuntimeError: a bug" in text and app.study.session.session_id in text and "bibr-tui" in text
    assert oct(report.stat().st_mode & 0o777) == "0o600"
    rec = json.loads(session_files(data_dir)[0].read_text())
    (demo,) = rec["games"][0]["rounds"][0]["demonstrations"]
    assert demo["status"] == "abandoned" and len(demo["ticks"]) == 2, "the partial demonstration is kept"
    assert rec["stopped_by"] == "crash" and [s["by"] for s in rec["stops"]] == ["crash"]
    assert not (data_dir / "sessions" / f".{rec['session_id']}.owner").exists(), "the lock is released"



@pytest.mark.parametrize("error", [BrokenPipeError(32, "Broken pipe"), OSError(5, "Input/output error")],
                         ids=["web-pipe", "pty-EIO"])
async def test_a_write_to_a_terminal_that_has_gone_is_the_hang_up_not_a_crash(data_dir, monkeypatch, error):
    """The server dies (or the window closes) during a demonstration: the app may notice the broken output
    before the kernel's SIGHUP arrives. Kept as for SIGHUP, exit code 129, no crash report."""
    def gone(self, k, t_ms, late):
        if k == 3:
            raise error
        return original(self, k, t_ms, late)

    original = GameScreen._on_tick
    monkeypatch.setattr(GameScreen, "_on_tick", gone)
    app = make_app(protocol=play("symmetric", "bibr"), data_dir=data_dir, skip_welcome=True, condition="bibr",
                   participant="hangup")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("d")
        app.advance(3)
        await pilot.pause()
    assert app.return_code == 129 and app.crash_report is None
    assert not (data_dir / "logs").exists() or not list((data_dir / "logs").glob("crash-*.txt"))
    rec = json.loads(session_files(data_dir)[0].read_text())
    (demo,) = rec["games"][0]["rounds"][0]["demonstrations"]
    assert demo["status"] == "abandoned" and len(demo["ticks"]) == 2, "the partial demonstration is kept"
    assert rec["stopped_by"] == "SIGHUP" and [s["by"] for s in rec["stops"]] == ["SIGHUP"]
    assert not (data_dir / "sessions" / f".{rec['session_id']}.owner").exists(), "the lock is released"


# 3. corrupt or foreign files ----------------------------------------------------------------------------

@pytest.fixture
def dirty_data_dir(data_dir):
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    good = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="ok", seed=1, condition="joint")
    good.next_game()
    good.save()
    good.close()
    (folder / "truncated.json").write_text(good.path.read_text()[:100])
    (folder / "old-version.json").write_text(json.dumps({"schema_version": 99}))
    (folder / "a-directory.json").mkdir()
    (folder / "junk.json").write_bytes(bytes(random.Random(1).randrange(256) for _ in range(4096)))
    with open(folder / "huge.json", "wb") as f:  # 200 MB, sparse: cheap to make
        f.truncate(200 * 2**20)
    before = {p.name: (p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() and
                       p.stat().st_size < 2**20 else None) for p in folder.iterdir()}
    return data_dir, before


def test_report_names_every_bad_file_and_changes_none(dirty_data_dir, capsys):
    from bibr_tui.cli import main

    data_dir, before = dirty_data_dir
    assert main(["report", "--data-dir", str(data_dir), "--format", "json"]) == 0
    out = capsys.readouterr()
    reasons = {u["path"].rsplit("/", 1)[1]: u["reason"] for u in json.loads(out.out)["unreadable"]}
    assert set(reasons) == {"truncated.json", "old-version.json", "a-directory.json", "junk.json", "huge.json"}
    assert "over the 64 MiB limit" in reasons["huge.json"]
    assert reasons["a-directory.json"] == "not a regular file"
    assert reasons["old-version.json"].startswith("schema_version 99")
    for name in reasons:
        assert name in out.err
    folder = data_dir / "sessions"
    after = {p.name: (p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() and
                      p.stat().st_size < 2**20 else None) for p in folder.iterdir()}
    assert after == before, "never overwritten or deleted"


async def test_the_welcome_screen_names_bad_files_and_still_offers_the_good_session(dirty_data_dir):
    data_dir, _ = dirty_data_dir
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        text = str(app.screen.query_one("#unreadable").render())
        assert "5 file(s)" in text and "huge.json" in text and "truncated.json" in text
        assert app.screen.query_one("#unfinished").option_count == 1


# 4. two instances -----------------------------------------------------------------------------------------

def hold_session(data_dir, sid, ready, release):
    store = SessionStore(Path(data_dir))
    run = StudyRun.resume(store, sid)
    ready.set()
    release.wait(30)
    run.close()


def test_two_processes_never_open_the_same_session(data_dir):
    store = SessionStore(data_dir)
    run = StudyRun.new(factorial(), store, participant_id="two", seed=2, condition="bibr")
    run.next_game()
    run.save()
    sid = run.session.session_id
    run.close()
    ctx = mp.get_context("spawn")
    ready, release = ctx.Event(), ctx.Event()
    p = ctx.Process(target=hold_session, args=(str(data_dir), sid, ready, release))
    p.start()
    try:
        assert ready.wait(60)
        with pytest.raises(SessionBusy, match="open in another bibr-tui"):
            StudyRun.resume(store, sid)
    finally:
        release.set()
        p.join(30)
    StudyRun.resume(store, sid).close()  # free again once the other process let go


# 5. bad maps and protocols from the command line -------------------------------------------------------------

@pytest.mark.parametrize("args", [
    ["maps", "check", "tests/data/bad_maps/not_utf8.txt", "tests/data/bad_maps/ragged.txt"],
    ["protocols", "check", "tests/data/bad_protocols/not_toml.toml"],
    ["study", "--protocol", "tests/data/bad_protocols/zero_rounds.toml"],
    ["play", "tests/data/bad_maps/goal_unreachable.txt"],
    ["play", "no-such-map"],
    ["study", "--resume", "no-such-session"],
    ["study", "--participant", "../../etc/passwd"],
])
def test_bad_input_gives_one_line_per_problem_exit_2_and_no_traceback(args, tmp_path):
    r = subprocess.run([sys.executable, "-m", "bibr_tui", *args, *(["--data-dir", str(tmp_path)]
                        if args[0] in ("study", "play") else [])],
                       capture_output=True, text=True, cwd=REPO, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert lines and all(":" in ln for ln in lines)


# 7. key storm --------------------------------------------------------------------------------------------------

STORM_KEYS = ["a", "w", "s", "d", "W", "A", "up", "down", "left", "right", "enter", "space", "escape", "tab",
              "shift+tab", "p", "r", "question_mark", "f1", "f2", "f5", "f12", "1", "2", "3", "4", "5", "y", "n",
              "q", "x", "[", "]", "backspace", "delete", "home", "end", "pageup", "pagedown", "ctrl+a", "ctrl+c",
              "ctrl+s", "ctrl+z", "ctrl+x", "shift+up", "insert"]


@pytest.mark.slow
async def test_a_storm_of_5000_random_keys_on_every_screen_breaks_nothing(data_dir, session_validator):
    rng = random.Random(6)
    app = make_app(protocol=factorial(), data_dir=data_dir, seed=4,
                               participant="storm")
    screens: set[str] = set()
    sent = 0

    async def storm(pilot, n, batch, avoid=()):
        nonlocal sent
        keys = [k for k in STORM_KEYS if k not in avoid]
        for _ in range(n // batch):
            for _ in range(batch):
                if rng.random() < 0.03:
                    app.post_message(events.Paste("[bold]pasted[/] text ✓ " * rng.randint(1, 3)))
                else:
                    key = rng.choice(keys)
                    app.post_message(events.Key(key, key if len(key) == 1 else None))
                sent += 1
            await pilot.pause()
            if not app.is_running:
                return
            screens.add(type(app.screen).__name__)
            for gs in [s for s in app.screen_stack if isinstance(s, GameScreen)]:
                if gs.phase in ("running", "rollout"):
                    app.advance(rng.randint(1, 6))
            await settle(pilot, app)

    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await storm(pilot, 2500, 20)      # welcome, instructions, cards, demonstrations, help, dialogs
        if app.is_running and app.study is not None:
            app.start_flow(app.study, at="survey")  # on to the survey: storm it, then the thank-you screen
            await pilot.pause()
            await storm(pilot, 1500, 50, avoid={"q"})  # after a submit, q would quit the thank-you screen
        if app.is_running and app.study is not None:
            from bibr_tui.ui.screens.survey import SurveyScreen

            if isinstance(app.screen, SurveyScreen):
                for k in range(len(app.study.survey_labels)):
                    app.screen.query_one(f"#rating{k}").query("RadioButton").first().value = True
                app.screen.action_submit()
                await pilot.pause()
            await storm(pilot, 1500, 50, avoid={"q"})  # q quits the thank-you screen, as it should
    assert sent >= 5000
    assert {"WelcomeScreen", "GameScreen", "SurveyScreen"} <= screens, screens
    print(f"storm: {sent} keys over {sorted(screens)}")
    for path in session_files(data_dir):
        session_validator.validate(json.loads(path.read_text()))


# 9. security ----------------------------------------------------------------------------------------------------

async def test_a_session_opens_no_network_connection(data_dir, monkeypatch):
    from ui_driver import play_game

    def refuse(*a, **k):
        raise AssertionError(f"network connection attempted: {a}")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    app = make_app(protocol=play("pilot", "joint", demos_per_round=1), data_dir=data_dir,
                               skip_welcome=True, condition="joint")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        await play_game(pilot, app)
    assert session_files(data_dir)


def test_oversized_session_files_are_refused_with_a_message(data_dir):
    store = SessionStore(data_dir)
    store.ensure()
    with open(store.path_for("big"), "wb") as f:
        f.truncate(65 * 2**20)
    with pytest.raises(SessionTooLarge, match="larger than 64 MiB; not loaded"):
        store.load("big")


def test_the_logs_and_assignment_folders_are_private(data_dir):
    from bibr_tui.study.assignment import balanced_condition
    from bibr_tui.ui.app import write_crash_report

    balanced_condition(data_dir, "p", ("bibr", "joint"), participant="x", session_id="x")
    path = write_crash_report(data_dir, ValueError("x"), None)
    for d in (data_dir / "assignment", data_dir / "logs"):
        assert oct(os.stat(d).st_mode & 0o777) == "0o700"
    assert oct(os.stat(path).st_mode & 0o777) == "0o600"


def test_a_crash_report_of_a_failed_worker_holds_the_workers_own_traceback(data_dir):
    """textual's WorkerFailed carries the worker's error as an attribute, not as a cause: the report
    of a crash in the game's worker named only 'WorkerFailed' and no line of ours (a newcomer's run)."""
    from textual.worker import WorkerFailed

    from bibr_tui.ui.app import write_crash_report

    def inner():
        raise ValueError("unknown method 'ibr-k2'")

    try:
        inner()
    except ValueError as exc:
        failed = WorkerFailed(exc)
    text = write_crash_report(data_dir, failed, "s1").read_text()
    assert "WorkerFailed" in text and "the worker's error:" in text
    assert "in inner" in text and "ValueError: unknown method 'ibr-k2'" in text
