"""The rules of a protocol file, and the exact messages a researcher reads when a file breaks one.

A protocol is written by hand (docs/protocols.md); when it is wrong the researcher gets one line,
``PATH:LINE: message`` (exit 2 from ``bibr-tui protocols check``). Every expected message below is
written out literally, and every line number is counted by hand in the little file above it. The
values of valid protocols come from docs/protocols.md (the documented keys and their defaults), the
paper (§V-B, §V-C) and ``bibr-tui play --help`` (5 demonstrations, 5 rounds), never from the code.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import bibr_tui
from bibr_tui.cli import main
from bibr_tui.errors import BibrError
from bibr_tui.study.game import GameSettings
from bibr_tui.study.protocol import (
    ConditionError,
    GameSpec,
    ProtocolError,
    ProtocolNotFound,
    bundled_protocol_paths,
    factorial,
    load_protocol,
    parse_protocol,
    pilot,
    play,
)

P = "/study/p.toml"  # the path only shows in the messages (and anchors relative map files)

#: docs/protocols.md: the documented keys, in sorted order as the messages list them
TOP = ("assignment, calibrate_keys, conditions, consent, defaults, description, games, instructions, keys, "
       "language, name, survey")
SETTINGS = ("aggregate_rounds, bibr_first, bump_count, demos_per_round, features, group_order, group_size, "
            "horizon_per_free_cell, horizon_rule, max_rounds, motion, n_estimators, stop_on_success, untrained")
GAME = ("aggregate_rounds, bibr_first, bump_count, demos_per_round, features, group_order, group_size, "
        "horizon_per_free_cell, horizon_rule, label, map, max_rounds, method, motion, n_estimators, order, practice, "
        "stop_on_success, untrained")
SURVEY = "comment, enabled, question"
#: the bundled maps (bibr_tui/maps/*.txt), in the order of their file names ("-" sorts before ".")
MAPS = ("asymmetric-large, asymmetric, pilot-disjoint, pilot-large, pilot-spiral, pilot, practice, "
        "quad-doorway, symmetric-large, symmetric, trio-cells, trio-doorway")

#: docs/protocols.md, [survey]
QUESTION = "How difficult was it to give the demonstrations in the {label} game?"
COMMENT = "Why? (optional)"

GAME_A = '[[games]]\nlabel = "a"\nmap = "pilot"\n'


def error(text: str, path: str = P) -> str:
    with pytest.raises(ProtocolError) as info:
        parse_protocol(text, path)
    return str(info.value)


# --- TOML and the protocol's own keys ------------------------------------------------------------

def test_a_file_that_is_not_toml_is_reported_at_the_line_tomllib_names():
    # line 1: name, line 2: fine, line 3: the broken string
    text = 'name = "x"\ndescription = "d"\nconsent = "unterminated\n'
    assert error(text) == f"{P}:3: not valid TOML: Illegal character '\\n' (at line 3, column 24)"


def test_a_toml_error_without_a_line_is_reported_at_line_1():
    # tomllib says "at end of document", not "at line N": line 1, not 2 (where the value is missing)
    assert error('name = "x"\nconsent = ') == f"{P}:1: not valid TOML: Invalid value (at end of document)"


def test_the_default_path_of_a_protocol_text_is_protocol_in_angle_brackets():
    with pytest.raises(ProtocolError) as info:
        parse_protocol('description = "no name"\n')
    assert str(info.value) == "<protocol>:1: missing key 'name'"
    assert (info.value.path, info.value.line, info.value.detail) == ("<protocol>", 1, "missing key 'name'")


def test_a_protocol_error_is_a_bibr_error_with_path_line_and_message():
    exc = ProtocolError("f.toml", 7, "it is wrong")
    assert isinstance(exc, BibrError) and exc.exit_code == 2
    assert str(exc) == "f.toml:7: it is wrong" and (exc.path, exc.line, exc.detail) == ("f.toml", 7, "it is wrong")


def test_an_unknown_top_level_key_is_named_with_the_known_ones_at_its_line():
    text = 'name = "x"\ndescription = "d"\ncolour = "red"\n' + GAME_A
    assert error(text) == f"{P}:3: unknown key 'colour' in the protocol (known: {TOP})"


def test_an_unknown_top_level_key_in_capitals_is_found_at_its_line():
    # key names may hold capitals: "Colour" on line 2 is found there, not at line 1
    assert error('name = "x"\nColour = "red"\n' + GAME_A) == \
        f"{P}:2: unknown key 'Colour' in the protocol (known: {TOP})"


def test_a_missing_name_is_reported_at_line_1():
    text = 'description = "d"\nassignment = "random"\n' + GAME_A
    assert error(text) == f"{P}:1: missing key 'name'"


@pytest.mark.parametrize("value, shown", [
    ('"Factorial"', "'Factorial'"),     # capitals
    ('"-x"', "'-x'"),                   # must start with a letter or digit
    ('""', "''"),                       # 1-40
    ('"' + "a" * 41 + '"', "'" + "a" * 41 + "'"),
])
def test_a_name_outside_its_alphabet_is_refused_at_its_line(value, shown):
    text = f'description = "d"\nname = {value}\n' + GAME_A
    assert error(text) == f"{P}:2: name {shown} must be 1-40 of a-z 0-9 _ - (starting with a letter or digit)"


def test_a_name_of_40_characters_is_accepted():
    assert parse_protocol(f'name = "{"a" * 38}-1"\n' + GAME_A).name == "a" * 38 + "-1"


def test_a_name_that_is_not_a_string_is_refused_at_its_line():
    assert error('description = "d"\nname = 3\n' + GAME_A) == f"{P}:2: name must be a string, not 3"


@pytest.mark.parametrize("key", ["description", "consent", "instructions"])
def test_texts_must_be_strings(key):
    assert error(f'name = "x"\n{key} = 3\n' + GAME_A) == f"{P}:2: {key} must be a string, not 3"


def test_an_assignment_that_is_not_a_string_is_refused():
    assert error('name = "x"\nassignment = 1\n' + GAME_A) == f"{P}:2: assignment must be a string, not 1"


def test_an_unknown_assignment_names_the_two_known_ones():
    assert error('name = "x"\nassignment = "first-come"\n' + GAME_A) == \
        f"{P}:2: assignment must be one of random, balanced, not 'first-come'"


# --- conditions ----------------------------------------------------------------------------------

CONDITIONS_MSG = 'conditions must be distinct conditions of bibr, joint, ibr-k1, ibr-k2, or ["within"]'


@pytest.mark.parametrize("value", ['[]', '["bibr", "bibr"]', '["bibr", "sideways"]', '["within", "bibr"]',
                                   '["within", "within"]', '["Bibr"]'])
def test_conditions_must_be_distinct_methods_or_within(value):
    assert error(f'name = "x"\ndescription = "d"\nconditions = {value}\n' + GAME_A) == f"{P}:3: {CONDITIONS_MSG}"


def test_conditions_must_be_a_list():
    assert error('name = "x"\nconditions = "bibr"\n' + GAME_A) == f"{P}:2: conditions must be a list, not 'bibr'"


@pytest.mark.parametrize("value, parsed", [('["joint"]', ("joint",)), ('["bibr"]', ("bibr",)),
                                           ('["joint", "bibr"]', ("joint", "bibr"))])
def test_conditions_are_kept_as_written(value, parsed):
    assert parse_protocol(f'name = "x"\nconditions = {value}\n' + GAME_A).conditions == parsed


# --- [defaults] and the settings of a game -------------------------------------------------------

ALL_SETTINGS = """demos_per_round = 3
max_rounds = 7
n_estimators = 20
horizon_per_free_cell = 4
stop_on_success = false
aggregate_rounds = true
motion = "cells"
bibr_first = "right"
untrained = "arbitrary"
"""


def test_a_minimal_protocol_takes_the_documented_defaults():
    """docs/protocols.md: assignment "random", conditions bibr and joint (the paper's two methods, one per
    participant), survey enabled with the documented question and comment, empty texts; a game is played by
    the participant's method, in its place, not practice; settings: 5 demonstrations, at most 5 rounds, stop on
    success (Experiment 2), no aggregation, 10 trees, pixels, BIBR teaches the left block first, an untaught
    block holds, horizon 2 per free cell."""
    p = parse_protocol('name = "x"\n' + GAME_A, P)
    assert (p.name, p.description, p.consent, p.instructions) == ("x", "", "", "")
    assert (p.assignment, p.conditions, p.source) == ("random", ("bibr", "joint"), P)
    assert (p.survey, p.survey_question, p.survey_comment) == (True, QUESTION, COMMENT)
    (g,) = p.games
    assert (g.label, g.map, g.method, g.practice, g.order) == ("a", "pilot", "participant", False, "fixed")
    s = g.settings
    assert (s.demos_per_round, s.max_rounds, s.stop_on_success, s.aggregate_rounds, s.n_estimators) == \
        (5, 5, True, False, 10)
    assert (s.motion, s.bibr_first, s.untrained, s.horizon_per_free_cell) == ("pixels", "left", "hold", 2)


def test_every_key_of_defaults_is_read():
    p = parse_protocol('name = "x"\n[defaults]\n' + ALL_SETTINGS + GAME_A)
    assert p.games[0].settings == GameSettings(demos_per_round=3, max_rounds=7, n_estimators=20,
                                               horizon_per_free_cell=4, stop_on_success=False,
                                               aggregate_rounds=True, motion="cells", bibr_first="right",
                                               untrained="arbitrary")


def test_every_setting_can_be_set_per_game_over_the_defaults():
    """Game 1 sets every key itself; game 2 sets none and keeps [defaults]; game 3 sets one and keeps the rest."""
    text = ('name = "x"\n[defaults]\nmax_rounds = 2\nmotion = "cells"\n'
            '[[games]]\nlabel = "a"\nmap = "pilot"\n' + ALL_SETTINGS +
            '[[games]]\nlabel = "b"\nmap = "pilot"\n'
            '[[games]]\nlabel = "c"\nmap = "pilot"\nmax_rounds = 9\n')
    a, b, c = parse_protocol(text).games
    assert a.settings == GameSettings(demos_per_round=3, max_rounds=7, n_estimators=20, horizon_per_free_cell=4,
                                      stop_on_success=False, aggregate_rounds=True, motion="cells",
                                      bibr_first="right", untrained="arbitrary")
    assert b.settings == GameSettings(max_rounds=2, motion="cells")
    assert c.settings == GameSettings(max_rounds=9, motion="cells")


@pytest.mark.parametrize("key", ["demos_per_round", "max_rounds", "n_estimators", "horizon_per_free_cell"])
@pytest.mark.parametrize("value", [0, 101, -1])
def test_a_count_outside_1_to_100_is_refused_at_its_line(key, value):
    text = f'name = "x"\n[defaults]\nmotion = "pixels"\n{key} = {value}\n' + GAME_A
    assert error(text) == f"{P}:4: {key} must be between 1 and 100, not {value}"


@pytest.mark.parametrize("key", ["demos_per_round", "max_rounds", "n_estimators", "horizon_per_free_cell"])
def test_counts_of_1_and_100_are_accepted(key):
    low = parse_protocol(f'name = "x"\n[defaults]\n{key} = 1\n' + GAME_A).games[0].settings
    high = parse_protocol(f'name = "x"\n[defaults]\n{key} = 100\n' + GAME_A).games[0].settings
    assert (getattr(low, key), getattr(high, key)) == (1, 100)


@pytest.mark.parametrize("value, shown", [('"five"', "'five'"), ("true", "True"), ("2.5", "2.5")])
def test_a_count_must_be_a_whole_number(value, shown):
    # true is not 1 here (Python's bool is an int): the file says true
    text = f'name = "x"\n[defaults]\nn_estimators = 10\nmax_rounds = {value}\n' + GAME_A
    assert error(text) == f"{P}:4: max_rounds must be a whole number, not {shown}"


@pytest.mark.parametrize("key", ["stop_on_success", "aggregate_rounds"])
def test_a_switch_must_be_true_or_false(key):
    text = f'name = "x"\n[defaults]\nn_estimators = 10\n{key} = 1\n' + GAME_A
    assert error(text) == f"{P}:4: {key} must be a true/false, not 1"


@pytest.mark.parametrize("key, value, message", [
    ("motion", '"teleport"', "motion must be one of pixels, cells, not 'teleport'"),
    ("bibr_first", '"middle"', "bibr_first must be one of left, right, random, not 'middle'"),
    ("untrained", '"wander"', "untrained must be one of hold, arbitrary, not 'wander'"),
    ("motion", "1", "motion must be a string, not 1"),
    ("bibr_first", "true", "bibr_first must be a string, not True"),
])
def test_a_choice_must_be_one_of_the_documented_words(key, value, message):
    text = f'name = "x"\n[defaults]\nn_estimators = 10\n{key} = {value}\n' + GAME_A
    assert error(text) == f"{P}:4: {message}"


def test_an_unknown_key_in_defaults_is_named_at_its_line():
    text = 'name = "x"\n[defaults]\nmax_rounds = 2\nrounds = 3\n' + GAME_A
    assert error(text) == f"{P}:4: unknown key 'rounds' in [defaults] (known: {SETTINGS})"


def test_a_game_key_is_not_a_default():
    text = 'name = "x"\n[defaults]\nmax_rounds = 2\nmap = "pilot"\n' + GAME_A
    assert error(text) == f"{P}:4: unknown key 'map' in [defaults] (known: {SETTINGS})"


def test_defaults_must_be_a_table():
    # reported at line 1 (see the report: the line of a top-level `defaults = 3` is not looked up)
    assert error('name = "x"\ndefaults = 3\n' + GAME_A).endswith(": defaults must be a dict, not 3")


def test_a_bad_setting_of_a_game_is_reported_at_its_line_in_that_game():
    text = ('name = "x"\n'            # 1
            '[defaults]\n'            # 2
            'max_rounds = 5\n'        # 3
            '[[games]]\n'             # 4
            'label = "a"\n'           # 5
            'map = "pilot"\n'         # 6
            'max_rounds = 5\n'        # 7
            '[[games]]\n'             # 8
            'label = "b"\n'           # 9
            'map = "pilot"\n'         # 10
            'motion = "cells"\n'      # 11
            'max_rounds = 0\n')       # 12
    assert error(text) == f"{P}:12: max_rounds must be between 1 and 100, not 0"


# --- [[games]] ------------------------------------------------------------------------------------

def test_a_protocol_without_games_is_refused_at_line_1():
    assert error('name = "x"\ndescription = "d"\n') == f"{P}:1: a protocol needs at least one [[games]] table"
    assert error('name = "x"\ndescription = "d"\ngames = []\n') == \
        f"{P}:1: a protocol needs at least one [[games]] table"


def test_games_must_be_a_list_of_tables():
    assert error('name = "x"\ndescription = "d"\ngames = 3\n') == f"{P}:3: games must be a list, not 3"
    assert error('name = "x"\ndescription = "d"\ngames = [1]\n') == f"{P}:3: games must be [[games]] tables"
    text = 'name = "x"\ndescription = "d"\ngames = [{label = "a", map = "pilot"}, "b"]\n'
    assert error(text) == f"{P}:3: games must be [[games]] tables"


def test_games_may_be_written_inline():
    p = parse_protocol('name = "x"\ngames = [{label = "a", map = "pilot"}, {label = "b", map = "practice"}]\n')
    assert [(g.label, g.map) for g in p.games] == [("a", "pilot"), ("b", "practice")]


def test_an_unknown_key_of_a_game_names_the_game_by_its_number_at_its_line():
    text = ('name = "x"\n'        # 1
            + GAME_A +           # 2-4: game 1
            '[[games]]\n'         # 5
            'label = "b"\n'       # 6
            'map = "pilot"\n'     # 7
            'colour = "red"\n')   # 8
    assert error(text) == f"{P}:8: unknown key 'colour' in game 2 (known: {GAME})"


def test_an_unknown_key_in_capitals_of_a_game_is_found_at_its_line():
    text = 'name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\nColour = "red"\n'
    assert error(text) == f"{P}:5: unknown key 'Colour' in game 1 (known: {GAME})"


def test_a_game_without_a_label_is_reported_at_its_table_by_number():
    text = ('name = "x"\n'         # 1
            + GAME_A +            # 2-4
            '[[games]]\n'          # 5
            'map = "pilot"\n')     # 6
    assert error(text) == f"{P}:5: game 2 needs a label"


def test_a_game_table_with_spaces_in_its_brackets_is_found():
    text = 'name = "x"\n' + GAME_A + '[[ games ]]\nmap = "pilot"\n'
    assert error(text) == f"{P}:5: game 2 needs a label"
    text = 'name = "x"\n' + GAME_A + '  [[games]]  # the second\n  map = "pilot"\n'
    assert error(text) == f"{P}:5: game 2 needs a label"


@pytest.mark.parametrize("label", ["bad!", " lead", "", "x" * 41, "é"])
def test_a_label_outside_its_alphabet_is_refused(label):
    text = f'name = "x"\n[[games]]\nmap = "pilot"\nlabel = "{label}"\n'
    assert error(text) == f"{P}:4: label {label!r} must be 1-40 of letters, digits, space _ -"


def test_a_label_may_hold_capitals_spaces_and_40_characters():
    label = "Big Game_1-" + "x" * 29
    assert parse_protocol(f'name = "x"\n[[games]]\nmap = "pilot"\nlabel = "{label}"\n').games[0].label == label


def test_a_label_must_be_a_string():
    assert error('name = "x"\n[[games]]\nmap = "pilot"\nlabel = 3\n') == f"{P}:4: label must be a string, not 3"


def test_a_duplicate_label_is_reported_at_the_second_one():
    text = ('name = "x"\n'         # 1
            '[[games]]\n'          # 2
            'label = "a"\n'        # 3
            'map = "pilot"\n'      # 4
            '[[games]]\n'          # 5
            'label = "b"\n'        # 6
            'map = "pilot"\n'      # 7
            '[[games]]\n'          # 8
            'map = "pilot"\n'      # 9
            'label = "a"\n')       # 10
    assert error(text) == f"{P}:10: duplicate game label 'a'"


def test_a_game_without_a_map_is_named_by_its_label_at_its_table():
    text = 'name = "x"\n' + GAME_A + '[[games]]\nlabel = "b"\n'
    assert error(text) == f"{P}:5: game 'b' needs a map"


def test_a_map_must_be_a_string():
    assert error('name = "x"\n[[games]]\nlabel = "a"\nmap = 7\n') == f"{P}:4: map must be a string, not 7"


def test_a_map_that_is_neither_bundled_nor_a_file_lists_the_bundled_maps(tmp_path):
    (tmp_path / "folder").mkdir()
    for ref in ("no-such-map", "folder", str(tmp_path / "missing.txt"), "Pilot"):
        text = f'name = "x"\n[[games]]\nlabel = "a"\nmap = "{ref}"\n'
        assert error(text, str(tmp_path / "p.toml")) == \
            f"{tmp_path / 'p.toml'}:4: map {ref!r} is neither a bundled map ({MAPS}) nor a file"


MAP = "name: m\n\n#####\n#A.a#\n#B.b#\n#####\n"


def test_a_map_file_is_found_relative_to_the_protocol_file(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "m.txt").write_text(MAP)
    p = parse_protocol('name = "x"\n[[games]]\nlabel = "a"\nmap = "maps/m.txt"\n', str(tmp_path / "p.toml"))
    assert p.games[0].map == str(tmp_path / "maps" / "m.txt")


def test_a_map_file_of_a_protocol_text_without_a_file_is_relative_to_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "m.txt").write_text(MAP)
    monkeypatch.chdir(tmp_path)
    assert parse_protocol('name = "x"\n[[games]]\nlabel = "a"\nmap = "m.txt"\n').games[0].map == "m.txt"
    other = tmp_path / "elsewhere"
    other.mkdir()
    assert error('name = "x"\n[[games]]\nlabel = "a"\nmap = "m.txt"\n', str(other / "p.toml")) == \
        f"{other / 'p.toml'}:4: map 'm.txt' is neither a bundled map ({MAPS}) nor a file"


def test_an_absolute_map_path_is_kept(tmp_path):
    (tmp_path / "m.txt").write_text(MAP)
    p = parse_protocol(f'name = "x"\n[[games]]\nlabel = "a"\nmap = "{tmp_path / "m.txt"}"\n', "/elsewhere/p.toml")
    assert p.games[0].map == str(tmp_path / "m.txt")


def test_a_bundled_map_name_wins_over_a_file_of_that_name(tmp_path):
    (tmp_path / "pilot").write_text(MAP)
    p = parse_protocol('name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\n', str(tmp_path / "p.toml"))
    assert p.games[0].map == "pilot"


def test_method_order_and_practice_are_read():
    text = ('name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\nmethod = "joint"\norder = "shuffle"\n'
            'practice = true\n[[games]]\nlabel = "b"\nmap = "pilot"\nmethod = "bibr"\npractice = false\n'
            '[[games]]\nlabel = "c"\nmap = "pilot"\nmethod = "participant"\norder = "fixed"\n')
    a, b, c = parse_protocol(text).games
    assert (a.method, a.order, a.practice) == ("joint", "shuffle", True)
    assert (b.method, b.order, b.practice) == ("bibr", "fixed", False)
    assert (c.method, c.order, c.practice) == ("participant", "fixed", False)


@pytest.mark.parametrize("key, value, message", [
    ("method", '"sideways"', "method must be one of participant, bibr, joint, ibr, not 'sideways'"),
    ("method", "1", "method must be a string, not 1"),
    ("order", '"random"', "order must be fixed or shuffle, not 'random'"),
    ("order", "1", "order must be a string, not 1"),
    ("practice", '"yes"', "practice must be a true/false, not 'yes'"),
])
def test_method_order_and_practice_must_be_documented_values(key, value, message):
    text = f'name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\n{key} = {value}\n'
    assert error(text) == f"{P}:5: {message}"


WITHIN = 'with conditions = ["within"] every game names its method (bibr, joint or ibr)'


def test_a_within_protocol_needs_the_method_of_every_game():
    head = 'name = "x"\nconditions = ["within"]\n[[games]]\nlabel = "a"\nmap = "pilot"\nmethod = "bibr"\n'
    assert error(head + '[[games]]\nlabel = "b"\nmap = "pilot"\n') == f"{P}:7: {WITHIN}"
    assert error(head + '[[games]]\nlabel = "b"\nmap = "pilot"\nmethod = "participant"\n') == f"{P}:10: {WITHIN}"
    p = parse_protocol(head + '[[games]]\nlabel = "b"\nmap = "pilot"\nmethod = "joint"\n')
    assert p.conditions == ("within",) and [g.method for g in p.games] == ["bibr", "joint"]


def test_a_between_protocol_may_fix_the_method_of_a_game():
    p = parse_protocol('name = "x"\nconditions = ["bibr"]\n[[games]]\nlabel = "a"\nmap = "pilot"\nmethod = "joint"\n')
    assert p.games[0].method == "joint" and p.plan(1, "bibr")[0].method == "joint"


# --- [survey] -------------------------------------------------------------------------------------

def test_the_survey_texts_and_switch_are_read():
    text = 'name = "x"\n' + GAME_A + '[survey]\nenabled = false\nquestion = "Q {label}?"\ncomment = "C"\n'
    p = parse_protocol(text)
    assert (p.survey, p.survey_question, p.survey_comment) == (False, "Q {label}?", "C")


def test_a_survey_table_that_sets_nothing_keeps_the_documented_texts():
    p = parse_protocol('name = "x"\n' + GAME_A + '[survey]\n')
    assert (p.survey, p.survey_question, p.survey_comment) == (True, QUESTION, COMMENT)
    p = parse_protocol('name = "x"\n' + GAME_A + '[survey]\nquestion = "Q"\n')
    assert (p.survey, p.survey_question, p.survey_comment) == (True, "Q", COMMENT)


@pytest.mark.parametrize("key, value, message", [
    ("enabled", '"yes"', "enabled must be a true/false, not 'yes'"),
    ("question", "1", "question must be a string, not 1"),
    ("comment", "false", "comment must be a string, not False"),
    ("colour", '"red"', f"unknown key 'colour' in [survey] (known: {SURVEY})"),
])
def test_a_bad_survey_key_is_reported_at_its_line(key, value, message):
    text = 'name = "x"\n' + GAME_A + f'[survey]\n# line 6\n{key} = {value}\n'
    assert error(text) == f"{P}:7: {message}"


def test_the_survey_must_be_a_table():
    assert error('name = "x"\nsurvey = 3\n' + GAME_A).endswith(": survey must be a dict, not 3")


def test_texts_are_read():
    text = 'name = "x"\ndescription = "D"\nconsent = """\nC\n"""\ninstructions = "I"\n' + GAME_A
    p = parse_protocol(text)
    assert (p.description, p.consent, p.instructions) == ("D", "C\n", "I")


@pytest.mark.parametrize("quote", ['"""', "'''"])
def test_the_lines_of_a_multi_line_text_are_no_tables_or_keys_for_the_error_s_line(quote):
    """A consent text whose lines look like TOML ("[1] …", "instructions = …") is text: a top-level key
    after it is still reported at its own line (read as a table "[1]", the key would be looked for in
    the wrong table and the error put at line 1). Lines: 1 name, 2 consent opens, 3-5 the text (on 4,
    in the basic string, an escaped quote before two quotes: no closing delimiter, so line 5 is still
    text), 6 closes it, 7 the bad key."""
    escaped = '\\"""' if quote == '"""' else "no escapes here"
    text = (f'name = "x"\nconsent = {quote}\n[1] Your data stays on this computer.\n{escaped}\n'
            f'instructions = "I"\n{quote}\ninstructions = 3\n' + GAME_A)
    assert error(text) == f"{P}:7: instructions must be a string, not 3"


