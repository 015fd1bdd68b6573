#!/usr/bin/env python3
"""bibr-tui's benchmark suite: every figure beside a baseline measured in the same run.

    python benchmarks/run.py [--quick] [--json PATH]

Prints a table (figure, value, baseline, ratio, target, pass). The figures (docs/benchmarks.md):

  tick_jitter_p99_ms, dropped_ticks, bytes_per_tick_median, cpu_percent, peak_rss_mb
      ``bibr-tui play … --autoplay --exit-after --tick-ms 50`` in a real pseudo-terminal (80x24);
      tick times from the session file it writes, bytes from the pty master. Baseline: a Static
      re-rendered every tick by ``set_interval`` (benchmarks/baseline_app.py) in the same pty.
  round_learn_ms        fit both forests of a round of 5 demonstrations + the full rollout (median over
                        the bundled maps); baseline: the same with sklearn ``predict`` per step.
  rollout_speedup_vs_naive   the rollout alone, fitted forests, vs ``predict`` per step (identical asserted).
  startup_ratio_vs_textual   exec → first frame of ``bibr-tui play`` vs a minimal Textual app, both in a pty.
  light_commands_ms     ``bibr-tui --version`` + ``bibr-tui maps`` (neither imports sklearn nor textual);
                        baseline: ``python -c pass``.
  simulate_51_s         ``bibr-tui simulate --participants 51 --jobs 2`` (factorial); baseline: ``--jobs 1``
                        on a sixth of the participants, scaled.

Benchmarks never gate CI: CI runs ``--quick`` as a smoke check that each one executes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


# --- processes in a pty ---------------------------------------------------------------------------

def proc_stats(pid: int) -> tuple[float, float] | None:
    """(cpu seconds, VmHWM MiB) of a live process, or None."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return cpu, int(line.split()[1]) / 1024
        return None  # a zombie: its memory is gone, keep the last sample
    except (OSError, IndexError, ValueError):
        return None


def run_pty(argv: list[str], *, size=(24, 80), timeout: float = 300, until: bytes | None = None,
            env: dict | None = None) -> dict:
    """Run ``argv`` in a pseudo-terminal; collect (monotonic time, bytes) chunks and process stats.

    With ``until``, stop (terminate) as soon as the output contains it and report when.
    """
    from ptyprocess import PtyProcess

    e = dict(os.environ, TERM="xterm-256color", COLORTERM="truecolor", **(env or {}))
    t_exec = time.monotonic()
    p = PtyProcess.spawn(argv, dimensions=size, env=e)
    chunks: list[tuple[float, bytes]] = []
    seen = b""
    found_at = None
    last = (0.0, 0.0)
    t_stat = 0.0
    samples: list[tuple[float, float]] = []  # (monotonic time, cpu seconds so far)
    try:
        while True:
            now = time.monotonic()
            if now - t_exec > timeout:
                raise TimeoutError(f"{argv} ran over {timeout} s")
            if now - t_stat > 0.1:
                st = proc_stats(p.pid)
                if st:
                    last = st
                    samples.append((now, st[0]))
                t_stat = now
            r, _, _ = select.select([p.fd], [], [], 0.05)
            if r:
                try:
                    data = os.read(p.fd, 65536)
                except OSError:
                    break
                if not data:
                    break
                chunks.append((time.monotonic(), data))
                if until is not None and found_at is None:
                    seen = (seen + data)[-4096:]
                    if until in seen:
                        found_at = time.monotonic()
                        break
            elif not p.isalive():
                break
    finally:
        st = proc_stats(p.pid)
        if st:
            last = st
        if p.isalive():
            p.terminate(force=True)
        p.close(force=True)
    return {"chunks": chunks, "t_exec": t_exec, "found_at": found_at, "cpu_s": last[0], "peak_rss_mb": last[1],
            "samples": samples,
            "wall_s": (chunks[-1][0] if chunks else time.monotonic()) - t_exec}


def bytes_in(chunks, start: float, end: float) -> int:
    return sum(len(b) for t, b in chunks if start < t <= end)


def p99(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.99 * (len(xs) - 1))))]


# --- the autoplay group ------------------------------------------------------------------------

