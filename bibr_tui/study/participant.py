"""The simulated participant, second version (docs/simulation.md, where every default has its source).

A participant is a set of individual parameters (:class:`Person`) drawn from population distributions
(:class:`Population`: a mean and a spread per parameter); its demonstrations are the scripted
demonstrator's wishes (:class:`~bibr_tui.learning.demonstrator.Intent`) turned into key presses by

1. **divided attention** (joint play only) — one block at a time is attended. Keys already decided go
   out, but a new decision for a block (a planned turn, a correction) is made only while the block is
   attended. Focus goes to the other block when that block needs a decision and the focus has dwelt at
   least ``focus_dwell_ms`` on the one it is on (at once if that one is home); the move takes
   ``switch_cost_ms``, during which no block is attended. A turn of the unattended block is therefore
   made only when focus comes back: late, or, past the turning window, as a correction;
2. **timing of a planned turn** — pressed at its due moment plus ``timing_bias_ms`` plus an error from
   N(0, sd²), sd² = ``timing_sd_ms``² one-handed and ``timing_sd_ms``² + ``dual_task_sd_ms``² in joint
   play (the spread a second task adds, a parameter of its own);
3. **correction latency** — an unplanned correction (after an early or a late turn, a bump, the other
   block in the way; every reversal of a moving block's heading is one: a change of mind) is pressed
   ``correction_floor_ms`` + a lognormal time (median ``correction_median_ms``, log-SD
   ``correction_sigma``) after the participant sees the need: never before the floor (a shifted
   lognormal: detection plus a choice among four keys). A planned press
   already under way is not stopped by it (a late turn still goes out, into the wall): the correction
   follows it;
4. **wrong key** — with probability ``wrong_turn`` a planned turn first goes one of the two other ways
   for one tick;
5. **varied routes** — the demonstrator draws each route choice (which way from a cell, where to wait)
   by a softmax over the cost-to-go with ``temperature`` (:func:`~bibr_tui.learning.demonstrator.softmax_pick`;
   0: the cheapest way, the first version's planner exactly);
6. **practice** — the timing spreads and the correction latency above its floor shrink by the factor
   n^-``practice_rate`` at the participant's n-th demonstration of the session (the power law of
   practice; 0: no practice effect).

Every parameter's off value (:data:`OFF`) gives the first version's noiseless scripted optimum.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace

from bibr_tui.errors import NoBestResponse, ParamsFileError, ParticipantError, UnsafeInput
from bibr_tui.learning.demonstrator import Intent, ScriptedDemonstrator
from bibr_tui.study.game import Game, LiveDemonstration
from bibr_tui.study.headless import tick_or_end
from bibr_tui.study.run import DEFAULT_TICK_MS, DEFAULT_TIME_LIMIT_S
from bibr_tui.world.dynamics import ACTIONS
from bibr_tui.world.episode import Episode
from bibr_tui.world.motion import OPPOSITE

#: the model's version, recorded in ``settings.participant.model``
MODEL_VERSION = 2


@dataclass(frozen=True)
class Spec:
    """One parameter: its default mean and between-participant spread, its range, and how a participant
    draws it (``scale``: mean x a lognormal factor of log-SD ``spread``, mean-preserving;
    ``shift``: mean + N(0, ``spread``²), in the parameter's unit)."""

    mean: float
    spread: float
    lo: float
    hi: float
    draw: str
    unit: str
    help: str


SPECS: dict[str, Spec] = {
    "timing_sd_ms": Spec(30.0, 0.3, 0.0, 500.0, "scale", "ms",
                         "SD of a planned turn's press around its moment, one-handed"),
    "timing_bias_ms": Spec(-20.0, 15.0, -300.0, 300.0, "shift", "ms",
                           "mean of a planned turn's press relative to its moment (negative: early)"),
    "dual_task_sd_ms": Spec(30.0, 0.3, 0.0, 500.0, "scale", "ms",
                            "joint play: the SD a second task adds to a planned press (in quadrature)"),
    "correction_floor_ms": Spec(150.0, 0.1, 0.0, 1000.0, "scale", "ms",
                                "the shortest correction latency (the shift of the lognormal)"),
    "correction_median_ms": Spec(250.0, 0.25, 0.0, 3000.0, "scale", "ms",
                                 "median of the correction latency above its floor"),
    "correction_sigma": Spec(0.5, 0.2, 0.0, 3.0, "scale", "",
                             "log-SD of the correction latency above its floor"),
    "wrong_turn": Spec(0.02, 0.3, 0.0, 1.0, "scale", "",
                       "probability that a planned turn starts with a wrong key"),
    "focus_dwell_ms": Spec(400.0, 0.3, 0.0, 5000.0, "scale", "ms",
                           "joint play: the least time focus stays on a block before it may go to the other"),
    "switch_cost_ms": Spec(150.0, 0.3, 0.0, 2000.0, "scale", "ms",
                           "joint play: the time focus takes to go to the other block (nothing attended)"),
    "temperature": Spec(0.5, 0.3, 0.0, 20.0, "scale", "cell steps",
                        "softmax temperature of route choices over the cost-to-go (0: the cheapest way)"),
    "practice_rate": Spec(0.1, 0.3, 0.0, 2.0, "scale", "",
                          "power-law exponent of practice: spreads and latencies x n^-rate at demonstration n"),
}

NAMES = tuple(SPECS)


@dataclass(frozen=True)
class Person:
    """One participant's own parameters (the units of :data:`SPECS`)."""

    timing_sd_ms: float = SPECS["timing_sd_ms"].mean
    timing_bias_ms: float = SPECS["timing_bias_ms"].mean
    dual_task_sd_ms: float = SPECS["dual_task_sd_ms"].mean
    correction_floor_ms: float = SPECS["correction_floor_ms"].mean
    correction_median_ms: float = SPECS["correction_median_ms"].mean
    correction_sigma: float = SPECS["correction_sigma"].mean
    wrong_turn: float = SPECS["wrong_turn"].mean
    focus_dwell_ms: float = SPECS["focus_dwell_ms"].mean
    switch_cost_ms: float = SPECS["switch_cost_ms"].mean
    temperature: float = SPECS["temperature"].mean
    practice_rate: float = SPECS["practice_rate"].mean

    def __post_init__(self) -> None:
        for f in fields(self):
            v, sp = getattr(self, f.name), SPECS[f.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not sp.lo <= v <= sp.hi:
                raise ParticipantError(f"{f.name} must be a number in [{sp.lo:g}, {sp.hi:g}], not {v!r}")

    @property
    def divided(self) -> bool:
        """Whether attention is divided in joint play (off: dwell and switch cost both 0)."""
        return self.focus_dwell_ms > 0 or self.switch_cost_ms > 0


#: every component off: the first version's noiseless scripted optimum
OFF = Person(**{n: 0.0 for n in NAMES})


@dataclass(frozen=True)
class Population:
    """The population distributions: per parameter a mean and a spread (:class:`Spec`)."""

    means: tuple[tuple[str, float], ...] = tuple((n, s.mean) for n, s in SPECS.items())
    spreads: tuple[tuple[str, float], ...] = tuple((n, s.spread) for n, s in SPECS.items())

    @classmethod
    def of(cls, means: dict[str, float] | None = None, spreads: dict[str, float] | None = None) -> "Population":
        m = {n: s.mean for n, s in SPECS.items()} | dict(means or {})
        sp = {n: s.spread for n, s in SPECS.items()} | dict(spreads or {})
        for name in (*m, *sp):
            if name not in SPECS:
                raise ParticipantError(f"unknown participant parameter {name!r}")
        Person(**m)  # the means' ranges
        for name, v in sp.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1000:
                raise ParticipantError(f"spread of {name} must be a number in [0, 1000], not {v!r}")
        return cls(tuple((n, float(m[n])) for n in NAMES), tuple((n, float(sp[n])) for n in NAMES))

    def mean(self, name: str) -> float:
        return dict(self.means)[name]

    def spread(self, name: str) -> float:
        return dict(self.spreads)[name]

    def without_differences(self) -> "Population":
        """Every participant the population's mean (all spreads 0)."""
        return replace(self, spreads=tuple((n, 0.0) for n in NAMES))

    def draw(self, rng: random.Random) -> Person:
        """One participant: each parameter drawn independently (``scale``: mean x exp(s z - s²/2);
        ``shift``: mean + s z; z standard normal), clipped to its range. A parameter whose mean is 0
        stays 0 (its component is off)."""
        out = {}
        for name in NAMES:
            sp, m, s = SPECS[name], self.mean(name), self.spread(name)
            z = rng.gauss(0.0, 1.0)
            v = m * math.exp(s * z - s * s / 2) if sp.draw == "scale" else m + s * z
            out[name] = min(sp.hi, max(sp.lo, v))
        return Person(**out)

    def to_json(self) -> dict[str, dict[str, float]]:
        return {n: {"mean": self.mean(n), "spread": self.spread(n)} for n in NAMES}


def participant_record(population: Population, person: Person) -> dict:
    """``settings.participant`` of a simulated session of this model (docs/data-format.md)."""
    return {"model": MODEL_VERSION, "population": population.to_json(), "drawn": asdict(person)}


# --- the demonstration ------------------------------------------------------------------------------------


class Focus:
    """Where the participant's attention is in joint play (module docstring, 1). ``on``: the block
    attended (None while focus moves); ``since``: the tick it arrived there; ``arrive``: the tick a move
    ends. With attention not divided every block is always attended."""

    def __init__(self, blocks: tuple[int, ...], person: Person, tick_ms: float, first: int):
        self.blocks = blocks
        self.divided = len(blocks) == 2 and person.divided
        self.dwell = person.focus_dwell_ms / tick_ms
        self.cost = math.ceil(person.switch_cost_ms / tick_ms - 1e-9)
        self.on: int | None = first
        self.since = 0
        self.arrive = 0
        self.target = first

    def attended(self, block: int) -> bool:
        return not self.divided or self.on == block

    def update(self, k: int, needs: dict[int, bool], home: dict[int, bool]) -> None:
        """At tick ``k``: arrive if a move ends now; else start a move to the other block when it needs
        a decision and the dwell is over (at once when the attended block is home)."""
        if not self.divided:
            return
        if self.on is None:
            if k >= self.arrive:
                self.on, self.since = self.target, k
            return
        other = self.blocks[0] if self.on == self.blocks[-1] else self.blocks[-1]  # the other of the two
        if needs.get(other) and not home.get(other) and (home.get(self.on) or k - self.since >= self.dwell):
            self.target, self.on, self.arrive = other, None, k + self.cost
            if self.cost == 0:
                self.on, self.since = other, k


def correction_ms(rng: random.Random, person: Person, practice: float) -> float:
    """A correction latency: floor + lognormal(median x ``practice``, sigma); never below the floor."""
    med = person.correction_median_ms * practice
    if med <= 0:
        return person.correction_floor_ms
    return person.correction_floor_ms + med * math.exp(person.correction_sigma * rng.gauss(0.0, 1.0))


def planned_offset_ms(rng: random.Random, person: Person, joint: bool, practice: float) -> float:
    """A planned press's offset from its due moment: bias + N(0, sd²) (module docstring, 2)."""
    sd = math.hypot(person.timing_sd_ms, person.dual_task_sd_ms if joint else 0.0) * practice
    return person.timing_bias_ms + (rng.gauss(0.0, sd) if sd > 0 else 0.0)


def practice_factor(person: Person, n: int) -> float:
    return max(1, n) ** -person.practice_rate


@dataclass
class _Hand:
    """One block's keys: the presses to come ``[(tick, heading)]`` and the heading they aim at."""

    queue: list[tuple[int, str]]
    aim: str | None = None


def person_demonstration(game: Game, seed: int, person: Person, *, n: int = 1, tick_ms: float = DEFAULT_TICK_MS,
                         time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Episode:
    """The ``n``-th demonstration of the session by ``person`` (module docstring)."""
    rng = random.Random(seed)
    live = game.new_demonstration()
    demo = ScriptedDemonstrator(game.world, live.demonstrated, live.policies, seed=seed,
                                temperature=person.temperature)
    joint = len(live.demonstrated) == 2
    practice = practice_factor(person, n)
    focus = Focus(tuple(live.demonstrated), person, tick_ms, rng.choice(live.demonstrated))
    hands = {i: _Hand([]) for i in live.demonstrated}
    needs: dict[int, bool] = {}
    stuck = False
    k = 0
    while True:
        k += 1
        t_key = 0.0 if not live.started else (k - 0.5) * tick_ms
        # the demonstrator is told the headings the blocks have: a turn decided but not yet pressed leaves
        # its block going as before (told the decided one, it would take the block for pushing into a wall
        # and call the turn off, and the turn would be drawn again every tick until it went out early)
        intended = tuple(live.headings)
        wants: tuple = (None,) * len(intended)
        if not stuck:
            try:
                wants = demo.intents(live.positions, intended)
            except NoBestResponse:  # the other block's policy blocks the way for good: the time limit ends it
                stuck = True
        needs = {i: _needs(hands[i], wants[i], live.headings[i]) for i in live.demonstrated}
        if focus.divided:  # (else attention goes nowhere: every block is attended)
            focus.update(k, needs, {i: live.recorder.done(i) for i in live.demonstrated})
        for i in live.demonstrated:
            if needs[i] and (live.headings[i] is None or focus.attended(i)):
                _decide(hands[i], wants[i], live, i, k, rng, person, joint, practice, tick_ms)
        for i in live.demonstrated:
            while hands[i].queue and hands[i].queue[0][0] <= k:
                live.set_heading(i, hands[i].queue.pop(0)[1], t_key)
        ended = tick_or_end(live, k, tick_ms, time_limit_s)
        if ended is not None:
            return ended


def _needs(hand: _Hand, it: Intent | None, heading: str | None) -> bool:
    """Whether intent ``it`` asks for a decision: it differs from what the hand aims at, unless it is
    a turn still ahead back to the heading the block has while a correction is under way (the
    demonstrator, told the corrected heading, plans the way on from it: the correction goes first)."""
    if it is None or it.heading == hand.aim:
        return False
    return not (it.heading == heading and it.due > 0 and hand.queue)


def _decide(hand: _Hand, it: Intent, live: LiveDemonstration, i: int, k: int, rng: random.Random,
            person: Person, joint: bool, practice: float, tick_ms: float) -> None:
    """Decide block ``i``'s presses for intent ``it`` at tick ``k`` (module docstring, 2-4). The first
    key of a block is pressed at once (prepared before the clock starts)."""
    hand.aim = it.heading
    if live.headings[i] == it.heading:  # the block goes that way already: presses to come are called off
        hand.queue = []
        return
    if it.planned and live.headings[i] is not None and OPPOSITE[live.headings[i]] == it.heading:
        # a reversal is a change of mind (the other block in the way, a way given up): a correction
        it = it._replace(planned=False)
    if live.headings[i] is None:
        d = 0
    elif it.planned:
        d = max(0, it.due + round(planned_offset_ms(rng, person, joint, practice) / tick_ms))
    else:
        d = max(1, math.ceil(correction_ms(rng, person, practice) / tick_ms - 1e-9))
    presses = []
    if it.planned and live.headings[i] is not None and person.wrong_turn > 0 and rng.random() < person.wrong_turn:
        presses.append((k + d, rng.choice([a for a in ACTIONS if a not in (it.heading, live.headings[i])])))
        d += 1
    presses.append((k + d, it.heading))
    if not it.planned and hand.queue:
        # a planned press already under way goes out (too late to stop it); the correction follows it
        last = hand.queue[-1][0]
        hand.queue = hand.queue + [(max(t, last + 1), h) for t, h in presses]
        return
    hand.queue = presses


def play_person_game(game: Game, seed: int, person: Person, *, on_change: Callable[[], object] | None,
                     tick_ms: float = DEFAULT_TICK_MS, counter: list[int] | None = None) -> Game:
    """A whole game by ``person``; ``counter[0]`` counts the session's demonstrations (practice)."""
    from bibr_tui.study.headless import play_game

    count = counter if counter is not None else [0]

    def demonstrate(g: Game, s: int) -> Episode:
        count[0] += 1
        return person_demonstration(g, s, person, n=count[0], tick_ms=tick_ms)

    return play_game(game, seed, on_change=on_change, tick_ms=tick_ms, demonstrate=demonstrate)


# --- the params file (``simulate --params``, written by ``calibrate``) -------------------------------------

#: the keys of one parameter's table in a params file
PARAM_KEYS = {"mean", "spread", "mean_interval", "spread_interval", "identified", "note"}
#: the top-level keys of a params file (besides one table per parameter)
TOP_KEYS = {"model", "source"}
#: a params file's largest size
MAX_PARAMS_BYTES = 1 << 20


def parse_params(text: str, path: str = "<params>") -> Population:
    """A population from a params file's text (docs/simulation.md, *The params file*). Parameters the
    file leaves out keep their defaults; every problem is a :class:`ParamsFileError` at its line."""
    import re
    import tomllib

    from bibr_tui.safe_io import loads_toml
    from bibr_tui.study.protocol import _key_lines

    try:
        data = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise ParamsFileError(path, int(m.group(1)) if m else 1, f"not valid TOML: {exc}") from None
    where = _key_lines(text)

    def fail(table: str, key: str, message: str):
        line = where.get((table, key)) or where.get((key, "")) or where.get((table, "")) or 1
        raise ParamsFileError(path, line, message)

    means: dict[str, float] = {}
    spreads: dict[str, float] = {}
    for name, value in data.items():
        if name in TOP_KEYS:
            if name == "model" and value != MODEL_VERSION:
                fail("", name, f"model must be {MODEL_VERSION} (the participant model this version runs)")
            continue
        if name not in SPECS:
            fail("", name, f"unknown parameter {name!r} (known: {', '.join(NAMES)})")
        if not isinstance(value, dict):
            fail("", name, f"{name} must be a table [{name}] with mean and spread")
        for key, v in value.items():
            if key not in PARAM_KEYS:
                fail(name, key, f"unknown key {key!r} in [{name}] (known: {', '.join(sorted(PARAM_KEYS))})")
            if key in ("mean", "spread") and (isinstance(v, bool) or not isinstance(v, (int, float))):
                fail(name, key, f"{name}.{key} must be a number, not {type(v).__name__}")
        sp = SPECS[name]
        if "mean" in value:
            if not sp.lo <= value["mean"] <= sp.hi:
                fail(name, "mean", f"{name}.mean must be in [{sp.lo:g}, {sp.hi:g}] {sp.unit}".rstrip())
            means[name] = float(value["mean"])
        if "spread" in value:
            if not 0 <= value["spread"] <= 1000:
                fail(name, "spread", f"{name}.spread must be in [0, 1000]")
            spreads[name] = float(value["spread"])
    return Population.of(means, spreads)


def load_params(path: str) -> Population:
    """:func:`parse_params` of a file (bounded: a regular file of at most 1 MiB, UTF-8)."""
    from bibr_tui.safe_io import read_regular

    try:
        raw = read_regular(path, MAX_PARAMS_BYTES)
    except FileNotFoundError:
        raise ParamsFileError(path, 1, "no such file") from None
    except UnsafeInput as exc:
        raise ParamsFileError(path, 1, str(exc)) from None
    except OSError as exc:
        raise ParamsFileError(path, 1, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParamsFileError(path, 1, "not UTF-8") from None
    return parse_params(text, path)


def format_params(population: Population, *, source: str = "", intervals: dict | None = None,
                  notes: dict[str, str] | None = None) -> str:
    """A params file's text for ``population`` (``intervals[name]``: ``{"mean": (lo, hi), "spread": (lo,
    hi)}``; ``notes[name]``: a comment, e.g. why a parameter is not identified)."""
    intervals, notes = intervals or {}, notes or {}
    out = ["# bibr-tui participant parameters (docs/simulation.md): bibr-tui simulate --params FILE",
           f"model = {MODEL_VERSION}"]
    if source:
        out.append(f"source = {_toml_str(source)}")
    for name in NAMES:
        out += ["", f"[{name}]", f"mean = {population.mean(name):.6g}", f"spread = {population.spread(name):.6g}"]
        for key in ("mean", "spread"):
            iv = intervals.get(name, {}).get(key)
            if iv is not None:
                out.append(f"{key}_interval = [{iv[0]:.6g}, {iv[1]:.6g}]")
        if name in notes:
            out.append(f"identified = {'false' if not_identified(notes[name]) else 'true'}")
            out.append(f"note = {_toml_str(notes[name])}")
    return "\n".join(out) + "\n"


def not_identified(note: str) -> bool:
    """calibrate's note names the parameter itself not identified (``"not identified: …"``, ``"recovery:
    not identified …"``), not only a part of it (``"mean estimated; spread not identified …"``: its mean
    has an interval, so the parameter is identified)."""
    return any(part.strip().removeprefix("recovery:").strip().startswith("not identified")
               for part in note.split(";"))


def _toml_str(s: str) -> str:
    import json

    return json.dumps(s, ensure_ascii=True)
