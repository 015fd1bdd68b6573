from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from bibr_tui.errors import BadId, SessionTooLarge
from bibr_tui.records import store as records
from bibr_tui.records.store import Session, SessionStore, atomic_write_text, scan_sessions


def make_session(**kw):
    base = dict(session_id="p-1_x", participant_id="p-1", protocol="test", condition="joint", seed=1,
                settings={"tick_ms": 100, "demos_per_round": 5, "max_rounds": 5, "n_estimators": 10})
    return Session(**{**base, **kw})


def test_data_dir_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("BIBR_TUI_DATA_DIR", str(tmp_path / "env"))
    assert records.resolve_data_dir(str(tmp_path / "cli")) == tmp_path / "cli"
    assert records.resolve_data_dir(None) == tmp_path / "env"
    monkeypatch.delenv("BIBR_TUI_DATA_DIR")
    assert records.resolve_data_dir(None) == records.default_data_dir()
    assert "bibr-tui" in str(records.default_data_dir())


def test_sessions_are_private_files_in_a_private_folder(data_dir, session_validator):
    store = SessionStore(data_dir)
    path = store.save(make_session())
    assert stat.S_IMODE(os.stat(data_dir).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(store.sessions_dir).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    session_validator.validate(json.loads(path.read_text()))
    assert store.session_files() == [path]


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path, monkeypatch):
    target = tmp_path / "s.json"
    atomic_write_text(target, "old")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"], "the temporary file is removed"


def test_temporary_files_are_never_listed_as_sessions(data_dir):
    store = SessionStore(data_dir)
    store.ensure()
    (store.sessions_dir / ".p-1_x.json.abc.tmp").write_text("{")
    assert store.session_files() == []


@pytest.mark.parametrize("pid", ["", "../etc", "a/b", "x" * 41, "[bold]", "-lead", "ü"])
def test_bad_participant_ids_are_refused(pid):
    with pytest.raises(BadId, match="participant id"):
        records.validate_participant_id(pid)


def test_generated_participant_ids_are_valid():
    for _ in range(50):
        records.validate_participant_id(records.new_participant_id())
    sid = records.new_session_id("p-1")
    assert sid.startswith("p-1_") and "/" not in sid


def test_session_ids_that_are_not_file_names_are_refused(data_dir):
    with pytest.raises(BadId):
        SessionStore(data_dir).path_for("../x")


def test_scan_sessions_offers_only_unfinished_real_sessions_with_games_and_names_unreadable_files(data_dir):
    """records.scan_sessions: a participant may resume a session that is not finished, not simulated,
    not a `play` session and has a game; every file that cannot be read is named, with a reason."""
    from bibr_tui.study.protocol import factorial, play
    from bibr_tui.study.run import StudyRun

    store = SessionStore(data_dir)

    def make(pid, protocol=None, *, simulated=False, game=True, finish=False):
        run = StudyRun.new(protocol or factorial(), store, participant_id=pid, seed=1, condition="joint",
                       simulated=simulated)
        if game:
            run.next_game()
        run.save()
        if finish:
            run.finish()
        run.close()
        return run.session

    good = make("resume-me")
    make("finished", finish=True)
    make("simulated", simulated=True)
    make("played", play("symmetric", "joint"))
    make("no-games", game=False)
    (store.sessions_dir / "broken.json").write_text("{")
    (store.sessions_dir / f".{good.session_id}.json.x1.tmp").write_text("{")  # a crash's leftover
    unfinished, unreadable = scan_sessions(store)
    assert unfinished == [{"session_id": good.session_id, "participant_id": "resume-me", "protocol": "factorial",
                           "started_at": good.started_at}]
    # a file without its start time is still offered, the time shown as "?"
    path = store.path_for(good.session_id)
    rec = json.loads(path.read_text())
    del rec["started_at"]
    path.write_text(json.dumps(rec))
    assert [u["started_at"] for u in scan_sessions(store)[0]] == ["?"]
    assert [Path(p).name for p, _ in unreadable] == ["broken.json"]
    assert all(reason for _, reason in unreadable)


def test_participant_ids_are_p_dash_six_unambiguous_characters():
    """records.new_participant_id: "p-" and 6 of a-z 2-9 without the look-alikes i, l, o (nor 0, 1)."""
    import re

    alphabet = set("abcdefghjkmnpqrstuvwxyz23456789")
    ids = [records.new_participant_id() for _ in range(300)]
    assert all(re.fullmatch(r"p-[a-z2-9]{6}", i) for i in ids), ids[:3]
    used = {ch for i in ids for ch in i[2:]}
    assert used <= alphabet and len(used) > 20, "drawn from the whole alphabet"
    assert len(set(ids)) == len(ids)


