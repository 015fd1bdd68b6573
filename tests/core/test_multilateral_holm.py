"""The report's k = 1 against k = 2 tests (report/multilateral.py) are one Holm family: each keeps its raw
p and gets p_holm, adjusted over both tests of every map compared; checked against Holm's method worked
out by hand from scipy's raw p-values, in the JSON and in the text beside the raw p."""

from __future__ import annotations

import io

import pytest

from bibr_tui.report import multilateral as ml
from bibr_tui.report.tables import p_text

#: per map × group size: (games that succeeded in the sweep, games, demonstrations to the first success)
DATA = {
    ("quad-doorway", 1): (6, 8, [20, 20, 15, 20, 25, 20]),
    ("quad-doorway", 2): (2, 8, [10, 15]),
    ("trio-doorway", 1): (6, 6, [15, 10, 15, 20, 15, 20]),
    ("trio-doorway", 2): (2, 7, [10, 5]),
}


def _game(map_name: str, k: int, success: bool, demos: int | None) -> ml.IbrGame:
    n = 4 if map_name.startswith("quad") else 3
    blocks = {m: tuple(() for _ in range(n)) for m in ml.METRICS}
    return ml.IbrGame(map_name, n, k, "round-robin", -(-n // k), success, success, demos,
                      None if demos is None else 10.0 * demos, demos, blocks, blocks, None, 0, 0, None, ())


def _sums() -> ml.MultilateralSums:
    sums = ml.MultilateralSums()
    for (map_name, k), (wins, games, demos) in DATA.items():
        todo = list(demos)
        sums.add(tuple(_game(map_name, k, i < wins, todo.pop(0) if i < wins and todo else None)
                       for i in range(games)))
    return sums


def _by_hand() -> dict[tuple[str, str], tuple[float, float]]:
    """(map, test) → (raw p, Holm p): the i-th smallest of m raw p's is max over j <= i of
    min(1, (m − j + 1) · p_(j)), written out over the four tests."""
    from scipy.stats import fisher_exact, ttest_ind  # (here: at the top every xdist worker imported scipy.stats)

    raw = {}
    for map_name in ("quad-doorway", "trio-doorway"):
        (w1, n1, d1), (w2, n2, d2) = DATA[(map_name, 1)], DATA[(map_name, 2)]
        raw[(map_name, "sweep")] = fisher_exact([[w1, n1 - w1], [w2, n2 - w2]]).pvalue
        raw[(map_name, "demos")] = ttest_ind(d1, d2, equal_var=False).pvalue
    ranked = sorted(raw, key=raw.get)
    m = len(ranked)
    out, running = {}, 0.0
    for j, key in enumerate(ranked, start=1):
        running = max(running, min(1.0, (m - j + 1) * raw[key]))
        out[key] = (raw[key], running)
    return out


def test_the_k1_against_k2_tests_are_one_holm_family():
    expected = _by_hand()
    section = _sums().result()
    assert [c.map for c in section.comparisons] == ["quad-doorway", "trio-doorway"]
    for c in section.comparisons:
        for name, t in (("sweep", c.sweep_success), ("demos", c.demonstrations_to_success)):
            p, q = expected[(c.map, name)]
            assert t.p == pytest.approx(p, rel=1e-9) and t.p_holm == pytest.approx(q, rel=1e-9)
            assert t.p_holm >= t.p
    json_tests = [t for c in section.to_json()["comparisons"] for t in (c["sweep_success"],
                                                                        c["demonstrations_to_success"])]
    assert all(t["p_holm"] is not None and t["p_holm"] >= t["p"] for t in json_tests)
    # the adjustment did something: four tests, so the smallest p is multiplied by 4
    smallest = min(expected.values())
    assert smallest[1] == pytest.approx(min(1.0, 4 * smallest[0]))


def test_the_text_shows_the_adjusted_p_beside_the_raw_p():
    from rich.console import Console

    buf = io.StringIO()
    section = _sums().result()
    ml.print_multilateral(section, Console(file=buf, width=200, color_system=None))
    text = buf.getvalue()
    for c in section.comparisons:
        sweep, demos = c.sweep_success, c.demonstrations_to_success
        assert (f"{c.map}, one block a round against two: success after the first full sweep Fisher "
                f"{p_text(sweep.p)} (Holm {p_text(sweep.p_holm)}); demonstrations to the first success Welch "
                f"{p_text(demos.p)} (Holm {p_text(demos.p_holm)}).") in text


def test_a_test_without_a_p_stays_out_of_the_family():
    """A map whose k = 2 games never succeeded twice has no Welch p: it is left out, and the family is
    the other three tests."""
    sums = ml.MultilateralSums()
    for (map_name, k), (wins, games, demos) in DATA.items():
        if (map_name, k) == ("quad-doorway", 2):
            wins, demos = 0, []
        todo = list(demos)
        sums.add(tuple(_game(map_name, k, i < wins, todo.pop(0) if i < wins and todo else None)
                       for i in range(games)))
    quad, trio = sums.result().comparisons
    assert quad.demonstrations_to_success.p is None and quad.demonstrations_to_success.p_holm is None
    ps = sorted([quad.sweep_success.p, trio.sweep_success.p, trio.demonstrations_to_success.p])
    holm = sorted([quad.sweep_success.p_holm, trio.sweep_success.p_holm, trio.demonstrations_to_success.p_holm])
    assert holm[0] == pytest.approx(min(1.0, 3 * ps[0]))
