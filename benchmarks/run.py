#!/usr/bin/env python3
"""bibr-tui's benchmark suite: every figure beside a baseline measured in the same run.

    python benchmarks/run.py [--quick] [--json PATH] [--only NAME ...]

Prints a table (figure, value, baseline, ratio, target, pass). The figures (docs/benchmarks.md):

  tick_jitter_p99_ms, dropped_ticks, bytes_per_s_moving, cpu_percent_moving, peak_rss_mb
      ``bibr-tui play symmetric --method joint --autoplay --exit-after`` in a real pseudo-terminal (80x24),
      the pixel world at 20 ms; the ``cells_*`` rows: the same with ``--motion cells`` at 100 ms. Tick
      times from the session file it writes, bytes from the pty master, CPU from /proc while the blocks
      move. Baseline: a Static re-rendered every 20 ms by ``set_interval`` (benchmarks/baseline_app.py).
  large_tick_jitter_p99_ms, large_dropped_ticks, large_bytes_per_s_moving, large_cpu_percent_moving
                        the same pixel autoplay game in a 160x48 pty; baseline: the game at 80x24, same run.
  round_learn_ms        fit both forests of a round of 5 demonstrations + the full rollout (median over
                        the bundled maps, pixel world; cells_*: the cells model); baseline: the same with
                        sklearn ``predict`` per step.
  rollout_speedup_vs_naive   the rollout alone, fitted forests, vs ``predict`` per step (identical asserted).
  save_ms_end_of_pilot  median of the last ten session saves of a full simulated pilot session (20 ms tick);
                        baseline: re-serialising the whole session for each save.
  startup_ratio_vs_textual   exec → first frame of ``bibr-tui play`` vs a minimal Textual app, both in a pty,
                        both with their bytecode cached (as installed; the ratio without: in the details).
  light_commands_ms     ``bibr-tui --version`` + ``bibr-tui maps`` (neither imports sklearn nor textual),
                        ``maps`` from its plan cache (a folder of its own, filled by a first, cold run);
                        baseline: ``python -c pass``.
  quad_round_learn_ms, quad_rollout_speedup_vs_naive
                        four blocks (issue 26): the 4 forests of a round of 5 demonstrations on quad-doorway
                        (pixel world, 8 features) + the rollout, against ``fit`` + ``predict`` per step; the
                        rollout alone against ``predict`` per step (identical trajectories asserted).
  quad_tick_jitter_p99_ms, quad_dropped_ticks, quad_bytes_per_s_moving, quad_cpu_percent_moving
                        four blocks as a participant's app runs them: ``play quad-doorway --group-size 2
                        --keys qwerty`` (ibr, pixels, 20 ms), two rounds (the second: all four blocks move),
                        no demonstrator in the process: the keys of the autoplay game below typed into the
                        pty at their recorded ticks; baseline: ``play symmetric --method joint --keys
                        qwerty`` driven the same way in the same run.
  quad_autoplay_tick_jitter_p99_ms, quad_autoplay_dropped_ticks, quad_autoplay_bytes_per_s_moving,
  quad_autoplay_cpu_percent_moving
                        the same two games under ``--autoplay``: the app plus the scripted demonstrator,
                        which plans each demonstration ahead (in a thread, before its clock starts) and
                        looks its keys up on the tick (the key source of the rows above); baseline: the
                        2-block autoplay game.
  trio_cells_optimum_s  the exact joint optimum of trio-cells as the report gets it, computed once (A*) and
                        cached on disk; baseline: the cached read.
  simulate_51_s         ``bibr-tui simulate --participants 51 --jobs 2`` (factorial); baseline: ``--jobs 1``
                        on a sixth of the participants, scaled. simulate_v2_51_s: the same with ``--model 2``
                        (the second participant model), beside the same baseline.
  report_1000_s, report_1000_rss_mb, report_1000_csv_s, report_1000_csv_rss_mb, report_ms_per_session
                        ``bibr-tui report --include-simulated`` (text) and ``--format csv`` on 1,000 factorial
                        sessions of the pixel world (6 simulated sessions, seed 1, copied under new ids): wall
                        time and peak RSS (the process's own ru_maxrss); baseline: a bare Python loop that reads
                        and ``json.loads`` every file one at a time. Per session: (time - the same command's
                        time on one session) / (sessions - 1). ``--quick``: 50 sessions, the per-session
                        part scaled to 1,000.
  replicate_20x51_s     ``bibr-tui replicate --jobs 2`` of 2 replications of 12 + 2 participants, scaled to
                        20 x (51 + 7); baseline: ``simulate --model 2 --jobs 2`` of as many, scaled alike.
  half_core_tick_jitter_p99_ms, half_core_dropped_ticks
                        the pixel autoplay game under a CPU quota of half a core (a cgroup: v2 ``cpu.max``, or
                        v1 ``cpu.cfs_quota_us``; skipped where neither can be made): a slow lab laptop.
                        Baseline: the naive Static timer under the same quota.
  serve_8_tick_jitter_p99_ms, serve_8_dropped_ticks, serve_8_cpu_percent_per_session
                        8 browsers at once on one ``bibr-tui serve`` (headless websocket clients speaking
                        textual-serve's protocol, 120x34, every frame read), each its own ``play symmetric
                        --method joint --autoplay`` at 20 ms: tick times from the session files, CPU per app
                        process from /proc while blocks move; baseline: one session served alone. ``--quick``:
                        2 browsers, one demonstration each.

Benchmarks never gate CI on their numbers: CI runs ``--quick`` as a smoke check that each one executes. Each
benchmark runs in its own guard: one that fails prints its error, its rows print ``null`` (JSON ``null``),
the others still run, and the exit status is the number that failed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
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


class Unavailable(Exception):
    """A benchmark this machine cannot run (no pty, no cgroup to limit the CPU with): skipped, not failed."""


def cpu_quota_cgroup(fraction: float) -> Path:
    """A new cgroup whose processes together get ``fraction`` of one core (cgroup v2 ``cpu.max``, or v1's
    ``cpu.cfs_quota_us`` where the machine mounts the v1 cpu controller); :class:`Unavailable` where
    neither can be made (no permission, no controller)."""
    period = 100_000
    quota = int(fraction * period)
    name = f"bibr-bench-{os.getpid()}"
    root = Path("/sys/fs/cgroup")
    v2 = root / "cgroup.controllers"
    for parent in (root, root / "cpu"):
        remove_stale_cgroups(parent)
    try:
        if v2.exists() and "cpu" in v2.read_text().split():
            group = root / name
            group.mkdir()
            (group / "cpu.max").write_text(f"{quota} {period}")
            return group
        if (root / "cpu" / "cpu.cfs_quota_us").exists():
            group = root / "cpu" / name
            group.mkdir()
            (group / "cpu.cfs_period_us").write_text(str(period))
            (group / "cpu.cfs_quota_us").write_text(str(quota))
            return group
    except OSError as exc:
        raise Unavailable(f"cannot make a cgroup with a CPU quota here ({exc})") from exc
    raise Unavailable("no cgroup cpu controller (v2 cpu.max or v1 cpu.cfs_quota_us) on this machine")


def remove_cgroup(group: Path, tries: int = 20) -> bool:
    """Remove an empty cgroup, retrying for a while: the kernel may refuse (EBUSY) for a moment after its last
    process has exited. False if it is still there."""
    for _ in range(tries):
        try:
            group.rmdir()
            return True
        except FileNotFoundError:
            return True
        except OSError:
            time.sleep(0.1)
    return False


def remove_stale_cgroups(parent: Path) -> list[Path]:
    """The groups ``bibr-bench-PID`` under ``parent`` that an earlier run left (its process ``PID`` is gone: killed
    before its cleanup, or its rmdir refused) and that hold no process: removed, and returned."""
    gone = []
    for group in parent.glob("bibr-bench-*"):
        pid = group.name.rsplit("-", 1)[1]
        try:
            if not pid.isdigit() or Path(f"/proc/{pid}").exists() or (group / "cgroup.procs").read_text().strip():
                continue
        except OSError:
            continue
        if remove_cgroup(group, tries=1):
            gone.append(group)
    return gone


def in_cgroup(group: Path, argv: list[str]) -> list[str]:
    """``argv`` started inside ``group``: a shell moves itself there, then execs it (so every process of
    the command, from its first instruction, is under the quota)."""
    return ["/bin/sh", "-c", 'echo $$ > "$0/cgroup.procs" && exec "$@"', str(group), *argv]


# --- the autoplay group ------------------------------------------------------------------------

#: demonstrations a round in the full run's pixel games (autoplay, typed, served; 2-block and 4-block): 3,
#: 774 ticks a 2-block game (p99: its 8th latest), 5 until 2026-12-22 (1,290: the 13th); ``--quick``: 2.
#: In a steady run the p99 of any 3 of a game's 5 demonstrations was within 0.35 ms of all five's, where
#: the same game moved by 2.3 ms from one run to the next (docs/benchmarks.md, 2026-12-22)
GAME_DEMOS = 3
#: the cells game keeps 5 (18 ticks a demonstration at 100 ms: its p99 over 90 ticks is near the maximum)
CELLS_DEMOS = 5
#: the 4-block autoplay game's time limit (s; the app's default is 60): a demonstration its scripted
#: demonstrator does not bring home (one of round 2 in every run of 2026-12-21/22) ran 60 s of the row's
#: 153; the complete ones take 6-6.5 s. The typed game's limit is its source's longest complete one + 5 s
QUAD_TIME_LIMIT_S = 15


def game_demos(quick: bool) -> int:
    """Demonstrations a round of a full run's (or ``--quick``'s) pixel game: :data:`GAME_DEMOS`, or 2."""
    return 2 if quick else GAME_DEMOS


def _autoplay_run(quick: bool, motion: str, tick: float, map_name: str, cgroup: Path | None = None, *,
                  method: tuple[str, ...] = ("--method", "joint"), rounds: int = 1,
                  record: list | None = None, size: tuple[int, int] = (24, 80), demos: int | None = None,
                  time_limit: float | None = None) -> dict:
    """One ``--autoplay`` joint game in a real pty (both blocks move in every demonstration), inside
    ``cgroup`` if given; ``method``, ``rounds``: another game (the four-block rows' ``ibr``); ``record``:
    a list to append the game's session record to (its demonstrations' keys); ``size``: the terminal's
    (rows, columns); ``demos``: a round's demonstrations (default :func:`game_demos`); ``time_limit``:
    the game's ``--time-limit`` (default the app's)."""
    tmp = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    demos = game_demos(quick) if demos is None else demos
    argv = [sys.executable, "-m", "bibr_tui", "play", map_name, *method, "--autoplay", "--exit-after",
            "--motion", motion, "--tick-ms", str(tick), "--seed", "1", "--data-dir", str(tmp),
            "--demos-per-round", str(demos), "--max-rounds", str(rounds),
            *(["--time-limit", f"{time_limit:g}"] if time_limit is not None else [])]
    try:
        run = run_pty(in_cgroup(cgroup, argv) if cgroup is not None else argv, timeout=300, size=size)
        (path,) = list((tmp / "sessions").glob("*.json"))
        rec = json.loads(path.read_text())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if record is not None:
        record.append(rec)
    return _demo_stats(rec, run, tick)


def _demo_stats(rec: dict, run: dict, tick: float) -> dict:
    """The moving figures of a game's session record ``rec`` played in the pty run ``run`` (run_pty's
    dict: chunks, samples, cpu_s, wall_s, peak_rss_mb): tick jitter p99, dropped ticks, bytes/s and CPU
    percent while blocks move (inside a demonstration), over every demonstration of the game."""
    jit, dropped, n_ticks, late = [], 0, 0, 0
    windows = []
    statuses = [d["status"] for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]
    for g in rec["games"]:
        for r in g["rounds"]:
            for d in r["demonstrations"]:
                ts = [t["t_ms"] for t in d["ticks"]]
                n_ticks += len(ts)
                late += d.get("late_ticks", 0)
                jit += [abs(t - (k + 1) * tick) for k, t in enumerate(ts)]
                dropped += max(0, round(ts[-1] / tick) - len(ts))
                t0 = d["t0_monotonic_s"]
                windows.append((t0, t0 + ts[-1] / 1000))
    moving_s = sum(z - a for a, z in windows)
    moving_bytes = sum(bytes_in(run["chunks"], a, z) for a, z in windows)
    # CPU while the blocks move: cpu-time samples (every 0.1 s) that fall inside demonstrations
    sm = run["samples"]
    busy = span = 0.0
    for (ta, ca), (tb, cb) in zip(sm, sm[1:]):
        if any(a <= ta and tb <= z for a, z in windows):
            busy += cb - ca
            span += tb - ta
    return {"jitter_p99": p99(jit), "dropped": dropped, "bytes_per_s": moving_bytes / moving_s if moving_s else 0.0,
            "cpu_moving": 100 * busy / span if span else float("nan"), "cpu_all": 100 * run["cpu_s"] / run["wall_s"],
            "rss": run["peak_rss_mb"], "ticks": n_ticks, "late": late, "wall_s": run["wall_s"],
            "demonstrations": {s: statuses.count(s) for s in sorted(set(statuses))}}


_two_block_games: dict[bool, tuple[dict, dict]] = {}


def _two_block_game(quick: bool) -> tuple[dict, dict]:
    """The 2-block pixel autoplay game at 80x24 (``play symmetric --method joint --autoplay``, seed 1): (its
    figures, its session record), played once per process: the ``autoplay`` rows' game, the baseline of
    ``autoplay_large`` and ``quad_autoplay``, and the keys of ``quad_app``'s typed 2-block game (they ran
    it three times before 2026-12-21, 41 s each; they run one after the other, :data:`ORDER`)."""
    if quick not in _two_block_games:
        rec: list = []
        figures = _autoplay_run(quick, "pixels", 20.0, "symmetric", record=rec)
        _two_block_games[quick] = (figures, rec[0])
    return _two_block_games[quick]


def bench_autoplay(quick: bool) -> dict:
    px = _two_block_game(quick)[0]
    cl = _autoplay_run(quick, "cells", 100.0, "symmetric", demos=2 if quick else CELLS_DEMOS)
    # Baseline: the naive Static maze re-rendered every 20 ms tick by set_interval, in the same pty.
    tick = 20.0
    base, b = _baseline_ticks(quick)
    # set_interval skips late ticks: measure each fired tick against its nearest slot, count the skipped
    # slots as dropped, and the bytes per second while it runs
    bt_ms = b["t_ms"]
    bjit = [abs(t - round(t / tick) * tick) for t in bt_ms]
    t0 = b["t0_monotonic_s"]
    b_bytes_s = bytes_in(base["chunks"], t0, t0 + bt_ms[-1] / 1000) / (bt_ms[-1] / 1000)
    bdropped = max(0, round(bt_ms[-1] / tick) - len(bt_ms))
    bcpu = 100 * base["cpu_s"] / base["wall_s"]
    return {
        "tick_jitter_p99_ms": (px["jitter_p99"], p99(bjit)),
        "dropped_ticks": (px["dropped"], bdropped),
        "bytes_per_s_moving": (px["bytes_per_s"], b_bytes_s),
        "cpu_percent_moving": (px["cpu_moving"], bcpu),
        "peak_rss_mb": (px["rss"], base["peak_rss_mb"]),
        "cells_tick_jitter_p99_ms": (cl["jitter_p99"], p99(bjit)),
        "cells_dropped_ticks": (cl["dropped"], bdropped),
        "cells_bytes_per_s_moving": (cl["bytes_per_s"], b_bytes_s),
        "cells_cpu_percent_moving": (cl["cpu_moving"], bcpu),
        "_autoplay": {"pixels": px, "cells": cl, "baseline_ticks": len(bt_ms)},
    }


def bench_autoplay_large(quick: bool) -> dict:
    """The pixel autoplay game of ``bench_autoplay`` in a 160x48 terminal (the maze scaled up to fill
    it: more cells change per tick), beside the same game at 80x24 in the same run (:func:`_two_block_game`)."""
    small = _two_block_game(quick)[0]
    large = _autoplay_run(quick, "pixels", 20.0, "symmetric", size=(48, 160))
    return {
        "large_tick_jitter_p99_ms": (large["jitter_p99"], small["jitter_p99"]),
        "large_dropped_ticks": (large["dropped"], small["dropped"]),
        "large_bytes_per_s_moving": (large["bytes_per_s"], small["bytes_per_s"]),
        "large_cpu_percent_moving": (large["cpu_moving"], small["cpu_moving"]),
        "_autoplay_large": {"160x48": large, "80x24": small},
    }


# --- learning ---------------------------------------------------------------------------------------------

def _baseline_ticks(quick: bool, cgroup: Path | None = None) -> tuple[dict, dict]:
    """The naive Static maze re-rendered every 20 ms tick by ``set_interval``, in a pty (inside ``cgroup``
    if given): (the pty run, its tick file)."""
    bt = Path(tempfile.mkdtemp(prefix="bibr-bench-")) / "ticks.json"
    seconds = 5.0 if quick else 15.0
    argv = [sys.executable, str(HERE / "baseline_app.py"), "static", "--tick-ms", "20.0", "--seconds", str(seconds),
            "--ticks-out", str(bt)]
    try:
        base = run_pty(in_cgroup(cgroup, argv) if cgroup is not None else argv, timeout=120)
        return base, json.loads(bt.read_text())
    finally:
        shutil.rmtree(bt.parent, ignore_errors=True)


def bench_slow_laptop(quick: bool) -> dict:
    """The pixel autoplay game under a CPU quota of half a core (a lab laptop about 3x slower than this
    machine's cores, or one busy with something else); baseline: the naive Static timer under the same quota."""
    group = cpu_quota_cgroup(0.5)
    try:
        px = _autoplay_run(quick, "pixels", 20.0, "symmetric", cgroup=group)
        _base, b = _baseline_ticks(quick, cgroup=group)
    finally:
        removed = remove_cgroup(group)
    tick = 20.0
    bjit = [abs(t - round(t / tick) * tick) for t in b["t_ms"]]
    bdropped = max(0, round(b["t_ms"][-1] / tick) - len(b["t_ms"]))
    return {"half_core_tick_jitter_p99_ms": (px["jitter_p99"], p99(bjit)),
            "half_core_dropped_ticks": (px["dropped"], bdropped),
            "_half_core": {"cgroup": str(group), "cgroup_removed": removed, "quota": "0.5 core", **px}}


def _round_ready_game(map_name: str, seed: int, motion: str = "pixels"):
    from bibr_tui.study.game import Game
    from bibr_tui.study.simulate import NoiseModel, noisy_demonstration
    from bibr_tui.world.maps import resolve_map
    from bibr_tui.world.motion import get_motion, make_world

    g = Game(make_world(resolve_map(map_name), motion), "joint", label=map_name, seed=seed, index=1)
    for k in range(5):
        g.add_demonstration(noisy_demonstration(g, k, NoiseModel(), tick_ms=get_motion(motion).tick_ms))
    return g


def naive_policy(forest):
    from bibr_tui.learning.policy import features
    from bibr_tui.world.dynamics import ACTIONS

    return lambda pos: ACTIONS[int(forest.predict([features(pos)])[0])]


def _learning(quick: bool, motion: str) -> dict:
    from bibr_tui.learning.policy import ForestPolicy, fit_policy
    from bibr_tui.learning.rollout import rollout

    reps = 3 if quick else 9
    learn, learn_naive = [], []
    naive_ms, fast_ms = [], []
    for map_name in ("pilot", "symmetric", "asymmetric"):
        g = _round_ready_game(map_name, 1, motion)
        g.compute_round()  # warm up imports
        for _ in range(reps):
            t = time.perf_counter()
            res = g.compute_round()
            learn.append((time.perf_counter() - t) * 1000)
            forests = [res.policies[i].forest for i in (0, 1)]
            # the naive round: the same fits, then a rollout calling predict per step (timed once, below: it
            # is also the naive rollout alone; the two were timed apart, the rollout twice, until 2026-12-22)
            t = time.perf_counter()
            for i in (0, 1):
                X, y = g.training_rows(i)
                fit_policy(X, y, random_state=g.forest_seed(1, i))
            fits_ms = (time.perf_counter() - t) * 1000
            # the rollout alone: policies prepared after fitting (that is part of round_learn_ms), cold caches
            prepared = (ForestPolicy(forests[0]), ForestPolicy(forests[1]))
            t = time.perf_counter()
            fast = rollout(g.world, prepared)
            fast_ms.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            naive = rollout(g.world, (naive_policy(forests[0]), naive_policy(forests[1])))
            naive_ms.append((time.perf_counter() - t) * 1000)
            learn_naive.append(fits_ms + naive_ms[-1])
            assert [tk.positions for tk in naive.ticks] == [tk.positions for tk in fast.ticks], "trajectories differ"
            assert naive.final_positions == fast.final_positions
    fm, nm = statistics.median(fast_ms), statistics.median(naive_ms)
    return {"learn": (statistics.median(learn), statistics.median(learn_naive)), "speedup": (nm / fm, 1.0),
            "rollout_ms": {"fast": fm, "naive": nm}}


def bench_learning(quick: bool) -> dict:
    px, cl = _learning(quick, "pixels"), _learning(quick, "cells")
    return {
        "round_learn_ms": px["learn"],
        "rollout_speedup_vs_naive": px["speedup"],
        "cells_round_learn_ms": cl["learn"],
        "cells_rollout_speedup_vs_naive": cl["speedup"],
        "_rollout_ms": {"pixels": px["rollout_ms"], "cells": cl["rollout_ms"]},
    }


def bench_save(quick: bool) -> dict:
    """A session save after each demonstration and rollout of a full pilot session (2 games x 6 rounds x
    5 demonstrations at 20 ms); the figure is the median of the last ten saves. Baseline: the same
    session re-serialised whole (``json.dumps(session.to_json())``) and written the same way."""
    from bibr_tui.records.store import SessionStore, atomic_write_text
    from bibr_tui.study.protocol import load_protocol
    from bibr_tui.study.run import StudyRun
    from bibr_tui.study.seeds import derive
    from bibr_tui.study.simulate import NoiseModel, play_noisy_game

    d = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    run = StudyRun.new(load_protocol("pilot"), SessionStore(d), participant_id="sv", seed=5, simulated=True)
    times: list[float] = []

    def save():
        t = time.perf_counter()
        run.save()
        times.append((time.perf_counter() - t) * 1000)

    games = 1 if quick else 99
    while (g := run.next_game()) is not None and games > 0:
        games -= 1
        play_noisy_game(g, derive(5, "noise", g.index), NoiseModel(), on_change=save, tick_ms=run.tick_ms)
    whole = []
    for _ in range(5):
        t = time.perf_counter()
        atomic_write_text(run.path, json.dumps(run.session.to_json(), ensure_ascii=False, separators=(",", ":")))
        whole.append((time.perf_counter() - t) * 1000)
    size = run.path.stat().st_size
    run.close()
    shutil.rmtree(d, ignore_errors=True)
    return {"save_ms_end_of_pilot": (statistics.median(times[-10:]), statistics.median(whole)),
            "_save": {"saves": len(times), "file_mb": size / 2**20, "max_ms": max(times)}}


# --- startup and light commands --------------------------------------------------------------------

def _startup_pair(n: int, tmp: str, env: dict | None) -> tuple[float, float, float, float, float]:
    """Medians of ``n`` alternate starts: exec -> the first frame of ``play symmetric`` and of the minimal
    Textual app (walls, s), the CPU each had used when its frame came (s; utime + stime from /proc), and
    the median of each pair's wall ratio (the two starts side by side: less moved by a load that drifts)."""
    ours, theirs, cpu_ours, cpu_theirs = [], [], [], []
    for _ in range(n):
        r = run_pty([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--keys", "qwerty", "--data-dir", tmp],
                    until=b"How to play", timeout=60, env=env)
        ours.append(r["found_at"] - r["t_exec"])
        cpu_ours.append(r["cpu_s"])
        r = run_pty([sys.executable, str(HERE / "baseline_app.py"), "minimal", "--hold", "5"],
                    until=b"minimal Textual app", timeout=60, env=env)
        theirs.append(r["found_at"] - r["t_exec"])
        cpu_theirs.append(r["cpu_s"])
    m = statistics.median
    return m(ours), m(theirs), m(cpu_ours), m(cpu_theirs), m(a / b for a, b in zip(ours, theirs, strict=True))


#: the pairs of starts of the start-up row's ``no_bytecode_ratio`` (the details)
NO_BYTECODE_PAIRS = 3


def bench_startup(quick: bool) -> dict:
    """Both apps as installed: with their bytecode cached (``pip install`` compiles it; here a cache folder
    of the run's own, ``PYTHONPYCACHEPREFIX``, filled by one untimed start of each, also where the
    environment sets ``PYTHONDONTWRITEBYTECODE``, as this one does). The details give the ratio with no
    bytecode for either app too (``no_bytecode_ratio``: an empty cache folder, every module compiled). ``--keys qwerty``: the first screen is "How to play" (no key
    calibration screen, which a pty that answers no terminal query would otherwise get)."""
    n = 3 if quick else 7
    tmp = tempfile.mkdtemp(prefix="bibr-bench-")
    cache = tempfile.mkdtemp(prefix="bibr-bench-pyc-")
    warm = {"PYTHONPYCACHEPREFIX": cache, "PYTHONDONTWRITEBYTECODE": ""}
    _startup_pair(1, tmp, warm)  # fills the bytecode cache of both
    o, t, co, ct, pairs = _startup_pair(n, tmp, warm)
    # the environment's own bytecode only (none of ours here: this environment sets PYTHONDONTWRITEBYTECODE)
    # no bytecode for either app: an empty cache folder, nothing written (a checkout's own __pycache__ would
    # otherwise be read: PYTHONDONTWRITEBYTECODE stops writes, not reads)
    empty = tempfile.mkdtemp(prefix="bibr-bench-nopyc-")
    # (3 pairs, 2.4 s each: 7 until 2026-12-22; a detail, the figure is the cached ratio's 7)
    cold = _startup_pair(NO_BYTECODE_PAIRS, tmp, {"PYTHONPYCACHEPREFIX": empty, "PYTHONDONTWRITEBYTECODE": "1"}) \
        if not quick else None
    shutil.rmtree(empty, ignore_errors=True)
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.rmtree(cache, ignore_errors=True)
    details = {"bibr_tui": o, "textual": t, "cpu_bibr_tui": co, "cpu_textual": ct, "cpu_ratio": co / ct if ct else None,
               "pair_ratio_median": pairs, "bytecode_cached": True}
    if cold is not None:
        details.update(no_bytecode_s={"bibr_tui": cold[0], "textual": cold[1]}, no_bytecode_ratio=cold[0] / cold[1])
    return {"startup_ratio_vs_textual": (o / t, 1.0), "_startup_s": details}


def bench_light(quick: bool) -> dict:
    n = 5 if quick else 15
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent)) or "bibr-tui"
    for args in (["--version"], ["maps"]):
        r = subprocess.run([sys.executable, "-X", "importtime", "-m", "bibr_tui", *args], capture_output=True, text=True)
        heavy = {line.split("|")[-1].strip().split(".")[0] for line in r.stderr.splitlines() if "|" in line}
        assert not heavy & {"sklearn", "textual"}, f"bibr-tui {' '.join(args)} imports {heavy & {'sklearn', 'textual'}}"

    # the plan cache of `maps` in a folder of its own: the first run fills it (reported as cold), the
    # figure is the warm run's, as a lab computer has it from the second `maps` on
    cache = tempfile.mkdtemp(prefix="bibr-bench-cache-")
    env = dict(os.environ, BIBR_TUI_CACHE_DIR=cache)

    def wall(cmd):
        t = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, env=env)
        return (time.perf_counter() - t) * 1000

    cold = wall([exe, "maps"])
    ours = [wall([exe, "--version"]) + wall([exe, "maps"]) for _ in range(n)]
    base = [wall([sys.executable, "-c", "pass"]) * 2 for _ in range(n)]
    shutil.rmtree(cache, ignore_errors=True)
    return {"light_commands_ms": (statistics.median(ours), statistics.median(base)),
            "_light": {"maps_cold_cache_ms": cold, "bytecode_cached": not os.environ.get("PYTHONDONTWRITEBYTECODE")}}


