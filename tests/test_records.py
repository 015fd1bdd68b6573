from __future__ import annotations

import json
import os
import stat

import pytest

from bibr_tui.study import records
from bibr_tui.study.records import Session, SessionStore, atomic_write_text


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
    with pytest.raises(ValueError, match="participant id"):
        records.validate_participant_id(pid)


def test_generated_participant_ids_are_valid():
    for _ in range(50):
        records.validate_participant_id(records.new_participant_id())
    sid = records.new_session_id("p-1")
    assert sid.startswith("p-1_") and "/" not in sid


def test_session_ids_that_are_not_file_names_are_refused(data_dir):
    with pytest.raises(ValueError):
        SessionStore(data_dir).path_for("../x")
