"""The report's output written out literally: `bibr-tui report` as text, CSV and JSON, and `report --paper`
(text and CSV), on the hand-made data of tests/core/test_report.py.

What a researcher reads and what their scripts parse is the interface, so every line is pinned: each
whole output is a golden file under tests/data/golden/report/ (named in a comment above its test),
compared byte for byte; excerpts stay here, beside their test. `BIBR_UPDATE_GOLDEN=1 python -m pytest
tests/core/test_report_text.py` rewrites the golden files from the output instead of comparing (then
read `git diff tests/data/golden` line by line before committing: a golden file is only as right as
that reading). Each figure was worked out by hand from the fixture before the line was accepted; the
comments say where each line's numbers come from (the docstrings of tests/core/test_report.py work Table I and Fig. 3-7 out
too). The paper's numbers were checked against /work/shared/paper/bibr-paper.txt (Table I, §V, §V-C).

The fixture `hand_made` (tests/report_data.py), cells model, map `tiny` (2 rows x 5 free cells, 10 cells):
  A  bibr   practice game (left out) + game g: round 1 demo of agent 0 over (1,1) (1,2) (1,3) (ticks at 0
            and 100 ms: 0.1 s), rollout fails; round 2 no demo, rollout succeeds (steps 10/12, turns 1/3);
            rating 2
  B  bibr   round 1 demo of agent 0 staying on (1,1) (agent 1, the computer's, (2,1) (2,2)), one tick at
            0 ms: 0 s; rollouts fail in rounds 1 and 2; rating 4
  C  joint  round 1 demo of both blocks (1,1) (1,2) / (2,1) (2,2) (0 s), rollout succeeds (8/8, turns 2/2);
            rating 5
  D  joint  round 1 demo (1,1) (1,4) (1,5) / (2,1) (0.1 s); fails rounds 1, 2; succeeds round 3 (9/11,
            turns 0/2); rating 3
  W  within pilot-bibr: complete demos of agent 0 with steps 10 and 12, turns 1 and 3, bumps 0 and 2 (and
            an abandoned one), rollout fails with rate 0.5, steps 10/20, turns 0/0, bumps 1/3;
            pilot-joint: one demo (steps 20/30, turns 4/6, bumps 1/3), rollout succeeds (22/24, turns 2/2)
  E  unfinished (joint), F simulated (joint); broken.json, old.json (schema 0), dir.json: unreadable;
  .A.json.x.tmp: a leftover, never read. Every session lasts 10 min (00:00 to 00:10).

Normalised explicitly: the data dir is given as the relative path `bibr-data` (the test runs in its
parent folder), so no temporary path is printed; the text's lines are compared without trailing blanks
(rich pads centred titles); a leftover's age on stderr reads `N min old`; JSON floats are rounded to 6
decimals. The text is 160 columns wide (docs/report.md: not a terminal, COLUMNS unset).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from pathlib import Path

import pytest

import report_data
from bibr_tui import report as study_report
from bibr_tui.cli import main
from bibr_tui.report.render import PAPER_CSV_COLUMNS
from report_data import FAIL, demo, game, rnd, session, write_hand_made, write_two_laptops


@pytest.fixture
def hand_made(data_dir):
    return write_hand_made(data_dir)

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden" / "report"
#: rewrite the golden files from the output instead of comparing (the module docstring)
UPDATE_GOLDEN = os.environ.get("BIBR_UPDATE_GOLDEN") == "1"


def golden(name):
    return (GOLDEN / name).read_text(encoding="utf-8")


def assert_golden(name, actual):
    """``actual`` is the golden file ``name``, byte for byte (or becomes it, with BIBR_UPDATE_GOLDEN=1)."""
    if UPDATE_GOLDEN:
        (GOLDEN / name).write_text(actual, encoding="utf-8")
        return
    assert actual == golden(name), f"differs from {GOLDEN / name}"


def assert_golden_json(name, actual):
    """``actual`` equals the JSON of the golden file ``name`` (or becomes it, with BIBR_UPDATE_GOLDEN=1)."""
    if UPDATE_GOLDEN:
        (GOLDEN / name).write_text(json.dumps(actual, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        return
    assert actual == json.loads(golden(name)), f"differs from {GOLDEN / name}"


_TERMINAL_ENV = ("COLUMNS", "LINES", "FORCE_COLOR", "NO_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE", "TERM")


@pytest.fixture
def here(hand_made, monkeypatch):
    """Run in the data dir's parent: `--data-dir bibr-data` prints relative paths. No terminal settings."""
    monkeypatch.chdir(hand_made.parent)
    for k in _TERMINAL_ENV:
        monkeypatch.delenv(k, raising=False)
    return hand_made


