#!/usr/bin/env python3
"""Held-out prediction of ``bibr-tui calibrate`` (docs/simulation.md, *Held-out prediction*).

    nice -n 19 python benchmarks/heldout.py [--participants 30] [--jobs 2] [--seed 7] [--bootstrap B]
        [--keep DIR [--simulate-only] | --reuse DIR]

"Observed" participants (the second model at its defaults: simulated, since no people's key logs are
at hand) play the factorial protocol; calibrate sees only their symmetric game (the asymmetric game
is cut from each record, and the practice game, on its own map, too); then as many participants
drawn from the calibrated population play the asymmetric game alone, and their demonstrations give a
90 % predictive interval (5th-95th percentile) of each demonstration's turns, bumps and time steps
(per taught block), per method. Printed: the intervals and the share of the observed asymmetric
demonstrations inside them (90 % if the prediction is right), and the same for the participants'
means against the predicted participants' means. ``--keep DIR`` keeps the observed participants'
sessions in DIR/observed (``--simulate-only``: and stops there); ``--reuse DIR`` calibrates and
predicts from those again without simulating them (the same seed gives the same sessions: they do not
depend on calibrate).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

ASYMMETRIC_ONLY = """
name = "asymmetric-only"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 5
max_rounds = 5
stop_on_success = true
n_estimators = 10
motion = "pixels"
# the factorial protocol's choices, so observed and predicted demonstrations count alike
bump_count = "hit"
horizon_rule = "free_cells"
features = "joint"
aggregate_rounds = false
[[games]]
label = "asymmetric"
map = "asymmetric"
"""


def demos(data_dir: Path, label: str) -> dict[str, list[tuple[str, dict]]]:
    """Per method, (session id, per-demonstration metrics per taught block) of the games ``label``."""
    out: dict[str, list[tuple[str, dict]]] = {"bibr": [], "joint": []}
    for p in sorted((data_dir / "sessions").glob("*.json")):
        rec = json.loads(p.read_text())
        for g in rec["games"]:
            if g["label"] != label:
                continue
            for r in g["rounds"]:
                taught = r["demonstrated_agents"]
                for e in r["demonstrations"]:
                    if e["status"] != "complete":
                        continue
                    m = e["metrics"]
                    out[g["method"]].append((rec["session_id"], {
                        k: sum(m[k][i] for i in taught) / len(taught) for k in ("turns", "bumps", "steps")}))
    return out


def symmetric_only(src: Path, dst: Path) -> None:
    """The sessions of ``src`` with only their symmetric game, in ``dst``."""
    (dst / "sessions").mkdir(parents=True)
    for p in (src / "sessions").glob("*.json"):
        rec = json.loads(p.read_text())
        rec["games"] = [g for g in rec["games"] if g["label"] == "symmetric"]
        (dst / "sessions" / p.name).write_text(json.dumps(rec))


def quantiles(xs: list[float]) -> tuple[float, float]:
    xs = sorted(xs)
    return xs[int(0.05 * (len(xs) - 1))], xs[int(round(0.95 * (len(xs) - 1)))]


def means(rows: list[tuple[str, dict]], key: str) -> list[float]:
    by: dict[str, list[float]] = {}
    for sid, m in rows:
        by.setdefault(sid, []).append(m[key])
    return [sum(v) / len(v) for v in by.values()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--bootstrap", type=int, default=100)
    ap.add_argument("--keep", type=Path, help="keep the observed participants' sessions in DIR/observed")
    ap.add_argument("--reuse", type=Path, help="calibrate and predict from the sessions --keep kept in DIR")
    ap.add_argument("--simulate-only", action="store_true", help="with --keep: simulate the observed, no more")
    args = ap.parse_args()
    if args.simulate_only and args.keep is None:
        ap.error("--simulate-only needs --keep DIR")

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.calibrate import calibrate_dirs
    from bibr_tui.study.participant import Population
    from bibr_tui.study.protocol import load_protocol, parse_protocol
    from bibr_tui.study.simulate import simulate

    tmp = Path(tempfile.mkdtemp(prefix="bibr-heldout-"))
    try:
        kept = args.keep or args.reuse
        observed = kept / "observed" if kept else tmp / "observed"
        cut, predicted = tmp / "symmetric", tmp / "predicted"
        if args.reuse is None:
            simulate(load_protocol("factorial"), SessionStore(observed), participants=args.participants,
                     seed=args.seed, noise=Population(), jobs=args.jobs)
        if args.simulate_only:
            return 0
        symmetric_only(observed, cut)
        cal = calibrate_dirs([cut], seed=args.seed, bootstrap=args.bootstrap)
        simulate(parse_protocol(ASYMMETRIC_ONLY), SessionStore(predicted), participants=args.participants,
                 seed=args.seed + 1, noise=cal.population(), jobs=args.jobs)
        obs, pred = demos(observed, "asymmetric"), demos(predicted, "asymmetric")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"calibrated on the symmetric games of {cal.sessions} participants (seed {args.seed}); "
          f"{args.participants} predicted participants on asymmetric\n")
    print("| method | quantity (per taught block) | 90 % predictive interval, a demonstration | observed inside "
          "| interval, a participant's mean | observed participants inside |")
    print("|---|---|---|---|---|---|")
    for method in ("bibr", "joint"):
        for key in ("turns", "bumps", "steps"):
            lo, hi = quantiles([m[key] for _, m in pred[method]])
            xs = [m[key] for _, m in obs[method]]
            inside = sum(lo <= x <= hi for x in xs)
            mlo, mhi = quantiles(means(pred[method], key))
            ms = means(obs[method], key)
            m_in = sum(mlo <= x <= mhi for x in ms)
            print(f"| {method} | {key} | [{lo:.4g}, {hi:.4g}] | {inside}/{len(xs)} ({100 * inside / max(1, len(xs)):.0f} %) "
                  f"| [{mlo:.4g}, {mhi:.4g}] | {m_in}/{len(ms)} ({100 * m_in / max(1, len(ms)):.0f} %) |")
    print(file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
