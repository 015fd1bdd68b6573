from __future__ import annotations

from pathlib import Path

import pytest

from bibr_tui.errors import MapNotFound
from bibr_tui.world import maps

BAD = Path(__file__).parents[1] / "data" / "bad_maps"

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
    "tab.txt": ["4:6: ragged row: 6 cells, the first row has 5", "4:3: unknown character U+0009 (use # . A B a b, and C c D d)"],
    "too_small.txt": [
        "3:1: grid is 2 rows x 2 columns; allowed 3-32 rows and 3-64 columns",
        "3:1: missing goal 'a' of agent 0 (left)",
        "3:1: missing start 'B' of agent 1 (right)",
        "3:1: missing goal 'b' of agent 1 (right)",
    ],
    "too_wide.txt": ["3:1: grid is 4 rows x 70 columns; allowed 3-32 rows and 3-64 columns"],
    "unknown_char.txt": ["5:3: unknown character '+' (use # . A B a b, and C c D d)"],
    "unknown_header.txt": ["2:1: unknown header key 'colour' (known: name, description)"],
    # three and four blocks (issue 26): C c D d, lettered from A without gaps, at most four
    "c_start_without_goal.txt": ["6:2: missing goal 'c' of agent 2 (C)"],
    "c_goal_without_start.txt": ["6:4: missing start 'C' of agent 2 (C)"],
    "block_gap.txt": ["4:6: agent 3 (D) without agent 2 (C): blocks are lettered from A without gaps"],
    "five_blocks.txt": ["4:6: block letters 'E' 'e': a map has at most 4 blocks (A-D, a-d)"],
    "duplicate_c.txt": ["6:5: duplicate start 'C' of agent 2 (C) (first at 6:2)"],
    "blocked_by_all_others.txt": [
        "4:7: goal 'a' of agent 0 (left) is unreachable while all the other agents stand on their starts",
        "7:2: goal 'b' of agent 1 (right) is unreachable while all the other agents stand on their starts",
    ],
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


@pytest.mark.parametrize("name", ["pilot-disjoint", "pilot-spiral"])
def test_pilot_mazes_are_disjoint(name):
    m = maps.resolve_map(name)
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


def test_parse_map_refuses_oversized_bytes_at_line_1_column_1():
    """parse_map's own limit (its docstring: bytes are at most MAX_FILE_BYTES of UTF-8), for a caller
    that hands it bytes without check_file: the whole file is the problem, reported at 1:1."""
    with pytest.raises(maps.MapError) as err:
        maps.parse_map(b"#" * (maps.MAX_FILE_BYTES + 1), "big.txt")
    assert str(err.value) == f"big.txt:1:1: file is {maps.MAX_FILE_BYTES + 1} bytes; a map is at most {maps.MAX_FILE_BYTES}"


def test_oversized_file_is_refused_before_reading(tmp_path):
    p = tmp_path / "big.txt"
    p.write_bytes(b"#" * (maps.MAX_FILE_BYTES + 1))
    assert [str(x) for x in maps.check_file(p)] == [f"{p}:1:1: file is {maps.MAX_FILE_BYTES + 1} bytes; a map is at most {maps.MAX_FILE_BYTES}"]


def test_directory_is_named(tmp_path):
    assert [x.message for x in maps.check_file(tmp_path)] == ["is a directory, not a map file"]


def test_resolve_unknown_name_lists_the_bundled_maps():
    with pytest.raises(MapNotFound, match="bundled: asymmetric"):
        maps.resolve_map("nope")


@pytest.mark.parametrize("motion", ["pixels", "cells"])
@pytest.mark.parametrize("name, conflict", [("symmetric", True), ("practice", True), ("asymmetric", True),
                                            ("pilot", True), ("pilot-disjoint", False),
                                            ("pilot-spiral", False)])
def test_the_paper_s_maps_need_coordination_but_for_the_pilot(name, conflict, motion):
    """§I: "Crossing this doorway requires coordination between the two agents"; Fig. 2's pilot mazes are
    disjoint (``pilot-disjoint``, ``pilot-spiral``; ``pilot`` has a doorway, docs/model.md). Each block's shortest plan, followed together from the first tick, blocks or collides."""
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


