from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.world import maps

BAD = Path(__file__).parent / "data" / "bad_maps"

# Each malformed map and exactly the lines `bibr-tui maps check` must print for it.
EXPECTED = {
    "bad_name.txt": ["1:1: map name 'Bad Name!' must be 1-40 of a-z 0-9 _ - (starting with a letter or digit)"],
    "blank_line_in_grid.txt": ["5:1: blank line inside the grid"],
    "blocked_by_other_start.txt": ["5:4: goal 'a' of agent 0 (left) is unreachable while agent 1 (right) stands on its start"],
    "duplicate_goal.txt": ["4:5: duplicate goal 'a' of agent 0 (left) (first at 4:3)"],
    "duplicate_start.txt": ["4:3: duplicate start 'A' of agent 0 (left) (first at 4:2)"],
    "empty.txt": ["1:1: empty file"],
    "goal_unreachable.txt": ["4:6: goal 'a' of agent 0 (left) is unreachable from its start"],
    "missing_agent1.txt": ["3:1: missing start 'B' of agent 1 (right)", "3:1: missing goal 'b' of agent 1 (right)"],
    "no_blank_after_header.txt": ["2:1: expected a blank line between the header and the grid"],
    "no_grid.txt": ["2:1: no grid after the header"],
    "no_header.txt": ["1:1: missing header: the file must start with 'name: NAME', then a blank line, then the grid"],
    "not_utf8.txt": ["5:5: not UTF-8 (byte 0xff)"],
    "ragged.txt": ["5:5: ragged row: 4 cells, the first row has 5"],
    "tab.txt": ["4:6: ragged row: 6 cells, the first row has 5", "4:3: unknown character U+0009 (use # . A B a b)"],
    "too_small.txt": [
        "3:1: grid is 2 rows x 2 columns; allowed 3-32 rows and 3-64 columns",
        "3:1: missing goal 'a' of agent 0 (left)",
        "3:1: missing start 'B' of agent 1 (right)",
        "3:1: missing goal 'b' of agent 1 (right)",
    ],
    "too_wide.txt": ["3:1: grid is 4 rows x 70 columns; allowed 3-32 rows and 3-64 columns"],
    "unknown_char.txt": ["5:3: unknown character '+' (use # . A B a b)"],
    "unknown_header.txt": ["2:1: unknown header key 'colour' (known: name, description)"],
}


def test_the_corpus_is_complete():
    assert sorted(p.name for p in BAD.glob("*.txt")) == sorted(EXPECTED)
    assert len(EXPECTED) >= 15


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_map_gives_exact_path_line_col(name):
    path = BAD / name
    got = [str(p) for p in maps.check_file(path)]
    assert got == [f"{path}:{line}" for line in EXPECTED[name]]


def test_bundled_maps_are_the_four_of_the_paper_and_valid():
    bundled = maps.bundled_map_paths()
    assert set(bundled) >= {"pilot", "practice", "symmetric", "asymmetric"}
    for name, path in bundled.items():
        m = maps.load_map(path)
        assert m.name == name, "a bundled map's header name is its file name"


@pytest.mark.parametrize("name", ["pilot", "practice", "symmetric", "asymmetric"])
def test_bundled_map_shows_whole_in_80x24(name):
    m = maps.resolve_map(name)
    # two columns per cell; the play screen keeps 6 lines for header, HUD and footer
    assert 2 * m.width <= 80 and m.height <= 24 - 6


def test_symmetric_map_is_a_mirror_image():
    m = maps.resolve_map("symmetric")
    swap = str.maketrans("ABab", "BAba")
    mirrored = tuple(row[::-1].translate(swap) for row in m.rows)
    assert mirrored == m.rows


def test_asymmetric_paths_differ_markedly():
    m = maps.resolve_map("asymmetric")
    d = [m.distances_to(m.goals[i])[m.starts[i]] for i in (0, 1)]
    assert d[1] >= 1.5 * d[0]


