"""The replay viewer (bibr_tui/ui/screens/replay.py, docs/replay.md): a recorded episode drawn again by the
game's maze, tick by tick, at the recorded speed; the chooser; ``bibr-tui replay``'s bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from textual.app import App

from bibr_tui.cli import main
from bibr_tui.records.episodes import episode_refs, find_episode
from bibr_tui.records.store import SessionStore
from bibr_tui.records.views import SessionRecord
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.replay_app import ReplayApp
from bibr_tui.ui.screens.replay import (
    EpisodeListScreen,
    ReplayError,
    ReplayScreen,
    check_selection,
    frame_times,
    load_session,
    prefix_metrics,
)
from bibr_tui.ui.texts import count
from bibr_tui.world.episode import Episode, compute_metrics
from bibr_tui.world.motion import world_for_record

#: two games of two rounds of two demonstrations: short enough to simulate once per module
SMALL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 2
stop_on_success = false
[[games]]
label = "one"
map = "pilot"
[[games]]
label = "two"
map = "asymmetric"
"""


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> tuple[Path, dict]:
    """A simulated BIBR session (with the noise model: bumps and turns to count), its data dir and record."""
    data = tmp_path_factory.mktemp("replay") / "data"
    proto = parse_protocol(SMALL, "<protocol>")
    [path] = simulate(proto, SessionStore(data), participants=1, seed=11, noise=NoiseModel(), condition="bibr")
    return data, json.loads(Path(path).read_text())


def episode_of(record, g, r, e) -> tuple[Episode, object]:
    game, _rnd, ep = find_episode(SessionRecord.of(record), g, r, e)
    return Episode.from_json(ep.raw), world_for_record(game.raw)


def bumpy_demonstration(record) -> tuple[int, int, int]:
    """The shortest demonstration with a bump and a turn by the same block (so every counter moves)."""
    found = []
    for ref in episode_refs(SessionRecord.of(record)):
        if ref.kind == "demonstration":
            ep, _ = episode_of(record, ref.game, ref.round, ref.episode)
            if any(b > 0 and t > 0 for b, t in zip(ep.metrics.bumps, ep.metrics.turns)):
                found.append((ref.ticks, (ref.game, ref.round, ref.episode)))
    assert found, "the simulated session has no demonstration with a bump"
    return min(found)[1]


#: the first and last ticks are stepped with the keys (Pilot waits ~65 ms a key), the rest by the action
KEYED_TICKS = 25


def replay_screen(app) -> ReplayScreen:
    assert isinstance(app.screen, ReplayScreen), app.screen
    return app.screen


def line(screen: ReplayScreen, name: str) -> str:
    return screen.query_one(f"#replay-{name}").text.plain


# --- the record ----------------------------------------------------------------------------------

def test_episodes_are_numbered_demonstrations_first_then_the_rollout(session):
    _, rec = session
    refs = episode_refs(SessionRecord.of(rec))
    assert len(refs) == sum(len(r["demonstrations"]) + (r["rollout"] is not None)
                            for g in rec["games"] for r in g["rounds"])
    g1r1 = [e for e in refs if (e.game, e.round) == (1, 1)]
    n = len(rec["games"][0]["rounds"][0]["demonstrations"])
    assert [e.episode for e in g1r1] == list(range(1, n + 2))
    assert [e.kind for e in g1r1] == ["demonstration"] * n + ["rollout"]
    _, _, ep = find_episode(SessionRecord.of(rec), 1, 1, "rollout")
    assert ep.number == n + 1 and ep.raw is rec["games"][0]["rounds"][0]["rollout"]
    _, _, ep = find_episode(SessionRecord.of(rec), 2, 2, 1)
    assert ep.number == 1 and ep.raw is rec["games"][1]["rounds"][1]["demonstrations"][0]


@pytest.mark.parametrize("selection, message", [
    ((3, None, None), "game 3: session sim-small-11-001 has games 1-2 (one, two)"),
    ((1, 3, None), "round 3: game 1 (one) of session sim-small-11-001 has rounds 1-2"),
    ((None, 7, None), "round 7: no game of session sim-small-11-001 has that round"),
    ((1, 1, 9), "episode 9: round 1 of game 1 (one) has demonstrations 1-2 and the rollout 3"),
])
def test_an_episode_that_is_not_there_is_named_with_what_is(session, selection, message):
    _, rec = session
    with pytest.raises(ReplayError) as err:
        check_selection(rec, *selection)
    assert str(err.value) == message