def bench_simulate(quick: bool) -> dict:
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "bibr_tui"]
    n = 4 if quick else 51
    small = 2 if quick else 9

    def run(participants, jobs, model=1):
        d = tempfile.mkdtemp(prefix="bibr-bench-")
        t = time.perf_counter()
        subprocess.run([*cmd, "simulate", "--participants", str(participants), "--seed", "1", "--jobs", str(jobs),
                        "--model", str(model), "--data-dir", d], check=True, capture_output=True)
        dt = time.perf_counter() - t
        shutil.rmtree(d, ignore_errors=True)
        return dt

    t2 = run(n, 2)
    t1 = run(small, 1) * n / small
    v2 = run(n, 2, model=2)  # the second participant model (docs/simulation.md), the same baseline
    scale = 51 / n if quick else 1
    return {"simulate_51_s": (t2 * scale, t1 * scale), "simulate_v2_51_s": (v2 * scale, t1 * scale),
            "_simulate": {"participants": n, "jobs2_s": t2, "jobs1_scaled_s": t1, "v2_jobs2_s": v2,
                          "scaled_to_51": quick}}


def _report_jobs() -> int:
    from bibr_tui.cli.report import default_jobs

    return default_jobs()


#: the sessions of the report row's one-process run (``--jobs 1``, in the details), of the 1,000
ONE_PROCESS_SESSIONS = 200


