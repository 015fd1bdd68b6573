"""One participant, one condition (issue 21, item 1): a participant id that has a session in the data dir
cannot start a second one — in the core (StudyRun.new, bibr_tui/study/participants.py), through the app
(the same id again is offered its unfinished session to resume, with the same condition and seed; a
finished id is told so; a kiosk says to ask the researcher), on the command line (`study --participant`
refuses in one line; `--allow-repeat` is recorded), and between two processes starting the same id at
once. `report` counts participants by id and names repeated ids. The welcome screen shows the ids of
unfinished sessions terminal-safe.

Found on main before: one id typed three times got `bibr`, then `joint`, then `joint`; `report` counted
those 3 ids as `started {'bibr': 3, 'joint': 2}`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bibr_tui import report
from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study import assignment, participants
from bibr_tui.study.participants import ParticipantHasSession
from bibr_tui.study.protocol import factorial, parse_protocol, pilot, play
from bibr_tui.study.run import StudyRun
from bibr_tui.ui.screens.welcome import KIOSK_REENTRY, InstructionsScreen, ReentryScreen, WelcomeScreen
from builders import read_record, session_files
from helpers import make_app

HOSTILE_ID = "\x1b]0;pwned\x07\x1b[2J"
BALANCED = 'name = "bal"\nassignment = "balanced"\n[[games]]\nlabel = "g"\nmap = "pilot"\n'


def started(data_dir: Path, protocol=None, pid: str = "p1", *, finish: bool = False, **kw) -> StudyRun:
    """A session of ``pid`` saved with its first game begun (finished if ``finish``), its lock let go."""
    run = StudyRun.new(protocol or factorial(), SessionStore(data_dir), participant_id=pid, **kw)
    run.next_game()
    if finish:
        run.finish()
    run.close()
    return run


# --- the rule in the core -------------------------------------------------------------------------------

@pytest.mark.parametrize("protocol", [factorial, pilot], ids=["between", "within"])
def test_an_id_with_an_unfinished_session_cannot_start_another(data_dir, protocol):
    first = started(data_dir, protocol(), seed=7)
    with pytest.raises(ParticipantHasSession) as got:
        StudyRun.new(protocol(), SessionStore(data_dir), participant_id="p1")
    exc = got.value
    assert exc.resumable.session_id == first.session.session_id
    assert (exc.resumable.condition, exc.resumable.seed) == (first.condition, 7), "what a resume continues"
    assert f"--resume {first.session.session_id}" in str(exc) and "\n" not in str(exc)
    assert exc.exit_code == 2
    assert len(session_files(data_dir)) == 1


def test_the_same_id_in_another_letter_case_is_the_same_participant(data_dir):
    """Found in review: `study --participant P1` beside an unfinished `p1` started a second session (a new
    seed and a new draw of the condition): the shift key made another person."""
    first = started(data_dir, seed=7)
    for typed in ("P1", "p1"):
        with pytest.raises(ParticipantHasSession) as got:
            StudyRun.new(factorial(), SessionStore(data_dir), participant_id=typed)
        assert got.value.resumable.session_id == first.session.session_id
    assert len(session_files(data_dir)) == 1
    again = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="P1", allow_repeat=True)
    assert again.session.settings["repeat_of"] == [first.session.session_id]
    again.close()


def test_a_finished_id_is_told_so(data_dir):
    first = started(data_dir, finish=True)
    with pytest.raises(ParticipantHasSession, match="finished.*takes part once") as got:
        StudyRun.new(factorial(), SessionStore(data_dir), participant_id="p1")
    assert got.value.resumable is None
    assert got.value.prior[0].session_id == first.session.session_id


def test_a_refused_start_takes_no_balanced_slot(data_dir):
    proto = parse_protocol(BALANCED, "<p>")
    started(data_dir, proto)
    state = data_dir / "assignment" / "bal.json"
    before = state.read_text()
    with pytest.raises(ParticipantHasSession):
        StudyRun.new(proto, SessionStore(data_dir), participant_id="p1")
    assert state.read_text() == before, "no second condition handed out to the same person"


def test_allow_repeat_records_the_sessions_it_repeats_and_keeps_their_condition(data_dir):
    first = started(data_dir, condition="joint", seed=1)
    for seed in range(8):  # whatever the new seed would draw
        again = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="p1", seed=seed, allow_repeat=True)
        assert again.condition == "joint" and again.session.assignment == "repeat"
        assert again.session.settings["repeat_of"] == [first.session.session_id]
        again.close()
    again.save()
    rec = read_record(again.path)
    assert rec["settings"]["repeat_of"] == [first.session.session_id]
    again.close()
    resumed = StudyRun.resume(SessionStore(data_dir), again.session.session_id)
    assert resumed.session.settings["repeat_of"] == [first.session.session_id], "kept across a resume"
    resumed.close()


def test_play_is_not_a_study_and_simulated_ids_are_not_guarded(data_dir):
    store = SessionStore(data_dir)
    for _ in range(2):
        started(data_dir, play("pilot", "bibr"))
    started(data_dir, factorial())  # play sessions of p1 do not count
    for _ in range(2):
        StudyRun.new(factorial(), store, participant_id="sim-1-001", simulated=True).save()


def test_simulate_runs_two_protocols_with_the_same_seed_into_one_data_dir(data_dir):
    """simulate's ids (sim-SEED-N) repeat across protocols; the rule must not stop the second run."""
    from bibr_tui.study.headless import NO_NOISE
    from bibr_tui.study.simulate import simulate

    text = 'name = "{}"\n[defaults]\ndemos_per_round = 1\nmax_rounds = 1\n[[games]]\nlabel = "g"\nmap = "pilot"\n'
    for name in ("one", "two"):
        simulate(parse_protocol(text.format(name), "<p>"), SessionStore(data_dir), participants=1, seed=3,
                 noise=NO_NOISE)
    assert [read_record(p)["participant_id"] for p in session_files(data_dir)] == ["sim-3-001"] * 2


