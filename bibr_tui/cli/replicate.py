"""``bibr-tui replicate``: R independent simulated studies, one data dir each (bibr_tui/analysis/replicate.py)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from bibr_tui.cli.common import PROG, check_worlds, load_protocol, positive
from bibr_tui.errors import ParticipantError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "replicate", help="run R independent simulated studies (one data dir each) for report --replications",
        description="R independent simulated studies of N participants each (the simulator of bibr-tui simulate), "
                    "each in its own data dir DIR/rep-NNN with the seed derive(S, 'replication', r): replication r "
                    "is the same study whatever R. Each replication also runs the paper's 7 subjects of the pilot "
                    "protocol (Experiment 1; --pilot). Resumable: the same command skips complete replications "
                    "and simulates an interrupted one again. Then: bibr-tui report --paper --replications DIR "
                    "(docs/report.md, docs/validity.md).")
    p.add_argument("--replications", type=positive(int), required=True, metavar="R",
                   help="independent simulated studies, each in DIR/rep-NNN (20 or more for conclusions across seeds); "
                        "a larger R later adds to the same DIR")
    p.add_argument("--participants", type=positive(int), required=True, metavar="N",
                   help="participants of --protocol per replication (the paper analysed 51)")
    p.add_argument("--protocol", default="factorial", metavar="NAME|PATH", help="default factorial (Experiment 2)")
    p.add_argument("--pilot", type=int, default=7, metavar="M",
                   help="also M subjects of the bundled pilot protocol (Experiment 1, Table I) per replication "
                        "(default 7, the paper's; 0: none)")
    p.add_argument("--seed", type=int, default=2026, metavar="S", help="the seed replications derive theirs from "
                                                                      "(default 2026)")
    p.add_argument("--model", type=int, choices=(1, 2), default=2,
                   help="the participant model: 2 (the default here: divided attention, participants that differ; "
                        "the model docs/validity.md uses) or 1 (the first version)")
    p.add_argument("--params", metavar="FILE", help="model 2: population means and spreads from a params file "
                                                    "(TOML, as bibr-tui calibrate writes it)")
    p.add_argument("--jobs", type=positive(int), default=1, metavar="J",
                   help="parallel processes over all participants of all replications (default 1)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the out dir (new or empty, or one of this plan's to resume)")
    p.set_defaults(func=run)


def participants_of(model: int, params: str | None):
    """The simulated participants: model 1's noise model at its defaults, or model 2's population (at its
    defaults, or a params file's)."""
    from bibr_tui.study import participant as pm
    from bibr_tui.study.headless import NoiseModel

    if model == 1:
        if params:
            raise ParticipantError("--params is a flag of --model 2")
        return NoiseModel()
    return pm.load_params(params) if params else pm.Population()


def run(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from bibr_tui.analysis.replicate import Plan, participant_model, replicate
    from bibr_tui.errors import UserError

    if args.pilot < 0:
        raise UserError(f"--pilot {args.pilot}: must be 0 or more")
    protocol = load_protocol(args.protocol)
    check_worlds(protocol, None)
    pilot = load_protocol("pilot") if args.pilot and protocol.name != "pilot" else None
    noise = participants_of(args.model, args.params)
    plan = Plan(replications=args.replications, participants=args.participants, protocol=args.protocol,
                pilot=args.pilot if pilot else 0, seed=args.seed, model=args.model,
                participant_model=participant_model(noise))
    total = args.replications * (args.participants + plan.pilot)
    t0, c0 = time.perf_counter(), time.process_time()
    with Progress(TextColumn("replicating"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()) as bar:
        task = bar.add_task("participants", total=total)
        results = replicate(Path(args.out), plan, protocol, pilot, noise, jobs=args.jobs,
                            progress=lambda _p: bar.advance(task))
        bar.update(task, completed=total)
    skipped = sum(r.skipped for r in results)
    cpu = sum(r.cpu_s for r in results if not r.skipped)
    print(f"{len(results)} replications in {args.out} ({skipped} complete before, skipped); "
          f"{time.perf_counter() - t0:.0f} s wall, {cpu:.0f} s CPU of the simulated participants, "
          f"{time.process_time() - c0:.0f} s CPU of this process")
    print(f"next: {PROG} report --paper --replications {args.out}", file=sys.stderr)
    return 0


#: the paper's n: Experiment 2's completers (§V) and Experiment 1's subjects (§V-B)
PAPER_N = (51, 7)


def report_replications(args: argparse.Namespace) -> int:
    """``bibr-tui report --paper --replications DIR``: the verdicts per figure over the replications."""
    from bibr_tui.analysis import verdicts
    from bibr_tui.analysis.replicate import read_plan, replication_dirs
    from bibr_tui.errors import UserError

    if not args.paper:
        raise UserError("--replications DIR is read with --paper (the paper's figures over the replications)")
    out = Path(args.replications)
    dirs = replication_dirs(out)
    if not dirs:
        raise UserError(f"--replications {out}: no complete replication yet (bibr-tui replicate --out {out})")
    plan = read_plan(out) or {}
    header = {"out": str(out), "replications": len(dirs), **{k: plan.get(k) for k in
                                                            ("participants", "pilot", "model", "seed")}}
    if (plan.get("participants"), plan.get("pilot")) != PAPER_N:
        header["note"] = (f"the paper's n is {PAPER_N[0]} completers and {PAPER_N[1]} pilot subjects; these "
                          f"replications have {plan.get('participants')} and {plan.get('pilot')}: 'p < 0.05' is at "
                          "their n")
    rows = verdicts.verdicts(dirs, motion=args.motion)
    if args.format == "json":
        print(verdicts.to_json(rows, header))
    elif args.format == "csv":
        sys.stdout.write(verdicts.to_csv(rows))
    else:
        verdicts.print_text(rows, header)
    return 0