def _linked_subset(d: Path, m: int) -> Path:
    """A new data dir whose sessions are hard links to the first ``m`` (by name) of data dir ``d``'s."""
    part = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    (part / "sessions").mkdir()
    for path in sorted((d / "sessions").glob("*.json"))[:m]:
        os.link(path, part / "sessions" / path.name)
    return part


def bench_report(quick: bool) -> dict:
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "bibr_tui"]
    n = 50 if quick else 1000
    src = tempfile.mkdtemp(prefix="bibr-bench-")
    # seed 1: participants 1-4 are BIBR, 5-6 joint (both of joint's games run to 5 rounds: the larger files)
    subprocess.run([*cmd, "simulate", "--participants", "6", "--seed", "1", "--jobs", "2", "--data-dir", src],
                   check=True, capture_output=True)
    texts = [p.read_text(encoding="utf-8") for p in sorted((Path(src) / "sessions").glob("*.json"))]
    ids = [(rec["session_id"], rec["participant_id"]) for rec in map(json.loads, texts)]
    d = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    (d / "sessions").mkdir()
    for k in range(n):
        j = k % len(texts)
        new = f"bench-{k:04d}"
        text = texts[j].replace(f'"session_id":"{ids[j][0]}"', f'"session_id":"{new}"', 1)
        text = text.replace(f'"participant_id":"{ids[j][1]}"', f'"participant_id":"{new}"', 1)
        (d / "sessions" / f"{new}.json").write_text(text, encoding="utf-8")
    on_disk = sum(p.stat().st_size for p in (d / "sessions").iterdir())
    shutil.rmtree(src, ignore_errors=True)

    def run(argv):
        """(wall s, peak RSS MiB, CPU s) of one process: its own ru_maxrss and rusage from wait4."""
        t = time.perf_counter()
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(p.pid, 0)
        dt = time.perf_counter() - t
        p.returncode = os.waitstatus_to_exitcode(status)
        assert p.returncode == 0, f"{argv} exited {p.returncode}"
        return dt, usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime

    base = ("import json, pathlib, sys\n"
            "for p in sorted(pathlib.Path(sys.argv[1]).glob('*.json')):\n"
            "    json.loads(p.read_bytes())\n")
    one = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    (one / "sessions").mkdir()
    shutil.copy(d / "sessions" / "bench-0000.json", one / "sessions")
    # what is paid once (start-up, imports, the maps' positions, the statistics): the same command on
    # a data dir of one session; per session = (time - that) / (sessions - 1)
    t0, _, u0 = run([*cmd, "report", "--data-dir", str(one), "--include-simulated"])
    c0, _, _ = run([*cmd, "report", "--data-dir", str(one), "--include-simulated", "--format", "csv"])
    b0, _, v0 = run([sys.executable, "-c", base, str(one / "sessions")])
    tb, rb, vb = run([sys.executable, "-c", base, str(d / "sessions")])
    tt, rt, ut = run([*cmd, "report", "--data-dir", str(d), "--include-simulated"])
    tc, rc, _ = run([*cmd, "report", "--data-dir", str(d), "--include-simulated", "--format", "csv"])
    # the figures above read in the report's worker processes (--jobs's default: the usable CPUs, at most
    # 4; their CPU is in ut, wait4 counting the reaped workers); the same report in one process, over the
    # first ONE_PROCESS_SESSIONS of them (hard links), its per-session part scaled to 1,000 as --quick's
    # (over all 1,000 until 2026-12-22: 71 s of the row's 162)
    m = min(n, ONE_PROCESS_SESSIONS)
    part = _linked_subset(d, m)
    tj, rj, uj = run([*cmd, "report", "--data-dir", str(part), "--include-simulated", "--jobs", "1"])
    for folder in (d, one, part):
        shutil.rmtree(folder, ignore_errors=True)

    def at_1000(t, once):  # quick: the one-session run plus the per-session part scaled to 1,000 sessions
        return once + (t - once) * 999 / (n - 1)

    per = {k: 1000 * (t - t1) / (n - 1) for k, t, t1 in (("text", tt, t0), ("csv", tc, c0), ("json_loads", tb, b0))}
    return {
        "report_1000_s": (at_1000(tt, t0), at_1000(tb, b0)),
        "report_1000_rss_mb": (rt, rb),
        "report_1000_csv_s": (at_1000(tc, c0), at_1000(tb, b0)),
        "report_1000_csv_rss_mb": (rc, rb),
        "report_ms_per_session": (per["text"], per["json_loads"]),
        "_report": {"sessions": n, "mb_on_disk": on_disk / 2**20, "text_s": tt, "csv_s": tc, "json_loads_s": tb,
                    "one_session_s": {"text": t0, "csv": c0, "json_loads": b0}, "ms_per_session": per,
                    # CPU (utime + stime) per session, as the wall figure: what a loaded machine still measures
                    "cpu_ms_per_session": {"text": 1000 * (ut - u0) / (n - 1), "json_loads": 1000 * (vb - v0) / (n - 1)},
                    "scaled_to_1000": quick,
                    "jobs": _report_jobs(), "one_process": {
                        "sessions": m, "text_s": t0 + (tj - t0) * 999 / (m - 1), "rss_mb": rj,
                        "cpu_ms_per_session": 1000 * (uj - u0) / (m - 1)}},
    }


