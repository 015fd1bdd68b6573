"""A resume writes only to the file it was asked to resume, and no path made from a record's content leaves
the data dir (issue 21, item 3); resume validates the record first and says the first problem in one line
(item 5); the record store's small items (item 6): ids matched whole, live temporary files, 0600 locks.

``bibr-tui study --resume`` runs through ``cli.main`` in-process with the app replaced by what matters here:
it saves the resumed session once (as the app does after the next demonstration) and lets it go. So a resume
that would write to the wrong file, or follow a lock out of the data dir, does so in the test.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

import fuzz_cases
from bibr_tui import cli
from bibr_tui.cli import study as cli_study
from bibr_tui.records import store as records
from bibr_tui.records.store import SessionStore, find_leftovers
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.run import StudyRun
from builders import play_until


@pytest.fixture
def app_saves_once(monkeypatch):
    """The app, for a resume: one save of the resumed session, then the lock let go (exit 0)."""
    resumed = []

    def run_app(config):
        study = config.resume
        resumed.append(study)
        try:
            study.save()
        finally:
            study.close()
        return 0

    monkeypatch.setattr(cli_study, "run_app", run_app)
    return resumed


def resume(data_dir: Path, session_id: str, capsys) -> tuple[int, list[str]]:
    """``bibr-tui study --resume SESSION_ID --data-dir DIR``: exit code and stderr lines."""
    rc = cli.main(["study", "--resume", session_id, "--data-dir", str(data_dir)])
    return rc, capsys.readouterr().err.splitlines()


def session(data_dir: Path, demos: int, session_id: str = "p1_good", seed: int = 4) -> Path:
    """A factorial session with ``demos`` demonstrations, not held by any process; its file."""
    run = StudyRun.new(load_protocol("factorial"), SessionStore(data_dir), participant_id="p1", seed=seed,
                       condition="joint", session_id=session_id)
    play_until(run, demos)
    run.close()
    return run.path


def n_demos(path: Path) -> int:
    rec = json.loads(path.read_text())
    return sum(len(r["demonstrations"]) for g in rec["games"] for r in g["rounds"])


def everything_under(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


# ---------------------------------------------------------------- the file asked for, and only it


def test_a_renamed_copy_is_refused_and_the_original_is_left_byte_for_byte(tmp_path, data_dir, capsys,
                                                                           app_saves_once):
    """The issue's case: p1_good-backup.json holds 1 demonstration of session p1_good, whose own file holds 2.
    Before, the resume saved under the record's id and overwrote p1_good.json: a demonstration lost."""
    sessions = data_dir / "sessions"
    backup = sessions / "p1_good-backup.json"
    original = session(data_dir, 2, seed=4)
    shutil.copyfile(session(tmp_path / "earlier", 1, seed=4), backup)  # the same session, copied earlier
    assert (n_demos(original), n_demos(backup)) == (2, 1)
    before = {p: p.read_bytes() for p in (original, backup)}

    rc, err = resume(data_dir, "p1_good-backup", capsys)

    assert rc == 2 and len(err) == 1, err
    assert err[0] == (f"bibr-tui: error: {backup} holds session p1_good, whose own file p1_good.json is there too "
                      "(this one is a copy); resume p1_good")
    assert {p: p.read_bytes() for p in before} == before, "neither file changed"
    assert not app_saves_once, "the app never started"
    assert not (sessions / ".p1_good-backup.lock").exists() and not (sessions / ".p1_good.lock.owner").exists()


def test_a_renamed_copy_alone_is_told_to_be_renamed_back_and_is_not_offered(data_dir, capsys, app_saves_once):
    """Without the original beside it, the way out is to rename the copy back; the welcome screen's list of
    unfinished sessions does not offer it (resume would refuse it) but names it with the same advice."""
    sessions = data_dir / "sessions"
    session(data_dir, 1)
    (sessions / "p1_good.json").rename(sessions / "p1_good-backup.json")
    backup = sessions / "p1_good-backup.json"
    before = backup.read_bytes()

    rc, err = resume(data_dir, "p1_good-backup", capsys)
    assert rc == 2 and err == [f"bibr-tui: error: {backup} holds session p1_good; rename it back to p1_good.json, "
                               "then resume p1_good"]
    unfinished, unreadable = records.scan_sessions(SessionStore(data_dir))
    assert unfinished == []
    assert unreadable == [(str(backup), f"{backup} holds session p1_good; rename it back to p1_good.json, "
                                        "then resume p1_good")]
    assert backup.read_bytes() == before and not (sessions / "p1_good.json").exists()

    backup.rename(sessions / "p1_good.json")  # what the message says to do
    rc, err = resume(data_dir, "p1_good", capsys)
    assert rc == 0 and err == [] and n_demos(sessions / "p1_good.json") == 1
    assert [s.session.session_id for s in app_saves_once] == ["p1_good"]


