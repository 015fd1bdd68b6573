from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bibr_tui import __version__
from bibr_tui.cli import main

REPO = Path(__file__).resolve().parents[2]


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "bibr_tui", *args], capture_output=True, text=True, cwd=cwd)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"bibr-tui {__version__}"


def test_maps_lists_the_bundled_maps_from_any_folder(tmp_path):
    r = run("maps", cwd=tmp_path)
    assert r.returncode == 0
    lines = r.stdout.splitlines()
    table = lines[:lines.index("")]
    assert all(len(line) <= 80 for line in r.stdout.splitlines()[:-1]), "fits 80 columns but the folder's path"
    names = [line.split()[0] for line in table if not line.startswith(" ")]
    assert names == ["asymmetric-large", "asymmetric", "pilot-disjoint", "pilot-large", "pilot-spiral", "pilot",
                     "practice", "quad-doorway", "symmetric-large", "symmetric", "trio-cells", "trio-doorway"]
    rows, name = {}, None
    for line in table:
        if not line.startswith(" "):
            name = line.split()[0]
        elif line.startswith("  ") and not line.startswith("   "):
            rows[(name, line.split()[0])] = line
    # the paper's maps conflict but for the pilot's; the multi-block maps name the pairs that do
    assert "A 204 / 4  B 204 / 4  conflict" in rows[("symmetric", "pixels")]
    assert "no conflict" in rows[("pilot-disjoint", "pixels")] and rows[("pilot", "pixels")].endswith("  conflict")
    assert "too large" in rows[("pilot-large", "pixels")]
    assert rows[("quad-doorway", "pixels")].endswith("conflict A-B A-D B-C C-D")


def test_maps_check_bundled_is_ok(capsys):
    paths = sorted(str(p) for p in (REPO / "maps").glob("*.txt"))
    assert main(["maps", "check", *paths]) == 0
    assert capsys.readouterr().out.strip() == f"{len(paths)} map files valid"


def test_maps_check_bad_exits_2_with_one_line_per_problem(capsys):
    bad = REPO / "tests" / "data" / "bad_maps" / "ragged.txt"
    assert main(["maps", "check", str(bad)]) == 2
    assert capsys.readouterr().out == f"{bad}:5:5: ragged row: 4 cells, the first row has 5\n"


def test_usage_errors_exit_2_without_traceback():
    r = run("maps", "check")
    assert r.returncode == 2 and "bibr-tui: error:" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("flags", [["--method", "joint", "--condition", "bibr"],
                                   ["--method", "bibr", "--condition", "ibr-k2"]])