@pytest.fixture
def paper_maps(here):
    """The same data with A B C D's map named `asymmetric` (one of the paper's tasks, any grid: the name
    decides): the `--paper` rows of that task then have our figures; `symmetric` has no data."""
    for name in "ABCD":
        f = here / "sessions" / f"{name}.json"
        f.write_text(f.read_text().replace('"map": "tiny"', '"map": "asymmetric"'))
    return here


def report(capsys, *args):
    assert main(["report", "--data-dir", "bibr-data", *args]) == 0
    return capsys.readouterr()


def lines(text):
    return "\n".join(line.rstrip() for line in text.splitlines()) + "\n"


def rounded(x):
    if isinstance(x, float):
        return round(x, 6)
    if isinstance(x, dict):
        return {k: rounded(v) for k, v in x.items()}
    if isinstance(x, list):
        return [rounded(v) for v in x]
    return x


# Header: 1 within session (W), 4 between (A B C D); left out: 3 unreadable files, F simulated, E
# unfinished, A's practice game. Table I (W): BIBR demos steps 10, 12 -> 11.00 +- 1.96 x SEM (SD 1.41,
# SEM 1) = 1.96; turns 1, 3 -> 2.00 +- 1.96; bumps 0, 2 -> 1.00 +- 1.96; joint one demo: 25 (20/30),
# 5 (4/6), 2 (1/3), no +-. Learned: BIBR 1 rollout, failed: 0 % +- 1.96 sqrt(0 x 1 / 1) = 0.00, rate 0.50,
# steps 15 (10/20), turns 0, bumps 2 (1/3); joint: 100 % +- 0.00, rate 1.00, steps 23, turns 2, bumps 0.
# Fig. 3: BIBR A (round 2 <= first full round 2) and B (never): 50 % +- 1.96 sqrt(.25 / 2) = 69.30 both
# columns; joint C (round 1) and D (round 3): 50 % +- 69.30 after round 1, 100 % +- 0.00 by the last.
# Fig. 4-7: BIBR one success pool value, A's 11 steps (10/12) and 2 turns (1/3); joint C 8 and D 10
# steps -> 9.00 +- 1.96, turns 2 and 1 -> 1.50 +- 1.96 x 0.5 = 0.98; difficulty BIBR 2, 4 -> 3.00 +-
# t(.975, 1) x 1 = 12.71, joint 5, 3 -> 4.00 +- 12.71; coverage BIBR {(1,1) (1,2) (1,3)} = 3 of 10 cells
# (B's agent 1 is the computer's), joint {(1,1) (1,2) (2,1) (2,2) (1,4) (1,5)} = 6 of 10.
# Tests: Fisher [[1,1],[1,1]] p = 1; [[1,1],[2,0]]: both tables of the margins have probability 1/2, p = 1;
# steps and turns: one BIBR value, no test; Mann-Whitney BIBR {2,4} vs joint {3,5}: U = 1, P(U <= 1) =
# 2 of the 6 rankings, two-sided 0.667; coverage per subject BIBR 0.3, 0.1 vs joint 0.4, 0.4: Welch
# t = -0.2 / sqrt(0.02 / 2) = -2 with 1 degree of freedom (Cauchy): p = 1 - 2 atan(2) / pi = 0.295.
# Time (s, last tick's t_ms): W's demos have one tick at 0 ms: 0.00 (BIBR 2 complete demos, SD 0: +-
# 0.00; 1 round; its only round is 1 < the first full round 2: no data; 1 game); joint 0.00 (n=1) in
# every column (round 1 learned). tiny: BIBR A 0.1 s, B 0 s, joint C 0 s, D 0.1 s, per demonstration,
# round, first full round and game alike: 0.05 +- 1.96 x 0.05 = 0.098 -> 0.10 (n=2).
# Heat maps: the counts per cell (complete demonstrations that visited it), hottest 2, shades in quarters
# of the hottest (docs/report.md): BIBR (1,1) 2 -> 2/2 in the top quarter -> █, (1,2) (1,3) 1 -> 1/2, the
# third quarter [1/2, 3/4) -> ▓; joint (1,1) (2,1) 2 -> █; (1,2) (1,4) (1,5) (2,2) 1 -> ▓; unvisited free
# cells ··, walls ##.
# (expected: tests/data/golden/report/text.txt)

ERR = """\
bibr-tui: skipped bibr-data/sessions/broken.json: not valid JSON (Expecting value at line 1)
bibr-tui: skipped bibr-data/sessions/dir.json: not a regular file
bibr-tui: skipped bibr-data/sessions/old.json: schema_version 0, this bibr-tui reads 1, 2, 3
bibr-tui: leftover of an interrupted save (never read): bibr-data/sessions/.A.json.x.tmp (1 bytes, N min old)
bibr-tui: remove leftovers with: bibr-tui clean --leftovers --data-dir bibr-data
"""


