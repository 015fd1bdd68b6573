"""The study app end to end, headless with Pilot and the manual clock (the default: the pixel
world at 20 ms a tick)."""

from __future__ import annotations

import json

import pytest

from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui import animation
from bibr_tui.ui.animation import rollout_stride
from bibr_tui.ui.maze import WALL, MazeView
from bibr_tui.ui.screens.modals import CardScreen, HelpScreen, QuitScreen, help_text
from bibr_tui.ui.screens.survey import SurveyScreen, ThanksScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen, WelcomeScreen
from bibr_tui.world.maps import bundled_map_paths, load_map
from builders import session_files
from helpers import make_app
from ui_driver import (
    LEFT_PATH_SYMMETRIC,
    game_screen,
    play_game,
    play_keys,
    play_rollout,
    settle,
    welcome_to_first_card,
)


def study_app(data_dir, **kw):
    """The app as `bibr-tui study` builds it (the factorial protocol, seed 3), on the manual clock."""
    return make_app(**{"protocol": factorial(), "data_dir": data_dir, "seed": 3, **kw})


def play_app(data_dir, method="bibr", map_name="symmetric", demos_per_round=5, **kw):
    """The app as `bibr-tui play MAP --method METHOD` builds it, on the manual clock."""
    return study_app(data_dir, protocol=play(map_name, method, demos_per_round=demos_per_round), condition=method,
                     skip_welcome=True, **kw)


def typed(text: str) -> list[str]:
    """The keys that type ``text``: one per character (Pilot turns a character into its key)."""
    return list(text)


async def answer_survey(pilot, app, comments=("", "")):
    assert isinstance(app.screen, SurveyScreen)
    for k, comment in enumerate(comments):
        app.screen.query_one(f"#rating{k}").focus()
        await pilot.press(str(k + 2))
        box = app.screen.query_one(f"#comment{k}")
        box.focus()
        if comment:
            await pilot.press(*typed(comment))
        assert box.value == comment, "what was typed is what the field holds"
    await pilot.click("#submit")
    await pilot.pause()


@pytest.mark.slow
@pytest.mark.parametrize("condition", ["bibr", "joint"])
async def test_a_whole_study_session_from_welcome_to_thank_you(condition, data_dir, session_validator):
    app = study_app(data_dir, condition=condition, participant="p-e2e")
    async with app.run_test(size=(100, 30)) as pilot:
        await welcome_to_first_card(pilot, app)
        for n in range(3):  # practice, then the two games
            screen = game_screen(app)
            assert screen.ticker.period_ms == 20 and screen.maze.world.pixels
            assert screen.maze.cell_size == (10, 3), "100 x 30: the 8 x 10 world at 10 x 3 a cell"
            await play_game(pilot, app, seed=10 * n)
            await pilot.pause()
            if n < 2:
                assert isinstance(app.screen, CardScreen), "a card names the next game"
                await pilot.press("enter")
                await pilot.pause()
        await answer_survey(pilot, app, comments=("fine", "[bold]hard[/] [link=http://x]x[/link]"))
        assert isinstance(app.screen, ThanksScreen)
        shown = app.screen.query_one("#session-path").render()
        assert str(session_files(data_dir)[0]) in str(shown)
        footer = [b.binding.description for b in app.screen.active_bindings.values() if b.binding.show]
        assert footer.count("Quit") == 1, footer  # not "q Quit" beside "^q Quit"
    (path,) = session_files(data_dir)
    record = json.loads(path.read_text())
    session_validator.validate(record)
    assert record["condition"] == condition and record["protocol"] == "factorial"
    assert [g["label"] for g in record["games"]][0] == "practice"
    assert sorted(g["label"] for g in record["games"][1:]) == ["asymmetric", "symmetric"]
    assert [g["practice"] for g in record["games"]] == [True, False, False]
    assert all(g["method"] == condition for g in record["games"])
    practice = record["games"][0]["rounds"]
    # BIBR's practice gives each hand a turn (round 2: the right block); a joint one that succeeds ends
    assert [r["demonstrated_agents"] for r in practice] == ([[0], [1]] if condition == "bibr" else [[0, 1]])
    assert all(g["status"] == "succeeded" for g in record["games"][1:])
    assert record["survey"]["ratings"] == {record["games"][1]["label"]: 2, record["games"][2]["label"]: 3}
    assert record["settings"]["motion"] == "pixels" and record["settings"]["tick_ms"] == 20
    for g in record["games"]:
        assert g["motion"]["motion"] == "pixels"
        for rnd in g["rounds"]:
            for demo in rnd["demonstrations"]:
                assert demo["tick_ms"] == 20 and demo["late_ticks"] == 0
                # the manual clock: tick k at exactly k x 20 ms; positions on the 2-px lattice
                assert [t["t_ms"] for t in demo["ticks"]] == [20.0 * (k + 1) for k in range(len(demo["ticks"]))]
                assert all(c % 2 == 0 for t in demo["ticks"] for p in t["positions"] for c in p)
            assert rnd["rollout"] is not None
    assert "[bold]hard[/] [link=http://x]x[/link]" in record["survey"]["comments"].values()
    assert record["finished_at"] is not None