def bench_autoplay(quick: bool) -> dict:
    tick = 50.0
    tmp = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    demos = "2" if quick else "5"
    argv = [sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "bibr", "--autoplay", "--exit-after",
            "--tick-ms", str(tick), "--seed", "1", "--data-dir", str(tmp), "--demos-per-round", demos]
    run = run_pty(argv, timeout=300)
    (path,) = list((tmp / "sessions").glob("*.json"))
    rec = json.loads(path.read_text())
    jit, per_tick, dropped, n_ticks = [], [], 0, 0
    windows = []
    for g in rec["games"]:
        for r in g["rounds"]:
            for d in r["demonstrations"]:
                ts = [t["t_ms"] for t in d["ticks"]]
                n_ticks += len(ts)
                jit += [abs(t - (k + 1) * tick) for k, t in enumerate(ts)]
                dropped += max(0, round(ts[-1] / tick) - len(ts))
                t0 = d["t0_monotonic_s"]
                windows.append((t0, t0 + ts[-1] / 1000))
                for k in range(1, len(ts) + 1):
                    per_tick.append(bytes_in(run["chunks"], t0 + (k - 1) * tick / 1000, t0 + k * tick / 1000))
    # Baseline: the naive Static maze, same tick, same pty, for a comparable number of ticks.
    bt = Path(tempfile.mkdtemp()) / "ticks.json"
    seconds = max(5.0, min(20.0, n_ticks * tick / 1000))
    base = run_pty([sys.executable, str(HERE / "baseline_app.py"), "static", "--tick-ms", str(tick),
                    "--seconds", str(seconds), "--ticks-out", str(bt)], timeout=120)
    b = json.loads(bt.read_text())
    # set_interval skips late ticks: measure each fired tick against its nearest slot, count the skipped
    # slots as dropped, and the bytes between one fired tick and the next
    bt_ms = b["t_ms"]
    bjit = [abs(t - round(t / tick) * tick) for t in bt_ms]
    edges = [b["t0_monotonic_s"] + t / 1000 for t in bt_ms]
    bper = [bytes_in(base["chunks"], a, z) for a, z in zip(edges, edges[1:])]
    bdropped = max(0, round(bt_ms[-1] / tick) - len(bt_ms))
    shutil.rmtree(tmp, ignore_errors=True)
    # CPU while the agents move: cpu-time samples (every 0.1 s) that fall inside demonstrations
    sm = run["samples"]
    busy = span = 0.0
    for (ta, ca), (tb, cb) in zip(sm, sm[1:]):
        if any(a <= ta and tb <= z for a, z in windows):
            busy += cb - ca
            span += tb - ta
    return {
        "tick_jitter_p99_ms": (p99(jit), p99(bjit)),
        "dropped_ticks": (dropped, bdropped),
        "bytes_per_tick_median": (statistics.median(per_tick), statistics.median(bper)),
        "cpu_percent": (100 * run["cpu_s"] / run["wall_s"], 100 * base["cpu_s"] / base["wall_s"]),
        "peak_rss_mb": (run["peak_rss_mb"], base["peak_rss_mb"]),
        "_autoplay": {"ticks": n_ticks, "wall_s": run["wall_s"], "cpu_s": run["cpu_s"], "baseline_ticks": len(b["t_ms"]),
                      "cpu_percent_while_moving": 100 * busy / span if span else None},
    }


# --- learning ---------------------------------------------------------------------------------------------

def _round_ready_game(map_name: str, seed: int):
    from bibr_tui.study.game import Game
    from bibr_tui.study.simulate import NoiseModel, noisy_demonstration
    from bibr_tui.world.maps import resolve_map

    g = Game(resolve_map(map_name), "joint", label=map_name, seed=seed, index=1)
    for k in range(5):
        g.add_demonstration(noisy_demonstration(g, k, NoiseModel()))
    return g


def naive_policy(forest):
    from bibr_tui.learning.policy import features
    from bibr_tui.world.dynamics import ACTIONS

    return lambda pos: ACTIONS[int(forest.predict([features(pos)])[0])]


def bench_learning(quick: bool) -> dict:
    from bibr_tui.learning.policy import ForestPolicy
    from bibr_tui.learning.rollout import rollout

    reps = 3 if quick else 9
    learn, learn_naive = [], []
    naive_ms, fast_ms = [], []
    for map_name in ("pilot", "symmetric", "asymmetric"):
        g = _round_ready_game(map_name, 1)
        g.compute_round()  # warm up imports
        for _ in range(reps):
            t = time.perf_counter()
            res = g.compute_round()
            learn.append((time.perf_counter() - t) * 1000)
            forests = [res.policies[i].forest for i in (0, 1)]
            t = time.perf_counter()
            # the naive round: the same fits, a rollout calling predict per step
            from bibr_tui.learning.policy import fit_policy

            for i in (0, 1):
                X, y = g.training_rows(i)
                fit_policy(X, y, random_state=g.forest_seed(1, i))
            naive = rollout(g.world, (naive_policy(forests[0]), naive_policy(forests[1])))
            learn_naive.append((time.perf_counter() - t) * 1000)
            # the rollout alone: policies prepared after fitting (that is part of round_learn_ms), cold caches
            prepared = (ForestPolicy(forests[0]), ForestPolicy(forests[1]))
            t = time.perf_counter()
            fast = rollout(g.world, prepared)
            fast_ms.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            naive = rollout(g.world, (naive_policy(forests[0]), naive_policy(forests[1])))
            naive_ms.append((time.perf_counter() - t) * 1000)
            assert [tk.positions for tk in naive.ticks] == [tk.positions for tk in fast.ticks], "trajectories differ"
            assert naive.final_positions == fast.final_positions
    fm, nm = statistics.median(fast_ms), statistics.median(naive_ms)
    return {
        "round_learn_ms": (statistics.median(learn), statistics.median(learn_naive)),
        "rollout_speedup_vs_naive": (nm / fm, 1.0),
        "_rollout_ms": {"fast": fm, "naive": nm},
    }