# A valid grid: A at (1,1), a at (1,3), B at (2,1), b at (2,3); after "name: ...\n\n" its first row is
# line 3 of the file.
GRID = "#####\n#A.a#\n#B.b#\n#####\n"


def _problems(text):
    """Every problem ``parse_map`` finds in ``text``, as ``bibr-tui maps check`` prints them."""
    with pytest.raises(maps.MapError) as e:
        maps.parse_map(text.encode())
    return [str(p) for p in e.value.problems]


def test_every_unreachable_goal_is_reported_not_only_the_first():
    """Each agent is walled into its own cell: both goals are reported, each at its goal's line and
    column (row 1 is line 4, row 3 line 6; column 3 is column 4 of the file)."""
    text = "name: x\n\n#####\n#A#a#\n#####\n#B#b#\n#####\n"
    assert _problems(text) == [
        "<map>:4:4: goal 'a' of agent 0 (left) is unreachable from its start",
        "<map>:6:4: goal 'b' of agent 1 (right) is unreachable from its start",
    ]


def test_a_goal_cut_off_while_the_other_agent_stands_on_its_goal_is_reported():
    """maps/README.md: each goal stays reachable while the other agent stands on its start or its goal.
    A's corridor to a (row 1) passes b at (1,3); B waits below b at (2,3), off the corridor. So a is
    reachable with B on its start, not with B on its goal; a is at line 4, column 6."""
    text = "name: x\n\n#######\n#A.b.a#\n###B###\n#######\n"
    assert _problems(text) == [
        "<map>:4:6: goal 'a' of agent 0 (left) is unreachable while agent 1 (right) stands on its goal",
    ]


def test_a_header_line_is_key_colon_value_with_nothing_between_key_and_colon():
    """maps/README.md: "Each header line is `key: value`". A line whose key has a space before the colon
    is not a header line: the header ends above it, and the blank line must come there (line 2)."""
    text = "name: x\ndescription : two rooms\n\n" + GRID
    assert _problems(text) == ["<map>:2:1: expected a blank line between the header and the grid"]


def test_a_repeated_header_key_is_reported_at_its_own_line():
    """maps/README.md: "Unknown or repeated keys are errors". The second 'name' is on line 3."""
    text = "name: x\ndescription: d\nname: y\n\n" + GRID
    assert _problems(text) == ["<map>:3:1: duplicate header key 'name'"]


def test_a_header_without_a_name_is_reported():
    """maps/README.md: `name` is required; a header of a description alone lacks it (line 1, column 1)."""
    text = "description: two rooms\n\n" + GRID
    assert _problems(text) == ["<map>:1:1: missing header key 'name'"]


def test_a_space_in_the_grid_is_an_unknown_character_shown_as_its_code_point():
    """maps/README.md: "tabs and spaces are unknown characters". A space prints as nothing, so the message
    names it U+0020; it is row 1, column 2 of the grid: line 4, column 3."""
    text = "name: x\n\n#####\n#A a#\n#B.b#\n#####\n"
    assert _problems(text) == ["<map>:4:3: unknown character U+0020 (use # . A B a b, and C c D d)"]


def _room(height, width):
    """A walled room of ``height`` x ``width`` cells, A a and B b in its first two inner rows."""
    inner = "." * (width - 4)
    rows = ["#" * width, "#Aa" + inner + "#", "#Bb" + inner + "#"]
    rows += ["#" + "." * (width - 2) + "#"] * (height - 4) + ["#" * width]
    return "name: x\n\n" + "\n".join(rows) + "\n"


def test_the_grid_may_be_32_rows_by_64_columns_and_no_larger():
    """maps/README.md: 3-32 rows and 3-64 columns; the size is reported at the grid's first line (3)."""
    m = maps.parse_map(_room(32, 64).encode())
    assert (m.height, m.width) == (32, 64)
    assert _problems(_room(33, 64)) == [
        "<map>:3:1: grid is 33 rows x 64 columns; allowed 3-32 rows and 3-64 columns"]
    assert _problems(_room(32, 65)) == [
        "<map>:3:1: grid is 32 rows x 65 columns; allowed 3-32 rows and 3-64 columns"]


