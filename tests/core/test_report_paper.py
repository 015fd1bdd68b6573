"""The report in the pixel world, its definitions against the paper's, `report --paper`, bad input and
scale: hand-made data sets whose answers were computed by hand (in the comments)."""

from __future__ import annotations

import csv
import io
import json
import math
import tracemalloc

import pytest
from rich.console import Console

from bibr_tui import report
from bibr_tui.cli import main
from bibr_tui.records.read import load_sessions
from bibr_tui.report.paper import PaperRow, _ours
from bibr_tui.report.render import PAPER_CSV_COLUMNS, _paper_value, print_paper
from bibr_tui.report.stats import binomial

# 2 x 5 free cells. Pixel world: 30 px cells, an 18 px block, positions on the 2 px lattice.
# A block fits x in 30..162 (30 + 18 <= x + 18 <= 180): 67 values, and y in 30..72: 22 values.
ROWS = ["#######", "#A...a#", "#B...b#", "#######"]
ALLOWABLE = 67 * 22  # 1474
PIXELS = {"motion": "pixels", "cell_px": 30, "step_px": 2, "block_px": 18, "position_axes": ["x", "y"]}


def ep(kind, status, path0, path1, t_ms, steps=(1, 1), turns=(0, 0), success=None, rate=None):
    """An episode: agent i holds path_i[k] before tick k and path_i[-1] at the end; ticks at t_ms."""
    assert len(path0) == len(path1) == len(t_ms) + 1
    ticks = [{"t_ms": t, "positions": [list(path0[k]), list(path1[k])], "actions": ["right", "down"],
              "controllers": ["human", "human"], "bumped": [False, False], "blocked": [False, False]}
             for k, t in enumerate(t_ms)]
    d = {"kind": kind, "status": status, "start_positions": [list(path0[0]), list(path1[0])], "ticks": ticks,
         "final_positions": [list(path0[-1]), list(path1[-1])],
         "metrics": {"steps": list(steps), "turns": list(turns), "bumps": [0, 0], "collisions": [0, 0]}}
    if kind == "demonstration":
        d.update(keys=[], tick_ms=20.0, late_ticks=0)
    else:
        d.update(success=success, success_rate=rate, horizon=100, end_reason="success" if success else "loop")
    return d


def demo(path0, path1, t_ms, status="complete"):
    return ep("demonstration", status, path0, path1, t_ms)


STILL0 = [(36, 36)] * 3
STILL1 = [(36, 66)] * 3
FAIL = ep("rollout", "failure", [(36, 36)] * 2, [(36, 66)] * 2, [0.0], success=False, rate=0.0)


def ok(steps, turns):
    return ep("rollout", "success", [(36, 36), (38, 36)], [(36, 66), (38, 66)], [0.0], steps=steps, turns=turns,
              success=True, rate=1.0)


def rnd(index, agents, demos, rollout):
    return {"index": index, "demonstrated_agents": agents, "demonstrations": demos, "rollout": rollout,
            "training": []}


def game(method, rounds, status, label="g", map_name="tinypx", practice=False):
    return {"label": label, "map": map_name, "map_sha256": "0" * 64, "map_rows": ROWS, "motion": dict(PIXELS),
            "method": method, "practice": practice, "status": status, "rounds": rounds}


def session(sid, condition, games, *, rating=None, finished=True, simulated=False, protocol="factorial",
            minutes=None):
    return {"schema_version": 2, "session_id": sid, "participant_id": sid, "simulated": simulated,
            "protocol": protocol, "condition": condition, "seed": 1, "app_version": "t",
            "started_at": "2026-01-01T10:00:00Z",
            "finished_at": (f"2026-01-01T10:{minutes:02d}:00Z" if minutes is not None else "2026-01-01T10:10:00Z")
            if finished else None,
            "settings": {**PIXELS, "tick_ms": 20.0, "demos_per_round": 1, "max_rounds": 5, "n_estimators": 10},
            "games": games, "survey": None if rating is None else {"ratings": {"g": rating}, "comments": {"g": ""}}}


a, b, c = (36, 36), (38, 36), (40, 36)  # agent 0 along row 1 (cell (1, 1))
d, e, f = (36, 66), (38, 66), (40, 66)  # agent 1 along row 2 (cell (2, 1))


