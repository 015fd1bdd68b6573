"""GridWorld maps: the plain-text format, its validation, and the bundled maps.

One character is one cell, the distance an agent moves in one tick (paper §V-A:
agents move at constant speed; here one cell per tick). The format is
documented in ``maps/README.md``::

    name: symmetric
    description: Two rooms joined by a one-cell doorway.

    #########
    #A..#..b#
    #...+...#      <- not valid: '+' is an unknown character
    #a..#..B#
    #########

Agent 0 is the left agent (keys WASD, drawn blue), agent 1 the right agent
(arrow keys, drawn yellow), as in the paper's Fig. 2.

This module imports nothing heavy: ``bibr-tui maps`` must stay fast.
"""

from __future__ import annotations

import hashlib
import re
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

Cell = tuple[int, int]

WALL = "#"
FLOOR = "."
START_CHARS = {"A": 0, "B": 1}
GOAL_CHARS = {"a": 0, "b": 1}
GRID_CHARS = {WALL, FLOOR, *START_CHARS, *GOAL_CHARS}

HEADER_KEYS = ("name", "description")
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_-]{0,39}$")

MIN_SIDE = 3
MAX_ROWS = 32
MAX_COLS = 64
MAX_FILE_BYTES = 64 * 1024

AGENT_NAMES = ("agent 0 (left)", "agent 1 (right)")


@dataclass(frozen=True)
class MapProblem:
    """One problem in a map file, reported as ``PATH:LINE:COL: message``."""

    path: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}: {self.message}"


class MapError(ValueError):
    """A map file that is not valid; carries every problem found."""

    def __init__(self, problems: list[MapProblem]):
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


@dataclass(frozen=True)
class GridMap:
    """A validated map. Rows and columns count from 0 at the top-left of the grid."""

    name: str
    description: str
    rows: tuple[str, ...]
    starts: tuple[Cell, Cell]
    goals: tuple[Cell, Cell]
    sha256: str
    source: str
    free: frozenset[Cell] = field(repr=False)
    #: Line of the map file on which grid row 0 stands (for error messages).
    first_grid_line: int = 1

    @property
    def height(self) -> int:
        return len(self.rows)

    @property
    def width(self) -> int:
        return len(self.rows[0])

    def is_free(self, cell: Cell) -> bool:
        return cell in self.free

    @property
    def free_cells(self) -> list[Cell]:
        """Every non-wall cell, in row-major order."""
        return sorted(self.free)

    def distances_to(self, goal: Cell, blocked: frozenset[Cell] = frozenset()) -> dict[Cell, int]:
        """Grid distance (4-neighbour moves) from every reachable cell to ``goal`` (cached; do not mutate)."""
        cache = self.__dict__.setdefault("_distance_cache", {})
        key = (goal, blocked)
        hit = cache.get(key)
        if hit is None:
            hit = cache[key] = _bfs(self.free - blocked, goal)
        return hit


def _bfs(free: frozenset[Cell], source: Cell) -> dict[Cell, int]:
    dist = {source: 0}
    queue = deque([source])
    while queue:
        r, c = queue.popleft()
        d = dist[(r, c)] + 1
        for nxt in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if nxt in free and nxt not in dist:
                dist[nxt] = d
                queue.append(nxt)
    return dist


def _decode(data: bytes, path: str) -> tuple[str | None, list[MapProblem]]:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        col = exc.start - (before.rfind(b"\n") + 1) + 1
        return None, [MapProblem(path, line, col, f"not UTF-8 (byte 0x{data[exc.start]:02x})")]
    if text.startswith("\ufeff"):
        text = text[1:]
    return text, []