def test_text_report_literally(here, capsys):
    out = report(capsys, "--motion", "cells")
    assert_golden("text.txt", lines(out.out))
    assert re.sub(r"\d+ min old", "N min old", out.err) == ERR


# The pixel report of the same (version-1, cells) files: every one of the 7 readable sessions is of
# another motion model; nothing to show but the two sentences that say so.
# (expected: tests/data/golden/report/text-pixels.txt)


def test_text_report_of_another_motion_model_says_there_is_no_data(here, capsys):
    assert_golden("text-pixels.txt", lines(report(capsys).out))


# The export's episodes table (docs/export.md): one row per episode of the finished, non-simulated sessions
# A B C D W (E unfinished, F simulated: none), practice kept (A's game 1); `episode` numbers a round's
# demonstrations, then its rollout, `attempt` each kind from 1; positions as x = column, y = row (cells);
# the metrics as recorded (steps_0 steps_1 ...); the rollout columns (success, success_rate, horizon 20,
# end_reason) empty for demonstrations; no key logs in the fixture: n_keys 0. n_ticks and duration_ms as
# in the time table (A's and D's demonstrations: 2 ticks, 100 ms). Counted by hand in
# tests/core/test_report.py: 20 rows.
# (expected: tests/data/golden/report/episodes.csv)


def test_episode_csv_literally(here, capsys):
    out = report(capsys, "--format", "csv")
    assert_golden("episodes.csv", out.out)


# `--paper` on the data with map `asymmetric`. The paper's side: Table I (bibr-paper.txt lines 153-156),
# §V (90 started, 51 = 27 + 24 completed, 15 minutes, 72000 locations), §V-C-1 (55.55 / 29.17,
# 77.78 / 91.67, 81.48 / 87.5, ultimate failure 22.22 / 16.67), §V-C-2 (254.00 +- 10.52 / 278.08 +-
# 12.22, 17.10 +- 4.51 / 30.62 +- 5.10), §V-C-3 (2.11 +- 0.43 / 3.42 +- 0.52), Fig. 7 (44.93 / 48.72,
# 52.27 / 58.70), the abstract (8.63 %, 44.15 %). Ours: Experiment 1 subjects 1 / 1 (W); started 5
# (A B C D and the unfinished E), completed 2 / 2; minutes 10, 10, 10, 10 -> 10.00 +- 0.00 (n=4);
# positions: symmetric 52 cells (docs/report.md), asymmetric = our `asymmetric` data's 10 cells; Table I
# as above, directions vs the paper's: steps 11 < 25 yes, turns 2 < 5 yes, bumps 1 < 2 yes, successes
# 0 < 100 (paper 66.67 > 42.86) no, p Fisher [[0,1],[1,0]] = 1, rate 0.5 < 1 no, steps 15 < 23 yes,
# turns 0 < 2 yes, bumps 2 > 0 no. Fig. 3 asymmetric: after the first full round 50 = 50 (paper BIBR
# higher) no, p 1; last round 50 < 100 yes (the paper's 81.48 and 77.5 are both below 87.5), p 1;
# ultimate failure: B failed its game: BIBR 1 of 2 = 50.00 +- 69.30, joint 0 of 2, 50 > 0 as the
# paper's 22.22 > 16.67: yes, p Fisher [[1,1],[0,2]] = 1. Fig. 4: 11 (n=1) > 9 (paper BIBR fewer) no,
# no test; fewer steps 100 (9 - 11) / 9 = -22.22 % no; Fig. 5: 2 > 1.5 no; fewer turns 100 (1.5 - 2) /
# 1.5 = -33.33 % no; Fig. 6 3 < 4 yes, p 0.67; Fig. 7 30 % < 60 % (n = 2 subjects each) yes, p 0.3
# (0.295); time to the first full round 0.05 = 0.05, the paper's claim BIBR longer: no, Welch of
# {0.1, 0} vs {0, 0.1}: t = 0, p = 1. The symmetric rows: no data (the claims "no significant
# difference" too: no p).
# (expected: tests/data/golden/report/paper.txt)


def test_paper_table_literally(paper_maps, capsys):
    assert_golden("paper.txt", lines(report(capsys, "--paper", "--motion", "cells").out))


# The same rows as CSV (numbers unrounded: 69.29646... = 100 x 1.96 x sqrt(.25 / 2), 12.7062... = t(.975,
# 1), 0.29516... = 1 - 2 atan(2) / pi, -22.2222... = 100 x (9 - 11) / 9); only `agrees` is filled where
# the paper or we give no direction ('–').
# (expected: tests/data/golden/report/paper.csv)


def test_paper_csv_literally(paper_maps, capsys):
    assert_golden("paper.csv", report(capsys, "--paper", "--format", "csv", "--motion", "cells").out)


