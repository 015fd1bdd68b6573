"""Rules pinned for surviving mutants of study/report.py and records/read.py (issue #15).

Expected values come from docs/data-format.md, the modules' docstrings and the texts a researcher reads
(the reason a session file is refused, the footnotes of ``report --paper``), worked out by hand in each
test from hand-made records."""
from __future__ import annotations

import pytest
from rich.console import Console

from bibr_tui.records.read import check_record
from bibr_tui.report import _ours, motion_key, print_paper, session_motion

_SESSION = {"schema_version": 2, "session_id": "s1", "participant_id": "p1", "simulated": False,
            "protocol": "factorial", "condition": "bibr", "finished_at": None}


def _record(games):
    return {**_SESSION, "games": games}


def test_check_record_names_games_that_are_not_a_list():
    """docs/data-format.md: a file lacking what every reader relies on is refused and "the reason is
    named". ``games`` an object instead of a list: the reason is "games is an object, not a list"."""
    assert check_record(_record({"g": 1})) == "games is an object, not a list"


_GAME = {"label": "g", "map": "m", "map_sha256": "0" * 64, "map_rows": ["#"], "method": "bibr", "practice": False,
         "status": "succeeded"}


def test_check_record_checks_each_game():
    """docs/data-format.md: "each game's ... keys" are checked. A game without "rounds" (it has the other
    keys of a game) makes the record unusable, named by where it is; with its rounds it passes."""
    assert check_record(_record([_GAME])) == "games[0]: missing 'rounds'"
    assert check_record(_record([{**_GAME, "rounds": []}])) is None


@pytest.mark.parametrize(("change", "problem"), [
    ({"schema_version": True}, "schema_version true, this bibr-tui reads 1, 2"),  # a bool is an int in Python
    ({"schema_version": 2.0}, "schema_version 2.0, this bibr-tui reads 1, 2"),
    ({"simulated": 0}, "simulated is 0, not true or false"),
    ({"session_id": "../../x"}, "session_id is '../../x', not a session id (1-120 of A-Z a-z 0-9 _ -, starting "
                                "with a letter or digit)"),
    ({"session_id": "p1\n"}, "session_id is 'p1\\n', not a session id (1-120 of A-Z a-z 0-9 _ -, starting "
                              "with a letter or digit)"),
    ({"condition": ["bibr"]}, "condition is a list of 1, not bibr, joint or within"),
    ({"games": [{**_GAME, "rounds": [{"index": 0}]}]}, "games[0].rounds[0].index is 0, not a whole number ≥ 1"),
    ({"games": [{**_GAME, "first_agent": 0.0, "rounds": []}]}, "games[0].first_agent is 0.0, not 0 or 1"),
    ({"settings": {"tick_ms": -20}}, "settings.tick_ms is -20, not a number > 0"),
    ({"settings": {"motion": "pixels"}}, "settings: missing 'cell_px'"),
    ({"survey": {"ratings": {"g": 6}}}, "survey.ratings.g is 6, not a rating of 1-5"),
    ({"survey": {"comments": {"g": None}}}, "survey.comments.g is null, not a string"),
    ({"stops": [{"at": "t", "by": "kill"}]}, "stops[0].by is 'kill', not how the session stopped"),
])
def test_check_record_is_strict_about_the_types_readers_index(change, problem):
    """Types are JSON's, not Python's: a bool is not a number (nor a schema version), 2.0 is not the
    version 2, 0 is not false; a session id is a file name without a path; each problem names where."""
    assert check_record({**_record([]), **change}) == problem


def _episode_record(mutate):
    tick = {"t_ms": 20, "positions": [[1, 1], [2, 2]], "actions": ["up", None], "controllers": ["human", "hold"],
            "bumped": [False, False], "blocked": [False, False]}
    demo = {"kind": "demonstration", "status": "complete", "start_positions": [[1, 1], [2, 2]], "ticks": [tick],
            "final_positions": [[1, 1], [2, 2]], "keys": [{"t_ms": 0, "key": "w"}],
            "metrics": {k: [0, 0] for k in ("steps", "turns", "bumps", "collisions")}}
    rnd = {"index": 1, "demonstrated_agents": [0], "demonstrations": [demo], "rollout": None}
    mutate(demo, tick)
    return _record([{**_GAME, "rounds": [rnd]}])


@pytest.mark.parametrize(("mutate", "problem"), [
    (lambda d, t: None, None),
    (lambda d, t: t.update(t_ms=-1), "games[0].rounds[0].demonstrations[0].ticks[0].t_ms is -1, not a number ≥ 0"),
    (lambda d, t: t.update(positions=[[1, True], [2, 2]]),
     "games[0].rounds[0].demonstrations[0].ticks[0].positions is a list of 2, not a pair of [x, y] (whole "
     "numbers ≥ 0)"),
    (lambda d, t: t.update(actions="up"),
     "games[0].rounds[0].demonstrations[0].ticks[0].actions is 'up', not a pair of actions (up, down, left, "
     "right or null)"),
    (lambda d, t: t.pop("bumped"), "games[0].rounds[0].demonstrations[0].ticks[0]: missing 'bumped'"),
    (lambda d, t: d["keys"].append({"t_ms": 1, "key": 7}), "games[0].rounds[0].demonstrations[0].keys[1].key is 7, "
                                                           "not a string"),
    (lambda d, t: d.update(kind="rollout"), "games[0].rounds[0].demonstrations[0].kind is 'rollout', not "
                                            "demonstration"),
    (lambda d, t: d["metrics"].update(bumps=[0, -1]), "games[0].rounds[0].demonstrations[0].metrics.bumps is a "
                                                      "list of 2, not a pair of whole numbers ≥ 0"),
])
def test_check_record_names_the_first_bad_value_of_an_episode(mutate, problem):
    assert check_record(_episode_record(mutate)) == problem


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