def test_a_session_is_found_by_id_by_the_start_of_its_id_or_by_its_path(session, tmp_path):
    data, rec = session
    path = data / "sessions" / "sim-small-11-001.json"
    assert load_session("sim-small-11-001", data) == (rec, path)
    assert load_session("sim-small", data) == (rec, path)
    assert load_session(str(path)) == (rec, path)
    with pytest.raises(ReplayError, match=r"^no session 'nobody' in .*sessions \(1 session there"):
        load_session("nobody", data)
    bad = tmp_path / "broken.json"
    bad.write_text("{not json")
    with pytest.raises(ReplayError, match=r"broken.json cannot be replayed: not valid JSON"):
        load_session(str(bad))


def test_frame_times_follow_the_recorded_t_ms_or_the_rollout_schedule(session):
    _, rec = session
    demo, _ = episode_of(rec, 1, 1, 1)
    times = frame_times(demo, 20.0)
    # frame k (after k ticks) appears when tick k - 1 moved the blocks: its t_ms
    assert times == [0.0, *(t.t_ms for t in demo.ticks)] and times[1] == 20.0
    roll, _ = episode_of(rec, 1, 1, "rollout")
    assert frame_times(roll, 20.0) == [20.0 * k for k in range(len(roll.ticks) + 1)]
    assert [t.t_ms for t in roll.ticks] == frame_times(roll, 20.0)[:-1]
    # a record whose demonstration times cannot be used (all 0): the tick schedule
    from dataclasses import replace

    zero = replace(demo, ticks=[replace(t, t_ms=0.0) for t in demo.ticks])
    assert frame_times(zero, 20.0) == [20.0 * k for k in range(len(demo.ticks) + 1)]


def test_prefix_metrics_are_compute_metrics_of_every_prefix(session):
    _, rec = session
    for sel in (bumpy_demonstration(rec), (1, 1, "rollout"), (2, 2, "rollout")):
        ep, world = episode_of(rec, *sel)
        pm = prefix_metrics(world, ep)
        assert len(pm) == len(ep.ticks) + 1
        assert pm[-1] == ep.metrics
        for k in range(len(ep.ticks)):
            assert pm[k] == compute_metrics(world, ep.ticks[:k]), (sel, k)


# --- the screen ------------------------------------------------------------------------------------