def test_an_unreadable_file_of_the_id_counts_and_other_ids_sharing_its_start_do_not(data_dir):
    sessions = data_dir / "sessions"
    sessions.mkdir(parents=True)
    (sessions / "p1_20260101T000000Z_abcdef.json").write_text("{not json")
    (sessions / "p1_backup.json").write_text("{not json")  # not of p1's session-id form: not p1's
    started(data_dir, pid="p1_x")  # p1_x is another participant
    with pytest.raises(ParticipantHasSession, match="cannot be read") as got:
        StudyRun.new(factorial(), SessionStore(data_dir), participant_id="p1")
    assert [p.session_id for p in got.value.prior] == ["p1_20260101T000000Z_abcdef"]


def test_a_renamed_copy_is_one_session(data_dir):
    first = started(data_dir)
    path = first.path
    (path.parent / "p1_good-backup.json").write_bytes(path.read_bytes())
    assert [p.session_id for p in participants.prior_sessions(data_dir, "p1")] == [first.session.session_id]


# --- two processes start the same id at once ------------------------------------------------------------

def start_and_save(data_dir: str, seed: int, go, out) -> None:
    """One process starting participant "racer": the app saves the first file after its first frame; the
    sleep stands for that delay."""
    go.wait(60)
    try:
        run = StudyRun.new(factorial(), SessionStore(Path(data_dir)), participant_id="racer", seed=seed)
    except (ParticipantHasSession, participants.ParticipantBusy) as exc:
        out.put(f"refused: {type(exc).__name__}")
        return
    time.sleep(0.5)
    run.save()
    run.close()
    out.put(f"created {run.condition}")


def test_two_processes_starting_the_same_id_at_once_make_one_session(data_dir):
    ctx = mp.get_context("spawn")
    go, out = ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=start_and_save, args=(str(data_dir), seed, go, out)) for seed in (1, 2)]
    for p in procs:
        p.start()
    try:
        time.sleep(0.2)
        go.set()
        got = sorted(out.get(timeout=60) for _ in procs)
    finally:
        for p in procs:
            p.join(30)
            if p.is_alive():
                p.kill()
    assert got[0].startswith("created") and got[1] == "refused: ParticipantHasSession", got
    assert len(session_files(data_dir)) == 1


# --- through the app ---------------------------------------------------------------------------------------

def screen_text(screen) -> str:
    """Every text the screen's widgets show (titles, bodies, buttons)."""
    from textual.widgets import Button, Static

    return "\n".join(str(w.label) if isinstance(w, Button) else str(w.render())
                     for w in screen.query("*") if isinstance(w, (Static, Button)))


async def start_as(pilot, app, pid: str) -> None:
    assert isinstance(app.screen, WelcomeScreen)
    app.screen.query_one("#participant").value = pid
    await pilot.click("#start")
    await pilot.pause()
    await pilot.pause()


