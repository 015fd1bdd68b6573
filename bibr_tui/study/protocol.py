"""Study protocols: which games a participant plays, in which order, with which method.

A protocol is a TOML file (format: docs/protocols.md). Bundled:

- ``factorial`` — Experiment 2 (§V-C): a practice round on the symmetric layout,
  then the symmetric and the asymmetric game in random order, one method per
  participant drawn with equal probability, 5 demonstrations per round, at most
  5 rounds, a game ending on a successful rollout, an exit survey;
- ``pilot`` — Experiment 1 (§V-B): the ``pilot`` map, every participant plays
  both methods in random order, 6 rounds × 5 demonstrations, no early stop
  (condition ``within``).

``bibr-tui play`` builds a one-game protocol with :func:`play`.

A condition is a method of two blocks (``bibr``, ``joint``) or a group size of teaching by groups
(``ibr-k1``, ``ibr-k2``: a game whose method is ``participant`` becomes ``ibr`` with that
``group_size``; docs/multilateral.md).
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NoReturn

from bibr_tui.errors import BibrError, ConditionError, NotRegularFile, ProtocolError, ProtocolNotFound, UnsafeInput
from bibr_tui.safe_io import loads_toml, read_regular
from bibr_tui.study.game import METHODS, TWO_BLOCK_METHODS, GameSettings, check_method
from bibr_tui.study.seeds import derive
from bibr_tui.world.keymaps import KeyMap

ASSIGNMENTS = ("random", "balanced")
METHOD_RULES = ("participant", *METHODS)
#: teaching by groups as a condition: ``ibr-k<group size>``
IBR_CONDITIONS = {"ibr-k1": 1, "ibr-k2": 2}
#: what ``conditions`` may list (besides ``["within"]``)
CONDITION_NAMES = (*TWO_BLOCK_METHODS, *IBR_CONDITIONS)
DEFAULT_QUESTION = "How difficult was it to give the demonstrations in the {label} game?"
DEFAULT_COMMENT = "Why? (optional)"


@dataclass(frozen=True)
class GameSpec:
    label: str
    map: str
    #: "participant" (the session's condition), "bibr" or "joint"
    method: str = "participant"
    practice: bool = False
    settings: GameSettings = field(default_factory=GameSettings)
    #: "fixed" games keep their place; "shuffle" games swap places among themselves
    order: str = "fixed"


@dataclass(frozen=True)
class Protocol:
    name: str
    games: tuple[GameSpec, ...]
    description: str = ""
    survey: bool = True
    survey_question: str = DEFAULT_QUESTION
    survey_comment: str = DEFAULT_COMMENT
    consent: str = ""
    instructions: str = ""
    #: "random" (the paper: equal probability per participant) or "balanced" (permuted blocks)
    assignment: str = "random"
    #: the conditions a participant can be assigned; ("within",) when every game names its method
    conditions: tuple[str, ...] = TWO_BLOCK_METHODS
    source: str = "<builtin>"
    #: the key map (``keys = "azerty"`` or a ``[keys]`` table; world/keymaps.py); None: not named (QWERTY)
    keys: KeyMap | None = None
    #: the participant's screens' language (``language = "fr"``; bibr_tui/i18n.py)
    language: str = "en"
    #: the key calibration screen before the instructions: true, false, or "auto", the default (when neither
    #: the protocol nor ``--keys`` names the layout and the terminal does not report physical keys)
    calibrate_keys: bool | str = "auto"

    def choose_condition(self, seed: int, forced: str | None = None) -> str:
        """The paper's rule: equal probability per participant (balanced assignment: :mod:`assignment`)."""
        if forced is not None:
            if forced not in self.conditions:
                raise ConditionError(f"condition {forced!r} is not one of {', '.join(self.conditions)} "
                                 f"for protocol {self.name!r}")
            return forced
        if len(self.conditions) == 1:
            return self.conditions[0]
        return random.Random(derive(seed, "condition")).choice(self.conditions)

    def plan(self, seed: int, condition: str) -> list[GameSpec]:
        """One participant's games in playing order, methods resolved.

        Games marked ``order = "shuffle"`` are shuffled among their own places
        with a draw from the session seed (§V-C: "a random ordering of a symmetric
        and asymmetric task"); fixed games keep theirs.
        """
        games = list(self.games)
        slots = [k for k, g in enumerate(games) if g.order == "shuffle"]
        moved = [games[k] for k in slots]
        random.Random(derive(seed, "order")).shuffle(moved)
        for k, g in zip(slots, moved):
            games[k] = g
        return [resolve_method(spec, condition) for spec in games]

    @property
    def settings(self) -> GameSettings:
        """The settings of the protocol's first non-practice game (recorded in the session)."""
        main = [g for g in self.games if not g.practice] or list(self.games)
        return main[0].settings