async def test_stepping_through_a_demonstration_shows_every_recorded_tick_and_back(session):
    _, rec = session
    g, r, e = bumpy_demonstration(rec)
    ep, world = episode_of(rec, g, r, e)
    n = len(ep.ticks)
    app = ReplayApp(rec, game=g, round=r, episode=e, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        maze = s.query_one(MazeView)
        assert s.playing and s.frame == 0 and maze.positions == ep.start_positions
        assert line(s, "message") == f"Complete demonstration: {n} ticks, {ep.ticks[-1].t_ms / 1000:.2f} s."
        pictures, trails = [], []
        for k in range(n + 1):
            if 0 < k <= KEYED_TICKS or k > n - KEYED_TICKS:
                await pilot.press("full_stop" if k % 2 else "right")
            elif k:
                s.action_step(1)
            expected = ep.ticks[k].positions if k < n else ep.final_positions
            assert s.frame == k and maze.positions == expected, k
            m = compute_metrics(world, ep.ticks[:k]) if k < n else ep.metrics
            assert s.metrics[k] == m
            stats = line(s, "stats")
            for i, part in enumerate(stats.split(" │ ")):
                assert f"{m.steps[i]}/{m.turns[i]}/{m.bumps[i]}" in part or \
                    f"{count(m.steps[i], 'step')} {count(m.turns[i], 'turn')} {count(m.bumps[i], 'bump')}" in part, \
                    (k, stats)
            assert line(s, "timeline").startswith(f"tick {k}/{n}  t {s.times[k] / 1000:.2f} s  ×1  "), k
            # the trails: where a block was on every tick it moved, up to the one shown, light to dark
            if k:
                j = k - 1
                after = ep.ticks[k].positions if k < n else ep.final_positions
                trails += [(i, min(2, 3 * j // n), world.rect(ep.ticks[j].positions[i])) for i in (0, 1)
                           if ep.ticks[j].positions[i] != after[i]]
            assert maze.trails == trails, k
            pictures.append(maze.text_lines())
        assert {shade for _, shade, _ in trails} == {0, 1, 2}
        assert not s.playing  # stepping paused it
        assert "end" in line(s, "timeline") and line(s, "message") == "The demonstration is complete."
        await pilot.press("right")  # past the end: stays
        assert s.frame == n
        for k in range(n - 1, -1, -1):
            if k >= n - KEYED_TICKS or k < KEYED_TICKS:
                await pilot.press("comma" if k % 2 else "left")
            else:
                s.action_step(-1)
            expected = ep.ticks[k].positions
            assert s.frame == k and maze.positions == expected, k
            assert maze.text_lines() == pictures[k], f"the picture at tick {k} differs on the way back"
        await pilot.press("left")  # before the start: stays
        assert s.frame == 0 and maze.trails == []


async def test_playback_keeps_the_recorded_time_at_every_speed(session):
    _, rec = session
    ep, _ = episode_of(rec, 1, 1, 1)
    n = len(ep.ticks)
    app = ReplayApp(rec, game=1, round=1, episode=1, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        assert s.times[1] == ep.ticks[0].t_ms == 20.0
        s.advance(19.0)
        assert s.frame == 0
        s.advance(1.0)
        assert s.frame == 1
        s.advance(200.0)  # ×1: 200 ms of wall time are 200 ms of the record
        assert s.frame == 11 and s.position_ms == 220.0
        await pilot.press("plus")
        assert s.speed == 2.0
        s.advance(100.0)  # ×2: 200 ms of the record
        assert s.frame == 21
        await pilot.press("plus", "equals_sign", "plus")
        assert s.speed == 4.0  # the fastest
        s.advance(20.0)
        assert s.frame == 25
        await pilot.press("minus", "minus", "minus", "minus", "minus")
        assert s.speed == 0.25  # the slowest
        s.advance(79.0)
        assert s.frame == 25
        s.advance(1.0)
        assert s.frame == 26
        await pilot.pause()
        assert "×0.25" in line(s, "timeline")
        await pilot.press("space")  # pause: time passes, nothing moves
        s.advance(10_000.0)
        assert s.frame == 26 and "paused" in line(s, "timeline")
        await pilot.press("space", "plus", "plus", "plus", "plus")
        s.advance(60_000.0)  # to the end: playback stops there
        assert s.frame == n and not s.playing and s.position_ms == s.times[-1]
        await pilot.press("space")  # at the end: from the start again
        assert s.playing and s.frame == 0
        s.advance(40.0)
        assert s.frame == 8  # ×4
        await pilot.press("end")
        assert s.frame == n and not s.playing and s.metrics[n] == ep.metrics
        await pilot.press("home")
        assert s.frame == 0 and s.query_one(MazeView).positions == ep.start_positions


async def test_a_rollout_that_stopped_on_a_repeat_ends_on_the_recorded_counts(session):
    """BIBR round 1: the untaught block waits, the taught one stops at its goal or on a repeat, so the
    rollout ends on a loop and its metrics count on to the horizon; the replay ends on those."""
    _, rec = session
    ep, world = episode_of(rec, 1, 1, "rollout")
    assert ep.end_reason == "loop" and len(ep.ticks) < ep.horizon
    whole = compute_metrics(world, ep.ticks)
    assert whole != ep.metrics  # the prefix of every recorded tick is not what was recorded
    app = ReplayApp(rec, game=1, round=1, episode="rollout", manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        assert line(s, "title").endswith(" · Game 1/2 one · BIBR · Round 1 · Rollout")
        assert line(s, "message") == f"Rollout, failure (loop): {len(ep.ticks)} ticks, {len(ep.ticks) * 0.02:.2f} s."
        await pilot.press("end")
        await pilot.pause()
        m = ep.metrics
        assert s.metrics[s.frame] == m and s.query_one(MazeView).positions == ep.final_positions
        assert f"{m.steps[1]}/{m.turns[1]}/{m.bumps[1]}" in line(s, "stats")
        assert f"Repeats from tick {ep.loop_start}; counted on to tick {ep.horizon}." in line(s, "message")
        await pilot.press("left")
        assert s.metrics[s.frame] == compute_metrics(world, ep.ticks[:-1])


@pytest.mark.parametrize("size, cell", [((80, 24), (8, 2)), ((160, 48), (16, 5))])
async def test_the_maze_fills_80x24_and_larger(session, size, cell):
    _, rec = session
    app = ReplayApp(rec, game=2, round=1, episode=1, manual_clock=True)
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        assert s.query_one(MazeView).cell_size == cell
        assert s.query_one("#replay-stage").display and not s.query_one("#replay-too-small").display
        await pilot.resize_terminal(40, 15)
        await pilot.pause()
        assert not s.query_one("#replay-stage").display
        assert "too small" in str(s.query_one("#replay-too-small").render())


async def test_any_app_can_push_the_replay_and_gets_its_screen_back(session):
    _, rec = session
    closed = []

    class Host(App[None]):
        def on_mount(self) -> None:
            self.push_screen(ReplayScreen(rec, 2, 2, "rollout", manual_clock=True), closed.append)

    app = Host()
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, ReplayScreen)
        await pilot.press("escape")
        await pilot.pause()
        assert closed == [None] and not isinstance(app.screen, ReplayScreen)


async def test_the_chooser_lists_the_episodes_and_replays_the_one_chosen(session):
    _, rec = session
    app = ReplayApp(rec, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, EpisodeListScreen)
        table = app.screen.query_one("DataTable")
        assert table.row_count == len(episode_refs(SessionRecord.of(rec)))
        first = table.get_row_at(0)
        demo = rec["games"][0]["rounds"][0]["demonstrations"][0]
        assert first == ["1 one", "bibr", "1", "1", "demo", "complete", str(len(demo["ticks"])),
                         f"{demo['ticks'][-1]['t_ms'] / 1000:.1f} s"]
        await pilot.press("down", "down", "enter")  # the third row: game 1, round 1, the rollout
        await pilot.pause()
        s = replay_screen(app)
        assert (s.game_no, s.round_no, s.episode_no, s.episode.kind) == (1, 1, 3, "rollout")
        await pilot.press("q")
        await pilot.pause()
        assert isinstance(app.screen, EpisodeListScreen)
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0

    app = ReplayApp(rec, game=2, round=2, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        rows = [app.screen.query_one("DataTable").get_row_at(k) for k in range(3)]
        assert [row[2:5] for row in rows] == [["2", "1", "demo"], ["2", "2", "demo"], ["2", "3", "rollout"]]
        assert app.screen.query_one("DataTable").row_count == 3


# --- the command -----------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["sim-small-11-001", "--game", "1", "--round", "5"],
     "round 5: game 1 (one) of session sim-small-11-001 has rounds 1-2"),
    (["sim-small-11-001", "--game", "4"], "game 4: session sim-small-11-001 has games 1-2 (one, two)"),
    (["sim-small-11-001", "--game", "1", "--round", "1", "--episode", "4"],
     "episode 4: round 1 of game 1 (one) has demonstrations 1-2 and the rollout 3"),
    (["sim-small-11-001", "--theme", "no-such-theme"], "unknown theme 'no-such-theme'"),
])
def test_bad_input_is_one_line_and_exit_2(session, capsys, args, message):
    data, _ = session
    assert main(["replay", *args, "--data-dir", str(data)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"bibr-tui: error: {message}") and err.count("\n") == 1, err


def test_an_id_the_data_dir_has_not_lists_its_sessions(session, capsys):
    """(tests/system/test_cli.py has the list's lines.)"""
    data, _ = session
    assert main(["replay", "nobody", "--data-dir", str(data)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bibr-tui: error: no session 'nobody' in ") and "sim-small-11-001" in err


def test_the_command_replays_in_a_terminal_and_leaves_on_q(session, tmp_path):
    """``bibr-tui replay`` for real, in a pseudo-terminal: it plays to the end on its timer, and q ends
    it with status 0; the session file is untouched."""
    from pty_app import PtyApp

    data, _ = session
    before = sorted((p.name, p.stat().st_mtime_ns) for p in (data / "sessions").iterdir())
    app = PtyApp(["replay", "sim-small-11-001", "--game", "1", "--round", "1", "--episode", "1", "--data-dir",
                  str(data)], home=tmp_path)
    try:
        app.wait_for("tick ", timeout=30)
        app.wait_for("playing", timeout=10)
        app.send("++")  # ×4: the real timer plays the demonstration (6-7 s) through in under 2 s
        mark = app.wait_for("×4", timeout=10)
        app.wait_for("The demonstration is complete.", timeout=20, since=mark)
        app.send("q")
        app.wait_exit(10)
        assert app.exit_status == 0
    finally:
        app.close()
    assert sorted((p.name, p.stat().st_mtime_ns) for p in (data / "sessions").iterdir()) == before


async def test_an_episode_without_ticks_shows_its_start_and_its_end(session):
    """A demonstration abandoned before its first tick: nothing to play, nothing breaks."""
    import copy

    _, rec = session
    rec = copy.deepcopy(rec)
    ep = rec["games"][0]["rounds"][0]["demonstrations"][0]
    ep.update(ticks=[], status="abandoned", final_positions=ep["start_positions"],
              metrics={"steps": [0, 0], "turns": [0, 0], "bumps": [0, 0], "collisions": [0, 0]})
    app = ReplayApp(rec, game=1, round=1, episode=1, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        assert not s.playing and s.frame == 0 and line(s, "timeline").startswith("tick 0/0  t 0.00 s")
        await pilot.press("space", "right", "left", "end", "home")
        assert s.frame == 0 and line(s, "message") == "The demonstration was abandoned."


async def test_a_session_of_the_cells_model_replays_on_its_100_ms_tick(tmp_path):
    """The earlier motion model (one cell per tick, 100 ms): the same screen, its own units and tick."""
    proto = parse_protocol(SMALL.replace("max_rounds = 2", "max_rounds = 1"), "<protocol>")
    [path] = simulate(proto, SessionStore(tmp_path), participants=1, seed=2, noise=NoiseModel(), motion="cells",
                      condition="joint")
    rec = json.loads(Path(path).read_text())
    ep, world = episode_of(rec, 1, 1, 1)
    assert world.motion.name == "cells" and ep.ticks[0].t_ms == 100.0
    app = ReplayApp(rec, game=1, round=1, episode=1, manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        maze = s.query_one(MazeView)
        s.advance(99.0)
        assert s.frame == 0
        for k in range(1, len(ep.ticks)):
            s.advance(100.0)
            assert s.frame == k and maze.positions == ep.ticks[k].positions, k
        s.advance(100.0)
        assert maze.positions == ep.final_positions and s.metrics[s.frame] == ep.metrics and not s.playing


async def test_a_version_1_file_replays_its_rollout_on_the_schedule():
    """Version-1 records (the cells model at 100 ms) have t_ms 0 on every rollout tick: the rollout is
    shown on its schedule, k x 100 ms, and ends on its recorded positions and counts."""
    rec, _ = load_session(str(Path(__file__).parents[1] / "data" / "v1" / "sim-tiny-v1-3-001.json"))
    ep, world = episode_of(rec, 1, 1, "rollout")
    assert rec["schema_version"] == 1 and world.motion.name == "cells" and {t.t_ms for t in ep.ticks} == {0.0}
    app = ReplayApp(rec, game=1, round=1, episode="rollout", manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        s = replay_screen(app)
        assert s.times == [100.0 * k for k in range(len(ep.ticks) + 1)]
        s.advance(250.0)
        assert s.frame == 2 and s.query_one(MazeView).positions == ep.ticks[2].positions
        s.advance(100.0 * len(ep.ticks))
        assert s.frame == len(ep.ticks) and s.query_one(MazeView).positions == ep.final_positions
        assert s.metrics[-1] == ep.metrics