@pytest.mark.parametrize("inner", ["/../../outside/OUTSIDE", "../outside/OUTSIDE", "/../../../../../../tmp/x",
                                   ".hidden", "good\n", "good/../../outside/x"])
def test_a_record_s_session_id_never_makes_a_path_outside_the_data_dir(tmp_path, data_dir, capsys, app_saves_once,
                                                                        inner):
    """The issue's traversal: a file whose session_id is a path made `study --resume` create OUTSIDE.lock
    outside the data dir (the lock was named after the record's id). Now the id must be the file's name."""
    (tmp_path / "outside").mkdir()
    path = session(data_dir, 1, session_id="good")
    rec = json.loads(path.read_text())
    rec["session_id"] = inner
    path.write_text(json.dumps(rec))
    before = everything_under(tmp_path)
    content = path.read_bytes()

    rc, err = resume(data_dir, "good", capsys)

    assert rc == 2 and len(err) == 1 and err[0].startswith(f"bibr-tui: error: {path} holds session "), err
    assert "\n" not in err[0] and everything_under(tmp_path) == before, "nothing created, anywhere"
    assert path.read_bytes() == content and not app_saves_once


@pytest.mark.parametrize("arg", ["good\n", "a" * 121, ""])
def test_a_session_id_given_that_is_no_plain_name_is_refused_in_one_line(tmp_path, data_dir, capsys, arg):
    """Ids with a slash or a leading dot were refused before; these were not: "good\n" and an id too long to be
    one were looked up as files, and `--resume ""` started a new session."""
    (tmp_path / "outside").mkdir()
    session(data_dir, 1, session_id="good")
    before = everything_under(tmp_path)
    rc, err = resume(data_dir, arg, capsys)
    assert rc == 2 and len(err) == 1 and "cannot be a file name" in err[0], err
    assert everything_under(tmp_path) == before


def test_every_path_of_the_store_is_a_plain_name_in_its_sessions_folder(tmp_path):
    """path_for and lock take only ids matched whole by the rule (``fullmatch``: ``$`` let a newline by)."""
    store = SessionStore(tmp_path)
    for bad in ("s1\n", "../x", "/abs", ".s", "a b", "ü", "a" * 121, "", None, 3):
        with pytest.raises(records.BadId):
            store.path_for(bad)
        with pytest.raises(records.BadId):
            store.lock(bad)
    assert not (tmp_path / "sessions").exists() or not any((tmp_path / "sessions").iterdir())
    assert store.path_for("a" * 120) == tmp_path / "sessions" / f"{'a' * 120}.json"


# ---------------------------------------------------------------- the data dir's state: one line, exit 1


@pytest.fixture
def read_only_sessions(tmp_path):
    """``make_ro(folder)``: a read-only bind mount of the folder over itself (EROFS), undone after the test;
    skipped where this machine does not allow mounting."""
    mounted = []

    def make_ro(folder: Path) -> None:
        r = subprocess.run(["mount", "--bind", str(folder), str(folder)], capture_output=True)
        if r.returncode != 0:
            pytest.skip(f"cannot bind-mount here: {r.stderr.decode().strip()}")
        mounted.append(folder)
        subprocess.run(["mount", "-o", "remount,bind,ro", str(folder)], check=True)

    yield make_ro
    for m in mounted:
        subprocess.run(["umount", "-l", str(m)], capture_output=True)


