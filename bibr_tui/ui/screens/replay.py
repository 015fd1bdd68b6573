"""Replaying a recorded episode: the game's maze, at the recorded speed, one tick at a time.

:class:`ReplayScreen` draws one demonstration or rollout of a session record with the same
:class:`~bibr_tui.ui.maze.MazeView` as the game: the blocks at every recorded tick, the trails
of the ticks shown so far (light to dark, as the game's rollout and the paper's Fig. 1), the
HUD's steps, turns and bumps per block up to the tick shown (paper §V-A), and a timeline. Any
Textual app can push it; it reads nothing of the app, and dismisses itself on Escape or ``q``.
:class:`EpisodeListScreen` lists a session's episodes to choose one from.

Addressing an episode: ``game`` is 1-based in the order played (the record's ``games``),
``round`` the round's ``index``, ``episode`` the round's episodes in the order they were
recorded: its demonstrations ``1 … n`` (every attempt, also abandoned and timed-out ones), then
its rollout ``n + 1`` (also ``"rollout"``).

Time: frame ``k`` is the positions after ``k`` ticks (``ticks[k].positions``, and the episode's
``final_positions`` after the last). A demonstration's tick ``j`` has the ``t_ms`` at which it
moved the blocks, measured from the first movement key (paused time left out,
docs/app.md), so frame ``k ≥ 1`` is shown at ``ticks[k - 1].t_ms``; a rollout is shown on its
animation schedule, frame ``k`` at ``k × tick_ms`` (its recorded ``t_ms``; records made before
that was recorded have 0 there). ×1 is the recorded speed; ×0.25 … ×4 scale it.

The playback clock: a Textual interval timer (``FRAME_S``) reads the wall clock and moves the
playback position by the time passed × the speed, then shows the last frame due — so a late or
dropped timer call (``set_interval`` drops them) delays the picture, never the schedule. With
``manual_clock=True`` there is no timer: tests call :meth:`ReplayScreen.advance` with the wall
milliseconds to let pass, and every frame is deterministic.
"""

from __future__ import annotations

import bisect
import os
import time
from collections.abc import Callable
from itertools import pairwise
from pathlib import Path
from typing import Any

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Center, Middle
from textual.screen import Screen
from textual.widgets import DataTable, Static

from bibr_tui.errors import BadId, ReplayError
from bibr_tui.i18n import N_, _, ngettext
from bibr_tui.records import episodes
from bibr_tui.records.views import GameRecord, SessionRecord
from bibr_tui.ui import texts
from bibr_tui.ui.animation import trails_between
from bibr_tui.ui.footer import Footer
from bibr_tui.ui.maze import MazeView
from bibr_tui.ui.paint import send_changes_only
from bibr_tui.ui.widgets import HudLine
from bibr_tui.world.blocks import BLOCKS
from bibr_tui.world.episode import Episode, Metrics, compute_metrics, metrics_by_tick
from bibr_tui.world.motion import World, world_for_record

#: The playback speeds, slowest first (``+`` / ``-`` step through them).
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: The playback timer's period (seconds): 50 pictures a second, the pixel world's tick.
FRAME_S = 0.02
#: Lines of the screen that are not the maze: title, counters, timeline, message, footer.
CHROME_LINES = 5
SHORT = tuple(block.name for block in BLOCKS)
#: the controllers of a tick (docs/data-format.md), in the HUD's words
ROLES = {"human": N_("person"), "policy": N_("policy"), "hold": N_("waits"), "done": N_("done"),
         "arbitrary": N_("arbitrary")}
#: an episode's outcome (records/episodes.py) in the viewer's words: the thanks screen opens it for the
#: participant, in the session's language (``bibr-tui replay`` is English)
OUTCOME_WORDS = {"complete": N_("complete"), "abandoned": N_("abandoned"), "timed_out": N_("timed out"),
                 "success": N_("success"), "failure": N_("failure"), "loop": N_("loop"), "horizon": N_("horizon")}
