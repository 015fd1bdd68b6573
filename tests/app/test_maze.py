"""The maze widget's drawing, without an app: scale choice, sub-character blocks, glyph-only
reading, repaint of only what changed, trails in world units."""

from __future__ import annotations

import pytest

from bibr_tui.ui.maze import FILL, LEFT, LOWER, MAX_ASPECT, MazeView, block_glyphs, choose_cell
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import make_world

EIGHTHS = set(LEFT[1:8]) | set(LOWER[1:8])


def pixel_world(name="symmetric"):
    return make_world(resolve_map(name), "pixels")


def maze_at(world, width, height):
    m = MazeView(world)
    assert m.fit(width, height)
    return m


@pytest.mark.parametrize("size, cell", [((80, 20), (8, 2)), ((160, 44), (16, 5)), ((120, 32), (12, 4)),
                                        ((40, 16), (4, 2))])
def test_the_8x10_world_fills_the_space_it_gets(size, cell):
    assert choose_cell(10, 8, *size, (4, 2)) == cell


def test_cells_stay_between_square_and_four_to_one_and_fit():
    for width in range(30, 260, 7):
        for height in range(10, 80, 3):
            cell = choose_cell(10, 8, width, height, (4, 2))
            if cell is None:
                assert width < 40 or height < 16
                continue
            cw, ch = cell
            assert ch <= cw <= MAX_ASPECT * ch and 10 * cw <= width and 8 * ch <= height
            # nothing larger in both directions would have fitted
            assert not (10 * (cw + 1) <= width and 8 * (ch + 1) <= height and cw + 1 <= MAX_ASPECT * (ch + 1))


def test_a_too_small_space_is_refused_and_names_the_minimum():
    m = MazeView(pixel_world())
    assert not m.fit(39, 30) and not m.fit(80, 15)
    assert (m.min_size.width, m.min_size.height) == (40, 16)
    cells = MazeView(make_world(resolve_map("symmetric-large"), "cells"))
    assert cells.fit(80, 20) and cells.cell_size == (2, 1)


# 160x44 is slow (docs/testing.md, "Markers"): 120x32 holds its rule (every move shows) in the README's line
@pytest.mark.parametrize("size", [(80, 20), (120, 32), pytest.param((160, 44), marks=pytest.mark.slow)])
@pytest.mark.parametrize("agent", [0, 1])
def test_every_2px_move_changes_the_picture(size, agent):
    """Vertically every 2-px move shows; horizontally every move from 3 lines a cell on, and at
    80 x 24 (where a block's sides snap to whole columns) at least every second one."""
    w = pixel_world()
    m = maze_at(w, *size)
    free = set(w.all_positions())
    other = w.starts[1 - agent]
    every = m.cell_size[1] >= 3

    def shown(p):
        """The picture around the three positions p, q, r (the rest cannot change)."""
        pos = [None, None]
        pos[1 - agent] = other
        pos[agent] = p
        m.move(tuple(pos))
        return tuple(tuple(row[x0:x1 + 1]) for row in m._rows[y0:y1 + 1])

    checked = 0
    for dx, dy in ((2, 0), (0, 2)):
        # each direction along its own axis (rows for x, columns for y): the next p is mostly this q, where
        # the maze already is, so every position is painted about once a direction instead of twice
        for p in sorted(w.all_positions(), key=lambda p: (p[1], p[0]) if dx else p):
            q, r = (p[0] + dx, p[1] + dy), (p[0] + 2 * dx, p[1] + 2 * dy)
            x0, y0, _, _ = m.char_box(w.rect(p))
            _, _, x1, y1 = m.char_box(w.rect(r))
            if q not in free or w.overlap(p, other) or w.overlap(q, other):
                continue
            a, b = shown(p), shown(q)
            if dy or every:
                assert a != b, (agent, p, q)
            elif r in free and not w.overlap(r, other) and a == b:
                assert shown(r) != b, ("two moves in a row show nothing", agent, p)
            checked += 1
    assert checked > 500


@pytest.mark.parametrize("cell", [(4, 2), (8, 2), (10, 3), (12, 4), (16, 5), (20, 5)])
def test_glyph_only_reading_tells_the_blocks_apart_everywhere(cell):
    w = pixel_world()
    cw, ch = cell
    for p in w.all_positions():
        g0 = block_glyphs(0, w.rect(p), cw, ch, 30)
        g1 = block_glyphs(1, w.rect(p), cw, ch, 30)
        t0 = {g[0] for g in g0.values()}
        t1 = {g[0] for g in g1.values()}
        assert "▓" not in t0 and t0 <= EIGHTHS | {"█"}
        assert "▓" in t1 and "█" not in t1 and t1 <= EIGHTHS | {"▓"}
        # the same characters: only the glyphs of the fill (and, when nothing is fully covered, the
        # line the right block covers most, shaded across) differ
        assert set(g0) == set(g1)


@pytest.mark.parametrize("cell", [(8, 2), (16, 5)])
def test_a_block_is_drawn_where_it_is(cell):
    """The drawn shape's extent stays within one character of the block, and its area within a
    line's worth of the block's."""
    w = pixel_world()
    cw, ch = cell
    for p in w.all_positions()[::7]:
        x0, y0, x1, y1 = w.rect(p)
        g = block_glyphs(0, (x0, y0, x1, y1), cw, ch, 30)
        xs = [c[0] for c in g]
        ys = [c[1] for c in g]
        assert x0 * cw / 30 - 1 < min(xs) and max(xs) + 1 < x1 * cw / 30 + 1
        assert y0 * ch / 30 - 1 < min(ys) and max(ys) + 1 < y1 * ch / 30 + 1
        drawn = 0.0
        for (cx, cy), (text, key, _) in g.items():
            k = 8 if text in FILL else (LEFT.index(text) if text in LEFT else LOWER.index(text))
            drawn += (8 - k if key.endswith("~") else k) / 8
        true = (x1 - x0) * cw / 30 * (y1 - y0) * ch / 30
        assert abs(drawn - true) <= (x1 - x0) * cw / 30 * 0.5 + 1, (p, drawn, true)