def test_a_resume_on_a_read_only_data_dir_is_one_line_and_leaves_the_file(data_dir, capsys, app_saves_once,
                                                                           read_only_sessions):
    """Before: an EROFS traceback from the lock."""
    path = session(data_dir, 1)
    content = path.read_bytes()
    read_only_sessions(path.parent)
    with pytest.raises(OSError):
        (path.parent / "probe").write_text("x")  # really read-only

    rc, err = resume(data_dir, "p1_good", capsys)

    assert rc == 1 and len(err) == 1, err
    assert err[0] == (f"bibr-tui: error: cannot open session p1_good: its lock file {path.parent / '.p1_good.lock'} "
                      "cannot be opened: Read-only file system; nothing was written")
    assert path.read_bytes() == content and not app_saves_once


def test_a_symlinked_lock_is_refused_in_one_line_and_never_followed(tmp_path, data_dir, capsys, app_saves_once):
    """Before: an ELOOP traceback. The link's target is neither created nor touched."""
    path = session(data_dir, 1)
    lock = path.parent / ".p1_good.lock"
    lock.unlink(missing_ok=True)
    target = tmp_path / "elsewhere.txt"
    lock.symlink_to(target)
    content = path.read_bytes()

    rc, err = resume(data_dir, "p1_good", capsys)

    assert rc == 1 and len(err) == 1, err
    assert err[0].startswith(f"bibr-tui: error: cannot open session p1_good: its lock file {lock} is a symbolic link")
    assert not target.exists() and lock.is_symlink() and path.read_bytes() == content and not app_saves_once


# ---------------------------------------------------------------- resume validates the record first


def test_resume_names_the_first_problem_of_the_record_in_one_line(data_dir, capsys, app_saves_once):
    path = session(data_dir, 2)
    good = json.loads(path.read_text())
    cases = {
        "schema_version": (True, "schema_version: true is not one of 1, 2 or 3"),
        "seed": ("7", 'seed: "7" is not of type "integer"'),
        "participant_id": ("p1\n", "participant_id: "),
        "settings": ({**good["settings"], "tick_ms": 0.001}, "settings.tick_ms: 0.001 is shorter than 5 ms"),
        "games": ([{**good["games"][0], "rounds": [{**good["games"][0]["rounds"][0], "rollout": {"kind": "rollout"}}]}],
                  "games[0].rounds[0].rollout: "),
        # (found in review: a lone surrogate gave "error: 'utf-8' codec can't encode…", without the file)
        "stops": ([{"by": "\ud800"}], "stops[0].by: a lone UTF-16 surrogate, which UTF-8 cannot hold"),
        "survey": ({"ratings": {"\udcff": 1}}, "survey.ratings.\ufffd: a lone UTF-16 surrogate"),
    }
    for key, (value, said) in cases.items():
        path.write_text(json.dumps({**good, key: value}))
        content = path.read_bytes()
        rc, err = resume(data_dir, "p1_good", capsys)
        assert rc == 2 and len(err) == 1, (key, err)
        assert err[0].startswith(f"bibr-tui: error: {path}: {said}"), (key, err)
        assert err[0].endswith("; nothing was changed") and path.read_bytes() == content
    assert not app_saves_once


@pytest.mark.slow
def test_a_seeded_set_of_mutated_records_each_gives_one_line_and_never_a_traceback(tmp_path, capsys, app_saves_once):
    """104 cases of a real record (every structural kind of tests/fuzz_cases.py, then semantic mutations drawn
    with seed 21 out of some 11,000): each is refused with one line (exit 2, the file unchanged) or
    resumes. Before: 29 of these 104 gave a traceback (the issue: 66 of 320)."""
    src = session(tmp_path / "base", 7, session_id="fz1", seed=5)
    rec = json.loads(src.read_text())
    cases = fuzz_cases.record_cases(rec, 104, seed=21)
    outcomes = {"refused": 0, "resumed": 0}
    for k, case in enumerate(cases):
        d = tmp_path / f"c{k}"
        (d / "sessions").mkdir(parents=True)
        path = d / "sessions" / "fz1.json"
        path.write_bytes(case.data)
        rc, err = resume(d, "fz1", capsys)
        if rc == 0:
            outcomes["resumed"] += 1
            assert err == [], (case.name, err)
            continue
        outcomes["refused"] += 1
        assert rc == 2 and len(err) == 1 and err[0].startswith("bibr-tui: error: "), (case.name, rc, err)
        assert err[0].isprintable(), (case.name, err)
        assert path.read_bytes() == case.data, case.name
        shutil.rmtree(d)
    assert len(cases) == 104 and outcomes["refused"] >= 90, outcomes
    assert len(app_saves_once) == outcomes["resumed"]