#: the replay's state on its timeline
STATE_WORDS = {"playing": N_("playing"), "end": N_("end"), "paused": N_("paused")}


def outcome_text(outcome: str) -> str:
    """``"failure (loop)"`` in the session's language."""
    head, _sep, rest = outcome.partition(" (")
    words = _(OUTCOME_WORDS.get(head.replace(" ", "_"), head))
    if rest:
        reason = rest.removesuffix(")")
        words += f" ({_(OUTCOME_WORDS.get(reason, reason))})"
    return words


# --- the record: finding a session and an episode (no Textual here) -----------------------------

def is_path(session: str) -> bool:
    """Whether ``replay SESSION`` names a file (else a session id of the data dir, or the start of one)."""
    return session.endswith(".json") or "/" in session or os.sep in session or Path(session).expanduser().is_file()


def load_session(session: str, data_dir: str | os.PathLike[str] | None = None) -> tuple[dict[str, Any], Path]:
    """The record of ``session`` — a session id of the data dir (or a unique start of one), or the
    path of a session file — and its path. Only reads; a file that is not a usable session record is
    a :class:`ReplayError` naming why."""
    from bibr_tui.records.read import read_session

    path = session_path(session, data_dir)
    record, why = read_session(path)
    if record is None:
        raise ReplayError(f"{path} cannot be replayed: {why}")
    return record, path


def session_path(session: str, data_dir: str | os.PathLike[str] | None = None) -> Path:
    """The file ``session`` names (:func:`load_session`); a :class:`ReplayError` if it names none."""
    from bibr_tui.records.store import SessionStore, resolve_data_dir

    given = Path(session).expanduser()
    if is_path(session):
        if not given.is_file():
            raise ReplayError(f"no session file {session}")
        return given
    store = SessionStore(resolve_data_dir(data_dir))
    try:
        path = store.path_for(session)
    except BadId as exc:
        raise ReplayError(str(exc)) from None
    if path.is_file():
        return path
    ids = [p.stem for p in store.session_files()]
    starts = [s for s in ids if s.startswith(session)]
    if len(starts) == 1:
        return store.path_for(starts[0])
    if starts:
        raise ReplayError(f"session {session!r} is ambiguous in {store.sessions_dir}: "
                          f"{', '.join(starts[:4])}{', …' if len(starts) > 4 else ''}")
    raise ReplayError(f"no session {session!r} in {store.sessions_dir} ({len(ids)} session"
                      f"{'s' if len(ids) != 1 else ''} there; give a session id from there, "
                      "or the path of a session file)")


def check_selection(record: dict[str, Any], game: int | None = None, round: int | None = None,
                    episode: int | str | None = None) -> None:
    """:func:`bibr_tui.records.episodes.check_selection` of a record as :func:`load_session` returns it."""
    episodes.check_selection(SessionRecord.of(record), game, round, episode)


def game_label(game: GameRecord) -> str:
    """A game's label, marked when it is the practice game (and does not say so already)."""
    label = str(game.label)
    return label + _(" (practice)") if game.practice and "practice" not in label else label


# --- the episode's timeline and counts ----------------------------------------------------------

def frame_times(ep: Episode, tick_ms: float) -> list[float]:
    """``T[k]``: when (ms from the episode's start) the positions after ``k`` ticks are shown (the
    module docstring). A demonstration whose ``t_ms`` ever decrease, or are all 0, is shown on the
    tick schedule instead."""
    n = len(ep.ticks)
    schedule = [k * tick_ms for k in range(n + 1)]
    if ep.kind != "demonstration" or n == 0:
        return schedule
    times = [0.0, *(float(t.t_ms) for t in ep.ticks)]
    if any(b < a for a, b in pairwise(times)) or times[-1] <= 0:
        return schedule
    return times


def prefix_metrics(world: World, ep: Episode) -> list[Metrics]:
    """The counters after 0, 1, …, n ticks; at the end a rollout stopped on a repeated state
    counts on to its horizon (docs/model.md)."""
    out = metrics_by_tick(world, ep.ticks, bump_count=ep.bump_count)
    if ep.loop_start is not None and ep.horizon is not None:
        out[-1] = compute_metrics(world, ep.ticks, horizon=ep.horizon, loop_start=ep.loop_start,
                                  bump_count=ep.bump_count)
    return out


