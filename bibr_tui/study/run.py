"""A study session from its first to its last screen, without any UI.

:class:`StudyRun` owns the :class:`~bibr_tui.records.store.Session`, creates
the games of the protocol's plan one after the other, and saves the session
file whenever something was recorded. The app, the simulator and the tests all
go through it, so they write the same files.
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from bibr_tui.errors import BadTick, LockFailed, ResumeError, SessionBusy, SessionExists
from bibr_tui.records.store import (
    N_BLOCKS_SCHEMA_VERSION,
    PARTICIPANT_RE,
    PARTICIPANT_RULE,
    SCHEMA_VERSION,
    STOP_REASONS,
    Session,
    SessionStore,
    misnamed_problem,
    new_participant_id,
    new_session_id,
    release_lock,
    schema_problem,
    utc_now,
)
from bibr_tui.safe_io import terminal_safe
from bibr_tui.study import participants
from bibr_tui.study.assignment import balanced_condition
from bibr_tui.study.game import Game, wall_clock_ms
from bibr_tui.study.protocol import GameSpec, Protocol, bundled_protocol_paths, bundled_protocols_dir, load_protocol
from bibr_tui.world.maps import resolve_map
from bibr_tui.world.motion import MIN_TICK_MS, World, get_motion, make_world

#: The tick of the default (pixel) motion model: the paper's 20 ms (the cells model's is 100 ms).
DEFAULT_TICK_MS = 20
DEFAULT_TIME_LIMIT_S = 60.0


def with_motion(plan: list[GameSpec], motion: str | None) -> list[GameSpec]:
    """The plan with every game in ``motion`` (``None``: as the protocol says)."""
    if motion is None:
        return plan
    get_motion(motion)
    return [replace(spec, settings=replace(spec.settings, motion=motion)) for spec in plan]


@dataclass(frozen=True)
class GameSummary:
    label: str
    map: str
    method: str
    practice: bool
    status: str
    rounds_used: int
    success: bool
    #: per block (two, or 3-4 in a game taught by groups)
    steps: tuple[int, ...] | None
    turns: tuple[int, ...] | None
    bumps: tuple[int, ...] | None


class StudyRun:
    """One session: its protocol, where it is saved, its plan of games and the games played so far.

    Built by :meth:`new` (a new session) or :meth:`resume` (one read back from its file); ``__init__``
    only puts together parts that are already built and checked."""

    def __init__(self, protocol: Protocol, store: SessionStore, session: Session, plan: list[GameSpec],
                 worlds: list[World], *, tick_ms: float, time_limit_s: float, lock=None,
                 saved_dev: int | None = None):
        self.protocol = protocol
        self.store = store
        self.session = session
        self.plan = plan
        self.worlds = worlds
        self.tick_ms = tick_ms
        self.time_limit_s = time_limit_s
        #: taken with the first write (so the first frame need not wait for it), held to the end
        self._lock = lock
        #: the device of the sessions folder at the first save: a save finding it gone, or on another
        #: device (its disk unmounted), fails instead of writing somewhere nobody will look
        self._saved_dev = saved_dev
        #: a new session's participant claim (participants.claim): held from the re-entry check until the
        #: first save has written the file, so two processes cannot both start the same participant
        self._claim = None
        for game in session.games:  # a resumed session's
            self._clock(game)

    def _clock(self, game: Game) -> Game:
        """A people's session's game records when each demonstration started (docs/data-format.md)."""
        if not self.session.simulated:
            game.wall_clock = wall_clock_ms
        return game

    @property
    def seed(self) -> int:
        return self.session.seed

    @property
    def condition(self) -> str:
        return self.session.condition

    # --- a new session ----------------------------------------------------------------
    @classmethod
    def new(cls, protocol: Protocol, store: SessionStore, *, participant_id: str | None = None,
            condition: str | None = None, seed: int | None = None, tick_ms: float | None = None,
            time_limit_s: float = DEFAULT_TIME_LIMIT_S, simulated: bool = False,
            session_id: str | None = None, motion: str | None = None,
            assigned_by: str | None = None, allow_repeat: bool = False) -> "StudyRun":
        """A new session of ``protocol``, not yet saved (the first save writes it and takes its lock).

        ``condition`` forces the condition (recorded as assignment "forced", or as ``assigned_by`` when
        the caller chose it by the protocol's rule), else the protocol's assignment chooses it
        (``balanced``: from the data dir's other sessions);
        ``motion`` puts every game in that motion model. Raises SessionExists when ``session_id`` is taken
        (a session file is never overwritten), and before the participant starts ConditionError,
        MapError, MotionError or BadTick when the condition, a map, the motion model or the tick cannot be
        played (all BibrErrors).

        One participant, one condition (:mod:`bibr_tui.study.participants`): a participant id that has a
        session in the data dir already raises ParticipantHasSession (ParticipantBusy while another process
        is starting the same id), unless ``allow_repeat``: then ``settings.repeat_of`` names the earlier
        sessions and, without ``condition``, the earlier session's condition is kept (assignment
        "repeat"). Not for simulated sessions nor ``play``. The check holds the participant's claim until
        the first save has written the file."""
        seed = int(seed) if seed is not None else secrets.randbits(31)
        pid = participant_id or new_participant_id()
        sid = session_id or new_session_id(pid)
        if store.path_for(sid).exists():
            raise SessionExists(f"session {sid} exists already in {store.sessions_dir}; it is never overwritten")
        held, prior = _participant_guard(protocol, store, pid, simulated=simulated, allow_repeat=allow_repeat)
        try:
            run = cls._new(protocol, store, pid, sid, seed, condition=condition, tick_ms=tick_ms,
                           time_limit_s=time_limit_s, simulated=simulated, motion=motion, assigned_by=assigned_by,
                           prior=prior)
        except BaseException:
            participants.release(held)
            raise
        run._claim = held
        return run

    @classmethod
    def _new(cls, protocol: Protocol, store: SessionStore, pid: str, sid: str, seed: int, *, condition: str | None,
             tick_ms: float | None, time_limit_s: float, simulated: bool, motion: str | None,
             assigned_by: str | None, prior: list) -> "StudyRun":
        """:meth:`new` once the participant may start (``prior``: the sessions an allowed repeat repeats)."""
        if prior and condition is None:
            condition, assigned_by = _repeat_condition(protocol, prior)
        assignment = protocol.assignment if condition is None else assigned_by or "forced"
        if condition is None and protocol.assignment == "balanced" and len(protocol.conditions) > 1:
            store.ensure()
            condition = balanced_condition(store.data_dir, protocol.name, protocol.conditions,
                                           participant=pid, session_id=sid)
        condition = protocol.choose_condition(seed, condition)
        plan = with_motion(protocol.plan(seed, condition), motion)
        # Load every map now: a broken map, or one too large for its motion model, is an error before
        # the participant starts.
        worlds = _worlds(plan)
        main = get_motion(motion or protocol.settings.motion)
        tick_ms = float(tick_ms) if tick_ms is not None else main.tick_ms
        if tick_ms < MIN_TICK_MS:
            raise BadTick(f"a tick of {tick_ms:g} ms is too short for this machine to hold; "
                          f"use at least {MIN_TICK_MS:g} ms")
        session = Session(
            session_id=sid,
            participant_id=pid,
            protocol=protocol.name,
            condition=condition,
            seed=seed,
            simulated=simulated,
            protocol_source=_protocol_source(protocol),
            assignment=assignment,
            settings=_session_settings(protocol, main.to_json(), motion_forced=motion is not None,
                                       tick_ms=tick_ms, time_limit_s=time_limit_s),
        )
        if prior:
            session.settings["repeat_of"] = [p.session_id for p in prior]
        return cls(protocol, store, session, plan, worlds, tick_ms=tick_ms, time_limit_s=time_limit_s)

    # --- resume -------------------------------------------------------------------
    @classmethod
    def resume(cls, store: SessionStore, session_id: str, protocol: Protocol | None = None) -> "StudyRun":
        """Continue the unfinished session of ``sessions/<session_id>.json`` at its first unfinished
        demonstration (``protocol``: the one it ran, else read from where the record says). It writes only
        to that file: a record holding another session (a renamed copy) is refused, and so is one that
        breaks the record's schema or the rules below (ResumeError, naming the first problem); all of it
        before the lock is taken. Raises SessionBusy when another process has it open, LockFailed when
        its lock cannot be taken (a read-only disk, a symbolic link), BadId for an id that is no file name."""
        rec = _resume_record(store, session_id)
        protocol = _resumable_protocol(rec, session_id, protocol)
        seed, st = int(rec["seed"]), rec["settings"]  # the schema's integer admits 2.0
        condition = protocol.choose_condition(seed, rec["condition"])  # one of the protocol's (ConditionError)
        plan = with_motion(protocol.plan(seed, condition), st["motion"] if st.get("motion_forced") else None)
        worlds = _worlds(plan)
        lock = store.lock(session_id)  # the id checked to be the file's name, and a plain name
        try:
            session = _session_from_record(rec, session_id, condition, seed)
            session.games.extend(_games_from_record(rec, session_id, protocol, plan, worlds, seed=seed,
                                                    tick_ms=st["tick_ms"]))
        except BaseException:
            release_lock(lock)
            raise
        return cls(protocol, store, session, plan, worlds, tick_ms=st["tick_ms"],
                   time_limit_s=st.get("time_limit_s", DEFAULT_TIME_LIMIT_S), lock=lock,
                   saved_dev=_folder_dev(store.sessions_dir))

    # --- games ------------------------------------------------------------------
    @property
    def games(self) -> list[Game]:
        return self.session.games

    @property
    def current_game(self) -> Game | None:
        return self.games[-1] if self.games else None

    @property
    def games_total(self) -> int:
        return len(self.plan)

    @property
    def games_started(self) -> int:
        """How many games of the plan have been started (the next one is ``plan[games_started]``)."""
        return len(self.games)

    @property
    def next_spec(self) -> GameSpec | None:
        """The plan's next game, None when every game has been started."""
        return self.plan[self.games_started] if self.games_started < len(self.plan) else None

    def next_game(self, *, save: bool = True) -> Game | None:
        """Start the next game of the plan (None when all are played); ``save=False``: the caller saves."""
        spec = self.next_spec
        if spec is None:
            return None
        k = self.games_started
        game = self._clock(Game(self.worlds[k], spec.method, label=spec.label, seed=self.seed,
                                index=k + 1, practice=spec.practice, settings=spec.settings, tick_ms=self.tick_ms))
        self.games.append(game)
        if save:
            self.save()
        return game

    # --- recording ----------------------------------------------------------------
    @property
    def path(self) -> Path:
        return self.store.path_for(self.session.session_id)

    def save(self) -> Path:
        """Write the whole session (atomically). Raises OSError when it cannot (a full or read-only disk,
        the data dir removed or unmounted, no permission); the session stays in memory, complete, so a
        later save (or :meth:`move_to`) writes everything."""
        folder = self.store.sessions_dir
        if self._saved_dev is not None:
            dev = _folder_dev(folder)
            if dev is None:
                raise FileNotFoundError(errno.ENOENT, "the sessions folder is gone (removed, or its disk "
                                        "unmounted)", str(folder))
            if dev != self._saved_dev:
                raise OSError(errno.ENODEV, "the sessions folder is now on another disk (was its disk "
                              "unmounted?)", str(folder))
        if self._lock is None:
            self._lock = self.store.lock(self.session.session_id)
        path = self.store.save(self.session)
        if self._claim is not None:  # the file is there: a second start of this participant now sees it
            participants.release(self._claim)
            self._claim = None
        if self._saved_dev is None:
            self._saved_dev = _folder_dev(folder)
        return path

    def move_to(self, data_dir: Path, error: str = "") -> Path:
        """Go on saving in another data dir (``<data_dir>/sessions/<session_id>.json``) after a failed save;
        the record's ``moves`` says from where, to where and why. The old file, if any, is left as it was
        (an earlier, shorter version of the session). Raises OSError (then nothing changed) or SessionBusy.
        The same data dir again (remounted, or its folder made anew by hand) is accepted as it is now."""
        data_dir = Path(data_dir).expanduser().absolute()
        new = SessionStore(data_dir)
        if new.sessions_dir == self.store.sessions_dir:
            new.ensure()
            self._saved_dev = None
            return self.save()
        target = new.path_for(self.session.session_id)
        if target.exists():
            raise FileExistsError(errno.EEXIST, "a session file of this id is there already; it is never "
                                  "overwritten", str(target))
        new.ensure()
        lock = new.lock(self.session.session_id)
        move = {"at": utc_now(), "from": str(self.store.sessions_dir), "to": str(new.sessions_dir), "error": error}
        self.session.moves.append(move)
        try:
            path = new.save(self.session)
        except BaseException:
            self.session.moves.pop()
            release_lock(lock)
            raise
        self.close()  # the old lock (its folder may be gone: best effort)
        self._lock = lock
        self.store = new
        self._saved_dev = _folder_dev(new.sessions_dir)
        return path

    def stop(self, by: str) -> None:
        """Say why this run of the session ends before its end (``stopped_by``, and a line in ``stops``);
        a finished session is not stopped. The caller saves."""
        if by not in STOP_REASONS:
            raise ValueError(f"unknown stop reason {by!r}")
        if self.session.finished_at or self.session.stopped_by is not None:
            return
        self.session.stopped_by = by
        self.session.stops.append({"at": utc_now(), "by": by})

    def rescue_save(self) -> Path:
        """The last save before the process ends (a signal, a crash): the data dir, else a rescue folder
        (``~/bibr-tui-rescue``, then the temporary folder's), moving the session there. Raises OSError (or
        LockFailed) only when every place failed."""
        import tempfile

        try:
            return self.save()
        except (OSError, LockFailed) as exc:
            first = exc
        places = [Path(tempfile.gettempdir()) / "bibr-tui-rescue"]
        try:
            places.insert(0, Path.home() / "bibr-tui-rescue")
        except RuntimeError:  # no home folder
            pass
        for place in places:
            try:
                return self.move_to(place, error=save_error_text(first))
            except (OSError, RuntimeError, LockFailed, SessionBusy):
                continue
        raise first

    @property
    def survey_labels(self) -> list[str]:
        return [spec.label for spec in self.plan if not spec.practice]

    def set_survey(self, ratings: dict[str, int], comments: dict[str, str], *, save: bool = True) -> None:
        labels = self.survey_labels
        missing = [lbl for lbl in labels if lbl not in ratings]
        if missing:
            raise ValueError(f"a difficulty rating is required for {', '.join(missing)}")
        for lbl, r in ratings.items():
            if lbl not in labels or isinstance(r, bool) or not (isinstance(r, int) and 1 <= r <= 5):
                raise ValueError(f"rating for {lbl!r} must be 1-5")
        self.session.survey = {"ratings": dict(ratings), "comments": {k: str(v) for k, v in comments.items()}}
        if save:
            self.save()

    def finish(self, *, save: bool = True) -> Path:
        """Mark the session finished; save it and let the lock go (``save=False``: the caller does both,
        with :meth:`save` and :meth:`close`)."""
        if not self.session.finished_at:
            self.session.finished_at = utc_now()
        self.session.stopped_by = None
        if not save:
            return self.path
        path = self.save()
        self.close()
        return path

    def close(self) -> None:
        """Let another process open this session (the lock also goes when the process dies)."""
        release_lock(self._lock)
        participants.release(self._claim)
        self._claim = None

    @property
    def lock_note(self) -> str | None:
        """Said when this session's lock was taken over from a process that died holding it."""
        return getattr(self._lock, "note", None) if self._lock is not None else None

    # --- summaries ----------------------------------------------------------------
    def summaries(self) -> list[GameSummary]:
        out = []
        for g in self.games:
            last = next((r.rollout for r in reversed(g.rounds) if r.rollout is not None), None)
            m = last.metrics if last else None
            out.append(GameSummary(
                label=g.label, map=g.world.name, method=g.method, practice=g.practice, status=g.status,
                rounds_used=sum(1 for r in g.rounds if r.rollout is not None),
                success=bool(last and last.status == "success"),
                steps=m.steps if m else None, turns=m.turns if m else None, bumps=m.bumps if m else None,
            ))
        return out


def _participant_guard(protocol: Protocol, store: SessionStore, pid: str, *, simulated: bool,
                       allow_repeat: bool) -> tuple[Any, list]:
    """The participant's claim (held until the first save) and the earlier sessions an allowed repeat
    repeats; ParticipantHasSession or ParticipantBusy (:mod:`bibr_tui.study.participants`). Neither
    simulated sessions nor ``play`` are guarded."""
    if simulated or not participants.is_study(protocol.name):
        return None, []
    held = participants.claim(store, pid)
    try:
        return held, participants.check_new_session(store.data_dir, pid, allow_repeat=allow_repeat)
    except BaseException:
        participants.release(held)
        raise


def _repeat_condition(protocol: Protocol, prior: list) -> tuple[str | None, str | None]:
    """An allowed repeat keeps the participant's condition: that of their latest readable earlier session
    when this protocol has it (then assignment "repeat"); else the protocol's rule chooses."""
    for p in reversed(prior):
        if p.condition is not None and p.condition in protocol.conditions and len(protocol.conditions) > 1:
            return p.condition, "repeat"
    return None, None


def _worlds(plan: list[GameSpec]) -> list[World]:
    return [make_world(resolve_map(spec.map), spec.settings.motion) for spec in plan]


def _protocol_source(protocol: Protocol) -> str:
    """"bundled" for the protocols that come with bibr-tui, else the protocol file's path."""
    if protocol.source in ("<builtin>",) or Path(protocol.source).parent == bundled_protocols_dir():
        return "bundled"
    return protocol.source


def _session_settings(protocol: Protocol, motion: dict[str, Any], *, motion_forced: bool, tick_ms: float,
                      time_limit_s: float) -> dict[str, Any]:
    """The record's ``settings``: the motion model's, then the protocol's that a resume needs again."""
    s = protocol.settings
    return {
        **motion,
        # --motion given: every game of the session is in it (a resume keeps it so)
        "motion_forced": motion_forced,
        "tick_ms": tick_ms,
        "demos_per_round": s.demos_per_round,
        "max_rounds": s.max_rounds,
        "n_estimators": s.n_estimators,
        "stop_on_success": s.stop_on_success,
        "aggregate_rounds": s.aggregate_rounds,
        "time_limit_s": time_limit_s,
        "horizon_per_free_cell": s.horizon_per_free_cell,
        "bibr_first": s.bibr_first,
        "untrained": s.untrained,
        "bump_count": s.bump_count,
        "horizon_rule": s.horizon_rule,
        "features": s.features,
    }


def _resume_record(store: SessionStore, session_id: str) -> dict[str, Any]:
    """The record of ``sessions/<session_id>.json``, checked before anything of it is used: read within
    bounds, holding this very session (not a renamed copy), conforming to ``schema/session.schema.json``,
    and within the rules a resume relies on that the schema does not say. ResumeError naming the first
    problem (BadRecord, SessionTooLarge, FileNotFoundError, BadId from reading)."""
    path = store.path_for(session_id)
    rec = store.load(session_id)
    if not isinstance(rec, dict):
        raise ResumeError(f"{path}: not a session record (a JSON object)")
    inner = rec.get("session_id")
    if isinstance(inner, str) and inner != session_id:
        raise ResumeError(misnamed_problem(path, inner))
    # check_record: also what the schema cannot say (each per-block list as long as its game's n_blocks); the
    # reader is imported here, on resume, not at start-up
    from bibr_tui.records.read import check_record

    problem = schema_problem(rec) or check_record(rec) or _resume_problem(rec)
    if problem:
        raise ResumeError(f"{path}: {problem}; nothing was changed")
    return rec


def _resume_problem(rec: dict[str, Any]) -> str | None:
    """What a resume uses beyond the schema's rules (which do not say these)."""
    st = rec["settings"]
    if type(rec["schema_version"]) is not int:
        return f"schema_version: {rec['schema_version']!r} is not an integer"
    if not PARTICIPANT_RE.fullmatch(rec["participant_id"]):
        return f"participant_id: not valid ({PARTICIPANT_RULE})"
    if st["tick_ms"] < MIN_TICK_MS:
        return f"settings.tick_ms: {st['tick_ms']!r} is shorter than {MIN_TICK_MS:g} ms"
    if st.get("motion_forced") and "motion" not in st:
        return "settings: motion_forced without a motion"
    for key in ("protocol_source", "assignment"):
        if not isinstance(rec.get(key, ""), str):
            return f"{key}: not a string"
    return None


def _session_from_record(rec: dict[str, Any], session_id: str, condition: str, seed: int) -> Session:
    return Session(
        session_id=session_id, participant_id=rec["participant_id"], protocol=rec["protocol"],
        condition=condition, seed=seed, settings=dict(rec["settings"]), simulated=rec["simulated"],
        survey=rec.get("survey"), started_at=rec["started_at"], app_version=rec["app_version"],
        protocol_source=rec.get("protocol_source", "bundled"), assignment=rec.get("assignment", "random"),
        # a resumed session runs again: stopped_by is set anew when this run stops; the history stays
        stops=list(rec.get("stops") or []), moves=list(rec.get("moves") or []),
    )


def _resumable_protocol(rec: dict[str, Any], session_id: str, protocol: Protocol | None) -> Protocol:
    """The protocol to continue the session ``rec`` with; ResumeError when it cannot be continued."""
    if rec.get("schema_version") not in (SCHEMA_VERSION, N_BLOCKS_SCHEMA_VERSION):  # 3: games of 3-4 blocks, ibr
        raise ResumeError(f"session {session_id}: schema version {rec.get('schema_version')!r}; this bibr-tui "
                          f"resumes versions {SCHEMA_VERSION} and {N_BLOCKS_SCHEMA_VERSION} (older sessions still "
                          "load, report and replay)")
    if rec.get("finished_at"):
        raise ResumeError(f"session {session_id} is finished; nothing to resume")
    if protocol is None:
        src = rec.get("protocol_source", "bundled")
        if rec["protocol"] == "play":
            raise ResumeError("sessions of 'bibr-tui play' cannot be resumed; start a new game")
        if src == "bundled" and rec["protocol"] not in bundled_protocol_paths():
            raise ResumeError(f"session {session_id} ran protocol {terminal_safe(rec['protocol'])[:60]!r}, "
                              "which is not a bundled protocol")
        try:
            protocol = load_protocol(rec["protocol"] if src == "bundled" else src)
        except (OSError, ValueError) as exc:  # ProtocolError and ProtocolNotFound (BibrErrors) go on as they are
            raise ResumeError(f"session {session_id} ran the protocol file {terminal_safe(src)[:200]}, which "
                              f"cannot be read: {terminal_safe(getattr(exc, 'strerror', None) or exc)}") from None
    if protocol.name != rec["protocol"]:
        raise ResumeError(f"session {session_id} ran protocol {rec['protocol']!r}, not {protocol.name!r}")
    return protocol


def _games_from_record(rec: dict[str, Any], session_id: str, protocol: Protocol, plan: list[GameSpec],
                       worlds: list[World], *, seed: int, tick_ms: float) -> list[Game]:
    """The record's games rebuilt (each retrained from its demonstrations) and checked against the plan."""
    if len(rec["games"]) > len(plan):
        raise ResumeError(f"session {session_id} has more games than protocol {protocol.name!r}")
    games = []
    for k, grec in enumerate(rec["games"]):
        spec = plan[k]
        if (grec["label"], grec["method"]) != (spec.label, spec.method):
            raise ResumeError(f"game {k + 1} of {session_id} is {grec['label']}/{grec['method']}, "
                              f"the protocol says {spec.label}/{spec.method}")
        # the stalls of a rollout's animation (the UI's, docs/data-format.md) are not part of what
        # retraining reproduces: compared without them, then put back
        stalls = {r["index"]: r["rollout"]["stalls"] for r in grec["rounds"]
                  if r.get("rollout") and r["rollout"].get("stalls")}
        if stalls:
            grec = {**grec, "rounds": [{**r, "rollout": {k: v for k, v in r["rollout"].items() if k != "stalls"}}
                                       if r["index"] in stalls else r for r in grec["rounds"]]}
        game = Game.from_record(worlds[k], grec, seed=seed, index=k + 1, settings=spec.settings, tick_ms=tick_ms)
        for rnd in game.rounds:
            if rnd.index in stalls and rnd.rollout is not None:
                set_stalls(rnd.rollout, stalls[rnd.index])
        games.append(game)
    return games


def save_error_text(exc: BaseException) -> str:
    """An OSError in words: its strerror (``No space left on device``), else its text."""
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def _folder_dev(folder: Path) -> int | None:
    try:
        st = os.stat(folder)
    except OSError:
        return None
    return st.st_dev if stat.S_ISDIR(st.st_mode) else None


def set_stalls(episode, stalls: list[dict[str, Any]]) -> None:
    """Record the clock's stalls in a finished episode (``stalls: [{t_ms, length_ms}]``), dropping its cached
    JSON (episodes cache their record as they do not change once finished, except for this)."""
    if stalls:
        episode.extra["stalls"] = [dict(x) for x in stalls]
    else:
        episode.extra.pop("stalls", None)
    episode.__dict__.pop("_json", None)
    episode.__dict__.pop("_text", None)