@pytest.mark.parametrize("name", ["symmetric", "asymmetric"])
def test_doorway_maps_have_one_cell_between_the_rooms(name):
    m = maps.resolve_map(name)
    mid = m.width // 2
    doors = [r for r in range(m.height) if (r, mid) in m.free]
    assert len(doors) == 1
    # both agents must cross it: each starts on the other side of the wall from its goal
    for i in (0, 1):
        assert (m.starts[i][1] < mid) != (m.goals[i][1] < mid)


def test_pilot_mazes_are_disjoint():
    m = maps.resolve_map("pilot")
    reach0 = m.distances_to(m.starts[0])
    assert m.starts[1] not in reach0 and m.goals[1] not in reach0


def test_the_layout_hash_ignores_the_header():
    assert maps.resolve_map("practice").sha256 == maps.resolve_map("symmetric").sha256
    assert maps.resolve_map("pilot").sha256 != maps.resolve_map("symmetric").sha256


def test_crlf_and_bom_are_accepted_and_hash_the_same():
    text = "name: x\n\n#####\n#A.a#\n#B.b#\n#####\n"
    a = maps.parse_map(text.encode())
    b = maps.parse_map(("\ufeff" + text.replace("\n", "\r\n")).encode())
    assert a.rows == b.rows and a.sha256 == b.sha256


def test_oversized_file_is_refused_before_reading(tmp_path):
    p = tmp_path / "big.txt"
    p.write_bytes(b"#" * (maps.MAX_FILE_BYTES + 1))
    assert [str(x) for x in maps.check_file(p)] == [f"{p}:1:1: file is {maps.MAX_FILE_BYTES + 1} bytes; a map is at most {maps.MAX_FILE_BYTES}"]


def test_directory_is_named(tmp_path):
    assert [x.message for x in maps.check_file(tmp_path)] == ["is a directory, not a map file"]


def test_resolve_unknown_name_lists_the_bundled_maps():
    with pytest.raises(FileNotFoundError, match="bundled: asymmetric"):
        maps.resolve_map("nope")


@pytest.mark.parametrize("motion", ["pixels", "cells"])
@pytest.mark.parametrize("name, conflict", [("symmetric", True), ("practice", True), ("asymmetric", True),
                                            ("pilot", False)])
def test_the_paper_s_maps_need_coordination_but_for_the_pilot(name, conflict, motion):
    """§I: "Crossing this doorway requires coordination between the two agents"; Fig. 2's pilot mazes are
    disjoint. Each block's shortest plan, followed together from the first tick, blocks or collides."""
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import plans_conflict, shortest_plan

    w = make_world(maps.resolve_map(name), motion)
    plans = (shortest_plan(w, 0), shortest_plan(w, 1))
    assert plans_conflict(w, plans) is conflict
    # and the plans are what they claim: they bring each block home alone
    for p in plans:
        pos = w.starts[p.agent]
        for a in p.headings:
            nxt = w.moved(pos, a)
            assert w.fits(nxt)
            pos = nxt
        assert w.done(p.agent, pos)


def test_the_paper_s_maps_are_8_by_10_and_their_motions_differ_as_described():
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import shortest_plan

    for name in ("symmetric", "asymmetric", "pilot", "practice"):
        m = maps.resolve_map(name)
        assert (m.height, m.width) == (8, 10)
    sym = make_world(maps.resolve_map("symmetric"), "pixels")
    a, b = shortest_plan(sym, 0), shortest_plan(sym, 1)
    mirror = {"left": "right", "right": "left", "up": "up", "down": "down"}
    assert b.headings == tuple(mirror[h] for h in a.headings), "symmetric: the same actions up to reflection"
    asym = make_world(maps.resolve_map("asymmetric"), "pixels")
    a, b = shortest_plan(asym, 0), shortest_plan(asym, 1)
    assert a.turns == 0 and b.turns >= 5 and b.ticks > 1.5 * a.ticks, "asymmetric: markedly different motions"
