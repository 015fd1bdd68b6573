"""Replications (bibr_tui/analysis/replicate.py) and their verdicts per figure (bibr_tui/analysis/verdicts.py)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from bibr_tui.analysis import verdicts as v
from bibr_tui.analysis.replicate import (
    PLAN_FILE,
    Plan,
    prepare_out_dir,
    replicate,
    replication_dirs,
    replication_seed,
)
from bibr_tui.cli import main
from bibr_tui.errors import UserError
from bibr_tui.study.headless import NO_NOISE
from bibr_tui.study.protocol import load_protocol

# --- the verdicts, on hand-made replication sets ------------------------------------------------------------


def test_a_direction_every_replication_gives_agrees_and_its_opposite_contradicts():
    values = [5.0, 8.0, 12.0, 3.0, 7.0] * 4  # 20 replications, all BIBR above joint
    assert v.verdict(values, [0.01] * 20, sign=+1, no_difference=False) == "agrees"
    assert v.verdict(values, [0.01] * 20, sign=-1, no_difference=False) == "contradicts"


def test_an_interval_that_holds_zero_is_inconclusive():
    values = [-4.0, 2.0, 6.0, 9.0, 11.0] * 4
    assert v.verdict(values, [0.5] * 20, sign=+1, no_difference=False) == "inconclusive"


def test_the_interval_is_numpys_2_5th_to_97_5th_percentile():
    # 19 replications above 0 and one below: the 2.5th percentile interpolates between -10 and 1 at 0.475
    # (rank 0.025 x 19), -10 + 0.475 x 11 = -4.775 < 0: inconclusive although 95 % agree in direction
    values = [-10.0] + [1.0] * 19
    assert v.verdict(values, [0.5] * 20, sign=+1, no_difference=False) == "inconclusive"
    f = v.FigureSamples("x", "w", "q", None, "difference", None, 1.0, ("bibr>joint",), False, values, [0.5] * 20)
    s = v.summarise(f)
    assert s.low == pytest.approx(-4.775) and s.direction_agrees == pytest.approx(0.95)


def test_a_no_significant_difference_claim_is_judged_by_the_share_significant():
    assert v.verdict([1.0] * 10, [0.2] * 8 + [0.01] * 2, sign=None, no_difference=True) == "agrees"  # 20 %
    assert v.verdict([1.0] * 10, [0.01] * 8 + [0.3] * 2, sign=None, no_difference=True) == "contradicts"  # 80 %
    assert v.verdict([1.0] * 10, [0.01] * 5 + [0.3] * 5, sign=None, no_difference=True) == "inconclusive"
    assert v.verdict([], [], sign=None, no_difference=True) == "no data"


def test_the_papers_side_of_a_percent_fewer_row_is_positive_for_bibr_below_joint():
    assert v.paper_sign("percent fewer", "bibr<joint") == 1
    assert v.paper_sign("difference", "bibr<joint") == -1
    assert v.paper_sign("difference", "bibr>joint") == 1


def _row(id_, ours_b, ours_j, p, *, paper=(55.55, 29.17), direction=("bibr>joint",), claim=None, metric="m.x"):
    side = lambda x: {"value": x}  # noqa: E731
    return SimpleNamespace(id=id_, where="Fig. 3b", quantity="success", map="asymmetric", unit="%", metric=metric,
                           paper={"bibr": side(paper[0]), "joint": side(paper[1])},
                           ours={"bibr": side(ours_b), "joint": side(ours_j)}, paper_direction=direction,
                           claim=claim, p=p)


def test_replications_are_kept_as_numbers_and_summarised_per_figure():
    figures: dict = {}
    reps = [(80.0, 50.0, 0.01), (70.0, 60.0, 0.4), (90.0, 40.0, 0.001), (60.0, None, None)]
    for b, j, p in reps:
        v.add_replication(figures, [_row("fig3", b, j, p), _row("count", 26, 25, None, metric="participants.x")])
    assert list(figures) == [("fig3", "asymmetric")]  # counts have no BIBR - joint
    f = figures[("fig3", "asymmetric")]
    assert f.values == [30.0, 10.0, 50.0, None] and f.ps == [0.01, 0.4, 0.001, None]
    s = v.summarise(f)
    assert s.replications == 3 and s.median == 30.0 and s.paper_value == pytest.approx(26.38)
    assert s.direction_agrees == 1.0 and s.significant == pytest.approx(2 / 3) and s.verdict == "agrees"


def test_a_paper_that_prints_two_directions_is_named_inconsistent():
    f = v.FigureSamples("x", "w", "q", None, "difference", None, None, ("bibr<joint", "bibr>joint"), False,
                        [1.0, 2.0], [0.1, 0.1])
    assert v.summarise(f).verdict == "paper inconsistent"


# --- the verdicts as text: a block per figure at 80 columns, the table where it fits ------------------------

def _verdict(id_, where, quantity, map_, kind, paper, med, low, high, agrees, sig, word, direction=("bibr<joint",)):
    return v.FigureVerdict(id=id_, where=where, quantity=quantity, map=map_, kind=kind, unit=None, paper_value=paper,
                           paper_direction=direction, replications=20 if med is not None else 0, median=med,
                           low=low, high=high, direction_agrees=agrees, significant=sig, verdict=word)


VERDICTS = [  # four rows of the 20 replications of 51 of issue 24's validity run (/tmp/b8-val/reps)
    _verdict("table1.demonstrations.steps", "Table I", "demonstrations: time steps", None, "difference", -59.57,
             -128.07, -140.27, -109.49, 1.0, 1.0, "agrees"),
    _verdict("abstract.steps_fewer", "abstract", "BIBR's steps fewer than joint's, of joint's", "asymmetric",
             "percent fewer", 8.63, 1.66, -2.77, 5.12, 0.75, 0.2, "inconclusive"),
    _verdict("fig7.coverage.asymmetric", "§V-C-4, Fig. 7 caption", "coverage of the allowable state space by the "
             "demonstrations", "asymmetric", "difference", -6.43, -3.16, -19.62, 10.8, 0.7, 0.4, "inconclusive"),
    _verdict("fig6.difficulty.symmetric", "§V-C-3, Fig. 6", "difficulty rating (1-5, 5 hardest)", "symmetric",
             "difference", None, None, None, None, None, None, "no data", direction=()),
]
HEADER = {"out": "reps", "replications": 20, "participants": 51, "pilot": 7, "model": 2, "seed": 2026}


def _text(rows, width, header=HEADER):
    import io

    from rich.console import Console

    buf = io.StringIO()
    v.print_text(rows, header, Console(file=buf, width=width, highlight=False))
    return buf.getvalue()


# At 80 columns the nine-column table wrapped inside words and numbers ("-128.0" / "7"; docs/report.md
# until 2026-12-21). Now a block per figure: the figure as `--paper` names it, then the paper's BIBR − joint,
# the median and the 95 % interval on one line, the shares and the verdict on the next; "–" for a figure
# missing. The heading of a long figure wraps at a space; no line is longer than 80.
AT_80 = """\
20 replications in reps: 51 participants and 7 pilot subjects each, model 2, 
seed 2026 (BIBR − joint per replication; docs/report.md)
Table I: demonstrations: time steps
  paper -59.57   median -128.07   95 % interval -140.27 … -109.49
  direction agrees 100 %   p < 0.05 100 %   verdict: agrees
