"""The report's multilateral section (report/multilateral.py) on hand-made sessions: games of trio-cells
taught one block and two blocks a round by a breadth-first best response, saved through StudyRun and
read back by the report; every figure checked against the records themselves."""

from __future__ import annotations

import io
import json

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.report import multilateral as ml
from bibr_tui.report.build import build_from_dirs
from bibr_tui.report.render import print_text, report_json
from bibr_tui.study.game import GameSettings
from bibr_tui.study.protocol import GameSpec, Protocol
from bibr_tui.study.run import StudyRun
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world
from bibr_tui.world.paths import joint_optimum
from ibr_builders import play


def _session(data_dir, k: int, seed: int, max_rounds: int = 4, *, by_condition: bool = False) -> dict:
    """A session of one trio-cells game taught k blocks a round: the game's own method, or (by_condition)
    a ``participant`` game under the condition ``ibr-k<k>``."""
    settings = GameSettings(motion="cells", demos_per_round=2, max_rounds=max_rounds, group_size=k)
    method, conditions = ("participant", ("ibr-k1", "ibr-k2")) if by_condition else ("ibr", ("within",))
    protocol = Protocol("groups", (GameSpec("trio", "trio-cells", method, settings=settings),), survey=False,
                        conditions=conditions)
    run = StudyRun.new(protocol, SessionStore(data_dir), seed=seed, simulated=True,
                       condition=f"ibr-k{k}" if by_condition else None)
    play(run.next_game(save=False))
    return json.loads(run.finish().read_text())


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    data = tmp_path_factory.mktemp("ml")
    recs = [_session(data, 1, 1), _session(data, 2, 2, by_condition=True), _session(data, 1, 3, max_rounds=2)]
    return data, recs


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BIBR_TUI_CACHE_DIR", str(tmp_path / "cache"))
    ml._OPTIMA.clear()
    return tmp_path / "cache" / "optima"


def _groups(data):
    rep = build_from_dirs([data], include_simulated=True, motion="cells")
    return rep, {g.group_size: g for g in rep.multilateral.groups}


def test_the_section_counts_what_the_records_hold(sessions):
    data, recs = sessions
    rep, by_k = _groups(data)
    one, two = by_k[1], by_k[2]
    assert (one.games, two.games, one.sweep_rounds, two.sweep_rounds, one.n_blocks) == (2, 1, 3, 2, 3)
    assert rep.multilateral.sessions == 3 and recs[1]["condition"] == "ibr-k2"
    assert rep.included.between_sessions == 0, "a session of an ibr-k condition is not Experiment 2's"
    games = {k: [r["games"][0] for r in recs if r["games"][0]["group_size"] == k] for k in (1, 2)}

    def first_success(g):
        return min((r["index"] for r in g["rounds"] if r["rollout"] and r["rollout"]["success"]), default=None)

    for k, res in ((1, one), (2, two)):
        sweep = res.sweep_rounds
        firsts = [first_success(g) for g in games[k]]
        assert res.sweep_success.successes == sum(1 for f in firsts if f is not None and f <= sweep)
        assert res.final_success.successes == sum(1 for f in firsts if f is not None)
        demos = [sum(1 for r in g["rounds"] if r["index"] <= f for d in r["demonstrations"] if d["status"] == "complete")
                 for g, f in zip(games[k], firsts) if f is not None]
        assert res.demonstrations_to_success.n == len(demos)
        begun = [sum(len(r["demonstrations"]) for r in g["rounds"] if r["index"] <= f)
                 for g, f in zip(games[k], firsts) if f is not None]
        assert res.attempts_to_success.n == len(begun)
        if begun:
            assert res.attempts_to_success.mean == pytest.approx(sum(begun) / len(begun))
        if demos:
            assert res.demonstrations_to_success.mean == pytest.approx(sum(demos) / len(demos))
    # the long game: trio-cells taught one block a round succeeds in its sweep (hand-made best responses)
    assert first_success(games[1][0]) == 3 and one.sweep_success.successes >= 1
    steps_a = [d["metrics"]["steps"][0] for g in games[1] for r in g["rounds"] if 0 in r["demonstrated_agents"]
               for d in r["demonstrations"] if d["status"] == "complete"]
    assert one.demonstration_blocks["steps"][0].n == len(steps_a)
    assert one.demonstration_blocks["steps"][0].mean == pytest.approx(sum(steps_a) / len(steps_a))
    rolls = [r["rollout"] for g in games[1] for r in g["rounds"] if r["rollout"]]
    assert one.rollout_blocks["turns"][2].n == len(rolls)
    rates = [[r["rollout"]["success_rate"] for r in g["rounds"] if r["rollout"]] for g in games[1]]
    assert one.team_success_down.n == sum(len(x) - 1 for x in rates)
    assert one.team_success_down.successes == sum(1 for x in rates for a, b in zip(x, x[1:]) if b < a)
    assert 0 < one.coverage.mean <= 1


