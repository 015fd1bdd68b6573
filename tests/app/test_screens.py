"""Issue 25 item 5: the participant's screens at 80 x 24, without colour, and their wording (Pilot).

Each test is one item of the issue: what a newcomer at 80 x 24 or under NO_COLOR tripped over, checked on
the screen as drawn (regions inside the screen, the maze's glyphs and styles, the message line, the footer's
bindings), not on the code that draws it. tests/app/test_snapshots.py has the pictures.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rich.text import Text
from textual.color import Color
from textual.widgets import Input, RadioButton, Static

from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import factorial, play
from bibr_tui.study.run import StudyRun
from bibr_tui.ui import texts
from bibr_tui.ui.holds import Hold, Holds, stall_steps
from bibr_tui.ui.maze import WALL, MazeView
from bibr_tui.ui.screens.modals import PATH_COLUMNS, wrap_path
from helpers import make_app
from ui_driver import LEFT_PATH_SYMMETRIC, game_screen, play_keys, settle


def make(data_dir, **kw):
    base = dict(protocol=play("symmetric", "bibr"), data_dir=data_dir, seed=5, manual_clock=True,
                participant="snap", condition="bibr", skip_welcome=True)
    return make_app(**{**base, **kw})


def fully_visible(screen, widget) -> bool:
    """The whole widget is on the screen: inside the screen and inside the visible part of every container
    it scrolls in (not below the fold, not cut)."""
    from textual.containers import ScrollableContainer

    region = widget.region
    windows = [screen.region] + [a.content_region for a in widget.ancestors if isinstance(a, ScrollableContainer)]
    return region.height > 0 and all(w.contains_region(region) for w in windows)


# --- the maze: walls have a glyph; without colour the left block is not the walls' grey -------------------

async def test_a_text_capture_of_the_maze_shows_the_walls(tmp_path):
    app = make(tmp_path, protocol=play("symmetric", "joint"), condition="joint")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        maze = app.screen.query_one(MazeView)
        cw, ch = maze.cell_size
        lines = maze.text_lines()
        for r, row in enumerate(maze.world.rows):
            for c, cell in enumerate(row):
                chars = {lines[r * ch + dy][c * cw + dx] for dy in range(ch) for dx in range(cw)}
                assert (chars == {WALL}) is (cell == "#"), (r, c, chars)


def grey(style) -> Color:
    return Color.from_rich_color(style).monochrome


@pytest.mark.parametrize("theme", [None, "ansi-dark"])
async def test_without_colour_the_left_block_is_not_the_walls_grey(tmp_path, monkeypatch, theme):
    """NO_COLOR: Textual greys every colour (Monochrome), or drops colour in the 16-colour theme (NoColor,
    where only the glyphs are left: the walls' hatching and the blocks' fills)."""
    monkeypatch.setenv("NO_COLOR", "1")
    app = make(tmp_path, theme=theme)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        maze = app.screen.query_one(MazeView)
        assert maze.has_class("-no-color")
        if theme is None:
            block = grey(maze.swatch_style("agent0").color)
            wall = grey(maze.swatch_style("wall").bgcolor)
            floor = grey(maze.swatch_style("floor").bgcolor)
            # (before: both 0x83-0x88, the block vanished against the central wall)
            assert block.r - wall.r >= 64 and block.r - floor.r >= 64, (block, wall, floor)
        assert WALL in "".join(maze.text_lines()) and maze.cells_of("agent0")


async def test_without_no_color_the_maze_keeps_its_colours(tmp_path):
    app = make(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        maze = app.screen.query_one(MazeView)
        assert not maze.has_class("-no-color")
        assert maze.swatch_style("agent0").color.triplet.hex == "#3d8bff"


# --- the instructions, the welcome, the help and the survey at 80 x 24 ---------------------------------------

async def test_instructions_show_the_method_and_how_to_begin_at_80x24(tmp_path):
    app = make(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        for widget in (screen.query_one("#method"), screen.query_one("#begin")):
            assert fully_visible(screen, widget), widget
        assert "Your method: BIBR" in str(screen.query_one("#method", Static).render())
        # (the text goes on below the view at 80 x 24, and the line says so: test_app.py)
        assert str(screen.query_one("#begin", Static).render()).endswith("Press Enter to begin.")
        maze = screen.query_one(MazeView)
        assert fully_visible(screen, maze), "the whole map preview"


async def test_the_instructions_scroll_from_the_keyboard_to_their_last_line_at_80x24(tmp_path):
    """A newcomer's run: the key list's end ("p pause · r restart …") was below the fold at 80 x 24 and
    no key scrolled to it (the container is not focusable, so Tab lands on nothing invisible)."""
    app = make(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        box = screen.query_one("#instructions")
        keymap = screen.query_one("#keymap", Static)
        assert box.max_scroll_y > 0, "the text is longer than 80 x 24 holds (else this test shows nothing)"
        assert keymap.region.bottom > box.content_region.bottom, "its last line starts below the fold"
        await pilot.press("down")
        await pilot.pause()
        assert box.scroll_y == 1
        await pilot.press("end")
        await pilot.pause()
        assert box.scroll_y == box.max_scroll_y
        assert keymap.region.bottom <= box.content_region.bottom, "the key list's last line is in view"
        await pilot.press("home")
        await pilot.pause()
        assert box.scroll_y == 0 and fully_visible(screen, screen.query_one("#method"))
        assert fully_visible(screen, screen.query_one("#begin")), "'Press Enter to begin.' stays in view"


async def test_the_legends_swatches_are_in_the_mazes_colours(tmp_path):
    app = make(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.pause()
        maze = app.screen.query_one(MazeView)
        legend = app.screen.query_one("#keymap", Static).content
        assert isinstance(legend, Text)
        styles = {legend.plain[s.start:s.end]: s.style for s in legend.spans}
        assert styles["███"].color == maze.swatch_style("agent0").color
        assert styles["▓▓▓"].color == maze.swatch_style("agent1").color
        assert styles["┌──┐"].color == maze.swatch_style("goal0").color
        assert styles["╭──╮"].color == maze.swatch_style("goal1").color
        assert styles["╱╱╱"].bgcolor == maze.swatch_style("wall").bgcolor


async def test_the_welcome_fits_80x24_and_its_first_tab_lands_on_the_start_button(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    app = make(Path("data"), protocol=factorial(), skip_welcome=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        screen = app.screen
        assert app.focused is screen.query_one("#participant", Input)
        for sel in ("#data-dir", "#consent", "#participant", "#start"):
            assert fully_visible(screen, screen.query_one(sel)), sel
        await pilot.press("tab")
        assert app.focused is screen.query_one("#start")
        assert fully_visible(screen, app.focused)


async def test_the_welcome_takes_the_id_a_participant_types_and_enter_starts_with_it(tmp_path, monkeypatch):
    """The field has focus with the suggested id selected: typing replaces it, Enter starts."""
    monkeypatch.chdir(tmp_path)
    app = make(Path("data"), protocol=factorial(), skip_welcome=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        welcome = app.screen
        await pilot.press(*"newbie-01")
        assert welcome.query_one("#participant", Input).value == "newbie-01"
        await pilot.press("enter")
        await pilot.pause()
        assert app.study is not None and app.study.session.participant_id == "newbie-01"


async def test_the_welcome_names_the_unfinished_sessions_above_the_fold(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a data dir path of a usual length (the default's is about 40 characters)
    data = Path("a-lab-laptop/.local/share/bibr-tui")
    run = StudyRun.new(factorial(), SessionStore(data), participant_id="early", condition="bibr", seed=1)
    run.next_game()
    run.save()
    run.close()
    app = make(data, protocol=factorial(), skip_welcome=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        line = app.screen.query_one("#data-dir", Static)
        assert fully_visible(app.screen, line), (line.region, [(a, a.content_region) for a in line.ancestors[:-1]])
        assert str(line.render()).endswith(" · 1 unfinished session below (Tab)")
        await pilot.press("tab", "tab")  # from the id field to Start, then to the list
        assert app.focused is app.screen.query_one("#unfinished")
        await pilot.pause()
        assert fully_visible(app.screen, app.focused), "Tab scrolls the list into view"


async def test_the_helps_way_out_is_always_in_view(tmp_path):
    app = make(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("question_mark")
        await pilot.pause()
        card = app.screen.query_one("#card")
        assert card.border_subtitle.endswith("Enter, ? or Esc: close")  # (after "More below: Down · " here)
        assert fully_visible(app.screen, card)


async def test_the_survey_fits_80x24_and_an_unanswered_question_looks_unanswered(tmp_path):
    app = make(tmp_path, protocol=factorial(), skip_welcome=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        app.start_flow(at="survey", participant="snap")
        await pilot.pause()
        screen = app.screen
        assert fully_visible(screen, screen.query_one("#submit")), "Submit, all of it"
        first = screen.query_one("#rating0").query(RadioButton).first()
        assert app.focused is screen.query_one("#rating0")
        label = first.get_component_rich_style("toggle--label")
        assert not first.value and str(first.label) == "1"
        assert label.bgcolor is None or label.bgcolor == screen.query_one("#rating0").rich_style.bgcolor
        assert not label.reverse and not label.bold, "the cursor is an underline, not the look of a choice"
        await pilot.press("3")
        await pilot.pause()
        buttons = list(screen.query_one("#rating0").query(RadioButton))
        assert [str(b.label) for b in buttons] == ["1", "2", "3 ✓", "4", "5"]
        assert buttons[2].get_component_rich_style("toggle--label").bold


# --- stalls: one line in the message area, a countdown as long as the stall -----------------------------------

class FakeClock:
    paused = False

    def pause(self):
        self.paused = True

    def resume(self):
        self.paused = False


def test_a_stalls_countdown_fits_its_length():
    assert [stall_steps(ms, 3, 0.5) for ms in (30, 112, 500, 501, 986, 1431, 12000)] == [1, 1, 1, 2, 2, 3, 3]
    said, later = [], []
    holds = Holds(FakeClock(), say=said.append, later=lambda s, step: later.append((s, step)), steps=3, step_s=0.5)
    holds.count_down(1, texts.stall_text(112.4))
    assert said == ["The clock stood still 112 ms (computer busy or asleep). Moving again in 1…"]
    assert len(said[0]) <= 78, "one line of the message area at 80 columns (its padding is 1 a side)"
    later.pop()[1]()
    assert said[-1] == "" and not holds.reasons
    holds.hold(Hold.USER)  # a hold during a stall's countdown ends it, note and all
    holds.release(Hold.USER)
    assert said[-1] == "Moving again in 3…"


@pytest.mark.parametrize("ms, text", [(4.6, "5 ms"), (30, "30 ms"), (999.4, "999 ms"), (999.6, "1.0 s"),
                                      (1431, "1.4 s"), (12345, "12 s")])
def test_a_stalls_length_in_words(ms, text):
    assert texts.duration_text(ms) == text  # (a stall at 5 ms ticks was "0.0 s")


async def test_a_stall_is_said_on_the_message_line_not_over_the_map(tmp_path):
    app = make(tmp_path, protocol=play("symmetric", "joint"), condition="joint")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        await pilot.press("d")
        app.advance(10)
        screen.holds.with_countdown = True  # (the manual clock goes on at once; the words are the point)
        screen.ticker.pause()
        screen._on_stall(220.0, 112.4)
        await pilot.pause()
        assert list(app._notifications) == [], "no notice box over the map"
        message = screen.query_one("#message", Static)
        assert str(message.render()) == "The clock stood still 112 ms (computer busy or asleep). Moving again in 1…"
        assert message.region.height == 1 and not message.region.overlaps(screen.query_one(MazeView).region)


# --- wording -------------------------------------------------------------------------------------------------

def test_one_turn_is_one_turn():
    class M:
        steps, turns, bumps = (53, 1), (1, 0), (0, 1)

    assert texts.stats_text(M, ("human", "human"), 78) == \
        "Left, you: 53 steps 1 turn 0 bumps │ Right, you: 1 step 0 turns 1 bump"


def test_the_practices_title_and_its_end_card(tmp_path):
    run = StudyRun.new(factorial(), SessionStore(tmp_path), participant_id="p", condition="bibr", seed=1)
    game = run.next_game(save=False)
    assert game.practice and game.label == "practice"
    assert texts.title_text(game, 3, "ready", 1, 1) == "Game 1/3 · practice · BIBR · Round 1/2 · Demo 1/5"
    title, body = texts.game_over_card(game, "symmetric")
    assert title == "The practice is over"
    assert body == "That was the practice: how it went does not count.\n\nNext: the symmetric game."
    assert "All rounds" not in body
    run.close()


def test_bibrs_practice_gives_each_hand_a_turn(tmp_path):
    """Round 1 the left block (W A S D), round 2 the right one (the arrow keys): both before game 2."""
    run = StudyRun.new(factorial(), SessionStore(tmp_path), participant_id="p", condition="bibr", seed=1)
    from builders import play_until

    game = play_until(run, 5)  # the practice's round 1 (5 demonstrations of the left block)
    assert game.practice and game.rounds[0].demonstrated_agents == (0,)
    game.learn()
    assert not game.over and game.current_round.index == 2
    assert game.current_round.demonstrated_agents == (1,)
    run.close()


def test_a_path_in_the_quit_dialog_breaks_after_a_slash():
    path = "/home/someone/.local/share/bibr-tui/sessions/factorial-p-8f3k2-20261220T204512Z-1a2b.json"
    lines = wrap_path(path, PATH_COLUMNS).split("\n")
    assert lines == ["/home/someone/.local/share/bibr-tui/sessions/",
                     "factorial-p-8f3k2-20261220T204512Z-1a2b.json"]
    assert wrap_path("data/sessions/x.json", PATH_COLUMNS) == "data/sessions/x.json"
    assert "".join(wrap_path("/" + "a" * 70 + "/b.json", 66).split("\n")) == "/" + "a" * 70 + "/b.json"


async def test_the_quit_dialog_shows_the_whole_file_name_on_one_line(tmp_path):
    deep = tmp_path / ("a-rather-long-folder-name-" * 2) / "data"
    app = make(deep)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("ctrl+q")
        await pilot.pause()
        body = str(app.screen.query_one("#card-body", Static).render())
        assert any(line.endswith("/" + app.study.path.name) for line in body.split("\n")), body


def footer_keys(screen) -> dict[str, str]:
    """The bindings the footer shows now: key → description."""
    return {b.binding.key: b.binding.description for b in screen.active_bindings.values()
            if b.binding.show and b.enabled}


async def test_restart_is_offered_only_in_a_demonstration_and_enter_skips_only_a_rollout(tmp_path):
    app = make(tmp_path, protocol=play("symmetric", "bibr", demos_per_round=1))  # (one demonstration: the footer's rule)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "enter")
        await pilot.pause()
        screen = game_screen(app)
        assert footer_keys(screen).get("r") == "Restart demo"
        while screen.phase == "ready":
            await play_keys(pilot, app, LEFT_PATH_SYMMETRIC)
        await settle(pilot, app)
        assert screen.phase == "rollout"
        assert "r" not in footer_keys(screen)
        message = screen.query_one("#message", Static)
        assert "(Enter skips)" in str(message.render())
        while screen.phase == "rollout":
            app.advance(1)
        await pilot.pause()
        assert str(message.render()) == "", "the result card's 'Press Enter to continue' alone"


async def test_the_replay_footer_says_where_home_and_end_go(tmp_path):
    from bibr_tui.ui.screens.replay import ReplayScreen

    descriptions = {b.key: b.description for b in ReplayScreen.BINDINGS}
    assert descriptions["home"] == "To start" and descriptions["end"] == "To end"