# The JSON (map `asymmetric`) but its `paper` rows, whose texts from paper_figures.toml are in the two
# tables above. Figures as in the text report (unrounded); `started` 2 / 3 (E is joint); sources:
# 10 session files listed (A-F, W, broken, old, dir; the hidden leftover is not), 7 read.
# participants.ultimate_failure_test.odds_ratio is the odds ratio of [[1, 1], [0, 2]] = 1 x 2 / (1 x 0),
# infinite: null in the JSON (RFC 8259 has no infinity; the report wrote `Infinity` until 2026-12-14,
# which a strict parser rejects).
# (expected: tests/data/golden/report/report.json)

# Each `paper` row but the texts copied from paper_figures.toml (where, quantity, note, paper).
# (expected: tests/data/golden/report/paper-rows.json)


def test_json_literally(paper_maps, capsys):
    out = report(capsys, "--format", "json", "--motion", "cells").out
    assert out.startswith('{\n  "included": {\n    "within_sessions": 1,\n'), "indented by 2"
    def no_constant(name):
        raise ValueError(f"{name} is not JSON")

    rep = json.loads(out, parse_constant=no_constant)
    paper = rep.pop("paper")
    assert rep["participants"]["ultimate_failure_test"].pop("odds_ratio") is None, "infinite: null"
    assert_golden_json("report.json", rounded(rep))
    assert_golden_json("paper-rows.json", rounded([{k: v for k, v in r.items() if k not in ("where", "quantity", "note",
                                                                                  "paper")} for r in paper]))
    notes = {r["id"]: r["note"] for r in paper}
    assert notes["participants.started"] == (
        '"Out of the 90 total participants to initialize an instance of the experiment, 51 completed the entire '
        'experiment"; the paper does not split the 90 by method.')
    assert notes["table1.learned.steps"] is None
    assert paper[0]["paper"] == {"bibr": {"value": 7}, "joint": {"value": 7}}
    assert (paper[0]["where"], paper[0]["quantity"]) == ("§V, §V-B", "Experiment 1 subjects (each played both methods)")


# --- the text in the other cases -------------------------------------------------------------------------

def test_text_is_as_wide_as_COLUMNS_when_it_is_set(here, capsys, monkeypatch):
    """Not a terminal but COLUMNS=100: rich's width, 100 (160 only when COLUMNS is unset, docs/report.md)."""
    monkeypatch.setenv("COLUMNS", "100")
    out = lines(report(capsys, "--motion", "cells").out).splitlines()
    assert max(len(line) for line in out) == 100
    k = out.index("Fig. 7 — coverage by the demonstrated block(s): tiny, bibr: 30.00 % of 10 allowable cells (2")
    assert out[k + 1] == "complete demonstrations; ## wall, ·· no position visited, ░▒▓█ more demonstrations per position)"


def test_text_says_when_simulated_sessions_are_included(here, capsys):
    """With --include-simulated F (joint, succeeded) is a fifth between session and nothing is left out as
    simulated."""
    out = lines(report(capsys, "--motion", "cells", "--include-simulated").out).splitlines()
    assert out[:3] == [
        "bibr-tui report",
        "Sessions used (cells motion model): 1 within (Experiment 1), 5 between (Experiment 2); simulated sessions "
        "included.",
        "Left out: 3 unreadable, 0 simulated sessions, 1 unfinished session, 0 play sessions, 0 other motion "
        "sessions, 1 practice game, 0 games not finished"]


# Only W (A B C D removed): Table I and the pilot rows of the time table as in TEXT, then the sentence
# for Experiment 2; no practice game left out (it was A's).
# (expected: tests/data/golden/report/text-pilot-only.txt)


def test_text_with_pilot_sessions_only(here, capsys):
    for name in "ABCD":
        (here / "sessions" / f"{name}.json").unlink()
    assert_golden("text-pilot-only.txt", lines(report(capsys, "--motion", "cells").out))


# Without W: "0 within", the sentence for Table I, Fig. 3-7 as in TEXT, the time table without its pilot
# rows, the heat maps as in TEXT.
# (expected: tests/data/golden/report/text-no-pilot.txt)


def test_text_without_pilot_sessions(here, capsys):
    (here / "sessions" / "W.json").unlink()
    assert_golden("text-no-pilot.txt", lines(report(capsys, "--motion", "cells").out))


