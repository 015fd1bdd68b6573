"""Which count Table I's bumps use (issue 22 item 3): per tick, per hit, or — when the games mix the two —
per hit for all, the per-tick games recounted from their per-tick flags. Worked by hand on recorded
episodes of the corridor map of tests/core/test_paper_options.py.

The data dir: one within session (Experiment 1) with two games, cells model, map `room` (A and B start in
column 1 of rows 1 and 2, their goals in column 4):

  pilot-bibr   counted per tick (no ``bump_count`` in its record, as before the option). Round 1 teaches
               the left block A: one complete demonstration, the episode of test_paper_options.py
               (A bumps on ticks 0, 1, 2, 3, 5: 5 per tick; hits on ticks 0, 3, 5: 3 per hit). Its
               rollout: A pushes up, B down from the start, a loop from tick 0 counted to the horizon
               of 40: bumps 40 and 40 per tick, one hit each (1 and 1).
  pilot-joint  counted per hit (``bump_count = "hit"``). Round 1 teaches both: the same demonstration
               counted per hit, A 3 and B 2 (mean over both taught blocks: 2.5). Its rollout goes right
               to both goals in 3 ticks: no bump.

So the report, per hit for all: BIBR demonstrations 3 (recorded 5), BIBR rollouts (1 + 1) / 2 = 1
(recorded (40 + 40) / 2 = 40), joint demonstrations 2.5, joint rollouts 0. Each game alone keeps its
own count: pilot-bibr alone is 5 and 40 per tick.
"""

from __future__ import annotations

import io
import json

import pytest
from rich.console import Console

from bibr_tui import report
from bibr_tui.learning.rollout import rollout
from bibr_tui.report.paper import paper_rows
from bibr_tui.report.stats import welch
from bibr_tui.world.episode import Episode, EpisodeRecorder
from bibr_tui.world.maps import parse_map
from bibr_tui.world.motion import make_world
from report_data import session

ROOM_ROWS = ["######", "#A..a#", "#B..b#", "######"]
ROOM = make_world(parse_map("name: room\n\n" + "\n".join(ROOM_ROWS) + "\n"), "cells")


def demonstration(bump_count: str) -> Episode:
    """tests/core/test_paper_options.py's hand-worked demonstration: per tick A 5, B 4; per hit A 3, B 2."""
    rec = EpisodeRecorder(ROOM, "demonstration", bump_count=bump_count)
    a = ["up", "up", "up", "left", "right", "up", "right", "right"]
    b = ["down", "down", "right", "down", "down", "right", "right", None]
    for k, (x, y) in enumerate(zip(a, b)):
        rec.tick((x, y), ("human", "human"), 100.0 * k)
    return rec.finish("complete")


def pilot_game(label: str, method: str, bump_count: str, taught: list[int], policies, demo=demonstration) -> dict:
    ro = rollout(ROOM, policies, horizon=40, bump_count=bump_count)
    rnd = {"index": 1, "demonstrated_agents": taught, "demonstrations": [demo(bump_count).to_json(ROOM)],
           "rollout": {**ro.to_json(ROOM), "status": "success" if ro.to_json(ROOM)["success"] else "failure"},
           "training": []}
    g = {"label": label, "map": "room", "map_sha256": "0" * 64, "map_rows": ROOM_ROWS, "method": method,
         "practice": False, "status": "rounds_exhausted", "rounds": [rnd]}
    if bump_count != "tick":
        g["bump_count"] = bump_count
    return g


PER_TICK = pilot_game("pilot-bibr", "bibr", "tick", [0], (lambda pos: "up", lambda pos: "down"))
PER_HIT = pilot_game("pilot-joint", "joint", "hit", [0, 1], (lambda pos: "right", lambda pos: "right"))


def write(data_dir, *games) -> list:
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    (folder / "W.json").write_text(json.dumps(session("W", "within", list(games), protocol="pilot")))
    return [data_dir]


def test_the_fixture_is_what_the_docstring_works_out():
    demo_tick, demo_hit = (PER_TICK["rounds"][0]["demonstrations"][0], PER_HIT["rounds"][0]["demonstrations"][0])
    assert demo_tick["metrics"]["bumps"] == [5, 4] and "bump_count" not in demo_tick
    assert demo_hit["metrics"]["bumps"] == [3, 2] and demo_hit["bump_count"] == "hit"
    ro_tick, ro_hit = PER_TICK["rounds"][0]["rollout"], PER_HIT["rounds"][0]["rollout"]
    assert (ro_tick["metrics"]["bumps"], ro_tick["end_reason"], ro_tick["loop_start"]) == ([40, 40], "loop", 0)
    assert (ro_hit["metrics"]["bumps"], ro_hit["success"]) == ([0, 0], True)