# --- startup and light commands --------------------------------------------------------------------

def bench_startup(quick: bool) -> dict:
    n = 3 if quick else 7
    tmp = tempfile.mkdtemp(prefix="bibr-bench-")
    ours, theirs = [], []
    for _ in range(n):
        r = run_pty([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--data-dir", tmp],
                    until=b"How to play", timeout=60)
        ours.append(r["found_at"] - r["t_exec"])
        r = run_pty([sys.executable, str(HERE / "baseline_app.py"), "minimal", "--hold", "5"],
                    until=b"minimal Textual app", timeout=60)
        theirs.append(r["found_at"] - r["t_exec"])
    shutil.rmtree(tmp, ignore_errors=True)
    o, t = statistics.median(ours), statistics.median(theirs)
    return {"startup_ratio_vs_textual": (o / t, 1.0), "_startup_s": {"bibr_tui": o, "textual": t}}


def bench_light(quick: bool) -> dict:
    n = 5 if quick else 15
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent)) or "bibr-tui"
    for args in (["--version"], ["maps"]):
        r = subprocess.run([sys.executable, "-X", "importtime", "-m", "bibr_tui", *args], capture_output=True, text=True)
        heavy = {line.split("|")[-1].strip().split(".")[0] for line in r.stderr.splitlines() if "|" in line}
        assert not heavy & {"sklearn", "textual"}, f"bibr-tui {' '.join(args)} imports {heavy & {'sklearn', 'textual'}}"

    def wall(cmd):
        t = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        return (time.perf_counter() - t) * 1000

    ours = [wall([exe, "--version"]) + wall([exe, "maps"]) for _ in range(n)]
    base = [wall([sys.executable, "-c", "pass"]) * 2 for _ in range(n)]
    return {"light_commands_ms": (statistics.median(ours), statistics.median(base))}


def bench_simulate(quick: bool) -> dict:
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "bibr_tui"]
    n = 4 if quick else 51
    small = 2 if quick else 9

    def run(participants, jobs):
        d = tempfile.mkdtemp(prefix="bibr-bench-")
        t = time.perf_counter()
        subprocess.run([*cmd, "simulate", "--participants", str(participants), "--seed", "1", "--jobs", str(jobs),
                        "--data-dir", d], check=True, capture_output=True)
        dt = time.perf_counter() - t
        shutil.rmtree(d, ignore_errors=True)
        return dt

    t2 = run(n, 2)
    t1 = run(small, 1) * n / small
    return {"simulate_51_s": (t2 if not quick else t2 * 51 / n, t1 if not quick else t1 * 51 / n),
            "_simulate": {"participants": n, "jobs2_s": t2, "jobs1_scaled_s": t1, "scaled_to_51": quick}}


TARGETS = {
    "tick_jitter_p99_ms": ("<=", 3.0),
    "dropped_ticks": ("<=", 0),
    "bytes_per_tick_median": ("<=", 1000),
    "cpu_percent": ("<=", 10.0),
    "round_learn_ms": ("<=", 50.0),
    "rollout_speedup_vs_naive": (">=", 20.0),
    "startup_ratio_vs_textual": ("<=", 1.5),
    "light_commands_ms": ("<=", 300.0),
    "simulate_51_s": ("<=", 60.0),
    "peak_rss_mb": ("<=", 250.0),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="run each figure briefly (a smoke check, < 2 min)")
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = ap.parse_args()
    results: dict = {}
    for bench in (bench_light, bench_learning, bench_startup, bench_autoplay, bench_simulate):
        t = time.perf_counter()
        results.update(bench(args.quick))
        print(f"  {bench.__name__}: {time.perf_counter() - t:.1f} s", file=sys.stderr)
    rows = []
    for key, (op, target) in TARGETS.items():
        value, baseline = results[key]
        ok = value <= target if op == "<=" else value >= target
        ratio = (value / baseline) if baseline else None
        rows.append((key, value, baseline, ratio, f"{op} {target:g}", ok))
    head = ("figure", "value", "baseline", "ratio", "target", "pass")
    print(f"{head[0]:28s} {head[1]:>10s} {head[2]:>10s} {head[3]:>7s} {head[4]:>9s}  {head[5]}")
    for key, value, baseline, ratio, target, ok in rows:
        r = f"{ratio:7.2f}" if ratio is not None else "      –"
        print(f"{key:28s} {value:10.2f} {baseline:10.2f} {r} {target:>9s}  {'yes' if ok else 'NO'}")
    extra = {k: v for k, v in results.items() if k.startswith("_")}
    print("details:", json.dumps(extra))
    if args.json:
        out = {
            "quick": args.quick,
            "machine": {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count()},
            "figures": {key: {"value": v, "baseline": b, "target": t, "pass": ok}
                        for key, v, b, _r, t, ok in rows},
            **{key: v for key, v, *_ in rows},
            "details": extra,
        }
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