def test_the_default_data_dir_is_the_platform_s_folder_named_bibr_tui():
    from platformdirs import user_data_dir

    assert records.default_data_dir().name == "bibr-tui"
    assert records.default_data_dir() == Path(user_data_dir("bibr-tui", appauthor=False))


def test_hidden_json_files_are_not_sessions(data_dir):
    store = SessionStore(data_dir)
    path = store.save(make_session())
    (store.sessions_dir / ".hidden.json").write_text("{}")
    assert store.session_files() == [path]


def test_session_ids_are_participant_utc_time_and_six_hex_digits(monkeypatch):
    """records.new_session_id: "<participant>_<YYYYmmddTHHMMSSZ in UTC>_<6 hex digits>"."""
    import re
    import time
    from datetime import datetime, timezone

    fixed = datetime(2026, 1, 2, 3, 4, 5, tzinfo=timezone.utc)
    sid = records.new_session_id("p-1", fixed)
    assert re.fullmatch(r"p-1_20260102T030405Z_[0-9a-f]{6}", sid), sid
    # without a time: now, in UTC whatever the local time zone
    monkeypatch.setenv("TZ", "Etc/GMT+5")
    time.tzset()
    try:
        before = datetime.now(timezone.utc).replace(microsecond=0)
        stamp = records.new_session_id("p-1").split("_")[1]
        after = datetime.now(timezone.utc)
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    got = datetime.strptime(stamp, "%Y%m%dT%H%M%SZ").replace(tzinfo=timezone.utc)
    assert before <= got <= after


def test_loading_a_missing_or_oversized_session_says_why(data_dir):
    store = SessionStore(data_dir)
    store.ensure()
    with pytest.raises(FileNotFoundError, match="no session 'nope' in"):
        store.load("nope")
    limit = records.MAX_SESSION_BYTES
    assert limit == 64 * 2**20
    at_limit = store.path_for("at-limit")
    with open(at_limit, "wb") as f:  # valid JSON of exactly the limit: loaded
        f.write(b"{}" + b" " * (limit - 2))
    assert store.load("at-limit") == {}
    over = store.path_for("over")
    with open(over, "wb") as f:
        f.truncate(limit + 1)
    with pytest.raises(SessionTooLarge, match=r"over.json: larger than 64 MiB; not loaded"):
        store.load("over")


def test_a_session_is_locked_by_one_holder_and_a_second_is_refused_at_once(data_dir):
    """SessionStore.lock: sessions/.<id>.lock, held with an OS lock; another holder is refused at once
    (timeout 0) with SessionBusy, and the session is free again once released."""
    import time

    store = SessionStore(data_dir)
    first = store.lock("p-1_x")
    assert (store.sessions_dir / ".p-1_x.lock").exists()
    t0 = time.monotonic()
    with pytest.raises(records.SessionBusy, match="session p-1_x is open in another bibr-tui; it is never "
                                                  "written by two at once"):
        store.lock("p-1_x")
    assert time.monotonic() - t0 < 0.9, "refused at once, not after waiting"
    first.release()
    store.lock("p-1_x").release()


def test_file_names_of_sessions_and_folders():
    """path_for refuses ids that are no plain file name; ensure() makes the whole data dir path."""
    store = SessionStore(Path("/nonexistent"))
    for bad in ("a/b", "a\\b", ".hidden", "../x"):
        with pytest.raises(BadId, match=r"^session id .* cannot be a file name$"):
            store.path_for(bad)
    assert store.path_for("p-1_x").name == "p-1_x.json"


def test_the_data_dir_is_made_with_its_parents(tmp_path):
    store = SessionStore(tmp_path / "a" / "b" / "data")
    store.ensure()
    assert store.sessions_dir.is_dir()
    assert stat.S_IMODE(os.stat(tmp_path / "a" / "b" / "data").st_mode) == 0o700


