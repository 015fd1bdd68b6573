"""Session records of three and four blocks (issue 26 item 6): schema version 3, written by the records'
writer from real episodes (tests/nblock_sessions.py), read back by the one reader, checked, viewed and
replayed; two-block sessions stay version 2, byte for byte; every new field's bad values are named."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

import nblock_sessions as nb
from bibr_tui.records.episodes import episode_refs, recorded_problem
from bibr_tui.records.read import READABLE_SCHEMA_VERSIONS, check_record, read_session
from bibr_tui.records.store import SCHEMA_VERSION, schema_problem, schema_version_for
from bibr_tui.records.views import SessionRecord
from bibr_tui.world.episode import Episode, check_replay
from bibr_tui.world.motion import world_for_record
from ibr_builders import cells_game, demonstrate_best, play

CASES = [(3, "cells", 1), (4, "cells", 2), (3, "pixels", 1), (4, "pixels", 2)]


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[tuple, tuple]:
    """(n, motion, group size) -> (the session file's path, its text)."""
    out = {}
    for n, motion, k in CASES:
        game = nb.nblock_game(nb.world(n, motion), group_size=k)
        path = nb.write_session(tmp_path_factory.mktemp(f"n{n}{motion}"), nb.nblock_session([game]))
        out[(n, motion, k)] = (path, path.read_text(encoding="utf-8"))
    return out


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}-k{c[2]}")
def test_an_n_block_session_is_version_3_and_reads_back_checked_and_replayable(written, case):
    n, motion, k = case
    path, text = written[case]
    raw = json.loads(text)
    assert raw["schema_version"] == 3 and raw["games"][0]["n_blocks"] == n
    assert schema_problem(raw) is None and check_record(raw) is None
    rec, problem = read_session(path)
    assert problem is None
    s = SessionRecord.of(rec)
    g = s.games[0]
    assert (g.n_blocks, list(g.blocks), g.method) == (n, list(range(n)), "ibr")
    assert [r.demonstrated_agents for r in g.rounds] == [tuple(sorted((r * k + j) % n for j in range(k)))
                                                        for r in range(len(g.rounds))]
    assert recorded_problem(s) is None
    world = world_for_record(g.raw)
    assert world.n_blocks == n
    eps = s.episodes()
    assert len(episode_refs(s)) == len(eps) > 0
    for e in eps:
        assert len(e.start_positions) == len(e.final_positions) == n
        assert all(len(v) == n for v in (e.metrics.steps, e.metrics.turns, e.metrics.bumps, e.metrics.collisions))
        assert all(len(t[f]) == n for t in e.ticks for f in ("positions", "actions", "controllers", "bumped",
                                                              "blocked"))
        episode = Episode.from_json(e.raw)
        assert check_replay(world, episode) == []
        assert episode.to_json(world) == e.raw  # the episode round-trips through its JSON
        if e.is_rollout:
            assert e.success_rate == sum(world.done(i, tuple(p)) for i, p in enumerate(e.final_positions)) / n
        else:
            assert all(key["block"] in (None, *r_taught(g, e.round)) for key in e.keys)


def r_taught(g, index):
    return next(r.demonstrated_agents for r in g.rounds if r.index == index)


def test_the_key_log_of_an_n_block_demonstration_names_each_press_s_block(written):
    _, text = written[(4, "cells", 2)]
    rnd = json.loads(text)["games"][0]["rounds"][1]  # blocks 2 and 3: W A S D steers 2, the arrows 3
    keys = rnd["demonstrations"][0]["keys"]
    moves = [k for k in keys if k["outcome"] == "applied"]
    assert moves and {(k["key"] in "wasd", k["block"]) for k in moves} <= {(True, 2), (False, 3)}
    assert keys[-1] == {**keys[-1], "key": "x", "block": None}


