#!/usr/bin/env python3
"""Parameter recovery of ``bibr-tui calibrate`` (docs/simulation.md, *Parameter recovery*).

    nice -n 19 python benchmarks/recovery.py [--settings 5] [--participants 30] [--jobs 2] [--seed 1]

For each setting of known population means (spread over each parameter's plausible range, the
spreads at their defaults), simulate that many participants of the factorial protocol with the second
participant model, calibrate on their sessions, and print a Markdown table per parameter: the true and
recovered means with the 90 % interval of each setting, the correlation of true and recovered across
settings, and how many intervals cover the truth. Long: run it niced.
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", type=int, default=5)
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bootstrap", type=int, default=200)
    args = ap.parse_args()

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.calibrate import calibrate_dirs
    from bibr_tui.study.participant import Population
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.simulate import simulate

    proto = load_protocol("factorial")
    rows = []
    started = time.perf_counter()
    for k, truth in enumerate(settings(args.settings, args.seed), 1):
        d = Path(tempfile.mkdtemp(prefix="bibr-recovery-"))
        try:
            t0 = time.perf_counter()
            simulate(proto, SessionStore(d), participants=args.participants, seed=args.seed * 1000 + k,
                     noise=Population.of(truth), jobs=args.jobs)
            t1 = time.perf_counter()
            cal = calibrate_dirs([d], seed=k, bootstrap=args.bootstrap)
            t2 = time.perf_counter()
        finally:
            shutil.rmtree(d, ignore_errors=True)
        rows.append((truth, cal))
        print(f"setting {k}: simulate {t1 - t0:.0f} s, calibrate {t2 - t1:.0f} s", file=sys.stderr)

    print(f"{args.settings} settings x {args.participants} participants (factorial, --model 2, seed "
          f"{args.seed}), {time.perf_counter() - started:.0f} s\n")
    print("| parameter | true → recovered [90 % interval], per setting | r | covered |")
    print("|---|---|---|---|")
    for name in RANGES:
        cells, xs, ys, cover, n_iv = [], [], [], 0, 0
        for truth, cal in rows:
            iv = cal.intervals.get(name, {}).get("mean")
            got = cal.means[name]
            identified = not cal.notes.get(name, "").startswith("not identified")
            text = f"{truth[name]:.3g} → {got:.3g}" if identified else f"{truth[name]:.3g} → —"
            if iv is not None:
                text += f" [{iv[0]:.3g}, {iv[1]:.3g}]"
                n_iv += 1
                cover += iv[0] <= truth[name] <= iv[1]
            cells.append(text)
            if identified:
                xs.append(truth[name])
                ys.append(got)
        r = f"{pearson(xs, ys):.2f}" if len(xs) >= 3 else "not identified"
        covered = f"{cover}/{n_iv}" if n_iv else "—"
        print(f"| `{name}` | {'; '.join(cells)} | {r} | {covered} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