def stats_text(m: Metrics, controllers: tuple[str, str], width: int) -> str:
    """Each block's counters, as the game's HUD writes them, with the replay's words for who drove."""
    return texts.stats_text(m, controllers, width, ROLES)


def speed_text(speed: float) -> str:
    return f"×{speed:g}"


# --- the screens --------------------------------------------------------------------------------

class _Line(HudLine):
    """One line of text that changes every frame; changing it repaints only this line."""

    DEFAULT_CSS = "_Line { height: 1; width: 1fr; padding: 0 1; }"


class ReplayScreen(Screen[None]):
    """A recorded episode, drawn and played back (the module docstring). Push it on any app:
    ``app.push_screen(ReplayScreen(record, game, round, episode))``; it dismisses with ``None``."""

    DEFAULT_CSS = """
    ReplayScreen { background: $surface; }
    ReplayScreen #replay-title { background: $primary-background; color: $text; text-style: bold; }
    ReplayScreen #replay-message { color: $text-accent; }
    ReplayScreen #replay-stage { height: 1fr; }
    ReplayScreen #replay-too-small { height: 1fr; content-align: center middle; padding: 1 2;
                                     color: $text-warning; }
    """
    BINDINGS = [
        Binding("space", "toggle", N_("Play/Pause")),
        Binding("right,full_stop", "step(1)", N_("Step"), key_display="→"),
        Binding("left,comma", "step(-1)", N_("Back"), key_display="←"),
        Binding("plus,equals_sign", "speed(1)", N_("Speed"), key_display="+/-"),
        Binding("minus", "speed(-1)", N_("Slower"), show=False),
        Binding("home", "jump(0)", N_("To start"), key_display="Home"),
        Binding("end", "jump(1)", N_("To end"), key_display="End"),  # (not "End End")
        Binding("escape,q", "close", N_("Close"), key_display="q"),
    ]

    def __init__(self, record: dict[str, Any], game: int, round: int, episode: int | str, *,
                 manual_clock: bool = False, speed: float = 1.0, play: bool = True,
                 clock: Callable[[], float] = time.monotonic):
        """``record``: a session record (the JSON of a session file); ``game`` 1-based in the order
        played, ``round`` the round's index, ``episode`` 1 … n its demonstrations, n + 1 (or
        ``"rollout"``) its rollout. ``manual_clock``: no timer, :meth:`advance` moves time (tests).
        ``play``: start playing at once. ``clock``: seconds of a monotonic clock (the timer's)."""
        if speed not in SPEEDS:
            raise ValueError(f"speed {speed} is not one of {SPEEDS}")
        super().__init__()
        send_changes_only(self)  # (as the game screen: a move sends the changed characters, not the maze's line)
        self.record = record
        self.session = SessionRecord.of(record)
        g, rnd, ep = episodes.find_episode(self.session, game, round, episode)
        self.game_record, self.round_record = g, rnd
        self.game_no, self.round_no, self.episode_no = game, round, ep.number
        self.world = world_for_record(g.raw)
        self.episode = Episode.from_json(ep.raw)
        self.tick_ms = self.session.tick_ms(g, ep)
        self.n = len(self.episode.ticks)
        self.times = frame_times(self.episode, self.tick_ms)
        self.metrics = prefix_metrics(self.world, self.episode)
        self.manual_clock = manual_clock
        self._clock = clock
        #: the frame shown (0 … n) and the playback position on the episode's time axis (ms)
        self.frame = 0
        self.position_ms = 0.0
        self.speed = speed
        self.playing = play
        self._last_wall: float | None = None
        self._timer = None
        #: trails are drawn for the ticks 0 … _trailed - 1
        self._trailed = 0

    # --- layout ------------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield _Line(id="replay-title")
        yield _Line(id="replay-stats")
        with Middle(id="replay-stage"), Center():
            yield MazeView(self.world, id="replay-maze")
        yield Static(id="replay-too-small", markup=False)
        yield _Line(id="replay-timeline")
        yield _Line(id="replay-message")
        yield Footer()

    @property
    def maze(self) -> MazeView:
        return self.query_one("#replay-maze", MazeView)

    def on_mount(self) -> None:
        self.query_one("#replay-too-small").display = False
        self._fit()
        self.query_one("#replay-title", _Line).show(Text(self.title_text(), no_wrap=True, overflow="ellipsis"))
        self.maze.reset(self.episode.start_positions)
        self._show(0)
        if not self.manual_clock:
            self._timer = self.set_interval(FRAME_S, self._on_frame, pause=True)
        if self.playing and self.n > 0:
            self._play()
        else:
            self.playing = False
            self._render_hud()

    def title_text(self) -> str:
        s, g, ep = self.session, self.game_record, self.episode
        name = _("Game {index}/{total}").format(index=self.game_no, total=len(s.games)) + f" {game_label(g)}"
        what = _("Rollout") if ep.kind == "rollout" else \
            _("Demo {index}/{total}").format(index=self.episode_no, total=len(self.round_record.demonstrations))
        method = "BIBR" if g.method == "bibr" else g.method
        return " · ".join([_("Replay"), s.participant_id, name, method, _("Round {index}").format(index=self.round_no),
                           what])

    # --- what is shown -----------------------------------------------------------------------
    def positions_at(self, k: int):
        """The blocks' positions after ``k`` ticks."""
        return self.episode.ticks[k].positions if k < self.n else self.episode.final_positions

    def _trail_ticks(self, start: int, end: int) -> None:
        """Add the trails of ticks ``start … end - 1``: where a block was when it moved (the game's rollout's
        rule, :func:`~bibr_tui.ui.animation.trails_between`)."""
        for i, position, shade in trails_between(self.episode, start, end):
            self.maze.add_trail(i, position, shade)

    def _show(self, k: int) -> None:
        """Show frame ``k``: the blocks, the trails of the ticks before it, the counters."""
        k = max(0, min(self.n, k))
        maze = self.maze
        if k < self._trailed:
            maze.clear_trails()
            self._trailed = 0
        self._trail_ticks(self._trailed, k)
        self._trailed = k
        maze.move(self.positions_at(k))
        self.frame = k
        self._render_hud()

    def controllers_at(self, k: int) -> tuple[str, ...]:
        if not self.n:
            return ("done",) * self.world.n_blocks
        return self.episode.ticks[min(k, self.n - 1)].controllers

    def _render_hud(self) -> None:
        k = self.frame
        stats = self.query_one("#replay-stats", _Line)
        stats.show(Text(stats_text(self.metrics[k], self.controllers_at(k), stats.content_size.width or 78),
                        no_wrap=True, overflow="ellipsis"))
        self.query_one("#replay-timeline", _Line).show(self.timeline_text())
        self.query_one("#replay-message", _Line).show(Text(self.message_text(), no_wrap=True, overflow="ellipsis"))

    def timeline_text(self) -> Text:
        """``tick 123/456  t 2.46 s  ×1  playing`` and a bar of the part shown."""
        k, n = self.frame, self.n
        state = _(STATE_WORDS["playing" if self.playing else ("end" if k >= n else "paused")])
        head = _("tick {k}/{n}").format(k=k, n=n) + f"  t {self.times[k] / 1000:.2f} s  {speed_text(self.speed)}  {state}"
        width = self.query_one("#replay-timeline", _Line).content_size.width or 78
        bar_w = width - len(head) - 2
        text = Text(head, no_wrap=True, overflow="ellipsis")
        if bar_w >= 8:
            done = round(bar_w * k / n) if n else bar_w
            text.append("  ")
            text.append("━" * done, style="bold")
            text.append("─" * (bar_w - done), style="dim")
        return text

    def message_text(self) -> str:
        """Before the end: what was recorded; at the end: how it ended."""
        ep = self.episode
        if self.frame < self.n:
            seconds = f"{self.times[-1] / 1000:.2f}"
            if ep.kind == "rollout":
                how = ep.status + (f" ({ep.end_reason})" if ep.end_reason and ep.end_reason != ep.status else "")
                return _("Rollout, {how}: {ticks} ticks, {seconds} s.").format(how=outcome_text(how), ticks=self.n,
                                                                             seconds=seconds)
            line = {"complete": N_("Complete demonstration: {ticks} ticks, {seconds} s."),
                    "abandoned": N_("Abandoned demonstration: {ticks} ticks, {seconds} s."),
                    "timed_out": N_("Timed out demonstration: {ticks} ticks, {seconds} s.")}.get(ep.status)
            return _(line).format(ticks=self.n, seconds=seconds) if line else \
                f"{ep.status.replace('_', ' ').capitalize()} demonstration: {self.n} ticks, {seconds} s."
        if ep.kind == "rollout":
            head = texts.reached_text(ep.success_flags(self.world))
            if ep.end_reason == "loop" and ep.loop_start is not None:
                return head + " " + _("Repeats from tick {start}; counted on to tick {horizon}.").format(
                    start=ep.loop_start, horizon=ep.horizon)
            return head
        return _({"complete": N_("The demonstration is complete."), "abandoned": N_("The demonstration was abandoned."),
                  "timed_out": N_("The demonstration timed out.")}.get(ep.status, ep.status))

    # --- the clock ---------------------------------------------------------------------------
    def advance(self, wall_ms: float) -> None:
        """Let ``wall_ms`` milliseconds of wall time pass (the manual clock of tests; the timer calls it too)."""
        if not self.playing:
            return
        self.position_ms = min(self.times[-1], self.position_ms + wall_ms * self.speed)
        k = bisect.bisect_right(self.times, self.position_ms) - 1
        if k >= self.n:
            self.position_ms = self.times[-1]
            self._pause()
            self._show(self.n)
        elif k != self.frame:
            self._show(k)

    def _on_frame(self) -> None:
        now = self._clock()
        last, self._last_wall = self._last_wall, now
        if last is not None:
            self.advance((now - last) * 1000.0)

    def _play(self) -> None:
        if self.frame >= self.n:  # at the end: from the start again
            self.position_ms = 0.0
            self._show(0)
        self.playing = True
        self._last_wall = self._clock()
        if self._timer is not None:
            self._timer.resume()
        self._render_hud()

    def _pause(self) -> None:
        self.playing = False
        self._last_wall = None
        if self._timer is not None:
            self._timer.pause()
        self._render_hud()

    # --- keys --------------------------------------------------------------------------------
    def action_toggle(self) -> None:
        if self.playing:
            self._pause()
        elif self.n > 0:
            self._play()

    def action_step(self, delta: int) -> None:
        """One tick forward or back; playback pauses."""
        if self.playing:
            self._pause()
        k = max(0, min(self.n, self.frame + delta))
        self.position_ms = self.times[k]
        self._show(k)

    def action_speed(self, delta: int) -> None:
        i = SPEEDS.index(self.speed)
        self.speed = SPEEDS[max(0, min(len(SPEEDS) - 1, i + delta))]
        self._render_hud()

    def action_jump(self, to_end: int) -> None:
        """To the start (playing on if it was) or to the end (paused there)."""
        if to_end:
            if self.playing:
                self._pause()
            self.position_ms = self.times[-1]
            self._show(self.n)
        else:
            self.position_ms = 0.0
            self._show(0)
            if self.playing:
                self._last_wall = self._clock()

    def action_close(self) -> None:
        if self._timer is not None:
            self._timer.stop()
        self.dismiss(None)

    # --- size, and screens on top --------------------------------------------------------------
    def _fit(self) -> bool:
        w, h = self.size.width, self.size.height - CHROME_LINES
        fits = self.maze.fit(w, h) if w > 0 and h > 0 else False
        msg = self.query_one("#replay-too-small", Static)
        msg.display = not fits
        self.query_one("#replay-stage").display = fits
        if not fits:
            need = self.maze.min_size
            msg.update(Text(_("The terminal is too small for this map: it needs at least {need_w} x {need_h} "
                              "(columns x rows); it is {w} x {h}.").format(
                                  need_w=need.width, need_h=need.height + CHROME_LINES, w=self.size.width,
                                  h=self.size.height), justify="center"))
        return fits

    def on_resize(self, event: events.Resize) -> None:
        self._fit()
        self._render_hud()

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        # another screen on top (a dialog of the app): nobody sees the replay, so it waits
        if self.playing:
            self._pause()