def test_two_block_sessions_stay_version_2_without_the_new_fields(tmp_path):
    """The version of a session is the lowest that holds it: a two-block session is written as before."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import NoiseModel, simulate
    from builders import SMALL_PROTOCOL

    (path,) = simulate(parse_protocol(SMALL_PROTOCOL, "<p>"), SessionStore(tmp_path), participants=1, seed=3,
                       noise=NoiseModel(), motion="cells")
    text = Path(path).read_text(encoding="utf-8")
    rec = json.loads(text)
    assert SCHEMA_VERSION == rec["schema_version"] == 2
    assert '"n_blocks"' not in text and '"block"' not in text
    assert schema_version_for([]) == 2 and READABLE_SCHEMA_VERSIONS == (1, 2, 3)
    from bibr_tui.records import read
    from bibr_tui.world import maps

    assert read.MAX_BLOCKS == maps.MAX_BLOCKS == 4  # the reader's own copy of the maps' limit


def test_a_session_with_one_n_block_game_or_teaching_by_groups_is_version_3():
    two = nb.RecordedGame(nb.make_world(nb.resolve_map("symmetric"), "cells"), "x", [], method="bibr")
    three = nb.RecordedGame(nb.world(3, "cells"), "y", [])
    two_ibr = nb.RecordedGame(two.world, "z", [], method="ibr")
    assert schema_version_for([two]) == 2 and schema_version_for([two, three]) == 3
    assert schema_version_for([two_ibr]) == 3  # ibr on two blocks: a version-2 reader does not know the method
    assert schema_version_for([two], "ibr-k1") == 3 and schema_version_for([two], "within") == 2


def _mutate(text: str, change) -> dict:
    rec = json.loads(text)
    change(rec)
    return rec


def _first_demo(rec):
    return rec["games"][0]["rounds"][0]["demonstrations"][0]


BAD = [
    ("n_blocks 5", lambda r: r["games"][0].update(n_blocks=5),
     "games[0].n_blocks is 5, not 2 to 4 (the number of blocks)"),
    ("n_blocks 3 in version 2", lambda r: (r.update(schema_version=2), r["games"][0].update(method="bibr")),
     "games[0].n_blocks is 3, not 2 (a file of schema version 2 or older)"),
    ("ibr in version 2", lambda r: (r.update(schema_version=2), r["games"][0].pop("n_blocks")),
     "games[0].method is 'ibr', not bibr or joint"),
    ("a pair of positions", lambda r: _first_demo(r).update(start_positions=[[1, 1], [1, 2]]),
     "games[0].rounds[0].demonstrations[0].start_positions is a list of 2, not a list of 3 [x, y] (whole "
     "numbers ≥ 0) (one per block)"),
    ("a tick of two actions", lambda r: _first_demo(r)["ticks"][0].update(actions=["up", None]),
     "games[0].rounds[0].demonstrations[0].ticks[0].actions is a list of 2, not a list of 3 actions (up, down, "
     "left, right or null) (one per block)"),
    ("four metrics", lambda r: _first_demo(r)["metrics"].update(steps=[1, 2, 3, 4]),
     "games[0].rounds[0].demonstrations[0].metrics.steps is a list of 4, not a list of 3 whole numbers ≥ 0 "
     "(one per block)"),
    ("three taught", lambda r: r["games"][0]["rounds"][0].update(demonstrated_agents=[0, 1, 2]),
     "games[0].rounds[0].demonstrated_agents is a list of 3, not a list of 1 or 2 of the blocks 0-2, ascending"),
    ("taught out of order", lambda r: r["games"][0]["rounds"][0].update(demonstrated_agents=[2, 0]),
     "games[0].rounds[0].demonstrated_agents is a list of 2, not a list of 1 or 2 of the blocks 0-2, ascending"),
    ("a rate of halves", lambda r: r["games"][0]["rounds"][0]["rollout"].update(success_rate=0.5),
     "games[0].rounds[0].rollout.success_rate is 0.5, not a share of 3 blocks (0, 0.333333, 0.666667, 1)"),
    ("a key of block 3", lambda r: _first_demo(r)["keys"][0].update(block=3),
     "games[0].rounds[0].demonstrations[0].keys[0].block is 3, not null or a block 0-2"),
    ("a key of block true", lambda r: _first_demo(r)["keys"][0].update(block=True),
     "games[0].rounds[0].demonstrations[0].keys[0].block is true, not null or a block 0-2"),
    ("training of block 3", lambda r: r["games"][0]["rounds"][0]["training"][0].update(agent=3),
     "games[0].rounds[0].training[0].agent is 3, not a block 0-2"),
    ("first agent 3", lambda r: r["games"][0].update(first_agent=3),
     "games[0].first_agent is 3, not a block of its 3"),
]


#: the bad values the JSON Schema names too; the others are a length or a range against the game's
#: n_blocks, which the schema cannot compare (it bounds every per-block list at 2-4): check_record's
SCHEMA_NAMES = {"n_blocks 5", "n_blocks 3 in version 2", "ibr in version 2", "three taught",
                "taught out of order", "a key of block true"}


@pytest.mark.parametrize("name, change, problem", BAD, ids=[b[0] for b in BAD])
def test_each_new_field_s_bad_value_is_named_by_the_checker_and_the_schema(written, name, change, problem):
    _, text = written[(3, "cells", 1)]
    rec = _mutate(text, change)
    assert check_record(rec) == problem
    assert (schema_problem(rec) is not None) is (name in SCHEMA_NAMES)


def test_a_recorded_map_whose_blocks_are_not_the_game_s_is_a_recorded_problem(written):
    _, text = written[(3, "cells", 1)]
    rec = json.loads(text)
    quad = nb.world(4, "cells")
    rec["games"][0]["map_rows"] = list(quad.rows)
    assert check_record(rec) is None
    assert recorded_problem(SessionRecord.of(copy.deepcopy(rec))) == \
        "game 1: its recorded map has 4 blocks, the game 3"


@pytest.mark.parametrize("map_name, k, rounds, condition", [("trio-cells", 1, 3, "ibr-k1"),
                                                           ("quad-doorway", 2, 1, "ibr-k2")])
def test_a_session_of_the_study_s_ibr_game_is_written_read_checked_and_exported(tmp_path, map_name, k, rounds,
                                                                                 condition):
    """The study's own Game (study/game.py, teaching by groups) played to its end with the best responses of
    tests/ibr_builders.py, in a Session: version 3, its group fields checked, every episode
    replayable, exported one row per block."""
    from bibr_tui.cli import main
    from bibr_tui.records.store import Session, SessionStore

    game = cells_game(map_name, k=k, max_rounds=rounds, order="random", seed=5)
    play(game)
    n = game.n_blocks
    settings = {**game.world.motion.to_json(), "tick_ms": 100.0, "demos_per_round": 2, "max_rounds": rounds,
                "n_estimators": 10}
    s = Session(session_id=f"p-ibr_20261221T000000Z_{n:06d}", participant_id="p-ibr", protocol="multilateral",
                condition=condition, seed=5, settings=settings, games=[game], finished_at="2026-12-21T00:10:00Z")
    path = SessionStore(tmp_path / "data").save(s)
    raw = json.loads(path.read_text(encoding="utf-8"))
    g = raw["games"][0]
    assert (raw["schema_version"], g["n_blocks"], g["method"], g["group_size"]) == (3, n, "ibr", k)
    assert sorted(g["block_sequence"]) == list(range(n)) and schema_problem(raw) is None
    rec, problem = read_session(path)
    assert problem is None and recorded_problem(SessionRecord.of(rec)) is None
    bad = copy.deepcopy(raw)
    bad["games"][0]["block_sequence"] = [0] * n
    assert check_record(bad) == f"games[0].block_sequence is a list of {n}, not an order of its {n} blocks"
    bad = copy.deepcopy(raw)
    bad["games"][0]["group_size"] = 3
    assert check_record(bad) == "games[0].group_size is 3, not 1 or 2" and schema_problem(bad) is not None
    assert check_record({**raw, "schema_version": 2, "games": []}) == \
        f"condition is {condition!r}, not bibr, joint or within"
    world = world_for_record(g)
    eps = [e for r in g["rounds"] for e in [*r["demonstrations"], r["rollout"]]]
    assert all(check_replay(world, Episode.from_json(e)) == [] for e in eps)
    for r in g["rounds"]:  # every press names its block: an applied one a taught block
        keys = [k for d in r["demonstrations"] for k in d["keys"]]
        assert keys and all("block" in k for k in keys)
        assert {k["block"] for k in keys if k["outcome"] == "applied"} <= set(r["demonstrated_agents"])
    assert main(["export", str(tmp_path / "out"), "--data-dir", str(tmp_path / "data")]) == 0
    import csv

    with open(tmp_path / "out" / "episode_blocks.csv", encoding="utf-8", newline="") as f:
        blocks = list(csv.DictReader(f))
    assert len(blocks) == n * len(eps) and {b["block"] for b in blocks} == {str(i) for i in range(n)}


#: schema-3 files as the study wrote them on the day version 3 came (bibr-tui simulate of a tiny protocol of
#: trio-cells and quad-doorway, cells model, conditions ibr-k1 and ibr-k2): later versions must keep reading
#: and replaying them as they are
V3 = Path(__file__).parents[1] / "data" / "v3"


@pytest.mark.parametrize("name", sorted(p.name for p in V3.glob("*.json")))
def test_the_version_3_fixtures_read_check_and_replay_equal(name):
    path = V3 / name
    raw = json.loads(path.read_text(encoding="utf-8"))
    assert raw["schema_version"] == 3 and schema_problem(raw) is None
    rec, problem = read_session(path)
    assert problem is None
    s = SessionRecord.of(rec)
    assert recorded_problem(s) is None and {g.n_blocks for g in s.games} == {3, 4}
    n_eps = 0
    for g in s.games:
        world = world_for_record(g.raw)
        for e in g.episodes():
            episode = Episode.from_json(e.raw)
            assert check_replay(world, episode) == [] and episode.to_json(world) == e.raw
            n_eps += 1
    assert n_eps >= 10


def test_a_resume_refuses_an_n_block_record_whose_lists_are_not_its_blocks(tmp_path):
    """study --resume checks a record as every reader does (check_record) beside the JSON Schema, which
    cannot tie a list's length to n_blocks: a tick of two positions in a 3-block game was a ValueError
    from numpy, and metrics of two were resumed and saved again, unreadable to the report."""
    from bibr_tui.errors import ResumeError
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.game import GameSettings
    from bibr_tui.study.protocol import GameSpec, Protocol
    from bibr_tui.study.run import StudyRun

    settings = GameSettings(motion="cells", demos_per_round=2, max_rounds=4)
    p = Protocol("groups", (GameSpec("trio", "trio-cells", "participant", settings=settings),), survey=False,
                 conditions=("ibr-k1", "ibr-k2"))
    run = StudyRun.new(p, SessionStore(tmp_path), seed=5, simulated=True, condition="ibr-k1")
    g = run.next_game()
    demonstrate_best(g)
    run.save()
    run.close()
    good = json.loads(run.path.read_text(encoding="utf-8"))
    demo = ("games", 0, "rounds", 0, "demonstrations", 0)
    for path, value, where in (((*demo, "ticks", 0, "positions"), [[1, 1], [1, 2]], "ticks[0].positions"),
                               ((*demo, "metrics", "steps"), [1, 2], "metrics.steps"),
                               ((*demo, "keys", 0, "block"), 3, "keys[0].block")):
        bad = copy.deepcopy(good)
        parent = bad
        for k in path[:-1]:
            parent = parent[k]
        parent[path[-1]] = value
        run.path.write_text(json.dumps(bad), encoding="utf-8")
        with pytest.raises(ResumeError, match=rf"games\[0\]\.rounds\[0\]\.demonstrations\[0\]\.{re.escape(where)} is"):
            StudyRun.resume(SessionStore(tmp_path), run.session.session_id, p)
    run.path.write_text(json.dumps(good), encoding="utf-8")
    StudyRun.resume(SessionStore(tmp_path), run.session.session_id, p).close()
