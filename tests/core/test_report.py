"""The report on a small hand-made data set whose answers were computed by hand."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from bibr_tui import report
from bibr_tui.cli import main
from bibr_tui.export.dictionary import TABLE_BY_NAME
from bibr_tui.records.read import load_sessions, upgrade
from bibr_tui.records.views import MotionRecord, SessionRecord
from bibr_tui.report.geometry import motion_key
from bibr_tui.report.paper import _agreement, _paper_directions
from bibr_tui.report.select import session_exclusion
from bibr_tui.report.stats import welch
from report_data import FAIL, demo, game, rnd, rollout_ok, session, tree_hashes, write_hand_made, write_two_laptops

DATA = Path(__file__).parents[1] / "data"
@pytest.fixture
def hand_made(data_dir):
    return write_hand_made(data_dir)


def test_exclusions_are_counted_and_unreadable_files_named(hand_made):
    rep = report.build_from_dirs([hand_made], motion="cells").to_json()
    assert rep["excluded"] == {"unreadable": 3, "simulated_sessions": 1, "unfinished_sessions": 1,
                               "play_sessions": 0, "other_motion_sessions": 0, "practice_games": 1,
                               "games_not_finished": 0}
    # version-1 files are the cells model: a pixel-world report counts them as another motion model
    pixels = report.build_from_dirs([hand_made]).to_json()
    assert pixels["excluded"]["other_motion_sessions"] == 7, "A-F and W"
    assert pixels["included"]["between_sessions"] == pixels["included"]["within_sessions"] == 0
    reasons = {u["path"].rsplit("/", 1)[1]: u["reason"] for u in rep["unreadable"]}
    assert reasons["old.json"].startswith("schema_version 0")
    assert reasons["dir.json"] == "not a regular file"
    assert reasons["broken.json"].startswith("not valid JSON")
    assert (hand_made / "sessions" / "broken.json").read_text() == '{"schema_version": 1, "games": [', "untouched"


def test_table_1_by_hand(hand_made):
    p = report.build_from_dirs([hand_made], motion="cells").to_json()["pilot"]
    bd, br = p["bibr"]["demonstrations"], p["bibr"]["rollouts"]
    assert bd["count"] == 2
    assert (bd["steps"]["mean"], bd["steps"]["sem"]) == (11.0, pytest.approx(1.0))
    assert bd["steps"]["half_width"] == pytest.approx(1.96), "Table I's ± is 1.96 x SEM"
    # 0 of 1: the paper's binomial ± is 0 wide; the Wilson interval is not: 0 to 1.96² / (1 + 1.96²) = 79.35 %
    assert br["success_percent"] == {"n": 1, "successes": 0, "mean": 0.0, "sem": 0.0, "half_width": 0.0,
                                     "interval": "1.96binomial", "wilson_low": 0.0,
                                     "wilson_high": pytest.approx(100 * 1.959964 ** 2 / (1 + 1.959964 ** 2))}
    assert p["bibr"]["subjects"] == p["joint"]["subjects"] == 1
    assert (bd["turns"]["mean"], bd["bumps"]["mean"]) == (2.0, 1.0)
    assert br["count"] == 1 and br["success_percent"]["mean"] == 0.0 and br["success_rate"]["mean"] == 0.5
    assert (br["steps"]["mean"], br["bumps"]["mean"]) == (15.0, 2.0)
    jd, jr = p["joint"]["demonstrations"], p["joint"]["rollouts"]
    assert (jd["count"], jd["steps"]["mean"], jd["turns"]["mean"], jd["bumps"]["mean"]) == (1, 25.0, 5.0, 2.0)
    assert (jr["success_percent"]["mean"], jr["success_rate"]["mean"], jr["steps"]["mean"]) == (100.0, 1.0, 23.0)


def test_figures_3_to_7_by_hand(hand_made):
    f = report.build_from_dirs([hand_made], motion="cells").to_json()["factorial"]["tiny"]
    b, j = f["bibr"], f["joint"]
    assert (b["subjects"], b["first_full_round"], b["first_full_round_success"], b["final_success"]) == (2, 2, 0.5, 0.5)
    assert (j["subjects"], j["first_full_round"], j["first_full_round_success"], j["final_success"]) == (2, 1, 0.5, 1.0)
    assert (b["steps"]["mean"], b["steps"]["half_width"]) == (11.0, None)
    assert j["steps"]["mean"] == 9.0 and j["steps"]["half_width"] == pytest.approx(1.96)
    assert j["turns"]["mean"] == 1.5 and j["turns"]["half_width"] == pytest.approx(0.98)
    assert b["difficulty"]["mean"] == 3.0 and b["difficulty"]["half_width"] == pytest.approx(12.7062, abs=1e-4)
    assert j["difficulty"]["mean"] == 4.0
    # coverage counts the demonstrated block(s) only: in B's BIBR round 1 only agent 0 is the person's
    # (it stays on (1,1)); agent 1's (2,1) (2,2) are not counted. A: (1,1) (1,2) (1,3); B: (1,1)
    assert b["coverage"]["pooled"] == 0.3 and j["coverage"]["pooled"] == 0.6
    assert (b["coverage"]["visited_positions"], b["coverage"]["allowable_positions"]) == (3, 10)
    assert b["coverage"]["units"] == "cells"
    assert b["coverage"]["per_subject"]["mean"] == pytest.approx(0.2)
    assert j["coverage"]["per_subject"]["mean"] == pytest.approx(0.4)
    t = f["tests"]
    assert t["first_full_round_success"]["p"] == pytest.approx(1.0)
    assert t["final_success"]["p"] == pytest.approx(1.0)
    assert t["steps"]["p"] is None, "one BIBR value: no Welch test"
    assert t["difficulty"]["u"] == 1.0


def test_heat_map_is_drawn_from_the_coverage_counts(hand_made):
    rep = report.build_from_dirs([hand_made], motion="cells")
    # cells model: one position per cell, the value is the number of complete demonstrations there
    assert rep.heat["tiny"]["bibr"] == {(1, 1): 2, (1, 2): 1, (1, 3): 1}
    assert rep.heat["tiny"]["joint"] == {(1, 1): 2, (1, 2): 1, (1, 4): 1, (1, 5): 1, (2, 1): 2, (2, 2): 1}


def test_simulated_sessions_only_when_asked(hand_made):
    rep = report.build_from_dirs([hand_made], include_simulated=True, motion="cells").to_json()
    assert rep["factorial"]["tiny"]["joint"]["subjects"] == 3 and rep["excluded"]["simulated_sessions"] == 0


def test_csv_is_the_export_episodes_table_of_the_finished_sessions(hand_made, capsys, tmp_path):
    """docs/report.md, `csv`: the export's episodes table, one row per episode of the finished sessions:
    the same rows, byte for byte, as those sessions' rows of `bibr-tui export`'s episodes.csv. The
    unfinished E gets a demonstration here, so that the export has a row the report leaves out."""
    e = json.loads((hand_made / "sessions" / "E.json").read_text())
    e["games"][0]["rounds"][0]["demonstrations"] = [demo([(1, 1), (1, 2)])]
    (hand_made / "sessions" / "E.json").write_text(json.dumps(e))
    assert main(["report", "--data-dir", str(hand_made), "--format", "csv"]) == 0
    out = capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO(out.out)))
    assert tuple(rows[0]) == TABLE_BY_NAME["episodes"].names
    # finished, non-simulated sessions A B C D W: episodes counted by hand
    assert len(rows) == (2 + 3) + (2 + 1) + (1 + 1) + (2 + 1 + 1) + (3 + 1 + 1 + 1)
    assert {r["game"] for r in rows if r["session_id"] == "A"} == {"1", "2"}, "A's practice game (1) kept"
    assert "skipped" in out.err and "broken.json" in out.err
    assert main(["export", "--data-dir", str(hand_made), str(tmp_path / "export")]) == 0
    capsys.readouterr()
    exported = (tmp_path / "export" / "episodes.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    assert sum(line.startswith("E,") for line in exported) == 1, "the export has the unfinished session E"
    assert out.out == "".join(line for line in exported if not line.startswith("E,"))


def test_json_has_the_documented_keys(hand_made, capsys):
    assert main(["report", "--data-dir", str(hand_made), "--format", "json", "--motion", "cells"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("subjects", "first_full_round_success", "final_success"):
        assert key in rep["factorial"]["tiny"]["bibr"]
    assert set(rep["pilot"]["joint"]) == {"subjects", "demonstrations", "rollouts", "time"}
    assert {r["id"] for r in rep["paper"]} >= {"table1.learned.success_percent", "fig7.coverage.asymmetric"}


def test_text_shows_tables_and_heat_maps_and_text_literally(hand_made, capsys):
    for name in "ABCD":
        f = hand_made / "sessions" / f"{name}.json"
        f.write_text(f.read_text().replace('"map": "tiny"', '"map": "[red]tiny[/red]"'))
    assert main(["report", "--data-dir", str(hand_made), "--motion", "cells"]) == 0
    out = capsys.readouterr().out
    for title in ("Table I", "Fig. 3–7 — [red]tiny[/red]", "Fig. 7"):
        assert title in out
    assert "[red]tiny[/red]" in out, "names from the files are printed as they are, never as markup"
    heat = out[out.index("Fig. 7"):]
    assert "##" in heat and any(shade in heat for shade in "░▒▓█")


# --- several data dirs (a lab's laptops copied into one folder tree) -------------------------------------

@pytest.fixture
def two_laptops(hand_made, tmp_path):
    return write_two_laptops(hand_made, tmp_path)


def test_an_identical_copy_in_another_data_dir_is_counted_once_and_named(two_laptops, capsys):
    one, two = two_laptops
    single = report.build_from_dirs([one], motion="cells").to_json()
    rep = report.build_from_dirs([one, two], motion="cells").to_json()
    # C is in both dirs, identical: counted once. D conflicts (both skipped); G is new.
    joint = rep["factorial"]["tiny"]["joint"]
    assert single["factorial"]["tiny"]["joint"]["subjects"] == 2  # C and D
    assert joint["subjects"] == 2, "C once (not twice), D skipped, G added"
    src = rep["sources"]
    assert src["duplicates"] == [{"session_id": "C", "used": str(one / "sessions" / "C.json"),
                                  "copies": [str(two / "sessions" / "C.json")]}]
    assert [(d["path"], d["files"]) for d in src["data_dirs"]] == [(str(one), 10), (str(two), 4)]
    assert src["files"] == 14
    assert main(["report", "--data-dir", str(one), "--data-dir", str(two), "--motion", "cells"]) == 0
    out = capsys.readouterr()
    # white space left out: the console folds a path longer than its line (an xdist worker's tmp path is longer)
    assert f"duplicate:sessionCisidenticalin{one / 'sessions' / 'C.json'},{two / 'sessions' / 'C.json'}" \
        in "".join(out.out.split())
    assert "duplicate: session C" in out.err


def test_a_differing_copy_is_a_conflict_both_skipped_and_named(two_laptops, capsys):
    one, two = two_laptops
    paths = [str(one / "sessions" / "D.json"), str(two / "sessions" / "D.json")]
    rep = report.build_from_dirs([one, two], motion="cells").to_json()
    assert rep["sources"]["conflicts"] == [{"session_id": "D", "paths": paths}]
    skipped = {u["path"]: u["reason"] for u in rep["unreadable"]}
    for p in paths:
        assert skipped[p].startswith("conflict: session D is in 2 data dirs with different content")
        assert all(q in skipped[p] for q in paths), "the problem names every copy"
    # D's game (joint, succeeded in round 3, 9/11 steps) is in no figure: C and G are the joint subjects
    joint = rep["factorial"]["tiny"]["joint"]
    assert joint["final_successes"] == 2 and joint["steps"]["mean"] == 8.0
    assert main(["report", "--data-dir", str(one), "--data-dir", str(two), "--format", "json",
                 "--motion", "cells"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["sources"]["conflicts"][0]["session_id"] == "D"
    assert f"skipped {paths[0]}: conflict" in out.err and f"skipped {paths[1]}: conflict" in out.err


def test_a_corrupt_file_in_one_data_dir_is_named_and_the_rest_reported(two_laptops, capsys):
    one, two = two_laptops
    corrupt = str(two / "sessions" / "corrupt.json")
    rep = report.build_from_dirs([one, two], motion="cells").to_json()
    skipped = {s["path"]: s["reason"] for s in rep["sources"]["skipped"]}
    assert skipped[corrupt].startswith("not valid JSON")
    assert rep["included"]["between_sessions"] == 4, "A B C G (D in conflict)"
    assert main(["report", "--data-dir", str(one), "--data-dir", str(two), "--motion", "cells"]) == 0
    out = capsys.readouterr()
    assert f"skipped {corrupt}: not valid JSON" in out.err
    assert "Fig. 3" in out.out and "corrupt.json" in out.out


def test_reading_several_data_dirs_changes_no_file_in_any_of_them(two_laptops, capsys):
    one, two = two_laptops
    before = tree_hashes(one, two)
    for fmt in ("text", "json", "csv"):
        assert main(["report", "--data-dir", str(one), "--data-dir", str(two), "--format", fmt]) == 0
    assert main(["report", "--data-dir", str(one), "--data-dir", str(two), "--paper", "--format", "csv"]) == 0
    load_sessions([one, two])
    capsys.readouterr()
    assert tree_hashes(one, two) == before


def test_a_data_dir_given_twice_is_read_once(hand_made):
    twice = report.build_from_dirs([hand_made, hand_made / "sessions" / ".."], motion="cells").to_json()
    once = report.build_from_dirs([hand_made], motion="cells").to_json()
    assert twice["sources"]["duplicates"] == [] and len(twice["sources"]["data_dirs"]) == 1
    twice.pop("sources"), once.pop("sources")
    assert twice == once


def test_a_missing_data_dir_is_said_and_the_others_reported(hand_made, tmp_path, capsys):
    missing = tmp_path / "no-such-laptop"
    assert main(["report", "--data-dir", str(hand_made), "--data-dir", str(missing), "--format", "json",
                 "--motion", "cells"]) == 0
    out = capsys.readouterr()
    assert f"no data dir {missing}" in out.err
    rep = json.loads(out.out)
    assert rep["included"]["between_sessions"] == 4
    assert rep["sources"]["data_dirs"][1] == {"path": str(missing), "files": 0}


# --- the statistics' edge cases ------------------------------------------------------------------------------

def test_welch_without_variance_has_no_t_and_without_two_values_no_test():
    """Welch's t = (mean_a - mean_b) / sqrt(s_a^2 / n_a + s_b^2 / n_b): with {3, 3} and {5, 5} both variances
    are 0 and t is undefined (JSON: t null, p null); with one value in a group there is no sample variance at
    all, and no test (no t key)."""
    assert welch([3, 3], [5, 5]).to_json() == {"test": "welch_t", "t": None, "p": None, "p_holm": None}
    assert welch([3], [5, 6]).to_json() == {"test": "welch_t", "p": None, "p_holm": None}


def test_episode_csv_takes_one_data_dir_as_a_path_or_a_string(hand_made):
    """write_episode_csv(data_dir): one dir, given as a Path or as a str, is that dir (not a list of the
    characters of its name): the 20 episodes of A B C D W counted in test_csv_is_the_export_episodes_table_of_the_finished_sessions."""
    for arg in (hand_made, str(hand_made)):
        buf = io.StringIO()
        written = report.write_episode_csv(arg, buf)
        assert written.rows == 20 and len(buf.getvalue().splitlines()) == 1 + 20
        assert [d for d, _ in written.sources.data_dirs] == [str(hand_made)]


def test_paper_values_pointing_both_ways_are_paper_inconsistent():
    """docs/report.md, `agrees`: "paper inconsistent when the paper's own values for a figure point both ways".
    A figure whose BIBR value 1 has a conflicting 3 beside joint's 2: 1 < 2 and 3 > 2, both directions."""
    fig = {"bibr": {"value": 1, "conflicts": [{"value": 3, "where": "x"}]}, "joint": {"value": 2}}
    dirs = _paper_directions(fig)
    assert dirs == ["bibr<joint", "bibr>joint"]
    assert _agreement(fig, 0.5, dirs, "bibr<joint") == "paper inconsistent"


