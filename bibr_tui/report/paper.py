"""The paper beside the data: every figure of paper_figures.toml with the same figure from a report.

:func:`paper_rows` gives one :class:`PaperRow` per figure of the paper (one per matching map of the
data dir for a figure of a task): the paper's sides as the TOML gives them, ours looked up in the
typed :class:`~bibr_tui.report.results.Report` by the figure's ``metric``, and whether the
BIBR-vs-joint direction agrees. A side is a :class:`Side`: ``value``, ``pm`` (the ±) and ``n``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from functools import lru_cache
from importlib.resources import files
from typing import Any, TypedDict

from bibr_tui.errors import MapError, MapNotFound
from bibr_tui.records.views import MotionRecord
from bibr_tui.report.geometry import geometry, motion_key
from bibr_tui.report.levels import ParticipantFigure
from bibr_tui.report.results import BumpCount, FactorialMap, FactorialMethod, PilotMethod, Report
from bibr_tui.report.select import METHODS
from bibr_tui.report.stats import Estimate, MethodTest, MixedEffect, Proportion


class Side(TypedDict, total=False):
    """One side (``bibr``, ``joint`` or ``total``) of a figure. Ours: ``value``, ``pm``, ``n`` (and for a
    percentage ``low``, ``high``: its 95 % Wilson interval); the
    paper's (from the TOML) may also have a ``claim`` (words instead of a number) and ``conflicts``
    (``[{value, where}]``: other places where the paper prints another number)."""

    value: Any
    pm: Any
    n: Any
    low: Any
    high: Any
    claim: str
    conflicts: list[dict[str, Any]]


Sides = dict[str, Side]


@lru_cache(maxsize=1)
def paper_figures() -> dict[str, Any]:
    """bibr_tui/report/paper_figures.toml: every number the paper publishes, with where it is printed."""
    import tomllib

    return tomllib.loads(files("bibr_tui.report").joinpath("paper_figures.toml").read_text(encoding="utf-8"))


#: metrics whose BIBR-vs-joint direction means nothing (counts of people, trials, positions)
_NO_DIRECTION = ("participants.", "positions.", ".count")
#: our ± for each metric, in the paper's convention
_WILSON = "1.96 binomial SE (pm); 95 % Wilson interval (low, high)"
_OURS_INTERVAL = {"pilot.rollouts.success_percent": _WILSON,
                  "factorial.first_full_round_success": _WILSON,
                  "factorial.final_success": _WILSON,
                  "factorial.ultimate_failure": _WILSON,
                  "factorial.difficulty": "95 % CI (t)"}


def _side(value: Any = None, pm: Any = None, n: Any = None) -> Side:
    return {"value": value, "pm": pm, "n": n}


def _from_ci(est: Estimate | Proportion | None) -> Side:
    """A side from a summary; a percentage also with its 95 % Wilson interval (``low``, ``high``)."""
    if not est or not est.n:
        return _side(None, None, 0)
    side = _side(est.mean, est.half_width, est.n)
    if isinstance(est, Proportion):
        side.update(low=est.low, high=est.high)
    return side


def _positions_of(rep: Report, map_name: str) -> int | None:
    """The allowable positions of one block on a map: as the data dir's games recorded it, else the
    shipped map of that name under the report's motion model (None: no such map)."""
    fac = rep.factorial.get(map_name)
    if fac:
        for m in METHODS:
            n = fac.methods[m].coverage.allowable_positions
            if n:
                return n
    from bibr_tui.world import maps

    try:
        grid = maps.resolve_map(map_name)
    except (MapError, MapNotFound, OSError):
        return None
    from bibr_tui.world.motion import get_motion

    geo = geometry(tuple(grid.rows), motion_key(MotionRecord.of(get_motion(rep.included.motion).to_json())))
    return len(geo.allowable) if geo else None


