"""What a reader of session files accepts (bibr_tui/records/read.py): ``check_record`` names the first
thing a file lacks that every reader relies on, and a ``SessionSource`` is a record or a problem, never
both or neither. Expected values come from docs/data-format.md, the modules' docstrings and the texts a
researcher reads (the reason a session file is refused), worked out by hand from hand-made records."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from bibr_tui.records.read import SessionSource, check_record


def test_a_session_source_has_a_record_or_a_problem_never_both_or_neither(tmp_path):
    """A file read is used (its record) or skipped (its problem): every reader lists a skipped file
    with its problem, so a source with neither would be skipped without a reason."""
    p = tmp_path / "sessions" / "s.json"
    assert SessionSource(p, tmp_path, "s", None, "not valid JSON").skipped == (str(p), "not valid JSON")
    for record, problem in ((None, None), ({"session_id": "s"}, "not valid JSON")):
        with pytest.raises(ValueError, match="either a record or a problem"):
            SessionSource(p, tmp_path, "s", record, problem)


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
    ({"schema_version": True}, "schema_version true, this bibr-tui reads 1, 2, 3"),  # a bool is an int in Python
    ({"schema_version": 2.0}, "schema_version 2.0, this bibr-tui reads 1, 2, 3"),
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


V1_RECORD = Path(__file__).parents[1] / "data" / "v1" / "sim-tiny-v1-3-001.json"


def test_check_record_checks_the_rollout_episode():
    """A round's rollout is an episode too: one lacking "ticks" is named, so is a metric that is not a
    pair; the whole record passes."""
    rec = json.loads(V1_RECORD.read_text(encoding="utf-8"))
    assert check_record(rec) is None
    lacking = copy.deepcopy(rec)
    del lacking["games"][0]["rounds"][0]["rollout"]["ticks"]
    assert check_record(lacking) == "games[0].rounds[0].rollout: missing 'ticks'"
    bad = copy.deepcopy(rec)
    bad["games"][0]["rounds"][0]["rollout"]["metrics"]["steps"] = 3
    assert check_record(bad) == "games[0].rounds[0].rollout.metrics.steps is 3, not a pair of whole numbers ≥ 0"


def test_a_bibr_or_joint_game_of_other_than_two_blocks_is_refused():
    """The writer never makes one (ibr teaches 3-4 blocks); the report would take it into the paper's
    figures (a review found a 4-block file edited to method bibr read as an Experiment 2 game)."""
    import json as _json
    from pathlib import Path as _Path

    rec = _json.loads(sorted((_Path(__file__).parents[1] / "data" / "v3").glob("*.json"))[0].read_text())
    assert check_record(rec) is None
    game = rec["games"][-1]
    n = game["n_blocks"]
    assert n > 2
    for g in rec["games"]:
        g["method"] = "bibr"
    problem = check_record(rec)
    assert problem is not None and problem.endswith(f".method is bibr, a game of 2 blocks, but the game has {n}") \
        or problem.endswith(".method is bibr, a game of 2 blocks, but the game has 3"), problem
