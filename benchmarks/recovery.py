#!/usr/bin/env python3
"""Parameter recovery of ``bibr-tui calibrate`` (docs/simulation.md, *Parameter recovery*).

    nice -n 19 python benchmarks/recovery.py [--settings 5] [--participants 30] [--jobs 2] [--seed 1]
        [--bootstrap B] [--keep DIR] [--reuse DIR] [--simulate-only]

For each setting of known population means (spread over each parameter's plausible range, the
spreads at their defaults), simulate that many participants of the factorial protocol with the second
participant model, calibrate on their sessions, and print a Markdown table per parameter: the true and
recovered means with the 90 % interval of each setting, the correlation of true and recovered across
settings, and how many intervals cover the truth. Long: run it niced. ``--keep DIR`` keeps each
setting's simulated sessions in DIR/setting-K; ``--reuse DIR`` calibrates those again without
simulating (the same settings and seed); ``--keep DIR --simulate-only`` simulates them and stops (the
sessions do not depend on calibrate, so they can be made while calibrate is worked on).
"""

from __future__ import annotations

import argparse
import math
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

#: each parameter's plausible range for the settings (the ones calibrate estimates, and the others,
#: which are varied too so the estimates are shown not to lean on their defaults)
RANGES = {
    "timing_sd_ms": (15.0, 60.0),
    "timing_bias_ms": (-60.0, 20.0),
    "dual_task_sd_ms": (10.0, 60.0),
    "correction_floor_ms": (100.0, 250.0),
    "correction_median_ms": (150.0, 450.0),
    "correction_sigma": (0.3, 0.8),
    "wrong_turn": (0.01, 0.08),
    "practice_rate": (0.0, 0.3),
    "focus_dwell_ms": (200.0, 800.0),
    "switch_cost_ms": (80.0, 300.0),
    "temperature": (0.2, 1.5),
}


def settings(k: int, seed: int) -> list[dict[str, float]]:
    """``k`` settings: per parameter the k evenly spaced values of its range, in an order shuffled per
    parameter (a Latin hypercube), so the parameters vary independently across settings."""
    rng = random.Random(seed)
    cols = {}
    for name, (lo, hi) in RANGES.items():
        vals = [lo + (hi - lo) * i / (k - 1) for i in range(k)]
        rng.shuffle(vals)
        cols[name] = vals
    return [{n: cols[n][i] for n in RANGES} for i in range(k)]


def pearson(xs: list[float], ys: list[float]) -> float:
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    sx = math.sqrt(sum((x - mx) ** 2 for x in xs))
    sy = math.sqrt(sum((y - my) ** 2 for y in ys))
    return sxy / (sx * sy) if sx and sy else float("nan")


def bound(x: float, truth: float) -> str:
    """An interval's bound to 3 significant digits, or more where at 3 it reads as the truth while it
    is not (whether the interval covers the truth must be read from the table: 0.2 → 0.24 [0.2, 0.276]
    is 0.2 → 0.24 [0.2004, 0.276], not covered)."""
    digits = 3
    while f"{x:.{digits}g}" == f"{truth:.{digits}g}" and x != truth and digits < 12:
        digits += 1
    return f"{x:.{digits}g}"


