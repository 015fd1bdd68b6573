"""The sessions of a data dir at a glance (``bibr-tui sessions``), so a researcher finds the one to resume.

One row per session file: participant, protocol, condition, where it stands (``game 2/3, round 4,
demo 3``, ``survey``, ``finished``), when it was last saved (the file's modification time: it is
rewritten at every save), whether a bibr-tui has it open right now (its lock is held by a live
process: ``sessions/.<id>.lock``, with ``.<id>.owner`` naming pid and host), and whether it is
simulated. Files are read with :func:`bibr_tui.records.read.iter_session_sources`; one that cannot be
used is returned with the reason (the command names it on stderr) and never touched. Nothing here
writes into the data dir: the lock is only probed, and only when its file exists.

Every text from a file is shown through :func:`bibr_tui.safe_io.terminal_safe`.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from bibr_tui.records.read import iter_session_sources, sessions_folder
from bibr_tui.records.store import read_owner
from bibr_tui.safe_io import terminal_safe

CSV_FIELDS = ("session_id", "participant_id", "protocol", "condition", "stage", "game", "games", "round", "demo",
              "finished", "last_save", "open_elsewhere", "owner", "simulated", "path")


@dataclass(frozen=True)
class SessionRow:
    session_id: str
    participant_id: str
    protocol: str
    condition: str
    stage: str
    #: the game played (1-based; None before the first), of ``games`` (None when the protocol is unknown)
    game: int | None
    games: int | None
    round: int | None
    demo: int | None
    finished: bool
    #: the file's last write, UTC ISO 8601
    last_save: str
    #: a bibr-tui holds its lock (None: could not be told, e.g. a read-only folder)
    open_elsewhere: bool | None
    owner: str | None
    simulated: bool
    path: str

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Where:
    stage: str
    game: int | None = None
    round: int | None = None
    demo: int | None = None


def _plan_of(rec: dict[str, Any], cache: dict[str, Any]) -> list | None:
    """The session's plan of games if its protocol is a bundled one (or ``play``, one game); a protocol
    file named in a record is not opened (the record may be hostile)."""
    from bibr_tui.study.protocol import bundled_protocol_paths, load_protocol

    name = str(rec.get("protocol"))
    if name == "play":
        return [None]
    if rec.get("protocol_source", "bundled") != "bundled" or name not in bundled_protocol_paths():
        return None
    if name not in cache:
        try:
            cache[name] = load_protocol(name)
        except Exception:  # noqa: BLE001 - a broken bundled protocol: the row says less, the list goes on
            cache[name] = None
    protocol = cache[name]
    try:
        return protocol.plan(int(rec["seed"]), str(rec["condition"])) if protocol else None
    except (ValueError, TypeError, KeyError):
        return None


def where(rec: dict[str, Any], plan: list | None) -> Where:
    """Where a session stands (a record as :func:`~bibr_tui.records.read.read_session` checked it)."""
    if rec.get("finished_at"):
        return Where("finished")
    games = rec["games"]
    total = len(plan) if plan is not None else None
    if rec.get("survey"):
        return Where("survey answered")
    if not games:
        return Where("instructions")
    k = len(games)
    of = f"{k}/{total}" if total else f"{k}"
    g = games[-1]
    if g["status"] != "in_progress":
        return Where("survey" if total is not None and k >= total else f"after game {of}", game=k)
    spec = plan[k - 1] if plan is not None and k <= len(plan) else None
    per_round = getattr(getattr(spec, "settings", None), "demos_per_round", None) \
        or rec.get("settings", {}).get("demos_per_round")
    rounds = g["rounds"]
    if not rounds:
        return Where(f"game {of}, round 1, demo 1", k, 1, 1)
    r = rounds[-1]
    if r.get("rollout"):
        return Where(f"game {of}, round {len(rounds) + 1}, demo 1", k, len(rounds) + 1, 1)
    done = sum(1 for d in r["demonstrations"] if d.get("status") == "complete")
    if isinstance(per_round, int) and done >= per_round:
        return Where(f"game {of}, round {len(rounds)}, learning", k, len(rounds))
    return Where(f"game {of}, round {len(rounds)}, demo {done + 1}", k, len(rounds), done + 1)


def lock_holder(sessions_dir: Path, session_id: str) -> tuple[bool | None, str | None]:
    """Whether a live process holds the session's lock, and who (from its owner file). Probes the lock
    without creating it (no lock file: nobody has the session open)."""
    from filelock import FileLock, Timeout

    lock_path = Path(sessions_dir) / f".{session_id}.lock"
    if not lock_path.is_file():
        return False, None
    lock = FileLock(str(lock_path), timeout=0, preserve_lock_file=True, mode=0o600)
    try:
        lock.acquire()
    except Timeout:
        return True, _owner(Path(sessions_dir) / f".{session_id}.owner")
    except OSError:
        return None, None
    lock.release(force=True)
    return False, None


def _owner(path: Path) -> str | None:
    o = read_owner(path)
    if o is None:
        return None
    since = o.get("since")
    since = since[:16].replace("T", " ") if isinstance(since, str) else since  # (UTC, to the minute)
    return f"pid {o.get('pid')} on {o.get('host')} since {since}"


def _utc(ts: float) -> str:
    return datetime.fromtimestamp(ts, timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def list_sessions(data_dir: Path) -> tuple[list[SessionRow], list[tuple[str, str]]]:
    """Every session of the data dir, oldest save first (then by id), and the files skipped with why."""
    rows: list[tuple[float, SessionRow]] = []
    skipped: list[tuple[str, str]] = []
    cache: dict[str, Any] = {}
    for src in iter_session_sources([Path(data_dir)]):
        if src.record is None:
            skipped.append(src.skipped)
            continue
        try:
            rows.append(_row(src, sessions_folder(data_dir), cache))
        except (OSError, TypeError, KeyError, AttributeError, IndexError, ValueError) as exc:
            skipped.append((str(src.path), f"malformed: {exc!r}"))
    rows.sort(key=lambda t: (t[0], t[1].session_id))
    return [r for _, r in rows], skipped


def _row(src, folder: Path, cache: dict[str, Any]) -> tuple[float, SessionRow]:
    rec = src.record
    mtime = os.stat(src.path).st_mtime
    plan = _plan_of(rec, cache)
    at = where(rec, plan)
    held, owner = lock_holder(folder, src.session_id)
    return mtime, SessionRow(
        session_id=src.session_id, participant_id=str(rec["participant_id"]), protocol=str(rec["protocol"]),
        condition=str(rec["condition"]), stage=at.stage, game=at.game, games=len(plan) if plan is not None else None,
        round=at.round, demo=at.demo, finished=bool(rec["finished_at"]), last_save=_utc(mtime),
        open_elsewhere=held, owner=owner, simulated=bool(rec["simulated"]), path=str(src.path))


def format_text(rows: list[SessionRow], data_dir: Path) -> str:
    """Two lines per session (80 columns for the usual ids): last save, participant, protocol, condition,
    stage; then the session id (and whether it is simulated); a third line when it is open elsewhere (or
    that cannot be told). Then a summary."""
    safe = terminal_safe
    head = ("last save (UTC)", "participant", "protocol", "condition", "stage")
    cells = [(r.last_save[:16].replace("T", " "), safe(r.participant_id), safe(r.protocol), safe(r.condition),
              safe(r.stage)) for r in rows]
    widths = [max(len(c[k]) for c in [head, *cells]) for k in range(4)]
    lines = [f"Sessions in {safe(sessions_folder(data_dir))}, the latest save last:", ""] if rows else []
    if rows:
        lines.append("  ".join(head[k].ljust(widths[k]) for k in range(4)) + "  " + head[4])
    for r, c in zip(rows, cells):
        lines.append("  ".join(c[k].ljust(widths[k]) for k in range(4)) + "  " + c[4])
        indent = " " * (widths[0] + 2)
        lines.append(indent + safe(r.session_id) + ("  (simulated)" if r.simulated else ""))
        if r.open_elsewhere or r.open_elsewhere is None:
            lines.append(indent + "open elsewhere: " + (safe(r.owner or "yes") if r.open_elsewhere else "cannot tell"))
    lines += ["", summary(rows, data_dir)] if rows else [summary(rows, data_dir)]
    return "\n".join(lines) + "\n"


def summary(rows: list[SessionRow], data_dir: Path) -> str:
    if not rows:
        return f"no sessions in {terminal_safe(sessions_folder(data_dir))}"
    unfinished = [r for r in rows if not r.finished]
    busy = sum(1 for r in unfinished if r.open_elsewhere)
    text = (f"{len(rows)} session{'s' if len(rows) != 1 else ''}: {len(rows) - len(unfinished)} finished, "
            f"{len(unfinished)} unfinished" + (f" ({busy} open elsewhere)" if busy else "") + ".")
    if any(r.protocol != "play" for r in unfinished):
        text += f"\nResume one with: bibr-tui study --resume SESSION_ID --data-dir {terminal_safe(data_dir)}"
    return text


def format_csv(rows: list[SessionRow]) -> str:
    out = io.StringIO()
    w = csv.DictWriter(out, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: terminal_safe(v) if isinstance(v, str) else v for k, v in r.to_json().items()})
    return out.getvalue()


def format_json(rows: list[SessionRow], skipped: list[tuple[str, str]], data_dir: Path) -> str:
    """``{data_dir, sessions: [...], skipped: [{path, reason}]}``; ASCII (every control character escaped)."""
    return json.dumps({"data_dir": str(data_dir), "sessions": [r.to_json() for r in rows],
                       "skipped": [{"path": p, "reason": why} for p, why in skipped]}, indent=2, ensure_ascii=True)
