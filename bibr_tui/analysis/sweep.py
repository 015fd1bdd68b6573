"""Parameter sweeps: a grid of simulated studies (``bibr-tui sweep``, docs/scaling.md).

A grid file (TOML) names up to two parameters of the second participant model (the names of
:data:`~bibr_tui.study.participant.SPECS`) with the values to try, the maps and methods of a
between-participants protocol, the replications and the participants per cell. Its cross product is the
sweep's **cells** — parameter values x map x method x replication — each simulated into a data dir of its
own (``OUT/cells/<cell>/``) by **tasks** of up to ``task_participants`` participants (50 by default: the
cost of a task on a Dask cluster is then its simulation, not its scheduling).

Every participant's seed derives from the grid's ``seed`` and the cell's values (never from the order
the tasks ran in, nor from the engine), so a process pool, a Dask cluster and one process give the same
session files, timestamps aside. A task whose sessions are all saved leaves a marker in ``OUT/done/``: an
interrupted sweep started again skips those tasks, and a cell is complete when all its tasks are.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from bibr_tui.errors import BibrError, UnsafeInput, UserError
from bibr_tui.safe_io import loads_toml, read_regular
from bibr_tui.study import participant as pm
from bibr_tui.study.protocol import Protocol, load_protocol

#: the methods a sweep compares (its heat map is BIBR - joint), whatever other methods the study has
METHODS = ("bibr", "joint")
#: the keys of a grid file's top level, ``[parameters]`` holding the swept values, ``[fixed]`` the means
#: held fixed (both by SPECS' names)
GRID_KEYS = {"seed", "protocol", "participants", "task_participants", "replications", "maps", "methods",
             "motion", "parameters", "fixed"}
#: a grid file larger than this is refused before it is read
MAX_GRID_BYTES = 1 * 2**20
#: the most cells a grid may have (a typo such as 1e4 values in a list is caught before anything runs)
MAX_CELLS = 100_000
#: the default participants of a task (docs/scaling.md: Dask's overhead per task against its cost)
TASK_PARTICIPANTS = 50
#: the sweep's manifest in its out dir: the grid it runs, so that a resumed sweep is the same sweep
MANIFEST = "sweep.json"
#: what a sweep writes in its out dir (``--force`` removes these of another sweep, nothing else)
PRODUCTS = (MANIFEST, "cells", "done", "summary.csv", "summary.parquet", "heatmap.svg")
SWEEP_FORMAT = 1


@dataclass(frozen=True)
class Grid:
    """A grid file, checked: the swept parameters (``axes``, in the file's order: the first is the heat
    map's rows, the second its columns), the fixed means, and the rest of the cross product."""

    seed: int
    protocol: Protocol
    axes: tuple[tuple[str, tuple[float, ...]], ...]
    fixed: tuple[tuple[str, float], ...]
    maps: tuple[str, ...]
    methods: tuple[str, ...]
    replications: int
    participants: int
    task_participants: int
    motion: str | None
    source: str = "<grid>"

    def to_json(self) -> dict[str, Any]:
        """What makes the sweep this sweep (its manifest): everything a session depends on."""
        return {"seed": self.seed, "protocol": self.protocol.name, "protocol_source": self.protocol.source,
                "parameters": {n: list(v) for n, v in self.axes}, "fixed": dict(self.fixed),
                "maps": list(self.maps), "methods": list(self.methods), "replications": self.replications,
                "participants": self.participants, "task_participants": self.task_participants,
                "motion": self.motion}

    def cells(self) -> list[Cell]:
        """Every cell, the first axis slowest, then the second, the map, the method, the replication."""
        import itertools

        names = [n for n, _ in self.axes]
        combos = itertools.product(*(v for _, v in self.axes))
        return [Cell(tuple(zip(names, values)), m, meth, r)
                for values in combos for m in self.maps for meth in self.methods
                for r in range(self.replications)]

    def tasks(self) -> list[Task]:
        return [t for cell in self.cells() for t in self.tasks_of(cell)]

    def tasks_of(self, cell: Cell) -> list[Task]:
        return [Task(cell, first, min(self.participants, first + self.task_participants - 1))
                for first in range(1, self.participants + 1, self.task_participants)]

    def population(self, cell: Cell) -> pm.Population:
        return pm.Population.of(dict(self.fixed) | dict(cell.values))

    def map_protocol(self, map_name: str) -> Protocol:
        """The protocol with its practice games and its one game on ``map_name``."""
        games = tuple(g for g in self.protocol.games if g.practice or g.map == map_name)
        name = f"{self.protocol.name}-{map_name}"
        from bibr_tui.study.protocol import NAME_RE

        return replace(self.protocol, games=games, name=name if NAME_RE.fullmatch(name) else self.protocol.name)


def number_text(v: float) -> str:
    return f"{v:g}"


@dataclass(frozen=True)
class Cell:
    """One cell: the swept parameters' values, a map, a method and a replication (from 0)."""

    values: tuple[tuple[str, float], ...]
    map: str
    method: str
    replication: int

    @property
    def name(self) -> str:
        """A file name: ``focus_dwell_ms-400_switch_cost_ms-150_symmetric_bibr_r0``."""
        parts = [f"{n}-{number_text(v)}" for n, v in self.values]
        return "_".join([*parts, self.map, self.method, f"r{self.replication}"])

    def seed(self, grid_seed: int) -> int:
        """The cell's simulation seed, from the grid's seed and the cell's values (31 bits, as
        :func:`~bibr_tui.study.seeds.derive`): the same cell has the same participants in any grid."""
        key = ":".join([str(int(grid_seed)), "sweep", *(f"{n}={v!r}" for n, v in self.values), self.map,
                        self.method, str(self.replication)])
        return int.from_bytes(hashlib.sha256(key.encode()).digest()[:4], "big") & 0x7FFF_FFFF


@dataclass(frozen=True)
class Task:
    """Participants ``first``..``last`` of a cell."""

    cell: Cell
    first: int
    last: int

    @property
    def name(self) -> str:
        return f"{self.cell.name}_p{self.first}-{self.last}"


# --- the grid file --------------------------------------------------------------------------------------


def load_grid(path: str | os.PathLike[str]) -> Grid:
    """A grid file, checked; :class:`UserError` (exit 2) naming the file and what is wrong."""
    import tomllib

    where = str(path)
    try:
        data = loads_toml(read_regular(path, MAX_GRID_BYTES).decode("utf-8"))
    except FileNotFoundError:
        raise UserError(f"no grid file {where}") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, UnsafeInput) as exc:
        raise UserError(f"{where}: not a grid file: {exc}") from None
    except OSError as exc:
        raise UserError(f"{where}: cannot read: {exc.strerror or exc}") from None
    try:
        return parse_grid(data, base_dir=Path(path).parent, source=where)
    except BibrError as exc:
        if isinstance(exc, UserError) and str(exc).startswith(where):
            raise
        raise UserError(f"{where}: {exc}") from None


