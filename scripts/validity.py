"""The simulator beside the paper, and how BIBR - joint moves with the participant model's attention.

Runs the comparison of docs/validity.md: simulated participants of both experiments (the factorial
protocol, Experiment 2, and the pilot protocol, Experiment 1) into a fresh data dir per setting, then
``bibr-tui report --paper --format json`` on it, and prints

1. the whole paper table of the first setting (the report's ``--paper --format csv`` as Markdown);
2. a sensitivity table: per setting of the attention parameters, BIBR - joint on Table I (demonstration
   steps, turns, bumps; learned rollouts' success) and Fig. 3 (success after the first full round, per
   map), beside the paper's BIBR - joint.

Nothing is fitted: each setting is simulated at the model's defaults but for the parameters it names.

    python scripts/validity.py --seed 2026 --jobs 2 --out-dir runs/          # defaults + the sweep
    python scripts/validity.py --seed 2026 --quick                           # 6 + 3 participants, 2 settings

Every session file stays in ``--out-dir`` (one data dir per setting) so any figure can be checked with
``bibr-tui report --data-dir DIR --include-simulated --paper``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

#: the rows of the report's paper table (their ids) that the sensitivity table shows, with a label
ROWS = (
    ("table1.demonstrations.steps", "Table I demo steps"),
    ("table1.demonstrations.turns", "Table I demo turns"),
    ("table1.demonstrations.bumps", "Table I demo bumps"),
    ("table1.learned.success_percent", "Table I learned success %"),
    ("table1.learned.steps", "Table I learned steps"),
    ("fig3.first_full_round.symmetric", "Fig. 3a first-round success %"),
    ("fig3.first_full_round.asymmetric", "Fig. 3b first-round success %"),
)

#: (label, simulate flags): the default model first, then one attention parameter moved at a time
SWEEP = (
    ("defaults (dwell 400 ms, switch 150 ms)", ()),
    ("attention off (dwell 0, switch 0)", ("--focus-dwell-ms", "0", "--switch-cost-ms", "0")),
    ("dwell 200 ms", ("--focus-dwell-ms", "200")),
    ("dwell 800 ms", ("--focus-dwell-ms", "800")),
    ("switch 0 ms", ("--switch-cost-ms", "0")),
    ("switch 300 ms", ("--switch-cost-ms", "300")),
    ("switch 600 ms", ("--switch-cost-ms", "600")),
)


def bibr(*args: str) -> str:
    done = subprocess.run([sys.executable, "-m", "bibr_tui", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bibr-tui {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def run_setting(data: Path, flags: tuple[str, ...], a: argparse.Namespace) -> dict:
    common = ("--seed", str(a.seed), "--data-dir", str(data), "--jobs", str(a.jobs), "--model", str(a.model))
    bibr("simulate", "--participants", str(a.participants), *common, *flags)
    bibr("simulate", "--participants", str(a.pilot), "--protocol", "pilot", *common, *flags)
    return report_of(data)


def report_of(data: Path) -> dict:
    return json.loads(bibr("report", "--data-dir", str(data), "--include-simulated", "--format", "json"))


def _value(side: dict | None, method: str) -> float | None:
    v = (side or {}).get(method) or {}
    return v.get("value")


def differences(report: dict) -> dict[str, tuple[float | None, float | None, float | None]]:
    """Per ROWS label: (BIBR - joint simulated, its p, BIBR - joint in the paper)."""
    out = {}
    for rid, label in ROWS:
        row = next((r for r in report["paper"] if r["id"] == rid), None)
        if row is None:
            out[label] = (None, None, None)
            continue
        ob, oj = _value(row["ours"], "bibr"), _value(row["ours"], "joint")
        pb, pj = _value(row["paper"], "bibr"), _value(row["paper"], "joint")
        ours = ob - oj if ob is not None and oj is not None else None
        paper = pb - pj if pb is not None and pj is not None else None
        out[label] = (ours, row.get("p"), paper)
    return out


def _fig(x: str) -> str:
    """A figure of the report's CSV as docs/validity.md prints it: at most 2 decimals, no trailing zeros."""
    if x in ("", None):
        return ""
    v = float(x)
    return f"{v:,.0f}" if v.is_integer() and abs(v) >= 1000 else f"{round(v, 2):g}"