def _ours(rep: Report, metric: str, map_name: str | None) -> tuple[Sides, MethodTest | None, str | None]:
    """Our figure for a paper metric (``family.key``): ({bibr, joint, total}: side), its test, direction
    (None: from the sides). An unknown metric is a KeyError naming it."""
    if metric.startswith(("participants.", "positions.")):
        return _ours_participants(rep, metric, map_name), None, None
    if metric.startswith("pilot."):
        _, kind, key = metric.split(".")
        return _ours_pilot(rep, kind, key)
    if metric == "factorial.ultimate_failure":
        part = rep.participants
        return {m: _from_ci(part.ultimate_failure[m]) for m in METHODS}, part.ultimate_failure_test, None
    if metric.startswith("factorial."):
        key = metric.split(".", 1)[1]
        fac = rep.factorial.get(map_name or "")
        if key in ("steps_fewer", "turns_fewer"):
            return _ours_fewer(fac, key.split("_")[0])
        if fac is None:
            return {m: _side(None, None, 0) for m in METHODS}, None, None
        test_key = {"coverage": "coverage_per_subject"}.get(key, key)
        return {m: _ours_factorial(fac.methods[m], key) for m in METHODS}, fac.tests[test_key], None
    raise KeyError(f"paper_figures.toml: unknown metric {metric!r}")


def _ours_participants(rep: Report, metric: str, map_name: str | None) -> Sides:
    if metric in ("participants.pilot", "participants.started", "participants.completed"):
        d = getattr(rep.participants, metric.split(".")[1])
        sides = {m: _side(d[m]) for m in METHODS}
        if metric != "participants.pilot":
            sides["total"] = _side(sum(d.values()))
        return sides
    if metric == "participants.minutes":
        return {"total": _from_ci(rep.participants.minutes)}
    if metric == "positions.per_block":
        return {"total": _side(_positions_of(rep, map_name) if map_name else None)}
    raise KeyError(f"paper_figures.toml: unknown metric {metric!r}")


def _pilot_figure(pm: PilotMethod, kind: str, key: str) -> Estimate | Proportion:
    if kind == "demonstrations":
        return pm.demonstration_metrics[key]
    return pm.success_percent if key == "success_percent" else pm.rollout_metrics[key]


def _ours_pilot(rep: Report, kind: str, key: str) -> tuple[Sides, MethodTest | None, str | None]:
    """Table I: ``kind`` demonstrations or rollouts, ``key`` count or a metric."""
    methods = rep.pilot.methods
    if kind not in ("demonstrations", "rollouts"):
        raise KeyError(f"paper_figures.toml: unknown metric 'pilot.{kind}.{key}'")
    if key == "count":
        count = {m: methods[m].demonstrations if kind == "demonstrations" else methods[m].rollouts for m in METHODS}
        return {m: _side(count[m]) for m in METHODS}, None, None
    tests = rep.pilot.demonstration_tests if kind == "demonstrations" else rep.pilot.rollout_tests
    return {m: _from_ci(_pilot_figure(methods[m], kind, key)) for m in METHODS}, tests[key], None


def _ours_fewer(fac: FactorialMap | None, base: str) -> tuple[Sides, MethodTest | None, str | None]:
    """§V-C-2's "x % fewer steps / turns" of BIBR than joint: 100 (joint − bibr) / joint."""
    b = getattr(fac.methods["bibr"], base).mean if fac else None
    j = getattr(fac.methods["joint"], base).mean if fac else None
    value = 100 * (j - b) / j if b is not None and j else None
    direction = None if value is None else ("bibr<joint" if value > 0 else "bibr>joint" if value < 0 else "bibr=joint")
    return {"total": _side(value, None, None)}, (fac.tests[base] if fac else None), direction


def _ours_factorial(f: FactorialMethod, key: str) -> Side:
    """One method's side of a Fig. 3–7 metric."""
    if key == "first_full_round_success":
        return _from_ci(f.first_full_round_success_percent)
    if key == "final_success":
        return _from_ci(f.final_success_percent)
    if key == "coverage":
        pooled = f.coverage.pooled
        return _side(None if pooled is None else 100 * pooled, None, f.subjects)
    if key == "time_first_full_round":
        return _from_ci(f.time.first_full_round)
    return _from_ci({"steps": f.steps, "turns": f.turns, "difficulty": f.difficulty}[key])


def _direction(b: Any, j: Any) -> str | None:
    if b is None or j is None:
        return None
    return "bibr>joint" if b > j else "bibr<joint" if b < j else "bibr=joint"