def test_bundled_maps_are_looked_for_inside_the_installed_package_first(tmp_path, monkeypatch):
    """pyproject.toml's wheel puts the repo's maps/ at bibr_tui/maps; a source checkout has them in maps/
    beside bibr_tui/. The module is placed (by its __file__) in a made-up installation."""
    site = tmp_path.resolve() / "site"
    monkeypatch.setattr(maps, "__file__", str(site / "bibr_tui" / "world" / "maps.py"))
    assert maps.bundled_maps_dir() == site / "maps"
    (site / "bibr_tui" / "maps").mkdir(parents=True)
    assert maps.bundled_maps_dir() == site / "bibr_tui" / "maps"


def test_a_directory_is_reported_at_line_1_column_1(tmp_path):
    assert [str(x) for x in maps.check_file(tmp_path)] == [f"{tmp_path}:1:1: is a directory, not a map file"]


def test_a_map_file_of_exactly_64_kib_is_not_too_big(tmp_path):
    """maps/README.md: "at most 64 KiB". A valid map padded with blank lines to 64 x 1024 = 65536 bytes."""
    p = tmp_path / "full.txt"
    text = ("name: x\n\n" + GRID).encode()
    p.write_bytes(text + b"\n" * (64 * 1024 - len(text)))
    assert p.stat().st_size == 65536
    assert maps.check_file(p) == []


def test_a_file_that_cannot_be_read_is_reported_with_the_system_s_reason(tmp_path):
    p = tmp_path / "gone.txt"
    assert [str(x) for x in maps.check_file(p)] == [f"{p}:1:1: cannot read: No such file or directory"]


def test_the_layout_hash_is_the_sha256_of_the_rows_each_ending_in_a_newline():
    """docs/data-format.md: map_sha256 is the SHA-256 of the grid, rows joined by \\n, one after the last.
    The value is `printf '#####\\n#A.a#\\n#B.b#\\n#####\\n' | sha256sum`."""
    m = maps.parse_map(("name: x\ndescription: any\n\n" + GRID).encode())
    assert m.sha256 == "e1efc9007c58bda1b26140f0ba62025fe03da9b0b85d488016d37ccb6e6db2de"


def test_load_map_raises_a_map_error_carrying_every_problem(tmp_path):
    with pytest.raises(maps.MapError) as e:
        maps.load_map(tmp_path)
    assert str(e.value) == f"{tmp_path}:1:1: is a directory, not a map file"
    bad = BAD / "too_small.txt"
    with pytest.raises(maps.MapError) as e:
        maps.load_map(bad)
    assert [str(p) for p in e.value.problems] == [f"{bad}:{line}" for line in EXPECTED["too_small.txt"]]


def test_a_map_loaded_from_a_file_names_that_file(tmp_path):
    p = tmp_path / "corridor.txt"
    p.write_text("name: corridor\n\n" + GRID)
    assert maps.load_map(p).source == str(p)
    m = maps.resolve_map(str(p))
    assert (m.name, m.source, m.starts, m.goals) == ("corridor", str(p), ((1, 1), (2, 1)), ((1, 3), (2, 3)))


def test_an_unknown_map_name_lists_the_bundled_maps_or_none(tmp_path, monkeypatch):
    shelf = tmp_path / "shelf"
    shelf.mkdir()
    monkeypatch.setattr(maps, "bundled_maps_dir", lambda: shelf)
    missing = str(tmp_path / "nope")
    with pytest.raises(maps.MapNotFound) as e:
        maps.resolve_map(missing)
    assert str(e.value) == f"no bundled map or file named {missing!r} (bundled: none)"
    for name in ("beta", "alpha"):
        (shelf / f"{name}.txt").write_text(f"name: {name}\n\n" + GRID)
    with pytest.raises(maps.MapNotFound) as e:
        maps.resolve_map(missing)
    assert str(e.value) == f"no bundled map or file named {missing!r} (bundled: alpha, beta)"


def test_distances_to_a_goal_are_worked_out_once_per_goal_and_blocked_cells():
    """GridMap.distances_to is cached (its docstring): the same table comes back for the same goal and
    blocked cells. To a at (1,3) in GRID: (1,2) and (2,3) are 1 away, (1,1) and (2,2) 2, (2,1) 3; with
    (1,2) blocked, (1,1) is 4 away, round by row 2."""
    m = maps.parse_map(("name: x\n\n" + GRID).encode())
    d = m.distances_to((1, 3))
    assert d == {(1, 3): 0, (1, 2): 1, (2, 3): 1, (1, 1): 2, (2, 2): 2, (2, 1): 3}
    assert m.distances_to((1, 3)) is d
    around = m.distances_to((1, 3), frozenset({(1, 2)}))
    assert around == {(1, 3): 0, (2, 3): 1, (2, 2): 2, (2, 1): 3, (1, 1): 4}
    assert m.distances_to((1, 3), frozenset({(1, 2)})) is around


