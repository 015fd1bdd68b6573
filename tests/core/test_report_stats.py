"""The report's statistics for a reviewer (docs/report.md, *Participant level*, *Intervals*, *Holm*), each
against a hand computation or statsmodels / scipy: Wilson intervals, Holm's adjustment, the paired t-test,
the participant means, the mixed model of Table I, and the test of the paper's claim."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from rich.console import Console

from bibr_tui import report
from bibr_tui.report.levels import PersonValues, factorial_result
from bibr_tui.report.stats import binomial, holm, mixed_model, paired_t
from bibr_tui.report.tables import mixed_cell
from report_data import demo, ep, game, rnd, session

Z = 1.959963984540054


def wilson_by_hand(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval: (p + z²/2n ± z √(p(1−p)/n + z²/4n²)) / (1 + z²/n)."""
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / (1 + Z * Z / n)
    return 100 * (centre - half), 100 * (centre + half)


@pytest.mark.parametrize(("k", "n"), [(0, 9), (9, 9), (15, 27), (7, 24), (28, 42), (1, 1)])
def test_wilson_interval_by_hand_and_by_statsmodels(k, n):
    from statsmodels.stats.proportion import proportion_confint

    got = binomial(k, n)
    assert (got.low, got.high) == pytest.approx(wilson_by_hand(k, n), abs=1e-9)
    low, high = proportion_confint(k, n, alpha=0.05, method="wilson")
    assert (got.low, got.high) == pytest.approx((100 * low, 100 * high), abs=1e-9)
    # the paper's Wald ± stays in the JSON; at 0 and 100 % it is 0 wide, the Wilson interval is not
    assert got.half_width == pytest.approx(100 * 1.96 * math.sqrt(k / n * (1 - k / n) / n))
    if k in (0, n):
        assert got.half_width == 0 and got.high - got.low > 20


def test_a_percentage_of_nobody_has_no_interval():
    assert (binomial(0, 0).low, binomial(0, 0).high) == (None, None)


def test_holm_by_hand_and_by_statsmodels():
    from statsmodels.stats.multitest import multipletests

    ps = [0.01, 0.04, 0.03, 0.005, 0.5]
    # sorted 0.005 0.01 0.03 0.04 0.5, times 5 4 3 2 1: 0.025 0.04 0.09 0.08 0.5, then the running maximum
    assert holm(ps) == pytest.approx([0.04, 0.09, 0.09, 0.025, 0.5])
    assert holm(ps) == pytest.approx(list(multipletests(ps, method="holm")[1]))
    # a test without p is not in the family: the others adjust as a family of 2
    assert holm([0.02, None, 0.03]) == [pytest.approx(0.04), None, pytest.approx(0.04)]
    assert holm([0.9, 0.8]) == [1.0, 1.0]


def test_paired_t_is_scipys_ttest_rel():
    from scipy.stats import ttest_rel

    x, y = [3.0, 5.0, 4.0, 8.0], [2.0, 5.5, 1.0, 6.0]
    got = paired_t(x, y)
    ref = ttest_rel(x, y)
    assert got.p == pytest.approx(ref.pvalue) and dict(got.statistics)["t"] == pytest.approx(ref.statistic)
    diffs = [1.0, -0.5, 3.0, 2.0]  # by hand: mean 1.375, sd 1.5478, t = 1.375 / (1.5478 / 2) = 1.7767
    assert dict(got.statistics)["t"] == pytest.approx(np.mean(diffs) / (np.std(diffs, ddof=1) / 2))
    assert paired_t([1.0], [2.0]).p is None
    assert paired_t([1.0, 2.0], [0.0, 1.0]).p is None, "differences without spread: no t"


def _table_1_data(seed=3):
    """7 participants x 2 methods x 30 episodes: BIBR 40 lower, each person's level (SD 15), each person's
    own effect of the method (their game's level, SD 25), each episode's noise (SD 20)."""
    rng = np.random.default_rng(seed)
    values, people, bibr = [], [], []
    for p in range(7):
        person = rng.normal(0, 15)
        for m in (True, False):
            own = rng.normal(0, 25)
            for _ in range(30):
                values.append(200 - 40 * m + person + own + rng.normal(0, 20))
                people.append(f"p{p}")
                bibr.append(m)
    return values, people, bibr


