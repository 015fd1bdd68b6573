"""A session's episodes: how replay, the export and the datasets name, list and find them.

Addressing an episode (docs/app.md, replay): ``game`` is 1-based in the order played, ``round`` the
round's ``index``, ``episode`` the round's episodes in the order they were recorded: its
demonstrations ``1 … n`` (every attempt, also abandoned and timed-out ones), then its rollout
``n + 1`` (also ``"rollout"``) — :attr:`bibr_tui.records.views.EpisodeRecord.number`, the
export's ``episode`` column.

Everything here reads the typed views (:class:`~bibr_tui.records.views.SessionRecord`); an episode
that is not there is a :class:`~bibr_tui.errors.ReplayError` saying what is.
"""

from __future__ import annotations

from dataclasses import dataclass

from bibr_tui.errors import BibrError, ReplayError
from bibr_tui.records.views import EpisodeRecord, GameRecord, RoundRecord, SessionRecord
from bibr_tui.world.motion import world_for_record


@dataclass(frozen=True)
class EpisodeRef:
    """One episode of a session record, as replay's chooser lists it."""

    game: int
    round: int
    episode: int
    kind: str
    status: str
    ticks: int
    #: the last tick's recorded time (demonstrations) or ticks × tick_ms (rollouts), in ms
    duration_ms: float
    label: str
    method: str
    practice: bool
    #: rollouts: "success" | "loop" | "horizon" (None for demonstrations)
    end_reason: str | None = None

    @property
    def outcome(self) -> str:
        if self.kind == "rollout" and self.end_reason and self.end_reason != self.status:
            return f"{self.status} ({self.end_reason})"
        return self.status.replace("_", " ")


def episode_refs(s: SessionRecord) -> list[EpisodeRef]:
    """Every episode of the session, in the order recorded (per round: demonstrations, then the rollout)."""
    out = []
    for g in s.games:
        for ep in g.episodes():
            n = len(ep.ticks)
            if ep.is_rollout:
                duration = n * s.tick_ms(g, ep)
            else:
                duration = float(ep.ticks[-1]["t_ms"]) if n else 0.0
            out.append(EpisodeRef(g.number, ep.round, ep.number, ep.kind, ep.status, n, duration, g.label, g.method,
                                  g.practice, ep.end_reason))
    return out


def _games_text(s: SessionRecord) -> str:
    labels = ", ".join(g.label for g in s.games[:6]) + (", …" if len(s.games) > 6 else "")
    return f"games 1-{len(s.games)} ({labels})" if s.games else "no games"


def _episodes_text(rnd: RoundRecord) -> str:
    n = len(rnd.demonstrations)
    demos = f"demonstrations 1-{n}" if n > 1 else ("demonstration 1" if n == 1 else "no demonstrations")
    roll = f" and the rollout {n + 1}" if rnd.rollout is not None else " and no rollout yet"
    return demos + roll


def pick(rnd: RoundRecord, episode: int | str) -> EpisodeRecord | None:
    """Episode ``episode`` (a number from 1, or ``"rollout"``) of the round, or None."""
    if episode == "rollout":
        return rnd.rollout
    eps = rnd.episodes
    if isinstance(episode, int) and 1 <= episode <= len(eps):
        return eps[episode - 1]
    return None


def check_selection(s: SessionRecord, game: int | None = None, round: int | None = None,
                    episode: int | str | None = None) -> None:
    """That each of ``game``, ``round``, ``episode`` that is given exists in the session (a round
    without a game: in some game; an episode without a round: in some round), else a ReplayError."""
    sid = s.session_id
    if game is not None and not 1 <= game <= len(s.games):
        raise ReplayError(f"game {game}: session {sid} has {_games_text(s)}")
    chosen = [s.games[game - 1]] if game is not None else s.games
    rounds = [r for g in chosen for r in g.rounds]
    if round is not None:
        rounds = [r for r in rounds if r.index == round]
        if not rounds:
            if game is not None:
                g = s.games[game - 1]
                have = f"rounds 1-{len(g.rounds)}" if g.rounds else "no rounds yet"
                raise ReplayError(f"round {round}: game {game} ({g.label}) of session {sid} has {have}")
            raise ReplayError(f"round {round}: no game of session {sid} has that round")
    if episode is not None:
        if episode != "rollout" and (not isinstance(episode, int) or episode < 1):
            raise ReplayError(f"episode {episode!r}: give a number from 1, or 'rollout'")
        if not any(pick(r, episode) is not None for r in rounds):
            if game is not None and round is not None:
                raise ReplayError(f"episode {episode}: round {round} of game {game} "
                                  f"({s.games[game - 1].label}) has {_episodes_text(rounds[0])}")
            raise ReplayError(f"episode {episode}: no round of session {sid} has that episode")


def find_episode(s: SessionRecord, game: int, round: int,
                 episode: int | str) -> tuple[GameRecord, RoundRecord, EpisodeRecord]:
    """``(game, round, episode)``, or a ReplayError saying what exists (:func:`check_selection`)."""
    check_selection(s, game, round, episode)
    g = s.games[game - 1]
    rnd = next(r for r in g.rounds if r.index == round)
    ep = pick(rnd, episode)
    assert ep is not None  # check_selection said so
    return g, rnd, ep


def recorded_problem(s: SessionRecord) -> str | None:
    """What makes a session (as :func:`~bibr_tui.records.read.check_record` passed it) unfit to be
    stepped through in its world (a dataset, a replay), in one line, or None: a game whose recorded
    map is not a valid map of its motion model, or a position of an episode (start, a tick, the end)
    that a block cannot take there (off the map or in a wall; recorded positions never are), or a map
    whose blocks are not the game's ``n_blocks``."""
    for game in s.games:
        try:
            world = world_for_record(game.raw)
        except BibrError as exc:  # MapError (a problem a line), MotionError
            return f"game {game.number}: its recorded map is not valid: {str(exc).splitlines()[0]}"
        if world.n_blocks != game.n_blocks:
            return (f"game {game.number}: its recorded map has {world.n_blocks} blocks, the game "
                    f"{game.n_blocks}")
        for r in game.rounds:
            for k, e in enumerate(r.episodes, start=1):
                named = [("start", e.start_positions),
                         *((f"tick {j}", t["positions"]) for j, t in enumerate(e.ticks, start=1)),
                         ("end", e.final_positions)]
                for when, positions in named:
                    for block, pos in enumerate(positions):
                        if not world.fits(tuple(pos)):
                            return (f"game {game.number}, round {r.index}, episode {k}: block {block} at {pos} "
                                    f"({when}) is off the map or in a wall")
    return None