def resolve_method(spec: GameSpec, condition: str) -> GameSpec:
    """``spec`` with its method resolved: a ``participant`` game takes the condition's (``ibr-kK``: ibr
    with group size K)."""
    if spec.method != "participant":
        return spec
    if condition in IBR_CONDITIONS:
        return replace(spec, method="ibr", settings=replace(spec.settings, group_size=IBR_CONDITIONS[condition]))
    if condition not in METHODS:
        raise ValueError(f"game {spec.label!r}: method {condition!r} is not one of {', '.join(METHODS)}")
    return replace(spec, method=condition)


# --- TOML -------------------------------------------------------------------------------------

TOP_KEYS = {"name", "description", "assignment", "conditions", "consent", "instructions", "defaults",
            "games", "survey", "keys", "language", "calibrate_keys"}
SETTING_KEYS = {"demos_per_round", "max_rounds", "stop_on_success", "aggregate_rounds", "n_estimators", "motion",
                "bibr_first", "untrained", "horizon_per_free_cell", "bump_count", "horizon_rule", "features",
                "group_size", "group_order"}
GAME_KEYS = {"label", "map", "method", "practice", "order"} | SETTING_KEYS
SURVEY_KEYS = {"enabled", "question", "comment"}
#: used with ``fullmatch`` (``$`` would let a trailing newline through: a name ends up in file names)
NAME_RE = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")
LABEL_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _-]{0,39}")
#: protocol files larger than this are refused before they are read (the bundled ones are 2-3 KB)
MAX_PROTOCOL_BYTES = 1 * 2**20


def _key_lines(text: str) -> dict[tuple[str, str], int]:
    """Line of each ``key`` in each table (``""``, ``"defaults"``, ``"games.2"``, …) of simple TOML. The
    lines of a multi-line string (a consent text) are text, never a table or a key."""
    lines: dict[tuple[str, str], int] = {}
    table = ""
    counts: dict[str, int] = {}
    open_string = ""  # the delimiter of a multi-line string still open at the end of the line before
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if open_string:
            # the closing delimiter (in a basic string, not one after a backslash)
            if (line.replace("\\\\", "").replace('\\"', "") if open_string == '"""' else line).count(open_string) % 2:
                open_string = ""
            continue
        if m := re.match(r"^\[\[\s*([A-Za-z0-9_.-]+)\s*\]\]", line):
            name = m.group(1)
            counts[name] = counts.get(name, 0) + 1
            table = f"{name}.{counts[name]}"
            lines[(table, "")] = n
        elif m := re.match(r"^\[\s*([A-Za-z0-9_.-]+)\s*\]", line):
            table = m.group(1)
            lines[(table, "")] = n
        elif m := re.match(r"^([A-Za-z0-9_-]+)\s*=", line):
            lines.setdefault((table, m.group(1)), n)
            value = line[m.end():].lstrip()
            open_string = next((d for d in ('"""', "'''") if value.startswith(d) and value.count(d) % 2), "")
        else:  # a line of a value that spans lines (an array): it may open a multi-line string too
            open_string = next((d for d in ('"""', "'''") if line.startswith(d) and line.count(d) % 2), "")
    return lines


