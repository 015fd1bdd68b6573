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
(arrow keys, drawn yellow), as in the paper's Fig. 2. A map may add a third and a
fourth block (``C``/``c``, ``D``/``d``: agents 2 and 3; issue 26, docs/multilateral.md):
every map has 2 to 4 blocks, lettered from ``A`` without gaps.

This module imports nothing heavy: ``bibr-tui maps`` must stay fast.
"""

from __future__ import annotations

import hashlib
import re
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from bibr_tui.errors import MapError, MapNotFound, NotRegularFile, TooLarge
from bibr_tui.safe_io import read_regular

Cell = tuple[int, int]

WALL = "#"
FLOOR = "."
#: the most blocks a map holds, and the fewest
MAX_BLOCKS = 4
MIN_BLOCKS = 2
START_CHARS = {"A": 0, "B": 1, "C": 2, "D": 3}
GOAL_CHARS = {"a": 0, "b": 1, "c": 2, "d": 3}
GRID_CHARS = {WALL, FLOOR, *START_CHARS, *GOAL_CHARS}
#: the letters a fifth block and beyond would take: named as such, not as unknown characters
BEYOND_CHARS = frozenset("EFGHIJKLMNOPQRSTUVWXYZefghijklmnopqrstuvwxyz")

HEADER_KEYS = ("name", "description")
NAME_RE = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")  # fullmatch: "$" lets a trailing newline through

MIN_SIDE = 3
MAX_ROWS = 32
MAX_COLS = 64
MAX_FILE_BYTES = 64 * 1024

AGENT_NAMES = ("agent 0 (left)", "agent 1 (right)", "agent 2 (C)", "agent 3 (D)")


@dataclass(frozen=True)
class MapProblem:
    """One problem in a map file, reported as ``PATH:LINE:COL: message``."""

    path: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}: {self.message}"


@dataclass(frozen=True)
class GridMap:
    """A validated map. Rows and columns count from 0 at the top-left of the grid."""

    name: str
    description: str
    rows: tuple[str, ...]
    #: one per block, in block order (2-4 blocks)
    starts: tuple[Cell, ...]
    goals: tuple[Cell, ...]
    sha256: str
    source: str
    free: frozenset[Cell] = field(repr=False)

    @property
    def n_blocks(self) -> int:
        return len(self.starts)

    @property
    def height(self) -> int:
        return len(self.rows)

    @property
    def width(self) -> int:
        return len(self.rows[0])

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


class _Problems(list):
    """The problems found so far in one map file (``PATH:LINE:COL: message`` each)."""

    def __init__(self, path: str):
        super().__init__()
        self.path = path

    def add(self, line: int, col: int, message: str) -> None:
        self.append(MapProblem(self.path, line, col, message))

    def stop(self) -> MapError:
        """The error to raise now: every problem so far."""
        return MapError(list(self))

    def check(self) -> None:
        if self:
            raise self.stop()


def parse_map(data: bytes | str, path: str = "<map>") -> GridMap:
    """Parse and validate a map; raise :class:`MapError` with every problem found.

    The steps: the file's lines, the header, the grid's cells, one start and one goal per agent (2-4
    agents, lettered from A), and every goal reachable (also with the other agents parked); each step
    reports every problem it finds, and the file stops at the first step that found any it cannot get
    past."""
    problems = _Problems(path)
    lines = _lines(data, path)
    header, first = _header(lines, problems)
    grid_lines = lines[first:]
    starts, goals, free = _scan_grid(grid_lines, first, problems)
    n = _check_starts_and_goals(starts, goals, first, problems)
    problems.check()
    start = tuple(starts[i][0] for i in range(n))
    goal = tuple(goals[i][0] for i in range(n))
    frozen = frozenset(free)
    _check_reachable(frozen, start, goal, first, problems)
    problems.check()
    return GridMap(
        name=header["name"],
        description=header.get("description", ""),
        rows=tuple(grid_lines),
        starts=start,
        goals=goal,
        sha256=layout_sha256(grid_lines),
        source=path,
        free=frozen,
    )


def _lines(data: bytes | str, path: str) -> list[str]:
    """The file's lines (bytes: at most MAX_FILE_BYTES of UTF-8), trailing blank lines dropped."""
    if isinstance(data, bytes):
        if len(data) > MAX_FILE_BYTES:
            raise MapError([MapProblem(path, 1, 1, f"file is {len(data)} bytes; a map is at most {MAX_FILE_BYTES}")])
        text, decode_problems = _decode(data, path)
        if text is None:
            raise MapError(decode_problems)
    else:
        text = data
    lines = text.replace("\r\n", "\n").split("\n")
    while lines and lines[-1].strip() == "":
        lines.pop()
    if not lines:
        raise MapError([MapProblem(path, 1, 1, "empty file")])
    return lines


