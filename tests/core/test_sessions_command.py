"""`bibr-tui sessions` (issue 21, item 6): the sessions of a data dir — participant, protocol, condition,
stage, last save, open elsewhere, simulated — so a researcher finds the one to resume; a bad file is named
on stderr and skipped; every text from a file is terminal-safe; text, CSV and JSON. Before, there was no
such command (`bibr-tui sessions` was taken for study flags and refused)."""

from __future__ import annotations

import csv
import io
import json
import os
from datetime import datetime, timezone

import pytest

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore, release_lock
from bibr_tui.study.protocol import factorial, pilot
from bibr_tui.study.run import StudyRun
from builders import read_record


def stamp(day: int, hour: int) -> float:
    return datetime(2026, 1, day, hour, 0, tzinfo=timezone.utc).timestamp()


def session(data_dir, pid: str, *, day: int, protocol=None, finish=False, demos=0, simulated=False,
            abandon=False, edit=None) -> str:
    """A session saved with its first game begun: ``demos`` complete demonstrations by the scripted
    demonstrator, the game given up (``abandon``) or the session finished; ``edit`` changes the record by
    hand; the file's last write at 10:00 UTC on 2026-01-``day``."""
    from bibr_tui.study.headless import scripted_demonstration

    run = StudyRun.new((protocol or factorial)(), SessionStore(data_dir), participant_id=pid, seed=day,
                       condition=None if protocol is pilot else "bibr", simulated=simulated)
    game = run.next_game()
    for k in range(demos):
        game.add_demonstration(scripted_demonstration(game, k, tick_ms=run.tick_ms))
    if abandon:
        game.abandon()
    run.save()
    if finish:
        run.finish()
    run.close()
    if edit:
        rec = read_record(run.path)
        edit(rec)
        run.path.write_text(json.dumps(rec))
    os.utime(run.path, (stamp(day, 10), stamp(day, 10)))
    return run.session.session_id


@pytest.fixture
def lab(data_dir):
    """Finished (day 1), mid-game (day 2), open in another bibr-tui (day 3), simulated (day 4), a pilot
    session between its games (day 5), a hostile participant id (day 6), and a file that is not JSON with
    a hostile name. The open one's owner file names a hostile host."""
    ids = {
        "fin": session(data_dir, "fin", day=1, finish=True),
        "mid": session(data_dir, "mid", day=2, demos=2),
        "open": session(data_dir, "open", day=3),
        "sim": session(data_dir, "sim-1-001", day=4, simulated=True),
        "between": session(data_dir, "between", day=5, protocol=pilot, abandon=True),
        "evil": session(data_dir, "evil", day=6, edit=lambda r: r.update(participant_id="\x1b]0;x\x07\x1b[2J")),
    }
    (data_dir / "sessions" / "broken\x1b[2J.json").write_text("{not json")
    held = SessionStore(data_dir).lock(ids["open"])  # another bibr-tui has it open (its own lock object)
    held.owner_path.write_text(json.dumps({"pid": 4242, "host": "lab\x1b]0;x\x07", "since": "2026-01-03T10:00:00Z"}))
    yield ids
    release_lock(held)


def sessions(capsys, data_dir, *flags):
    code = main(["sessions", "--data-dir", str(data_dir), *flags])
    return code, capsys.readouterr()