def pixel_sessions():
    # P1, BIBR. Round 1 teaches agent 0 (a b c); agent 1 moves too but is not the person's: not counted.
    # An abandoned attempt (1.5 s) counts for the round's time only. Round 2 teaches agent 1 (d e f).
    P1 = session("P1", "bibr", [game("bibr", [
        rnd(1, [0], [demo([a, b, c], [d, (36, 68), (36, 70)], [1000.0, 2500.0]),
                     demo([a, (36, 38), (36, 40)], STILL1, [500.0, 1500.0], status="abandoned")], FAIL),
        rnd(2, [1], [demo([(50, 36), (52, 36), (54, 36)], [d, e, f], [1000.0, 3000.0])], ok((200, 220), (3, 5))),
    ], "succeeded")], rating=2, minutes=14)
    # P2, BIBR, succeeds in round 3 (after the first full round, round 2).
    P2 = session("P2", "bibr", [game("bibr", [
        rnd(1, [0], [demo([a, (36, 38), (36, 40)], STILL1, [2000.0, 4000.0])], FAIL),
        rnd(2, [1], [demo(STILL0, [d, (36, 64), (36, 62)], [1000.0, 2000.0])], FAIL),
        rnd(3, [0], [demo([a, b, c], STILL1, [3000.0, 6000.0])], ok((300, 320), (7, 9))),
    ], "succeeded")], rating=4, minutes=16)
    # P3, joint: both blocks are the person's; succeeds in round 1.
    P3 = session("P3", "joint", [game("joint", [
        rnd(1, [0, 1], [demo([a, b, c], [d, (36, 68), (36, 70)], [1500.0, 3500.0])], ok((150, 170), (1, 3))),
    ], "succeeded")], rating=5, minutes=12)
    # P4, joint, never succeeds; a timed-out attempt (5 s) counts for the round's time only.
    P4 = session("P4", "joint", [game("joint", [
        rnd(1, [0, 1], [demo([a, (36, 38), (36, 40)], [d, e, f], [1000.0, 2000.0]),
                        demo(STILL0, STILL1, [2500.0, 5000.0], status="timed_out")], FAIL),
        rnd(2, [0, 1], [demo([a, b, c], [d, (36, 68), (36, 70)], [1000.0, 4000.0])], FAIL),
    ], "rounds_exhausted")], rating=3, minutes=18)
    return [P1, P2, P3, P4]


def write(data_dir, sessions):
    folder = data_dir / "sessions"
    folder.mkdir(parents=True, exist_ok=True)
    for s in sessions:
        (folder / f"{s['session_id']}.json").write_text(json.dumps(s))
    return data_dir


@pytest.fixture
def pixel_dir(data_dir):
    return write(data_dir, pixel_sessions())


# --- the pixel world by hand ----------------------------------------------------------------------------

def test_pixel_world_coverage_counts_the_demonstrated_blocks_positions(pixel_dir):
    built = report.build_from_dirs([pixel_dir])
    rep = built.to_json()
    fb, fj = rep["factorial"]["tinypx"]["bibr"], rep["factorial"]["tinypx"]["joint"]
    # BIBR: P1 {a b c} (round 1, agent 0) + {d e f} (round 2, agent 1) = 6;
    # P2 {a (36,38) (36,40)} + {d (36,64) (36,62)} + {a b c} = 8; union: 6 + 8 - |{a b c d}| = 10
    assert fb["coverage"] == {"pooled": 10 / ALLOWABLE, "per_subject": pytest.approx(
        {"n": 2, "mean": 7 / ALLOWABLE, "sem": 1 / ALLOWABLE}), "visited_positions": 10,
        "allowable_positions": ALLOWABLE, "units": "pixel positions", "demonstrations": 5}
    # joint: P3 {a b c d (36,68) (36,70)} (6) is inside P4's 10 (the timed-out attempt is not counted)
    assert (fj["coverage"]["visited_positions"], fj["coverage"]["demonstrations"]) == (10, 3)
    assert fj["coverage"]["per_subject"]["mean"] == pytest.approx(8 / ALLOWABLE)
    # the heat map: the same counts summed per cell over the cell's 11 x 11 positions (block centre in
    # the cell). Cell (1, 1): a 3, b 2, c 2, (36,38) 1, (36,40) 1; cell (2, 1): d 2, e f (36,64) (36,62) 1.
    assert built.heat["tinypx"]["bibr"] == {(1, 1): 9 / 121, (2, 1): 6 / 121}


