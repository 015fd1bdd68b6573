"""The participant's screens in their language: gettext, with the catalogues of ``bibr_tui/locale``.

Every sentence a participant reads goes through :func:`_` (or is marked with :func:`N_` where it is
defined and translated where it is shown); ``pybabel extract -F babel.cfg`` finds them (docs/app.md,
"Languages"). The researcher's command line stays English. The language is the app's, set once per
session (:func:`set_language`): a protocol's ``language = "fr"`` or ``--lang fr``.

This module imports nothing of the project but the errors, so every layer may mark its strings.
"""

from __future__ import annotations

import gettext
from pathlib import Path

from bibr_tui.errors import KeyMapError

DOMAIN = "bibr_tui"
LOCALE_DIR = Path(__file__).resolve().parent / "locale"
#: the languages a session can be run in (English is the source; fr and de are shipped catalogues)
LANGUAGES = ("en", "fr", "de")
LANGUAGE_NAMES = {"en": "English", "fr": "French", "de": "German"}

_active: gettext.NullTranslations = gettext.NullTranslations()
_language = "en"


def check_language(name) -> str:
    """A language's code (``"fr"``); :class:`~bibr_tui.errors.KeyMapError` (one line, exit 2) otherwise."""
    code = name.strip().lower() if isinstance(name, str) else None
    if code not in LANGUAGES:
        raise KeyMapError(f"unknown language {name!r} (known: {', '.join(LANGUAGES)})")
    return code


def translations(language: str) -> gettext.NullTranslations:
    """The catalogue of ``language`` (English: none; the strings are the source). A shipped catalogue
    that is missing is an error, not a quiet fall back to English."""
    if check_language(language) == "en":
        return gettext.NullTranslations()
    return gettext.translation(DOMAIN, LOCALE_DIR, languages=[language])


def set_language(language: str) -> None:
    """Every later :func:`_` in ``language``."""
    global _active, _language
    _active, _language = translations(language), check_language(language)


def language() -> str:
    return _language


def _(message: str) -> str:
    """``message`` in the session's language."""
    return _active.gettext(message)


def ngettext(singular: str, plural: str, n: int) -> str:
    return _active.ngettext(singular, plural, n)


#: languages that write a decimal comma
DECIMAL_COMMA = ("fr", "de")


def decimal(text: str) -> str:
    """A number already formatted (``"0.3"``) as the session's language writes it (``"0,3"``)."""
    return text.replace(".", ",") if _language in DECIMAL_COMMA else text


def N_(message: str) -> str:
    """Marks ``message`` for extraction where it is defined; :func:`_` translates it where it is shown."""
    return message