def table_row(name: str, rows: list) -> str:
    """One parameter's row: per setting the truth, the estimate and its interval ("—": no estimate;
    "n.i.": estimated, but calibrate says not identified in that setting, with or without an interval); r and coverage over the
    settings with an estimate; in how many settings it was identified: calibrate gave it an interval
    and did not name it not identified (an estimate with no interval — fewer than 5 participants
    behind it — is not counted, so the column agrees with the coverage's denominator)."""
    cells, xs, ys, cover, n_iv, ident = [], [], [], 0, 0, 0
    for truth, cal in rows:
        iv = cal.intervals.get(name, {}).get("mean")
        got = cal.means[name]
        flagged = cal.notes.get(name, "").startswith("not identified")
        if name not in cal.estimated:
            cells.append(f"{truth[name]:.3g} → —")
            continue
        text = f"{truth[name]:.3g} → {got:.3g}"
        if iv is not None:
            text += f" [{bound(iv[0], truth[name])}, {bound(iv[1], truth[name])}]"
            n_iv += 1
            cover += iv[0] <= truth[name] <= iv[1]
        cells.append(text + (" n.i." if flagged else ""))
        ident += iv is not None and not flagged  # an estimate with no interval is not called identified
        xs.append(truth[name])
        ys.append(got)
    r = f"{pearson(xs, ys):.2f}" if len(xs) >= 3 else "—"
    covered = f"{cover}/{n_iv}" if n_iv else "—"
    return f"| `{name}` | {'; '.join(cells)} | {r} | {covered} | {ident}/{len(rows)} |"


def refusals(cal) -> str:
    """How many joint participants calibrate gave no joint fit of their own (the dual-task SD's), by why."""
    kinds: dict[str, int] = {}
    for why in cal.refused.values():
        why = why.split("(dual_task_sd_ms): ", 1)[-1]
        kind = ("pile past the window" if why.startswith("its pile at tick") else
                "too few turns by the pile" if "joint turns by its pile's tick" in why else why.split(" (", 1)[0])
        kinds[kind] = kinds.get(kind, 0) + 1
    said = "; ".join(f"{n} {kind}" for kind, n in sorted(kinds.items()))
    return f"joint fits refused: {len(cal.refused)}" + (f" ({said})" if said else "")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", type=int, default=5)
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bootstrap", type=int, default=200)
    ap.add_argument("--keep", type=Path, help="keep each setting's sessions in DIR/setting-K")
    ap.add_argument("--reuse", type=Path, help="calibrate the sessions --keep kept in DIR again")
    ap.add_argument("--simulate-only", action="store_true", help="with --keep: simulate the sessions, no calibration")
    args = ap.parse_args()
    if args.simulate_only and args.keep is None:
        ap.error("--simulate-only needs --keep DIR")

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.calibrate import calibrate_dirs
    from bibr_tui.study.participant import Population
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.simulate import simulate

    proto = load_protocol("factorial")
    rows = []
    started = time.perf_counter()
    for k, truth in enumerate(settings(args.settings, args.seed), 1):
        kept = args.keep or args.reuse
        d = kept / f"setting-{k}" if kept else Path(tempfile.mkdtemp(prefix="bibr-recovery-"))
        try:
            t0 = time.perf_counter()
            if args.reuse is None:
                simulate(proto, SessionStore(d), participants=args.participants, seed=args.seed * 1000 + k,
                         noise=Population.of(truth), jobs=args.jobs)
            t1, c1 = time.perf_counter(), time.process_time()
            if args.simulate_only:
                print(f"setting {k}: simulate {t1 - t0:.0f} s", file=sys.stderr)
                continue
            cal = calibrate_dirs([d], seed=k, bootstrap=args.bootstrap)
            t2, c2 = time.perf_counter(), time.process_time()
        finally:
            if not kept:
                shutil.rmtree(d, ignore_errors=True)
        rows.append((truth, cal))
        print(f"setting {k}: simulate {t1 - t0:.0f} s, calibrate {t2 - t1:.0f} s ({c2 - c1:.0f} s of CPU); "
              f"{refusals(cal)}; own practice rates refused: {len(cal.rate_refused)}", file=sys.stderr)

    if args.simulate_only:
        return 0
    print(f"{args.settings} settings x {args.participants} participants (factorial, --model 2, seed "
          f"{args.seed}), {time.perf_counter() - started:.0f} s\n")
    print("| parameter | true → recovered [90 % interval], per setting | r | covered | identified |")
    print("|---|---|---|---|---|")
    for name in RANGES:
        print(table_row(name, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