class _Reader:
    """Reads the tables of one protocol file; every problem is a :class:`ProtocolError` at the line of
    the key (else of its table)."""

    def __init__(self, path: str, text: str):
        self.path = path
        self.where = _key_lines(text)

    def fail(self, table: str, key: str, message: str) -> NoReturn:
        w = self.where
        # the key in its table, else a table of that name (a misspelt ``[survy]``), else the table
        line = w.get((table, key)) or w.get((key, "")) or w.get((table, "")) or 1
        raise ProtocolError(self.path, line, message)

    def check_keys(self, obj: dict[str, Any], allowed: set[str], table: str, what: str) -> None:
        for k in obj:
            if k not in allowed:
                self.fail(table, k, f"unknown key {k!r} in {what} (known: {', '.join(sorted(allowed))})")

    def typed(self, obj: dict[str, Any], key: str, kind: type, table: str, default: Any = None) -> Any:
        """``obj[key]`` if it is a ``kind`` (``default`` when missing)."""
        if key not in obj:
            return default
        v = obj[key]
        if kind is int and (isinstance(v, bool) or not isinstance(v, int)):
            self.fail(table, key, f"{key} must be a whole number, not {v!r}")
        if not isinstance(v, kind):
            name = {"str": "string", "bool": "true/false"}.get(kind.__name__, kind.__name__)
            self.fail(table, key, f"{key} must be a {name}, not {v!r}")
        return v

    def one_of(self, obj: dict[str, Any], key: str, known, table: str, default: Any = None) -> Any:
        """A string setting that must be one of ``known``."""
        v = self.typed(obj, key, str, table, default)
        if v is not None and v not in known:
            self.fail(table, key, f"{key} must be one of {', '.join(known)}, not {v!r}")
        return v

    def settings(self, obj: dict[str, Any], table: str, base: GameSettings) -> GameSettings:
        """``base`` with the game settings that ``obj`` (``[defaults]`` or a game) sets."""
        from bibr_tui.learning.policy import FEATURES
        from bibr_tui.learning.rollout import HORIZON_RULES
        from bibr_tui.study.game import BIBR_FIRST, GROUP_ORDERS, UNTRAINED
        from bibr_tui.world.episode import BUMP_COUNTS
        from bibr_tui.world.motion import MOTIONS

        values = {}
        for k in ("demos_per_round", "max_rounds", "n_estimators", "horizon_per_free_cell"):
            v = self.typed(obj, k, int, table)
            if v is not None:
                if not 1 <= v <= 100:
                    self.fail(table, k, f"{k} must be between 1 and 100, not {v}")
                values[k] = v
        v = self.typed(obj, "group_size", int, table)
        if v is not None:
            if v not in (1, 2):
                self.fail(table, "group_size", f"group_size must be 1 or 2 (two hands teach at most two blocks "
                                               f"at once), not {v}")
            values["group_size"] = v
        for k in ("stop_on_success", "aggregate_rounds"):
            v = self.typed(obj, k, bool, table)
            if v is not None:
                values[k] = v
        for key, known in (("motion", MOTIONS), ("bibr_first", BIBR_FIRST), ("untrained", UNTRAINED),
                           ("bump_count", BUMP_COUNTS), ("horizon_rule", HORIZON_RULES), ("features", FEATURES),
                           ("group_order", GROUP_ORDERS)):
            v = self.one_of(obj, key, known, table)
            if v is not None:
                values[key] = v
        return replace(base, **values)


def parse_protocol(text: str, path: str = "<protocol>") -> Protocol:
    """Parse and validate a protocol; raise :class:`ProtocolError` (``PATH:LINE: message``)."""
    import tomllib

    try:
        data = loads_toml(text)  # nesting and integer digits bounded: no RecursionError, no 4,300-digit int
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise ProtocolError(path, int(m.group(1)) if m else 1, f"not valid TOML: {exc}") from None
    except UnsafeInput as exc:
        raise ProtocolError(path, 1, str(exc)) from None
    r = _Reader(path, text)
    r.check_keys(data, TOP_KEYS, "", "the protocol")
    name = r.typed(data, "name", str, "")
    if name is None:
        r.fail("", "", "missing key 'name'")
    if not NAME_RE.fullmatch(name):
        r.fail("", "name", f"name {name!r} must be 1-40 of a-z 0-9 _ - (starting with a letter or digit)")
    assignment = r.one_of(data, "assignment", ASSIGNMENTS, "", "random")
    conditions = _conditions(r, data)
    defaults_raw = r.typed(data, "defaults", dict, "", {})
    r.check_keys(defaults_raw, SETTING_KEYS, "defaults", "[defaults]")
    games = _games(r, data, conditions, r.settings(defaults_raw, "defaults", GameSettings()))
    survey_raw = r.typed(data, "survey", dict, "", {})
    r.check_keys(survey_raw, SURVEY_KEYS, "survey", "[survey]")
    return Protocol(
        name=name,
        games=games,
        description=r.typed(data, "description", str, "", ""),
        survey=r.typed(survey_raw, "enabled", bool, "survey", True),
        survey_question=r.typed(survey_raw, "question", str, "survey", DEFAULT_QUESTION),
        survey_comment=r.typed(survey_raw, "comment", str, "survey", DEFAULT_COMMENT),
        consent=r.typed(data, "consent", str, "", ""),
        instructions=r.typed(data, "instructions", str, "", ""),
        assignment=assignment,
        conditions=tuple(conditions),
        source=path,
        **_keys_and_language(r, data),
    )