def test_fig_4_and_5_take_the_last_successful_rollout_of_a_game(data_dir):
    """docs/report.md, Fig. 4 and 5: "the steps and the turns of each game's final successful rollout". A
    joint game succeeds in round 1 (8/8 steps, 2/2 turns), fails round 2 and succeeds again in round 3
    (12/14 steps, 1/5 turns): its figures are round 3's means, 13 steps and 3 turns; it succeeded after
    the first full round (round 1) and by the last."""
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    rounds = [rnd(1, [0, 1], [], rollout_ok((8, 8), (2, 2))), rnd(2, [0, 1], [], FAIL),
              rnd(3, [0, 1], [], rollout_ok((12, 14), (1, 5)))]
    (folder / "J.json").write_text(json.dumps(session("J", "joint", [game("g", "joint", rounds, "succeeded")])))
    j = report.build_from_dirs([data_dir], motion="cells").to_json()["factorial"]["tiny"]["joint"]
    assert (j["steps"]["n"], j["steps"]["mean"], j["turns"]["mean"]) == (1, 13.0, 3.0)
    assert (j["first_full_round_success"], j["final_success"]) == (1.0, 1.0)


def test_a_record_in_memory_that_breaks_is_named_by_its_id_or_a_question_mark():
    """ReportBuilder.add of records in memory (no file paths): a record that breaks while its figures are
    computed is unreadable under its session_id, or "?" when it has none; the error is named. Both records
    lack "schema_version", the first thing the record's typed view reads."""
    builder = report.ReportBuilder(motion="cells")
    for rec in ({"session_id": "K"}, {}):
        builder.add(rec)
    rep = builder.result()
    assert rep.unreadable == (("K", "malformed: KeyError('schema_version')"),
                              ("?", "malformed: KeyError('schema_version')"))