def _side(row: dict, side: str, method: str) -> str:
    value = _fig(row[f"{side}_{method}"])
    if not value:
        return "—"
    pm, n = _fig(row[f"{side}_{method}_pm"]), row[f"{side}_{method}_n"]
    return value + (f" ± {pm}" if pm else "") + (f" (n={n})" if n else "")


def paper_markdown(csv_text: str) -> str:
    """The report's ``--paper --format csv`` as the Markdown table of docs/validity.md."""
    import csv
    import io

    head = ("| where | quantity | map | BIBR paper | BIBR simulated | joint paper | joint simulated "
            "| direction agrees | p (simulated) |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in csv.DictReader(io.StringIO(csv_text)):
        cells = [r["where"], r["quantity"], r["map"]]
        sides = {}
        for s in ("paper", "ours"):
            if not (r[f"{s}_bibr"] or r[f"{s}_joint"]) and r[f"{s}_total"]:
                sides[s] = (f"both: {_fig(r[f'{s}_total'])}", "")  # one figure for both methods
            else:
                sides[s] = (_side(r, s, "bibr"), _side(r, s, "joint"))
        cells += [sides["paper"][0], sides["ours"][0], sides["paper"][1], sides["ours"][1]]
        cells += [r["agrees"], f"{float(r['p']):.2g}" if r["p"] else ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _num(x: float | None, digits: int = 2) -> str:
    return "—" if x is None else f"{x:+.{digits}f}"


def _p(x: float | None) -> str:
    return "" if x is None else f"{x:.2g}"


def sensitivity_table(results: list[tuple[str, dict]]) -> str:
    labels = [label for _, label in ROWS]
    head = "| setting | " + " | ".join(labels) + " |"
    lines = [head, "|" + "---|" * (len(labels) + 1)]
    paper = differences(results[0][1])
    lines.append("| **paper** | " + " | ".join(_num(paper[lb][2]) for lb in labels) + " |")
    for name, rep in results:
        d = differences(rep)
        cells = [f"{_num(d[lb][0])} (p {_p(d[lb][1])})" if d[lb][0] is not None else "—" for lb in labels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--participants", type=int, default=51, help="Experiment 2 participants (default 51)")
    ap.add_argument("--pilot", type=int, default=7, help="Experiment 1 subjects (default 7)")
    ap.add_argument("--model", type=int, choices=(1, 2), default=2, help="participant model (default 2)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out-dir", type=Path, default=Path("validity-runs"),
                    help="one data dir per setting is made here (refused if one exists)")
    ap.add_argument("--quick", action="store_true", help="6 + 3 participants and two settings: a smoke run")
    ap.add_argument("--no-sweep", action="store_true", help="only the defaults")
    ap.add_argument("--reuse", action="store_true",
                    help="a setting whose data dir exists is reported as it is, not simulated again "
                         "(to finish an interrupted run: delete the last, unfinished setting's dir first)")
    a = ap.parse_args(argv)
    sweep = SWEEP[:1] if a.no_sweep else SWEEP
    if a.quick:
        a.participants, a.pilot, sweep = 6, 3, SWEEP[:2]
    results = []
    for i, (name, flags) in enumerate(sweep):
        data = a.out_dir / f"setting-{i}"
        t0 = time.perf_counter()
        if data.exists() and a.reuse:
            results.append((name, report_of(data)))
        elif data.exists():
            raise SystemExit(f"{data} exists: give another --out-dir (or --reuse)")
        else:
            results.append((name, run_setting(data, flags, a)))
        print(f"{name}: {time.perf_counter() - t0:.0f} s -> {data}", file=sys.stderr)
    print(paper_markdown(bibr("report", "--data-dir", str(a.out_dir / "setting-0"), "--include-simulated",
                              "--paper", "--format", "csv")))
    print()
    print(sensitivity_table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
