"""The report's multilateral section (issue 26 item 5): the games taught by groups (method ``ibr``) of the
sessions the report uses, per map × group size (× order, when it is not round-robin). Definitions:
docs/multilateral.md ("The report's section"). In short, per game:

- **sweep**: the rounds until every block has been taught once, ⌈N / k⌉; the game *succeeds after the
  first full sweep* when a rollout of a round ≤ the sweep's succeeded (every block home), and *by the
  last round* when any rollout did;
- **to the first success** (succeeding games): the complete demonstrations of rounds 1 … r* (r*: the
  first round whose rollout succeeded; with a fixed number a round, that number × r*), every
  demonstration begun in them (also abandoned and timed-out ones), and their active time, the last tick's ``t_ms`` of every
  demonstration of those rounds (also abandoned and timed-out ones), as the report's times;
- **per-block metrics**: block i's steps / turns / bumps in the complete demonstrations in which the
  person taught it (the others are the computer's), and in every rollout;
- **coverage**: the allowable positions of one block that the taught blocks of its complete
  demonstrations visited, as a share of all (Fig. 7's measure, over the game);
- **team success went down**: consecutive rollouts of a game (rounds r−1, r) whose share of blocks
  home fell; the share of such pairs;
- **optimality gap** (cells model only): a successful rollout's steps added over the blocks minus the
  exact joint optimum's (:func:`bibr_tui.world.paths.joint_optimum`), in steps and in % of the optimum;
  cached by map on disk (``$BIBR_TUI_CACHE_DIR/optima``, else the user cache dir);
- **k = 1 against k = 2** (a map with both, round-robin): Fisher's exact test of the sweep's success and
  Welch's t of the demonstrations to the first success, every such test one Holm family (:data:`FAMILY`).

What one session adds is worked out whole (:func:`multilateral_games`), then added
(:class:`MultilateralSums`): running sums only, nothing grows with the number of sessions.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bibr_tui.records.views import GameRecord, SessionRecord
from bibr_tui.report.geometry import geometry, motion_key, recorded_world, visited_positions
from bibr_tui.report.select import games_used, session_exclusion
from bibr_tui.report.stats import Estimate, MethodTest, Proportion, Running, binomial, fisher, holm, welch
from bibr_tui.report.tables import fmt, fmt_p, row, table

METRICS = ("steps", "turns", "bumps")
#: the Holm family of the section's tests (k = 1 against k = 2: both tests of every map compared), a
#: family of its own beside report/family.py's three: exploratory questions of other games than the paper's
FAMILY = "multilateral"
#: overrides the cache's folder, as for ``bibr-tui maps``' plans (the optima go beside them)
ENV_CACHE_DIR = "BIBR_TUI_CACHE_DIR"


@dataclass(frozen=True)
class IbrGame:
    """What one game taught by groups adds to the section."""

    map: str
    n_blocks: int
    group_size: int
    group_order: str
    sweep_rounds: int
    sweep_success: bool
    final_success: bool
    demonstrations_to_success: int | None
    seconds_to_success: float | None
    #: every demonstration begun up to the first success (complete, abandoned, timed out)
    attempts_to_success: int | None
    #: metric → per block, the values of the complete demonstrations that taught the block
    demonstration_blocks: dict[str, tuple[tuple[int, ...], ...]]
    #: metric → per block, the values of every rollout
    rollout_blocks: dict[str, tuple[tuple[int, ...], ...]]
    coverage: float | None
    drops: int
    pairs: int
    #: the joint optimum's total steps (None: not the cells model, or not computable) and, per
    #: successful rollout, its total steps
    optimum: int | None
    successful_steps: tuple[int, ...]
    optimum_note: str | None = None

    @property
    def key(self) -> tuple[str, int, str]:
        return (self.map, self.group_size, self.group_order)


def _int(raw: dict[str, Any], key: str, default: int) -> int:
    v = raw.get(key, default)
    return v if type(v) is int else default


def ibr_game(g: GameRecord, cache: Path | None) -> IbrGame:
    """What game ``g`` (method ibr, finished) adds; raises on a record that breaks."""
    raw = g.raw
    n = len(raw["block_sequence"]) if isinstance(raw.get("block_sequence"), list) else g.n_blocks
    k = _int(raw, "group_size", 1)
    sweep = -(-n // k)
    rollouts = [r for r in g.rounds if r.rollout is not None]
    succ = [r.index for r in rollouts if r.rollout.success]
    first = min(succ) if succ else None
    demos_to = secs_to = attempts = None
    if first is not None:
        upto = [d for r in g.rounds if r.index <= first for d in r.demonstrations]
        attempts = len(upto)
        demos_to = sum(1 for d in upto if d.status == "complete")
        secs_to = sum(float(d.duration_ms or 0.0) for d in upto) / 1000.0
    demo_blocks = {m: tuple(tuple(getattr(d.metrics, m)[i] for r in g.rounds if i in r.demonstrated_agents
                                  for d in r.demonstrations if d.status == "complete") for i in range(n))
                   for m in METRICS}
    roll_blocks = {m: tuple(tuple(getattr(r.rollout.metrics, m)[i] for r in rollouts) for i in range(n))
                   for m in METRICS}
    rates = [float(r.rollout.success_rate) for r in rollouts if r.rollout.success_rate is not None]
    drops = sum(1 for a, b in zip(rates, rates[1:]) if b < a)
    optimum, note = _optimum_of(g, cache)
    return IbrGame(g.map, n, k, str(raw.get("group_order", "round-robin")), sweep,
                   bool(succ) and min(succ) <= sweep, bool(succ), demos_to, secs_to, attempts, demo_blocks, roll_blocks,
                   _coverage(g), drops, max(0, len(rates) - 1), optimum,
                   tuple(sum(r.rollout.metrics.steps) for r in rollouts if r.rollout.success), note)


def _coverage(g: GameRecord) -> float | None:
    geo = geometry(tuple(g.map_rows), motion_key(g.motion))
    if geo is None or not geo.allowable:
        return None
    seen: set = set()
    for r in g.rounds:
        for d in r.demonstrations:
            if d.status == "complete":
                seen |= visited_positions(d, r.demonstrated_agents)
    return len(seen & geo.allowable) / len(geo.allowable)


def multilateral_games(s: SessionRecord, *, motion: str, include_simulated: bool,
                       cache: Path | None = None) -> tuple[IbrGame, ...]:
    """The games taught by groups that a session adds (none when the report leaves the session out);
    ``cache``: the optima's folder (default :func:`optimum_cache_dir`)."""
    if session_exclusion(s, motion=motion, include_simulated=include_simulated) is not None:
        return ()
    games, _ = games_used(s)
    return tuple(ibr_game(g, cache) for g in games if g.method == "ibr")