# --- the served study (bibr-tui serve) ------------------------------------------------------------------

def _children(pid: int, *, learner: bool = False) -> list[int]:
    """The server's app processes (``learner``: its shared forest fitter instead, bibr_tui.learning.learner)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                is_learner = b"bibr_tui.learning.learner" in (stat.parent / "cmdline").read_bytes()
                if is_learner == learner:
                    kids.append(int(stat.parent.name))
        except (OSError, IndexError, ValueError):
            pass
    return kids


def _serve_run(sessions: int, demos: int) -> dict:
    """``sessions`` browsers at once against one server (``python -m bibr_tui.serve``, the server of ``bibr-tui
    serve``), each a headless websocket client speaking textual-serve's protocol (a 120x34 terminal, every
    frame read) to its own ``play symmetric --method joint --autoplay`` session at the 20 ms tick."""
    import asyncio
    import itertools
    import math
    import re
    import shlex

    import aiohttp

    tick = 20.0
    tmp = Path(tempfile.mkdtemp(prefix="bibr-bench-serve-"))
    cmd = shlex.join([sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "joint", "--autoplay",
                      "--exit-after", "--tick-ms", str(tick), "--data-dir", str(tmp),
                      "--demos-per-round", str(demos), "--max-rounds", "1"])
    server = subprocess.Popen([sys.executable, "-m", "bibr_tui.serve", cmd], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    url = re.search(r"http://[^/\s]+/", server.stdout.readline()).group(0)
    samples: dict[int, list[tuple[float, float]]] = {}
    rss: dict[int, float] = {}
    learner_rss = [0.0]
    received = [0] * sessions

    async def client(k: int) -> None:
        async with aiohttp.ClientSession() as http, http.ws_connect(url + "ws?width=120&height=34",
                                                                    max_msg_size=0) as ws:
            await ws.send_str(json.dumps(["resize", {"width": 120, "height": 34}]))
            await ws.send_str(json.dumps(["focus"]))
            async for m in ws:
                if m.type == aiohttp.WSMsgType.BINARY:
                    received[k] += len(m.data)

    async def sample(done: asyncio.Event) -> None:
        while not done.is_set():
            now = time.monotonic()
            for pid in _children(server.pid):
                st = proc_stats(pid)
                if st:
                    samples.setdefault(pid, []).append((now, st[0]))
                    rss[pid] = max(rss.get(pid, 0.0), st[1])
            server_st = proc_stats(server.pid)
            for pid in _children(server.pid, learner=True):  # the shared learner is the server's cost
                st = proc_stats(pid)
                if st:
                    samples.setdefault(-2, []).append((now, st[0]))
                    learner_rss[0] = max(learner_rss[0], st[1])
            if server_st:
                samples.setdefault(-1, []).append((now, server_st[0]))
            await asyncio.sleep(0.2)

    async def main() -> float:
        done = asyncio.Event()
        sampler = asyncio.create_task(sample(done))
        t = time.monotonic()
        await asyncio.wait_for(asyncio.gather(*(client(k) for k in range(sessions))), 600)
        wall = time.monotonic() - t
        done.set()
        await sampler
        return wall

    try:
        wall = asyncio.run(main())
    finally:
        server.send_signal(15)
        server.communicate(timeout=60)
    recs = [json.loads(p.read_text()) for p in (tmp / "sessions").glob("*.json") if not p.name.startswith(".")]
    shutil.rmtree(tmp, ignore_errors=True)
    assert len(recs) == sessions, f"{len(recs)} of {sessions} served sessions recorded"
    jit, dropped, late, windows = [], 0, 0, []
    for rec in recs:
        for g in rec["games"]:
            for r in g["rounds"]:
                for d in r["demonstrations"]:
                    ts = [t["t_ms"] for t in d["ticks"]]
                    late += d.get("late_ticks", 0)
                    jit += [abs(t - (k + 1) * tick) for k, t in enumerate(ts)]
                    dropped += max(0, round(ts[-1] / tick) - len(ts))
                    t0 = d["t0_monotonic_s"]
                    windows.append((t0, t0 + ts[-1] / 1000))

    def cpu_moving(sm):  # CPU percent over the samples that fall inside a demonstration (of any session)
        busy = span = 0.0
        for (ta, ca), (tb, cb) in itertools.pairwise(sm):
            if any(a <= ta and tb <= z for a, z in windows):
                busy += cb - ca
                span += tb - ta
        return 100 * busy / span if span else float("nan")

    apps = [cpu_moving(sm) for pid, sm in samples.items() if pid >= 0 and len(sm) > 2]
    apps = [c for c in apps if not math.isnan(c)]
    moving_s = sum(z - a for a, z in windows) / sessions
    return {"sessions": sessions, "jitter_p99": p99(jit), "jitter_max": max(jit), "dropped": dropped, "late": late,
            "cpu_per_session_moving": statistics.mean(apps) if apps else float("nan"),
            "cpu_per_session_max": max(apps) if apps else float("nan"),
            "server_cpu_moving": cpu_moving(samples.get(-1, [])),
            "learner_cpu_moving": cpu_moving(samples.get(-2, [])), "learner_peak_rss_mb": learner_rss[0],
            "ws_bytes_per_s_per_session": statistics.mean(received) / wall, "moving_s_per_session": moving_s,
            "peak_rss_mb_per_session": max(rss.values()) if rss else float("nan"),
            "load_avg_1min_after": os.getloadavg()[0], "wall_s": wall, "processes_sampled": len(apps)}


_alone: dict[int, dict] = {}


def _served_alone(demos: int) -> dict:
    """One browser served alone (:func:`_serve_run`), ``demos`` demonstrations: the baseline of both serve
    benchmarks, served once per process (each served its own before 2026-12-21, 40 s)."""
    if demos not in _alone:
        _alone[demos] = _serve_run(1, demos)
    return _alone[demos]


def bench_serve(quick: bool) -> dict:
    """8 browsers at once (quick: 2, one demonstration each), beside one alone; targets at the default tick."""
    try:
        import aiohttp  # noqa: F401
        import textual_serve  # noqa: F401
    except ImportError as exc:
        raise Unavailable(f"the web extra is not installed ({exc.name})") from None
    demos = 1 if quick else GAME_DEMOS
    many = _serve_run(2 if quick else 8, demos)
    if quick:  # a smoke check: no baseline run
        print("  bench_serve: --quick serves 2 browsers (not 8), one demonstration each, no baseline",
              file=sys.stderr)
        one = {"jitter_p99": float("nan"), "dropped": float("nan"), "cpu_per_session_moving": float("nan")}
    else:
        one = _served_alone(demos)
    return {
        "serve_8_tick_jitter_p99_ms": (many["jitter_p99"], one["jitter_p99"]),
        "serve_8_dropped_ticks": (many["dropped"], one["dropped"]),
        "serve_8_cpu_percent_per_session": (many["cpu_per_session_moving"], one["cpu_per_session_moving"]),
        "_serve": {"many": many, "one": one, "quick_sessions": 2 if quick else None},
    }


def bench_serve_12(quick: bool) -> dict:
    """12 browsers moving at once (issue 27's target for these 2 cores), beside one alone, :data:`GAME_DEMOS`
    demonstrations each (5 until 2026-12-22): tick lateness, dropped ticks, the peak memory of a participant's app, and the server's own CPU
    while they move. A full run only: --quick's serve benchmark already smoke-tests the path."""
    try:
        import aiohttp  # noqa: F401
        import textual_serve  # noqa: F401
    except ImportError as exc:
        raise Unavailable(f"the web extra is not installed ({exc.name})") from None
    if quick:
        raise Unavailable("a full run only (12 served apps for ~1 min; --quick's serve covers the path)")
    many = _serve_run(12, GAME_DEMOS)
    one = _served_alone(GAME_DEMOS)
    return {
        "serve_12_tick_jitter_p99_ms": (many["jitter_p99"], one["jitter_p99"]),
        "serve_12_dropped_ticks": (many["dropped"], one["dropped"]),
        "serve_12_rss_mb_per_app": (many["peak_rss_mb_per_session"], one["peak_rss_mb_per_session"]),
        "serve_12_server_cpu_percent": (many["server_cpu_moving"], one["server_cpu_moving"]),
        "serve_12_learner_rss_mb": (many["learner_peak_rss_mb"], one["learner_peak_rss_mb"]),
        "_serve_12": {"many": many, "one": one},
    }


TARGETS = {
    "tick_jitter_p99_ms": ("<=", 3.0),
    "dropped_ticks": ("<=", 0),
    "bytes_per_s_moving": ("<=", 20000),
    "cpu_percent_moving": ("<=", 10.0),
    "large_tick_jitter_p99_ms": ("<=", 3.0),
    "large_dropped_ticks": ("<=", 0),
    "large_bytes_per_s_moving": ("<=", 20000),
    "large_cpu_percent_moving": ("<=", 14.0),
    "round_learn_ms": ("<=", 35.0),
    "rollout_speedup_vs_naive": (">=", 20.0),
    "save_ms_end_of_pilot": ("<=", 50.0),
    "cells_tick_jitter_p99_ms": ("<=", 3.0),
    "cells_dropped_ticks": ("<=", 0),
    "cells_bytes_per_s_moving": ("<=", 20000),
    "cells_cpu_percent_moving": ("<=", 15.0),
    "cells_round_learn_ms": ("<=", 35.0),
    "cells_rollout_speedup_vs_naive": (">=", 20.0),
    "startup_ratio_vs_textual": ("<=", 1.3),
    "light_commands_ms": ("<=", 250.0),
    "simulate_51_s": ("<=", 60.0),
    "simulate_v2_51_s": ("<=", 60.0),
    "peak_rss_mb": ("<=", 250.0),
    "report_1000_s": ("<=", 60.0),
    "report_1000_rss_mb": ("<=", 400.0),
    "report_1000_csv_s": ("<=", 60.0),
    "report_1000_csv_rss_mb": ("<=", 400.0),
    "report_ms_per_session": ("<=", 60.0),
    "half_core_tick_jitter_p99_ms": ("<=", 5.0),
    "half_core_dropped_ticks": ("<=", 0),
    "serve_8_tick_jitter_p99_ms": ("<=", 3.0),
    "serve_8_dropped_ticks": ("<=", 0),
    "serve_8_cpu_percent_per_session": ("<=", 25.0),
    "serve_12_tick_jitter_p99_ms": ("<=", 5.0),
    "serve_12_dropped_ticks": ("<=", 0),
    "serve_12_rss_mb_per_app": ("<=", 120.0),
    #: no target in issue 27 (reported): the server's own CPU per cent of a core while 12 move
    "serve_12_server_cpu_percent": ("<=", 100.0),
    #: no target (reported): the one process that fits every served app's forests (bibr_tui.learning.learner)
    "serve_12_learner_rss_mb": ("<=", 400.0),
}


#: each benchmark and the figures (rows) it measures: ``--only`` takes either name
BENCHES = {
    "light": (bench_light, ("light_commands_ms",)),
    "learning": (bench_learning, ("round_learn_ms", "rollout_speedup_vs_naive", "cells_round_learn_ms",
                                  "cells_rollout_speedup_vs_naive")),
    "save": (bench_save, ("save_ms_end_of_pilot",)),
    "startup": (bench_startup, ("startup_ratio_vs_textual",)),
    "autoplay": (bench_autoplay, ("tick_jitter_p99_ms", "dropped_ticks", "bytes_per_s_moving", "cpu_percent_moving",
                                  "peak_rss_mb", "cells_tick_jitter_p99_ms", "cells_dropped_ticks",
                                  "cells_bytes_per_s_moving", "cells_cpu_percent_moving")),
    "autoplay_large": (bench_autoplay_large, ("large_tick_jitter_p99_ms", "large_dropped_ticks",
                                              "large_bytes_per_s_moving", "large_cpu_percent_moving")),
    "simulate": (bench_simulate, ("simulate_51_s", "simulate_v2_51_s")),
    "report": (bench_report, ("report_1000_s", "report_1000_rss_mb", "report_1000_csv_s", "report_1000_csv_rss_mb",
                              "report_ms_per_session")),
    "slow_laptop": (bench_slow_laptop, ("half_core_tick_jitter_p99_ms", "half_core_dropped_ticks")),
    "serve": (bench_serve, ("serve_8_tick_jitter_p99_ms", "serve_8_dropped_ticks",
                            "serve_8_cpu_percent_per_session")),
    "serve_12": (bench_serve_12, ("serve_12_tick_jitter_p99_ms", "serve_12_dropped_ticks", "serve_12_rss_mb_per_app",
                                  "serve_12_server_cpu_percent", "serve_12_learner_rss_mb")),
}


# --- bibr-tui sweep (docs/scaling.md): the pool against Dask, 1 worker against 2, Dask's cost per task ---

#: the protocol of dask_ms_per_task's spec (one game on the symmetric map in the cell world, 2 rounds of 2
#: demonstrations, forests of 3 trees); the sweep rows themselves run factorial participants
SWEEP_PROTOCOL = """
name = "bench"
conditions = ["bibr", "joint"]
survey.enabled = false
[defaults]
demos_per_round = 2
max_rounds = 2
n_estimators = 3
motion = "cells"
[[games]]
label = "one"
map = "symmetric"
"""


def _sweep_wall(grid: Path, *flags: str, cpu: list | None = None, tasks_cpu: list | None = None) -> float:
    """The sweep's wall time; its CPU time (user + system of the command and the worker processes it
    waited for) appended to ``cpu``: on a shared machine the wall measures the others' load too; the CPU
    its tasks' simulations took (their markers' ``cpu_s``) to ``tasks_cpu``: the rest is the engine's,
    the start-up's and the summary's."""
    import resource

    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent))
    out = tempfile.mkdtemp(prefix="bibr-bench-sweep-")
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([*([exe] if exe else [sys.executable, "-m", "bibr_tui"]), "sweep", str(grid), "--out", out,
                    *flags], check=True, capture_output=True)
    dt = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if cpu is not None:
        cpu.append(round(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, 2))
    if tasks_cpu is not None:
        tasks_cpu.append(round(sum(json.loads(m.read_text())["cpu_s"] for m in Path(out, "done").glob("*.json")), 2))
    shutil.rmtree(out, ignore_errors=True)
    return dt