def bumps(rep) -> tuple[float, float, float, float]:
    """BIBR demonstrations, BIBR rollouts, joint demonstrations, joint rollouts."""
    m = rep.pilot.methods
    return (m["bibr"].demonstration_metrics["bumps"].mean, m["bibr"].rollout_metrics["bumps"].mean,
            m["joint"].demonstration_metrics["bumps"].mean, m["joint"].rollout_metrics["bumps"].mean)


def text(rep, **kw) -> str:
    out = io.StringIO()
    report.print_text(rep, Console(file=out, width=400, highlight=False), **kw)
    return out.getvalue()


def test_a_mix_of_tick_and_hit_games_is_reported_per_hit_for_all(data_dir):
    rep = report.build_from_dirs(write(data_dir, PER_TICK, PER_HIT), motion="cells")
    assert rep.excluded.unreadable == 0
    assert bumps(rep) == (3.0, 1.0, 2.5, 0.0), "the BIBR game's 5 and 40 per tick recounted: 3 and 1 per hit"
    assert report.report_json(rep)["pilot"]["bump_count"] == {
        "used": "hit", "games": {"tick": 1, "hit": 1}, "recounted_per_hit": 1}
    said = ('bumps counted per hit (a run of refused moves with one heading counts once: the paper\'s "when the '
            'agents hit the wall"): 1 game recorded them so, 1 game per tick, recounted per hit from its '
            "per-tick flags")
    assert f"Table I: {said}." in text(rep)
    notes = {r.id: r.note for r in paper_rows(rep) if r.id.endswith(".bumps") and r.where == "Table I"}
    assert notes == {"table1.demonstrations.bumps": said, "table1.learned.bumps": said}
    paper = text(rep, paper=True)
    assert f"† {said}." in paper
    assert paper.count("bumps †") == 2, "the two rows of bumps carry the mark"


@pytest.mark.parametrize(("game", "expected", "used", "said"), [
    (PER_TICK, (5.0, 40.0), "tick", "bumps counted per tick (every tick a block pushes on a wall), as the one "
                                    'game recorded them; the paper counts hits ("when the agents hit the wall")'),
    (PER_HIT, (2.5, 0.0), "hit", 'bumps counted per hit (a run of refused moves with one heading counts once: the '
                                 'paper\'s "when the agents hit the wall"), as the one game recorded them'),
])
def test_games_that_count_alike_are_reported_as_recorded(data_dir, game, expected, used, said):
    rep = report.build_from_dirs(write(data_dir, game), motion="cells")
    method = game["method"]
    m = rep.pilot.methods[method]
    assert (m.demonstration_metrics["bumps"].mean, m.rollout_metrics["bumps"].mean) == expected
    assert report.report_json(rep)["pilot"]["bump_count"] == {
        "used": used, "games": {"tick": int(used == "tick"), "hit": int(used == "hit")}, "recounted_per_hit": 0}
    assert f"Table I: {said}." in text(rep)


def straight_run(bump_count: str) -> Episode:
    """Both blocks right to their goals in 3 ticks: no bump either way."""
    rec = EpisodeRecorder(ROOM, "demonstration", bump_count=bump_count)
    for k in range(3):
        rec.tick(("right", "right"), ("human", "human"), 100.0 * k)
    assert rec.all_done
    return rec.finish("complete")


def test_the_tests_between_the_methods_compare_the_counts_reported(data_dir):
    """Welch's test on the demonstrations' bumps takes the values the table shows: a second session whose
    BIBR demonstration bumps nowhere gives BIBR 3 and 0 per hit (5 and 0 per tick), joint 2.5 and 2.5."""
    calm = pilot_game("pilot-bibr", "bibr", "tick", [0], (lambda pos: "up", lambda pos: "down"), straight_run)
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    for sid, games in (("W1", [PER_TICK, PER_HIT]), ("W2", [calm, PER_HIT])):
        (folder / f"{sid}.json").write_text(json.dumps(session(sid, "within", games, protocol="pilot")))
    rep = report.build_from_dirs([data_dir], motion="cells")
    assert bumps(rep)[0] == 1.5 and bumps(rep)[2] == 2.5
    shown = rep.pilot.demonstration_tests["bumps"]
    per_hit, per_tick = welch([3.0, 0.0], [2.5, 2.5]), welch([5.0, 0.0], [2.5, 2.5])
    assert (shown.p, shown.statistics) == (per_hit.p, per_hit.statistics) != (per_tick.p, per_tick.statistics)
    assert report.report_json(rep)["pilot"]["bump_count"]["games"] == {"tick": 2, "hit": 2}