# Two data dirs (`two_laptops`, tests/report_data.py): laptop-2 holds an identical C, a differing D, a
# corrupt file and G (a copy of C under another id). 10 + 4 files; read: A B C E F W of laptop-1 and G
# (C once; D in conflict, skipped in both): 7. Between sessions A B C G: 4. Unreadable: both D copies,
# laptop-1's three, laptop-2's corrupt.json: 6.
LAPTOPS_HEAD = """\
bibr-tui report
Sessions used (cells motion model): 1 within (Experiment 1), 4 between (Experiment 2); simulated sessions excluded.
Left out: 6 unreadable, 1 simulated session, 1 unfinished session, 0 play sessions, 0 other motion sessions, 1 practice game, 0 games not finished
  unreadable: lab/laptop-1/sessions/D.json: conflict: session D is in 2 data dirs with different content (lab/laptop-1/sessions/D.json,
lab/laptop-2/sessions/D.json); every copy skipped
  unreadable: lab/laptop-2/sessions/D.json: conflict: session D is in 2 data dirs with different content (lab/laptop-1/sessions/D.json,
lab/laptop-2/sessions/D.json); every copy skipped
  unreadable: lab/laptop-1/sessions/broken.json: not valid JSON (Expecting value at line 1)
  unreadable: lab/laptop-1/sessions/dir.json: not a regular file
  unreadable: lab/laptop-1/sessions/old.json: schema_version 0, this bibr-tui reads 1, 2, 3
  unreadable: lab/laptop-2/sessions/corrupt.json: not valid JSON (Expecting property name enclosed in double quotes at line 1)
Data dirs (14 session files, 7 sessions read): lab/laptop-1 (10 files), lab/laptop-2 (4 files)
  duplicate: session C is identical in lab/laptop-1/sessions/C.json, lab/laptop-2/sessions/C.json; counted once, from lab/laptop-1/sessions/C.json
  conflict: session D differs between lab/laptop-1/sessions/D.json, lab/laptop-2/sessions/D.json; every copy skipped (pass only the data dir whose copy is
right)
"""

@pytest.fixture
def two_laptops(hand_made, tmp_path):
    return write_two_laptops(hand_made, tmp_path)


def test_text_names_the_data_dirs_their_duplicates_and_conflicts(two_laptops, capsys, monkeypatch):
    one, _ = two_laptops
    monkeypatch.chdir(one.parent.parent)
    for k in _TERMINAL_ENV:
        monkeypatch.delenv(k, raising=False)
    assert main(["report", "--data-dir", "lab/laptop-1", "--data-dir", "lab/laptop-2", "--motion", "cells"]) == 0
    out = lines(capsys.readouterr().out)
    assert out[:len(LAPTOPS_HEAD)] == LAPTOPS_HEAD
    monkeypatch.setenv("FORCE_COLOR", "1")
    monkeypatch.setenv("TERM", "xterm-256color")
    assert main(["report", "--data-dir", "lab/laptop-1", "--data-dir", "lab/laptop-2", "--motion", "cells"]) == 0
    coloured = capsys.readouterr().out.splitlines()
    assert coloured[12:15] == [  # the duplicate in the default colour, the conflict in yellow (SGR 33)
        "  duplicate: session C is identical in lab/laptop-1/sessions/C.json, lab/laptop-2/sessions/C.json; counted "
        "once, from lab/laptop-1/sessions/C.json",
        "\x1b[33m  conflict: session D differs between lab/laptop-1/sessions/D.json, lab/laptop-2/sessions/D.json; "
        "every copy skipped (pass only the data dir whose copy is \x1b[0m",
        "\x1b[33mright)\x1b[0m"]


def odd_sessions(folder, map_name):
    """Instead of the fixture's sessions: U (bibr, finished) with a game on `map_name`, a map without blocks
    (no geometry), and a second game still in progress; P, a finished play session; Q, an unfinished one."""
    for name in "ABCDWEF":
        (folder / f"{name}.json").unlink()
    tr = report_data
    g = tr.game("g", "bibr", [tr.rnd(1, [0], [tr.demo([(1, 1), (1, 2)])], tr.FAIL)], "rounds_exhausted",
                map_name=map_name)
    g["map_rows"] = ["#####", "#...#", "#####"]
    unfinished = tr.game("g2", "bibr", [tr.rnd(1, [0], [], None)], "in_progress")
    played = tr.game("g", "bibr", [tr.rnd(1, [0], [tr.demo([(1, 1), (1, 2)])], tr.FAIL)], "rounds_exhausted")
    sessions = [tr.session("U", "bibr", [g, unfinished], survey=tr.survey(3)),
                tr.session("P", "bibr", [played], protocol="play"),
                tr.session("Q", "bibr", [tr.game("g", "bibr", [tr.rnd(1, [0], [], None)], "in_progress")],
                           protocol="play", finished=False)]
    for rec in sessions:
        (folder / f"{rec['session_id']}.json").write_text(json.dumps(rec))


# odd_sessions on map `nomap`. Left out: 1 play session (P), 1 unfinished (Q), U's game in progress; Q is
# not counted as started (a play session is not Experiment 2). U: 1 BIBR subject, no success: 0 % +- 0.00
# (round 2); no success pool; its rating 3.00 (n=1, no +-); time: one demonstration of one tick at 0 ms
# (0.00, n=1), no round 2 (no data). Nobody played joint: "no data" and no test ('–'). The heat map draws
# the walls and three unvisited cells.
# The map cannot be rebuilt (it has no blocks), so Fig. 7's captions say its allowable positions are unknown.
# (expected: tests/data/golden/report/text-odd.txt)


