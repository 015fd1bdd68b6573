"""``bibr-tui study`` and ``play`` start the app with the cyclic garbage collector paused (bibr_tui/cli:
``main`` pauses it, ``cli.session.run_app`` ends the pause just before the app runs): the app itself always
runs with it, and every command ends with the collector as it found it, also one that fails."""

from __future__ import annotations

import gc
from types import SimpleNamespace

import pytest

import bibr_tui.cli.play as play_command
import bibr_tui.ui.app as ui_app
from bibr_tui.cli import main


@pytest.fixture
def seen(monkeypatch):
    """What the collector was when the app was set up and when it ran (a stand-in app: no terminal)."""
    states: dict[str, bool] = {}
    setup = play_command.app_config

    def app_config(*args, **kwargs):
        states["set-up"] = gc.isenabled()
        return setup(*args, **kwargs)

    def create_app(config):
        def run():
            states["run"] = gc.isenabled()
        return SimpleNamespace(run=run, study=None, save_error=None, rescued_to=None, crash_report=None,
                               stopped_by=None)

    monkeypatch.setattr(play_command, "app_config", app_config)
    monkeypatch.setattr(ui_app, "create_app", create_app)
    return states


def test_play_sets_the_app_up_without_the_collector_and_runs_it_with(seen, tmp_path):
    assert gc.isenabled()
    assert main(["play", "symmetric", "--keys", "qwerty", "--data-dir", str(tmp_path)]) == 0
    assert seen == {"set-up": False, "run": True}
    assert gc.isenabled()


def test_a_play_that_fails_before_the_app_leaves_the_collector_on(seen, tmp_path, capsys):
    assert main(["play", "no-such-map", "--data-dir", str(tmp_path)]) != 0
    assert "error" in capsys.readouterr().err and seen == {}
    assert gc.isenabled()
    with pytest.raises(SystemExit):
        main(["play", "--no-such-flag"])
    assert gc.isenabled()


def test_a_collector_turned_off_by_the_caller_stays_off(seen, tmp_path):
    gc.disable()
    try:
        assert main(["play", "symmetric", "--keys", "qwerty", "--data-dir", str(tmp_path)]) == 0
        assert seen == {"set-up": False, "run": False}
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_other_commands_leave_the_collector_alone(capsys, monkeypatch):
    calls = []
    monkeypatch.setattr(gc, "disable", lambda: calls.append("disable"))  # (main's finally re-enables anyway)
    assert main(["protocols"]) == 0
    assert gc.isenabled() and calls == []
