from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.study.protocol import ProtocolError, bundled_protocol_paths, load_protocol, parse_protocol

BAD = Path(__file__).parents[1] / "data" / "bad_protocols"

EXPECTED = {
    "bad_assignment.toml": "2: assignment must be one of random, balanced, not 'alphabetical'",
    "bad_method.toml": "5: method must be one of participant, bibr, joint, not 'sideways'",
    "bad_order.toml": "5: order must be fixed or shuffle, not 'random'",
    "duplicate_label.toml": "6: duplicate game label 'a'",
    "game_without_label.toml": "2: game 1 needs a label",
    "missing_name.toml": "1: missing key 'name'",
    "no_games.toml": "1: a protocol needs at least one [[games]] table",
    "not_toml.toml": "2: not valid TOML: Expected ']]' at the end of an array declaration (at line 2, column 8)",
    "string_number.toml": "3: demos_per_round must be a whole number, not 'five'",
    "unknown_key.toml": "2: unknown key 'colour' in the protocol (known: assignment, conditions, consent, defaults, "
                        "description, games, instructions, name, survey)",
    "unknown_map.toml": "4: map 'no-such-map' is neither a bundled map (asymmetric-large, asymmetric, pilot-large, pilot, practice, symmetric-large, symmetric) nor a file",
    "within_without_methods.toml": "3: with conditions = [\"within\"] every game names its method (bibr or joint)",
    "zero_rounds.toml": "3: max_rounds must be between 1 and 100, not 0",
}


def test_the_corpus_is_complete():
    assert sorted(p.name for p in BAD.glob("*.toml")) == sorted(EXPECTED) and len(EXPECTED) >= 8


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_protocol_gives_path_line_message(name, capsys):
    path = BAD / name
    with pytest.raises(ProtocolError) as info:
        load_protocol(str(path))
    assert str(info.value) == f"{path}:{EXPECTED[name]}"
    assert main(["protocols", "check", str(path)]) == 2
    assert capsys.readouterr().out == f"{path}:{EXPECTED[name]}\n"


def test_study_with_a_bad_protocol_exits_2_with_the_line(capsys):
    path = BAD / "bad_method.toml"
    assert main(["study", "--protocol", str(path)]) == 2
    assert capsys.readouterr().err == f"bibr-tui: error: {path}:{EXPECTED['bad_method.toml']}\n"


def test_factorial_is_experiment_2():
    p = load_protocol("factorial")
    assert p.conditions == ("bibr", "joint") and p.assignment == "random" and p.survey
    practice, *games = p.games
    assert practice.practice and practice.map == "practice" and practice.settings.max_rounds == 1
    assert [(g.map, g.order) for g in games] == [("symmetric", "shuffle"), ("asymmetric", "shuffle")]
    assert all(g.settings.demos_per_round == 5 and g.settings.max_rounds == 5 and g.settings.stop_on_success
               for g in games)
    orders = {tuple(g.label for g in p.plan(seed, "joint")) for seed in range(40)}
    assert orders == {("practice", "symmetric", "asymmetric"), ("practice", "asymmetric", "symmetric")}
    assert {p.choose_condition(seed) for seed in range(40)} == {"bibr", "joint"}


def test_pilot_is_experiment_1():
    p = load_protocol("pilot")
    assert p.conditions == ("within",)
    games = [g for g in p.games if not g.practice]
    assert {g.method for g in games} == {"bibr", "joint"} and {g.map for g in games} == {"pilot"}
    assert all(g.settings.max_rounds == 6 and g.settings.demos_per_round == 5 and not g.settings.stop_on_success
               for g in games)


def test_bundled_protocols_are_valid_and_listed(capsys):
    assert set(bundled_protocol_paths()) >= {"factorial", "pilot"}
    assert main(["protocols"]) == 0
    assert "factorial" in capsys.readouterr().out


def test_a_protocol_may_name_a_map_file_relative_to_itself(tmp_path):
    (tmp_path / "m.txt").write_text("name: m\n\n#####\n#A.a#\n#B.b#\n#####\n")
    p = parse_protocol('name = "mine"\n[[games]]\nlabel = "g"\nmap = "m.txt"\nmethod = "joint"\n',
                       str(tmp_path / "p.toml"))
    assert p.games[0].map == str(tmp_path / "m.txt")