# --- the exact joint optimum, cached by map -----------------------------------------------------------

def optimum_cache_dir() -> Path:
    """``$BIBR_TUI_CACHE_DIR/optima``, else the user cache dir's ``optima``."""
    env = os.environ.get(ENV_CACHE_DIR)
    if env:
        return Path(env).expanduser() / "optima"
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("bibr-tui", appauthor=False)) / "optima"


def _code_key(rows: tuple[str, ...]) -> str:
    """The map's rows and the source of the search and the dynamics, hashed: a changed map or a changed
    search is another key (a cached optimum is never stale)."""
    import hashlib

    from bibr_tui import __version__

    h = hashlib.sha256(__version__.encode())
    h.update("\n".join(rows).encode())
    world = Path(__file__).resolve().parent.parent / "world"
    for name in ("paths.py", "motion.py", "maps.py", "dynamics.py"):
        h.update((world / name).read_bytes())
    return h.hexdigest()


_OPTIMA: dict[tuple[str, ...], tuple[int | None, str | None]] = {}


def _optimum_of(g: GameRecord, cache: Path | None) -> tuple[int | None, str | None]:
    """The joint optimum's total steps of a cells-model game's map, and why there is none."""
    if g.motion.name != "cells":
        return None, None
    rows = tuple(g.map_rows)
    if rows not in _OPTIMA:
        _OPTIMA[rows] = _cached_optimum(rows, cache)
    return _OPTIMA[rows]


