"""Translations (issue 28): the catalogues hold every marked string, each shipped language translates all
of them (with the same ``{placeholders}``), the compiled ``.mo`` files are those of the ``.po`` files, and an
unknown language is one line."""

from __future__ import annotations

import gettext
import re
from pathlib import Path

import pytest
from babel.messages.extract import extract_from_dir
from babel.messages.pofile import read_po

import bibr_tui
from bibr_tui.errors import KeyMapError
from bibr_tui.i18n import DOMAIN, LANGUAGES, LOCALE_DIR, check_language, translations

ROOT = Path(bibr_tui.__file__).resolve().parent.parent
SHIPPED = [lang for lang in LANGUAGES if lang != "en"]


def extracted() -> set[str]:
    """The msgids that ``pybabel extract -F babel.cfg`` finds now (babel.cfg's mapping, read here)."""
    cfg = (ROOT / "babel.cfg").read_text()
    patterns = re.findall(r"^\[python: (.+)\]$", cfg, re.M)
    assert patterns == ["bibr_tui/**.py"], cfg
    return {msg[2] if isinstance(msg[2], str) else tuple(msg[2][:2])
            for msg in extract_from_dir(str(ROOT), method_map=[("bibr_tui/**.py", "python")])
            if msg[2]}


def msgid(m):
    """A catalogue entry's id: the string, or (singular, plural)."""
    return m.id if isinstance(m.id, str) else tuple(m.id)


def catalogue(path: Path):
    with path.open(encoding="utf-8") as f:
        return read_po(f)


def test_the_template_holds_every_marked_string():
    """A string newly marked _() or N_() without `pybabel extract` (docs/app.md, "Languages") fails here."""
    pot = {msgid(m) for m in catalogue(LOCALE_DIR / f"{DOMAIN}.pot") if m.id}
    found = extracted()
    assert found - pot == set(), "marked but not in bibr_tui/locale/bibr_tui.pot: run pybabel extract"
    assert pot - found == set(), "in the template but no longer in the code"


@pytest.mark.parametrize("lang", SHIPPED)
def test_every_shipped_catalogue_is_complete(lang):
    po = catalogue(LOCALE_DIR / lang / "LC_MESSAGES" / f"{DOMAIN}.po")
    pot = {msgid(m) for m in catalogue(LOCALE_DIR / f"{DOMAIN}.pot") if m.id}
    translated = {msgid(m): m for m in po if m.id}
    assert set(translated) == pot, f"{lang}: missing {sorted(pot - set(translated), key=str)[:5]}"
    for key, m in translated.items():
        assert not m.fuzzy, (lang, key)
        source = key[0] if isinstance(key, tuple) else key
        for msgstr in (m.string if isinstance(m.string, (list, tuple)) else [m.string]):
            assert msgstr.strip(), f"{lang}: {key!r} has no translation"
            assert sorted(re.findall(r"\{\w*\}", source)) == sorted(re.findall(r"\{\w*\}", msgstr)), (lang, key)
            for glyph in ("███", "▓▓▓", "┌──┐", "╭──╮", "╱╱╱"):  # the legend's swatches stay as the maze draws them
                assert (glyph in source) == (glyph in msgstr), (lang, key)


@pytest.mark.parametrize("lang", SHIPPED)
def test_the_compiled_catalogue_is_the_po_file(lang):
    po = catalogue(LOCALE_DIR / lang / "LC_MESSAGES" / f"{DOMAIN}.po")
    mo = gettext.translation(DOMAIN, LOCALE_DIR, languages=[lang])
    for m in po:
        if isinstance(m.id, str) and m.id:
            assert mo.gettext(m.id) == m.string, (lang, m.id)
        elif m.id:  # plural forms: one (French: 0 and 1) and many
            assert mo.ngettext(m.id[0], m.id[1], 1) == m.string[0]
            assert mo.ngettext(m.id[0], m.id[1], 5) == m.string[-1], (lang, m.id)  # (the "other" form)
    assert isinstance(translations(lang), gettext.GNUTranslations)


def test_strings_marked_twice_say_the_same():
    from bibr_tui.records.store import PARTICIPANT_RULE
    from bibr_tui.study import protocol
    from bibr_tui.ui.screens import survey, welcome

    assert welcome.PARTICIPANT_RULE_TEXT == PARTICIPANT_RULE
    assert (survey.DEFAULT_QUESTION, survey.DEFAULT_COMMENT) == (protocol.DEFAULT_QUESTION, protocol.DEFAULT_COMMENT)


def test_an_unknown_language_is_one_line():
    with pytest.raises(KeyMapError, match=r"^unknown language 'it' \(known: en, fr, de\)$"):
        check_language("it")
    assert check_language(" FR ") == "fr"


def test_the_blocks_words_are_marked_as_world_blocks_spells_them():
    from bibr_tui.ui import texts
    from bibr_tui.world.blocks import BLOCKS

    assert texts.BLOCK_WORDS == (BLOCKS[0].name, BLOCKS[1].name, BLOCKS[0].colour_words, BLOCKS[1].colour_words)


def test_the_colour_words_of_blocks_c_and_d_are_marked_as_world_blocks_spells_them():
    from bibr_tui.ui import texts
    from bibr_tui.world.blocks import BLOCKS

    assert texts.MORE_COLOUR_WORDS == (BLOCKS[2].colour_words, BLOCKS[3].colour_words)


def test_the_replay_viewer_names_every_outcome_and_state_it_can_show():
    """The thanks screen opens the replay for the participant: every episode outcome (records/episodes.py's
    statuses and end reasons) and timeline state has its marked word, so none stays English."""
    from bibr_tui.ui.screens import replay
    from bibr_tui.world.episode import DEMO_STATUSES, ROLLOUT_STATUSES

    assert set(DEMO_STATUSES) | set(ROLLOUT_STATUSES) | {"loop", "horizon"} <= set(replay.OUTCOME_WORDS)
    assert replay.outcome_text("failure (loop)") == "failure (loop)"  # (English: as recorded)
    assert replay.outcome_text("timed out") == "timed out"
    assert set(replay.ROLES) == {"human", "policy", "hold", "done", "arbitrary"}