def test_text_of_play_sessions_unfinished_games_and_a_map_without_geometry(here, capsys):
    odd_sessions(here / "sessions", "nomap")
    out = lines(report(capsys, "--motion", "cells").out)
    assert "None" not in out
    assert_golden("text-odd.txt", out)
    rep = json.loads(report(capsys, "--motion", "cells", "--format", "json").out)
    assert rep["participants"]["started"] == rep["participants"]["completed"] == {"bibr": 1, "joint": 0}
    # nobody played joint: a percentage of 0 subjects has n 0 and no value
    assert rep["factorial"]["nomap"]["joint"]["first_full_round_success_percent"] == {
        "n": 0, "successes": 0, "mean": None, "sem": None, "half_width": None, "interval": "1.96binomial",
        "wilson_low": None, "wilson_high": None}


# odd_sessions on map `symmetric`, the paper's task: its --paper rows with our (few) figures. Positions: our
# map has no geometry, so the bundled `symmetric` map's 52 cells (docs/report.md). Fig. 3: U 0 of 1 =
# 0.0 +- 0.0 (n 1), joint n 0; the first full round's paper value is "not given": no direction ('–');
# Fig. 4, 5 (nobody succeeded) and the time to round 2 (there is none): n 0 on both sides; Fig. 6: 3.0
# (n 1, no +-); Fig. 7: no coverage (value empty), n = 1 subject. No direction of ours: "no data".
ODD_PAPER_ROWS = """\
positions.per_block.symmetric,§V-A,positions a block can take,symmetric,positions,,,,,,,,,,,,,,72000,52,,,,–,,
fig3.first_full_round.symmetric,Fig. 3a,success after the first full round,symmetric,%,,,,27,0.0,0.0,1,,,24,,,0,,,,,,–,,
fig3.final.symmetric,§V-C-1,success by the last (5th) round,symmetric,%,,77.78,,27,0.0,0.0,1,91.67,,24,,,0,,,,bibr<joint,,no data,,bibr 81.48 (implied by 22 of 27; Fig. 3 caption and §V-C-2 (22 BIBR subjects complete the symmetric game: 22 of 27))
fig4.steps.symmetric,"§V-C-2, Fig. 4",steps of the final successful rollout,symmetric,steps,1.96 SEM,,,22,,,0,,,22,,,0,,,,,,no data,,
fig5.turns.symmetric,"§V-C-2, Fig. 5",turns of the final successful rollout,symmetric,turns,1.96 SEM,,,22,,,0,,,22,,,0,,,,,,no data,,
fig6.difficulty.symmetric,"§V-C-3, Fig. 6","difficulty rating (1-5, 5 hardest)",symmetric,rating,95 % CI,,,27,3.0,,1,,,24,,,0,,,,,,no data,,
fig7.coverage.symmetric,Fig. 7 caption,coverage of the allowable state space by the demonstrations,symmetric,%,,44.93,,27,,,1,48.72,,24,,,0,,,,bibr<joint,,no data,,
time.first_full_round.symmetric,§V-C-2,demonstration time to the first full round,symmetric,s,1.96 SEM,,,,,,0,,,,,,0,,,,bibr>joint,,no data,,
"""


def test_paper_rows_where_we_have_no_figure_say_n_0(here, capsys):
    odd_sessions(here / "sessions", "symmetric")
    out = report(capsys, "--paper", "--format", "csv", "--motion", "cells").out
    rows = [r for r in csv.DictReader(io.StringIO(out)) if r["map"] == "symmetric"]
    first = PAPER_CSV_COLUMNS[:PAPER_CSV_COLUMNS.index("paper_conflicts") + 1]  # the columns before the 2nd part
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=first, lineterminator="\n", extrasaction="ignore")
    w.writerows(rows)
    assert buf.getvalue() == ODD_PAPER_ROWS
    # the added columns: U's 0 of 1 has the Wilson interval 0-79.35 % (1.96² / (1 + 1.96²)), pooled and per
    # participant (one game: the same count), and no test (joint has nobody)
    fig3 = next(r for r in rows if r["id"] == "fig3.first_full_round.symmetric")
    assert (fig3["ours_bibr_low"], round(float(fig3["ours_bibr_high"]), 2)) == ("0.0", 79.35)
    assert (fig3["participant_bibr"], fig3["participant_bibr_n"], fig3["participant_joint_n"]) == ("0.0", "1", "0")
    assert fig3["p_holm"] == fig3["participant_p"] == fig3["mixed_p"] == ""