def _paper_directions(f: dict[str, Any]) -> list[str]:
    """The paper's BIBR-vs-joint direction(s) of a figure: its own ``direction``, else from its sides
    (every pair of the values it prints, conflicts included)."""
    if f.get("direction"):
        return [f["direction"]]
    b, j = f.get("bibr") or {}, f.get("joint") or {}
    if b.get("value") is None or j.get("value") is None:
        return []
    bs = [b["value"], *(c["value"] for c in b.get("conflicts", []))]
    js = [j["value"], *(c["value"] for c in j.get("conflicts", []))]
    return sorted({_direction(x, y) for x in bs for y in js})


@dataclass(frozen=True)
class PaperRow:
    """One figure of paper_figures.toml beside ours (for one map of the data dir, when it has a task)."""

    id: str
    where: str
    quantity: str
    task: str | None
    map: str | None
    metric: str
    unit: str | None
    interval: str | None
    ours_interval: str
    claim: str | None
    note: str | None
    paper: Mapping[str, Side]
    ours: Mapping[str, Side]
    paper_direction: tuple[str, ...] | None
    ours_direction: str | None
    agrees: str
    p: float | None
    #: p adjusted by Holm's method across the report's tests (:mod:`.family`)
    p_holm: float | None = None
    #: the same figure at the participant level (:mod:`.levels`): {bibr, joint}: side; its test's p, p_holm
    participant: Mapping[str, Side] | None = None
    participant_p: float | None = None
    participant_p_holm: float | None = None
    #: Table I's rows: the mixed model's BIBR − joint (:class:`~.stats.MixedEffect`'s JSON)
    mixed_model: Mapping[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["paper_direction"] = list(self.paper_direction) if self.paper_direction else None
        return out


def _agreement(f: dict[str, Any], p: Any, paper_dirs: list[str], ours_dir: str | None) -> str:
    """Whether our BIBR-vs-joint direction is the paper's (the 'agrees' column)."""
    claim = f.get("claim", "")
    if claim.startswith("no significant difference"):
        return "no data" if p is None else ("n.s.: yes" if p >= 0.05 else "n.s.: no")
    if not paper_dirs:
        return "–"
    if ours_dir is None:
        return "no data"
    if len(paper_dirs) > 1:
        return "paper inconsistent"
    return "yes" if ours_dir == paper_dirs[0] else "no"


def is_table1_bumps(metric: str) -> bool:
    """The figures of Table I's bumps (their note says how ours are counted)."""
    return metric in ("pilot.demonstrations.bumps", "pilot.rollouts.bumps")


def bump_count_note(bc: BumpCount) -> str | None:
    """How Table I's bumps are counted, in words (None without games): for the line below Table I
    and the note of the ``--paper`` rows of bumps, which the paper counts "when the agents hit the wall"."""
    games = bc.games
    n = games["tick"] + games["hit"]
    every = "as the one game recorded them" if n == 1 else f"as all {n} games recorded them"
    if bc.used is None:
        return None
    if bc.used == "tick":
        return (f"bumps counted per tick (every tick a block pushes on a wall), {every}; the paper counts hits "
                "(\"when the agents hit the wall\")")
    head = ("bumps counted per hit (a run of refused moves with one heading counts once: the paper's \"when the "
            "agents hit the wall\")")
    if not bc.recounted:
        return f"{head}, {every}"
    hit, tick = games["hit"], games["tick"]
    return (f"{head}: {hit} {'game' if hit == 1 else 'games'} recorded them so, {tick} "
            f"{'game' if tick == 1 else 'games'} per tick, recounted per hit from {'its' if tick == 1 else 'their'} "
            "per-tick flags")


def _paper_row(rep: Report, f: dict[str, Any], map_name: str | None) -> PaperRow:
    ours, test, ours_dir = _ours(rep, f["metric"], map_name)
    p = test.p if test is not None else None
    if ours_dir is None and "bibr" in ours and "joint" in ours:
        ours_dir = _direction(ours["bibr"]["value"], ours["joint"]["value"])
    paper_dirs = _paper_directions(f)
    if any(f["metric"].startswith(x) or f["metric"].endswith(x) for x in _NO_DIRECTION):
        agrees, paper_dirs, ours_dir = "–", [], None
    else:
        agrees = _agreement(f, p, paper_dirs, ours_dir)
    return PaperRow(
        id=f["id"], where=f["where"], quantity=f["quantity"], task=f.get("task"), map=map_name,
        metric=f["metric"], unit=f.get("unit"), interval=f.get("interval"),
        ours_interval=_OURS_INTERVAL.get(f["metric"], "1.96 SEM"), claim=f.get("claim", "") or None,
        note=bump_count_note(rep.pilot.bump_count) if is_table1_bumps(f["metric"]) else f.get("note"), paper={k: dict(f[k]) for k in ("bibr", "joint", "total") if k in f}, ours=ours,
        paper_direction=tuple(paper_dirs) or None, ours_direction=ours_dir, agrees=agrees, p=p,
        p_holm=test.p_holm if test is not None else None, **_participant_fields(rep, f["metric"], map_name))


def _participant_figure(rep: Report, metric: str, map_name: str | None) -> ParticipantFigure | None:
    """The participant-level figure of a paper metric (None: the metric has none, or no data)."""
    family, _, key = metric.partition(".")
    if family == "pilot":
        return rep.pilot.participant_level.get(key)
    fac = rep.factorial.get(map_name or "")
    if family == "factorial" and fac is not None:
        return fac.participant_level.get(key)
    return None


def _participant_fields(rep: Report, metric: str, map_name: str | None) -> dict[str, Any]:
    """PaperRow's participant-level fields of a metric: the sides, the test's p and p_holm, the mixed model."""
    pf = _participant_figure(rep, metric, map_name)
    if pf is None:
        return {}
    mixed: MixedEffect | None = pf.mixed
    return {"participant": {m: _from_ci(pf.methods[m]) for m in METHODS}, "participant_p": pf.test.p,
            "participant_p_holm": pf.test.p_holm, "mixed_model": mixed.to_json() if mixed is not None else None}


def paper_rows(rep: Report) -> tuple[PaperRow, ...]:
    """Every figure of paper_figures.toml beside ours (one row per matching map of the data dir)."""
    figs = paper_figures()
    tasks = figs.get("tasks", {})
    out = []
    for f in figs["figures"]:
        task = f.get("task")
        if task:
            names = tasks.get(task, [task])
            maps = [m for m in names if m in rep.factorial] or [names[0]]
        else:
            maps = [None]
        out += [_paper_row(rep, f, map_name) for map_name in maps]
    return tuple(out)


#: the paper's headline (abstract, §V-C-1): its figure in paper_figures.toml
CLAIM_FIGURE = "fig3.first_full_round.asymmetric"


def claim_maps() -> tuple[str, ...]:
    """The maps of the paper's claim's task (the asymmetric one: paper_figures.toml's ``tasks``)."""
    f = next(x for x in paper_figures()["figures"] if x["id"] == CLAIM_FIGURE)
    return tuple(paper_figures().get("tasks", {}).get(f["task"], [f["task"]]))


def paper_claim(rep: Report) -> dict[str, Any]:
    """The test of the paper's own claim — after the first full round BIBR's learned policy succeeds more
    often than joint's on the asymmetric task (abstract: "from 29.17% to 55.55%") — by Fisher's exact test
    (two-sided): at the paper's counts (its percentages of 27 and 24 subjects: 15 and 7) and here, per map
    of the task in the data dir, with the p Holm-adjusted in the claim's own family (:mod:`.family`: the
    claim's maps; one map, p itself)."""
    from bibr_tui.report.stats import fisher

    f = next(x for x in paper_figures()["figures"] if x["id"] == CLAIM_FIGURE)
    counts = {m: (round(f[m]["value"] / 100 * f[m]["n"]), f[m]["n"]) for m in METHODS}
    at_paper = fisher(*counts["bibr"], *counts["joint"])
    here = []
    for map_name in (m for m in claim_maps() if m in rep.factorial):
        fac = rep.factorial[map_name]
        t = fac.tests["first_full_round_success"]
        here.append({"map": map_name, "p": t.p, "p_holm": t.p_holm,
                     **{m: {"successes": fac.methods[m].first_full_round_successes, "n": fac.methods[m].subjects}
                        for m in METHODS}})
    return {"id": CLAIM_FIGURE, "where": f["where"], "test": "fisher_exact (two-sided)",
            "claim": "after the first full round, BIBR's learned policy succeeds more often than joint's "
                     "on the asymmetric task",
            "paper": {**{m: {"successes": k, "n": n} for m, (k, n) in counts.items()}, "p": at_paper.p},
            "here": here}