def _fit_by_formula(values, people, bibr, **kw):
    import pandas as pd
    import statsmodels.formula.api as smf

    frame = pd.DataFrame({"y": values, "g": people, "bibr": [float(x) for x in bibr]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return smf.mixedlm("y ~ bibr", frame, groups=frame["g"], **kw).fit(reml=True, method=["nm", "lbfgs"])


def test_mixed_model_is_statsmodels_mixedlm_with_participant_and_game_intercepts():
    """The fixed effect of BIBR as statsmodels' formula interface gives it for y ~ bibr, groups =
    participant, re_formula "1", vc_formula {"game": "0 + C(bibr)"} (REML); its interval and p by t on
    participants − 1 = 6 degrees of freedom from statsmodels' standard error."""
    from scipy.stats import t

    values, people, bibr = _table_1_data()
    got = mixed_model(values, people, bibr)
    assert got.converged and got.participants == 7 and got.n == 420 and got.df == 6
    ref = _fit_by_formula(values, people, bibr, re_formula="1", vc_formula={"game": "0 + C(bibr)"})
    est, se = ref.fe_params["bibr"], ref.bse_fe["bibr"]
    assert got.estimate == pytest.approx(est, rel=1e-6)
    assert got.p == pytest.approx(2 * t.sf(abs(est / se), 6), rel=1e-4)
    assert (got.low, got.high) == pytest.approx((est - t.ppf(0.975, 6) * se, est + t.ppf(0.975, 6) * se), rel=1e-4)
    # the design is balanced (every person both methods, 30 each): the estimate is the difference of the means
    v, m = np.asarray(values), np.asarray(bibr)
    assert got.estimate == pytest.approx(v[m].mean() - v[~m].mean(), rel=1e-6)


def test_the_mixed_model_tests_the_method_on_the_participants_not_on_the_episodes():
    """Balanced, with each person's own effect of the method: the model's test of BIBR is the paired
    t-test of the 7 participants' means (same t, same p). A random intercept alone (the model before)
    treats the 30 episodes of a game as 30 independent observations of the method's effect, and its
    Wald z gives a p orders of magnitude smaller than the 7 people support."""
    from scipy.stats import ttest_rel

    values, people, bibr = _table_1_data()
    got = mixed_model(values, people, bibr)
    v, g, m = np.asarray(values), np.asarray(people), np.asarray(bibr)
    means = {k: [v[(g == p) & (m == k)].mean() for p in sorted(set(people))] for k in (True, False)}
    paired = ttest_rel(means[True], means[False])
    assert got.p == pytest.approx(paired.pvalue, rel=1e-3)
    half = got.high - got.estimate
    assert half == pytest.approx(abs(got.estimate / paired.statistic) * 2.446912, rel=1e-3)  # t(6) 97.5 %
    intercept_only = _fit_by_formula(values, people, bibr).pvalues["bibr"]
    assert intercept_only < paired.pvalue / 100


def test_a_mixed_model_without_a_test_says_so():
    """Two participants whose BIBR − joint is 1 both times: no spread of the method's effect, no t (the
    paired t-test has none either); statsmodels does not converge and the report says so."""
    got = mixed_model([2.0, 1.0, 2.0, 1.0], ["p0", "p0", "p1", "p1"], [True, False, True, False])
    assert not got.converged and got.estimate is None and got.p is None
    assert got.reason == "did not converge" and "statsmodels:" in got.note
    assert mixed_cell(got) == "not fitted (did not converge); the paired t-test stands"
    assert paired_t([2.0, 2.0], [1.0, 1.0]).p is None
    none = mixed_model([1.0, 2.0, 3.0, 5.0], ["a", "a", "b", "c"], [True, False, True, False])
    assert none.note == "fewer than 2 participants with both methods" and none.p is None


def test_mixed_model_not_fitted_says_why_and_the_text_names_the_paired_test():
    one = mixed_model([1.0, 2.0, 3.0], ["a", "a", "a"], [True, False, True])
    assert not one.converged and one.note == "fewer than 2 participants" and one.p is None
    flat = mixed_model([2.0] * 4, ["a", "a", "b", "b"], [True, False, True, False])
    assert not flat.converged and flat.note == "no spread in the values"
    only = mixed_model([1.0, 2.0], ["a", "b"], [True, True])
    assert only.note == "one method only"
    assert mixed_cell(one) == "not fitted (fewer than 2 participants); the paired t-test stands"


def test_participant_means_first_then_the_test():
    """Two BIBR participants, one with 3 games' values (1, 2, 3: mean 2) and one with 10; joint 4 and 6.
    Per participant: BIBR 2 and 10 (mean 6, t-interval 12.706 x 4), joint 4 and 6 (mean 5); Welch on
    {2, 10} vs {4, 6} — not on the five pooled values."""
    from scipy.stats import t as student
    from scipy.stats import ttest_ind

    people = {"bibr": PersonValues(), "joint": PersonValues()}
    for v in (1.0, 2.0, 3.0):
        people["bibr"].add("p1", "steps", v)
    people["bibr"].add("p2", "steps", 10.0)
    people["joint"].add("p3", "steps", 4.0)
    people["joint"].add("p4", "steps", 6.0)
    steps = factorial_result(people)["steps"]
    assert steps.methods["bibr"].n == 2 and steps.methods["bibr"].mean == 6.0
    assert steps.methods["bibr"].half_width == pytest.approx(student.ppf(0.975, 1) * 4.0)
    assert steps.test.p == pytest.approx(ttest_ind([2.0, 10.0], [4.0, 6.0], equal_var=False).pvalue)


def test_a_share_of_one_game_per_participant_is_a_count_with_fisher():
    from scipy.stats import fisher_exact

    people = {"bibr": PersonValues(), "joint": PersonValues()}
    for i, ok in enumerate((1, 1, 0)):
        people["bibr"].add(f"b{i}", "final_success", 100.0 * ok)
    for i, ok in enumerate((0, 0, 1, 0)):
        people["joint"].add(f"j{i}", "final_success", 100.0 * ok)
    fin = factorial_result(people)["final_success"]
    assert (fin.methods["bibr"].successes, fin.methods["bibr"].n) == (2, 3)
    assert fin.methods["bibr"].low == pytest.approx(wilson_by_hand(2, 3)[0])
    assert fin.test.test == "fisher_exact"
    assert fin.test.p == pytest.approx(fisher_exact([[2, 1], [1, 3]]).pvalue)


def _pilot_sessions(folder):
    """Three pilot participants (cells model), 2 rounds of one demonstration per method; the demonstrated
    agents' steps differ by person: W0 BIBR 100 100 / joint 150 150, W1 110 130 / 170 150, W2 90 90 / 100 120."""
    import json

    steps = {"W0": ((100, 100), (150, 150)), "W1": ((110, 130), (170, 150)), "W2": ((90, 90), (100, 120))}
    folder.mkdir(parents=True)
    for sid, per in steps.items():
        games = []
        for method, ss in zip(("bibr", "joint"), per, strict=True):
            rounds = []
            for k, s in enumerate(ss):
                ro = ep("rollout", "success", [[[1, 1], [2, 1]], [[1, 5], [2, 5]]], steps=(9, 9), success=True, rate=1.0)
                agents = [0, 1] if method == "joint" else [k % 2]
                rounds.append(rnd(k + 1, agents, [demo([(1, 1), (1, 2)], steps=(s, s))], ro))
            games.append(game(f"pilot-{method}", method, rounds, "rounds_exhausted"))
        (folder / f"{sid}.json").write_text(json.dumps(session(sid, "within", games, protocol="pilot")))


def test_table_1_per_participant_from_sessions(data_dir):
    """Per participant: BIBR 100, 120, 90 and joint 150, 160, 110 (each the mean of two demonstrations);
    the paired t-test on those three pairs (differences −50, −40, −20); the mixed model over the 12
    demonstrations; Holm within the participant-level family; the pooled test keeps its own p."""
    from scipy.stats import ttest_rel

    _pilot_sessions(data_dir / "sessions")
    rep = report.build_from_dirs([data_dir], motion="cells")
    pf = rep.pilot.participant_level["demonstrations.steps"]
    assert (pf.methods["bibr"].mean, pf.methods["joint"].mean) == (pytest.approx(310 / 3), pytest.approx(420 / 3))
    assert pf.methods["bibr"].n == 3 and pf.methods["bibr"].interval == "t95"
    assert pf.test.test == "paired_t"
    assert pf.test.p == pytest.approx(ttest_rel([100, 120, 90], [150, 160, 110]).pvalue)
    values = [100, 100, 150, 150, 110, 130, 170, 150, 90, 90, 100, 120]
    people = ["w0"] * 4 + ["w1"] * 4 + ["w2"] * 4
    bibr = [True, True, False, False] * 3
    ref = mixed_model(values, people, bibr)
    assert pf.mixed.estimate == pytest.approx(ref.estimate) and pf.mixed.p == pytest.approx(ref.p)
    assert pf.mixed.estimate == pytest.approx(-110 / 3, rel=1e-6), "balanced: the difference of the means"
    # Holm within each family, raw p kept; the mixed models in none
    from bibr_tui.report.family import family_of, report_tests

    fam = [(path, t) for path, t in report_tests(rep) if family_of(path) == "participant" and t.p is not None]
    assert fam and not any(path.endswith("mixed_model") for path, _ in fam)
    adj = holm([t.p for _, t in fam])
    assert [t.p_holm for _, t in fam] == pytest.approx(adj)
    assert pf.mixed.p is not None and pf.mixed.p_holm is None
    pooled = rep.pilot.demonstration_tests["steps"]
    assert pooled.p is not None and pooled.p_holm >= pooled.p
    js = report.report_json(rep)["pilot"]["participant_level"]
    assert js["unit"] == "participant"
    assert js["demonstrations.steps"]["mixed_model"]["bibr_minus_joint"] == pytest.approx(-110 / 3, rel=1e-6)


def test_holm_families_the_claim_alone_the_mixed_models_in_none(tmp_path):
    """The hand-made Experiment 2 sessions on the map `asymmetric` (the claim's task) and the three pilot
    participants: the claim's test (Fig. 3's first full round there) is a family of one (p_holm = p); the
    pooled family is every other pooled test; the participant-level family the paired t-tests and the
    participant-level tests of Fig. 3-7, without Table I's mixed models (each its paired t-test's question:
    p_holm None); the text counts each family."""
    from bibr_tui.report.family import family_of, report_tests
    from report_data import write_hand_made

    write_hand_made(tmp_path / "fac")
    for f in (tmp_path / "fac" / "sessions").glob("[ABCD].json"):
        f.write_text(f.read_text().replace('"map": "tiny"', '"map": "asymmetric"'))
    _pilot_sessions(tmp_path / "pilot" / "sessions")
    rep = report.build_from_dirs([tmp_path / "fac", tmp_path / "pilot"], motion="cells")
    claim = rep.factorial["asymmetric"].tests["first_full_round_success"]
    assert claim.p is not None and claim.p_holm == claim.p
    tested = [(path, t) for path, t in report_tests(rep) if t.p is not None]
    for family in ("pooled", "participant"):
        fam = [t for path, t in tested if family_of(path) == family]
        assert len(fam) >= 2 and [t.p_holm for t in fam] == pytest.approx(holm([t.p for t in fam]))
    pooled = [path for path, _ in tested if family_of(path) == "pooled"]
    assert "factorial.asymmetric.tests.first_full_round_success" not in pooled
    mixed = [(path, t) for path, t in tested if path.endswith(".mixed_model")]
    assert mixed and all(family_of(path) is None and t.p_holm is None for path, t in mixed)
    here = report.report_json(rep)["paper_claim"]["here"]
    assert here == [{"map": "asymmetric", "p": claim.p, "p_holm": claim.p, "bibr": {"successes": 1, "n": 2},
                     "joint": {"successes": 1, "n": 2}}]
    console = Console(record=True, width=80, highlight=False)
    report.print_text(rep, console)
    text = " ".join(console.export_text().split())
    counts = {f: sum(family_of(path) == f for path, _ in tested) for f in ("pooled", "participant", "claim", None)}
    assert (f"the {counts['pooled']} pooled tests, the {counts['participant']} participant-level tests, the paper's "
            f"claim alone (1 test); Table I's {counts[None]} mixed models in none") in text
    assert "p = 1 (the confirmatory test, alone: not adjusted for the report's other tests)." in text


def test_the_papers_claim_at_its_own_counts():
    """15 of 27 vs 7 of 24 (abstract, §V-C-1): Fisher's exact two-sided p = 0.0894 (scipy), shown in the JSON
    and under the text report."""
    from scipy.stats import fisher_exact

    from bibr_tui.report.build import ReportBuilder
    from bibr_tui.report.paper import paper_claim

    claim = paper_claim(ReportBuilder().result())
    assert (claim["paper"]["bibr"], claim["paper"]["joint"]) == ({"successes": 15, "n": 27}, {"successes": 7, "n": 24})
    assert claim["paper"]["p"] == pytest.approx(fisher_exact([[15, 12], [7, 17]]).pvalue)
    assert round(claim["paper"]["p"], 3) == 0.089
    assert claim["here"] == []
    console = Console(record=True, width=80, highlight=False)
    report.print_text(ReportBuilder().result(), console)
    assert "(15 of 27 vs 7 of 24): p = 0.0894." in " ".join(console.export_text().split())


#: the success rates of the learned rollouts of 7 simulated pilot participants (simulate --protocol pilot
#: --participants 7 --seed 7 --model 2), per participant: joint then BIBR, 6 rounds each
NOT_CONVERGING = [
    ([0.5, 0, 0, 0, 0, 0], [0.5, 1, 0.5, 1, 1, 1]), ([0] * 6, [0.5, 1, 1, 0.5, 0.5, 1]),
    ([0, 1, 0, 0, 0, 0.5], [0.5, 1, 0.5, 1, 1, 1]), ([0] * 6, [0, 0.5, 0.5, 1, 1, 0.5]),
    ([0] * 6, [0.5, 1, 1, 1, 0.5, 0.5]), ([0] * 6, [0.5, 1, 1, 1, 1, 1]), ([0, 0, 0, 1, 0, 0], [0.5, 1, 0.5, 1, 1, 1])]


def test_a_fit_on_the_boundary_converges_by_nelder_mead():
    """statsmodels' default optimisers (BFGS, then L-BFGS) fail on these success rates (the participants'
    variance on the boundary, 0); Nelder–Mead, which the report tries first, converges: the balanced
    design's difference of the means, statsmodels' boundary warning kept in the note."""
    values, people, bibr = [], [], []
    for i, (joint, bibr_) in enumerate(NOT_CONVERGING):
        for m, vs in ((False, joint), (True, bibr_)):
            values += [float(v) for v in vs]
            people += [f"p{i}"] * len(vs)
            bibr += [m] * len(vs)
    got = mixed_model(values, people, bibr)
    assert got.converged and got.df == 6 and "boundary" in got.note
    means = [(sum(j) / 6, sum(b_) / 6) for j, b_ in NOT_CONVERGING]
    assert got.estimate == pytest.approx(sum(b_ - j for j, b_ in means) / 7, rel=1e-6)
    import pandas as pd
    import statsmodels.formula.api as smf

    frame = pd.DataFrame({"y": values, "g": people, "bibr": [float(x) for x in bibr]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        default = smf.mixedlm("y ~ bibr", frame, groups=frame["g"]).fit(reml=True)
    assert not default.converged