def _int(data: dict, key: str, default: int | None, lo: int, hi: int) -> int:
    v = data.get(key, default)
    if v is None:
        raise UserError(f"missing key {key!r}")
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise UserError(f"{key} must be a whole number in [{lo:,}, {hi:,}], not {v!r}")
    return v


def _names(data: dict, key: str, default: list[str], known: tuple[str, ...], what: str) -> tuple[str, ...]:
    v = data.get(key, default)
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise UserError(f"{key} must be a list of {what} names, not {v!r}")
    if not v:
        raise UserError(f"empty grid: {key} is empty")
    if len(set(v)) != len(v):
        raise UserError(f"inconsistent grid: {key} names one {what} twice ({v!r})")
    unknown = [x for x in v if x not in known]
    if unknown:
        raise UserError(f"unknown {what} {unknown[0]!r} in {key} (the protocol's: {', '.join(known)})")
    return tuple(v)


def _number(name: str, v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UserError(f"{where}: {name}'s values must be numbers, not {v!r}")
    return float(v)


def _parameters(data: dict) -> tuple[tuple[tuple[str, tuple[float, ...]], ...], tuple[tuple[str, float], ...]]:
    swept, fixed = data.get("parameters", {}), data.get("fixed", {})
    if not isinstance(swept, dict) or not isinstance(fixed, dict):
        raise UserError("[parameters] and [fixed] must be tables")
    for name in (*swept, *fixed):
        if name not in pm.SPECS:
            raise UserError(f"unknown parameter {name!r} (the participant model's: {', '.join(pm.NAMES)})")
    if not swept:
        raise UserError("empty grid: [parameters] names no parameter to sweep")
    if len(swept) > 2:
        raise UserError(f"{len(swept)} parameters swept: at most 2 (the heat map's two axes); hold the others "
                        "in [fixed]")
    both = sorted(set(swept) & set(fixed))
    if both:
        raise UserError(f"inconsistent grid: {both[0]} is both swept and fixed")
    axes = []
    for name, values in swept.items():
        if not isinstance(values, list) or not values:
            raise UserError(f"empty grid: parameters.{name} must be a non-empty list of values, not {values!r}")
        vals = tuple(_number(name, v, "parameters") for v in values)
        if len(set(vals)) != len(vals):
            raise UserError(f"inconsistent grid: parameters.{name} holds a value twice ({values!r})")
        axes.append((name, vals))
    fixed_values = tuple((n, _number(n, v, "fixed")) for n, v in fixed.items())
    for name, vals in axes:  # every value in its range, said with the parameter's name
        for v in vals:
            pm.Population.of(dict(fixed_values) | {name: v})
    return tuple(axes), fixed_values


def parse_grid(data: dict, *, base_dir: Path = Path("."), source: str = "<grid>") -> Grid:
    """A grid from its TOML table (:func:`load_grid` reads the file). ``task_participants`` defaults to
    :data:`TASK_PARTICIPANTS`; fewer (down to 1) are allowed, for tests and tiny grids, at the cost of
    the engine's overhead per task (docs/scaling.md)."""
    unknown = sorted(set(data) - GRID_KEYS)
    if unknown:
        raise UserError(f"unknown key {unknown[0]!r} (a grid has: {', '.join(sorted(GRID_KEYS))})")
    seed = _int(data, "seed", None, 0, 2**31 - 1)
    name = data.get("protocol", "factorial")
    if not isinstance(name, str):
        raise UserError(f"protocol must be a bundled protocol's name or a file, not {name!r}")
    from bibr_tui.study.protocol import bundled_protocol_paths

    protocol = load_protocol(name if name in bundled_protocol_paths() else str(base_dir / name))
    if not set(METHODS) <= set(protocol.conditions):
        raise UserError(f"protocol {protocol.name!r} does not assign participants to {' and '.join(METHODS)} "
                        "(a sweep compares them between participants)")
    maps = tuple(dict.fromkeys(g.map for g in protocol.games if not g.practice))
    axes, fixed = _parameters(data)
    participants = _int(data, "participants", 50, 1, 1_000_000)
    task = _int(data, "task_participants", TASK_PARTICIPANTS, 1, 1_000_000)
    motion = data.get("motion")
    from bibr_tui.world.motion import MOTIONS

    if motion is not None and motion not in MOTIONS:
        raise UserError(f"motion must be one of {', '.join(MOTIONS)}, not {motion!r}")
    grid = Grid(seed, protocol, axes, fixed, _names(data, "maps", list(maps), maps, "map"),
                _names(data, "methods", list(METHODS), METHODS, "method"),
                _int(data, "replications", 1, 1, 10_000), participants, task, motion, source)
    if set(grid.methods) != set(METHODS):
        raise UserError(f"inconsistent grid: methods must hold {' and '.join(METHODS)} (the heat map is "
                        "BIBR - joint)")
    n = math.prod(len(v) for _, v in axes) * len(grid.maps) * len(grid.methods) * grid.replications
    if n > MAX_CELLS:
        raise UserError(f"{n:,} cells: over the {MAX_CELLS:,} a grid may have")
    return grid


# --- one task (runs in a worker process: a pool's or a Dask worker's) -------------------------------------


@dataclass(frozen=True)
class TaskSpec:
    """Everything a worker needs to run a task, picklable (no open files, no clients)."""

    name: str
    protocol: Protocol
    data_dir: str
    seed: int
    first: int
    last: int
    population: pm.Population
    condition: str
    motion: str | None


@dataclass(frozen=True)
class TaskResult:
    name: str
    sessions: tuple[str, ...]
    cpu_s: float
    wall_s: float
    #: where it ran: host name and process id
    worker: str = ""
    #: the report's first-full-round figure over the task's sessions: participants, successes
    participants: int = 0
    successes: int = 0


def run_task(spec: TaskSpec) -> TaskResult:
    """Simulate the task's participants into its cell's data dir (the files of an interrupted attempt
    removed first): the same files wherever it runs."""
    from sklearn.ensemble import RandomForestClassifier  # noqa: F401 (imported before the clock starts)

    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.simulate import session_id_for, simulate_participant

    t0, c0 = time.perf_counter(), time.process_time()  # the simulation's time, not a fresh worker's imports
    store = SessionStore(Path(spec.data_dir))
    store.ensure()
    for n in range(spec.first, spec.last + 1):
        store.path_for(session_id_for(spec.protocol, spec.seed, n)).unlink(missing_ok=True)
    paths = [simulate_participant(spec.protocol, store, spec.seed, n, spec.population, condition=spec.condition,
                                  motion=spec.motion).name for n in range(spec.first, spec.last + 1)]
    import socket

    n, k = task_success([store.sessions_dir / p for p in paths], spec)
    return TaskResult(spec.name, tuple(paths), time.process_time() - c0, time.perf_counter() - t0,
                      f"{socket.gethostname()}:{os.getpid()}", n, k)


def task_success(paths: list[Path], spec: TaskSpec) -> tuple[int, int]:
    """The report's running sums over these session files (one at a time, as the report reads a data dir):
    the participants of the task's map and method, and their first-full-round successes (Fig. 3). Done
    in the worker, so that the summary of a large sweep adds counts instead of reading every session again."""
    from bibr_tui.records.read import read_session
    from bibr_tui.report.build import ReportBuilder

    b = ReportBuilder(include_simulated=True, motion=spec.motion or spec.protocol.settings.motion)
    for p in paths:
        rec, why = read_session(p)
        if rec is None:
            b.add_unreadable(str(p), why or "")
        else:
            b.add(rec, str(p))
    map_name = next(g.map for g in spec.protocol.games if not g.practice)
    sums = b.factorial.get(map_name, {}).get(spec.condition)
    return (sums.subjects, sums.first) if sums else (0, 0)


# --- the out dir -----------------------------------------------------------------------------------------


class OutDir:
    """A sweep's out dir: its manifest, a data dir per cell, a marker per finished task."""

    def __init__(self, root: Path, grid: Grid):
        self.root, self.grid = root, grid

    def cell_dir(self, cell: Cell) -> Path:
        return self.root / "cells" / cell.name

    def marker(self, task: Task) -> Path:
        return self.root / "done" / f"{task.name}.json"

    def spec(self, task: Task) -> TaskSpec:
        g, c = self.grid, task.cell
        return TaskSpec(task.name, g.map_protocol(c.map), str(self.cell_dir(c).resolve()), c.seed(g.seed),
                        task.first, task.last, g.population(c), c.method, g.motion)

    def prepare(self, force: bool) -> None:
        """Create the out dir, or resume the same sweep in it; another sweep's out dir is refused without
        ``force`` (then its products are removed), a non-empty dir that holds no sweep always."""
        manifest = {"format": SWEEP_FORMAT, "grid": self.grid.to_json()}
        path = self.root / MANIFEST
        if self.root.exists() and not self.root.is_dir():
            raise UserError(f"--out {self.root} is not a folder")
        if self.root.is_dir() and any(self.root.iterdir()):
            if not path.is_file():
                raise UserError(f"--out {self.root} is not empty and holds no sweep ({MANIFEST}): give an empty "
                                "or a new folder")
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise UserError(f"{path}: not a sweep's manifest ({exc})") from None
            if old == manifest:
                return  # the same sweep: resumed
            if not force:
                raise UserError(f"--out {self.root} holds another sweep's results (its grid differs): give "
                                "another folder, or --force to replace them")
            self.remove_products()
        self.root.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")

    def remove_products(self) -> None:
        for name in PRODUCTS:
            p = self.root / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.exists() or p.is_symlink():
                p.unlink()

    def is_done(self, task: Task) -> bool:
        return self.marker(task).is_file()

    def mark_done(self, task: Task, result: TaskResult) -> None:
        self.marker(task).parent.mkdir(exist_ok=True)
        write_atomic(self.marker(task), json.dumps({"task": result.name, "sessions": list(result.sessions),
                                                    "cpu_s": round(result.cpu_s, 3),
                                                    "wall_s": round(result.wall_s, 3),
                                                    "worker": result.worker,
                                                    "participants": result.participants,
                                                    "successes": result.successes}) + "\n")

    def success(self, cell: Cell) -> tuple[int, int]:
        """The cell's participants and first-full-round successes, added up from its tasks' markers."""
        n = k = 0
        for task in self.grid.tasks_of(cell):
            d = json.loads(self.marker(task).read_text())
            n, k = n + d["participants"], k + d["successes"]
        return n, k

    def cpu_seconds(self) -> tuple[float, int]:
        """The CPU time the finished tasks recorded, and their participants."""
        cpu, n = 0.0, 0
        for p in sorted((self.root / "done").glob("*.json")):
            d = json.loads(p.read_text())
            cpu += d["cpu_s"]
            n += len(d["sessions"])
        return cpu, n


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
