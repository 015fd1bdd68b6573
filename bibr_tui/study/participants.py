"""One participant, one condition: the sessions a participant id already has in a data dir.

In a between-subjects design (a protocol that draws or balances the condition per participant, such
as ``factorial``) a person who starts again — a reloaded browser page, a second tab, the same id typed
at the terminal — must not get a new seed and a new draw: they would see both methods. So a
participant id that already has a session in the data dir cannot start another one; the app offers to
resume the unfinished one (the same condition and seed: it continues that file), or says the id has
finished. A researcher can override it (``bibr-tui study --allow-repeat``); the new session then
records the sessions it repeats (``settings.repeat_of``) and keeps the condition of the earlier one.

The same rule holds for a within-subjects protocol (``pilot``, condition ``within``): a second session
would draw the games' order anew and count the person twice in Table I, and re-entry after a reload —
the common case — wants the resume anyway. ``bibr-tui play`` is not a study: its sessions neither are
guarded nor count. Simulated participants (``bibr-tui simulate``) get ids unique to their run, whose
own check refuses a second run of the same seed; the rule does not apply to them.

Which files: the session files of ``<data dir>/sessions/`` whose name begins with ``<participant>_``
(a session id is ``<participant>_<time>_<hex>``), read with :func:`bibr_tui.records.read.read_session`
and kept when the record's ``participant_id`` is the participant's and its protocol is not ``play``.
Letter case does not make another participant: ``P1`` has the sessions of ``p1`` (an id typed again
with the shift key is the same person).
A file of that participant's exact session-id form that cannot be read counts too (it may be theirs);
it is named, so a person can look at it. A file renamed to a name not beginning with the id is not seen
(a resume refuses it anyway: its name is not its session id).

Atomic: the check and the creation of the new session file happen under the participant's *claim*,
``sessions/.<participant>.claim`` (filelock, 0600, an OS lock gone with its process), taken by
:func:`claim` before the check and let go once the new session's first save has written its file
(:meth:`bibr_tui.study.run.StudyRun.save`), so two processes starting the same id at once (two browser
tabs) cannot both pass the check.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from bibr_tui.errors import ParticipantBusy, ParticipantHasSession
from bibr_tui.records.store import PARTICIPANT_RE, PARTICIPANT_RULE, SessionStore, validate_participant_id

#: The protocol of ``bibr-tui play``: not a study; its sessions are not guarded and do not count.
PLAY = "play"
#: How long a new session waits for another process starting the same participant (it holds the claim
#: only from its check to its first save: a fraction of a second, unless its disk is failing).
CLAIM_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class PriorSession:
    """A session the participant id already has (``problem``: its file cannot be read, and why)."""

    session_id: str
    path: Path
    protocol: str | None = None
    condition: str | None = None
    seed: int | None = None
    finished: bool = False
    started_at: str | None = None
    problem: str | None = None

    @property
    def renamed(self) -> bool:
        """Found only in a file not named after it (a renamed copy, its original gone): a resume refuses it."""
        return self.path.stem != self.session_id

    @property
    def resumable(self) -> bool:
        """Readable, not finished and in its own file: the app offers to continue it."""
        return self.problem is None and not self.finished and not self.renamed

    def describe(self) -> str:
        if self.problem is not None:
            return f"{self.session_id} (cannot be read: {self.problem})"
        if self.renamed:
            state = "finished" if self.finished else "unfinished"
            return (f"{self.session_id} ({state}, protocol {self.protocol}, started {self.started_at}; in "
                    f"{self.path.name}, not in its own file: rename it back to {self.session_id}.json to resume it)")
        state = "finished" if self.finished else "unfinished"
        return f"{self.session_id} ({state}, protocol {self.protocol}, started {self.started_at})"


def has_session_text(participant_id: str, prior: list[PriorSession], data_dir: Path) -> str:
    """The message of :class:`~bibr_tui.errors.ParticipantHasSession`: the participant's latest session
    (the latest resumable one if there is one) and what to do."""
    last = next((p for p in reversed(prior) if p.resumable), None) or prior[-1]
    many = f" (and {len(prior) - 1} more)" if len(prior) > 1 else ""
    head = f"participant {participant_id} has a session already: {last.describe()}{many}"
    if last.resumable or (last.renamed and not last.finished and last.problem is None):
        how = (f"{'then ' if last.renamed else ''}resume it with: bibr-tui study --resume {last.session_id} "
               f"--data-dir {Path(data_dir)}")
    else:
        how = "a participant takes part once"
    return f"{head}; {how} (or start another with --allow-repeat, recorded in the new session)"


def is_study(protocol_name: str) -> bool:
    """Whether sessions of this protocol fall under the rule (every protocol but ``play``)."""
    return protocol_name != PLAY


def same_id(a: object, b: str) -> bool:
    """Whether ``a`` is the participant id ``b``, letter case aside: ``P01`` typed for ``p01`` is the same
    person (a second session with a new draw is what the rule is there to prevent)."""
    return isinstance(a, str) and a.lower() == b.lower()


def _session_id_re(participant_id: str) -> re.Pattern[str]:
    return re.compile(re.escape(participant_id) + r"_\d{8}T\d{6}Z_[0-9a-f]{6}", re.IGNORECASE)


def prior_sessions(data_dir: Path, participant_id: str) -> list[PriorSession]:
    """The sessions of ``participant_id`` in the data dir (not ``play``), oldest first (module docstring:
    which files). Only reads; a file that cannot be read is listed with its problem if its name is of
    this participant's session-id form, else ignored."""
    from bibr_tui.records.read import read_session, session_paths  # (the reader: not needed at start-up)

    if not PARTICIPANT_RE.fullmatch(participant_id):
        return []
    own_name = _session_id_re(participant_id)
    found: dict[str, PriorSession] = {}
    for path in session_paths(Path(data_dir)):
        if not path.stem.lower().startswith(participant_id.lower() + "_"):
            continue
        rec, problem = read_session(path)
        if rec is None:
            if own_name.fullmatch(path.stem):
                found.setdefault(path.stem, PriorSession(path.stem, path, problem=problem))
            continue
        if not same_id(rec.get("participant_id"), participant_id) or not is_study(str(rec.get("protocol"))):
            continue
        sid = str(rec["session_id"])
        if sid in found and found[sid].path.stem == sid:
            continue  # a copy of a session already found under its own name
        seed = rec.get("seed")
        found[sid] = PriorSession(sid, path, protocol=str(rec.get("protocol")), condition=rec.get("condition"),
                                  seed=seed if isinstance(seed, int) and not isinstance(seed, bool) else None,
                                  finished=bool(rec.get("finished_at")), started_at=rec.get("started_at"))
    return sorted(found.values(), key=lambda p: (p.started_at or "", p.session_id))