def test_session_minutes_count_a_zero_length_session_and_drop_a_negative_one(data_dir):
    """Minutes = finished_at - started_at (docs/report.md); a session that ends when it starts lasts 0
    minutes and counts; one that ends 5 minutes before it starts is not a length and is left out. With a
    10-minute session: (0 + 10) / 2 = 5.0 over n = 2."""
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    for sid, end in (("X", "2026-01-01T00:00:00Z"), ("Y", "2025-12-31T23:55:00Z"), ("Z", "2026-01-01T00:10:00Z")):
        s = session(sid, "joint", [game("g", "joint", [rnd(1, [0, 1], [], FAIL)], "rounds_exhausted")])
        s["finished_at"] = end
        (folder / f"{sid}.json").write_text(json.dumps(s))
    minutes = report.build_from_dirs([data_dir], motion="cells").to_json()["participants"]["minutes"]
    assert (minutes["n"], minutes["mean"]) == (2, 5.0)


def test_report_builder_defaults_to_the_pixel_world_without_simulated_sessions():
    """docs/report.md: --motion defaults to pixels; simulated sessions only when asked. An empty builder's
    report says so."""
    inc = report.ReportBuilder().result().to_json()["included"]
    assert inc == {"within_sessions": 0, "between_sessions": 0, "simulated_included": False, "motion": "pixels"}