async def test_the_same_id_twice_in_the_app_is_offered_its_session_with_the_same_condition_and_seed(data_dir):
    first_app = make_app(protocol=factorial(), data_dir=data_dir)
    async with first_app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, first_app, "twice")
        assert isinstance(first_app.screen, InstructionsScreen)
        first = first_app.study.session
        assert session_files(first_app.store.data_dir), "saved after the first frame"
    first_app.study.close()  # (the process would end here)
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, app, "twice")
        assert isinstance(app.screen, ReentryScreen)
        shown = screen_text(app.screen)
        assert "Participant twice has an unfinished session" in shown and "same condition and seed" in shown
        await pilot.click("#resume")
        await pilot.pause()
        assert app.study.session.session_id == first.session_id
        assert (app.study.condition, app.study.seed) == (first.condition, first.seed)
        app.study.close()
    assert len(session_files(data_dir)) == 1


async def test_a_finished_id_is_told_so_in_the_app_and_goes_back(data_dir):
    started(data_dir, pid="done", finish=True)
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, app, "done")
        assert isinstance(app.screen, ReentryScreen)
        assert not app.screen.query("#resume"), "nothing to resume"
        assert "has finished a session" in app.screen.title_text
        assert "--allow-repeat" in app.screen.body_text
        await pilot.click("#back")
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        assert app.screen.query_one("#participant").value == "done", "the typed id, to correct a typo"
    assert len(session_files(data_dir)) == 1


async def test_a_session_only_in_a_renamed_copy_is_not_offered_to_a_resume_that_cannot_work(data_dir):
    """Found in review: with only `p1_good-backup.json` left (its original gone), the app's "Resume it" and the
    CLI's `--resume SESSION_ID` both ended in "no session"; now both say to rename the copy back first."""
    first = started(data_dir, pid="ren")
    sid = first.session.session_id
    own = data_dir / "sessions" / f"{sid}.json"
    own.rename(own.with_name("ren_good-backup.json"))
    with pytest.raises(ParticipantHasSession) as got:
        StudyRun.new(factorial(), SessionStore(data_dir), participant_id="ren")
    assert got.value.resumable is None
    text = str(got.value)
    assert f"in ren_good-backup.json, not in its own file: rename it back to {sid}.json" in text
    assert f"then resume it with: bibr-tui study --resume {sid}" in text and "takes part once" not in text
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, app, "ren")
        assert isinstance(app.screen, ReentryScreen)
        assert not app.screen.query("#resume"), "a resume of it would only say: no session"
        assert "has an unfinished session" in app.screen.title_text
        assert "rename it back" in " ".join(app.screen.body_text.split())
    assert len(session_files(data_dir)) == 1


@pytest.mark.parametrize("finish", [False, True], ids=["unfinished", "finished"])
async def test_a_kiosk_says_ask_the_researcher_and_shows_nothing_of_the_session(data_dir, finish):
    first = started(data_dir, pid="web1", finish=finish)
    app = make_app(protocol=factorial(), data_dir=data_dir, kiosk=True, transport="web")
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, app, "web1")
        assert isinstance(app.screen, ReentryScreen)
        shown = screen_text(app.screen)
        assert KIOSK_REENTRY in shown and not app.screen.query("#resume")
        assert first.session.session_id not in shown and "finished" not in shown and str(data_dir) not in shown
        assert "Resume" not in shown and "factorial" not in shown
        await pilot.press("enter")  # Back
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
    assert len(session_files(data_dir)) == 1


async def test_the_welcome_screen_shows_unfinished_ids_terminal_safe(data_dir):
    run = started(data_dir, pid="evil")
    rec = read_record(run.path)
    rec["participant_id"] = HOSTILE_ID
    run.path.write_text(json.dumps(rec))
    app = make_app(protocol=factorial(), data_dir=data_dir)
    async with app.run_test(size=(120, 30)) as pilot:
        await pilot.pause()
        (option,) = app.screen.query_one("#unfinished").options
        prompt = str(option.prompt)
        assert "\x1b" not in prompt and "\x07" not in prompt, "no escape sequence reaches the terminal"
        assert "␛]0;pwned" in prompt and run.session.session_id in prompt
        assert "\x1b" not in app.export_screenshot()


# --- the command line ---------------------------------------------------------------------------------------