def _dask_ms_per_task(n: int) -> tuple[float, float]:
    """A trivial task (``id`` of a real task's spec: the spec pickled, shipped, unpickled) n times through
    a 1-worker Dask LocalCluster and through a 1-process pool: the wall time per task of each, in ms."""
    import concurrent.futures as cf
    import multiprocessing as mp

    import distributed

    from bibr_tui.analysis.sweep import OutDir, load_grid

    d = Path(tempfile.mkdtemp(prefix="bibr-bench-sweep-"))
    (d / "bench.toml").write_text(SWEEP_PROTOCOL)
    (d / "grid.toml").write_text('seed = 1\nprotocol = "bench.toml"\n[parameters]\nfocus_dwell_ms = [400]\n')
    spec = OutDir(d / "out", load_grid(d / "grid.toml")).spec(load_grid(d / "grid.toml").tasks()[0])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as c, \
            distributed.Client(c) as client:
        client.gather(client.map(id, [spec] * 10, pure=False))  # warm
        t = time.perf_counter()
        client.gather([client.submit(id, spec, pure=False) for _ in range(n)])
        dask_ms = (time.perf_counter() - t) / n * 1000
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        list(pool.map(id, [spec] * 10))
        t = time.perf_counter()
        [f.result() for f in [pool.submit(id, spec) for _ in range(n)]]
        pool_ms = (time.perf_counter() - t) / n * 1000
    shutil.rmtree(d, ignore_errors=True)
    return dask_ms, pool_ms