def test_edges_use_eighths_and_the_complementary_eighth_is_reversed():
    # 16 x 5 characters a cell: a block at x = 6 px starts 3.2 columns in (covers the right 0.8 of
    # column 3), and ends at 24 px = 12.8 columns (covers the left 0.8 of column 12)
    g = block_glyphs(0, (6, 36, 24, 54), 16, 5, 30)
    line = 7  # y 36..54 px = lines 6.0..9.0: lines 6, 7, 8 fully covered
    assert g[(3, line)][:2] == (LEFT[2], "agent0~"), "left edge: left 2/8 floor (reversed), right 6/8 block"
    assert g[(12, line)][:2] == (LEFT[6], "agent0")
    assert all(g[(x, line)][0] == "█" for x in range(4, 12))
    # vertically: y 40..58 px = lines 6.67..9.67: the top line's lower 1/3, the bottom line's upper 2/3
    g = block_glyphs(0, (6, 40, 24, 58), 16, 5, 30)
    assert g[(6, 6)][:2] == (LOWER[3], "agent0")
    assert g[(6, 9)][:2] == (LOWER[3], "agent0~"), "upper 5/8 block = lower 3/8 floor, reversed"


def test_where_both_blocks_touch_a_character_the_larger_coverage_wins():
    w = pixel_world("symmetric")
    m = maze_at(w, 160, 44)  # 16 x 5 a cell
    # side by side on row 3 (open), lines 16..19 fully covered: the left block x 90..108 px =
    # columns 48.0..57.6, the right one 108..126 = 57.6..67.2: column 57 is 0.6 left, 0.4 right
    assert not w.overlap((90, 96), (108, 96))
    m.move(((90, 96), (108, 96)))
    for y in (16, 17, 18):
        assert (57, y) in m._glyphs[0] and (57, y) in m._glyphs[1]
        assert m._rows[y][57] == (LEFT[5], "agent0")
    # the other way round: left x 84..102 (44.8..54.4), right 102..120 (54.4..64.0): column 54
    m.move(((84, 96), (102, 96)))
    for y in (16, 17, 18):
        assert (54, y) in m._glyphs[0] and (54, y) in m._glyphs[1]
        assert m._rows[y][54] == (LEFT[3], "agent1~")
    for i in (0, 1):
        for (x, y), g in m._glyphs[i].items():
            other = m._glyphs[1 - i].get((x, y))
            if other is None or g[2] > other[2]:
                assert m._rows[y][x] == g[:2]


def test_a_move_repaints_only_the_characters_that_changed():
    w = pixel_world()
    m = maze_at(w, 80, 20)
    refreshed = []

    m.refresh = lambda *regions, **kw: refreshed.extend(regions)
    start = w.starts
    m.move(start)
    before = [list(r) for r in m._rows]
    m.move(((start[0][0] + 2, start[0][1]), start[1]))
    changed = {(x, y) for y, row in enumerate(m._rows) for x, v in enumerate(row) if before[y][x] != v}
    assert changed, "the move is visible"
    covered = {(x, y - m._frame[1]) for r in refreshed for y in range(r.y, r.y + r.height)
               for x in range(r.x - m._frame[0], r.x - m._frame[0] + r.width)}
    assert changed <= covered
    assert len(covered) <= 2 * len(changed) + 8, "regions hug the changes"
    # and the incremental picture equals one drawn from scratch
    fresh = MazeView(w)
    fresh.fit(80, 20)
    fresh.move(m.positions)
    assert fresh._rows == m._rows


def test_trails_are_kept_in_world_units_and_redrawn_at_a_new_scale():
    w = pixel_world()
    m = maze_at(w, 80, 20)
    path = [(6 + 2 * k, 6) for k in range(46)]  # along the top row to column 3
    for k, p in enumerate(path[:-1]):
        m.add_trail(0, p, min(2, 3 * k // len(path)))
    m.move((path[-1], w.starts[1]))
    small = m.text_lines()
    assert {"░", "▒", "▓"} <= set("".join(small[:2]))
    assert m.fit(160, 44)
    large = m.text_lines()
    assert {"░", "▒", "▓"} <= set("".join(large[:5]))
    shaded = sum(line.count(s) for line in large for s in "░▒▓")
    assert shaded > 2 * sum(line.count(s) for line in small for s in "░▒▓")
    m.clear_trails()
    assert not any(s in "".join(m.text_lines()) for s in "░▒")


def test_goals_are_outlines_square_and_rounded():
    w = pixel_world()
    m = maze_at(w, 80, 20)
    lines = m.text_lines()
    (r0, c0), (r1, c1) = w.map.goals
    def cell(r, c):
        return [lines[r * 2 + j][c * 8:(c + 1) * 8] for j in (0, 1)]

    assert cell(r0, c0) == ["┌──────┐", "└──────┘"]
    assert cell(r1, c1) == ["╭──────╮", "╰──────╯"]


def test_the_cells_model_fills_the_cell():
    w = make_world(resolve_map("symmetric-large"), "cells")
    m = maze_at(w, 160, 44)
    cw, ch = m.cell_size
    (r, c), (r1, c1) = w.starts
    lines = m.text_lines()
    assert all(lines[r * ch + j][c * cw:(c + 1) * cw] == "█" * cw for j in range(ch))
    assert all(lines[r1 * ch + j][c1 * cw:(c1 + 1) * cw] == "▓" * cw for j in range(ch))