def parse_map(data: bytes | str, path: str = "<map>") -> GridMap:
    """Parse and validate a map; raise :class:`MapError` with every problem found."""
    problems: list[MapProblem] = []

    def problem(line: int, col: int, message: str) -> None:
        problems.append(MapProblem(path, line, col, message))

    if isinstance(data, bytes):
        if len(data) > MAX_FILE_BYTES:
            raise MapError([MapProblem(path, 1, 1, f"file is {len(data)} bytes; a map is at most {MAX_FILE_BYTES}")])
        text, problems = _decode(data, path)
        if text is None:
            raise MapError(problems)
    else:
        text = data
    lines = text.replace("\r\n", "\n").split("\n")
    while lines and lines[-1].strip() == "":
        lines.pop()
    if not lines:
        raise MapError([MapProblem(path, 1, 1, "empty file")])

    # Header: `key: value` lines, then one blank line, then the grid.
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "":
        line = lines[i]
        key, sep, value = line.partition(":")
        if not sep or key.strip() != key or not key:
            break
        if key not in HEADER_KEYS:
            problem(i + 1, 1, f"unknown header key {key!r} (known: {', '.join(HEADER_KEYS)})")
        elif key in header:
            problem(i + 1, 1, f"duplicate header key {key!r}")
        else:
            header[key] = value.strip()
        i += 1
    if not header and not problems:
        problem(1, 1, "missing header: the file must start with 'name: NAME', then a blank line, then the grid")
        raise MapError(problems)
    if "name" not in header:
        problem(1, 1, "missing header key 'name'")
    elif not NAME_RE.match(header["name"]):
        problem(1, 1, f"map name {header['name']!r} must be 1-40 of a-z 0-9 _ - (starting with a letter or digit)")
    if i < len(lines) and lines[i].strip() != "":
        problem(i + 1, 1, "expected a blank line between the header and the grid")
        raise MapError(problems)
    while i < len(lines) and lines[i].strip() == "":
        i += 1
    first = i
    grid_lines = lines[first:]
    if not grid_lines:
        problem(len(lines) + 1, 1, "no grid after the header")
        raise MapError(problems)

    width = len(grid_lines[0])
    starts: dict[int, list[Cell]] = {0: [], 1: []}
    goals: dict[int, list[Cell]] = {0: [], 1: []}
    free: set[Cell] = set()
    for r, row in enumerate(grid_lines):
        ln = first + r + 1
        if row.strip() == "":
            problem(ln, 1, "blank line inside the grid")
            continue
        if len(row) != width:
            problem(ln, min(len(row), width) + 1, f"ragged row: {len(row)} cells, the first row has {width}")
        for c, ch in enumerate(row):
            if ch not in GRID_CHARS:
                shown = repr(ch) if ch.isprintable() and ch != " " else f"U+{ord(ch):04X}"
                problem(ln, c + 1, f"unknown character {shown} (use # . A B a b)")
                continue
            if ch != WALL:
                free.add((r, c))
            if ch in START_CHARS:
                starts[START_CHARS[ch]].append((r, c))
            elif ch in GOAL_CHARS:
                goals[GOAL_CHARS[ch]].append((r, c))
    height = len(grid_lines)
    if not (MIN_SIDE <= height <= MAX_ROWS) or not (MIN_SIDE <= width <= MAX_COLS):
        problem(first + 1, 1, f"grid is {height} rows x {width} columns; allowed {MIN_SIDE}-{MAX_ROWS} rows and {MIN_SIDE}-{MAX_COLS} columns")

    def at(cell: Cell) -> tuple[int, int]:
        return first + cell[0] + 1, cell[1] + 1

    for agent in (0, 1):
        start_ch = "AB"[agent]
        goal_ch = "ab"[agent]
        for kind, ch, cells in (("start", start_ch, starts[agent]), ("goal", goal_ch, goals[agent])):
            if not cells:
                problem(first + 1, 1, f"missing {kind} '{ch}' of {AGENT_NAMES[agent]}")
            for extra in cells[1:]:
                problem(*at(extra), f"duplicate {kind} '{ch}' of {AGENT_NAMES[agent]} (first at {at(cells[0])[0]}:{at(cells[0])[1]})")
    if problems:
        raise MapError(problems)

    start = (starts[0][0], starts[1][0])
    goal = (goals[0][0], goals[1][0])
    frozen = frozenset(free)
    for agent in (0, 1):
        other = 1 - agent
        name = AGENT_NAMES[agent]
        reach = _bfs(frozen, start[agent])
        if goal[agent] not in reach:
            problem(*at(goal[agent]), f"goal '{'ab'[agent]}' of {name} is unreachable from its start")
            continue
        # BIBR's round 1 holds the other agent at its start (paper Alg. 1, θ0), and
        # a done agent stays on its goal: the task must stay solvable with either parked.
        for parked, what in ((start[other], "start"), (goal[other], "goal")):
            if parked == start[agent]:
                continue
            if goal[agent] not in _bfs(frozen - {parked}, start[agent]):
                problem(*at(goal[agent]), f"goal '{'ab'[agent]}' of {name} is unreachable while {AGENT_NAMES[other]} stands on its {what}")
    if problems:
        raise MapError(problems)

    return GridMap(
        name=header["name"],
        description=header.get("description", ""),
        rows=tuple(grid_lines),
        starts=start,
        goals=goal,
        sha256=layout_sha256(grid_lines),
        source=path,
        free=frozen,
        first_grid_line=first + 1,
    )


def layout_sha256(rows: list[str] | tuple[str, ...]) -> str:
    """SHA-256 of the grid alone (rows joined by newlines, one after the last):
    the same layout under another name or description has the same hash."""
    return hashlib.sha256(("\n".join(rows) + "\n").encode("utf-8")).hexdigest()


def check_file(path: Path) -> list[MapProblem]:
    """Every problem of the map file at ``path`` (empty list: valid)."""
    shown = str(path)
    try:
        if path.is_dir():
            return [MapProblem(shown, 1, 1, "is a directory, not a map file")]
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            return [MapProblem(shown, 1, 1, f"file is {size} bytes; a map is at most {MAX_FILE_BYTES}")]
        data = path.read_bytes()
    except OSError as exc:
        return [MapProblem(shown, 1, 1, f"cannot read: {exc.strerror or exc}")]
    try:
        parse_map(data, shown)
    except MapError as exc:
        return exc.problems
    return []


def load_map(path: Path) -> GridMap:
    problems = check_file(path)
    if problems:
        raise MapError(problems)
    return parse_map(path.read_bytes(), str(path))


def bundled_maps_dir() -> Path:
    """The folder of bundled maps: inside the installed package, or the repo's ``maps/``."""
    here = Path(__file__).resolve().parent.parent
    inside = here / "maps"
    if inside.is_dir():
        return inside
    return here.parent / "maps"


def bundled_map_paths() -> dict[str, Path]:
    return {p.stem: p for p in sorted(bundled_maps_dir().glob("*.txt"))}


def resolve_map(name_or_path: str) -> GridMap:
    """A bundled map by name, or a map file by path. Raise MapError or FileNotFoundError."""
    bundled = bundled_map_paths()
    if name_or_path in bundled:
        return load_map(bundled[name_or_path])
    path = Path(name_or_path)
    if path.exists():
        return load_map(path)
    known = ", ".join(bundled) or "none"
    raise FileNotFoundError(f"no bundled map or file named {name_or_path!r} (bundled: {known})")
