"""Power by simulation (bibr_tui/analysis/power.py): against statsmodels' analytic power, and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

from bibr_tui.analysis import power
from bibr_tui.analysis.power_report import PowerRun, prereg_markdown, table_text, write_image
from bibr_tui.cli import main
from bibr_tui.errors import UserError
from bibr_tui.records.store import SessionStore
from bibr_tui.study.headless import NO_NOISE
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.simulate import simulate


def _binary_pool(succ_b: int, succ_j: int, n: int = 100) -> dict[str, np.ndarray]:
    return {"bibr": np.array([1.0] * succ_b + [0.0] * (n - succ_b)),
            "joint": np.array([1.0] * succ_j + [0.0] * (n - succ_j))}


def test_the_z_tests_power_is_statsmodels_normal_approximation_within_2_points():
    # the paper's headline shares (55.6 % vs 29.2 %), rounded to a pool of 100 per method; n where the normal
    # approximation holds (n p(1-p) >= 10 on both sides); 4000 resamples: Monte Carlo SE <= 0.8 points
    ns = [60, 100, 150]
    from statsmodels.stats.power import NormalIndPower  # (in the tests: every xdist worker collects this module)
    from statsmodels.stats.proportion import proportion_effectsize

    curve = power.power_curve(_binary_pool(55, 30), ns, kind="binary", test="z", replications=4000, seed=3)
    h = proportion_effectsize(0.55, 0.30)
    for pt in curve:
        expected = NormalIndPower().power(effect_size=h, nobs1=pt.n, alpha=0.05, ratio=1.0)
        assert pt.power == pytest.approx(expected, abs=0.02), pt
        assert pt.analytic == pytest.approx(expected)


def test_fishers_exact_test_is_the_conservative_one():
    z = power.power_curve(_binary_pool(55, 30), [40], kind="binary", test="z", replications=3000, seed=4)
    f = power.power_curve(_binary_pool(55, 30), [40], kind="binary", test="fisher", replications=3000, seed=4)
    assert f[0].power < z[0].power


def test_welchs_power_by_resampling_is_statsmodels_t_test_power_within_3_points():
    # 4000 resamples: Monte Carlo SE <= 0.8 points, the tolerance about 4 of them
    from statsmodels.stats.power import TTestIndPower

    rng = np.random.default_rng(11)
    pool = {"bibr": rng.normal(0.5, 1.0, 4000), "joint": rng.normal(0.0, 1.0, 4000)}
    d = (pool["bibr"].mean() - pool["joint"].mean()) / np.sqrt((pool["bibr"].var(ddof=1) + pool["joint"].var(ddof=1)) / 2)
    curve = power.power_curve(pool, [30, 60], kind="continuous", replications=4000, seed=5)
    for pt in curve:
        assert pt.power == pytest.approx(TTestIndPower().power(effect_size=d, nobs1=pt.n, alpha=0.05), abs=0.03)
        assert pt.analytic is None


def test_a_participant_without_a_value_is_drawn_and_left_out():
    pool = {"bibr": np.array([1.0, 2.0, np.nan, np.nan]), "joint": np.array([np.nan] * 3 + [1.0])}
    pts = power.power_curve(pool, [2], kind="continuous", replications=50, seed=1)
    assert pts[0].power == 0.0  # never 2 joint values with a spread: no test, not a finding


def test_n_grid_and_unknown_figures():
    assert power.parse_ns("10:150:10") == list(range(10, 151, 10))
    assert power.parse_ns("30,10") == [10, 30]
    for bad in ("10:5:1", "1:10:1", "a", "10:20:0"):
        with pytest.raises(UserError):
            power.parse_ns(bad)
    with pytest.raises(UserError, match="fig3.first_full_round.asymmetric"):
        power.outcome("fig3.nope")
    assert power.outcome("fig4.steps.asymmetric").kind == "continuous"
    with pytest.raises(UserError):
        power.outcome("table1.demonstrations.steps")  # Experiment 1 is within subjects: not this design


def test_bad_input_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["power", "--figure", "nope", "--from-data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--figure 'nope'" in err
    assert main(["power", "--figure", "fig4.steps.asymmetric", "--test", "fisher", "--from-data", str(tmp_path)]) == 2
    assert "not a test of" in capsys.readouterr().err
    # one simulated participant: one method has none
    simulate(load_protocol("factorial"), SessionStore(tmp_path / "d"), participants=1, seed=3, noise=NO_NOISE)
    assert main(["power", "--figure", "fig3.first_full_round.asymmetric", "--from-data", str(tmp_path / "d"),
                 "--include-simulated"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "at least 2 of each" in err


def test_participant_values_one_per_participant_of_the_figures_task(tmp_path):
    simulate(load_protocol("factorial"), SessionStore(tmp_path), participants=4, seed=8, noise=NO_NOISE,
             condition="bibr")
    values = power.participant_values([tmp_path], power.outcome("fig3.final.asymmetric"), include_simulated=True)
    assert len(values["bibr"]) == 4 and len(values["joint"]) == 0
    assert set(values["bibr"].tolist()) <= {0.0, 1.0}
    assert power.participant_values([tmp_path], power.outcome("fig3.final.asymmetric"),
                                    include_simulated=False)["bibr"].size == 0  # people only by default


def _run() -> PowerRun:
    curve = power.power_curve(_binary_pool(56, 29), [20, 60, 100], kind="binary", replications=300, seed=2)
    return PowerRun(power.outcome("fig3.first_full_round.asymmetric"), tuple(curve), "fisher", 0.05, 0.8, 300,
                    0.56, 0.29, (100, 100), "a test pool")


def test_the_preregistration_block_has_the_plan_and_the_papers_completion():
    run = _run()
    n = power.smallest_n(run.curve, 0.8)
    text = prereg_markdown(run)
    for part in ("**Hypothesis.**", "**Primary outcome and test.**", "Fisher's exact test", "**Sample size.**",
                 f"{n} completers per method", "**Stopping rule.**", "**Exclusions.**", "51 of the 90"):
        assert part in text
    assert f"about {-(-2 * n * 90 // 51)} starters" in text
    assert f"80% power: n = {n} per method" in table_text(run)


def test_the_image_is_an_svg_of_the_curve(tmp_path):
    write_image(_run(), tmp_path / "p.svg")
    svg = (tmp_path / "p.svg").read_text()
    assert svg.startswith("<?xml") and "participants per method" in svg
    with pytest.raises(UserError):
        write_image(_run(), tmp_path / "p.gif")


def test_the_papers_headline_needs_about_55_to_60_completers_per_method():
    oc = power.outcome("fig3.first_full_round.asymmetric")
    pool = power.paper_pool(oc)
    assert (pool["bibr"].sum(), pool["bibr"].size, pool["joint"].sum(), pool["joint"].size) == (15, 27, 7, 24)
    curve = power.power_curve(pool, [50, 55, 60, 65, 70], kind="binary", replications=2000, seed=9)
    analytic = {pt.n: pt.analytic for pt in curve}
    assert analytic[50] < 0.8 < analytic[55]  # the normal approximation: 80 % between 50 and 55
    fisher = {pt.n: pt.power for pt in curve}
    assert fisher[50] < 0.8 and fisher[70] > 0.8  # Fisher's exact test, the paper's: near 60
    with pytest.raises(UserError, match="not a share"):
        power.paper_pool(power.outcome("fig4.steps.asymmetric"))


def test_the_terminal_plot_fits_80_columns_with_two_markers_and_the_target_on_its_row():
    pytest.importorskip("plotext")
    from bibr_tui.analysis.power_report import terminal_plot

    lines = terminal_plot(_run()).splitlines()
    assert max(len(line) for line in lines) <= 80
    legend = [line for line in lines if "simulated" in line or "normal approx." in line]
    assert "•• simulated" in legend[0] and "++ normal approx." in legend[1]  # not the same glyph twice
    (target_row,) = [line for line in lines if "─" * 10 in line and line[4] == "├"]
    assert target_row.startswith("0.80")  # 0.8 on the 0.80 tick (it was drawn on a 0.83 row)
    assert "line: 80% power" in lines[0]


def test_the_tables_header_is_wrapped_at_80_columns():
    run = _run()
    long = PowerRun(run.outcome, run.curve, run.test, run.alpha, run.target, run.replications, run.bibr, run.joint,
                    run.pool, "participants resampled from /a/rather/long/path/" + "x" * 60)
    text = table_text(long)
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "x" * 60 in text.replace("\n  ", "")  # wrapped, nothing lost


@pytest.mark.filterwarnings("ignore:Precision loss occurred:RuntimeWarning")  # scipy on rows nearly flat
def test_the_vectorised_welch_decides_every_resampled_study_as_scipy_one_at_a_time():
    """welch_hits against _sample_p (scipy's ttest_ind, one study at a time) on 800 drawn studies of n = 1-8
    a side (100 each): rounded values (ties, samples without spread on one side or both, equal or apart),
    participants without a value (NaN, a side left with fewer than 2), and two alphas. Fails if a flat,
    short or NaN row is decided otherwise (for example a flat pair read by Welch's t, which is NaN there)."""
    rng = np.random.default_rng(2026)
    counts = {0.05: 0, 0.5: 0}
    for n in range(1, 9):
        draws = []
        for k in range(100):
            b, j = rng.normal(rng.normal(), rng.uniform(0.1, 2.0), n), rng.normal(0.0, 1.0, n)
            if k % 4 == 1:
                b, j = np.round(b), np.round(j)
            elif k % 4 == 2:
                b[rng.random(n) < 0.4], j[rng.random(n) < 0.4] = np.nan, np.nan
            elif k % 4 == 3:
                b, j = np.full(n, 1.0), np.where(rng.random(n) < 0.5, 1.0, float(k % 8 == 3) + 1.0)
            draws.append((b, j))
        ps = [power._sample_p(b[~np.isnan(b)], j[~np.isnan(j)], "welch") for b, j in draws]
        for alpha in counts:
            want = [p < alpha for p in ps]
            assert power.welch_hits(draws, alpha).tolist() == want, n
            counts[alpha] += sum(want)
    assert 0 < counts[0.05] < counts[0.5] < 800  # both decisions occur at either alpha