def _cached_optimum(rows: tuple[str, ...], cache: Path | None) -> tuple[int | None, str | None]:
    from bibr_tui.world.paths import joint_optimum

    file = (cache or optimum_cache_dir()) / f"{_code_key(rows)}.json"
    try:
        held = json.loads(file.read_text(encoding="utf-8"))
        if set(held) == {"steps", "note"} and (held["steps"] is None or type(held["steps"]) is int):
            return held["steps"], held["note"]
    except (OSError, ValueError, TypeError):
        pass
    world = recorded_world(rows, ("cells",))
    if world is None:
        return None, "the map cannot be rebuilt"
    try:
        opt = joint_optimum(world)
        steps, note = (opt.steps, None) if opt is not None else (None, "the blocks cannot all get home")
    except ValueError as exc:  # too many joint states
        steps, note = None, str(exc)
    _write(file, json.dumps({"steps": steps, "note": note}))
    return steps, note


def _write(file: Path, text: str) -> None:
    """Best effort: a cache that cannot be written leaves the optimum uncached (never an error)."""
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, file)
    except OSError:
        pass


# --- the running sums and the result ----------------------------------------------------------------

@dataclass
class _Cell:
    n_blocks: int
    sweep_rounds: int
    games: int = 0
    sweep_successes: int = 0
    final_successes: int = 0
    demos_to: Running = field(default_factory=Running)
    secs_to: Running = field(default_factory=Running)
    attempts_to: Running = field(default_factory=Running)
    demo_blocks: dict[str, list[Running]] = field(default_factory=dict)
    roll_blocks: dict[str, list[Running]] = field(default_factory=dict)
    coverage: Running = field(default_factory=Running)
    drops: int = 0
    pairs: int = 0
    optimum: int | None = None
    optimum_note: str | None = None
    gap_steps: Running = field(default_factory=Running)
    gap_percent: Running = field(default_factory=Running)
    at_optimum: int = 0

    def add(self, ig: IbrGame) -> None:
        self.games += 1
        self.sweep_successes += ig.sweep_success
        self.final_successes += ig.final_success
        if ig.demonstrations_to_success is not None:
            self.demos_to.add(ig.demonstrations_to_success)
            self.secs_to.add(ig.seconds_to_success or 0.0)
            self.attempts_to.add(ig.attempts_to_success or 0)
        for sums, values in ((self.demo_blocks, ig.demonstration_blocks), (self.roll_blocks, ig.rollout_blocks)):
            for m in METRICS:
                per = sums.setdefault(m, [Running() for _ in range(self.n_blocks)])
                for i, vs in enumerate(values[m]):
                    for v in vs:
                        per[i].add(v)
        if ig.coverage is not None:
            self.coverage.add(ig.coverage)
        self.drops += ig.drops
        self.pairs += ig.pairs
        self.optimum, self.optimum_note = ig.optimum, ig.optimum_note
        if ig.optimum:
            for total in ig.successful_steps:
                self.gap_steps.add(total - ig.optimum)
                self.gap_percent.add(100.0 * (total - ig.optimum) / ig.optimum)
                self.at_optimum += total == ig.optimum