def test_pixel_world_figures_3_to_6(pixel_dir):
    built = report.build_from_dirs([pixel_dir])
    rep = built.to_json()
    fb, fj = rep["factorial"]["tinypx"]["bibr"], rep["factorial"]["tinypx"]["joint"]
    # BIBR: P1 succeeds in round 2 (the first full round), P2 in round 3
    assert (fb["subjects"], fb["first_full_round_successes"], fb["final_successes"]) == (2, 1, 2)
    assert fb["first_full_round_success_percent"]["half_width"] == pytest.approx(100 * 1.96 * math.sqrt(.25 / 2))
    assert fb["final_success_percent"]["half_width"] == 0.0
    # last successful rollouts: steps 210 and 310 (SEM 50), turns 4 and 8 (SEM 2)
    assert (fb["steps"]["mean"], fb["steps"]["half_width"]) == (260.0, pytest.approx(98.0))
    assert (fb["turns"]["mean"], fb["turns"]["half_width"]) == (6.0, pytest.approx(3.92))
    assert (fj["subjects"], fj["first_full_round_successes"], fj["final_successes"]) == (2, 1, 1)
    assert (fj["steps"]["n"], fj["steps"]["mean"]) == (1, 160.0)
    assert fb["difficulty"]["mean"] == 3.0 and fj["difficulty"]["mean"] == 4.0
    part = rep["participants"]
    assert part["completed"] == part["started"] == {"bibr": 2, "joint": 2}
    # P4 never completes its game
    assert part["ultimate_failure"]["joint"]["mean"] == 50.0 and part["ultimate_failure"]["bibr"]["mean"] == 0.0
    assert part["minutes"]["mean"] == 15.0 and part["minutes"]["n"] == 4


def test_demonstration_time_is_the_last_ticks_t_ms(pixel_dir):
    """Active time = the last tick's t_ms (here far from ticks x tick_ms = 40 ms: the hand-made ticks are late)."""
    t = report.report_json(report.build_from_dirs([pixel_dir]))["factorial"]["tinypx"]
    tb, tj = t["bibr"]["time"], t["joint"]["time"]
    # BIBR complete demonstrations: 2.5 3.0 | 4.0 2.0 6.0; rounds: 2.5 + 1.5 (abandoned), 3.0 | 4.0 2.0 6.0;
    # to the first full round (rounds 1-2): 7.0 | 6.0; games: 7.0 | 12.0
    assert (tb["per_demonstration"]["n"], tb["per_demonstration"]["mean"]) == (5, pytest.approx(3.5))
    assert (tb["per_round"]["n"], tb["per_round"]["mean"]) == (5, pytest.approx(3.8))
    assert tb["first_full_round"]["mean"] == pytest.approx(6.5)
    assert tb["first_full_round"]["half_width"] == pytest.approx(1.96 * 0.5)
    assert tb["per_game"]["mean"] == pytest.approx(9.5)
    # joint: 3.5 | 2.0 4.0; rounds 3.5 | 2.0 + 5.0 (timed out), 4.0; first full round (round 1): 3.5 | 7.0
    assert tj["per_demonstration"]["mean"] == pytest.approx(9.5 / 3)
    assert tj["per_round"]["mean"] == pytest.approx(14.5 / 3)
    assert tj["first_full_round"]["mean"] == pytest.approx(5.25)
    assert tj["per_game"]["mean"] == pytest.approx(7.25)


def test_streaming_and_in_memory_reports_are_the_same(pixel_dir):
    """The data dir read one file at a time, and the records in memory fed to a ReportBuilder: one report."""
    streamed = report.report_json(report.build_from_dirs([pixel_dir]))
    builder = report.ReportBuilder()
    for rec in load_sessions(pixel_dir).sessions:
        builder.add(rec)
    loaded = report.report_json(builder.result())
    assert streamed.pop("sources")["sessions_read"] == 4
    assert json.dumps(streamed, sort_keys=True) == json.dumps(loaded, sort_keys=True)


# --- the paper's definitions ----------------------------------------------------------------------------

def test_binomial_plus_minus_reproduces_table_1():
    assert binomial(18, 42).half_width == pytest.approx(14.97, abs=0.005)
    assert binomial(28, 42).half_width == pytest.approx(14.26, abs=0.005)
    assert 1.96 * math.sqrt(.4286 * .5714 / 42) * 100 == pytest.approx(14.97, abs=0.005)


