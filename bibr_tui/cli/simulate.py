"""``bibr-tui simulate``: simulated participants run a protocol headless and record session files."""

from __future__ import annotations

import argparse
import sys

from bibr_tui.cli.common import PROG, add_motion_flag, add_tick_flag, check_worlds, load_protocol, positive
from bibr_tui.errors import ParticipantError


def add_parser(sub) -> None:
    p_sim = sub.add_parser("simulate", help="run simulated participants headless",
                           description="Simulated participants (the scripted demonstrator with the noise model of "
                                       "docs/simulation.md) run a protocol and record session files "
                                       "(simulated: true, ids sim-SEED-N).")
    p_sim.add_argument("--participants", type=positive(int), required=True, metavar="N")
    p_sim.add_argument("--seed", type=int, required=True, metavar="S")
    p_sim.add_argument("--protocol", default="factorial", metavar="NAME|PATH")
    p_sim.add_argument("--data-dir", metavar="DIR")
    p_sim.add_argument("--jobs", type=positive(int), default=1, metavar="J", help="parallel processes (default 1)")
    add_tick_flag(p_sim)
    add_motion_flag(p_sim, "motion model of every game (default: the protocol's, pixels)")
    p_sim.add_argument("--noise", choices=("model", "none"), default="model",
                       help="model: the participant model of docs/simulation.md (its flags below); none: the "
                            "scripted optimum, every key on time")
    p_sim.add_argument("--model", type=int, choices=(1, 2), default=1,
                       help="the participant model: 1 (the first version, the default) or 2 (divided attention, "
                            "human timing, varied routes, participants that differ; docs/simulation.md)")
    _add_model1_flags(p_sim)
    _add_model2_flags(p_sim)
    p_sim.set_defaults(func=run)


def _add_model1_flags(p_sim) -> None:
    """``simulate``'s flags of the first participant model (two of them, the timing and the wrong turns, also
    set the second model's population means)."""
    p_sim.add_argument("--timing-sd-ms", type=float, default=None, metavar="MS",
                       help="spread (SD) of a planned turn's key press around its moment, in ms (default 30; "
                            "model 2: one-handed, the population's mean)")
    p_sim.add_argument("--reaction-ms", type=float, default=250.0, metavar="MS",
                       help="mean delay of an unplanned correction (after a bump or a missed turn), in ms "
                            "(default 250)")
    p_sim.add_argument("--wrong-turn", type=float, default=None, metavar="P",
                       help="probability that a planned turn starts with a wrong key (default 0.02)")
    p_sim.add_argument("--bimanual-window-ms", type=float, default=100.0, metavar="MS",
                       help="joint play: two presses closer than this are one two-handed act (default 100)")
    p_sim.add_argument("--bimanual-delay-ms", type=float, default=150.0, metavar="MS",
                       help="joint play: mean extra delay of the later of two different (not mirror-image) "
                            "presses (default 150)")
    p_sim.add_argument("--mirror-intrusion", type=float, default=0.1, metavar="P",
                       help="joint play: probability that the later of two different presses first copies the "
                            "other hand's mirror image (default 0.1)")


def _add_model2_flags(p_sim) -> None:
    """``simulate``'s flags of the second participant model: one per parameter (the population's mean),
    a params file, and participants that do not differ."""
    from bibr_tui.study.participant import SPECS

    g = p_sim.add_argument_group("model 2 (docs/simulation.md; each flag sets the population's mean)")
    g.add_argument("--params", metavar="FILE", help="population means and spreads from a params file (TOML, "
                                                    "as bibr-tui calibrate writes it); flags override it")
    g.add_argument("--same-participants", action="store_true",
                   help="every participant has the population's means (no differences between participants)")
    for name, spec in SPECS.items():
        if name in ("timing_sd_ms", "wrong_turn"):
            continue
        g.add_argument("--" + name.replace("_", "-"), type=float, default=None, dest=name,
                       metavar=spec.unit.upper().replace(" ", "_") or "X",
                       help=f"{spec.help} (default {spec.mean:g}; off: 0)")


def run(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from bibr_tui.errors import LockFailed, SaveFailed
    from bibr_tui.records.store import SessionStore, resolve_data_dir
    from bibr_tui.study.simulate import NoiseModel, simulate

    protocol = load_protocol(args.protocol)
    check_worlds(protocol, args.motion)
    noise = simulate_noise(args, NoiseModel)
    store = SessionStore(resolve_data_dir(args.data_dir))
    with Progress(TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  transient=False, console=None) as bar:
        task = bar.add_task("participants", total=args.participants)
        try:
            paths = simulate(protocol, store, participants=args.participants, seed=args.seed, noise=noise,
                             jobs=args.jobs, tick_ms=args.tick_ms, motion=args.motion,
                             progress=lambda _p: bar.advance(task))
        except (SaveFailed, LockFailed, OSError) as exc:  # SaveFailed after its retries, or no data dir
            print(f"{PROG}: {exc}", file=sys.stderr)
            return 1
    print(f"{len(paths)} simulated session{'s' if len(paths) != 1 else ''} in {store.sessions_dir}")
    return 0


def simulate_noise(args: argparse.Namespace, NoiseModel):
    """The participants of ``simulate``: the first version's noise model (``--model 1``) or a population
    of the second version's (``--model 2``: ``--params`` file, then the flags; a BibrError for a value out
    of range or a bad file)."""
    from bibr_tui.study import participant as pm

    if args.model == 1:
        v2_only = [n for n in pm.NAMES if n not in ("timing_sd_ms", "wrong_turn")
                   and getattr(args, n) is not None] + (["params"] if args.params else []) \
            + (["same_participants"] if args.same_participants else [])
        if v2_only:
            raise ParticipantError(f"--{v2_only[0].replace('_', '-')} is a flag of --model 2")
        if args.noise == "none":
            from bibr_tui.study.headless import NO_NOISE
            return NO_NOISE
        return NoiseModel(timing_sd_ms=30.0 if args.timing_sd_ms is None else args.timing_sd_ms,
                          reaction_ms=args.reaction_ms, wrong_turn=0.02 if args.wrong_turn is None else args.wrong_turn,
                          bimanual_window_ms=args.bimanual_window_ms, bimanual_delay_ms=args.bimanual_delay_ms,
                          mirror_intrusion=args.mirror_intrusion)
    population = pm.load_params(args.params) if args.params else pm.Population()
    if args.noise == "none":
        return pm.Population.of({n: 0.0 for n in pm.NAMES}, {n: 0.0 for n in pm.NAMES})
    means = {n: getattr(args, n) for n in pm.NAMES if getattr(args, n) is not None}
    population = pm.Population.of(dict(population.means) | means, dict(population.spreads))
    return population.without_differences() if args.same_participants else population
