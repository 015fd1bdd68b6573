"""The app's stylesheet in two files (issue 27 item 4: less before the first frame). ``app.tcss`` holds the
first screens' rules (welcome, key calibration, instructions: the screens marked ``APP_CSS_ONLY``) and
Textual parses it before the first frame; ``screens.tcss`` holds the other screens' rules and
``BibrApp.push_screen`` adds it when the first of them is pushed. Its rules come after app.tcss's, where
some came before in the one file of before: that changes no style only while no rule of one file and rule
of the other set the same property of one node with the same specificity. The first test holds every such
pair to a reason (a node has one id; the others are named), so a rule added to either file that could
change a style by the order fails here. And no rule of screens.tcss may match a node of a first screen,
which is drawn without it."""

from __future__ import annotations

from pathlib import Path

import pytest
from textual.app import App
from textual.css.match import match
from textual.css.model import SelectorType
from textual.css.stylesheet import Stylesheet

from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui import app as ui_app
from bibr_tui.ui.screens.keys_calibration import KeyCalibrationScreen
from bibr_tui.ui.screens.modals import CardScreen, QuitScreen
from bibr_tui.ui.screens.welcome import InstructionsScreen, WelcomeScreen
from helpers import make_app

UI = Path(ui_app.__file__).parent

#: pairs (app.tcss selector, screens.tcss selector) of equal specificity that set a property in common,
#: whose last parts do not name two different ids, and why the order of the two files decides nothing
SAME_SPECIFICITY = {
    **{("Screen", name): "the modal screen's own background wins, as in one file: screens.tcss comes later"
       for name in ("CardScreen", "HelpScreen", "QuitScreen", "SaveFailedScreen")},
    (".heading", ".question"): "no node has both classes (the survey's questions are Verticals of their own)",
    (".para", ".question"): "no node has both classes",
    ("#session-buttons Button", "#card-buttons Button"): "the welcome screen's buttons, a dialog's buttons: "
                                                         "no Button is inside both",
}


def rules(name: str):
    sheet = Stylesheet(variables=App().get_css_variables())
    sheet.add_source((UI / name).read_text(encoding="utf-8"), read_from=(str(UI / name), ""))
    sheet.parse()
    return sheet.rules


def properties(rule) -> set[str]:
    return {key for key, *_ in rule.styles.extract_rules((0, 0, 0))}


def test_no_two_rules_of_the_two_files_compete_for_one_node():
    unexplained, seen = [], set()
    for first in rules("app.tcss"):
        for a in first.selector_set:
            for later in rules("screens.tcss"):
                for b in later.selector_set:
                    if a.specificity != b.specificity or not properties(first) & properties(later):
                        continue
                    last_a, last_b = a.selectors[-1], b.selectors[-1]
                    if last_a.type == last_b.type == SelectorType.ID and last_a.name != last_b.name:
                        continue  # a node has one id
                    seen.add((a.css, b.css))
                    if (a.css, b.css) not in SAME_SPECIFICITY:
                        unexplained.append((a.css, b.css, sorted(properties(first) & properties(later))))
    assert unexplained == []
    assert seen == set(SAME_SPECIFICITY)  # (a reason for a pair that no longer exists goes too)


def test_the_two_files_hold_what_one_file_held():
    """Every selector in exactly one of the two files: the first screens' in app.tcss."""
    first = {s.css for r in rules("app.tcss") for s in r.selector_set}
    later = {s.css for r in rules("screens.tcss") for s in r.selector_set}
    assert not first & later
    assert {"#instructions", "#instr-top", "#begin", "#welcome", "#participant", "Screen"} <= first
    assert {"#hud-title", "#card", "CardScreen", ".question", "#summary"} <= later


def sources(app) -> set[str]:
    return {Path(path).name for path, _ in app.stylesheet.source if path.endswith(".tcss")}


async def test_play_parses_app_tcss_only_until_the_game_screen(data_dir):
    app = make_app(protocol=play("symmetric", "bibr"), condition="bibr", data_dir=data_dir, skip_welcome=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, InstructionsScreen)
        assert sources(app) == {"app.tcss"}
        await pilot.press("enter")  # the game's first card
        await pilot.pause()
        assert isinstance(app.screen, CardScreen)
        assert sources(app) == {"app.tcss", "screens.tcss"}
        assert app.screen.query_one("#card").styles.width.value == 72  # a rule of screens.tcss applied


async def test_a_dialog_on_the_welcome_screen_has_its_rules(data_dir):
    app = make_app(protocol=factorial(), data_dir=data_dir, seed=3)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen) and sources(app) == {"app.tcss"}
        await pilot.press("ctrl+q")
        await pilot.pause()
        assert isinstance(app.screen, QuitScreen) and sources(app) == {"app.tcss", "screens.tcss"}
        assert app.screen.styles.align_horizontal == "center"  # CardScreen, HelpScreen, QuitScreen, ... rule



def later_rules_matching(screen) -> list[str]:
    """The selectors of screens.tcss that match the screen or one of its nodes."""
    later = rules("screens.tcss")
    nodes = [screen, *screen.walk_children(with_self=False)]
    return sorted({s.css for node in nodes for rule in later for s in rule.selector_set if match([s], node)})


@pytest.mark.parametrize("first", ["welcome", "key calibration", "instructions"])
async def test_no_rule_of_screens_tcss_matches_a_node_of_a_first_screen(data_dir, first):
    if first == "welcome":
        app, kind = make_app(protocol=factorial(), data_dir=data_dir, seed=3), WelcomeScreen
    else:
        app = make_app(protocol=play("symmetric", "bibr"), condition="bibr", data_dir=data_dir, skip_welcome=True,
                       calibrate_keys=first == "key calibration")
        kind = KeyCalibrationScreen if first == "key calibration" else InstructionsScreen
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, kind) and kind.APP_CSS_ONLY
        assert sources(app) == {"app.tcss"}
        assert len(list(app.screen.walk_children())) > 5
        assert later_rules_matching(app.screen) == []