def within_sessions():
    """Seven pilot subjects x 6 rounds: the counts Table I implies. Joint: 18 rollouts with both agents
    home, 1 with one, 23 with none (42.86 %, rate 0.44); BIBR: 28, 11, 3 (66.67 %, rate 0.80)."""
    def rates(full, half, none):
        return [1.0] * full + [0.5] * half + [0.0] * none

    out = []
    joint, bibr = rates(18, 1, 23), rates(28, 11, 3)
    for s in range(7):
        games = []
        for method, rs in (("bibr", bibr), ("joint", joint)):
            rounds = []
            for k in range(6):
                r = rs[6 * s + k]
                agents = [0, 1] if method == "joint" else [k % 2]
                ro = ep("rollout", "success" if r == 1 else "failure", [a, a], [d, d], [0.0],
                        steps=(180, 182), success=r == 1, rate=r)
                rounds.append(rnd(k + 1, agents, [demo([a, b, c], [d, e, f], [1000.0, 2000.0])], ro))
            games.append(game(method, rounds, "rounds_exhausted", label=f"pilot-{method}", map_name="tinypx"))
        out.append(session(f"W{s}", "within", games, protocol="pilot"))
    return out


def test_table_1_from_the_papers_counts(data_dir):
    rep = report.report_json(report.build_from_dirs([write(data_dir, within_sessions())]))
    rb, rj = rep["pilot"]["bibr"]["rollouts"], rep["pilot"]["joint"]["rollouts"]
    assert (rb["count"], rj["count"]) == (42, 42)
    assert (round(rj["success_percent"]["mean"], 2), round(rj["success_percent"]["half_width"], 2)) == (42.86, 14.97)
    assert (round(rb["success_percent"]["mean"], 2), round(rb["success_percent"]["half_width"], 2)) == (66.67, 14.26)
    # success rate: 1.96 x SEM of the 0 / 0.5 / 1 values gives the paper's 0.44 ± 0.15 and 0.80 ± 0.09
    assert (round(rj["success_rate"]["mean"], 2), round(rj["success_rate"]["half_width"], 2)) == (0.44, 0.15)
    assert (round(rb["success_rate"]["mean"], 2), round(rb["success_rate"]["half_width"], 2)) == (0.80, 0.09)
    assert rep["participants"]["pilot"] == {"bibr": 7, "joint": 7}
    rows = {r["id"]: r for r in rep["paper"]}
    assert rows["table1.learned.success_percent"]["agrees"] == "yes"
    assert rows["table1.learned.success_percent"]["ours"]["bibr"]["n"] == 42
    assert rows["participants.pilot"]["ours"]["joint"]["value"] == 7


# --- report --paper -----------------------------------------------------------------------------------

def test_paper_figures_ship_in_the_package_with_their_source():
    from importlib.resources import files

    assert files("bibr_tui.report").joinpath("paper_figures.toml").is_file()
    figs = report.paper_figures()["figures"]
    ids = [f["id"] for f in figs]
    assert len(ids) == len(set(ids))
    for f in figs:
        assert f["where"] and f["quantity"] and f["metric"]
    by = {f["id"]: f for f in figs}
    # Table I all cells, Fig. 3-7, the counts
    assert by["table1.demonstrations.bumps"]["joint"] == {"value": 23.73, "pm": 2.26, "n": 210}
    assert by["fig3.first_full_round.asymmetric"]["bibr"]["value"] == 55.55
    assert by["fig7.coverage.symmetric"]["joint"]["value"] == 48.72
    assert by["participants.completed"]["total"]["value"] == 51
    # the paper's own inconsistencies are kept, not resolved: Fig. 3's caption says 77.5 % where the text
    # says the asymmetric BIBR success is 81.48 % (and 77.78 % for the symmetric game)
    assert by["fig3.final.asymmetric"]["bibr"]["conflicts"][0]["value"] == 77.5
    assert by["fig3.final.symmetric"]["bibr"]["conflicts"][0]["value"] == 81.48
    # every percentage of Fig. 3 is a count over 27 BIBR or 24 joint subjects, not 22 or 21
    for key in ("fig3.first_full_round.asymmetric", "fig3.final.symmetric", "fig3.final.asymmetric"):
        for side, n in (("bibr", 27), ("joint", 24)):
            v = by[key][side]["value"]
            assert abs(round(v / 100 * n) / n * 100 - v) < 0.01
            assert abs(round(v / 100 * 22) / 22 * 100 - v) > 0.1 or abs(round(v / 100 * 21) / 21 * 100 - v) > 0.1


