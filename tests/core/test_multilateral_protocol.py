"""The bundled ``multilateral`` protocol (issue 26 item 5) and the checks of games of 3-4 blocks: a protocol's
``ibr`` keys, its ``ibr-kK`` conditions, and the commands' guard (cli/common.check_worlds)."""

from __future__ import annotations

import pytest

from bibr_tui.cli.common import check_worlds
from bibr_tui.errors import ProtocolError, UserError
from bibr_tui.study.protocol import GameSpec, Protocol, load_protocol, parse_protocol
from bibr_tui.world.maps import resolve_map


def test_multilateral_is_between_subjects_k1_against_k2_on_four_blocks_and_k1_on_three():
    p = load_protocol("multilateral")
    assert p.conditions == ("ibr-k1", "ibr-k2") and p.assignment == "random" and p.survey
    practice, trio, quad = p.games
    assert practice.practice and practice.map == "practice" and practice.method == "participant"
    assert (trio.map, trio.method, trio.settings.group_size) == ("trio-doorway", "ibr", 1)
    assert (quad.map, quad.method) == ("quad-doorway", "participant")
    assert resolve_map(trio.map).n_blocks == 3 and resolve_map(quad.map).n_blocks == 4
    factorial = load_protocol("factorial")
    for g in (trio, quad):  # the rounds, demonstrations and options of Experiment 2
        s, f = g.settings, factorial.games[1].settings
        assert (s.demos_per_round, s.max_rounds, s.stop_on_success, s.motion, s.bump_count, s.horizon_rule,
                s.features) == (f.demos_per_round, f.max_rounds, f.stop_on_success, f.motion, f.bump_count,
                                f.horizon_rule, f.features)
    for condition, k in (("ibr-k1", 1), ("ibr-k2", 2)):
        plan = {g.label: g for g in p.plan(11, condition)}
        assert {g.method for g in plan.values()} == {"ibr"}
        assert plan["quad"].settings.group_size == k and plan["trio"].settings.group_size == 1
        assert plan["practice"].settings.group_size == k
    orders = {tuple(g.label for g in p.plan(seed, "ibr-k1")) for seed in range(20)}
    assert orders == {("practice", "trio", "quad"), ("practice", "quad", "trio")}
    check_worlds(p, None)  # ibr games of 3 and 4 blocks pass the commands' guard
    check_worlds(p, "cells")


GAME = '\n[[games]]\nlabel = "g"\nmap = "{map}"\n'


def error(text: str) -> str:
    with pytest.raises(ProtocolError) as info:
        parse_protocol(text, "p.toml")
    return str(info.value)


@pytest.mark.parametrize("text, message", [
    ('name = "x"\nconditions = ["ibr-k3"]\n' + GAME.format(map="trio-doorway"),
     'p.toml:2: conditions must be distinct conditions of bibr, joint, ibr-k1, ibr-k2, or ["within"]'),
    ('name = "x"\nconditions = ["joint", "ibr-k2"]\n' + GAME.format(map="quad-doorway"),
     "p.toml:4: game 'g' on map 'quad-doorway': condition joint: method joint is for maps of 2 blocks, not 4: "
     "teach 3 or 4 blocks with method ibr (group_size 1 or 2)"),
    ('name = "x"\nconditions = ["within"]\n' + GAME.format(map="trio-doorway") + 'method = "ibr"\ngroup_size = 0\n',
     "p.toml:8: group_size must be 1 or 2 (two hands teach at most two blocks at once), not 0"),
    ('name = "x"\nconditions = ["within"]\n[defaults]\ngroup_size = "two"\n' + GAME.format(map="trio-doorway"),
     "p.toml:4: group_size must be a whole number, not 'two'"),
    ('name = "x"\nconditions = ["within"]\n' + GAME.format(map="trio-doorway") + 'method = "bibr"\n',
     "p.toml:7: game 'g' on map 'trio-doorway': method bibr is for maps of 2 blocks, not 3: teach 3 or 4 blocks "
     "with method ibr (group_size 1 or 2)"),
], ids=["unknown-condition", "joint-condition-on-4", "k0", "k-not-int", "bibr-on-3"])
def test_bad_groups_are_refused_at_their_line(text, message):
    assert error(text) == message


def test_ibr_may_teach_two_blocks_and_pairs_need_two_blocks_at_least():
    p = parse_protocol('name = "x"\nconditions = ["ibr-k2", "bibr"]\n' + GAME.format(map="symmetric"), "p.toml")
    assert [g.method for g in p.plan(1, "ibr-k2")] == ["ibr"] and [g.method for g in p.plan(1, "bibr")] == ["bibr"]
    assert p.plan(1, "ibr-k2")[0].settings.group_size == 2


def test_the_guard_refuses_a_two_block_method_on_more_blocks_in_one_line():
    """A protocol built in code (``play``) is not parsed: the commands' guard names the map and the way out."""
    for method, n, map_name in (("bibr", 3, "trio-doorway"), ("joint", 4, "quad-doorway")):
        p = Protocol("play", (GameSpec("g", map_name, method),), conditions=(method,))
        with pytest.raises(UserError) as info:
            check_worlds(p, None)
        assert str(info.value) == (f"game 'g': map {map_name!r} has {n} blocks; {method} is a game of 2 blocks "
                                   "(3 or 4 blocks are taught by groups: play --method ibr, or method = \"ibr\" in a protocol; "
                                   "docs/multilateral.md)")
    both = Protocol("p", (GameSpec("g", "quad-doorway"),), conditions=("bibr", "joint"))
    with pytest.raises(UserError, match="bibr and joint are games of 2 blocks"):
        check_worlds(both, None)
    check_worlds(Protocol("p", (GameSpec("g", "quad-doorway", "ibr"),), conditions=("within",)), None)


def test_simulate_runs_the_multilateral_protocol_and_the_report_reads_it(tmp_path, monkeypatch):
    """``bibr-tui simulate --protocol multilateral`` (cells model, small): both conditions, every game taught by
    groups as its condition says, and the report's multilateral section over them."""
    import json

    from bibr_tui.cli import main
    from bibr_tui.report.build import build_from_dirs

    monkeypatch.setenv("BIBR_TUI_CACHE_DIR", str(tmp_path / "cache"))
    data = tmp_path / "data"
    assert main(["simulate", "--protocol", "multilateral", "--motion", "cells", "--participants", "2", "--seed", "2",
                 "--data-dir", str(data)]) == 0
    recs = [json.loads(p.read_text()) for p in sorted((data / "sessions").glob("*.json"))]
    assert sorted(r["condition"] for r in recs) == ["ibr-k1", "ibr-k2"]
    for r in recs:
        k = int(r["condition"][-1])
        sizes = {g["label"]: (g["method"], g["group_size"], len(g["block_sequence"])) for g in r["games"]}
        assert sizes == {"practice": ("ibr", k, 2), "trio": ("ibr", 1, 3), "quad": ("ibr", k, 4)}
        assert r["schema_version"] == 3
    rep = build_from_dirs([data], include_simulated=True, motion="cells")
    groups = {(g.map, g.group_size): g for g in rep.multilateral.groups}
    assert set(groups) == {("trio-doorway", 1), ("quad-doorway", 1), ("quad-doorway", 2)}
    assert groups[("trio-doorway", 1)].games == 2 and rep.multilateral.sessions == 2
    assert groups[("quad-doorway", 1)].optimum is None and "joint states" in groups[("quad-doorway", 1)].optimum_note