async def test_play_runs_one_game_without_survey(data_dir, session_validator):
    # (two demonstrations a round, not five: the rule is the game's end without a survey)
    app = study_app(data_dir, protocol=play("asymmetric", "joint", demos_per_round=2), condition="joint",
                    skip_welcome=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        await play_game(pilot, app)
        await pilot.pause()
        assert isinstance(app.screen, ThanksScreen)
    record = json.loads(session_files(data_dir)[0].read_text())
    session_validator.validate(record)
    assert record["protocol"] == "play" and record["survey"] is None and len(record["games"]) == 1


@pytest.mark.slow
async def test_the_same_seed_and_keys_give_the_same_session(data_dir, tmp_path):
    records = []
    for k in range(2):
        d = tmp_path / f"d{k}"
        app = study_app(d, protocol=play("symmetric", "bibr"), condition="bibr", skip_welcome=True,
                                participant="same")
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            await pilot.press("enter")
            await pilot.pause()
            await play_game(pilot, app)
        rec = json.loads(session_files(d)[0].read_text())
        for key in ("session_id", "started_at", "finished_at"):
            rec.pop(key)
        for g in rec["games"]:  # and each demonstration's wall-clock start (docs/data-format.md)
            for r in g["rounds"]:
                for d in r["demonstrations"]:
                    assert d.pop("started_at").endswith("Z")
        records.append(rec)
    assert records[0] == records[1]


async def start_play(pilot, app):
    await pilot.pause()
    await pilot.press("enter")  # instructions
    await pilot.pause()
    await pilot.press("enter")  # round card
    await pilot.pause()
    return game_screen(app)


async def test_bibr_keys_of_the_automatic_agent_only_show_a_hint(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("left", "up")
        await pilot.pause()
        assert screen.phase == "ready" and screen.live.headings == [None, None]
        assert "moves by itself" in str(screen.query_one("#message").render()), "on the message line, no notice box"
        await pilot.press("D")  # Shift / Caps Lock work too
        assert screen.phase == "running" and screen.live.headings[0] == "right"


async def test_the_last_key_inside_a_tick_wins_and_there_is_no_queue(data_dir):
    app = play_app(data_dir, "joint")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d", "s", "d", "down", "left")
        app.advance(1)
        t = screen.live.ticks[0]
        assert t.actions == ("right", "left")
        app.advance(1)
        assert screen.live.ticks[1].actions == ("right", "left"), "headings stay latched"


async def test_restart_keeps_the_partial_demonstration_as_abandoned(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(3)
        await pilot.press("r")
        await pilot.pause()
        demos = screen.game.current_round.demonstrations
        assert [d.status for d in demos] == ["abandoned"] and len(demos[0].ticks) == 3
        assert screen.phase == "ready" and screen.game.demonstrations_needed == 5
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["games"][0]["rounds"][0]["demonstrations"][0]["status"] == "abandoned"


async def test_a_demonstration_over_the_time_limit_times_out_and_is_repeated(data_dir):
    app = play_app(data_dir, time_limit_s=1.0)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("w")  # up: 6 px to the map's edge in 3 ticks, then push against it
        app.advance(50)  # 1 s at 20 ms
        await pilot.pause()
        demos = screen.game.current_round.demonstrations
        assert [d.status for d in demos] == ["timed_out"]
        # 47 ticks pushing on the edge, one hit: `play` counts bumps per hit, as the paper does
        assert len(demos[0].ticks) == 50 and sum(t.bumped[0] for t in demos[0].ticks) == 47
        assert demos[0].metrics.bumps[0] == 1 and demos[0].bump_count == "hit"
        assert screen.phase == "ready" and screen.game.demonstrations_needed == 5


async def test_pause_stops_the_clock(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(2)
        assert footer_keys(screen)["p"] == "Pause"
        await pilot.press("p")
        app.advance(5)
        assert len(screen.live.ticks) == 2
        await pilot.pause()
        assert footer_keys(screen)["p"] == "Resume"  # (it said Pause while paused)
        await pilot.press("p")
        app.advance(1)
        assert len(screen.live.ticks) == 3
        await pilot.pause()
        assert footer_keys(screen)["p"] == "Pause"


async def test_m_puts_the_result_card_aside_and_back_and_enter_still_goes_on(data_dir):
    app = play_app(data_dir, demos_per_round=1)  # (one demonstration a round: the rule is the card's, not the policy's)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        while screen.phase == "ready":
            await play_keys(pilot, app, LEFT_PATH_SYMMETRIC)
        await settle(pilot, app)
        await play_rollout(pilot, app)
        card = app.screen
        assert isinstance(card, CardScreen) and "M to see the map" in str(card.query_one("#card-hint").render())
        await pilot.press("m")
        await pilot.pause()
        assert not card.query_one("#card").display and card.query_one("#peek-hint").display
        await pilot.press("m")
        await pilot.pause()
        assert card.query_one("#card").display and not card.query_one("#peek-hint").display
        await pilot.press("m", "enter")
        await pilot.pause()
        assert app.screen is not card
    # a card without peek (a round's) says nothing of M (its snapshots: unchanged)
    assert CardScreen("t", "b").hint == "Press Enter to continue"


def footer_keys(screen) -> dict[str, str]:
    """The footer's keys and what it says each does, as shown."""
    from textual.widgets._footer import FooterKey

    return {k.key: k.description for k in screen.query(FooterKey)}


async def test_quit_asks_first_and_keeps_the_partial_demonstration(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(2)
        await pilot.press("ctrl+q")
        await pilot.pause()
        assert isinstance(app.screen, QuitScreen)
        await pilot.press("n")
        await pilot.pause()
        assert app.screen is screen
        await pilot.press("ctrl+q")
        await pilot.pause()
        await pilot.press("y")
        await pilot.pause()
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["games"][0]["rounds"][0]["demonstrations"][0]["status"] == "abandoned"
    assert record["finished_at"] is None


async def test_a_too_small_terminal_says_what_size_is_needed_and_pauses(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        await pilot.press("d")
        app.advance(1)
        await pilot.resize_terminal(50, 15)
        await pilot.pause()
        assert screen.ticker.paused
        text = str(screen.query_one("#too-small").render())
        assert "40 x 20" in text and "50 x 15" in text, text  # the 8 x 10 world at 4 x 2 a cell, and 4 lines
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert not screen.ticker.paused, "manual clock: the countdown is immediate"
        app.advance(1)
        assert len(screen.live.ticks) == 2


async def test_larger_terminals_get_larger_cells_and_redraw_the_blocks(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(160, 48)) as pilot:
        screen = await start_play(pilot, app)
        maze = screen.maze
        assert maze.cell_size == (16, 5)
        await pilot.press("d")
        app.advance(8)  # 16 px: the block (x 22..40) straddles columns 0 and 1 of the map
        assert screen.live.positions[0] == (22, 6)
        wide = maze.text_lines()
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert maze.cell_size == (8, 2) and maze.region.width == 80
        small = maze.text_lines()
        assert len(small) == 16 and len(wide) == 40
        # the block is drawn at its pixel position at either scale: x 22..40 px is 11.7..21.3 columns
        # at 16 a cell, 5.9..10.7 at 8 a cell
        assert {x for line in wide for x, c in enumerate(line) if c == "█"} == set(range(12, 21))
        drawn = {x for line in small[:2] for x, c in enumerate(line) if c not in (" ", WALL) and x < 40}
        assert min(drawn) in (5, 6) and max(drawn) in (10, 11)


async def test_participant_ids_with_markup_are_refused_and_shown_literally(data_dir):
    app = study_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        inp = app.screen.query_one("#participant")
        inp.value = "[bold]x[/]"
        await pilot.click("#start")
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        assert "That id cannot be used" in str(app.screen.query_one("#pid-error").render())
        assert session_files(data_dir) == []


async def test_survey_text_with_markup_is_shown_and_stored_literally(data_dir):
    app = study_app(data_dir, participant="lit")
    literal = "[bold]hard[/] [link=https://example.org]x[/link]"
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        app.start_flow(at="survey", participant="lit")
        await pilot.pause()
        survey = app.screen
        for k in range(2):
            survey.query_one(f"#rating{k}").focus()
            await pilot.press("4")
        box = survey.query_one("#comment0")
        box.focus()
        await pilot.press(*typed(literal))
        assert box.value == literal
        await pilot.pause()
        shown = app.export_screenshot().replace("&#160;", " ")
        assert "[bold]hard[/]" in shown
        await pilot.click("#submit")
        await pilot.pause()
    record = json.loads(session_files(data_dir)[0].read_text())
    assert literal in record["survey"]["comments"].values()


async def test_the_default_is_the_pixel_world_at_20_ms(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        assert screen.study.tick_ms == 20 and screen.ticker.period_ms == 20
        assert screen.world.pixels and screen.maze.cell_size == (8, 2), "8 x 10 cells fill 80 columns"
        await pilot.press("d")
        app.advance(15)  # 15 ticks of 2 px: one cell
        assert screen.live.positions[0] == (36, 6)
        assert [t.t_ms for t in screen.live.ticks] == [20.0 * k for k in range(1, 16)]
        # every tick moved the block on screen
        seen = set()
        for _ in range(10):
            app.advance(1)
            seen.add("\n".join(screen.maze.text_lines()))
        assert len(seen) >= 5
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["settings"]["tick_ms"] == 20 and record["settings"]["motion"] == "pixels"


async def test_the_cells_model_and_its_tick_from_the_config(data_dir):
    app = play_app(data_dir, motion="cells")
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await start_play(pilot, app)
        assert screen.ticker.period_ms == 100 and not screen.world.pixels
        assert screen.maze.cell_size == (8, 2)
        await pilot.press("d")
        app.advance(2)
        assert screen.live.positions[0] == (0, 2)
        line = screen.maze.text_lines()[0]
        assert line[16:24] == "█" * 8, "a block fills its cell"
    record = json.loads(session_files(data_dir)[0].read_text())
    assert record["settings"]["tick_ms"] == 100 and record["settings"]["motion"] == "cells"


async def five_demonstrations(pilot, app):
    """Round 1 of BIBR on symmetric: the left block's shortest way, five times, then learning."""
    screen = await start_play(pilot, app)
    for _ in range(5):
        assert screen.phase == "ready"
        await play_keys(pilot, app, LEFT_PATH_SYMMETRIC)
    demos = screen.game.rounds[0].demonstrations
    assert [d.status for d in demos] == ["complete"] * 5
    assert demos[0].metrics.steps[0] == 207 and demos[0].metrics.turns[0] == 4
    assert screen.phase == "rollout"
    return screen


async def test_the_rollout_is_animated_with_trails_in_real_time(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await five_demonstrations(pilot, app)
        ep = screen.rollout_ep
        n = len(ep.ticks)
        assert rollout_stride(n, 20) == 1, "a rollout of under 10 s is shown in real time"
        app.advance(n // 2)
        maze = screen.maze
        assert maze.positions == ep.ticks[n // 2].positions
        half = "".join(maze.text_lines())
        assert "░" in half and maze.trails and all(a == 0 for a, _, _ in maze.trails), "only the left block moved"
        await play_rollout(pilot, app)
        card = app.screen
        assert isinstance(card, CardScreen)
        assert "▓" in "".join(maze.text_lines()) and "▒" in "".join(maze.text_lines())
        # the HUD's last counts are the whole rollout's
        stats = str(screen.query_one("#hud-stats").render())
        m = ep.metrics
        assert f"Left, done: {m.steps[0]}/{m.turns[0]}/{m.bumps[0]}" in stats, stats
        assert f"Right, waits: {m.steps[1]}/{m.turns[1]}/{m.bumps[1]}" in stats and "(steps/turns/bumps)" in stats
        assert m.steps[1] == ep.horizon, "the waiting block's steps run to the horizon"


def trails_of(world, ep, upto):
    """The trails the first ``upto`` ticks of a rollout leave: (agent, shade, rect before the move)."""
    n = len(ep.ticks)
    out = []
    for j, t in enumerate(ep.ticks[:upto]):
        after = ep.ticks[j + 1].positions if j + 1 < n else ep.final_positions
        for i in (0, 1):
            if t.positions[i] != after[i]:
                out.append((i, min(2, 3 * j // n), world.rect(t.positions[i])))
    return out


async def test_a_long_rollout_is_shown_several_ticks_a_frame_and_enter_skips(data_dir, monkeypatch):
    # 1 s at most: the ~200-tick rollout (4 s of game time) goes 5 ticks a frame
    monkeypatch.setattr(animation, "ROLLOUT_MAX_S", 1.0)
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await five_demonstrations(pilot, app)
        ep = screen.rollout_ep
        n = len(ep.ticks)
        stride = rollout_stride(n, 20)
        assert stride == -(-n * 20 // 1000) and stride > 1
        assert f"at {stride}x speed" in str(screen.query_one("#message").render())
        app.advance(3)
        assert screen.maze.positions == ep.ticks[3 * stride].positions
        # each shown tick left its trail (the rect of every block that moved in it), none skipped
        assert screen.maze.trails == trails_of(screen.world, ep, 3 * stride)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, CardScreen) and screen.phase == "result"
        assert screen.maze.positions == ep.final_positions
        assert screen.maze.trails == trails_of(screen.world, ep, n)


def test_rollouts_are_at_most_about_10_seconds():
    assert rollout_stride(250, 20) == 1  # 5 s: real time
    assert rollout_stride(500, 20) == 1
    assert rollout_stride(501, 20) == 2
    assert rollout_stride(1800, 20) == 4  # the bundled maps' horizon: 36 s shown in 9 s
    assert rollout_stride(800, 100) == 8  # cells model, 100 ms
    for n in (1, 37, 499, 1234, 1800, 3000):
        frames = -(-n // rollout_stride(n, 20))
        assert frames * 20 <= 10_000


async def test_help_and_instructions_describe_the_pixel_world(data_dir):
    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, InstructionsScreen)
        preview = app.screen.query_one(MazeView)
        assert preview.world.pixels and preview.cell_size == (4, 2), "the smallest game scale, beside the text"
        assert app.screen.query_one("#instr-top").styles.layout.name == "horizontal"
        keymap = str(app.screen.query_one("#keymap").render())
        for words in ("solid blue", "shaded yellow", "constant speed", "140 ms", "narrow corridor"):
            assert words in keymap, words
        await pilot.press("enter")
        await pilot.pause()
        card = str(app.screen.query_one("#card-body").render())
        assert "constant speed" in card and "solid blue" in card
        await pilot.press("enter")
        await pilot.pause()
        await pilot.press("question_mark")
        await pilot.pause()
        assert isinstance(app.screen, HelpScreen)
        text = " ".join(str(app.screen.query_one("#card-body").render()).split())
        for words in ("solid blue", "constant speed", "140 ms", "╭──╮", "┌──┐"):
            assert words in text, words
        # BIBR's first round teaches the left block: the arrows steer nothing, and Help says so
        assert "W A S D steer the left block (solid blue ███)" in text
        assert "arrow keys nothing: the computer steers the right block now" in text and "shaded yellow" not in text


@pytest.mark.parametrize("taught, left, right", [
    (None, "steer the left block (solid blue", "steer the right block (shaded yellow"),
    ((0, 1), "steer the left block (solid blue", "steer the right block (shaded yellow"),
    ((0,), "steer the left block (solid blue", "nothing: the computer steers the right block now"),
    ((1,), "nothing: the computer steers the left block now", "steer the right block (shaded yellow"),
])
def test_help_names_what_each_hand_steers_this_round(taught, left, right):
    """Joint rounds (and no round) give each hand its block; a BIBR round gives the untaught block's hand
    nothing to steer, and Help says that the computer steers that block (a participant who pressed the
    other hand's keys read 'steer the right block' there)."""
    rows = [line for line in help_text(load_map(bundled_map_paths()["symmetric"]), 20.0, taught=taught).splitlines()
            if line.startswith(("  W A S D", "  arrow keys"))]
    assert len(rows) == 2 and left in rows[0] and right in rows[1], rows
    assert all(len(line) <= 66 for line in rows), "one line each in the card's 66 columns"


async def test_how_to_play_and_help_say_there_is_more_below_until_it_is_seen(data_dir):
    """At 80 x 24 How to play and Help end below the fold (the bump rule, the keys' summary): the line
    under the text and the card's border say so, and stop saying it once the end is in view; at 160 x 48
    everything fits and nothing is said (a newcomer read the scroll bar's thumb as a stray glyph)."""
    def begin_line():
        return str(app.screen.query_one("#begin").render())

    app = play_app(data_dir)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, InstructionsScreen)
        assert begin_line() == "More below: Down or Page Down. Press Enter to begin."
        await pilot.press("end")
        await pilot.pause()
        assert begin_line() == "Press Enter to begin."
        await pilot.press("home")
        await pilot.pause()
        assert begin_line().startswith("More below")
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("question_mark")
        await pilot.pause()
        card = app.screen.query_one("#card")
        assert isinstance(app.screen, HelpScreen) and card.border_subtitle == "More below: Down · Enter, ? or Esc: close"
        card.scroll_end(animate=False)
        await pilot.pause()
        assert card.border_subtitle == "Enter, ? or Esc: close"
    app = play_app(data_dir)
    async with app.run_test(size=(160, 48)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, InstructionsScreen) and begin_line() == "Press Enter to begin."
        await pilot.press("enter", "enter")
        await pilot.pause()
        await pilot.press("question_mark")
        await pilot.pause()
        assert app.screen.query_one("#card").border_subtitle == "Enter, ? or Esc: close"


async def test_a_protocol_without_consent_text_shows_no_consent_heading_and_a_plain_start(data_dir):
    """A protocol file may leave consent out (docs/protocols.md): the welcome then has no "Consent" heading
    over nothing, and its button says "Start", not "I agree"; one demonstration a round is singular."""
    from bibr_tui.study.protocol import parse_protocol

    proto = parse_protocol('name = "tiny"\nconditions = ["joint"]\n[defaults]\ndemos_per_round = 1\n'
                           'max_rounds = 1\n[[games]]\nlabel = "one"\nmap = "symmetric"\n')
    app = study_app(data_dir, protocol=proto, condition="joint")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        assert not app.screen.query("#consent")
        assert "Consent" not in [str(s.render()) for s in app.screen.query(".heading")]
        assert str(app.screen.query_one("#start").label) == "Start"
        await pilot.click("#start")
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, CardScreen)
        text = " ".join(str(s.render()) for s in app.screen.query("Static"))
        assert "Give 1 demonstration:" in text


async def test_the_bundled_consent_is_agreed_to(data_dir):
    async with study_app(data_dir).run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert app_consent(pilot.app).startswith("This is a study of how people teach two robot arms")
        assert str(pilot.app.screen.query_one("#start").label) == "I agree — start"


def app_consent(app) -> str:
    return str(app.screen.query_one("#consent").render())
