"""Replications: R independent simulated studies, each in a data dir of its own under one out dir.

``bibr-tui replicate --replications R --participants N --seed S --out DIR`` runs the simulator
(:func:`bibr_tui.study.simulate.simulate_participant`, the same participants as ``bibr-tui simulate``)
R times. Replication ``r`` (1, 2, …) has the seed ``derive(S, "replication", r)``
(:func:`bibr_tui.study.seeds.derive`: SHA-256 of ``"S:replication:r"``, 31 bits), so replication 3 is the
same study whether R is 5 or 500, and its data dir ``DIR/rep-003`` holds what
``bibr-tui simulate --seed <that seed>`` would record there: N participants of the protocol and, by
default, the paper's 7 subjects of the pilot protocol (Experiment 1), so that every row of the paper
table (Table I too) has a figure per replication.

The out dir holds ``plan.json`` (the plan: protocol, participants, seed, the participant
model's parameters), one data dir per replication and, once all its sessions are finished,
``rep-NNN.complete`` (its seed, its session files and their CPU seconds). A run that is interrupted is
resumed by the same command: complete replications are skipped, an incomplete one is simulated again
from scratch (its data dir removed first: the participants are deterministic, so nothing is lost but
time). An out dir that holds anything else, or the replications of another plan, is refused.

The work is one process pool over every participant of every replication still to do (``jobs``
processes, spawned once), not one pool per replication: nothing waits for a replication's last
participant before the next starts.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bibr_tui.errors import UserError
from bibr_tui.records.store import SessionStore
from bibr_tui.study.headless import NoiseModel
from bibr_tui.study.participant import Population
from bibr_tui.study.protocol import Protocol
from bibr_tui.study.seeds import derive
from bibr_tui.study.simulate import participant_map, session_id_for, simulate_participant

#: the plan file of an out dir (what makes a dir an out dir of replications, or of a power pool)
PLAN_FILE = "plan.json"
#: what the plan file says it is (another tool's JSON of the same name is not ours)
KIND = "bibr-tui replications"
#: the paper's Experiment 1: 7 subjects (§V-B); the default pilot subjects of a replication
PAPER_PILOT = 7


def replication_seed(seed: int, number: int) -> int:
    """Replication ``number``'s seed (1-based): ``derive(seed, "replication", number)``."""
    return derive(seed, "replication", number)


def replication_name(number: int) -> str:
    return f"rep-{number:03d}"


@dataclass(frozen=True)
class Run:
    """Participants of one protocol in a batch (``condition`` None: the protocol assigns them)."""

    protocol: Protocol
    participants: int
    condition: str | None = None


@dataclass(frozen=True)
class Batch:
    """One data dir of simulated participants under an out dir (a replication, or a power pool's method)."""

    name: str
    seed: int
    runs: tuple[Run, ...]

    def session_ids(self) -> list[str]:
        return [session_id_for(r.protocol, self.seed, n) for r in self.runs for n in range(1, r.participants + 1)]


@dataclass(frozen=True)
class Plan:
    """What a replication run is: everything that decides its session files but R (a plan may grow)."""

    replications: int
    participants: int
    protocol: str
    pilot: int
    seed: int
    model: int
    participant_model: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"kind": KIND, "version": 1, "replications": self.replications, "participants": self.participants,
                "protocol": self.protocol, "pilot": self.pilot, "seed": self.seed, "model": self.model,
                "participant_model": self.participant_model}


def participant_model(noise: NoiseModel | Population) -> dict[str, Any]:
    """The participant model's parameters as the plan file records them."""
    if isinstance(noise, Population):
        return {"means": dict(noise.means), "spreads": dict(noise.spreads)}
    from dataclasses import asdict

    return {"noise": asdict(noise)}


def read_plan(out: Path, kind: str = KIND) -> dict[str, Any] | None:
    """The plan file of an out dir (None: there is none); a UserError if it is not a plan of ``kind``."""
    path = out / PLAN_FILE
    if not path.exists():
        return None
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: not a plan of {kind} ({exc})") from None
    if not isinstance(plan, dict) or plan.get("kind") != kind:
        raise UserError(f"{path}: not a plan of {kind} (its \"kind\" is not \"{kind}\")")
    return plan


def prepare_out_dir(out: Path, plan: dict[str, Any], *, grows: str | None = "replications") -> None:
    """Make ``out`` the out dir of ``plan`` (a plan file's JSON), or check that it is: refused (UserError)
    if it holds anything but this plan's batches. The key ``grows`` may differ: the file keeps the larger."""
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a directory")
    old = read_plan(out, plan["kind"]) if out.is_dir() else None
    if old is None and out.is_dir() and any(out.iterdir()):
        raise UserError(f"--out {out} holds other files (no {PLAN_FILE}): give an empty or new dir")
    if old is not None:
        diff = [k for k in plan if k != grows and old.get(k) != plan[k]]
        if diff:
            raise UserError(f"--out {out} holds the results of another plan ({', '.join(diff)} differ): "
                            "give another dir, or the same flags")
        strays = [p.name for p in out.iterdir() if not _ours(p.name)]
        if strays:
            raise UserError(f"--out {out} holds files that are not ours (e.g. {strays[0]})")
    out.mkdir(parents=True, exist_ok=True)
    if old is not None and grows:
        plan = {**plan, grows: max(plan[grows], old[grows])}
    _write_atomic(out / PLAN_FILE, json.dumps(plan, indent=2) + "\n")