# ---------------------------------------------------------------- the store's small items


def test_an_id_with_a_trailing_newline_is_refused_and_makes_no_file(data_dir):
    """``^…$`` with ``re.match`` admitted "p1\\n" (``$`` matches before a final newline): a file named
    ``p1\\n_….json`` was created."""
    for pid in ("p1\n", "p1\r", "p1\n\n"):
        with pytest.raises(records.BadId):
            records.validate_participant_id(pid)
        with pytest.raises(records.BadId):
            StudyRun.new(load_protocol("factorial"), SessionStore(data_dir), participant_id=pid, seed=1).save()
    assert not (data_dir / "sessions").exists() or list((data_dir / "sessions").iterdir()) == []
    assert records.LEFTOVER_PATTERN.fullmatch(".s.json.ab12.tmp\n") is None


def test_a_live_temporary_file_is_not_a_leftover_and_clean_leaves_it(data_dir, capsys):
    """A save in progress (its temporary file just written), or one of a session whose owner file names a
    process still running here, is not offered to ``clean``; an old one of a dead process is."""
    store = SessionStore(data_dir)
    lock = store.lock("s1")  # this process holds s1: its owner file names us
    try:
        sessions = store.sessions_dir
        live = sessions / ".s1.json.k2j4h1xz.tmp"  # a save of s1 in progress (old, but its holder runs)
        fresh = sessions / ".s2.json.ab12cd34.tmp"  # being written right now
        dead = sessions / ".s3.json.zz99yy88.tmp"  # left by a kill -9 an hour ago
        for p in (live, fresh, dead):
            p.write_text('{"half": ')
        hour_ago = time.time() - 3600
        for p in (live, dead):
            os.utime(p, (hour_ago, hour_ago))
        (sessions / ".s3.owner").write_text(json.dumps({"pid": 2**22 + 12345, "host": records._host(), "since": "x"}))

        assert [lo.path for lo in find_leftovers(data_dir)] == [dead]
        assert cli.main(["clean", "--leftovers", "--data-dir", str(data_dir)]) == 0
        assert live.exists() and fresh.exists() and not dead.exists()
        assert capsys.readouterr().out.count("removed ") == 1
    finally:
        lock.release(force=True)


def test_lock_files_are_private(data_dir):
    """0600, as docs/reliability.md promises (filelock made them 0644); an older 0644 lock is made 0600 too."""
    store = SessionStore(data_dir)
    lock = store.lock("s1")
    lock.release(force=True)
    assert os.stat(store.sessions_dir / ".s1.lock").st_mode & 0o777 == 0o600
    old = store.sessions_dir / ".s2.lock"
    old.write_text("")
    old.chmod(0o644)
    store.lock("s2").release(force=True)
    assert os.stat(old).st_mode & 0o777 == 0o600


def test_every_lock_bibr_tui_makes_is_private(data_dir):
    """The participant claim and the balanced-assignment lock are 0600 too (filelock's default is 0644)."""
    from bibr_tui.study import assignment, participants

    store = SessionStore(data_dir)
    store.ensure()
    participants.release(participants.claim(store, "p1"))
    assert os.stat(store.sessions_dir / ".p1.claim").st_mode & 0o777 == 0o600
    assignment.balanced_condition(data_dir, "g", ("bibr", "joint"), participant="p1", session_id="p1_x")
    locks = list((data_dir / "assignment").glob("*.lock"))
    assert locks and all(os.stat(p).st_mode & 0o777 == 0o600 for p in locks), locks


def test_a_fifo_for_an_owner_file_does_not_hang_the_lock(data_dir):
    """The owner file is read within bounds: a FIFO there (no writer) is no owner file, not a hang."""
    import threading

    store = SessionStore(data_dir)
    store.ensure()
    os.mkfifo(store.sessions_dir / ".s1.owner")
    done: list = []
    t = threading.Thread(target=lambda: done.append(store.lock("s1")), daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), "taking the lock hung on the owner FIFO"
    done[0].release(force=True)