def test_paper_figures_name_the_papers_authors_and_what_it_only_implies(pixel_dir, capsys):
    """The header names Chen, Krishnan, Laskey, Fox and Goldberg; the symmetric BIBR 81.48 % is no number
    the paper prints (§V-C-1 gives 77.78 %; 81.48 % follows from the captions' "22 subjects": 22 of 27),
    so its footnote says "implies", and the asymmetric caption's 77.5 %, which is printed, says "prints"."""
    figs = report.paper_figures()
    for name in ("Chen", "Krishnan", "Laskey", "Fox", "Goldberg"):
        assert name in figs["paper"]
    assert "Jayasooriya" not in figs["paper"]
    assert main(["report", "--data-dir", str(pixel_dir), "--paper"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "‡ fig3.final.symmetric (bibr): the paper also implies 81.48 (22 of 27) — Fig. 3 caption" in out
    assert "‡ fig3.final.asymmetric (bibr): the paper also prints 77.5 — Fig. 3 caption" in out
    assert "also prints 81.48" not in out


def test_report_paper_table_beside_the_data(pixel_dir, capsys):
    assert main(["report", "--data-dir", str(pixel_dir), "--paper"]) == 0
    out = capsys.readouterr().out
    assert "The paper" in out and "55.55 %" in out and "‡" in out and "77.5" in out
    assert main(["report", "--data-dir", str(pixel_dir), "--format", "json"]) == 0
    rows = {(r["id"], r["map"]): r for r in json.loads(capsys.readouterr().out)["paper"]}
    # our map is not one of the paper's tasks: those rows say no data, ours under the task's map name
    fig7 = rows[("fig7.coverage.asymmetric", "asymmetric")]
    assert fig7["paper"]["bibr"]["value"] == 52.27 and fig7["paper"]["bibr"]["n"] == 27
    assert fig7["ours"]["bibr"] == {"value": None, "pm": None, "n": 0} and fig7["agrees"] == "no data"
    assert fig7["paper_direction"] == ["bibr<joint"]


def test_paper_rows_agree_or_not_by_direction(data_dir, capsys):
    sessions = pixel_sessions()
    for s in sessions:
        s["games"][0]["map"] = "asymmetric"  # the paper's task (any grid: the name decides)
    write(data_dir, sessions)
    rep = report.report_json(report.build_from_dirs([data_dir]))
    rows = {r["id"]: r for r in rep["paper"]}
    cov = rows["fig7.coverage.asymmetric"]
    # BIBR 10 / 1474 vs joint 10 / 1474: equal, so not the paper's BIBR < joint
    assert cov["ours_direction"] == "bibr=joint" and cov["agrees"] == "no"
    steps = rows["fig4.steps.asymmetric"]
    assert (steps["ours"]["bibr"]["value"], steps["ours"]["joint"]["value"]) == (260.0, 160.0)
    assert steps["agrees"] == "no" and steps["ours"]["bibr"]["n"] == 2
    first = rows["fig3.first_full_round.asymmetric"]
    assert first["ours"]["bibr"]["value"] == 50.0 and first["ours"]["joint"]["value"] == 50.0
    assert first["agrees"] == "no"
    fewer = rows["abstract.turns_fewer"]
    assert fewer["ours"]["total"]["value"] == pytest.approx(100 * (2 - 6) / 2) and fewer["agrees"] == "no"
    time = rows["time.first_full_round.asymmetric"]
    assert time["ours_direction"] == "bibr>joint" and time["agrees"] == "yes"
    # the symmetric rows claim no significant difference: there is no symmetric data
    assert rows["fig4.steps.symmetric"]["agrees"] == "no data"
    assert rows["fig3.final.asymmetric"]["paper_direction"] == ["bibr<joint"], "both of the paper's values agree"
    assert main(["report", "--data-dir", str(data_dir), "--paper", "--format", "csv"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(table) == len(rep["paper"]) and tuple(table[0]) == PAPER_CSV_COLUMNS
    row = next(r for r in table if r["id"] == "fig3.final.asymmetric")
    assert row["paper_bibr"] == "81.48" and "77.5" in row["paper_conflicts"]


# --- bad input: the table with "no data" cells, exit 0 ------------------------------------------------------

def _no_data_table(data_dir, capsys):
    assert main(["report", "--data-dir", str(data_dir), "--paper"]) == 0
    out = capsys.readouterr().out
    assert "no data" in out and "Table I" in out and "Fig. 7" in out
    assert main(["report", "--data-dir", str(data_dir), "--paper", "--format", "json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert len(rep["paper"]) >= len(report.paper_figures()["figures"])
    return rep


def test_paper_on_an_empty_or_missing_data_dir(tmp_path, capsys):
    """An empty data dir: the whole table with "no data" cells, exit 0; one that does not exist: exit 2
    with one line naming it (issue 25, item 6), nothing on stdout."""
    (tmp_path / "empty" / "sessions").mkdir(parents=True)
    rep = _no_data_table(tmp_path / "empty", capsys)
    assert all(r["agrees"] in ("no data", "–") for r in rep["paper"])
    assert main(["report", "--data-dir", str(tmp_path / "nothing-here"), "--paper"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "no data dir" in out.err and "nothing-here" in out.err


def test_paper_with_only_practice_or_unfinished_sessions(data_dir, capsys):
    practice = session("Q1", "bibr", [game("bibr", [rnd(1, [0], [demo([a, b, c], STILL1, [1.0, 2.0])], FAIL)],
                                           "rounds_exhausted", practice=True)])
    unfinished = session("Q2", "joint", [game("joint", [rnd(1, [0, 1], [], None)], "in_progress")], finished=False)
    write(data_dir, [practice, unfinished])
    rep = _no_data_table(data_dir, capsys)
    assert rep["excluded"]["practice_games"] == 1 and rep["excluded"]["unfinished_sessions"] == 1
    assert rep["participants"]["started"] == {"bibr": 1, "joint": 1}, "the unfinished one started"
    assert rep["participants"]["completed"] == {"bibr": 1, "joint": 0}


def test_paper_with_only_one_method(data_dir, capsys):
    write(data_dir, [s for s in pixel_sessions() if s["condition"] == "bibr"])
    rep = _no_data_table(data_dir, capsys)
    assert rep["factorial"]["tinypx"]["joint"]["subjects"] == 0
    assert rep["factorial"]["tinypx"]["tests"]["steps"]["p"] is None


def test_a_record_that_breaks_half_way_changes_no_figure(pixel_dir, capsys):
    bad = pixel_sessions()[0]
    bad["session_id"] = "P9"
    bad["games"][0]["rounds"][1]["demonstrations"][0]["ticks"][0]["positions"] = None
    write(pixel_dir, [bad])
    rep = report.report_json(report.build_from_dirs([pixel_dir]))
    assert rep["factorial"]["tinypx"]["bibr"]["subjects"] == 2
    assert any(u["path"].endswith("P9.json") and u["reason"].endswith(
        "ticks[0].positions is null, not a pair of [x, y] (whole numbers ≥ 0)") for u in rep["unreadable"])
    assert main(["report", "--data-dir", str(pixel_dir), "--format", "json"]) == 0
    assert "P9.json" in capsys.readouterr().err


# --- scale ------------------------------------------------------------------------------------------------

def _big_session(sid):
    """A pixel-world session of 40 demonstrations of 400 ticks (~1.3 MB of JSON)."""
    path0 = [(30 + 2 * (k % 60), 36) for k in range(401)]
    path1 = [(30 + 2 * (k % 60), 66) for k in range(401)]
    t = [20.0 * (k + 1) for k in range(400)]
    rounds = [rnd(k + 1, [0, 1], [demo(path0, path1, t) for _ in range(8)], FAIL) for k in range(5)]
    return session(sid, "joint", [game("joint", rounds, "rounds_exhausted")])


def _peak(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_memory_does_not_grow_with_the_number_of_sessions(tmp_path):
    one = json.dumps(_big_session("S"))
    for name, n in (("few", 2), ("many", 8)):
        folder = tmp_path / name / "sessions"
        folder.mkdir(parents=True)
        for k in range(n):
            (folder / f"S{k}.json").write_text(one.replace('"S"', f'"S{k}"'))
    report.build_from_dirs([tmp_path / "few"])  # warm the caches (geometry, scipy) outside the measurement
    few = _peak(lambda: report.build_from_dirs([tmp_path / "few"]))
    many = _peak(lambda: report.build_from_dirs([tmp_path / "many"]))
    assert many < 1.3 * few, (few, many)
    class Sink:
        chars = 0

        def write(self, text):
            Sink.chars += len(text)
            return len(text)

    csv_many = _peak(lambda: report.write_episode_csv(tmp_path / "many", Sink()))
    assert Sink.chars > 0 and csv_many < 1.3 * few, (few, csv_many)
    assert report.build_from_dirs([tmp_path / "many"]).factorial["tinypx"].methods["joint"].subjects == 8


# --- the paper table's cells, footnotes and metrics (report --paper) ----------------------------------

@pytest.mark.parametrize("metric", ["participants.bogus", "positions.bogus"])
def test_unknown_participants_metric_is_named(metric):
    """A metric of paper_figures.toml that the report does not know is an error naming the file and the
    metric (as for every other family of metrics), so the one who mistyped it can find it."""
    with pytest.raises(KeyError) as e:
        _ours({"participants": {}}, metric, None)
    assert "paper_figures.toml" in str(e.value)
    assert repr(metric) in str(e.value)


def _paper_row(paper):
    return PaperRow(id="F9", where="Fig. 9", quantity="steps", task=None, map=None, metric="factorial.steps",
                    unit="steps", interval=None, ours_interval="1.96 SEM", claim=None, note=None, paper=paper,
                    ours={"bibr": {"value": None}, "joint": {"value": None}}, paper_direction=None,
                    ours_direction=None, agrees="–", p=None)


def test_print_paper_footnotes_a_conflict_of_either_side():
    """``--paper`` marks a paper value the paper contradicts with " ‡" and footnotes it:
    "‡ ID (SIDE): the paper also prints VALUE — WHERE". Row F9: the joint side (12.0) is also printed as
    13.5 in Table II, the BIBR side (10.0) as 11.0 in the text: one footnote for each side."""
    paper = {"bibr": {"value": 10.0, "conflicts": [{"value": 11.0, "where": "§V text"}]},
             "joint": {"value": 12.0, "conflicts": [{"value": 13.5, "where": "Table II"}]}}
    console = Console(record=True, width=200, highlight=False)
    print_paper([_paper_row(paper)], console)
    out = console.export_text()
    assert "‡ F9 (bibr): the paper also prints 11.0 — §V text" in out
    assert "‡ F9 (joint): the paper also prints 13.5 — Table II" in out


def test_paper_value_ours_without_value_says_no_data_with_n():
    """Our side with no value but n=3 reads "no data (n=3)"; with n=0 or none, "no data"."""
    assert _paper_value({"value": None, "n": 3}, "%", ours=True) == "no data (n=3)"
    assert _paper_value({"value": None, "n": 0}, "%", ours=True) == "no data"
    assert _paper_value({"value": None}, "%", ours=True) == "no data"


def test_paper_value_paper_side_without_value_gives_its_claim():
    """The paper's side with no number shows its claim; without a claim, "not given"."""
    assert _paper_value({"value": None, "claim": "fewer steps", "n": 12}, "%") == "fewer steps (n=12)"
    assert _paper_value({"value": None}, "%") == "not given"


@pytest.mark.parametrize("unit", ["subjects", "participants", "demonstrations", "rollouts", "positions"])
def test_paper_value_counts_carry_no_n(unit):
    """A count (1,474 positions) is its own n: "1,474", no " (n=...)" after it."""
    assert _paper_value({"value": 1474, "n": 5}, unit) == "1,474"


def test_paper_value_measure_carries_n():
    """A measure: two decimals, " %" for percent, then " (n=5)": 12.5 % of 5 -> "12.50 % (n=5)"."""
    assert _paper_value({"value": 12.5, "n": 5}, "%") == "12.50 % (n=5)"


# --- the paper table's maps of a task -------------------------------------------------

def test_paper_rows_of_a_task_are_for_its_maps_in_the_data(tmp_path):
    """paper_figures.toml [tasks]: asymmetric = ["asymmetric", "asymmetric-large"]. Data on
    asymmetric-large only: the asymmetric figures (Fig. 4 steps) get a row for asymmetric-large, with
    our 2 BIBR games in it, and none for the plain asymmetric map (no data there)."""
    sessions = pixel_sessions()
    for s in sessions:
        s["games"][0]["map"] = "asymmetric-large"
    write(tmp_path, sessions)
    rep = report.report_json(report.build_from_dirs([tmp_path]))
    steps = [r for r in rep["paper"] if r["id"].startswith("fig4.steps.asym")]
    assert [r["map"] for r in steps] == ["asymmetric-large"]
    assert steps[0]["ours"]["bibr"]["n"] == 2