def test_a_multi_line_string_in_an_array_is_text_too():
    """The same for a multi-line string that opens on a line of its own inside an array: its "[x]" line
    is no table, and the unknown key after the array is reported at its own line, 6 (keys are checked
    before the array's values)."""
    text = 'name = "x"\nconditions = [\n"""\n[x]\n""", "bibr"]\nsurvy = 3\n' + GAME_A
    assert error(text) == f"{P}:6: unknown key 'survy' in the protocol (known: {TOP})"


def test_balanced_assignment_is_read():
    assert parse_protocol('name = "x"\nassignment = "balanced"\n' + GAME_A).assignment == "balanced"


# --- the checks of `bibr-tui protocols check` ----------------------------------------------------

def test_protocols_check_prints_one_line_per_bad_file_and_exits_2(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text('name = "good"\n' + GAME_A)
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n' + GAME_A + 'order = "random"\n')
    assert main(["protocols", "check", str(good)]) == 0
    assert capsys.readouterr().out == "1 protocol file valid\n"
    assert main(["protocols", "check", str(good), str(good)]) == 0
    assert capsys.readouterr().out == "2 protocol files valid\n"
    assert main(["protocols", "check", str(bad), str(good), str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().out == (
        f"{bad}:5: order must be fixed or shuffle, not 'random'\n"
        f"{tmp_path / 'none.toml'}:1: no bundled protocol or file named {str(tmp_path / 'none.toml')!r} "
        "(bundled: factorial, multilateral, pilot)\n")


def test_a_protocol_file_that_is_not_utf8_is_reported_at_line_1(tmp_path, capsys):
    path = tmp_path / "latin.toml"
    path.write_bytes('name = "x"\ndescription = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ProtocolError) as info:
        load_protocol(str(path))
    assert str(info.value) == f"{path}:1: not UTF-8"
    assert main(["protocols", "check", str(path)]) == 2
    assert capsys.readouterr().out == f"{path}:1: not UTF-8\n"


def test_a_protocol_that_is_neither_bundled_nor_a_file_names_the_bundled_ones(tmp_path):
    with pytest.raises(ProtocolNotFound) as info:
        load_protocol("factorials")
    assert str(info.value) == "no bundled protocol or file named 'factorials' (bundled: factorial, multilateral, pilot)"
    assert isinstance(info.value, BibrError) and info.value.exit_code == 2
    with pytest.raises(ProtocolNotFound) as info:
        load_protocol(str(tmp_path))  # a folder is not a protocol file
    assert str(info.value) == f"no bundled protocol or file named {str(tmp_path)!r} (bundled: factorial, multilateral, pilot)"


def test_a_protocol_file_is_loaded_with_its_path_as_source(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\n' + GAME_A, encoding="utf-8")
    p = load_protocol(str(path))
    assert (p.name, p.source) == ("mine", str(path))


def test_a_protocol_file_holds_utf8_text(tmp_path):
    path = tmp_path / "u.toml"
    path.write_bytes('name = "u"\ndescription = "café ✓"\n[[games]]\nlabel = "a"\nmap = "pilot"\n'.encode())
    assert load_protocol(str(path)).description == "café ✓"


# --- the bundled protocols ------------------------------------------------------------------------

def test_the_bundled_protocols_are_the_toml_files_of_the_package_folder():
    folder = Path(bibr_tui.__file__).resolve().parent / "protocols"
    assert bundled_protocol_paths() == {"factorial": folder / "factorial.toml",
                                        "multilateral": folder / "multilateral.toml", "pilot": folder / "pilot.toml"}
    assert list(bundled_protocol_paths()) == ["factorial", "multilateral", "pilot"]


def test_the_bundled_protocols_load_by_name_with_their_file_as_source():
    folder = Path(bibr_tui.__file__).resolve().parent / "protocols"
    f, p = factorial(), pilot()
    assert (f.name, f.source) == ("factorial", str(folder / "factorial.toml"))
    assert (p.name, p.source) == ("pilot", str(folder / "pilot.toml"))
    assert load_protocol("pilot").source == str(folder / "pilot.toml")


def test_factorial_is_experiment_2_game_by_game():
    """§V-C: a practice round on the symmetric layout (up to 2 rounds: BIBR's gives each hand a turn; not
    analysed), then symmetric and asymmetric in
    random order, one method per participant with equal probability, 5 demonstrations, at most 5 rounds, a game
    complete on a successful rollout, a survey; docs/protocols.md: pixels."""
    p = factorial()
    assert (p.assignment, p.conditions, p.survey) == ("random", ("bibr", "joint"), True)
    assert (p.survey_question, p.survey_comment) == (QUESTION, COMMENT)
    assert [(g.label, g.map, g.method, g.practice, g.order) for g in p.games] == [
        ("practice", "practice", "participant", True, "fixed"),
        ("symmetric", "symmetric", "participant", False, "shuffle"),
        ("asymmetric", "asymmetric", "participant", False, "shuffle"),
    ]
    main_settings = GameSettings(demos_per_round=5, max_rounds=5, stop_on_success=True, motion="pixels",
                                 bump_count="hit")
    assert [g.settings for g in p.games] == [GameSettings(max_rounds=2, bump_count="hit"), main_settings,
                                             main_settings]
    assert p.settings == main_settings
    assert p.consent.startswith("This is a study of how people teach two robot arms by demonstration.")


def test_pilot_is_experiment_1_game_by_game():
    """§V-B: the pilot map with each method, in random order, 6 rounds × 5 demonstrations, no early stop;
    docs/protocols.md: a practice round of one joint round; condition within."""
    p = pilot()
    assert (p.assignment, p.conditions, p.survey) == ("random", ("within",), True)
    assert [(g.label, g.map, g.method, g.practice, g.order) for g in p.games] == [
        ("practice", "practice", "joint", True, "fixed"),
        ("pilot-bibr", "pilot-disjoint", "bibr", False, "shuffle"),
        ("pilot-joint", "pilot-disjoint", "joint", False, "shuffle"),
    ]
    paper = {"bump_count": "hit", "horizon_rule": "longest_demonstration"}  # docs/model.md
    six = GameSettings(demos_per_round=5, max_rounds=6, stop_on_success=False, **paper)
    assert [g.settings for g in p.games] == [GameSettings(max_rounds=1, stop_on_success=True, **paper), six, six]


# --- conditions and playing order ----------------------------------------------------------------

def test_a_forced_condition_must_be_one_of_the_protocol():
    f = factorial()
    assert f.choose_condition(3, forced="joint") == "joint" and f.choose_condition(3, forced="bibr") == "bibr"
    with pytest.raises(ConditionError) as info:
        f.choose_condition(3, forced="within")
    assert str(info.value) == "condition 'within' is not one of bibr, joint for protocol 'factorial'"
    with pytest.raises(ConditionError) as info:
        pilot().choose_condition(3, forced="bibr")
    assert str(info.value) == "condition 'bibr' is not one of within for protocol 'pilot'"


def test_a_single_condition_is_everyones():
    assert {pilot().choose_condition(s) for s in range(20)} == {"within"}
    one = parse_protocol('name = "x"\nconditions = ["joint"]\n' + GAME_A)
    assert {one.choose_condition(s) for s in range(20)} == {"joint"}


def test_two_conditions_are_both_drawn_and_each_seed_always_draws_the_same():
    """§V-C: equal probability per participant, from the session seed: 40 seeds see both methods, and the
    same 40 seeds draw the same methods again (a draw not from the seed would repeat all 40 with
    probability 2^-40)."""
    f = factorial()
    first = [f.choose_condition(s) for s in range(40)]
    assert set(first) == {"bibr", "joint"}
    assert [f.choose_condition(s) for s in range(40)] == first
    swapped = parse_protocol('name = "x"\nconditions = ["joint", "bibr"]\n' + GAME_A)
    assert set(swapped.choose_condition(s) for s in range(40)) == {"bibr", "joint"}


SHUFFLE = 'order = "shuffle"\n'
SIX = "".join(f'[[games]]\nlabel = "g{k}"\nmap = "pilot"\n{SHUFFLE if k % 2 else ""}' for k in range(6))


def test_shuffled_games_swap_among_their_places_and_fixed_games_keep_theirs():
    """Six games, g1 g3 g5 "shuffle", g0 g2 g4 fixed: over 30 seeds the fixed ones stay at places 0, 2, 4,
    places 1, 3, 5 hold g1 g3 g5 in some order, and more than one order occurs."""
    p = parse_protocol('name = "x"\n' + SIX)
    orders = set()
    for seed in range(30):
        labels = [g.label for g in p.plan(seed, "bibr")]
        assert labels[0::2] == ["g0", "g2", "g4"]
        assert sorted(labels[1::2]) == ["g1", "g3", "g5"]
        orders.add(tuple(labels[1::2]))
    assert len(orders) > 1


def test_the_playing_order_is_fixed_by_the_seed_alone():
    """The same seed gives the same order, whatever the condition (a draw not from the seed would repeat
    30 orders of 3 shuffled games with probability 6^-30)."""
    p = parse_protocol('name = "x"\n' + SIX)
    a = [[g.label for g in p.plan(seed, "bibr")] for seed in range(30)]
    assert [[g.label for g in p.plan(seed, "joint")] for seed in range(30)] == a
    assert p.games == parse_protocol('name = "x"\n' + SIX).games, "planning does not reorder the protocol"


def test_a_plan_resolves_the_participants_method_and_keeps_the_rest_of_each_game():
    text = ('name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\npractice = true\nmax_rounds = 1\n'
            '[[games]]\nlabel = "b"\nmap = "practice"\nmethod = "bibr"\n')
    p = parse_protocol(text)
    a, b = p.plan(5, "joint")
    assert a == GameSpec("a", "pilot", "joint", True, GameSettings(max_rounds=1), "fixed")
    assert b == GameSpec("b", "practice", "bibr", False, GameSettings(), "fixed")
    assert [g.method for g in p.plan(5, "bibr")] == ["bibr", "bibr"]


def test_a_plan_for_a_condition_that_is_no_method_names_the_game():
    with pytest.raises(ValueError) as info:
        factorial().plan(1, "within")
    assert str(info.value) == "game 'practice': method 'within' is not one of bibr, joint, ibr"


def test_the_settings_of_a_protocol_are_those_of_its_first_game_that_is_not_practice():
    text = ('name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\npractice = true\nmax_rounds = 1\n'
            '[[games]]\nlabel = "b"\nmap = "pilot"\nmax_rounds = 2\n[[games]]\nlabel = "c"\nmap = "pilot"\n')
    assert parse_protocol(text).settings == GameSettings(max_rounds=2)
    only_practice = parse_protocol('name = "x"\n[[games]]\nlabel = "a"\nmap = "pilot"\npractice = true\n'
                                   'max_rounds = 3\n')
    assert only_practice.settings == GameSettings(max_rounds=3)


# --- bibr-tui play ----------------------------------------------------------------------------------

def test_play_is_one_game_of_5_by_5_that_stops_on_success_without_a_survey():
    """`bibr-tui play --help`: 5 demonstrations per round (as in the paper), at most 5 rounds; README: one game,
    no survey, protocol "play"; the method given is the only condition; bumps per hit, as in the bundled
    protocols (the paper's "when the agents hit the wall", docs/model.md)."""
    p = play("pilot", "joint")
    assert (p.name, p.survey, p.conditions) == ("play", False, ("joint",))
    assert p.games == (GameSpec("pilot", "pilot", "joint", False,
                                GameSettings(demos_per_round=5, max_rounds=5, stop_on_success=True,
                                             bump_count="hit"), "fixed"),)
    assert p.choose_condition(9) == "joint" and p.plan(9, "joint")[0].method == "joint"


def test_play_takes_a_label_counts_and_a_motion_model():
    p = play("/maps/m.txt", "bibr", label="m", demos_per_round=2, max_rounds=3, motion="cells")
    assert p.games == (GameSpec("m", "/maps/m.txt", "bibr", False,
                                GameSettings(demos_per_round=2, max_rounds=3, stop_on_success=True,
                                             motion="cells", bump_count="hit"), "fixed"),)
    assert play("pilot", "bibr", motion=None).games[0].settings.motion == "pixels"


# --- where a message points when the key's own line cannot be found ------------------------------

def test_a_quoted_key_is_reported_at_the_line_of_its_table():
    """A quoted key ("max_rounds" = 0) is valid TOML that the line finder does not read as a key: the
    message points at the key's table, [defaults] on line 3, [[games]] on line 2, [survey] on line 5."""
    text = 'name = "x"\n\n[defaults]\nmotion = "cells"\n"max_rounds" = 0\n' + GAME_A
    assert error(text) == f"{P}:3: max_rounds must be between 1 and 100, not 0"
    assert error('name = "x"\n[[games]]\nlabel = "a"\n\'map\' = "nope"\n') == \
        f"{P}:2: map 'nope' is neither a bundled map ({MAPS}) nor a file"
    text = 'name = "x"\n' + GAME_A + '[survey]\n\n"enabled" = 1\n'
    assert error(text) == f"{P}:5: enabled must be a true/false, not 1"
    text = 'name = "x"\n' + GAME_A + '[survey]\n\n"question" = 1\n"comment" = "c"\n'
    assert error(text) == f"{P}:5: question must be a string, not 1"
    text = 'name = "x"\n' + GAME_A + '[survey]\n\n"comment" = 1\n'
    assert error(text) == f"{P}:5: comment must be a string, not 1"


def test_a_quoted_top_level_key_is_reported_at_line_1():
    assert error('description = "d"\n"name" = "X"\n' + GAME_A) == \
        f"{P}:1: name 'X' must be 1-40 of a-z 0-9 _ - (starting with a letter or digit)"


def test_without_bundled_protocols_the_message_says_none(monkeypatch):
    import bibr_tui.study.protocol as protocol

    monkeypatch.setattr(protocol, "bundled_protocol_paths", lambda: {})
    with pytest.raises(ProtocolNotFound) as info:
        load_protocol("factorial")
    assert str(info.value) == "no bundled protocol or file named 'factorial' (bundled: none)"


@pytest.mark.parametrize("header", ["[defaults.Extra]", "[[defaults.Extra]]"])
def test_the_keys_of_a_sub_table_named_in_capitals_are_not_the_protocols_own(header):
    """The line of a top-level key is looked for among the top-level keys only. Here the bad assignment is a
    quoted key on line 1 (the line finder does not read quoted keys: it falls back to line 1, which is right);
    the `assignment = 1` on line 4 belongs to the sub-table of line 3 and must not be taken for it."""
    text = f'"assignment" = "sometimes"\nname = "x"\n{header}\nassignment = 1\n'
    assert error(text) == f"{P}:1: assignment must be one of random, balanced, not 'sometimes'"


def test_a_protocol_file_is_read_as_utf8_whatever_the_locale(tmp_path, monkeypatch):
    """On a machine whose locale encoding is Latin-1 (simulated: the encoding Python picks when none is given),
    "café" written in UTF-8 still reads as "café", not as "cafÃ©"."""
    import io

    real = io.text_encoding
    monkeypatch.setattr(io, "text_encoding", lambda encoding, stacklevel=2: real(encoding) if encoding else "latin-1")
    path = tmp_path / "u.toml"
    path.write_bytes('name = "u"\ndescription = "café"\n[[games]]\nlabel = "a"\nmap = "pilot"\n'.encode())
    assert load_protocol(str(path)).description == "café"


def test_an_error_of_the_whole_file_or_table_stays_at_its_line_whatever_a_text_holds():
    """The line finder reads lines, not TOML, so a multi-line text may hold lines that look like keys and
    tables (`XXXX = 1`, `[XXXX]`). A missing name or a missing [[games]] is an error of the whole file: line 1;
    a game without a label or a map is an error of its table: the line of its [[games]], here line 2."""
    fake = '"""\nXXXX = 1\n[XXXX]\n"""\n'
    assert error('description = ' + fake + GAME_A) == f"{P}:1: missing key 'name'"
    assert error('name = "x"\ndescription = ' + fake) == f"{P}:1: a protocol needs at least one [[games]] table"
    assert error('name = "x"\n[[games]]\nmap = ' + fake) == f"{P}:2: game 1 needs a label"
    assert error('name = "x"\n[[games]]\nlabel = "a"\nmethod = ' + fake) == f"{P}:2: game 'a' needs a map"


def test_a_top_level_setting_of_the_wrong_type_is_reported_at_its_own_line():
    """`defaults = 3` is the key `defaults` of the top table, on line 2 (it used to be reported at line 1:
    the key was looked up in a table named "defaults", which the file does not have)."""
    text = 'name = "x"\ndefaults = 3\n' + GAME_A
    assert error(text) == f"{P}:2: defaults must be a dict, not 3"
    text = 'name = "x"\nsurvey = "no"\n' + GAME_A
    assert error(text) == f"{P}:2: survey must be a dict, not 'no'"


def test_a_misspelt_table_is_reported_at_its_header():
    """`[survy]` on line 6 is an unknown key of the protocol; the researcher is sent to line 6, not 1."""
    text = 'name = "x"\n' + GAME_A + '\n[survy]\nenabled = false\n'
    assert error(text) == (f"{P}:6: unknown key 'survy' in the protocol (known: {TOP})")


# --- the corpus of bad files (tests/data/bad_protocols), the study's exit, the bundled protocols at a glance ---

BAD = Path(__file__).parents[1] / "data" / "bad_protocols"

EXPECTED = {
    "bad_assignment.toml": "2: assignment must be one of random, balanced, not 'alphabetical'",
    "bad_group_order.toml": "5: group_order must be one of round-robin, random, not 'alphabetical'",
    "bibr_condition_on_three_blocks.toml": "4: game 't' on map 'trio-doorway': condition bibr: method bibr is for "
                                           "maps of 2 blocks, not 3: teach 3 or 4 blocks with method ibr "
                                           "(group_size 1 or 2)",
    "ibr_group_of_three.toml": "8: group_size must be 1 or 2 (two hands teach at most two blocks at once), not 3",
    "joint_on_four_blocks.toml": "7: game 'q' on map 'quad-doorway': method joint is for maps of 2 blocks, not 4: "
                                 "teach 3 or 4 blocks with method ibr (group_size 1 or 2)",
    "bad_method.toml": "5: method must be one of participant, bibr, joint, ibr, not 'sideways'",
    "bad_order.toml": "5: order must be fixed or shuffle, not 'random'",
    "duplicate_label.toml": "6: duplicate game label 'a'",
    "game_without_label.toml": "2: game 1 needs a label",
    "missing_name.toml": "1: missing key 'name'",
    "no_games.toml": "1: a protocol needs at least one [[games]] table",
    "not_toml.toml": "2: not valid TOML: Expected ']]' at the end of an array declaration (at line 2, column 8)",
    "string_number.toml": "3: demos_per_round must be a whole number, not 'five'",
    "unknown_key.toml": "2: unknown key 'colour' in the protocol (known: assignment, calibrate_keys, conditions, "
                        "consent, defaults, description, games, instructions, keys, language, name, survey)",
    "unknown_map.toml": "4: map 'no-such-map' is neither a bundled map (asymmetric-large, asymmetric, pilot-disjoint, pilot-large, "
                         "pilot-spiral, pilot, practice, quad-doorway, symmetric-large, symmetric, trio-cells, "
                         "trio-doorway) nor a file",
    "within_without_methods.toml": "3: with conditions = [\"within\"] every game names its method (bibr, joint or ibr)",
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
    assert practice.practice and practice.map == "practice" and practice.settings.max_rounds == 2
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
    assert {g.method for g in games} == {"bibr", "joint"} and {g.map for g in games} == {"pilot-disjoint"}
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