def test_episode_csv_with_simulated_sessions(here, capsys):
    """--include-simulated: F's one episode (its round-1 rollout: 1/1 steps, 0/0 turns, success, both blocks
    home at (row 1, col 5) and (2, 5)) between D's and W's rows, in the order the files are listed."""
    out = report(capsys, "--format", "csv", "--include-simulated").out
    f = "F,1,1,1,rollout,1,success,cells,cell,,,1,100.0,,,1,1,1,2,5,1,5,2,1,1,0,0,0,0,0,0,true,1.0,20,success,,,,0,0.0\n"
    assert out == golden("episodes.csv").replace("W,1,1,1,", f + "W,1,1,1,", 1)


def test_text_colours(here, capsys, monkeypatch):
    """In a 256-colour terminal (FORCE_COLOR, TERM=xterm-256color): the title bold, unreadable files in
    yellow (SGR 33), the Fig. 7 caption bold, walls grey42 (xterm colour 242), unvisited cells grey50 (244),
    visited cells bold orange1 (214)."""
    monkeypatch.setenv("FORCE_COLOR", "1")
    monkeypatch.setenv("TERM", "xterm-256color")
    out = report(capsys, "--motion", "cells").out.splitlines()
    assert out[0] == "\x1b[1mbibr-tui report\x1b[0m"
    assert out[3] == "\x1b[33m  unreadable: bibr-data/sessions/broken.json: not valid JSON (Expecting value at line 1)\x1b[0m"
    k = out.index("\x1b[1mFig. 7 — coverage by the demonstrated block(s): tiny, bibr: 30.00 % of 10 allowable cells (2 "
                  "complete demonstrations; ## wall, ·· no position visited, ░▒▓█ more\x1b[0m")
    wall, dots = "\x1b[38;5;242m##\x1b[0m", "\x1b[38;5;244m··\x1b[0m"
    assert out[k + 1] == "\x1b[1mdemonstrations per position)\x1b[0m"
    assert out[k + 2:k + 6] == [
        wall * 7,
        wall + "\x1b[1;38;5;214m██\x1b[0m" + "\x1b[1;38;5;214m▓▓\x1b[0m" * 2 + dots * 2 + wall,
        wall + dots * 5 + wall,
        wall * 7]


def test_paper_agrees_for_claims_of_no_significant_difference_and_for_equal_means(data_dir):
    """Six between sessions (cells, the tiny map's rows), each game succeeding in its first full round:
    symmetric: BIBR steps 11 (10/12) and 12 (11/13), turns 1 and 3; joint steps 21 and 22, turns 2 and 4;
    asymmetric: one BIBR and one joint game, both 9 steps, 2 and 4 turns.

    Fig. 4 symmetric (the paper: "no significant difference"): Welch t = (11.5 - 21.5) / sqrt(0.5/2 + 0.5/2)
    = -14.142 with (0.25 + 0.25)^2 / (0.25^2 + 0.25^2) = 2 degrees of freedom, where P(|T| > t) =
    1 - t / sqrt(2 + t^2) = 1 - 14.142 / 14.213 = 0.00496 < 0.05: "n.s.: no". Fig. 5 symmetric: t =
    (2 - 3) / sqrt(2/2 + 2/2) = -0.7071, 2 degrees of freedom, p = 1 - 0.7071 / sqrt(2.5) = 0.5528: "n.s.:
    yes". The abstract's fewer steps on asymmetric: 100 (9 - 9) / 9 = 0 %, "bibr=joint", not the paper's
    BIBR fewer: "no"; fewer turns: 100 (4 - 2) / 4 = 50 %, "bibr<joint" as the paper's: "yes"."""
    tr = report_data
    folder = data_dir / "sessions"
    folder.mkdir(parents=True)
    games = [("bibr", "symmetric", (10, 12), (1, 1)), ("bibr", "symmetric", (11, 13), (3, 3)),
             ("joint", "symmetric", (21, 21), (2, 2)), ("joint", "symmetric", (22, 22), (4, 4)),
             ("bibr", "asymmetric", (9, 9), (2, 2)), ("joint", "asymmetric", (9, 9), (4, 4))]
    for k, (method, map_name, steps, turns) in enumerate(games):
        rounds = ([tr.rnd(1, [0], [], tr.FAIL), tr.rnd(2, [1], [], tr.rollout_ok(steps, turns))] if method == "bibr"
                  else [tr.rnd(1, [0, 1], [], tr.rollout_ok(steps, turns))])
        rec = tr.session(f"S{k}", method, [tr.game("g", method, rounds, "succeeded", map_name=map_name)])
        (folder / f"S{k}.json").write_text(json.dumps(rec))
    rows = {r["id"]: r for r in study_report.report_json(study_report.build_from_dirs([data_dir], motion="cells"))["paper"]}
    got = {k: (rows[k]["agrees"], rows[k]["ours_direction"], rows[k]["p"] and round(rows[k]["p"], 4))
           for k in ("fig4.steps.symmetric", "fig5.turns.symmetric", "abstract.steps_fewer", "abstract.turns_fewer")}
    assert got == {"fig4.steps.symmetric": ("n.s.: no", "bibr<joint", 0.005),
                   "fig5.turns.symmetric": ("n.s.: yes", "bibr<joint", 0.5528),
                   "abstract.steps_fewer": ("no", "bibr=joint", None),
                   "abstract.turns_fewer": ("yes", "bibr<joint", None)}
    assert rows["abstract.steps_fewer"]["ours"]["total"] == {"value": 0.0, "pm": None, "n": None}
    assert rows["abstract.turns_fewer"]["ours"]["total"] == {"value": 50.0, "pm": None, "n": None}