def _keys_and_language(r: _Reader, data: dict[str, Any]) -> dict[str, Any]:
    """``keys``, ``language`` and ``calibrate_keys`` (world/keymaps.py, bibr_tui/i18n.py), as given."""
    from bibr_tui.i18n import check_language
    from bibr_tui.world.keymaps import protocol_keymap

    out: dict[str, Any] = {}
    for key, parse in (("keys", protocol_keymap), ("language", check_language)):
        if key in data:
            try:
                out[key] = parse(data[key])
            except (ValueError, BibrError) as exc:
                r.fail("", key, str(exc))
    if "calibrate_keys" in data:
        v = data["calibrate_keys"]
        if v not in (True, False, "auto"):
            r.fail("", "calibrate_keys", f"calibrate_keys must be true, false or \"auto\", not {v!r}")
        out["calibrate_keys"] = v
    return out


def _conditions(r: _Reader, data: dict[str, Any]) -> list[str]:
    """``conditions``: distinct conditions of :data:`CONDITION_NAMES` (between participants), or ``["within"]``."""
    conditions = r.typed(data, "conditions", list, "", list(TWO_BLOCK_METHODS))
    if conditions == ["within"]:
        return conditions
    if not conditions or any(c not in CONDITION_NAMES for c in conditions) or len(set(conditions)) != len(conditions):
        r.fail("", "conditions", f"conditions must be distinct conditions of {', '.join(CONDITION_NAMES)}, or [\"within\"]")
    return conditions


def _games(r: _Reader, data: dict[str, Any], conditions: list[str], defaults: GameSettings) -> tuple[GameSpec, ...]:
    """The ``[[games]]`` tables, in the file's order; labels unique."""
    from bibr_tui.world.maps import bundled_map_paths

    games_raw = r.typed(data, "games", list, "")
    if not games_raw:
        r.fail("", "", "a protocol needs at least one [[games]] table")
    games: list[GameSpec] = []
    bundled = bundled_map_paths()
    for n, g in enumerate(games_raw, 1):
        if not isinstance(g, dict):
            r.fail("", "games", "games must be [[games]] tables")
        games.append(_game(r, g, n, {spec.label for spec in games}, bundled, conditions, defaults))
    return tuple(games)


def _game(r: _Reader, g: dict[str, Any], n: int, labels: set[str], bundled: dict[str, Path],
          conditions: list[str], defaults: GameSettings) -> GameSpec:
    """Game ``n`` (a ``[[games]]`` table); ``labels``: the labels of the games before it."""
    table = f"games.{n}"
    r.check_keys(g, GAME_KEYS, table, f"game {n}")
    label = r.typed(g, "label", str, table)
    if label is None:
        r.fail(table, "", f"game {n} needs a label")
    if not LABEL_RE.fullmatch(label):
        r.fail(table, "label", f"label {label!r} must be 1-40 of letters, digits, space _ -")
    if label in labels:
        r.fail(table, "label", f"duplicate game label {label!r}")
    map_ref = r.typed(g, "map", str, table)
    if map_ref is None:
        r.fail(table, "", f"game {label!r} needs a map")
    if map_ref not in bundled:
        mp = Path(map_ref)
        if not mp.is_absolute() and r.path not in ("<protocol>", "<builtin>"):
            mp = Path(r.path).parent / mp
        if not mp.is_file():
            r.fail(table, "map", f"map {map_ref!r} is neither a bundled map ({', '.join(bundled)}) nor a file")
        map_ref = str(mp)
    method = r.one_of(g, "method", METHOD_RULES, table, "participant")
    if conditions == ["within"] and method == "participant":
        r.fail(table, "method", "with conditions = [\"within\"] every game names its method (bibr, joint or ibr)")
    order = r.typed(g, "order", str, table, "fixed")
    if order not in ("fixed", "shuffle"):
        r.fail(table, "order", f"order must be fixed or shuffle, not {order!r}")
    practice = r.typed(g, "practice", bool, table, False)
    spec = GameSpec(label, map_ref, method, practice, r.settings(g, table, defaults), order)
    _check_blocks(r, table, spec, conditions)
    return spec