def test_a_map_without_a_description_has_an_empty_one():
    """maps/README.md: `description` is optional; `bibr-tui maps` prints it, so a map without one has ''."""
    assert maps.parse_map(("name: x\n\n" + GRID).encode()).description == ""
    assert maps.parse_map(("name: x\ndescription: two rooms\n\n" + GRID).encode()).description == "two rooms"


@pytest.mark.parametrize("name", ["pilot", "pilot-disjoint"])
def test_the_pilot_maps_have_table_i_s_lengths(name):
    """Table I: BIBR demonstrations average 178.83 steps with an SD of about 14 (1.87 = 1.96 SD / √210),
    so both blocks' plans lie near 175 ticks: each shortest plan alone is 160-190 ticks with 4-7 turns
    in the pixel model (docs/model.md, "The pilot maps")."""
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import shortest_plan

    w = make_world(maps.resolve_map(name), "pixels")
    for i in (0, 1):
        plan = shortest_plan(w, i)
        assert 160 <= plan.ticks <= 190 and 4 <= plan.turns <= 7, (i, plan.ticks, plan.turns)
    a, b = shortest_plan(w, 0), shortest_plan(w, 1)
    assert a.headings != b.headings, "asymmetric: the two blocks' plans differ"


def test_the_pilot_map_s_plans_share_one_doorway_head_on():
    """`pilot`'s two rooms meet in one tunnel (row 3, columns 4-5) that both shortest plans cross in
    opposite directions: one block has to wait for the other."""
    m = maps.resolve_map("pilot")
    tunnel = [(3, 4), (3, 5)]
    assert all(c in m.free for c in tunnel)
    assert [r for r in range(m.height) if (r, 4) in m.free] == [3], "the only way between the rooms"
    for i in (0, 1):
        assert (m.starts[i][1] < 4) != (m.goals[i][1] < 4), "each block crosses to the other room"


# --- three and four blocks (issue 26) ---------------------------------------------------------------
@pytest.mark.parametrize("name, blocks", [("trio-doorway", 3), ("quad-doorway", 4), ("trio-cells", 3)])
def test_the_multi_block_maps_need_coordination_at_their_doorway_in_both_motion_models(name, blocks):
    """Each block's shortest plan alone crosses the one doorway, and pairs of them conflict there (each
    pair alone on the map); the 8 x 10 maps show whole at 80 x 24."""
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import conflicting_pairs, shortest_plan

    m = maps.resolve_map(name)
    assert m.n_blocks == blocks and len(m.goals) == blocks
    assert 2 * m.width <= 80 and m.height <= 24 - 6
    door = {c for c in m.free if (c[0] - 1, c[1]) not in m.free and (c[0] + 1, c[1]) not in m.free}
    assert door and len({r for r, _ in door}) == 1, "one doorway: free cells walled above and below, in one row"
    for motion in ("pixels", "cells"):
        w = make_world(m, motion)
        plans = tuple(shortest_plan(w, i) for i in range(blocks))
        assert len(conflicting_pairs(w, plans)) >= blocks - 1
        for p in plans:  # every plan passes through the doorway cells (a wall above and below)
            pos, cells = w.starts[p.agent], set()
            for a in p.headings:
                pos = w.moved(pos, a)
                cells.update(w.cells_under(pos))
            assert cells & door, f"{name} {motion}: block {p.agent}'s plan misses the doorway"


def test_a_two_block_map_s_pairs_are_its_one_pair_when_the_plans_conflict():
    from bibr_tui.world.motion import make_world
    from bibr_tui.world.paths import conflicting_pairs, shortest_plan

    for name, pairs in (("symmetric", [(0, 1)]), ("pilot-disjoint", [])):
        w = make_world(maps.resolve_map(name), "pixels")
        assert conflicting_pairs(w, (shortest_plan(w, 0), shortest_plan(w, 1))) == pairs