def test_session_records_name_their_condition_assignment_and_start_time(monkeypatch):
    import re
    import time
    from datetime import datetime, timezone

    with pytest.raises(ValueError, match=r"^unknown condition 'solo' \(known: bibr, joint, within, ibr-k1, ibr-k2\)$"):
        make_session(condition="solo")
    rec = json.loads(make_session().to_json_text())
    assert rec["assignment"] == "random" and rec["protocol_source"] == "bundled"
    monkeypatch.setenv("TZ", "Etc/GMT-3")
    time.tzset()
    try:
        before = datetime.now(timezone.utc).replace(microsecond=0)
        stamp = records.utc_now()
        after = datetime.now(timezone.utc)
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", stamp), stamp
    got = datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=timezone.utc)
    assert before <= got <= after, "UTC, whatever the local time zone"


# --- reading session files: records/read.py --------------------------------------------------------------

def _write_record(folder: Path, sid: str, **kw) -> Path:
    rec = {**make_session(session_id=sid).to_json(), **kw}
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{sid}.json"
    path.write_text(json.dumps(rec))
    return path


def test_session_sources_are_read_in_the_order_of_the_dirs_and_names_with_their_problems(tmp_path):
    """iter_session_sources: a SessionSource per file (record or problem), the dirs in the order given."""
    from bibr_tui.records.read import SessionSource, iter_session_sources

    a, b = tmp_path / "a", tmp_path / "b"
    _write_record(a / "sessions", "s2")
    _write_record(a / "sessions", "s1")
    _write_record(b / "sessions", "s0", simulated=True)
    (b / "sessions" / "bad.json").write_text("[1, 2]")
    got = list(iter_session_sources([a, b]))
    assert [(s.path.name, s.data_dir, s.session_id) for s in got] == [
        ("s1.json", a, "s1"), ("s2.json", a, "s2"), ("bad.json", b, "bad"), ("s0.json", b, "s0")]
    assert got[0].record["session_id"] == "s1" and got[0].problem is None and got[0].duplicate_of == ()
    assert got[2].record is None and got[2].problem == "not a JSON object"
    with pytest.raises(AttributeError):
        got[0].problem = "x"  # frozen
    assert isinstance(got[0], SessionSource)
    # simulated sessions only when asked; a file with a problem is always named
    assert [s.session_id for s in iter_session_sources([a, b], include_simulated=False)] == ["s1", "s2", "bad"]


def test_a_renamed_copy_of_a_session_is_not_counted_twice(tmp_path):
    from bibr_tui.records.read import iter_session_sources

    first = _write_record(tmp_path / "a" / "sessions", "s1")
    renamed = tmp_path / "b" / "sessions" / "s1 (copy).json"
    renamed.parent.mkdir(parents=True)
    renamed.write_bytes(first.read_bytes())
    got = list(iter_session_sources([tmp_path / "a", tmp_path / "b"]))
    assert got[0].record is not None
    assert got[1].record is None and got[1].problem == f"holds session s1, already read from {first}; skipped"


def test_one_size_check_for_every_reader(tmp_path):
    """The report, the resume list and SessionStore.load refuse the same files: over MAX_SESSION_BYTES."""
    from bibr_tui.records.read import SessionTooLarge, read_bounded, read_session

    store = SessionStore(tmp_path)
    store.ensure()
    big = store.path_for("big")
    with open(big, "wb") as f:
        f.truncate(records.MAX_SESSION_BYTES + 1)
    with pytest.raises(SessionTooLarge, match="big.json: larger than 64 MiB; not loaded"):
        read_bounded(big)
    assert read_session(big) == (None, f"{records.MAX_SESSION_BYTES + 1} bytes, over the 64 MiB limit")
    assert scan_sessions(store)[1] == [(str(big), f"{records.MAX_SESSION_BYTES + 1} bytes, over the 64 MiB limit")]


def test_records_and_report_do_not_import_each_other():
    """records/read.py is the one reader; records (the writer) and report (a reader) stand on it."""
    import ast
    import inspect

    from bibr_tui import report
    from bibr_tui.records import read as sources

    def imported(mod):
        tree = ast.parse(inspect.getsource(mod))
        return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module} | {
            a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}

    assert "bibr_tui.report" not in imported(records)
    assert "bibr_tui.records.store" not in imported(report)
    assert {m for m in imported(sources) if m.startswith("bibr_tui")} <= {"bibr_tui.safe_io", "bibr_tui.errors",
                                                                         "bibr_tui.world.motion", "bibr_tui.records"}, \
        "the reader imports nothing of the project but the bounded reads, the errors, the motion models and " \
        "its package's constants"
    import bibr_tui.records as package

    assert imported(package) == set(), "the package holds constants only (the versions read, the limits)"
