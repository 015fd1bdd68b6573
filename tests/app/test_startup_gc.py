"""The start-up's garbage collector (issue 27 item 4): ``bibr-tui play`` and ``study`` set the app up with
the collector paused, and when it is on again (``cli.session.run_app``, just before the app runs) what the
set-up made is frozen (``gc.freeze``): left in the youngest generation, the app's first two collections
walked all of it, about 100 ms of CPU before the first frame. When the command ends it is unfrozen, so
that a caller of ``main`` in the same process (these tests) keeps collecting it."""

from __future__ import annotations

import gc
from types import SimpleNamespace

import pytest

import bibr_tui.ui.app as ui_app
from bibr_tui.cli import main


@pytest.fixture
def at_run(monkeypatch):
    """The collector as the (stand-in) app saw it when it ran: on, and how many objects were frozen."""
    seen: dict[str, object] = {}

    def create_app(config):
        def run():
            seen.update(enabled=gc.isenabled(), frozen=gc.get_freeze_count(), app_frozen=frozen(config))
        return SimpleNamespace(run=run, study=None, save_error=None, rescued_to=None, crash_report=None,
                               stopped_by=None)

    monkeypatch.setattr(ui_app, "create_app", create_app)
    return seen


def frozen(obj) -> bool:
    """``obj`` is out of the collector's sight: no generation holds it (gc.get_objects lists them all)."""
    return not any(o is obj for g in range(3) for o in gc.get_objects(generation=g))


def test_play_runs_the_app_with_the_set_up_frozen_and_unfreezes_it_at_the_end(at_run, tmp_path):
    assert gc.get_freeze_count() == 0
    assert main(["play", "symmetric", "--keys", "qwerty", "--data-dir", str(tmp_path)]) == 0
    assert at_run["enabled"] is True
    # the modules and classes of the set-up, and the app's config made before it ran
    assert at_run["frozen"] > 10_000 and at_run["app_frozen"] is True
    assert gc.get_freeze_count() == 0 and gc.isenabled()


def test_a_play_that_fails_before_the_app_freezes_nothing(at_run, tmp_path, capsys):
    assert main(["play", "no-such-map", "--data-dir", str(tmp_path)]) != 0
    assert "error" in capsys.readouterr().err and at_run == {}
    assert gc.get_freeze_count() == 0 and gc.isenabled()


def test_a_collector_turned_off_by_the_caller_is_not_frozen_either(at_run, tmp_path):
    gc.disable()
    try:
        assert main(["play", "symmetric", "--keys", "qwerty", "--data-dir", str(tmp_path)]) == 0
        assert at_run == {"enabled": False, "frozen": 0, "app_frozen": False}
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_other_commands_freeze_nothing(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    assert main(["protocols"]) == 0
    assert calls == [] and gc.get_freeze_count() == 0