def check_new_session(data_dir: Path, participant_id: str, *, allow_repeat: bool = False) -> list[PriorSession]:
    """The participant's earlier sessions; :class:`ParticipantHasSession` if there are any and
    ``allow_repeat`` is not given."""
    prior = prior_sessions(data_dir, participant_id)
    if prior and not allow_repeat:
        raise ParticipantHasSession(has_session_text(participant_id, prior, data_dir),
                                    participant_id=participant_id, prior=prior, data_dir=data_dir)
    return prior


def claim(store: SessionStore, participant_id: str, timeout_s: float = CLAIM_TIMEOUT_S):
    """Hold the participant's claim (``sessions/.<participant>.claim``) until :func:`release`:
    :class:`ParticipantBusy` when another process holds it for longer than ``timeout_s``."""
    from filelock import FileLock, Timeout

    validate_participant_id(participant_id)
    if not PARTICIPANT_RE.fullmatch(participant_id):  # (a trailing newline passes a `$`)
        raise ValueError(f"participant id {participant_id!r} is not valid: use {PARTICIPANT_RULE}")
    store.ensure()
    # (one claim whatever the letter case: P1 and p1 starting at once are the same participant)
    lock = FileLock(str(store.sessions_dir / f".{participant_id.lower()}.claim"), timeout=timeout_s, mode=0o600)
    try:
        lock.acquire()
    except Timeout:
        raise ParticipantBusy(f"another bibr-tui is starting a session for participant {participant_id} "
                              "right now; try again in a moment") from None
    return lock


def release(lock) -> None:
    """Let the claim go (best effort: the folder may be gone; the OS lock goes with the process anyway)."""
    if lock is None:
        return
    try:
        lock.release(force=True)
    except OSError:
        pass
