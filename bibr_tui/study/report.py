"""``bibr-tui report``: the paper's tables and figures from the session files.

Definitions (docs/report.md sets each beside the paper's wording):

- which sessions: finished ones (``finished_at`` set), not simulated unless asked,
  not ``play``; practice games are left out. Everything left out is counted.
  *Within* sessions (condition ``within``, Experiment 1) feed Table I; *between*
  sessions (condition ``bibr`` or ``joint``, Experiment 2) feed Fig. 3–7.
- an episode's steps / turns / bumps: the mean over the agents the person drove
  (demonstrations: the demonstrated agent(s); rollouts: both agents);
- mean ± SEM, SEM = sample standard deviation (ddof 1) / √n;
- Fig. 3: a subject's game succeeds *after the first full round* when a rollout
  of round ≤ 1 (joint) or ≤ 2 (BIBR: both agents taught once) succeeded, and
  *by the last round* when any of its rollouts succeeded; Fisher's exact test;
- Fig. 4/5: steps / turns of each succeeding game's last successful rollout,
  mean ± 1.96 SEM; Welch's t-test;
- Fig. 6: survey difficulty, mean ± 95 % t-interval; Mann–Whitney U;
- Fig. 7: coverage = visited free cells / free cells, counting every cell either
  agent stood on in the complete demonstrations (pooled over subjects; the
  per-subject mean is given too).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bibr_tui.study.records import MAX_SESSION_BYTES, READABLE_SCHEMA_VERSIONS, SessionStore
from bibr_tui.world.maps import MapError, parse_map

METHODS = ("bibr", "joint")
CSV_COLUMNS = ("session", "participant", "simulated", "condition", "protocol", "motion", "game", "map", "method",
               "practice",
               "round", "kind", "index", "status", "steps_0", "steps_1", "turns_0", "turns_1", "bumps_0", "bumps_1",
               "collisions_0", "collisions_1", "success", "success_rate")


# --- loading ------------------------------------------------------------------------------------

@dataclass
class Loaded:
    sessions: list[dict[str, Any]] = field(default_factory=list)
    unreadable: list[tuple[str, str]] = field(default_factory=list)


def _check_record(rec: Any) -> str | None:
    """The first structural problem of a session record (None: usable)."""
    if not isinstance(rec, dict):
        return "not a JSON object"
    if rec.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        return (f"schema_version {rec.get('schema_version')!r}, this bibr-tui reads "
                f"{', '.join(map(str, READABLE_SCHEMA_VERSIONS))}")
    for key in ("session_id", "participant_id", "simulated", "protocol", "condition", "games", "finished_at"):
        if key not in rec:
            return f"missing {key!r}"
    if not isinstance(rec["games"], list):
        return "'games' is not a list"
    try:
        for g in rec["games"]:
            for key in ("label", "map", "map_rows", "method", "practice", "status", "rounds"):
                if key not in g:
                    return f"a game lacks {key!r}"
            for r in g["rounds"]:
                for ep in [*r["demonstrations"], *([r["rollout"]] if r.get("rollout") else [])]:
                    for key in ("kind", "status", "ticks", "final_positions", "metrics"):
                        if key not in ep:
                            return f"an episode lacks {key!r}"
                    for key in ("steps", "turns", "bumps", "collisions"):
                        v = ep["metrics"][key]
                        if not (isinstance(v, list) and len(v) == 2):
                            return f"metrics.{key} is not a pair"
    except (TypeError, KeyError, AttributeError) as exc:
        return f"malformed: {exc}"
    return None


def load_sessions(data_dir: Path) -> Loaded:
    """Every session file of a data dir; unreadable ones are named with the reason, never touched."""
    out = Loaded()
    folder = SessionStore(data_dir).sessions_dir
    if not folder.is_dir():
        return out
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or path.suffix != ".json":
            continue
        try:
            if not path.is_file():
                out.unreadable.append((str(path), "not a regular file"))
                continue
            size = path.stat().st_size
            if size > MAX_SESSION_BYTES:
                out.unreadable.append((str(path), f"{size} bytes, over the {MAX_SESSION_BYTES // 2**20} MiB limit"))
                continue
            rec = json.loads(path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError:
            out.unreadable.append((str(path), "not UTF-8"))
            continue
        except json.JSONDecodeError as exc:
            out.unreadable.append((str(path), f"not valid JSON ({exc.msg} at line {exc.lineno})"))
            continue
        except OSError as exc:
            out.unreadable.append((str(path), f"cannot read: {exc.strerror or exc}"))
            continue
        problem = _check_record(rec)
        if problem:
            out.unreadable.append((str(path), problem))
        else:
            out.sessions.append(rec)
    return out


# --- statistics -------------------------------------------------------------------------------------

def mean_sem(xs: Iterable[float]) -> dict[str, Any]:
    v = [float(x) for x in xs]
    n = len(v)
    if n == 0:
        return {"n": 0, "mean": None, "sem": None}
    m = sum(v) / n
    if n < 2:
        return {"n": n, "mean": m, "sem": None}
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    return {"n": n, "mean": m, "sem": sd / math.sqrt(n)}


def with_ci(xs: list[float], kind: str) -> dict[str, Any]:
    """mean ± half-width: kind "1.96sem" (Fig. 4/5) or "t95" (Fig. 6, 95 % t-interval)."""
    d = mean_sem(xs)
    if d["sem"] is None:
        d["half_width"] = None
    elif kind == "1.96sem":
        d["half_width"] = 1.96 * d["sem"]
    else:
        from scipy.stats import t

        d["half_width"] = float(t.ppf(0.975, d["n"] - 1)) * d["sem"]
    d["interval"] = kind
    return d


def fisher(a_succ: int, a_n: int, b_succ: int, b_n: int) -> dict[str, Any]:
    if a_n == 0 or b_n == 0:
        return {"test": "fisher_exact", "p": None}
    from scipy.stats import fisher_exact

    res = fisher_exact([[a_succ, a_n - a_succ], [b_succ, b_n - b_succ]])
    return {"test": "fisher_exact", "odds_ratio": _num(res.statistic), "p": _num(res.pvalue)}


def welch(a: list[float], b: list[float]) -> dict[str, Any]:
    if len(a) < 2 or len(b) < 2:
        return {"test": "welch_t", "p": None}
    from scipy.stats import ttest_ind

    res = ttest_ind(a, b, equal_var=False)
    return {"test": "welch_t", "t": _num(res.statistic), "p": _num(res.pvalue)}


def mann_whitney(a: list[float], b: list[float]) -> dict[str, Any]:
    if not a or not b:
        return {"test": "mann_whitney_u", "p": None}
    from scipy.stats import mannwhitneyu

    res = mannwhitneyu(a, b, alternative="two-sided")
    return {"test": "mann_whitney_u", "u": _num(res.statistic), "p": _num(res.pvalue)}


def _num(x: Any) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


# --- episodes ------------------------------------------------------------------------------------------

def agent_mean(ep: dict[str, Any], metric: str, agents: Iterable[int]) -> float:
    vals = [ep["metrics"][metric][i] for i in agents]
    return sum(vals) / len(vals)


def session_motion(rec: dict[str, Any]) -> dict[str, Any]:
    """The motion model of a session (version-1 files: the cells model)."""
    st = rec.get("settings") or {}
    if "motion" not in st:
        return {"motion": "cells", "cell_px": 1, "block_px": 1}
    return st


def visited_cells(ep: dict[str, Any], motion: dict[str, Any] | None = None) -> set[tuple[int, int]]:
    """Map cells visited: those holding a block's centre (cells model: the block's cell)."""
    if motion is None or motion.get("motion", "cells") == "cells":
        def cell(p):
            return (p[0], p[1])
    else:
        cp, half = motion["cell_px"], motion["block_px"] // 2

        def cell(p):
            return ((p[1] + half) // cp, (p[0] + half) // cp)
    cells = set()
    for t in ep["ticks"]:
        for p in t["positions"]:
            cells.add(cell(p))
    for p in ep["final_positions"]:
        cells.add(cell(p))
    return cells


def first_full_round(method: str) -> int:
    """§V-C-1: "we consider the first round for BIBR to really be the second round"."""
    return 2 if method == "bibr" else 1


# --- the report ----------------------------------------------------------------------------------------

def build(loaded: Loaded, *, include_simulated: bool = False, motion: str = "pixels") -> dict[str, Any]:
    """The report over the sessions of one motion model (the others are counted as excluded: a step
    of 2 px and a step of one cell do not average)."""
    excluded = {"unreadable": len(loaded.unreadable), "simulated_sessions": 0, "unfinished_sessions": 0,
                "play_sessions": 0, "other_motion_sessions": 0, "practice_games": 0, "games_not_finished": 0}
    within: list[dict] = []
    between: list[dict] = []
    for s in loaded.sessions:
        if session_motion(s)["motion"] != motion:
            excluded["other_motion_sessions"] += 1
        elif s["simulated"] and not include_simulated:
            excluded["simulated_sessions"] += 1
        elif not s["finished_at"]:
            excluded["unfinished_sessions"] += 1
        elif s["protocol"] == "play":
            excluded["play_sessions"] += 1
        elif s["condition"] == "within":
            within.append(s)
        else:
            between.append(s)

    def games(sessions: list[dict]):
        for s in sessions:
            for g in s["games"]:
                if g["practice"]:
                    excluded["practice_games"] += 1
                elif g["status"] == "in_progress":
                    excluded["games_not_finished"] += 1
                else:
                    yield s, g

    # Table I -------------------------------------------------------------------------------
    pilot: dict[str, Any] = {}
    demos: dict[str, list[dict]] = defaultdict(list)
    rolls: dict[str, list[dict]] = defaultdict(list)
    for s, g in games(within):
        for r in g["rounds"]:
            agents = r["demonstrated_agents"]
            demos[g["method"]].extend((d, agents) for d in r["demonstrations"] if d["status"] == "complete")
            if r.get("rollout"):
                rolls[g["method"]].append(r["rollout"])
    for m in METHODS:
        d, ro = demos.get(m, []), rolls.get(m, [])
        pilot[m] = {
            "demonstrations": {"count": len(d), **{k: mean_sem(agent_mean(e, k, a) for e, a in d)
                                                 for k in ("steps", "turns", "bumps")}},
            "rollouts": {"count": len(ro),
                         "success_percent": mean_sem(100.0 * bool(e["success"]) for e in ro),
                         "success_rate": mean_sem(e["success_rate"] for e in ro),
                         **{k: mean_sem(agent_mean(e, k, (0, 1)) for e in ro) for k in ("steps", "turns", "bumps")}},
        }

    # Fig. 3–7 ------------------------------------------------------------------------------
    by: dict[tuple[str, str], list[tuple[dict, dict]]] = defaultdict(list)
    maps_rows: dict[str, list[str]] = {}
    for s, g in games(between):
        by[(g["map"], g["method"])].append((s, g))
        maps_rows.setdefault(g["map"], g["map_rows"])
    factorial: dict[str, Any] = {}
    heat: dict[str, dict[str, dict[tuple[int, int], int]]] = {}
    for map_name in sorted(maps_rows):
        factorial[map_name] = {}
        heat[map_name] = {}
        try:
            world = parse_map("name: x\n\n" + "\n".join(maps_rows[map_name]) + "\n")
            n_free = len(world.free)
        except MapError:
            world, n_free = None, 0
        for m in METHODS:
            entries = by.get((map_name, m), [])
            first = 0
            final = 0
            steps, turns, ratings = [], [], []
            pooled: set[tuple[int, int]] = set()
            visits: dict[tuple[int, int], int] = defaultdict(int)
            per_subject = []
            for s, g in entries:
                succ_rounds = [r["index"] for r in g["rounds"] if r.get("rollout") and r["rollout"]["success"]]
                if succ_rounds and min(succ_rounds) <= first_full_round(m):
                    first += 1
                if succ_rounds:
                    final += 1
                    last = max((r for r in g["rounds"] if r.get("rollout") and r["rollout"]["success"]),
                               key=lambda r: r["index"])["rollout"]
                    steps.append(agent_mean(last, "steps", (0, 1)))
                    turns.append(agent_mean(last, "turns", (0, 1)))
                survey = s.get("survey") or {}
                rating = (survey.get("ratings") or {}).get(g["label"])
                if isinstance(rating, int):
                    ratings.append(rating)
                mine: set[tuple[int, int]] = set()
                for r in g["rounds"]:
                    for d in r["demonstrations"]:
                        if d["status"] != "complete":
                            continue
                        cells = visited_cells(d, session_motion(s))
                        mine |= cells
                        for cell in cells:
                            visits[cell] += 1
                pooled |= mine
                if n_free:
                    per_subject.append(len(mine) / n_free)
            n = len(entries)
            factorial[map_name][m] = {
                "subjects": n,
                "first_full_round": first_full_round(m),
                "first_full_round_success": (first / n) if n else None,
                "first_full_round_successes": first,
                "final_success": (final / n) if n else None,
                "final_successes": final,
                "steps": with_ci(steps, "1.96sem"),
                "turns": with_ci(turns, "1.96sem"),
                "difficulty": with_ci(ratings, "t95"),
                "coverage": {"pooled": (len(pooled) / n_free) if n_free and entries else None,
                             "per_subject": mean_sem(per_subject), "free_cells": n_free},
            }
            factorial[map_name][m]["_values"] = {"steps": steps, "turns": turns, "difficulty": ratings}
            heat[map_name][m] = dict(visits)
        fb, fj = factorial[map_name]["bibr"], factorial[map_name]["joint"]
        factorial[map_name]["tests"] = {
            "first_full_round_success": fisher(fb["first_full_round_successes"], fb["subjects"],
                                               fj["first_full_round_successes"], fj["subjects"]),
            "final_success": fisher(fb["final_successes"], fb["subjects"], fj["final_successes"], fj["subjects"]),
            "steps": welch(fb["_values"]["steps"], fj["_values"]["steps"]),
            "turns": welch(fb["_values"]["turns"], fj["_values"]["turns"]),
            "difficulty": mann_whitney(fb["_values"]["difficulty"], fj["_values"]["difficulty"]),
        }
        for m in METHODS:
            factorial[map_name][m].pop("_values")
    return {
        "included": {"within_sessions": len(within), "between_sessions": len(between),
                     "simulated_included": include_simulated, "motion": motion},
        "excluded": excluded,
        "unreadable": [{"path": p, "reason": why} for p, why in loaded.unreadable],
        "pilot": pilot,
        "factorial": factorial,
        "_heat": heat,
        "_maps": maps_rows,
    }


def episode_rows(loaded: Loaded, *, include_simulated: bool = False) -> list[dict[str, Any]]:
    """Tidy rows, one per episode, of the sessions the figures use (practice kept, flagged)."""
    rows = []
    for s in loaded.sessions:
        if (s["simulated"] and not include_simulated) or not s["finished_at"]:
            continue
        for g in s["games"]:
            for r in g["rounds"]:
                eps = [(k, d) for k, d in enumerate(r["demonstrations"], 1)]
                if r.get("rollout"):
                    eps.append((1, r["rollout"]))
                for k, ep in eps:
                    m = ep["metrics"]
                    rows.append({
                        "session": s["session_id"], "participant": s["participant_id"], "simulated": s["simulated"],
                        "condition": s["condition"], "protocol": s["protocol"],
                        "motion": session_motion(s)["motion"], "game": g["label"], "map": g["map"],
                        "method": g["method"], "practice": g["practice"], "round": r["index"], "kind": ep["kind"],
                        "index": k, "status": ep["status"],
                        **{f"{name}_{i}": m[name][i] for name in ("steps", "turns", "bumps", "collisions") for i in (0, 1)},
                        "success": ep.get("success", ""), "success_rate": ep.get("success_rate", ""),
                    })
    return rows


# --- output --------------------------------------------------------------------------------------------

def public(report: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in report.items() if not k.startswith("_")}


def to_json(report: dict[str, Any]) -> str:
    return json.dumps(public(report), indent=2)


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def _fmt(d: dict[str, Any] | None, key: str = "sem", digits: int = 2) -> str:
    if not d or d.get("mean") is None:
        return "–"
    spread = d.get(key)
    return f"{d['mean']:.{digits}f}" + (f" ± {spread:.{digits}f}" if spread is not None else "")


def _frac(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.2f} %"


def _p(t: dict[str, Any]) -> str:
    return "–" if t.get("p") is None else f"p = {t['p']:.3g}"


HEAT_SHADES = " ░▒▓█"


def heat_map(rows: list[str], visits: dict[tuple[int, int], int]):
    from rich.text import Text

    """Walls ``##``; free cells by the number of complete demonstrations that visited them:
    ``··`` none, then ``░ ▒ ▓ █`` up to the most-visited cell."""
    top = max(visits.values(), default=0)
    out = Text()
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch == "#":
                out.append("##", style="grey42")
                continue
            v = visits.get((r, c), 0)
            if v == 0:
                out.append("··", style="grey50")
            else:
                k = 1 + min(3, (4 * (v - 1)) // top) if top else 1
                out.append(HEAT_SHADES[k] * 2, style="bold orange1")
        out.append("\n")
    return out


def print_text(report: dict[str, Any], console=None) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    console = console or Console(highlight=False)
    inc, exc = report["included"], report["excluded"]
    console.print(Text("bibr-tui report", style="bold"))
    console.print(Text(f"Sessions used: {inc['within_sessions']} within (Experiment 1), {inc['between_sessions']} "
                       f"between (Experiment 2); simulated sessions {'included' if inc['simulated_included'] else 'excluded'}."))
    console.print(Text("Left out: " + ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in exc.items())))
    for u in report["unreadable"]:
        console.print(Text(f"  unreadable: {u['path']}: {u['reason']}", style="yellow"))

    if not inc["within_sessions"]:
        console.print(Text("Table I: no within-subject (Experiment 1, pilot) sessions."))
    t = Table(title=Text("Table I — pilot (Experiment 1): demonstrations and learned rollouts, mean ± SEM"))
    for col in ("", "method", "trials", "successes %", "success rate", "time steps", "turns", "bumps"):
        t.add_column(Text(col))
    for kind in ("demonstrations", "rollouts"):
        for m in METHODS:
            d = report["pilot"][m][kind]
            t.add_row(*(Text(x) for x in (
                "demos" if kind == "demonstrations" else "learned", m, str(d["count"]),
                _fmt(d.get("success_percent")) if kind == "rollouts" else "n/a",
                _fmt(d.get("success_rate")) if kind == "rollouts" else "n/a",
                _fmt(d["steps"]), _fmt(d["turns"]), _fmt(d["bumps"]))))
    if inc["within_sessions"]:
        console.print(t)

    fac = report["factorial"]
    if not fac:
        console.print(Text("Fig. 3-7: no between-subject (Experiment 2, factorial) sessions."))
        return
    t3 = Table(title=Text("Fig. 3 — factorial (Experiment 2): subjects whose learned policy succeeded"))
    for col in ("map", "method", "subjects", "after first full round", "by the last round"):
        t3.add_column(Text(col))
    t45 = Table(title=Text("Fig. 4–6 — final successful rollout (mean ± 1.96 SEM) and difficulty (mean ± 95 % CI)"))
    for col in ("map", "method", "n", "steps", "turns", "difficulty (1–5)", "coverage"):
        t45.add_column(Text(col))
    tests = Table(title=Text("Tests between methods (bibr vs joint)"))
    for col in ("map", "first full round (Fisher)", "last round (Fisher)", "steps (Welch)", "turns (Welch)",
                "difficulty (Mann–Whitney)"):
        tests.add_column(Text(col))
    for map_name, per in fac.items():
        for m in METHODS:
            d = per[m]
            t3.add_row(*(Text(x) for x in (map_name, m, str(d["subjects"]),
                                           f"{_frac(d['first_full_round_success'])} (round {d['first_full_round']})",
                                           _frac(d["final_success"]))))
            t45.add_row(*(Text(x) for x in (map_name, m, str(d["steps"]["n"]), _fmt(d["steps"], "half_width"),
                                            _fmt(d["turns"], "half_width"), _fmt(d["difficulty"], "half_width"),
                                            _frac(d["coverage"]["pooled"]))))
        ts = per["tests"]
        tests.add_row(*(Text(x) for x in (map_name, _p(ts["first_full_round_success"]), _p(ts["final_success"]),
                                          _p(ts["steps"]), _p(ts["turns"]), _p(ts["difficulty"]))))
    console.print(t3)
    console.print(t45)
    console.print(tests)
    for map_name in fac:
        for m in METHODS:
            visits = report["_heat"][map_name][m]
            cov = fac[map_name][m]["coverage"]["pooled"]
            console.print(Text(f"Fig. 7 — coverage of the complete demonstrations: {map_name}, {m}: "
                               f"{_frac(cov)} of {fac[map_name][m]['coverage']['free_cells']} free cells "
                               "(## wall, ·· never visited, ░▒▓█ visited by more demonstrations)", style="bold"))
            console.print(heat_map(report["_maps"][map_name], visits))