def _dask_ms_per_task_apart(n: int) -> tuple[float, float]:
    """:func:`_dask_ms_per_task` in a process of its own: the cluster, its event-loop threads and the
    resource tracker that the spawned pool starts all end with it, none is left in the runner (the
    tracker was, for the rest of the run, before 2026-12-21)."""
    code = (f"import json, sys; sys.path.insert(0, {str(HERE)!r}); import run; "
            f"print(json.dumps(run._dask_ms_per_task({n})))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    dask_ms, pool_ms = json.loads(out.strip().splitlines()[-1])
    return dask_ms, pool_ms


#: the sweep row's grid: participants per (dwell, method) cell and task, replications (x 2 dwell values x 2
#: methods: 80 participants in 8 tasks; it was 50 per cell, 400 in 8 tasks, 644 s of the full run's 31 min)
SWEEP_PER, SWEEP_REPS = 10, 2


def _sweep_passes(d: Path, per: int, reps: int) -> dict:
    """The three passes of a sweep of ``4 x per x reps`` factorial participants in tasks of ``per``: walls (s),
    each pass's CPU and its tasks' own CPU."""
    grid = d / f"grid-{per}.toml"
    grid.write_text(f'seed = 1\nprotocol = "factorial"\nmaps = ["asymmetric"]\nparticipants = {per}\n'
                    f'task_participants = {per}\nreplications = {reps}\n[parameters]\nfocus_dwell_ms = [0, 800]\n')
    cpu: list[float] = []
    tasks_cpu: list[float] = []
    walls = [_sweep_wall(grid, *flags, cpu=cpu, tasks_cpu=tasks_cpu)
             for flags in (("--jobs", "1"), ("--jobs", "2"), ("--dask-local", "--jobs", "2"))]
    runs = ("jobs1", "jobs2", "dask_local_2")
    return {"participants": 4 * per * reps, **{f"{r}_s": w for r, w in zip(runs, walls)},
            "cpu_s": dict(zip(runs, cpu)), "tasks_cpu_s": dict(zip(runs, tasks_cpu))}


def bench_sweep(quick: bool) -> dict:
    """``bibr-tui sweep`` of 80 factorial participants (the bundled factorial protocol's practice and its
    asymmetric game, the pixel world: 2 dwell values x 2 methods x 2 replications x 10, 8 tasks of 10, as
    the issue's 400 in 8 tasks of 50; --quick: 4 participants in tasks of 1) with --jobs 1, --jobs 2 and
    --dask-local --jobs 2, and Dask's cost per task. Rows: sweep_2_workers_speedup (jobs 1 wall / jobs 2
    wall; target >= 1.8), sweep_dask_over_pool (--dask-local wall / pool wall, both 2 workers; target <=
    1.2), dask_ms_per_task (baseline: the pool's). Each run's CPU (all its processes) and its tasks' own
    CPU are in the details: on a loaded machine the walls measure the other jobs too, the CPU does not.
    The full run also sweeps 8 participants in the same 8 tasks (``floor``): what each pass pays whatever
    the participants (start-up, workers, summary), and the details' ``marginal`` ratios without it (the
    large-sweep limit)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise Unavailable("dask[distributed] is not installed (pip install 'bibr-tui[cluster]')") from None
    d = Path(tempfile.mkdtemp(prefix="bibr-bench-sweep-"))
    load0 = os.getloadavg()
    try:
        main = _sweep_passes(d, *((1, 1) if quick else (SWEEP_PER, SWEEP_REPS)))
        floor = None if quick else _sweep_passes(d, 1, SWEEP_REPS)
        dask_ms, pool_ms = _dask_ms_per_task_apart(50 if quick else 500)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    one, two, dask = main["jobs1_s"], main["jobs2_s"], main["dask_local_2_s"]
    details = {**main, "load_average": {"before": load0, "after": os.getloadavg()}}
    if floor is not None:
        d1, d2, dd = (main[k] - floor[k] for k in ("jobs1_s", "jobs2_s", "dask_local_2_s"))
        details.update(floor=floor, marginal={"speedup": d1 / d2 if d2 > 0 else None,
                                              "dask_over_pool": dd / d2 if d2 > 0 else None})
    return {"sweep_2_workers_speedup": (one / two, 1.0), "sweep_dask_over_pool": (dask / two, 1.0),
            "dask_ms_per_task": (dask_ms, pool_ms), "_sweep": details}


TARGETS.update({"sweep_2_workers_speedup": (">=", 1.8), "sweep_dask_over_pool": ("<=", 1.2),
                "dask_ms_per_task": ("<=", 50.0)})
BENCHES["sweep"] = (bench_sweep, ("sweep_2_workers_speedup", "sweep_dask_over_pool", "dask_ms_per_task"))


# --- bibr-tui replicate (issue 24): 20 studies of 51 + 7 participants, from a small run scaled ---

#: what the target is of: ``replicate --replications 20 --participants 51`` (and its 7 pilot subjects each)
REPLICATE_PARTICIPANTS = 20 * (51 + 7)


def _timed(argv: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of the command and every process it waited for)."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True)
    dt = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return dt, r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime


def bench_replicate(quick: bool) -> dict:
    """replicate_20x51_s: ``bibr-tui replicate --jobs 2`` of 2 replications of 12 + 2 participants (--quick:
    1 of 2 + 1), its wall scaled to 20 x (51 + 7) participants (start-up scaled too: an over-estimate);
    baseline: ``bibr-tui simulate --model 2 --jobs 2`` of as many participants (the factorial ones, then
    the pilot ones: two commands, other seeds), scaled alike. The details: CPU per participant and the
    2-core extrapolation CPU per participant x 1,160 / 2 (no start-up, no load)."""
    exe = shutil.which("bibr-tui", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "bibr_tui"]
    reps, n, pilot = (1, 2, 1) if quick else (2, 12, 2)
    d = Path(tempfile.mkdtemp(prefix="bibr-bench-rep-"))
    load0 = os.getloadavg()
    rep_wall, rep_cpu = _timed([*cmd, "replicate", "--replications", str(reps), "--participants", str(n), "--pilot",
                                str(pilot), "--seed", "1", "--jobs", "2", "--out", str(d / "reps")])
    sim = [_timed([*cmd, "simulate", "--model", "2", "--participants", str(k * reps), "--protocol", proto,
                   "--seed", "1", "--jobs", "2", "--data-dir", str(d / f"sim-{proto}")])
           for proto, k in (("factorial", n), ("pilot", pilot))]
    shutil.rmtree(d, ignore_errors=True)
    participants = reps * (n + pilot)
    scale = REPLICATE_PARTICIPANTS / participants
    sim_wall, sim_cpu = sum(w for w, _ in sim), sum(c for _, c in sim)
    return {"replicate_20x51_s": (rep_wall * scale, sim_wall * scale),
            "_replicate": {"replications": reps, "participants": n, "pilot": pilot, "wall_s": rep_wall,
                           "cpu_s": rep_cpu, "cpu_s_per_participant": rep_cpu / participants,
                           "two_core_extrapolation_s": rep_cpu / participants * REPLICATE_PARTICIPANTS / 2,
                           "simulate_wall_s": sim_wall, "simulate_cpu_s": sim_cpu,
                           "load_average": {"before": load0, "after": os.getloadavg()}}}


TARGETS.update({"replicate_20x51_s": ("<=", 600.0)})
BENCHES["replicate"] = (bench_replicate, ("replicate_20x51_s",))


# --- four blocks (issue 26, Speed): a round of 4 forests on quad-doorway, and its rollout vs predict per step ---

#: the orders in which a quad-doorway demonstration moves its blocks, one after the other (5 demonstrations)
QUAD_ORDERS = ((0, 1, 2, 3), (3, 2, 1, 0), (1, 0, 3, 2), (2, 3, 0, 1), (0, 2, 1, 3))


def _quad_demonstrations(w) -> list:
    """Five demonstrations of the 4-block map: in each, the blocks in one of :data:`QUAD_ORDERS` go home
    one at a time along their shortest plans alone while the others hold (every block gets home there:
    the others wait at their starts or goals, tests/core/test_nblock_learning.py)."""
    from bibr_tui.world.episode import EpisodeRecorder
    from bibr_tui.world.paths import shortest_plan

    plans = [shortest_plan(w, i) for i in range(w.n_blocks)]
    demos = []
    for order in QUAD_ORDERS:
        rec = EpisodeRecorder(w, "demonstration")
        for i in order:
            for a in plans[i].headings:
                acts = [None] * w.n_blocks
                acts[i] = a
                rec.tick(tuple(acts), ("human",) * w.n_blocks, 20.0 * len(rec.ticks))
        demos.append(rec.finish("complete"))
    return demos


def _quad_rows(demos, agent: int) -> tuple[list, list]:
    from bibr_tui.learning.policy import features

    X, y = [], []
    for ep in demos:
        for t in ep.ticks:
            if t.actions[agent] is not None:
                X.append(features(t.positions))
                y.append(t.actions[agent])
    return X, y


def bench_quad(quick: bool) -> dict:
    """quad_round_learn_ms: fit the 4 forests of a round of 5 demonstrations on quad-doorway (pixel
    world, joint state of 8 features) + the full rollout, as a round is learnt; baseline: the same with
    ``RandomForestClassifier.fit`` and ``predict`` per step. quad_rollout_speedup_vs_naive: the rollout
    alone, fitted forests, against ``predict`` per step (identical trajectories asserted)."""
    import numpy as np
    from sklearn.ensemble import RandomForestClassifier

    from bibr_tui.learning.policy import ACTION_INDEX, ForestPolicy, fit_policy
    from bibr_tui.learning.rollout import rollout
    from bibr_tui.world.maps import resolve_map
    from bibr_tui.world.motion import make_world

    w = make_world(resolve_map("quad-doorway"), "pixels")
    rows = [_quad_rows(_quad_demonstrations(w), i) for i in range(w.n_blocks)]

    def learn():
        pols = tuple(fit_policy(X, y, random_state=100 + i) for i, (X, y) in enumerate(rows))
        return pols, rollout(w, pols)

    def naive_fits():
        return [RandomForestClassifier(n_estimators=10, random_state=100 + i).fit(
            np.asarray(X, dtype=np.int64), np.asarray([ACTION_INDEX[a] for a in y], dtype=np.int64))
            for i, (X, y) in enumerate(rows)]

    learn()  # warm up imports
    reps = 3 if quick else 9
    fast_ms, slow_ms, roll_fast, roll_naive = [], [], [], []
    for _ in range(reps):
        t = time.perf_counter()
        pols, ep = learn()
        fast_ms.append((time.perf_counter() - t) * 1000)
        t = time.perf_counter()
        forests = naive_fits()
        fits_ms = (time.perf_counter() - t) * 1000
        prepared = tuple(ForestPolicy(p.forest) for p in pols)  # cold caches
        t = time.perf_counter()
        fast = rollout(w, prepared)
        roll_fast.append((time.perf_counter() - t) * 1000)
        # the naive round is those fits and this rollout (timed apart, the rollout twice, until 2026-12-22)
        t = time.perf_counter()
        naive = rollout(w, tuple(naive_policy(f) for f in forests))
        roll_naive.append((time.perf_counter() - t) * 1000)
        slow_ms.append(fits_ms + roll_naive[-1])
        assert [tk.positions for tk in ep.ticks] == [tk.positions for tk in naive.ticks], "rounds differ"
        assert [tk.positions for tk in naive.ticks] == [tk.positions for tk in fast.ticks], "trajectories differ"
    fm, nm = statistics.median(roll_fast), statistics.median(roll_naive)
    return {"quad_round_learn_ms": (statistics.median(fast_ms), statistics.median(slow_ms)),
            "quad_rollout_speedup_vs_naive": (nm / fm, 1.0),
            "_quad": {"rows_per_block": [len(X) for X, _ in rows], "rollout_ticks": len(fast.ticks),
                      "rollout_end": fast.end_reason, "rollout_ms": {"fast": fm, "naive": nm},
                      "load_average": os.getloadavg()}}


TARGETS.update({"quad_round_learn_ms": ("<=", 80.0), "quad_rollout_speedup_vs_naive": (">=", 20.0)})
BENCHES["quad"] = (bench_quad, ("quad_round_learn_ms", "quad_rollout_speedup_vs_naive"))


#: the escape sequences a terminal sends for the arrow keys; the letters are sent as themselves
_KEY_BYTES = {"up": b"\x1b[A", "down": b"\x1b[B", "right": b"\x1b[C", "left": b"\x1b[D"}


#: the direction of each movement key of ``--keys qwerty``
_QWERTY_HEADING = {"w": "up", "a": "left", "s": "down", "d": "right",
                   "up": "up", "down": "down", "left": "left", "right": "right"}


def _key_schedule(demo: dict, tick: float, limit_s: float | None = None) -> list[tuple[float, bytes]]:
    """A recorded demonstration's keys as a terminal would type them: (seconds after the first key, bytes).
    A key's tick is the first tick, from the previous key's on, whose action for the key's block turns to
    the key's direction (the tick records the latched heading of a steered block; a joint game's key
    log names no block: W A S D steer A, the arrows B): the autopilot presses
    inside a tick, before its step, and its planning may outlast a tick and stall the clock, so the
    keys' and ticks' times do not order them. A key of tick 1 goes with the first key (which starts the
    demonstration); a later one is typed half a tick before its tick's slot, so clock noise of less than
    half a tick on either side still lands it on the same step. ``limit_s``: the time limit of the game
    the keys are typed into; a key due after its last tick is left out (the app has ended that
    demonstration by then, and the key would start the next one)."""
    acts = [t["actions"] for t in demo["ticks"]]
    out: list[tuple[float, bytes]] = []
    at_tick = 0
    for key in demo["keys"]:
        heading = _QWERTY_HEADING.get(key["key"])
        b = key.get("block", 0 if key["key"] in "wasd" else 1)  # a joint game's log: the hand's block
        at_tick = next((i for i in range(at_tick, len(acts)) if b is not None and acts[i][b] == heading
                        and (i == 0 or acts[i - 1][b] != heading)), at_tick)
        at = 0.0 if at_tick == 0 else (at_tick + 0.5) * tick / 1000
        if limit_s is not None and at >= limit_s - tick / 1000:
            break
        out.append((at, _KEY_BYTES.get(key["key"], key["key"].encode())))
    return out


#: the game screen's HUD_PERIOD_MS (bibr_tui/ui/screens/game.py; a test keeps them equal): the title's clock is
#: redrawn every this many ms of the demonstration's clock, on the tick whose number is a multiple of it
_HUD_PERIOD_MS = 200
#: the title's clock, "· 12.4 s" at its end, and its round and demonstration ("Game 1/2 · … · Round 2/6 · Demo 3/5")
_TITLE_CLOCK = re.compile(r"·\s+(\d+\.\d) s\s*$")
_TITLE_DEMO = re.compile(r"Game (\d+)/\d+\b.*· Round (\d+)/\d+ · Demo (\d+)/\d+")


class _Terminal:
    """A participant's terminal on ``argv`` (a pty of 24x80): every output chunk kept with its time (the
    app never blocks on a full pty), CPU samples of the app every 0.1 s, and the screen as pyte draws it,
    fed as the chunks come (about 1 % of a core at the game's 8 KB/s) so that each new value of the
    title's clock is kept with the time its chunk came (``clock``: the app's own clock, seen from
    outside: :meth:`clock_offset`)."""

    def __init__(self, argv: list[str]):
        import pyte
        from ptyprocess import PtyProcess

        self.p = PtyProcess.spawn(argv, dimensions=(24, 80),
                                  env=dict(os.environ, TERM="xterm-256color", COLORTERM="truecolor"))
        self.t_exec = time.monotonic()
        self.chunks: list[tuple[float, bytes]] = []
        self.samples: list[tuple[float, float]] = []
        self.last = (0.0, 0.0)
        self._t_stat = 0.0
        self.screen = pyte.Screen(80, 24)
        self._stream = pyte.ByteStream(self.screen)
        #: (seconds the title's clock showed, monotonic time of the chunk that drew it), each change
        self.clock: list[tuple[float, float]] = []
        self.open = True

    def pump(self, until: float) -> None:
        """Read the app's output until monotonic time ``until`` (or its end)."""
        while self.open:
            now = time.monotonic()
            if now - self._t_stat > 0.1:
                st = proc_stats(self.p.pid)
                if st:
                    self.last = st
                    self.samples.append((now, st[0]))
                self._t_stat = now
            if now >= until:
                return
            r, _, _ = select.select([self.p.fd], [], [], min(0.05, until - now))
            if r:
                try:
                    data = os.read(self.p.fd, 65536)
                except OSError:
                    data = b""
                if not data:
                    self.open = False
                    return
                at = time.monotonic()
                self.chunks.append((at, data))
                self._stream.feed(data)
                m = _TITLE_CLOCK.search(self.title())
                if m and (not self.clock or self.clock[-1][0] != float(m.group(1))):
                    self.clock.append((float(m.group(1)), at))

    def title(self) -> str:
        row = self.screen.buffer[0]
        return "".join(row[x].data for x in range(self.screen.columns))

    def title_demo(self) -> tuple[int, int, int] | None:
        """(game, round, demonstration) as the title shows them while a demonstration waits or runs."""
        m = _TITLE_DEMO.search(self.title())
        return (int(m.group(1)), int(m.group(2)), int(m.group(3))) if m else None

    def app_clock(self, t0: float, tick: float) -> tuple[float, int]:
        """The app's clock as its title shows it since ``t0`` (the monotonic time the demonstration's first key
        was typed): (how much later than ``t0`` + k x tick its tick k is now due, in seconds; the last tick it
        was seen at). Each value the clock shows is the time of tick k = value / tick (k a multiple of the
        HUD's period in ticks: any other is a last tick's, or a tick 50 ms late), drawn 2-20 ms after that
        tick (Textual's refresh): too loose to time keys by, tight enough to see the clock pause (a stall,
        counted down: its ticks are due that much later from then on), which moves (chunk time - t0 - k x
        tick) up by more than 5 ticks; the delay is then the median of that after the pause less the median
        before it. (0.0, 0) until the first value (the first 200 ms)."""
        every = max(1, round(_HUD_PERIOD_MS / tick))
        runs: list[list[float]] = []
        low, last = 0.0, 0
        for shown, at in self.clock:
            k = round(shown * 1000 / tick)
            if at < t0 or k <= 0 or k % every or abs(shown * 1000 - k * tick) >= 50:
                continue
            o = at - t0 - k * tick / 1000
            if not runs or o > low + 5 * tick / 1000:
                runs.append([])
                low = o
            low = min(low, o)
            runs[-1].append(o)
            last = k
        delay = statistics.median(runs[-1]) - statistics.median(runs[0]) if len(runs) > 1 else 0.0
        return delay, last

    def shows(self, text: str) -> bool:
        return any(text in line for line in self.screen.display)

    def send(self, data: bytes) -> None:
        os.write(self.p.fd, data)

    def close(self) -> dict:
        st = proc_stats(self.p.pid)
        if st:
            self.last = st
        if self.p.isalive():
            self.p.terminate(force=True)
        self.p.close(force=True)
        return {"chunks": self.chunks, "samples": self.samples, "cpu_s": self.last[0], "peak_rss_mb": self.last[1],
                "wall_s": (self.chunks[-1][0] if self.chunks else time.monotonic()) - self.t_exec}