def test_the_optimality_gap_is_against_the_exact_joint_optimum_and_is_cached(sessions, cache):
    data, recs = sessions
    _, by_k = _groups(data)
    opt = joint_optimum(make_world(resolve_map("trio-cells"), "cells"))
    assert opt.steps == 24
    one = by_k[1]
    assert one.optimum == 24
    totals = [sum(r["rollout"]["metrics"]["steps"]) for rec in recs for g in rec["games"] if g["group_size"] == 1
              for r in g["rounds"] if r["rollout"] and r["rollout"]["success"]]
    assert one.gap_steps.n == len(totals) >= 1
    assert one.gap_steps.mean == pytest.approx(sum(t - 24 for t in totals) / len(totals))
    assert all(t >= 24 for t in totals), "no rollout beats the exact optimum"
    assert one.at_optimum.successes == sum(1 for t in totals if t == 24)
    files = list(cache.glob("*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text()) == {"steps": 24, "note": None}
    files[0].write_text('{"steps": 23, "note": null}')  # the cached value is what is read next time
    ml._OPTIMA.clear()
    _, again = _groups(data)
    assert again[1].optimum == 23


def test_the_text_and_the_json_carry_the_section(sessions):
    data, _ = sessions
    rep, _ = _groups(data)
    out = report_json(rep)["multilateral"]
    assert [g["group_size"] for g in out["groups"]] == [1, 2] and out["definitions"] == "docs/multilateral.md"
    assert out["comparisons"][0]["map"] == "trio-cells"
    from rich.console import Console

    buf = io.StringIO()
    print_text(rep, Console(file=buf, width=80, color_system=None))
    text = buf.getvalue()
    assert "Teaching by groups — trio-cells, 3 blocks, one block a round (round-robin): 2" in text
    assert "Teaching by groups — trio-cells, 3 blocks, two blocks a round (round-robin): 1" in text
    assert "exact joint optimum (steps, all blocks)" in text and "trio-cells, one block a round against two" in text
    assert max(len(line) for line in text.splitlines()) <= 80


def test_a_report_without_games_taught_by_groups_has_no_section(tmp_path):
    rep = build_from_dirs([tmp_path], include_simulated=True)
    assert rep.multilateral is None and "multilateral" not in report_json(rep)


def test_pixel_games_have_no_optimum_and_a_map_too_large_says_why(tmp_path):
    cache = tmp_path / "c"
    rows = tuple(resolve_map("quad-doorway").rows)
    steps, note = ml._cached_optimum(rows, cache)
    assert steps is None and "joint states; the search takes at most 200000" in note
    assert json.loads(next(cache.glob("*.json")).read_text())["note"] == note


def test_demonstrations_begun_count_the_abandoned_ones_and_complete_ones_do_not(tmp_path):
    from bibr_tui.records.views import GameRecord
    from bibr_tui.study.game import Game
    from ibr_builders import demonstrate_best

    settings = GameSettings(motion="cells", demos_per_round=2, max_rounds=4)
    g = Game(make_world(resolve_map("trio-cells"), "cells"), "ibr", label="t", seed=1, index=1, settings=settings)
    live = g.new_demonstration()
    live.press("d", 0)
    live.tick(0)
    g.add_demonstration(live.finish("abandoned"))
    while not g.over:
        while g.demonstrations_needed:
            demonstrate_best(g)
        g.learn()
    ig = ml.ibr_game(GameRecord.of(g.to_json(), 1), tmp_path)
    assert g.status == "succeeded" and ig.sweep_success and ig.n_blocks == 3 and ig.sweep_rounds == 3
    assert (ig.demonstrations_to_success, ig.attempts_to_success) == (6, 7)
    assert ig.optimum == 24 and ig.successful_steps == (sum(g.rounds[-1].rollout.metrics.steps),)
    assert ig.seconds_to_success == pytest.approx(sum((d.ticks[-1].t_ms if d.ticks else 0) for r in g.rounds
                                                      for d in r.demonstrations) / 1000)
