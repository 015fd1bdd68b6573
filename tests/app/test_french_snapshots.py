"""Snapshots of the participant's screens in French at 80 x 24 (issue 28): the welcome, the instructions on
an AZERTY keyboard and a game, to see that the longer words still fit. Update with ``--snapshot-update``
and look at the SVGs (or PNGs made of them) before committing."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from bibr_tui.i18n import set_language
from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui.keyinput import set_keymap
from bibr_tui.world.keymaps import AZERTY, QWERTY
from helpers import make_app
from ui_driver import halfway_between_cells as halfway

CONSENT = ("En continuant, vous acceptez que vos démonstrations soient enregistrées sous un identifiant "
           "pseudonyme. Vous pouvez arrêter à tout moment avec Ctrl+Q.")  # (a French lab's protocol text)


@pytest.fixture
def rel_data_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    yield Path("data")
    set_language("en")
    set_keymap(QWERTY)


def make(data_dir, **kw):
    base = dict(protocol=play("symmetric", "bibr"), data_dir=data_dir, seed=5, manual_clock=True,
                participant="snap", condition="bibr", skip_welcome=True, language="fr", keys=AZERTY)
    return make_app(**{**base, **kw})


def test_welcome_fr(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=replace(factorial(), consent=CONSENT), skip_welcome=False, kiosk=True)
    assert snap_compare(app, terminal_size=(80, 24))


def test_instructions_fr(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=factorial())
    assert snap_compare(app, terminal_size=(80, 24))


def test_game_fr(snap_compare, rel_data_dir):
    app = make(rel_data_dir, protocol=play("symmetric", "joint"), condition="joint")
    assert snap_compare(app, terminal_size=(80, 24), run_before=halfway)