def _check_blocks(r: _Reader, table: str, spec: GameSpec, conditions: list[str]) -> None:
    """The game's method (each condition's, for a ``participant`` game) fits its map's blocks: bibr and
    joint are 2 blocks, ibr's group at most N. A map that cannot be read is left to the map checks."""
    from bibr_tui.errors import BibrError
    from bibr_tui.world.maps import resolve_map

    try:
        n = resolve_map(spec.map).n_blocks
    except (BibrError, OSError, ValueError):
        return
    for condition in conditions if spec.method == "participant" else [spec.method]:
        played = resolve_method(spec, condition) if condition != "within" else spec
        try:
            check_method(played.method, n, played.settings.group_size)
        except ValueError as exc:
            which = f"condition {condition}: " if spec.method == "participant" else ""
            key = "group_size" if played.method == "ibr" else "method"
            r.fail(table, key, f"game {spec.label!r} on map {spec.map!r}: {which}{exc}")


def bundled_protocols_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "protocols"


def bundled_protocol_paths() -> dict[str, Path]:
    return {p.stem: p for p in sorted(bundled_protocols_dir().glob("*.toml"))}


def load_protocol(name_or_path: str) -> Protocol:
    """A bundled protocol by name or a protocol file. Raises ProtocolError or FileNotFoundError."""
    bundled = bundled_protocol_paths()
    path = bundled.get(name_or_path) or Path(name_or_path)
    if not path.exists() or path.is_dir():  # a FIFO or a device exists: refused below, in its words
        raise ProtocolNotFound(f"no bundled protocol or file named {name_or_path!r} "
                                f"(bundled: {', '.join(bundled) or 'none'})")
    try:  # a regular file of at most MAX_PROTOCOL_BYTES, read once, never waited on (a FIFO, /dev/zero)
        text = read_regular(path, MAX_PROTOCOL_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise ProtocolError(str(path), 1, "not UTF-8") from None
    except UnsafeInput as exc:  # not a regular file, too large
        raise ProtocolError(str(path), 1, f"is {exc}" if isinstance(exc, NotRegularFile) else str(exc)) from None
    except OSError as exc:
        raise ProtocolError(str(path), 1, f"cannot read: {exc.strerror or exc}") from None
    return parse_protocol(text, str(path))


def factorial() -> Protocol:
    return load_protocol("factorial")


def pilot() -> Protocol:
    return load_protocol("pilot")


def play(map_name: str, method: str, *, label: str | None = None, demos_per_round: int = 5,
         max_rounds: int = 5, motion: str | None = None, group_size: int = 1,
         bump_count: str = "hit") -> Protocol:
    """One game on any map, no survey (``bibr-tui play``); ``ibr`` in groups of ``group_size``, its
    condition ``ibr-k1`` or ``ibr-k2``. Bumps are counted per hit by default, the paper's meaning, as
    in the bundled protocols (docs/model.md)."""
    settings = GameSettings(demos_per_round=demos_per_round, max_rounds=max_rounds, stop_on_success=True,
                            bump_count=bump_count,
                            **({"motion": motion} if motion else {}),
                            **({"group_size": group_size} if method == "ibr" else {}))
    return Protocol(
        name="play",
        games=(GameSpec(label or map_name, map_name, method=method, settings=settings),),
        survey=False,
        conditions=(f"ibr-k{group_size}" if method == "ibr" else method,),
    )
