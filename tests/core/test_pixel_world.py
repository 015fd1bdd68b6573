"""The pixel world of §V-A: 8×10 cells of 30 px, 18 px blocks gliding 2 px per 20 ms tick."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bibr_tui.world.episode import EpisodeRecorder, check_replay
from bibr_tui.world.maps import MapError, parse_map, resolve_map
from bibr_tui.world.motion import ACTIONS, PIXELS, MotionError, make_world, world_for_record

DATA = Path(__file__).parents[1] / "data"
SYM = make_world(resolve_map("symmetric"), "pixels")


def grid(*rows: str):
    return parse_map("name: t\n\n" + "\n".join(rows) + "\n", "<test>")


def inside_walls(w, pos) -> bool:
    """Independent of World.fits: every pixel of the block on the map and on a floor cell."""
    x, y = pos
    b = 18
    if x < 0 or y < 0 or x + b > 30 * w.map.width or y + b > 30 * w.map.height:
        return False
    return all(w.map.rows[py // 30][px // 30] != "#" for px in (x, x + b - 1) for py in (y, y + b - 1))


# --- constants and geometry, from the paper and the issue ----------------------------------------

def test_the_constants_are_the_paper_s():
    assert (PIXELS.cell_px, PIXELS.step_px, PIXELS.tick_ms) == (30, 2, 20.0)  # §V-A: "scaled by 30", "2 pixels per 20 ms"
    assert PIXELS.block_px == 18 and PIXELS.turning_window == 7
    assert SYM.starts == ((6, 6), (276, 6)), "centred in the start cells (0,0) and (0,9)"
    assert len(SYM.all_positions()) == len(set(SYM.all_positions()))
    assert all(x % 2 == 0 and y % 2 == 0 for x, y in SYM.all_positions()), "the 2-px lattice"


def test_a_turn_into_a_side_corridor_succeeds_from_exactly_seven_positions():
    # a corridor along row 1 with a one-cell opening downwards at column 3
    w = make_world(grid("##########", "#A......bB", "###.######", "###a######"), "pixels")
    ok = []
    for x in range(30 * 1, 30 * 6, 2):
        pos = (x, 42)  # flush with the corridor's floor
        if not w.fits(pos):
            continue
        r = w.step((pos, w.starts[1]), ("down", None))
        ok.append(not r.bumped[0])
    # the block moves down only while its 18 px lie within the opening's 30 px: x in 90..102
    assert sum(ok) == 7
    assert [x for x in range(30, 180, 2) if w.fits((x, 44))] == list(range(90, 103, 2))


def test_a_block_is_done_only_when_it_lies_inside_its_goal_cell():
    w = SYM  # left goal 'a' at row 7, column 7: pixels x 210..240, y 210..240
    assert w.done(0, (210, 210)) and w.done(0, (222, 222)) and w.done(0, (216, 214))
    assert not w.done(0, (208, 214)) and not w.done(0, (224, 214)) and not w.done(0, (216, 224))
    assert not w.done(1, (216, 214)), "the other block's goal is not its goal"


def test_blocks_meeting_head_on_in_the_doorway_both_stop_and_it_is_a_collision():
    p = ((130, 96), (150, 96))  # 20 px apart in the doorway row, facing each other
    r = SYM.step(p, ("right", "left"))
    assert r.positions == p and r.blocked == (True, True) and r.bumped == (False, False)


def test_a_block_crossing_just_behind_the_other_waits_for_it():
    # left block moving right along row 3, right block coming down column 6 into its path
    p = ((184, 96), (180, 78))
    r = SYM.step(p, ("right", "down"))
    assert r.positions == ((186, 96), (180, 78)) and r.blocked == (False, True)


def test_following_is_allowed():
    p = ((100, 96), (118, 96))  # touching, both moving right
    r = SYM.step(p, ("right", "right"))
    assert r.positions == ((102, 96), (120, 96)) and r.blocked == (False, False)


def test_a_map_too_large_for_the_pixel_model_is_refused_in_one_line():
    with pytest.raises(MotionError, match="at most 12 x 16"):
        make_world(resolve_map("pilot-large"), "pixels")
    with pytest.raises(MotionError, match="unknown motion model 'bogus'"):
        make_world(resolve_map("pilot"), "bogus")


# --- properties ------------------------------------------------------------------------------------

@st.composite
def small_maps(draw):
    h, w = draw(st.integers(3, 8)), draw(st.integers(3, 10))
    cells = [[draw(st.sampled_from("..#")) for _ in range(w)] for _ in range(h)]
    spots = draw(st.lists(st.tuples(st.integers(0, h - 1), st.integers(0, w - 1)), min_size=4, max_size=4,
                          unique=True))
    for (r, c), ch in zip(spots, "ABab"):
        cells[r][c] = ch
    try:
        return make_world(grid(*("".join(row) for row in cells)), "pixels")
    except MapError:
        return None


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(small_maps(), st.lists(st.tuples(st.sampled_from([*ACTIONS, None]), st.sampled_from([*ACTIONS, None])),
                              min_size=1, max_size=300))
def test_blocks_never_enter_walls_or_each_other_move_at_most_2_px_and_stay_done(w, actions):
    if w is None:
        return
    rec = EpisodeRecorder(w, "demonstration")
    for acts in actions:
        before = rec.positions
        done = (w.done(0, before[0]), w.done(1, before[1]))
        rec.tick(acts, ("human", "human"), 0.0)
        after = rec.positions
        for i in (0, 1):
            assert inside_walls(w, after[i])
            dx, dy = after[i][0] - before[i][0], after[i][1] - before[i][1]
            assert (abs(dx) + abs(dy)) in (0, 2) and (dx == 0 or dy == 0)
            if done[i]:
                assert after[i] == before[i]
        a, b = after
        assert not (abs(a[0] - b[0]) < 18 and abs(a[1] - b[1]) < 18), "the blocks never overlap"
    ep = rec.finish("abandoned")
    assert check_replay(w, ep) == []


# --- learning on pixel states ----------------------------------------------------------------------

def test_forest_policy_equals_sklearn_predict_on_pixel_states():
    import numpy as np
    from sklearn.ensemble import RandomForestClassifier

    from bibr_tui.learning.policy import ACTION_INDEX, ForestPolicy, features
    from bibr_tui.study.game import Game
    from bibr_tui.study.headless import scripted_demonstration

    g = Game(SYM, "joint", label="s", seed=1, index=1)
    eps = [scripted_demonstration(g, k, tick_ms=20) for k in range(3)]
    X = [features(t.positions) for e in eps for t in e.ticks if t.actions[0] is not None]
    y = [ACTION_INDEX[t.actions[0]] for e in eps for t in e.ticks if t.actions[0] is not None]
    rng = random.Random(0)
    pos = SYM.all_positions()
    states = [(rng.choice(pos), rng.choice(pos)) for _ in range(20000)]
    for labels in (y, [rng.randrange(4) for _ in y]):
        forest = RandomForestClassifier(n_estimators=10, random_state=3).fit(np.asarray(X), np.asarray(labels))
        ours = ForestPolicy(forest)
        want = forest.predict(np.asarray([features(s) for s in states]))
        assert [ours(s) for s in states] == [ACTIONS[int(k)] for k in want]


def test_a_looping_rollout_counts_its_metrics_as_if_it_ran_to_the_horizon():
    from bibr_tui.learning.rollout import horizon_for, rollout

    # left block: right until x >= 60, then left until x <= 20: a cycle; right block holds
    def pol(pos):
        x = pos[0][0]
        return "right" if (x // 2) % 20 < 10 else "left"

    w = SYM
    assert horizon_for(w) == 2 * len(w.map.free) * 15  # documented: 2 × free cells × ticks per cell
    ep = rollout(w, (pol, None))
    assert ep.end_reason == "loop" and ep.loop_start is not None and len(ep.ticks) < ep.horizon
    # run it for real to the horizon, counting by the paper's definitions
    pos, steps, turns, bumps, last = w.starts, [0, 0], 0, 0, None
    for _ in range(ep.horizon):
        a = pol(pos)
        steps[0] += not w.done(0, pos[0])
        steps[1] += not w.done(1, pos[1])
        turns += last is not None and a != last
        last = a
        r = w.step(pos, (a, None))
        bumps += r.bumped[0]
        pos = r.positions
    assert ep.metrics.steps == tuple(steps) and ep.metrics.turns[0] == turns and ep.metrics.bumps[0] == bumps
    assert check_replay(w, ep) == []


# --- the scripted demonstrator in pixels ---------------------------------------------------------

@pytest.mark.parametrize("name", ["symmetric", "asymmetric", "pilot"])
@pytest.mark.parametrize("method", ["joint", "bibr"])
def test_the_noiseless_scripted_demonstrator_teaches_every_paper_map(name, method):
    from bibr_tui.study.game import Game
    from bibr_tui.study.headless import play_game

    w = make_world(resolve_map(name), "pixels")
    g = play_game(Game(w, method, label=name, seed=3, index=1), 7, tick_ms=20)
    assert g.status == "succeeded"
    for r in g.rounds:
        for e in [*r.demonstrations, *([r.rollout] if r.rollout else [])]:
            assert check_replay(w, e) == []
        assert all(d.status == "complete" for d in r.demonstrations)


def test_a_late_turn_overshoots_and_an_early_one_bumps():
    """The noise acts in milliseconds: presses far from the turning window's middle go wrong."""
    from bibr_tui.study.game import Game
    from bibr_tui.study.headless import NO_NOISE, NoiseModel, noisy_demonstration

    w = make_world(resolve_map("pilot"), "pixels")
    exact = noisy_demonstration(Game(w, "bibr", label="p", seed=0, index=1), 1,
                                NO_NOISE)
    sloppy = [noisy_demonstration(Game(w, "bibr", label="p", seed=0, index=1), k,
                                  NoiseModel(timing_sd_ms=120, reaction_ms=250, wrong_turn=0))
              for k in range(6)]
    assert exact.metrics.bumps[0] == 0
    assert sum(e.metrics.bumps[0] for e in sloppy) > 0
    assert all(e.metrics.steps[0] >= exact.metrics.steps[0] - 3 for e in sloppy)


