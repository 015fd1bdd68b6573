"""The participant's screens in French (and German, issue 28): no English sentence is left on them — a participant-facing
string that is not marked for translation (or not translated) shows up here as English words on a French
screen. The screens are read from the app's own screenshot, everything a participant sees."""

from __future__ import annotations

import html
import re
from dataclasses import replace

import pytest

from bibr_tui.i18n import set_language
from bibr_tui.study.protocol import factorial, play
from bibr_tui.ui.keyinput import set_keymap
from bibr_tui.world.keymaps import AZERTY, QWERTY
from helpers import make_app

#: words of English sentences that French ones do not use (data such as map names is not among them)
ENGLISH = re.compile(r"\b(the|and|you|your|press|with|block|blocks|keys?|round|steer|quit|help|continue|begin|"
                     r"start|submit|please|game|games|what|how|why|this|that|is|are|of|to|for|or|"
                     r"The|You|Your|Press|Please|How|Why|What|This|That|Game|Round|Help|Quit|Submit|Continue|"
                     r"Begin|Keys|Left|Right|Rollout|Learning|Next)\b")  # (case matters: German writes "Block")


@pytest.fixture(autouse=True)
def back_to_english():
    yield
    set_language("en")
    set_keymap(QWERTY)


def screen_text(app) -> str:
    svg = app.export_screenshot()
    return html.unescape(" ".join(re.findall(r">([^<>]*)</text>", svg))).replace("\xa0", " ")


def english_in(text: str) -> list[str]:
    """The English words of ``text``, its file paths left out (a session file's path is data)."""
    text = " ".join(word for word in text.split() if "/" not in word or " " in word)
    return sorted(set(m.group(0) for m in ENGLISH.finditer(text)))


def french_app(data_dir, **kw):
    base = dict(protocol=play("symmetric", "bibr"), data_dir=data_dir, seed=5, participant="fr", condition="bibr",
                skip_welcome=True, language="fr", keys=AZERTY)
    return make_app(**{**base, **kw})


async def test_the_welcome_and_instructions_in_french(data_dir):
    consent = "En continuant, vous acceptez que vos démonstrations soient enregistrées."  # (the protocol's own)
    app = french_app(data_dir, protocol=replace(factorial(), consent=consent), skip_welcome=False, kiosk=True,
                     participant=None)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        welcome = screen_text(app)
        assert "Identifiant de participant" in welcome and english_in(welcome) == []
        await pilot.press("ctrl+q")  # the quit dialog, before anything is recorded
        await pilot.pause()
        assert "Quitter bibr-tui" in screen_text(app) and english_in(screen_text(app)) == []
        await pilot.press("n")
        await pilot.pause()
        await pilot.press("enter")  # start
        await pilot.pause()
        instructions = screen_text(app)
        assert "Comment jouer" in instructions and "Z Q S D" in instructions
        assert english_in(instructions) == []


async def test_the_calibration_survey_and_thanks_in_french(data_dir):
    app = french_app(data_dir, protocol=factorial(), calibrate_keys=True, keys=None)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        calibration = screen_text(app)
        assert "majeur gauche" in calibration and english_in(calibration) == []
        app.start_flow(at="survey", participant="fr-survey")
        await pilot.pause()
        survey = screen_text(app)
        assert "Questionnaire final" in survey and english_in(survey) == []
        app.start_flow(at="thanks", participant="fr-thanks")
        await pilot.pause()
        thanks = screen_text(app)
        assert "Merci" in thanks and english_in(thanks) == []


async def test_the_instructions_and_survey_in_german_too(data_dir):
    from bibr_tui.world.keymaps import QWERTZ

    app = french_app(data_dir, protocol=factorial(), language="de", keys=QWERTZ, participant="de")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        instructions = screen_text(app)
        assert "Spielanleitung" in instructions and "W A S D" in instructions
        assert english_in(instructions) == []
        app.start_flow(at="survey", participant="de-survey")
        await pilot.pause()
        survey = screen_text(app)
        assert "Abschlussfragebogen" in survey and english_in(survey) == []