def test_study_participant_with_a_session_refuses_in_one_line(data_dir):
    first = started(data_dir, pid="cli1")
    proc = subprocess.run([sys.executable, "-m", "bibr_tui", "study", "--participant", "cli1", "--data-dir",
                           str(data_dir)], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2
    (line,) = proc.stderr.splitlines()
    sid = first.session.session_id
    assert line.startswith("bibr-tui: error: participant cli1 has a session already: " + sid)
    assert f"bibr-tui study --resume {sid} --data-dir {data_dir}" in line and "--allow-repeat" in line


async def test_study_allow_repeat_goes_into_the_session(data_dir, monkeypatch):
    first = started(data_dir, pid="cli2", condition="bibr")
    configs = []
    monkeypatch.setattr("bibr_tui.cli.study.run_app", lambda config: configs.append(config) or 0)
    assert main(["study", "--participant", "cli2", "--allow-repeat", "--keys", "qwerty",  # (no calibration)
                 "--data-dir", str(data_dir)]) == 0
    (config,) = configs
    assert config.allow_repeat
    config.manual_clock = True
    from bibr_tui.ui.app import create_app

    app = create_app(config)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        await start_as(pilot, app, "cli2")
        assert isinstance(app.screen, InstructionsScreen)
        new = app.study.session
        app.study.close()
    rec = read_record(data_dir / "sessions" / f"{new.session_id}.json")
    assert rec["settings"]["repeat_of"] == [first.session.session_id]
    assert (rec["condition"], rec["assignment"]) == ("bibr", "repeat")


# --- report counts participants by id ----------------------------------------------------------------------

def test_report_counts_participants_by_id_and_names_repeated_ids(data_dir, capsys):
    store = SessionStore(data_dir)
    sids = []
    for day, condition in enumerate(("bibr", "joint", "joint"), 1):  # the case: one id, three sessions
        run = StudyRun.new(factorial(), store, participant_id="rep", condition=condition, allow_repeat=True)
        run.session.started_at = f"2026-01-0{day}T10:00:00Z"  # the bibr one is the first
        run.next_game()
        run.close()
        sids.append(run.session.session_id)
    for pid in ("solo1", "solo2"):
        started(data_dir, pid=pid, condition="bibr")
    rep = report.build_from_dirs([data_dir]).to_json()["participants"]
    assert rep["started"] == {"bibr": 3, "joint": 0}, "3 people; rep counted once, by its first session"
    assert rep["repeated"] == [{"participant_id": "rep", "sessions": sids}]
    assert main(["report", "--data-dir", str(data_dir)]) == 0
    out = capsys.readouterr().out
    assert "Participant ids with more than one session: 1" in out
    assert f"rep: 3 sessions: {', '.join(sids)}" in " ".join(out.split())
    assert main(["report", "--data-dir", str(data_dir), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["participants"]["repeated"][0]["participant_id"] == "rep"


def test_report_counts_ids_that_differ_in_letter_case_as_one_participant(data_dir):
    first = started(data_dir, pid="rep", condition="bibr")
    second = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="REP", condition="joint",
                          allow_repeat=True)
    second.session.started_at = "2099-01-01T00:00:00Z"
    second.next_game()
    second.close()
    rep = report.build_from_dirs([data_dir]).to_json()["participants"]
    assert rep["started"] == {"bibr": 1, "joint": 0}, "one person, by the condition of the first session"
    assert [r["sessions"] for r in rep["repeated"]] == [[first.session.session_id, second.session.session_id]]


# --- balanced assignment reads the data dir within bounds -------------------------------------------------


def test_balanced_assignment_survives_a_hostile_session_file_of_an_old_slot(data_dir):
    """A slot old enough to be given back whose session file is 200,000 brackets deep: the slot is kept
    (a person should look at the file) and the next participant is assigned; it raised RecursionError."""
    proto = parse_protocol(BALANCED, "<p>")
    first = StudyRun.new(proto, SessionStore(data_dir), participant_id="old")
    first.close()  # (it never saved: no file, as after a quit at the welcome screen)
    state_path = data_dir / "assignment" / "bal.json"
    state = json.loads(state_path.read_text())
    state["assigned"][0]["at"] = "2020-01-01T00:00:00Z"
    state_path.write_text(json.dumps(state))
    (data_dir / "sessions" / f"{first.session.session_id}.json").write_text("[" * 200_000)
    second = StudyRun.new(proto, SessionStore(data_dir), participant_id="next")
    second.close()
    after = json.loads(state_path.read_text())
    assert "released" not in after["assigned"][0] and len(after["assigned"]) == 2


@pytest.mark.parametrize("text", ["{broken", "[" * 100_000, '{"assigned": 3}'])
def test_a_bad_assignment_state_is_one_line_and_left_alone(data_dir, text):
    proto = parse_protocol(BALANCED, "<p>")
    state_path = data_dir / "assignment" / "bal.json"
    state_path.parent.mkdir(parents=True)
    state_path.write_text(text)
    with pytest.raises(assignment.AssignmentStateError, match="bal.json: ") as got:
        StudyRun.new(proto, SessionStore(data_dir), participant_id="p9")
    assert "\n" not in str(got.value) and got.value.exit_code == 1
    assert state_path.read_text() == text