def _ours(name: str) -> bool:
    name = name.removesuffix(".tmp")  # a write that a kill interrupted (_write_atomic)
    stem = name.removesuffix(".complete")
    return name == PLAN_FILE or (stem.startswith(("rep-", "pool-")) and len(stem) > 4)


def _write_atomic(path: Path, text: str) -> None:
    """``text`` into ``path`` whole or not at all (a kill mid-write leaves no half marker that reads as none)."""
    import os

    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def marker_path(out: Path, name: str) -> Path:
    return out / f"{name}.complete"


def completed(out: Path, name: str) -> dict[str, Any] | None:
    """A batch's completion record (None: not complete)."""
    try:
        return json.loads(marker_path(out, name).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def replication_batches(plan: Plan, protocol: Protocol, pilot: Protocol | None) -> list[Batch]:
    """The plan's replications, 1 to R, as batches."""
    out = []
    for r in range(1, plan.replications + 1):
        runs = [Run(protocol, plan.participants)]
        if pilot is not None and plan.pilot:
            runs.append(Run(pilot, plan.pilot))
        out.append(Batch(replication_name(r), replication_seed(plan.seed, r), tuple(runs)))
    return out


def _task(args: tuple) -> tuple[str, str, float]:
    """One participant (in a pool's process): (batch name, its session file, CPU seconds)."""
    name, data_dir, protocol, seed, number, noise, condition = args
    t0 = time.process_time()
    path = simulate_participant(protocol, SessionStore(Path(data_dir)), seed, number, noise, condition=condition)
    return name, str(path), time.process_time() - t0


def _tasks(out: Path, batches: Sequence[Batch], noise: NoiseModel | Population) -> Iterator[tuple]:
    for b in batches:
        for run in b.runs:
            for n in range(1, run.participants + 1):
                yield (b.name, str(out / b.name), run.protocol, b.seed, n, noise, run.condition)


@dataclass
class BatchResult:
    name: str
    seed: int
    sessions: list[str]
    cpu_s: float
    skipped: bool


def run_batches(out: Path, batches: Sequence[Batch], noise: NoiseModel | Population, *, jobs: int = 1,
                progress: Callable[[str], None] | None = None) -> list[BatchResult]:
    """Simulate every batch not yet complete under ``out`` (an incomplete one from scratch), writing each
    one's ``.complete`` record once its last participant is saved; ``jobs`` processes give the same
    session files as one. ``progress`` is called with each finished session file."""
    results = {b.name: BatchResult(b.name, b.seed, [], 0.0, False) for b in batches}
    todo = []
    for b in batches:
        done = completed(out, b.name)
        if done is not None and done.get("seed") == b.seed:
            results[b.name] = BatchResult(b.name, b.seed, list(done["sessions"]), float(done["cpu_s"]), True)
            continue
        shutil.rmtree(out / b.name, ignore_errors=True)  # an interrupted batch: simulated again, whole
        SessionStore(out / b.name).ensure()
        todo.append(b)
    remaining = {b.name: sum(r.participants for r in b.runs) for b in todo}
    # as simulate runs them: one process with its imports frozen, or forks of one forkserver that
    # imported them (study/simulate.py); each replication's CPU is its participants' own either way
    for name, path, cpu in participant_map(_task, _tasks(out, todo, noise), jobs):
        res = results[name]
        res.sessions.append(Path(path).name)
        res.cpu_s += cpu
        remaining[name] -= 1
        if remaining[name] == 0:
            record = {"seed": res.seed, "sessions": sorted(res.sessions), "cpu_s": round(res.cpu_s, 3)}
            _write_atomic(marker_path(out, name), json.dumps(record, indent=1) + "\n")
        if progress:
            progress(path)
    return [results[b.name] for b in batches]


def replicate(out: Path, plan: Plan, protocol: Protocol, pilot: Protocol | None, noise: NoiseModel | Population,
              *, jobs: int = 1, progress: Callable[[str], None] | None = None) -> list[BatchResult]:
    """The plan's replications under ``out`` (refused if ``out`` holds anything else), resumed where a
    previous run stopped."""
    prepare_out_dir(out, plan.to_json())
    return run_batches(out, replication_batches(plan, protocol, pilot), noise, jobs=jobs, progress=progress)


def replication_dirs(out: Path) -> list[Path]:
    """The complete replications' data dirs of an out dir, in order (a UserError: not an out dir)."""
    if not out.is_dir():
        raise UserError(f"--replications {out}: no such directory")
    if read_plan(out) is None:
        raise UserError(f"--replications {out}: no {PLAN_FILE} (not an out dir of bibr-tui replicate)")
    dirs = sorted(p for p in out.iterdir() if p.is_dir() and p.name.startswith("rep-"))
    return [d for d in dirs if completed(out, d.name) is not None]