def test_play_refuses_a_method_and_a_condition_that_disagree(flags, tmp_path, capsys):
    """`play --method joint --condition bibr` played joint, the condition silently dropped."""
    rc = main(["play", "symmetric", *flags, "--data-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and f"--method {flags[1]} and --condition {flags[3]} disagree" in err
    assert not (tmp_path / "sessions").exists()


@pytest.mark.parametrize("args", [["--version"], ["maps"]])
def test_light_commands_import_neither_sklearn_nor_textual(args):
    code = ("import sys, runpy; sys.argv=['bibr-tui', *%r]\n"
            "try:\n    runpy.run_module('bibr_tui', run_name='__main__')\n"
            "except SystemExit: pass\n"
            "bad=[m for m in sys.modules if m.split('.')[0] in ('sklearn','textual','numpy','scipy')]\n"
            "print('HEAVY', bad)") % (args,)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "HEAVY []" in r.stdout, r.stdout + r.stderr


def test_a_reader_that_leaves_the_pipe_early_gets_no_traceback():
    """`bibr-tui maps | head -3`: the pipe is closed when it writes; the command ends quietly with
    141 (128 + SIGPIPE, what a shell shows for a writer that a closed pipe ended), no traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "bibr_tui", "maps"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader has left (as head does) before the first line is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


# --- issue 25 item 6: a mistyped command, a missing data dir, replay's list, the resume command on quit ----

@pytest.mark.parametrize("args", [["reprot"], ["reprot", "--help"], ["reprot", "--data-dir", "x", "-h"]])
def test_an_unknown_command_is_refused_with_the_list_whatever_follows(args, capsys):
    assert main(args) == 2
    got = capsys.readouterr()
    assert got.out == ""  # not the study's help
    assert got.err.startswith("bibr-tui: error: unknown command 'reprot' (did you mean report?); the commands are: ")
    assert "maps, study, play" in got.err and "replay, sessions" in got.err


def test_flags_without_a_command_still_run_the_study_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--participant", "p", "--help"])
    assert exc.value.code == 0 and "usage: bibr-tui study" in capsys.readouterr().out


def test_report_of_a_missing_data_dir_exits_2(tmp_path, capsys):
    missing = tmp_path / "nonexistent"
    assert main(["report", "--data-dir", str(missing)]) == 2
    assert capsys.readouterr().err.endswith(f"bibr-tui: error: no data dir {missing}\n")


@pytest.mark.parametrize("command", [["sessions"], ["replay"], ["replay", "abc"], ["clean", "--leftovers"]])
def test_the_readers_of_a_missing_data_dir_exit_2(command, tmp_path, capsys):
    missing = tmp_path / "nonexistent"
    assert main([*command, "--data-dir", str(missing)]) == 2
    assert capsys.readouterr().err == f"bibr-tui: error: no data dir {missing}\n"


@pytest.fixture(scope="module")
def two_sessions(tmp_path_factory):
    from builders import simulated_sessions

    root = tmp_path_factory.mktemp("replay")
    recs = simulated_sessions(root, "cells", seed=3)
    return root / "cells-bibr", recs[0]["session_id"]


@pytest.mark.parametrize("named", [None, "nosuch"])
def test_replay_without_a_session_or_a_wrong_one_lists_the_sessions(named, two_sessions, capsys):
    data_dir, sid = two_sessions
    assert main(["replay", *([named] if named else []), "--data-dir", str(data_dir)]) == 2
    err = capsys.readouterr().err.splitlines()
    why = "say which session to replay" if named is None else f"no session 'nosuch' in {data_dir}/sessions"
    assert err[0].startswith(f"bibr-tui: error: {why}")
    assert err[1] == f"Sessions in {data_dir}/sessions, the latest save last:"
    assert any(line.strip() == f"{sid}  (simulated)" for line in err)
    assert err[-1] == f"Replay one with: bibr-tui replay SESSION_ID --data-dir {data_dir}"


def test_the_resume_command_of_an_unfinished_session(tmp_path):
    from bibr_tui.cli.session import resumable, resume_command
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import factorial, play
    from bibr_tui.study.run import StudyRun

    data_dir = tmp_path / "my data"
    run = StudyRun.new(factorial(), SessionStore(data_dir), participant_id="p1", condition="bibr", seed=1)
    run.save()
    assert resumable(run)
    assert resume_command(run) == f"bibr-tui study --resume {run.session.session_id} --data-dir '{data_dir}'"
    run.close()
    other = StudyRun.new(play("symmetric", "bibr"), SessionStore(tmp_path / "p"), participant_id="p2", seed=1)
    assert not resumable(other), "a play session is not resumed"
    other.close()


TWO_ON_ONE_MAP = """
name = "twice"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 1
motion = "cells"
[[games]]
label = "one"
map = "pilot"
[[games]]
label = "two"
map = "pilot"
"""


def test_two_games_on_one_map_are_one_participant(tmp_path, capsys):
    """A custom protocol with two games on one map: one participant is one subject of it (was 'subjects 2')."""
    import json

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import NoiseModel, simulate

    simulate(parse_protocol(TWO_ON_ONE_MAP, "<protocol>"), SessionStore(tmp_path), participants=1, seed=2,
             noise=NoiseModel(), condition="bibr", motion="cells")
    assert main(["report", "--data-dir", str(tmp_path), "--include-simulated", "--motion", "cells",
                 "--format", "json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["factorial"]["pilot"]["bibr"]["subjects"] == 1


def test_quitting_an_unfinished_study_prints_the_command_that_resumes_it(tmp_path, monkeypatch, capsys):
    """run_app after the app has ended on Ctrl+Q (the app itself stands in: its run is over at once)."""
    from types import SimpleNamespace

    from bibr_tui.cli import session
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import factorial
    from bibr_tui.study.run import StudyRun

    run = StudyRun.new(factorial(), SessionStore(tmp_path), participant_id="q1", condition="joint", seed=1)
    run.save()
    run.stop("quit")
    run.close()
    app = SimpleNamespace(run=lambda: None, study=run, save_error=None, rescued_to=None, crash_report=None,
                          stopped_by="quit")
    monkeypatch.setattr("bibr_tui.ui.app.create_app", lambda config: app)
    assert session.run_app(SimpleNamespace(theme=None)) == 0
    assert capsys.readouterr().out == (
        f"Session saved: {run.path}\n"
        f"It is not finished. Resume it with:\n  bibr-tui study --resume {run.session.session_id} "
        f"--data-dir {tmp_path}\n")