def _header(lines: list[str], problems: _Problems) -> tuple[dict[str, str], int]:
    """The header (``key: value`` lines, then a blank line) and the index of the grid's first line."""
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "":
        key, sep, value = lines[i].partition(":")
        if not sep or key.strip() != key or not key:
            break
        if key not in HEADER_KEYS:
            problems.add(i + 1, 1, f"unknown header key {key!r} (known: {', '.join(HEADER_KEYS)})")
        elif key in header:
            problems.add(i + 1, 1, f"duplicate header key {key!r}")
        else:
            header[key] = value.strip()
        i += 1
    if not header and not problems:
        problems.add(1, 1, "missing header: the file must start with 'name: NAME', then a blank line, then the grid")
        raise problems.stop()
    if "name" not in header:
        problems.add(1, 1, "missing header key 'name'")
    elif not NAME_RE.fullmatch(header["name"]):
        problems.add(1, 1, f"map name {header['name']!r} must be 1-40 of a-z 0-9 _ - (starting with a letter or "
                           "digit)")
    if i < len(lines) and lines[i].strip() != "":
        problems.add(i + 1, 1, "expected a blank line between the header and the grid")
        raise problems.stop()
    while i < len(lines) and lines[i].strip() == "":
        i += 1
    if i == len(lines):
        problems.add(len(lines) + 1, 1, "no grid after the header")
        raise problems.stop()
    return header, i


def _scan_grid(grid_lines: list[str], first: int, problems: _Problems
               ) -> tuple[dict[int, list[Cell]], dict[int, list[Cell]], set[Cell]]:
    """Every start, goal and free cell of the grid (``first``: its first line's index in the file)."""
    width = len(grid_lines[0])
    starts: dict[int, list[Cell]] = {i: [] for i in range(MAX_BLOCKS)}
    goals: dict[int, list[Cell]] = {i: [] for i in range(MAX_BLOCKS)}
    free: set[Cell] = set()
    beyond: dict[str, tuple[int, int]] = {}  # a fifth block's letters and beyond, each at its first place
    for r, row in enumerate(grid_lines):
        ln = first + r + 1
        if row.strip() == "":
            problems.add(ln, 1, "blank line inside the grid")
            continue
        if len(row) != width:
            problems.add(ln, min(len(row), width) + 1, f"ragged row: {len(row)} cells, the first row has {width}")
        for c, ch in enumerate(row):
            if ch in BEYOND_CHARS:
                beyond.setdefault(ch, (ln, c + 1))
                continue
            if ch not in GRID_CHARS:
                shown = repr(ch) if ch.isprintable() and ch != " " else f"U+{ord(ch):04X}"
                problems.add(ln, c + 1, f"unknown character {shown} (use # . A B a b, and C c D d)")
                continue
            if ch != WALL:
                free.add((r, c))
            if ch in START_CHARS:
                starts[START_CHARS[ch]].append((r, c))
            elif ch in GOAL_CHARS:
                goals[GOAL_CHARS[ch]].append((r, c))
    if beyond:  # one problem, at the first such letter
        letters = " ".join(repr(ch) for ch in beyond)
        problems.add(*next(iter(beyond.values())), f"block letter{'s' * (len(beyond) > 1)} {letters}: a map has at "
                                                   f"most {MAX_BLOCKS} blocks (A-D, a-d)")
    height = len(grid_lines)
    if not (MIN_SIDE <= height <= MAX_ROWS) or not (MIN_SIDE <= width <= MAX_COLS):
        problems.add(first + 1, 1, f"grid is {height} rows x {width} columns; allowed {MIN_SIDE}-{MAX_ROWS} rows "
                                   f"and {MIN_SIDE}-{MAX_COLS} columns")
    return starts, goals, free


def _at(first: int, cell: Cell) -> tuple[int, int]:
    """A grid cell's (line, column) in the file."""
    return first + cell[0] + 1, cell[1] + 1