#: a little over the game screen's SETTLE_S (0.6 s): movement keys right after a demonstration are ignored
_SETTLE_S = 0.7
#: how many times one recorded demonstration is typed again when the app asks for it again (its typed
#: replay timed out where the source did not: the app repeats a timed-out demonstration)
_RETYPES = 2


#: a key waits for the app's clock to be seen (its title) at most this many ticks before the key's own tick,
#: for at most _HOLD_S past its time (the longest countdown after a stall, 3 x 0.5 s, and 1 s more)
_SEEN_WITHIN = 11
_HOLD_S = 2.5


def _pump_on_app_clock(term, t0: float, at: float, tick: float, *, seen: bool = True) -> None:
    """Pump ``term`` until ``at`` seconds after the demonstration's start on the app's clock: ``t0`` + ``at`` +
    the delay of a clock that paused (:meth:`_Terminal.app_clock`), asked again after each wait; with
    ``seen``, also until its title has shown a tick at most :data:`_SEEN_WITHIN` ticks before ``at``'s (the
    title shows every 10th: a clock that stops showing, the app stalled, holds the key back until it shows
    again, at most :data:`_HOLD_S`, so that a key is not typed into a paused or frozen app, which notes it
    without taking it). A terminal without a clock (tests' fakes): ``t0`` + ``at``."""
    clock = getattr(term, "app_clock", None)
    k_at = at * 1000 / tick - 0.5
    while term.open:
        delay, last = clock(t0, tick) if clock else (0.0, k_at)
        due = t0 + at + delay
        now = time.monotonic()
        if now >= due and (not seen or last >= k_at - _SEEN_WITHIN or now > due + _HOLD_S):
            return
        term.pump(due if now < due else now + 0.005)


def _source_index(demos: list[dict], shown: tuple[int, int, int] | None, typed: list[int]) -> int | None:
    """The recorded demonstration to type for the one the app asks for: with the title's (game, round,
    demonstration) ``shown``, the first of that number not typed yet (the source's own repeats after a
    time-out come in order), else the last of it again, at most :data:`_RETYPES` more times (the typed one
    timed out: the app repeats it); without a title, the next in order. None: none left."""
    if not demos:
        return None
    if shown is None or "_shown" not in demos[0]:
        nxt = max(typed, default=-1) + 1
        return nxt if nxt < len(demos) else None
    same = [i for i, d in enumerate(demos) if d["_shown"] == shown]
    fresh = [i for i in same if i not in typed]
    if fresh:
        return fresh[0]
    if same and typed.count(same[-1]) <= _RETYPES:
        return same[-1]
    return None


def _shown_numbers(source: dict) -> list[dict]:
    """The source's demonstrations in order, each with ``_shown``: the (game, round, demonstration) its
    title showed (a demonstration's number is one more than the complete ones before it in its round)."""
    out = []
    for gi, g in enumerate(source["games"], 1):
        for ri, r in enumerate(g["rounds"], 1):
            complete = 0
            for d in r["demonstrations"]:
                out.append({**d, "_shown": (gi, ri, complete + 1)})
                complete += d["status"] == "complete"
    return out


def _drive(term: _Terminal, demos: list[dict], tick: float, timeout: float, limit_s: float | None = None,
           order: list[int] | None = None) -> int:
    """Play ``demos`` (recorded demonstrations, in order; :func:`_shown_numbers`' for the title's numbers)
    through ``term`` as a participant: Enter on every card; when the screen asks for a first movement key,
    wait out the settle time, then type the demonstration it asks for (:func:`_source_index`) key by key at
    its tick on the app's own clock (:func:`_pump_on_app_clock`) and wait out its recorded length (at most
    ``limit_s``, the game's time limit: :func:`_key_schedule`). Returns the demonstrations typed; ``order``
    gets the index in ``demos`` of each."""
    typed_idx: list[int] = [] if order is None else order
    deadline = time.monotonic() + timeout
    while term.open:
        if time.monotonic() > deadline:
            raise TimeoutError(f"the participant's game ran over {timeout} s")
        term.pump(time.monotonic() + 0.1)
        if term.shows("to start."):
            i = _source_index(demos, getattr(term, "title_demo", lambda: None)(), typed_idx)
            if i is None:
                break  # a demonstration to give that the key source has not: the replay went elsewhere
            demo = demos[i]
            term.pump(time.monotonic() + _SETTLE_S)  # the app ignores movement keys this long after one ends
            t0 = time.monotonic()
            for at, data in _key_schedule(demo, tick, limit_s):
                _pump_on_app_clock(term, t0, at, tick)
                term.send(data)
            typed_idx.append(i)
            length = demo["ticks"][-1]["t_ms"] / 1000
            _pump_on_app_clock(term, t0, (length if limit_s is None else min(length, limit_s)) + 0.3, tick, seen=False)
        elif term.shows("Press Enter"):
            term.send(b"\r")
            term.pump(time.monotonic() + 0.4)
    return len(typed_idx)


def _participant_run(quick: bool, map_name: str, method: tuple[str, ...], rounds: int, source: dict,
                     tick: float = 20.0) -> dict:
    """``bibr-tui play MAP --keys qwerty`` as a participant plays it: no autoplay, no demonstrator in the
    process; the keys of ``source`` (an autoplay game's session record with the same settings and seed)
    typed into the pty at their recorded ticks on the app's own clock (:func:`_drive`: a stall of the
    app's clock, paused and counted down, holds the keys back and delays the later ones as long), every
    card turned with Enter. The figures as :func:`_demo_stats`' over the demonstrations the app recorded;
    ``replayed``: how many of them ended where their source did (a demonstration that did not runs to its
    time limit, the source's longest complete demonstration plus 5 s, and is typed again when the app
    repeats it: ``retyped``); ``replayed_tick_for_tick``: how many went through every tick's positions
    as their source did."""
    tmp = Path(tempfile.mkdtemp(prefix="bibr-bench-"))
    demos = _shown_numbers(source)
    limit = max((d["ticks"][-1]["t_ms"] for d in demos if d["status"] == "complete"), default=55_000) / 1000 + 5
    argv = [sys.executable, "-m", "bibr_tui", "play", map_name, *method, "--keys", "qwerty", "--exit-after",
            "--motion", "pixels", "--tick-ms", str(tick), "--seed", "1", "--data-dir", str(tmp),
            "--demos-per-round", str(game_demos(quick)), "--max-rounds", str(rounds), "--time-limit", f"{limit:.0f}"]
    term = _Terminal(argv)
    order: list[int] = []
    try:
        typed = _drive(term, demos, tick, timeout=600, limit_s=float(f"{limit:.0f}"), order=order)
    finally:
        run = term.close()
    try:
        (path,) = list((tmp / "sessions").glob("*.json"))
        rec = json.loads(path.read_text())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    got = [d for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]
    pairs = [(a, demos[i]) for a, i in zip(got, order)]
    return {**_demo_stats(rec, run, tick), "typed": typed, "source_demonstrations": len(demos),
            "replayed": sum(_replayed(a, b) for a, b in pairs),
            "replayed_tick_for_tick": sum([t["positions"] for t in a["ticks"]] == [t["positions"] for t in b["ticks"]]
                                          for a, b in pairs),
            "retyped": len(order) - len(set(order)), "stalls": sum(len(d.get("stalls", [])) for d in got)}


def _replayed(got: dict, source: dict) -> bool:
    """A typed demonstration ended where its source did; or both timed out (the typed game's limit is
    shorter) and the typed one ended where the source was after as many ticks."""
    n = len(got["ticks"])
    if got["status"] == source["status"] == "timed_out" and n < len(source["ticks"]):
        return got["final_positions"] == source["ticks"][n]["positions"]
    return got["final_positions"] == source["final_positions"]


_QUAD_METHOD = ("--method", "ibr", "--group-size", "2")
_autoplay_games: dict[bool, tuple] = {}


def _quad_autoplay_games(quick: bool) -> tuple:
    """The 2-block (``play symmetric --method joint``) and the 4-block (``play quad-doorway --method ibr
    --group-size 2``, two rounds) autoplay games, each (figures, session record); run once per process
    (both quad benchmarks use them; the 2-block one is :func:`_two_block_game`)."""
    if quick not in _autoplay_games:
        four_rec: list = []
        four = _autoplay_run(quick, "pixels", 20.0, "quad-doorway", method=_QUAD_METHOD, rounds=2, record=four_rec,
                             time_limit=QUAD_TIME_LIMIT_S)
        _autoplay_games[quick] = (_two_block_game(quick), (four, four_rec[0]))
    return _autoplay_games[quick]


def bench_quad_app(quick: bool) -> dict:
    """quad_*: four blocks at 50 Hz as a participant's app runs them: ``play quad-doorway --group-size 2
    --keys qwerty`` (ibr, pixels, 20 ms, two rounds: {A, B} taught while C and D wait, then {C, D} while
    A and B follow their round-1 forests), the keys of the autoplay game typed from outside the process
    at their recorded ticks; baseline: ``play symmetric --method joint --keys qwerty`` driven the same
    way (its autoplay game's keys) in the same run."""
    (_two_ap, two_src), (_four_ap, four_src) = _quad_autoplay_games(quick)
    two = _participant_run(quick, "symmetric", ("--method", "joint"), 1, two_src)
    four = _participant_run(quick, "quad-doorway", _QUAD_METHOD, 2, four_src)
    return {"quad_tick_jitter_p99_ms": (four["jitter_p99"], two["jitter_p99"]),
            "quad_dropped_ticks": (four["dropped"], two["dropped"]),
            "quad_bytes_per_s_moving": (four["bytes_per_s"], two["bytes_per_s"]),
            "quad_cpu_percent_moving": (four["cpu_moving"], two["cpu_moving"]),
            "_quad_app": {"four_blocks": four, "two_blocks": two, "load_average": os.getloadavg()}}


def bench_quad_autoplay(quick: bool) -> dict:
    """quad_autoplay_*: the same two games under ``--autoplay``: the scripted demonstrator plans each
    demonstration ahead (for a pair of four blocks a space-time search per new situation), in a thread
    while the demonstration waits for its first key, and each tick looks its keys up
    (ui/autopilot.py): the app plus its autopilot; baseline: the 2-block autoplay game of the same run."""
    (two, _s2), (four, _s4) = _quad_autoplay_games(quick)
    return {"quad_autoplay_tick_jitter_p99_ms": (four["jitter_p99"], two["jitter_p99"]),
            "quad_autoplay_dropped_ticks": (four["dropped"], two["dropped"]),
            "quad_autoplay_bytes_per_s_moving": (four["bytes_per_s"], two["bytes_per_s"]),
            "quad_autoplay_cpu_percent_moving": (four["cpu_moving"], two["cpu_moving"]),
            "_quad_autoplay": {"four_blocks": four, "two_blocks": two, "load_average": os.getloadavg()}}