@dataclass(frozen=True)
class GroupResult:
    """The section's figures for one map × group size × order."""

    map: str
    n_blocks: int
    group_size: int
    group_order: str
    sweep_rounds: int
    games: int
    sweep_success: Proportion
    final_success: Proportion
    demonstrations_to_success: Estimate
    seconds_to_success: Estimate
    attempts_to_success: Estimate
    demonstration_blocks: dict[str, tuple[Estimate, ...]]
    rollout_blocks: dict[str, tuple[Estimate, ...]]
    coverage: Estimate
    team_success_down: Proportion
    optimum: int | None
    optimum_note: str | None
    gap_steps: Estimate | None
    gap_percent: Estimate | None
    at_optimum: Proportion | None

    def to_json(self) -> dict[str, Any]:
        blocks = {kind: {m: [e.to_json() for e in per] for m, per in d.items()}
                  for kind, d in (("demonstrations", self.demonstration_blocks), ("rollouts", self.rollout_blocks))}
        return {
            "map": self.map, "n_blocks": self.n_blocks, "group_size": self.group_size,
            "group_order": self.group_order, "sweep_rounds": self.sweep_rounds, "games": self.games,
            "sweep_success": self.sweep_success.to_json(), "final_success": self.final_success.to_json(),
            "demonstrations_to_success": self.demonstrations_to_success.to_json(),
            "seconds_to_success": self.seconds_to_success.to_json(),
            "attempts_to_success": self.attempts_to_success.to_json(),
            "per_block": blocks, "coverage": self.coverage.to_json(),
            "team_success_down": self.team_success_down.to_json(),
            "optimum": None if self.optimum is None and self.optimum_note is None else {
                "steps": self.optimum, "note": self.optimum_note,
                "gap_steps": self.gap_steps.to_json() if self.gap_steps else None,
                "gap_percent": self.gap_percent.to_json() if self.gap_percent else None,
                "at_optimum": self.at_optimum.to_json() if self.at_optimum else None},
        }


@dataclass(frozen=True)
class Comparison:
    """k = 1 against k = 2 on one map (round-robin): success after the first full sweep (Fisher's exact
    test) and demonstrations to the first success (Welch's t); ``p_holm`` within :data:`FAMILY`."""

    map: str
    sweep_success: MethodTest
    demonstrations_to_success: MethodTest

    def to_json(self) -> dict[str, Any]:
        return {"map": self.map, "sweep_success": self.sweep_success.to_json(),
                "demonstrations_to_success": self.demonstrations_to_success.to_json()}


@dataclass(frozen=True)
class Multilateral:
    #: the sessions used that hold a game taught by groups
    sessions: int
    groups: tuple[GroupResult, ...]
    comparisons: tuple[Comparison, ...]

    def to_json(self) -> dict[str, Any]:
        return {"definitions": "docs/multilateral.md", "sessions": self.sessions,
                "groups": [g.to_json() for g in self.groups], "comparisons": [c.to_json() for c in self.comparisons]}


class MultilateralSums:
    """The section's running sums, fed one session's games at a time."""

    def __init__(self) -> None:
        self.cells: dict[tuple[str, int, str], _Cell] = {}
        self.sessions = 0

    def add(self, games: tuple[IbrGame, ...]) -> None:
        """The games taught by groups of one session."""
        self.sessions += bool(games)
        for ig in games:
            self.cells.setdefault(ig.key, _Cell(ig.n_blocks, ig.sweep_rounds)).add(ig)

    def result(self) -> Multilateral | None:
        """None without a game taught by groups (the report then has no such section)."""
        if not self.cells:
            return None
        groups = tuple(_group(key, c) for key, c in sorted(self.cells.items()))
        return Multilateral(self.sessions, groups, _comparisons(self.cells))


def _group(key: tuple[str, int, str], c: _Cell) -> GroupResult:
    gap = c.gap_steps.n > 0
    return GroupResult(
        key[0], c.n_blocks, key[1], key[2], c.sweep_rounds, c.games, binomial(c.sweep_successes, c.games),
        binomial(c.final_successes, c.games), c.demos_to.ci(), c.secs_to.ci(), c.attempts_to.ci(),
        {m: tuple(r.ci() for r in c.demo_blocks.get(m, ())) for m in METRICS},
        {m: tuple(r.ci() for r in c.roll_blocks.get(m, ())) for m in METRICS},
        c.coverage.ci(), binomial(c.drops, c.pairs), c.optimum, c.optimum_note,
        c.gap_steps.ci() if gap else None, c.gap_percent.ci() if gap else None,
        binomial(c.at_optimum, c.gap_steps.n) if gap else None)