def _check_starts_and_goals(starts: dict[int, list[Cell]], goals: dict[int, list[Cell]], first: int,
                            problems: _Problems) -> int:
    """Exactly one start and one goal per agent: agents 0 and 1 always, 2 and 3 when their letters
    appear, lettered from A without gaps. The number of agents."""
    present = [k for k in range(MAX_BLOCKS) if starts[k] or goals[k]]
    n = max(MIN_BLOCKS, present[-1] + 1 if present else 0)
    for agent in range(n):
        start_ch = "ABCD"[agent]
        goal_ch = "abcd"[agent]
        if agent >= MIN_BLOCKS and agent not in present:  # a gap: D without C
            later = next(k for k in present if k > agent)
            line, col = _at(first, (starts[later] or goals[later])[0])
            problems.add(line, col, f"{AGENT_NAMES[later]} without {AGENT_NAMES[agent]}: blocks are lettered "
                                    "from A without gaps")
            continue
        for kind, ch, cells in (("start", start_ch, starts[agent]), ("goal", goal_ch, goals[agent])):
            if not cells:
                where = (first + 1, 1)
                if agent >= MIN_BLOCKS:  # at the letter of this block's other half
                    where = _at(first, (starts[agent] or goals[agent])[0])
                problems.add(*where, f"missing {kind} '{ch}' of {AGENT_NAMES[agent]}")
            for extra in cells[1:]:
                line, col = _at(first, cells[0])
                problems.add(*_at(first, extra), f"duplicate {kind} '{ch}' of {AGENT_NAMES[agent]} (first at "
                                                 f"{line}:{col})")
    return n


def _check_reachable(free: frozenset[Cell], start: tuple[Cell, ...], goal: tuple[Cell, ...], first: int,
                     problems: _Problems) -> None:
    """Each goal reachable from its start, also while another agent stands on its start or its goal
    (each other agent alone), and, with 3 or 4 agents, while all the others stand on their starts or
    all on their goals."""
    n = len(start)
    for agent in range(n):
        name = AGENT_NAMES[agent]
        letter = "abcd"[agent]
        if goal[agent] not in _bfs(free, start[agent]):
            problems.add(*_at(first, goal[agent]), f"goal '{letter}' of {name} is unreachable from its start")
            continue
        # BIBR's round 1 holds the other agent at its start (paper Alg. 1, θ0), and
        # a done agent stays on its goal: the task must stay solvable with either parked.
        others = [k for k in range(n) if k != agent]
        for other in others:
            for parked, what in ((start[other], "start"), (goal[other], "goal")):
                if parked == start[agent]:
                    continue
                if goal[agent] not in _bfs(free - {parked}, start[agent]):
                    problems.add(*_at(first, goal[agent]), f"goal '{letter}' of {name} is unreachable while "
                                                           f"{AGENT_NAMES[other]} stands on its {what}")
        if n > MIN_BLOCKS:
            for places, what in ((start, "starts"), (goal, "goals")):
                parked_all = frozenset(places[k] for k in others) - {start[agent]}
                if goal[agent] not in _bfs(free - parked_all, start[agent]):
                    problems.add(*_at(first, goal[agent]), f"goal '{letter}' of {name} is unreachable while "
                                                           f"all the other agents stand on their {what}")


def layout_sha256(rows: list[str] | tuple[str, ...]) -> str:
    """SHA-256 of the grid alone (rows joined by newlines, one after the last):
    the same layout under another name or description has the same hash."""
    return hashlib.sha256(("\n".join(rows) + "\n").encode("utf-8")).hexdigest()


def read_map_file(path: Path) -> bytes:
    """The bytes of a map file: a regular file of at most :data:`MAX_FILE_BYTES`, read once and never
    waited on (:func:`bibr_tui.safe_io.read_regular`: ``/dev/zero`` or a FIFO is refused at once, it
    is not read until memory runs out or a writer comes). :class:`MapError` otherwise, at 1:1."""
    shown = str(path)
    try:
        return read_regular(path, MAX_FILE_BYTES)
    except TooLarge as exc:
        message = f"file is {exc.size} bytes; a map is at most {MAX_FILE_BYTES}"
    except IsADirectoryError:
        message = "is a directory, not a map file"
    except NotRegularFile as exc:
        message = "is a directory, not a map file" if path.is_dir() else f"is {exc}"
    except OSError as exc:
        message = f"cannot read: {exc.strerror or exc}"
    raise MapError([MapProblem(shown, 1, 1, message)])


def check_file(path: Path) -> list[MapProblem]:
    """Every problem of the map file at ``path`` (empty list: valid)."""
    try:
        parse_map(read_map_file(path), str(path))
    except MapError as exc:
        return exc.problems
    return []


def load_map(path: Path) -> GridMap:
    """The map file at ``path``, read once (:func:`read_map_file`); :class:`MapError` with every problem."""
    return parse_map(read_map_file(path), str(path))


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
    raise MapNotFound(f"no bundled map or file named {name_or_path!r} (bundled: {known})")