TARGETS.update({"quad_tick_jitter_p99_ms": ("<=", 3.0), "quad_dropped_ticks": ("<=", 0),
                "quad_bytes_per_s_moving": ("<=", 20000), "quad_cpu_percent_moving": ("<=", 15.0)})
BENCHES["quad_app"] = (bench_quad_app, ("quad_tick_jitter_p99_ms", "quad_dropped_ticks",
                                        "quad_bytes_per_s_moving", "quad_cpu_percent_moving"))
TARGETS.update({"quad_autoplay_tick_jitter_p99_ms": ("<=", 3.0), "quad_autoplay_dropped_ticks": ("<=", 0),
                "quad_autoplay_bytes_per_s_moving": ("<=", 20000), "quad_autoplay_cpu_percent_moving": ("<=", 15.0)})
BENCHES["quad_autoplay"] = (bench_quad_autoplay, ("quad_autoplay_tick_jitter_p99_ms", "quad_autoplay_dropped_ticks",
                                                  "quad_autoplay_bytes_per_s_moving",
                                                  "quad_autoplay_cpu_percent_moving"))


def bench_optimum(quick: bool) -> dict:
    """trio_cells_optimum_s: the exact joint optimum of the cells map (``trio-cells``) as the report gets it
    (report/multilateral.py), computed once (no cache on disk or in the process: the A* search,
    world/paths.py) and written to a fresh cache folder; baseline: the same call again in a fresh process
    state, read back from that folder (the report's every later run). ``--quick``: the same (it is one
    search)."""
    from bibr_tui.report import multilateral as ml
    from bibr_tui.world import paths
    from bibr_tui.world.maps import resolve_map

    rows = tuple(resolve_map("trio-cells").rows)
    cache = Path(tempfile.mkdtemp(prefix="bibr-bench-optima-"))
    try:
        paths._OPTIMA.clear()
        t, c = time.perf_counter(), time.process_time()
        cold = ml._cached_optimum(rows, cache)
        cold_s, cold_cpu = time.perf_counter() - t, time.process_time() - c
        paths._OPTIMA.clear()
        t = time.perf_counter()
        warm = ml._cached_optimum(rows, cache)
        warm_s = time.perf_counter() - t
        files = len(list(cache.glob("*.json")))
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    assert cold == warm == (24, None), f"trio-cells' optimum: {cold} computed, {warm} cached (24 expected)"
    assert not paths._OPTIMA, "the cached read searched again"
    return {"trio_cells_optimum_s": (cold_s, warm_s),
            "_optimum": {"steps": cold[0], "cpu_s": cold_cpu, "cached_s": warm_s, "cache_files": files}}


TARGETS.update({"trio_cells_optimum_s": ("<=", 5.0)})
BENCHES["optimum"] = (bench_optimum, ("trio_cells_optimum_s",))


#: the order the benchmarks run in: the games that share :func:`_two_block_game` one after the other (it is
#: the baseline of the two after it), the served ones together (one served alone is both their baselines),
#: the sweep and the report (the longest, on both cores) last
ORDER = ("light", "learning", "save", "startup", "quad", "optimum", "autoplay", "autoplay_large", "quad_autoplay",
         "quad_app", "slow_laptop", "serve", "serve_12", "simulate", "replicate", "sweep", "report")
BENCHES = {name: BENCHES[name] for name in (*ORDER, *(n for n in BENCHES if n not in ORDER))}


def selected(only: list[str] | None) -> tuple[list[str], list[str]]:
    """The benchmarks to run and the rows to show for ``--only`` names (benchmarks or rows); every name
    must be one of them (ValueError naming the unknown ones and the choices)."""
    if not only:
        return list(BENCHES), list(TARGETS)
    unknown = [n for n in only if n not in BENCHES and n not in TARGETS]
    if unknown:
        raise ValueError(f"unknown --only {', '.join(unknown)}; benchmarks: {', '.join(BENCHES)}; "
                         f"rows: {', '.join(TARGETS)}")
    benches = [b for b, (_f, rows) in BENCHES.items() if b in only or any(r in only for r in rows)]
    rows = [r for r in TARGETS if r in only or any(r in BENCHES[b][1] and b in only for b in benches)]
    return benches, rows


#: set in the runner's environment for the run: every process a benchmark starts inherits it, so one left
#: behind (reparented to init once its parent is gone) is still found by it (:func:`leftover_processes`)
RUN_MARK = "BIBR_BENCH_RUN"


def leftover_processes(mark: str, grace_s: float = 3.0) -> dict[int, str]:
    """The live processes (pid -> command line) whose environment carries ``RUN_MARK=mark``, other than this
    one, after waiting up to ``grace_s`` for those still exiting; zombies are not counted (their
    environment is gone with their memory)."""
    needle = f"{RUN_MARK}={mark}".encode()
    deadline = time.monotonic() + grace_s
    while True:
        found = {}
        for env in Path("/proc").glob("[0-9]*/environ"):
            pid = int(env.parent.name)
            try:
                if pid != os.getpid() and needle in env.read_bytes().split(b"\0"):
                    found[pid] = env.parent.joinpath("cmdline").read_bytes().replace(b"\0", b" ").decode(
                        errors="replace").strip()[:200]
            except OSError:
                pass
        if not found or time.monotonic() > deadline:
            return found
        time.sleep(0.2)


def end_processes(pids) -> None:
    """SIGTERM, then after 2 s SIGKILL, to each of ``pids`` (processes the run itself started)."""
    import signal

    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline and any(Path(f"/proc/{pid}/environ").exists() for pid in pids):
            time.sleep(0.1)


def steal_s() -> float:
    """The machine's CPU time stolen by its host so far (all CPUs, /proc/stat's 8th field), in seconds: what
    a virtual machine's neighbours take from it; 0.0 where not reported."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / CLOCK_TICKS if len(fields) > 8 else 0.0
    except (OSError, ValueError):
        return 0.0


def run_guarded(names: list[str], quick: bool) -> tuple[dict, dict[str, str], dict[str, str]]:
    """Each benchmark in its own guard: one that raises (or whose command fails) is named with its error,
    its rows stay empty, and the others still run; one this machine cannot run (:class:`Unavailable`) is
    skipped, saying why; one that leaves a process behind fails (its figures stay), the processes named
    and ended so that they cannot disturb the next rows. Returns (figures, failed: name -> error,
    skipped: name -> why); the figures' ``_rows`` give each benchmark's wall, the load average before and
    after it and the CPU seconds the host stole from this machine meanwhile."""
    results: dict = {"_rows": {}}
    failed: dict[str, str] = {}
    skipped: dict[str, str] = {}
    # a fresh mark each run, never one inherited (a nested run, an exported variable): the leftovers named
    # and ended below must be this run's own
    mark = os.environ[RUN_MARK] = f"{os.getpid()}-{time.time_ns()}"
    for name in names:
        bench = BENCHES[name][0]
        t, load0, steal0 = time.perf_counter(), os.getloadavg(), steal_s()
        try:
            results.update(bench(quick))
        except Unavailable as exc:
            skipped[name] = str(exc)
            print(f"  {bench.__name__}: skipped: {exc}", file=sys.stderr)
        except Exception as exc:  # noqa: BLE001 - a benchmark's failure is reported, never fatal to the run
            failed[name] = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
            print(f"  {bench.__name__}: FAILED after {time.perf_counter() - t:.1f} s: {failed[name]}",
                  file=sys.stderr)
        else:
            print(f"  {bench.__name__}: {time.perf_counter() - t:.1f} s", file=sys.stderr)
        left = leftover_processes(mark)
        results["_rows"][name] = {"wall_s": round(time.perf_counter() - t, 1), "load_before": load0,
                                  "load_after": os.getloadavg(), "steal_s": round(steal_s() - steal0, 2),
                                  "left_behind": sorted(left.values())}
        if left:
            end_processes(list(left))
            failed.setdefault(name, f"left {len(left)} process(es) behind: " + "; ".join(sorted(left.values()))[:300])
            print(f"  {bench.__name__}: LEFT BEHIND {sorted(left.values())}", file=sys.stderr)
    return results, failed, skipped


def table(results: dict, row_names: list[str], skipped: dict[str, str] | None = None) -> list[tuple]:
    """(row, value, baseline, ratio, target, pass) per row; a row its benchmark did not give has None
    figures and pass "failed" (or "skipped", for a benchmark in ``skipped``)."""
    skipped_rows = {r for b in (skipped or {}) for r in BENCHES[b][1]}
    rows = []
    for key in row_names:
        op, target = TARGETS[key]
        if key not in results:
            rows.append((key, None, None, None, f"{op} {target:g}", "skipped" if key in skipped_rows else "failed"))
            continue
        value, baseline = results[key]
        ok = value <= target if op == "<=" else value >= target
        ratio = (value / baseline) if baseline else None
        rows.append((key, value, baseline, ratio, f"{op} {target:g}", ok))
    return rows


def print_table(rows: list[tuple]) -> None:
    """The rows in columns; the figure column as wide as the longest name (``quad_autoplay_*``: 32)."""
    head = ("figure", "value", "baseline", "ratio", "target", "pass")
    w = max([31, *(len(r[0]) for r in rows)])
    print(f"{head[0]:{w}s} {head[1]:>10s} {head[2]:>10s} {head[3]:>7s} {head[4]:>9s}  {head[5]}")
    for key, value, baseline, ratio, target, ok in rows:
        if value is None:
            print(f"{key:{w}s} {'null':>10s} {'null':>10s} {'–':>7s} {target:>9s}  {ok}")
            continue
        r = f"{ratio:7.2f}" if ratio is not None else "      –"
        print(f"{key:{w}s} {value:10.2f} {baseline:10.2f} {r} {target:>9s}  {'yes' if ok else 'NO'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 epilog="Exit status: the number of benchmarks that failed (0: all ran).")
    ap.add_argument("--quick", action="store_true", help="run each figure briefly (a smoke check, < 2 min)")
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="run only this benchmark (" + ", ".join(BENCHES) + ") or the one that gives this row; "
                         "repeatable")
    args = ap.parse_args(argv)
    try:
        names, row_names = selected(args.only)
    except ValueError as exc:
        ap.error(str(exc))
    t0 = time.perf_counter()
    results, failed, skipped = run_guarded(names, args.quick)
    rows = table(results, row_names, skipped)
    print_table(rows)
    extra = {k: v for k, v in results.items() if k.startswith("_")}
    print("details:", json.dumps(extra))
    for name, why in skipped.items():
        print(f"SKIPPED {name}: {why}")
    for name, error in failed.items():
        print(f"FAILED {name}: {error}")
    print(f"wall time: {time.perf_counter() - t0:.0f} s; benchmarks failed: {len(failed)} of {len(names)}"
          + (f"; skipped: {len(skipped)}" if skipped else ""))
    if args.json:
        out = {
            "quick": args.quick,
            "machine": {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count()},
            "figures": {key: {"value": v, "baseline": b, "target": t, "pass": ok}
                        for key, v, b, _r, t, ok in rows},
            **{key: v for key, v, *_ in rows},
            "failed": failed,
            "skipped": skipped,
            "details": extra,
        }
        Path(args.json).write_text(json.dumps(out, indent=2))
    return min(len(failed), 100)


if __name__ == "__main__":
    raise SystemExit(main())