abstract: BIBR's steps fewer than joint's, of joint's (% fewer) — asymmetric
  paper 8.63   median 1.66   95 % interval -2.77 … 5.12
  direction agrees 75 %   p < 0.05 20 %   verdict: inconclusive
§V-C-4, Fig. 7 caption: coverage of the allowable state space by the 
demonstrations — asymmetric
  paper -6.43   median -3.16   95 % interval -19.62 … 10.80
  direction agrees 70 %   p < 0.05 40 %   verdict: inconclusive
§V-C-3, Fig. 6: difficulty rating (1-5, 5 hardest) — symmetric
  paper –   median –   95 % interval –
  direction agrees –   p < 0.05 –   verdict: no data
"""


def test_replications_text_at_80_columns_is_a_block_per_figure():
    assert _text(VERDICTS, 80) == AT_80


def test_a_narrow_block_puts_each_number_on_a_line_of_its_own_rather_than_split_it():
    out = _text(VERDICTS[:1], 40).splitlines()
    assert out[-4:] == ["  paper -59.57   median -128.07", "  95 % interval -140.27 … -109.49",
                        "  direction agrees 100 %", "  p < 0.05 100 %   verdict: agrees"]


# The table where it fits (v.table_fits): its seven columns of numbers, maps and verdicts whole, 3 more
# each (padding, border): map 10, paper 6 ("-59.57"), median 7 ("-128.07"), interval 17, "direction agrees"
# 16, "p < 0.05" 8, verdict 12 ("inconclusive"): 76 + 21 = 97; `where` its widest cell, 22 ("§V-C-4, Fig. 7
# caption") + 3 = 25 (under TEXT_MIN 28 + 3); `quantity` 28 + 3 = 31 (its widest is 54 with "(% fewer)");
# the last border 1: 154 columns.
AT_154 = """\
┏━━━━━━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━┳━━━━━━━━┳━━━━━━━━━┳━━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━━━━━━━━━┳━━━━━━━━━━┳━━━━━━━━━━━━━━┓
┃ where                  ┃ quantity                     ┃ map        ┃ paper  ┃ median  ┃ 95 % interval     ┃ direction agrees ┃ p < 0.05 ┃ verdict      ┃
┡━━━━━━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━╇━━━━━━━━╇━━━━━━━━━╇━━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━━╇━━━━━━━━━━╇━━━━━━━━━━━━━━┩
│ Table I                │ demonstrations: time steps   │            │ -59.57 │ -128.07 │ -140.27 … -109.49 │ 100 %            │ 100 %    │ agrees       │
│ abstract               │ BIBR's steps fewer than      │ asymmetric │ 8.63   │ 1.66    │ -2.77 … 5.12      │ 75 %             │ 20 %     │ inconclusive │
│                        │ joint's, of joint's (%       │            │        │         │                   │                  │          │              │
│                        │ fewer)                       │            │        │         │                   │                  │          │              │
│ §V-C-4, Fig. 7 caption │ coverage of the allowable    │ asymmetric │ -6.43  │ -3.16   │ -19.62 … 10.80    │ 70 %             │ 40 %     │ inconclusive │
│                        │ state space by the           │            │        │         │                   │                  │          │              │
│                        │ demonstrations               │            │        │         │                   │                  │          │              │
│ §V-C-3, Fig. 6         │ difficulty rating (1-5, 5    │ symmetric  │        │         │                   │                  │          │ no data      │
│                        │ hardest)                     │            │        │         │                   │                  │          │              │
└────────────────────────┴──────────────────────────────┴────────────┴────────┴─────────┴───────────────────┴──────────────────┴──────────┴──────────────┘
"""


def test_replications_text_is_the_table_from_the_width_where_its_numbers_fit_whole():
    assert [w for w in range(80, 200) if v.table_fits(VERDICTS, w)][0] == 154
    assert _text(VERDICTS, 154).split("\n", 1)[1] == AT_154
    assert "┏" not in _text(VERDICTS, 153) and "  paper -59.57" in _text(VERDICTS, 153)


def test_replications_text_prints_names_from_files_literally():
    row = _verdict("fig3", "Fig. 3b", "success", "[bold]m\x1b[2J", "difference", 26.38, 20.0, 1.0, 30.0, 1.0, 0.5,
                   "agrees", direction=("bibr>joint",))
    header = {**HEADER, "out": "[red]reps"}
    for width in (80, 200):
        out = _text([row], width, header)
        assert "[bold]m" in out and "[red]reps" in out and "\x1b" not in out


# --- the out dir and the seeds ------------------------------------------------------------------------------


def test_replication_seeds_are_sha256_of_the_seed_the_purpose_and_the_number():
    digest = hashlib.sha256(b"2026:replication:3").digest()[:4]
    assert replication_seed(2026, 3) == int.from_bytes(digest, "big") & 0x7FFF_FFFF
    assert len({replication_seed(2026, r) for r in range(1, 200)}) == 199


def _plan(r=2, n=1, **kw):
    return Plan(replications=r, participants=n, protocol="factorial", pilot=0, seed=7, model=1, **kw)


def test_an_out_dir_with_other_files_or_another_plan_is_refused(tmp_path):
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(UserError, match="holds other files"):
        prepare_out_dir(tmp_path / "other", _plan().to_json())
    prepare_out_dir(tmp_path / "out", _plan().to_json())
    with pytest.raises(UserError, match="another plan .*participants"):
        prepare_out_dir(tmp_path / "out", _plan(n=3).to_json())
    prepare_out_dir(tmp_path / "out", _plan(r=5).to_json())  # more replications of the same plan: grown
    assert json.loads((tmp_path / "out" / PLAN_FILE).read_text())["replications"] == 5
    (tmp_path / "out" / "stray.csv").write_text("x")
    with pytest.raises(UserError, match="not ours"):
        prepare_out_dir(tmp_path / "out", _plan().to_json())


def test_replicate_skips_complete_replications_and_redoes_an_interrupted_one(tmp_path):
    out, proto = tmp_path / "out", load_protocol("factorial")
    first = replicate(out, _plan(), proto, None, NO_NOISE)
    assert [r.skipped for r in first] == [False, False]
    assert [d.name for d in replication_dirs(out)] == ["rep-001", "rep-002"]
    kept = out / "rep-001" / "sessions" / first[0].sessions[0]
    before = kept.stat().st_mtime_ns
    (out / "rep-002.complete").unlink()  # rep-002 as if the run had been killed before its marker
    again = replicate(out, _plan(), proto, None, NO_NOISE)
    assert [r.skipped for r in again] == [True, False] and kept.stat().st_mtime_ns == before
    assert again[1].sessions == first[1].sessions  # the same participant, simulated again
    assert first[1].sessions[0].startswith(f"sim-factorial-{replication_seed(7, 2)}-")


def test_two_jobs_replicate_the_same_sessions_as_one_and_leave_no_process(tmp_path):
    """replicate's workers are simulate's (forks of one forkserver, imports frozen: participant_map); the
    sessions are those of one process, timestamps aside, and neither the server nor a worker is left."""
    from builders import child_pids, strip_times

    proto = load_protocol("factorial")
    before = child_pids()
    one = replicate(tmp_path / "one", _plan(), proto, None, NO_NOISE, jobs=1)
    two = replicate(tmp_path / "two", _plan(), proto, None, NO_NOISE, jobs=2)
    assert child_pids() <= before
    assert [r.sessions for r in one] == [r.sessions for r in two]
    for r in one:
        for name in r.sessions:
            a, b = (json.loads((tmp_path / d / r.name / "sessions" / name).read_text()) for d in ("one", "two"))
            assert strip_times(a) == strip_times(b), name


def test_report_paper_replications_reads_an_out_dir(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    replicate(out, _plan(r=2, n=2), load_protocol("factorial"), None, NO_NOISE)
    assert main(["report", "--paper", "--replications", str(out), "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ",".join(v.CSV_COLUMNS)
    fig3b = next(line for line in lines if line.startswith("fig3.first_full_round.asymmetric,"))
    assert fig3b.endswith(("agrees", "inconclusive", "contradicts", "no data"))
    figures = len(lines) - 1
    monkeypatch.setenv("COLUMNS", "80")  # a terminal of 80 columns: a block per figure, every line within 80
    assert main(["report", "--paper", "--replications", str(out)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in text) <= 80 and "┃" not in "".join(text)
    assert sum(line.startswith("  direction agrees ") for line in text) == figures
    monkeypatch.delenv("COLUMNS")  # piped: 160 columns, the table (one ┃ heading line, every figure a row)
    assert main(["report", "--paper", "--replications", str(out)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in text) == 160 and sum(line.startswith("┃ where") for line in text) == 1


def test_report_replications_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["report", "--replications", str(tmp_path / "none"), "--paper"]) == 2
    assert "no such directory" in capsys.readouterr().err
    assert main(["report", "--replications", str(tmp_path)]) == 2
    assert "with --paper" in capsys.readouterr().err
    assert main(["report", "--replications", str(tmp_path), "--paper"]) == 2
    assert "not an out dir" in capsys.readouterr().err


def test_replicate_into_a_dir_of_other_files_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "data.csv").write_text("x")
    assert main(["replicate", "--replications", "2", "--participants", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds other files" in err
    assert main(["replicate", "--replications", "2", "--participants", "1", "--model", "1", "--params", "p.toml",
                 "--out", str(tmp_path / "new")]) == 2
    assert "--model 2" in capsys.readouterr().err and not (tmp_path / "new").exists()


@pytest.mark.slow
def test_a_replicate_killed_mid_way_resumes_skipping_the_complete_replication(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bibr_tui", "replicate", "--replications", "2", "--participants", "3", "--pilot",
           "0", "--model", "1", "--seed", "5", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 240
    while not (out / "rep-001.complete").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # mid-way through rep-002 (its first participant under way)
    proc.wait()
    assert (out / "rep-001.complete").exists() and not (out / "rep-002.complete").exists()
    kept = sorted((out / "rep-001" / "sessions").iterdir())
    stamps = [p.stat().st_mtime_ns for p in kept]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "(1 complete before, skipped)" in done.stdout
    assert [p.stat().st_mtime_ns for p in kept] == stamps
    record = json.loads((out / "rep-002.complete").read_text())
    assert len(record["sessions"]) == 3 and sorted(p.name for p in (out / "rep-002" / "sessions").glob("*.json")) \
        == record["sessions"]


def test_a_difference_the_paper_states_only_in_words_keeps_the_papers_direction():
    # the time to the first full round: the paper says BIBR takes longer (no numbers), ours has both sides
    row = _row("time", 50.0, 40.0, 0.01, direction=("bibr>joint",))
    row.paper = {}
    figures: dict = {}
    for _ in range(3):
        v.add_replication(figures, [row])
    s = v.summarise(figures[("time", "asymmetric")])
    assert s.kind == "difference" and s.paper_value is None and s.verdict == "agrees"