def _comparisons(cells: dict[tuple[str, int, str], _Cell]) -> tuple[Comparison, ...]:
    """k = 1 against k = 2 per map with both (round-robin), every test of them one Holm family (:data:`FAMILY`):
    each keeps its raw ``p`` and gets ``p_holm``, adjusted over the two tests of every map compared."""
    out = []
    for map_name in sorted({m for m, _, _ in cells}):
        one, two = cells.get((map_name, 1, "round-robin")), cells.get((map_name, 2, "round-robin"))
        if one is None or two is None:
            continue
        out.append(Comparison(map_name, fisher(one.sweep_successes, one.games, two.sweep_successes, two.games),
                              welch(one.demos_to, two.demos_to)))
    adjusted = iter(holm([t.p for c in out for t in (c.sweep_success, c.demonstrations_to_success)]))
    return tuple(replace(c, sweep_success=replace(c.sweep_success, p_holm=next(adjusted)),
                         demonstrations_to_success=replace(c.demonstrations_to_success, p_holm=next(adjusted)))
                 for c in out)


# --- the text -----------------------------------------------------------------------------------------

BLOCK_LETTERS = "ABCD"


def print_multilateral(section: Multilateral | None, console) -> None:
    """The section as rich tables (nothing without games taught by groups)."""
    if section is None:
        return
    from rich.text import Text

    n = section.sessions
    console.print(Text(f"Teaching by groups (docs/multilateral.md): {n} session{'' if n == 1 else 's'}."))
    for g in section.groups:
        console.print(group_table(g))
        console.print(block_table(g))
        if g.optimum_note:
            console.print(Text(f"{g.map}: no exact optimum ({g.optimum_note})."))
    for c in section.comparisons:
        console.print(Text(f"{c.map}, one block a round against two: success after the first full sweep "
                           f"{fmt_p(c.sweep_success)}; demonstrations to the first success "
                           f"{fmt_p(c.demonstrations_to_success)}."))


def _taught(k: int) -> str:
    return "one block a round" if k == 1 else "two blocks a round"


def group_table(g: GroupResult):
    t = table(f"Teaching by groups — {g.map}, {g.n_blocks} blocks, {_taught(g.group_size)} ({g.group_order}): "
              f"{g.games} games; mean ± 1.96 SEM, % with the 95 % Wilson interval (docs/multilateral.md)",
              ("figure", "value"))
    row(t, f"success after the first full sweep (rounds 1-{g.sweep_rounds})", fmt(g.sweep_success, n=True))
    row(t, "success by the last round", fmt(g.final_success, n=True))
    row(t, "demonstrations to the first success", fmt(g.demonstrations_to_success, n=True))
    row(t, "demonstrations begun (also timed out) to it", fmt(g.attempts_to_success, n=True))
    row(t, "active seconds to the first success", fmt(g.seconds_to_success, n=True))
    row(t, "coverage (share of one block's positions)", fmt(g.coverage, n=True))
    row(t, "rounds whose team success went down", fmt(g.team_success_down, n=True))
    if g.optimum is not None:
        row(t, "exact joint optimum (steps, all blocks)", str(g.optimum))
        row(t, "optimality gap of successful rollouts: steps", fmt(g.gap_steps, n=True))
        row(t, "optimality gap: % of the optimum", fmt(g.gap_percent, n=True))
        row(t, "successful rollouts at the optimum", fmt(g.at_optimum, n=True))
    return t


def block_table(g: GroupResult):
    t = table(f"{g.map}, {_taught(g.group_size)}: per block, mean ± 1.96 SEM (demo: the complete "
              "demonstrations that taught the block; rollout: every rollout)", ("", *BLOCK_LETTERS[:g.n_blocks]))
    for kind, d in (("demo", g.demonstration_blocks), ("rollout", g.rollout_blocks)):
        for m in METRICS:
            row(t, f"{kind} {m}", *(_short(e, 0 if m == "steps" else 1) for e in d.get(m, ())))
    return t


def _short(e: Estimate, digits: int) -> str:
    """A per-block mean ± half-width to ``digits`` decimals (four blocks fit 80 columns)."""
    if e.mean is None:
        return "no data"
    return f"{e.mean:.{digits}f}" + (f" ± {e.half_width:.{digits}f}" if e.half_width is not None else "")
