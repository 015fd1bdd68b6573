"""``bibr-tui power``: the power to detect BIBR − joint on one outcome per n (bibr_tui/analysis/power.py)."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from bibr_tui.cli.common import PROG, check_worlds, load_protocol, positive


def add_parser(sub) -> None:
    p = sub.add_parser(
        "power", help="power to detect BIBR - joint on one outcome, per number of participants",
        description="The power of the paper's test of one Experiment 2 outcome (--figure, an id of the paper "
                    "table) for n participants per method: each n, --replications studies of n per method are "
                    "drawn with replacement from a pool of participants recorded once: simulated (--pool P per "
                    "method, the second participant model unless --model 1, --params) or a pilot data dir "
                    "(--from-data; also a replicate --out dir), or the paper's own counts (--from-paper). A table, a plot, an image (--plot), a "
                    "preregistration block (--prereg). Definitions: docs/report.md.")
    p.add_argument("--figure", required=True, metavar="NAME",
                   help="the outcome, e.g. fig3.first_full_round.asymmetric (the paper's headline)")
    p.add_argument("--n", default="10:150:10", metavar="FROM:TO:STEP",
                   help="participants per method (completers), FROM:TO:STEP or N,N,... (default 10:150:10)")
    p.add_argument("--replications", type=positive(int), default=500, metavar="R",
                   help="resampled studies per n (default 500: Monte Carlo SE at most 2.2 points)")
    p.add_argument("--alpha", type=float, default=0.05, help="two-sided significance level (default 0.05)")
    p.add_argument("--target", type=float, default=0.8, help="the power the plan needs (default 0.8)")
    p.add_argument("--test", choices=("fisher", "z", "welch", "mann-whitney"),
                   help="default: the report's test of the outcome (Fisher for successes, Welch for steps, turns, "
                        "coverage and time, Mann-Whitney for difficulty); z: two-proportion z-test")
    src = p.add_argument_group("the pool (default: simulated)")
    src.add_argument("--from-data", metavar="DIR", help="resample the participants of this data dir (people; "
                                                       "or a replicate --out dir, or a --pool-dir)")
    src.add_argument("--from-paper", action="store_true",
                     help="the paper's own participants of a share (e.g. 15 of 27 vs 7 of 24 for the headline) as "
                          "the pool")
    src.add_argument("--include-simulated", action="store_true", help="--from-data: also its simulated sessions")
    src.add_argument("--pool", type=positive(int), default=200, metavar="P",
                     help="simulated participants per method (default 200)")
    src.add_argument("--pool-dir", metavar="DIR", help="keep the simulated pool here (resumed and reused when it "
                                                      "is the same plan; default: a temporary dir)")
    src.add_argument("--params", metavar="FILE", help="model 2's population from a params file")
    src.add_argument("--model", type=int, choices=(1, 2), default=2, help="participant model (default 2)")
    src.add_argument("--protocol", default="factorial", metavar="NAME|PATH", help="default factorial")
    src.add_argument("--seed", type=int, default=2026, help="the pool's and the resamples' seed (default 2026)")
    src.add_argument("--jobs", type=positive(int), default=1, metavar="J", help="processes simulating the pool")
    out = p.add_argument_group("output")
    out.add_argument("--format", choices=("text", "csv"), default="text",
                     help="text: the table and a terminal plot (default); csv: n,power,mc_se,normal_approximation")
    out.add_argument("--plot", metavar="FILE.svg|png", help="also the curve as an image")
    out.add_argument("--prereg", metavar="FILE", help="also the sampling plan as a Markdown preregistration block")
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> None:
    from bibr_tui.errors import UserError

    if not 0 < args.alpha < 1:
        raise UserError(f"--alpha {args.alpha}: must be between 0 and 1")
    if not 0 < args.target < 1:
        raise UserError(f"--target {args.target}: must be between 0 and 1")
    if args.from_data and args.from_paper:
        raise UserError("--from-data and --from-paper are two pools: give one")
    if (args.from_data or args.from_paper) and (args.params or args.pool_dir):
        raise UserError("--from-data resamples recorded participants: --params and --pool-dir are for a "
                        "simulated pool")


def pool_values(args: argparse.Namespace, oc) -> tuple[dict, str]:
    """The pool's values of the outcome per method, and its source in words."""
    from bibr_tui.analysis import power
    from bibr_tui.cli.replicate import participants_of

    if args.from_paper:
        values = power.paper_pool(oc)
        return values, "the paper's own participants (paper_figures.toml)"
    if args.from_data:
        dirs, simulated = power.data_dirs_of(Path(args.from_data))
        values = power.participant_values(dirs, oc, include_simulated=simulated or args.include_simulated)
        power.check_pool(values, f"--from-data {args.from_data}", oc.figure)
        return values, f"participants resampled from {args.from_data}"
    from bibr_tui.analysis.replicate import participant_model

    protocol = load_protocol(args.protocol)
    check_worlds(protocol, None)
    noise = participants_of(args.model, args.params)
    plan = power.pool_plan(args.pool, args.protocol, args.seed, args.model, participant_model(noise))
    with tempfile.TemporaryDirectory(prefix="bibr-power-") as tmp:
        where = Path(args.pool_dir) if args.pool_dir else Path(tmp) / "pool"
        print(f"{PROG}: simulating a pool of {args.pool} participants per method in {where} "
              f"(skipped where complete)", file=sys.stderr)
        dirs = power.simulate_pool(where, plan, protocol, noise, jobs=args.jobs)
        values = power.participant_values(dirs, oc, include_simulated=True)
    power.check_pool(values, "the simulated pool", oc.figure)
    source = f"simulated pool (model {args.model}{', ' + args.params if args.params else ''}, seed {args.seed})"
    return values, source


def run(args: argparse.Namespace) -> int:
    from bibr_tui.analysis import power
    from bibr_tui.analysis.power_report import (
        PowerRun,
        csv_text,
        prereg_markdown,
        table_text,
        terminal_plot,
        write_image,
    )

    _check_args(args)
    oc = power.outcome(args.figure)
    ns = power.parse_ns(args.n)
    if args.test and args.test not in power.TESTS[oc.kind]:
        from bibr_tui.errors import UserError

        raise UserError(f"--test {args.test}: not a test of {oc.figure}, a {oc.kind} outcome (one of: "
                        f"{', '.join(power.TESTS[oc.kind])})")
    values, source = pool_values(args, oc)
    test = args.test or power.TESTS[oc.kind][0]
    curve = power.power_curve(values, ns, kind=oc.kind, test=test, replications=args.replications,
                              alpha=args.alpha, seed=args.seed)
    bibr, joint = power.effect(values)
    pool = tuple(int((~power.np.isnan(values[m])).sum()) for m in power.METHODS)
    result = PowerRun(oc, tuple(curve), test, args.alpha, args.target, args.replications, bibr, joint, pool, source)
    if args.format == "csv":
        sys.stdout.write(csv_text(result))
    else:
        print(table_text(result))
        print(terminal_plot(result, color=sys.stdout.isatty()))
    if args.plot:
        write_image(result, Path(args.plot))
        print(f"{PROG}: the curve drawn in {args.plot}", file=sys.stderr)
    if args.prereg:
        Path(args.prereg).write_text(prereg_markdown(result), encoding="utf-8")
        print(f"{PROG}: the preregistration block written to {args.prereg}", file=sys.stderr)
    return 0