# --- the motion model a session was recorded in ------------------------------------------------------------

def test_version_1_session_is_the_cells_model_with_its_constants():
    """docs/data-format.md: version-1 files "are the cells model ... they have no motion keys"; the cells
    model's constants are cell_px 1 and block_px 1. The report reads them as records.read.upgrade gives them:
    counted under --motion cells, with the cells model's key (one position per cell)."""
    v1 = json.loads(next((DATA / "v1").glob("*.json")).read_text())
    assert v1["schema_version"] == 1 and "motion" not in v1["settings"]
    s = SessionRecord.of(upgrade(v1))
    assert (s.settings.motion.name, s.settings.motion.cell_px, s.settings.motion.block_px) == ("cells", 1, 1)
    assert session_exclusion(s, motion="pixels", include_simulated=True).excluded == "other_motion_sessions"
    assert session_exclusion(s, motion="cells", include_simulated=True) is None
    assert {motion_key(g.motion) for g in s.games} == {("cells",)}


def test_motion_key_of_the_cells_model_is_its_name_whatever_its_constants():
    """The cells model has one position per cell whatever constants come with it: its key is ("cells",);
    another model's key holds its constants (a 2 px step and a 3 px step do not share positions)."""
    cells = MotionRecord("cells", 1, 1, 1, ("row", "col"))
    assert motion_key(cells) == motion_key(MotionRecord("cells", 30, 2, 18, ("row", "col"))) == ("cells",)
    assert motion_key(MotionRecord("pixels", 30, 2, 18, ("x", "y"))) == ("pixels", 30, 2, 18)