def test_sessions_lists_each_session_and_where_it_stands(lab, data_dir, capsys):
    code, got = sessions(capsys, data_dir)
    assert code == 0
    lines = got.out.splitlines()
    assert lines[0] == f"Sessions in {data_dir / 'sessions'}, the latest save last:"
    assert lines[2].split() == ["last", "save", "(UTC)", "participant", "protocol", "condition", "stage"]
    expected = [
        ("2026-01-01 10:00", "fin", "factorial bibr", "finished", lab["fin"]),
        ("2026-01-02 10:00", "mid", "factorial bibr", "game 1/3, round 1, demo 3", lab["mid"]),
        ("2026-01-03 10:00", "open", "factorial bibr", "game 1/3, round 1, demo 1", lab["open"]),
        ("2026-01-04 10:00", "sim-1-001", "factorial bibr", "game 1/3, round 1, demo 1", lab["sim"] + "  (simulated)"),
        ("2026-01-05 10:00", "between", "pilot within", "after game 1/3", lab["between"]),
        ("2026-01-06 10:00", "␛]0;x␇␛[2J", "factorial bibr", "game 1/3, round 1, demo 1", lab["evil"]),
    ]
    rows = [k for k, ln in enumerate(lines) if ln[:4] == "2026"]
    assert [lines[k][:16] for k in rows] == [e[0] for e in expected], "sorted by last save, the latest last"
    for k, (_, who, what, stage, sid) in zip(rows, expected):
        assert lines[k].split()[2:] == [who, *what.split(), *stage.split()], lines[k]
        assert lines[k + 1].strip() == sid
    opened = rows[2] + 2
    assert lines[opened].strip() == "open elsewhere: pid 4242 on lab␛]0;x␇ since 2026-01-03 10:00"
    assert sum("open elsewhere:" in ln for ln in lines) == 1
    assert lines[-2:] == ["6 sessions: 1 finished, 5 unfinished (1 open elsewhere).",
                          f"Resume one with: bibr-tui study --resume SESSION_ID --data-dir {data_dir}"]
    assert max(len(ln) for ln in lines[2:-2]) <= 80, "readable at 80 columns (but for the paths)"
    assert "\x1b" not in got.out + got.err and "\x07" not in got.out + got.err, "nothing from a file drives the terminal"
    (err,) = got.err.splitlines()
    assert err.startswith(f"bibr-tui: skipped {data_dir / 'sessions' / 'broken␛[2J.json'}: not valid JSON")


def test_sessions_csv_and_json(lab, data_dir, capsys):
    code, got = sessions(capsys, data_dir, "--format", "csv")
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(got.out)))
    assert [r["participant_id"] for r in rows] == ["fin", "mid", "open", "sim-1-001", "between", "␛]0;x␇␛[2J"]
    mid = rows[1]
    assert (mid["stage"], mid["game"], mid["games"], mid["round"], mid["demo"]) == \
        ("game 1/3, round 1, demo 3", "1", "3", "1", "3")
    assert [r["open_elsewhere"] for r in rows] == ["False", "False", "True", "False", "False", "False"]
    assert rows[2]["owner"] == "pid 4242 on lab␛]0;x␇ since 2026-01-03 10:00"
    assert rows[3]["simulated"] == "True" and rows[0]["finished"] == "True"
    assert rows[0]["last_save"] == "2026-01-01T10:00:00Z"
    code, got = sessions(capsys, data_dir, "--format", "json")
    doc = json.loads(got.out)
    assert [s["session_id"] for s in doc["sessions"]] == [lab[k] for k in ("fin", "mid", "open", "sim", "between",
                                                                             "evil")]
    assert doc["sessions"][5]["participant_id"] == "\x1b]0;x\x07\x1b[2J", "JSON keeps the text (escaped)"
    assert "\x1b" not in got.out
    assert doc["sessions"][2]["owner"] == "pid 4242 on lab\x1b]0;x\x07 since 2026-01-03 10:00"
    (skipped,) = doc["skipped"]
    assert skipped["path"].endswith("broken\x1b[2J.json") and skipped["reason"].startswith("not valid JSON")


def test_sessions_never_writes_into_the_data_dir(lab, data_dir, capsys):
    folder = data_dir / "sessions"
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None) for p in folder.iterdir()}
    sessions(capsys, data_dir)
    after = {p.name: (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None) for p in folder.iterdir()}
    assert after == before, "no lock file made, none removed, nothing rewritten"


def test_sessions_of_an_empty_or_missing_data_dir(data_dir, capsys):
    code, got = sessions(capsys, data_dir)
    assert (code, got.out) == (2, "") and got.err == f"bibr-tui: error: no data dir {data_dir}\n"
    (data_dir / "sessions").mkdir(parents=True)
    code, got = sessions(capsys, data_dir)
    assert (code, got.out) == (0, f"no sessions in {data_dir / 'sessions'}\n")