def test_a_record_that_breaks_is_skipped_and_named_by_every_format(here, capsys):
    """In M.json a round lacks its "index" (docs/data-format.md: every round has one): the reader's check
    names where, and the CSV and the figures both skip it, named on stderr; the CSV still has the 20 rows
    of the others, the text lists it under the unreadable files."""
    rec = session("M", "bibr", [game("g", "bibr", [rnd(1, [0], [demo([(1, 1), (1, 2)])], FAIL)], "rounds_exhausted")])
    del rec["games"][0]["rounds"][0]["index"]
    (here / "sessions" / "M.json").write_text(json.dumps(rec))
    skipped = "bibr-tui: skipped bibr-data/sessions/M.json: games[0].rounds[0]: missing 'index'\n"
    out = report(capsys, "--format", "csv")
    assert out.out == golden("episodes.csv") and skipped in out.err
    out = report(capsys, "--motion", "cells")
    assert skipped in out.err
    assert "  unreadable: bibr-data/sessions/M.json: games[0].rounds[0]: missing 'index'\n" in out.out


# The head of the --paper table in a 400-column terminal: nothing is squeezed, so the columns are as wide as
# their longest line but `figure` (where: quantity — map, wrapped at 40 columns); a figure a row, its BIBR and
# joint cells the paper's value and ours, one a line; the last, agrees and our p.
PAPER_WIDE_HEAD = """\
┏━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━━━━━━┓
┃ figure                                   ┃ BIBR                                   ┃ joint                                ┃ agrees; p here  ┃
┡━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━┩
│ §V, §V-B: Experiment 1 subjects (each    │ paper: 7                               │ paper: 7                             │ agrees: –       │
│ played both methods)                     │ here: 1                                │ here: 1                              │ p: –            │
├──────────────────────────────────────────┼────────────────────────────────────────┼──────────────────────────────────────┼─────────────────┤
│ §V: Experiment 2 participants who        │ paper, both: 90                        │                                      │ agrees: –       │
│ started                                  │ here, both: 5                          │                                      │ p: –            │
"""


def test_paper_table_in_a_wide_terminal_is_a_figure_a_row(here, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")
    out = lines(report(capsys, "--paper", "--motion", "cells").out)
    assert PAPER_WIDE_HEAD in out


@pytest.mark.parametrize("args", [(), ("--paper",)], ids=["text", "paper"])
def test_report_reads_at_80_columns(here, capsys, monkeypatch, args):
    """Issue 25: at 80 columns the headers were cut ("symmetr…"). Every line fits 80 columns and nothing
    anywhere is cut short with "…", also a long map name (here `symmetric-large`, the paper's task, so that
    the --paper rows have our figures) and the head of every table."""
    for name in "ABCD":
        f = here / "sessions" / f"{name}.json"
        f.write_text(f.read_text().replace('"map": "tiny"', '"map": "symmetric-large"'))
    monkeypatch.setenv("COLUMNS", "80")
    out = report(capsys, "--motion", "cells", *args).out
    assert "symmetric-large" in out
    too_long = [line for line in out.splitlines() if len(line) > 80]
    assert not too_long
    assert "…" not in out
    heads = [line for line in out.splitlines() if line.startswith("┃")]
    assert heads and all("…" not in h for h in heads)
    if not args:
        assert "┃ figure " in out and "┃ p (Holm)" in out


def test_text_names_the_data_dirs_when_there_are_two(here, capsys):
    """Two data dirs, no session in both: the text still lists them with their files (10 in bibr-data, none
    in a dir that does not exist, which stderr names); 7 sessions read (A-F, W)."""
    assert main(["report", "--data-dir", "bibr-data", "--data-dir", "elsewhere", "--motion", "cells"]) == 0
    out = capsys.readouterr()
    assert "Data dirs (10 session files, 7 sessions read): bibr-data (10 files), elsewhere (0 files)\n" in out.out
    assert "bibr-tui: no data dir elsewhere (nothing read from it)\n" in out.err