# --- records ---------------------------------------------------------------------------------------

def test_a_pixel_session_records_the_motion_validates_and_its_text_is_its_json(data_dir, session_validator):
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.headless import play_game
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.run import StudyRun

    run = StudyRun.new(load_protocol("factorial"), SessionStore(data_dir), participant_id="px", seed=4,
                       condition="bibr")
    game = run.next_game()
    play_game(game, 1, on_change=run.save, tick_ms=run.tick_ms)
    path = run.finish()
    rec = json.loads(path.read_text())
    session_validator.validate(rec)
    assert rec["schema_version"] == 2
    st_ = rec["settings"]
    assert (st_["motion"], st_["cell_px"], st_["step_px"], st_["block_px"], st_["tick_ms"]) == ("pixels", 30, 2, 18, 20)
    assert rec["games"][0]["motion"]["motion"] == "pixels"
    assert json.loads(run.session.to_json_text()) == json.loads(json.dumps(run.session.to_json()))
    w = world_for_record(rec["games"][0])
    from bibr_tui.world.episode import Episode

    for r in rec["games"][0]["rounds"]:
        for e in r["demonstrations"]:
            assert check_replay(w, Episode.from_json(e)) == []


def test_version_1_files_still_load_report_and_replay(data_dir, session_validator):
    import shutil

    from bibr_tui import report
    from bibr_tui.records.read import load_sessions
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.game import ResumeError
    from bibr_tui.study.run import StudyRun
    from bibr_tui.world.episode import Episode

    (data_dir / "sessions").mkdir(parents=True)
    for p in (DATA / "v1").glob("*.json"):
        shutil.copy(p, data_dir / "sessions" / p.name)
    loaded = load_sessions(data_dir)
    assert len(loaded.sessions) == 2 and not loaded.unreadable
    for rec in loaded.sessions:
        session_validator.validate(rec)
        assert rec["schema_version"] == 1
        for g in rec["games"]:
            w = world_for_record(g)
            assert w.motion.name == "cells"
            for r in g["rounds"]:
                for e in [*r["demonstrations"], *([r["rollout"]] if r["rollout"] else [])]:
                    assert check_replay(w, Episode.from_json(e)) == []
    rep = report.build_from_dirs([data_dir], include_simulated=True, motion="cells").to_json()
    assert rep["included"]["between_sessions"] == 2
    with pytest.raises(ResumeError, match="schema version 1"):
        StudyRun.resume(SessionStore(data_dir), loaded.sessions[0]["session_id"])


# --- bad input -------------------------------------------------------------------------------------

def test_bad_motion_input_is_one_line_and_exit_2(tmp_path, capsys):
    from bibr_tui.cli import main
    from bibr_tui.study.protocol import ProtocolError, load_protocol

    assert main(["play", "pilot-large", "--data-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at most 12 x 16" in err[0] and "--motion cells" in err[0]
    with pytest.raises(SystemExit) as exc:
        main(["play", "pilot", "--tick-ms", "2", "--data-dir", str(tmp_path)])
    assert exc.value.code == 2 and "too short a tick" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--participants", "1", "--seed", "1", "--motion", "hexes"])
    assert exc.value.code == 2
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\n[defaults]\nmotion = "hexes"\n[[games]]\nlabel = "g"\nmap = "pilot"\n')
    with pytest.raises(ProtocolError, match=r"bad\.toml:3: motion must be one of pixels, cells"):
        load_protocol(str(bad))
