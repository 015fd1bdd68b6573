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


def test_report_paper_replications_reads_an_out_dir(tmp_path, capsys):
    out = tmp_path / "out"
    replicate(out, _plan(r=2, n=2), load_protocol("factorial"), None, NO_NOISE)
    assert main(["report", "--paper", "--replications", str(out), "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ",".join(v.CSV_COLUMNS)
    fig3b = next(line for line in lines if line.startswith("fig3.first_full_round.asymmetric,"))
    assert fig3b.endswith(("agrees", "inconclusive", "contradicts", "no data"))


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
