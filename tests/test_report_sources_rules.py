"""Rules pinned for surviving mutants of study/report.py and study/sources.py (issue #15).

Expected values come from docs/data-format.md, the modules' docstrings and the texts a researcher reads
(the reason a session file is refused, the footnotes of ``report --paper``), worked out by hand in each
test from hand-made records."""
from __future__ import annotations

import pytest
from rich.console import Console

from bibr_tui.study.report import _ours, motion_key, print_paper, session_motion
from bibr_tui.study.sources import check_record

_SESSION = {"schema_version": 2, "session_id": "s1", "participant_id": "p1", "simulated": False,
            "protocol": "factorial", "condition": "bibr", "finished_at": None}


def _record(games):
    return {**_SESSION, "games": games}


def test_check_record_names_games_that_are_not_a_list():
    """docs/data-format.md: a file lacking what every reader relies on is refused and "the reason is
    named". ``games`` an object instead of a list: the reason is "'games' is not a list"."""
    assert check_record(_record({"g": 1})) == "'games' is not a list"


def test_check_record_checks_each_game():
    """docs/data-format.md: "each game's ... keys" are checked. A game without "rounds" (it has the other
    six keys of a game) makes the record unusable: "a game lacks 'rounds'"; with its rounds it passes."""
    game = {"label": "g", "map": "m", "map_rows": [], "method": "bibr", "practice": False, "status": "complete"}
    assert check_record(_record([game])) == "a game lacks 'rounds'"
    assert check_record(_record([{**game, "rounds": []}])) is None


def test_version_1_session_is_the_cells_model_with_its_constants():
    """docs/data-format.md: version-1 files "are the cells model ... they have no motion keys"; the cells
    model's constants are cell_px 1 and block_px 1 (``settings``: cell_px 30 | 1, block_px 18 | 1)."""
    m = session_motion({"schema_version": 1, "settings": {"stop_on_success": True}})
    assert m["motion"] == "cells"
    assert m["cell_px"] == 1
    assert m["block_px"] == 1
    assert session_motion({"schema_version": 1}) == m


def test_motion_key_without_a_motion_name_is_the_cells_model():
    """docs/data-format.md: a recorded motion model with no ``motion`` key is a version-1 one, i.e. the
    cells model: its key is the cells key ("cells",) whatever constants come with it."""
    assert motion_key({}) == ("cells",)
    assert motion_key({"cell_px": 1, "block_px": 1}) == motion_key({"motion": "cells"}) == ("cells",)


@pytest.mark.parametrize("metric", ["participants.bogus", "positions.bogus"])
def test_unknown_participants_metric_is_named(metric):
    """A metric of paper_figures.toml that the report does not know is an error naming the file and the
    metric (as for every other family of metrics), so the one who mistyped it can find it."""
    with pytest.raises(KeyError) as e:
        _ours({"participants": {}}, metric, None)
    assert "paper_figures.toml" in str(e.value)
    assert repr(metric) in str(e.value)


def _paper_row(paper):
    return {"id": "F9", "where": "Fig. 9", "quantity": "steps", "map": None, "unit": "steps", "claim": None,
            "paper": paper, "ours": {"bibr": {"value": None}, "joint": {"value": None}}, "agrees": "–", "p": None}


def test_print_paper_footnotes_a_conflict_of_either_side():
    """``--paper`` marks a paper value the paper contradicts with " ‡" and footnotes it:
    "‡ ID (SIDE): the paper also prints VALUE — WHERE". Row F9: the joint side (12.0) is also printed as
    13.5 in Table II, the BIBR side (10.0) as 11.0 in the text: one footnote for each side."""
    paper = {"bibr": {"value": 10.0, "conflicts": [{"value": 11.0, "where": "§V text"}]},
             "joint": {"value": 12.0, "conflicts": [{"value": 13.5, "where": "Table II"}]}}
    console = Console(record=True, width=200, highlight=False)
    print_paper({"paper": [_paper_row(paper)]}, console)
    out = console.export_text()
    assert "‡ F9 (bibr): the paper also prints 11.0 — §V text" in out
    assert "‡ F9 (joint): the paper also prints 13.5 — Table II" in out