class EpisodeListScreen(Screen[None]):
    """A session's episodes, one row each (game, round, episode, kind, outcome, ticks, time); Enter
    replays the row's episode in a :class:`ReplayScreen`, Escape / ``q`` dismisses the list."""

    DEFAULT_CSS = """
    EpisodeListScreen { background: $surface; }
    EpisodeListScreen #episodes-title { height: auto; padding: 0 1; background: $primary-background;
                                        text-style: bold; }
    EpisodeListScreen #episodes-hint { height: auto; padding: 0 1; color: $text-muted; }
    EpisodeListScreen DataTable { height: 1fr; }
    """
    BINDINGS = [Binding("escape,q", "close", N_("Close"), key_display="q"),
                Binding("enter", "replay", N_("Replay"), show=True)]

    def __init__(self, record: dict[str, Any], *, game: int | None = None, round: int | None = None,
                 episode: int | str | None = None, manual_clock: bool = False):
        """Only the episodes of ``game`` / ``round`` / ``episode`` where given (each checked: a ReplayError
        if the record has none such)."""
        self.session = SessionRecord.of(record)
        episodes.check_selection(self.session, game, round, episode)
        super().__init__()
        self.record = record
        self.manual_clock = manual_clock
        self.refs = [e for e in episodes.episode_refs(self.session)
                     if (game is None or e.game == game) and (round is None or e.round == round)
                     and (episode is None or e.episode == episode
                          or (episode == "rollout" and e.kind == "rollout"))]

    def compose(self) -> ComposeResult:
        s = self.session
        sim = _(" (simulated)") if s.simulated else ""
        n = len(self.refs)
        yield Static(Text(_("Replay") + f" · {s.session_id} · " + _("participant {participant}").format(
            participant=s.participant_id) + f"{sim} · " + ngettext("{n} episode", "{n} episodes", n).format(n=n),
            no_wrap=True, overflow="ellipsis"), id="episodes-title", markup=False)
        yield DataTable(id="episodes", cursor_type="row", zebra_stripes=True)
        yield Static(Text(_("↑ ↓ choose an episode, Enter replays it, q closes.")), id="episodes-hint", markup=False)
        yield Footer()

    def on_mount(self) -> None:
        t = self.query_one(DataTable)
        t.add_columns(*(_(c) for c in (N_("game"), N_("method"), N_("round"), N_("ep"), N_("kind"), N_("outcome"),
                                        N_("ticks"), N_("time"))))
        games = self.session.games
        for e in self.refs:
            t.add_row(f"{e.game} {game_label(games[e.game - 1])}", e.method, str(e.round), str(e.episode),
                      _("demo") if e.kind == "demonstration" else _("rollout"), outcome_text(e.outcome), str(e.ticks),
                      f"{e.duration_ms / 1000:.1f} s", key=f"{e.game}:{e.round}:{e.episode}")
        t.focus()

    def selected(self) -> episodes.EpisodeRef | None:
        t = self.query_one(DataTable)
        if not self.refs:
            return None
        return self.refs[t.cursor_row]

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_replay()

    def action_replay(self) -> None:
        e = self.selected()
        if e is not None:
            self.app.push_screen(ReplayScreen(self.record, e.game, e.round, e.episode,
                                              manual_clock=self.manual_clock))

    def action_close(self) -> None:
        self.dismiss(None)