async def test_a_game_its_cards_and_help_in_french(data_dir):
    from ui_driver import game_screen, press

    app = french_app(data_dir, protocol=play("symmetric", "joint"), condition="joint", manual_clock=True)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await pilot.press("enter")  # instructions
        await pilot.pause()
        card = screen_text(app)
        assert "manche 1 sur" in card and english_in(card) == []
        await pilot.press("enter")  # the round card
        await pilot.pause()
        ready = screen_text(app)
        assert "Appuyez sur Z Q S D et les flèches pour commencer" in ready and english_in(ready) == []
        await press(pilot, app, ["d", "left"])
        app.advance(5)
        await pilot.pause()
        running = screen_text(app)
        assert "Gauche, vous" in running and english_in(running) == []
        await pilot.press("question_mark")
        await pilot.pause()
        helped = screen_text(app)
        assert "Comment ça marche" in helped and english_in(helped) == []
        await pilot.press("escape")
        await pilot.pause()
        await pilot.press("p")
        await pilot.pause()
        paused = screen_text(app)
        assert "En pause" in paused and english_in(paused) == []
        assert game_screen(app).live is not None


async def test_a_three_block_game_taught_by_groups_and_its_replay_in_french(data_dir):
    """Games of 3 or 4 blocks have their own sentences (the round card's taught and waiting blocks, the
    result card's "2 of 3 blocks …", the HUD), and the thanks screen's replay is the participant's too:
    each screen of a 3-block game taught two blocks at a time, then the replay list and a replay, in French."""
    from bibr_tui.study.game import GameSettings
    from bibr_tui.study.protocol import GameSpec, Protocol
    from bibr_tui.ui.screens.modals import CardScreen
    from bibr_tui.ui.screens.replay import EpisodeListScreen, ReplayScreen
    from bibr_tui.ui.screens.survey import SurveyScreen, ThanksScreen
    from ui_driver import game_screen, play_demonstration, play_rollout, settle

    settings = GameSettings(motion="cells", demos_per_round=1, max_rounds=2, stop_on_success=False)
    protocol = Protocol("groups", (GameSpec("trio", "trio-cells", "participant", settings=settings),),
                        conditions=("ibr-k2",), language="fr")
    # (QWERTY: the scripted demonstrator's keys are the roles' QWERTY keys)
    app = french_app(data_dir, protocol=protocol, condition="ibr-k2", participant="fr-trio", manual_clock=True,
                     keys=QWERTY)
    seen: dict[str, str] = {}
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        seen["instructions"] = screen_text(app)
        await pilot.press("enter")
        await pilot.pause()
        screen = game_screen(app)
        for r in (1, 2):
            assert isinstance(app.screen, CardScreen)
            seen[f"round card {r}"] = screen_text(app)
            await pilot.press("enter")
            await pilot.pause()
            seen[f"ready {r}"] = screen_text(app)
            n = 0
            while screen.phase == "ready":
                await play_demonstration(pilot, app, seed=3 + 100 * (r - 1) + n)
                n += 1
            await settle(pilot, app)
            seen[f"rollout {r}"] = screen_text(app)
            await play_rollout(pilot, app)
            seen[f"result card {r}"] = screen_text(app)
            await pilot.press("enter")
            await pilot.pause()
        assert screen.phase == "over" and isinstance(app.screen, SurveyScreen)
        seen["survey"] = screen_text(app)
        app.screen.query_one("#rating0").focus()
        await pilot.press("3")
        await pilot.click("#submit")
        await pilot.pause()
        assert isinstance(app.screen, ThanksScreen)
        seen["thanks"] = screen_text(app)

        async def then(name, screen_type, *keys):
            await pilot.press(*keys)
            await pilot.pause()
            assert isinstance(app.screen, screen_type), (name, app.screen)
            seen[name] = screen_text(app)

        await then("replay list", EpisodeListScreen, "v")
        await then("replay", ReplayScreen, "enter")
        await then("replay end", ReplayScreen, "end")
        await then("replay list again", EpisodeListScreen, "escape")
        await then("rollout replay", ReplayScreen, "down", "enter")  # the first round's rollout of three forests
        assert app.screen.episode.kind == "rollout"
        await then("rollout replay end", ReplayScreen, "end")
        assert "blocs sur 3" in seen["rollout replay end"] or "Aucun bloc" in seen["rollout replay end"] \
            or "Les 3 blocs" in seen["rollout replay end"]
    english = {name: english_in(text) for name, text in seen.items() if english_in(text)}
    assert english == {}, {name: (english[name], seen[name][:400]) for name in english}
