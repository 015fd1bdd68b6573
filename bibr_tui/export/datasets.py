"""Demonstration datasets for imitation learning: Minari, and an ``.npz`` in ``imitation``'s layout.

Both are built from the session records alone (docs/data-format.md, schema 1 and 2), no environment
is needed at collection time. One episode of a dataset is one recorded episode (a demonstration or a
rollout) with at least one tick; its ``T`` ticks give

- ``observations`` (``T + 1`` rows): the joint state ``[x0, y0, x1, y1]`` (pixels) or
  ``[row0, col0, row1, col1]`` (cells) — the learning code's features (``learning/policy.py``):
  each tick's ``positions``, then the episode's ``final_positions`` (three or four blocks: the ``2N``
  coordinates of every block in block order);
- ``actions`` (``T`` rows): per block, the code of the heading it moved in during that tick
  (:data:`bibr_tui.world.spaces.ACTION_NAMES`: 0 = none, the block stays, 1–4 = up, down, left,
  right). The game latches a heading at a key press and a recorded heading never goes back to
  none, so these codes also replay exactly through :mod:`bibr_tui.env`, whose 0 means "keep the
  heading";
- ``rewards``: −1 for each block not yet home at the tick's start, so an episode's return is
  −(steps₀ + steps₁) of Table I over the recorded ticks (−Σ steps of every block);
- ``terminations``: true on the last step when every block is home; ``truncations``: true on the
  last step otherwise (a demonstration abandoned or timed out; a BIBR demonstration complete with
  the automatic block not home; a rollout that reached its horizon or repeated a state);
- ``infos``: ``t_ms``, the controller of each block (``human``, ``policy``, ``hold``,
  ``arbitrary``, ``done``), ``bumped`` and ``blocked`` of that tick (docs/datasets.md gives the
  alignment of each format).

Demonstrations and rollouts are kept apart: two Minari datasets ``<name>-demos-v0`` and
``<name>-rollouts-v0``, two ``.npz`` files. Every episode carries its metadata (session,
participant, method, map, game, round, status, …: :func:`episode_metadata`).

A dataset holds episodes of one motion model and one number of blocks (its spaces are those of one
shape: ``MultiDiscrete([5] * N)`` and a ``Box`` of ``2N``): games of 2, 3 and 4 blocks are exported
apart (``blocks=``, ``--blocks``), as the two motion models are.

The action codes and the observation bounds are :mod:`bibr_tui.world.spaces`' (the env's too).

Minari and pyarrow are the optional extra ``datasets`` (``pip install 'bibr-tui[datasets]'``); the
``.npz`` needs numpy only. This module imports neither at import time.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bibr_tui.errors import BibrError
from bibr_tui.export.tables import tick_times
from bibr_tui.records.views import EpisodeRecord, GameRecord, RoundRecord, SessionRecord
from bibr_tui.world.motion import get_motion, world_for_record
from bibr_tui.world.spaces import N_ACTIONS, agents_for, check_blocks, encode_actions, position_high

DATASETS_EXTRA = "pip install 'bibr-tui[datasets]'"
#: a dataset name for Minari: ``[namespace/]name`` (the ``-demos-vN`` / ``-rollouts-vN`` tail is ours)
DATASET_NAME_RE = re.compile(r"(?:[A-Za-z0-9][A-Za-z0-9_.-]*/)?[A-Za-z0-9][A-Za-z0-9_.-]*")  # fullmatch, not "$"
PARTS = ("demos", "rollouts")


@dataclass(frozen=True)
class RecordedEpisode:
    """One episode of a session, with the context its dataset rows need (typed views)."""

    session: SessionRecord
    game: GameRecord
    round: RoundRecord
    episode: EpisodeRecord

    @property
    def kind(self) -> str:
        return self.episode.kind

    @property
    def motion(self) -> str:
        return self.game.motion.name

    @property
    def n_blocks(self) -> int:
        return self.game.n_blocks

    @property
    def game_number(self) -> int:
        """1-based, in the order played."""
        return self.game.number

    @property
    def number(self) -> int:
        """Demonstrations: the 1-based attempt in its round; rollouts: 1."""
        return self.episode.attempt


def iter_episodes(sessions: Iterable[dict[str, Any]], *, include_rollouts: bool = True) -> Iterator[RecordedEpisode]:
    """Every episode of ``sessions`` (records as :mod:`bibr_tui.records.read` hands them out) in
    record order: per game, per round, its demonstrations then its rollout."""
    for rec in sessions:
        s = SessionRecord.of(rec)
        for g in s.games:
            for r in g.rounds:
                for e in r.episodes if include_rollouts else r.demonstrations:
                    yield RecordedEpisode(s, g, r, e)


def _done_test(game: GameRecord):
    """``done(agent, position)`` of a recorded game's world (its ``map_rows`` and motion model)."""
    return world_for_record(game.raw).done


def episode_metadata(rec: RecordedEpisode, world_done=None) -> dict[str, Any]:
    """The metadata kept with each dataset episode (JSON values)."""
    s, g, r, e = rec.session, rec.game, rec.round, rec.episode
    done = world_done or _done_test(g)
    final = e.final_positions
    home = [bool(done(i, tuple(final[i]))) for i in g.blocks]
    return {
        "session": s.session_id,
        "participant": s.participant_id,
        "simulated": s.simulated,
        "protocol": s.protocol,
        "condition": s.condition,
        "schema_version": s.schema_version,
        "game": g.number,
        "game_label": g.label,
        "map": g.map,
        "map_sha256": g.map_sha256,
        "motion": rec.motion,
        "n_blocks": g.n_blocks,
        "method": g.method,
        "practice": g.practice,
        "round": r.index,
        "demonstrated_agents": list(r.demonstrated_agents),
        "kind": e.kind,
        "number": rec.number,
        "status": e.status,
        "end_reason": e.end_reason,
        "home": home,
        "ticks": len(e.ticks),
        "tick_ms": s.tick_ms(g),
    }


@dataclass
class EpisodeArrays:
    """One episode as the arrays of both formats (numpy); N the game's blocks (2 in the paper's)."""

    observations: Any  # (T+1, 2N) int64
    actions: Any  # (T, N) int64
    rewards: Any  # (T,) float64
    terminations: Any  # (T,) bool
    truncations: Any  # (T,) bool
    t_ms: Any  # (T,) float64
    controllers: Any  # (T, N) str
    bumped: Any  # (T, N) bool
    blocked: Any  # (T, N) bool
    metadata: dict[str, Any]
    #: the game's recorded grid (the datasets' env is built from it)
    map_rows: tuple[str, ...] = ()

    @property
    def terminated(self) -> bool:
        return bool(self.terminations[-1])


def episode_arrays(rec: RecordedEpisode, world_done=None) -> EpisodeArrays:
    """The arrays of one recorded episode (it must have at least one tick)."""
    import numpy as np

    done = world_done or _done_test(rec.game)
    e = rec.episode
    ticks = e.ticks
    if not ticks:
        raise ValueError("an episode without ticks has no transition")
    blocks = rec.game.blocks
    obs = np.array([[v for p in t["positions"] for v in p] for t in ticks]
                   + [[v for p in e.final_positions for v in p]], dtype=np.int64)
    acts = np.array([encode_actions(t["actions"]) for t in ticks], dtype=np.int64)
    rew = np.array([-float(sum(not done(i, tuple(t["positions"][i])) for i in blocks)) for t in ticks])
    meta = episode_metadata(rec, done)
    all_home = all(meta["home"])
    term = np.zeros(len(ticks), dtype=bool)
    trunc = np.zeros(len(ticks), dtype=bool)
    term[-1] = all_home
    trunc[-1] = not all_home
    return EpisodeArrays(
        observations=obs, actions=acts, rewards=rew, terminations=term, truncations=trunc,
        t_ms=np.array(tick_times(rec.session, rec.game, e), dtype=np.float64),
        controllers=np.array([t["controllers"] for t in ticks], dtype=str).reshape(-1, len(blocks)),
        bumped=np.array([t["bumped"] for t in ticks], dtype=bool),
        blocked=np.array([t["blocked"] for t in ticks], dtype=bool),
        metadata=meta, map_rows=tuple(rec.game.map_rows),
    )


@dataclass
class _Collected:
    parts: dict[str, list[EpisodeArrays]]
    motion: str | None
    skipped: list[dict[str, Any]]
    #: the episodes' number of blocks (None: no episode)
    blocks: int | None = None


class _Shape:
    """The one motion model and number of blocks of a dataset: the given one, or the first episode's
    (an episode of another is then an error: the spaces differ); a given one leaves the others out."""

    def __init__(self, motion: str | None, blocks: int | None):
        if motion is not None:
            get_motion(motion)  # a clear error for an unknown name
        if blocks is not None:
            check_blocks(blocks)
        self.motion, self.blocks = motion, blocks
        self.given = (motion is not None, blocks is not None)
        self.first: dict[str, str] = {}  # "motion" / "blocks" -> the session it was first seen in

    def left_out(self, rec: RecordedEpisode) -> str | None:
        """Why ``rec`` is not in the dataset (None: it is); a BibrError when the sessions mix shapes."""
        if self.given[0] and rec.motion != self.motion:
            return f"motion model {rec.motion}, not {self.motion}"
        if self.given[1] and rec.n_blocks != self.blocks:
            return f"{rec.n_blocks} blocks, not {self.blocks}"
        sid = rec.session.session_id
        if self.motion is None:
            self.motion, self.first["motion"] = rec.motion, sid
        elif rec.motion != self.motion:
            raise BibrError(f"the sessions mix motion models ({self.motion} in {self.first['motion']}, {rec.motion} in "
                            f"{sid}), whose positions are in different units; export one "
                            "motion model at a time (motion='pixels' or motion='cells')")
        if self.blocks is None:
            self.blocks, self.first["blocks"] = rec.n_blocks, sid
        elif rec.n_blocks != self.blocks:
            raise BibrError(f"the sessions mix games of {self.blocks} blocks ({self.first['blocks']}) and of "
                            f"{rec.n_blocks} ({sid}), whose actions and observations differ in shape; export one "
                            "number of blocks at a time (export --blocks N; blocks=N in Python)")
        return None


def _collect(sessions: Iterable[dict[str, Any]], include_rollouts: bool, motion: str | None,
             on_episode: Callable[[RecordedEpisode], None] | None, blocks: int | None = None) -> _Collected:
    shape = _Shape(motion, blocks)
    parts: dict[str, list[EpisodeArrays]] = {p: [] for p in PARTS}
    skipped: list[dict[str, Any]] = []
    dones: dict[tuple[str, tuple[str, ...]], Any] = {}
    env_maps: dict[tuple[str, tuple[str, ...]], str] = {}  # (map name, grid) -> its name in the env's maps
    for rec in iter_episodes(sessions, include_rollouts=include_rollouts):
        if on_episode is not None:
            on_episode(rec)
        where = {"session": rec.session.session_id, "game": rec.game_number, "round": rec.round.index,
                 "kind": rec.kind, "number": rec.number}
        why = shape.left_out(rec)
        if why is not None:
            skipped.append({**where, "reason": why})
            continue
        if not rec.episode.ticks:
            skipped.append({**where, "reason": "no ticks"})
            continue
        key = (rec.motion, tuple(rec.game.map_rows))
        done = dones.get(key)
        if done is None:
            done = dones[key] = _done_test(rec.game)
        arrays = episode_arrays(rec, done)
        arrays.metadata["env_map"] = _env_map(env_maps, rec.game)
        parts["demos" if rec.kind == "demonstration" else "rollouts"].append(arrays)
    return _Collected(parts, shape.motion, skipped, shape.blocks)


def _env_map(names: dict[tuple[str, tuple[str, ...]], str], game: GameRecord) -> str:
    """The game's map's name among the datasets' env maps: its own name, or ``name-<sha256[:8]>`` when
    another grid of the same name came first (two protocols' own maps)."""
    key = (str(game.map), tuple(game.map_rows))
    if key not in names:
        taken = set(names.values())
        names[key] = key[0] if key[0] not in taken else f"{key[0]}-{game.map_sha256[:8]}"
    return names[key]


# --- Minari --------------------------------------------------------------------------------------

def _require_minari():
    try:
        import minari  # noqa: F401
        import pettingzoo  # noqa: F401  (the datasets' env, bibr_tui.env, steps through the PettingZoo env)
        import PIL  # noqa: F401  (minari's arrow storage imports it)
        import pyarrow  # noqa: F401
        from gymnasium import spaces  # noqa: F401
    except ImportError as exc:
        raise BibrError(f"Minari datasets need the optional extra 'datasets' ({exc.name} is not installed): "
                        f"{DATASETS_EXTRA}") from None


def dataset_ids(name: str) -> dict[str, str]:
    """The Minari dataset ids that :func:`export_minari` writes for ``name``: ``study`` →
    ``study-demos-v0`` and ``study-rollouts-v0``; a version given stays: ``bibr/study-v2`` →
    ``bibr/study-demos-v2`` and ``bibr/study-rollouts-v2``."""
    m = re.fullmatch(r"(.*?)(?:-v(\d{1,9}))?", name)
    base, version = (m.group(1), m.group(2) or "0") if m else (name, "0")
    if not DATASET_NAME_RE.fullmatch(base):
        raise BibrError(f"bad dataset name {name!r}: use letters, digits, '_', '.', '-', optionally one "
                        "'namespace/' in front and '-v<version>' at the end (it becomes <name>-demos-v<version> "
                        "and <name>-rollouts-v<version>)")
    return {p: f"{base}-{p}-v{int(version)}" for p in PARTS}


@contextlib.contextmanager
def _datasets_root(root: str | os.PathLike[str] | None):
    """Minari reads its folder from ``MINARI_DATASETS_PATH``; point it at ``root`` for a while."""
    if root is None:
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).expanduser().resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def spaces_for(motion: str, n_blocks: int = 2):
    """``(observation_space, action_space)`` of a Minari dataset: ``Box`` of the joint state (``2N``) and
    ``MultiDiscrete([5] * N)`` (one action code per block)."""
    import numpy as np
    from gymnasium import spaces

    high = np.array(position_high(motion, n_blocks), dtype=np.int64)
    obs = spaces.Box(low=np.zeros(len(high), dtype=np.int64), high=high, shape=(len(high),), dtype=np.int64)
    return obs, spaces.MultiDiscrete([N_ACTIONS] * n_blocks)


def _buffer(ep: EpisodeArrays, episode_id: int):
    import numpy as np
    from minari.data_collector import EpisodeBuffer

    tick_ms = ep.metadata["tick_ms"]
    home = ep.metadata["home"]
    n = len(home)
    # infos[k] describes tick k (the controllers that chose actions[k], its bumps); the last entry
    # belongs to the final observation, which no action follows. One controller key per agent:
    # controller_left / controller_right, or controller_block_0 … with 3 or 4 blocks
    infos: dict[str, Any] = {"t_ms": [*ep.t_ms.tolist(), float(ep.t_ms[-1]) + tick_ms]}
    for i, agent in enumerate(agents_for(n)):
        infos[f"controller_{agent}"] = [*ep.controllers[:, i].tolist(), "done" if home[i] else "none"]
    infos["bumped"] = np.concatenate([ep.bumped, np.zeros((1, n), dtype=bool)])
    infos["blocked"] = np.concatenate([ep.blocked, np.zeros((1, n), dtype=bool)])
    return EpisodeBuffer(id=episode_id, observations=ep.observations, actions=ep.actions,
                         rewards=list(ep.rewards), terminations=list(ep.terminations),
                         truncations=list(ep.truncations), infos=infos)


#: the id and entry point of the datasets' environment (:class:`bibr_tui.env.BibrEnv`; the export does not
#: import it: Minari and ``recover_environment()`` load it by its entry point)
ENV_ID = "bibr_tui/Bibr-v0"
ENV_ENTRY_POINT = "bibr_tui.env:BibrEnv"
_SPACES = ("observations = the joint state of both blocks [x0, y0, x1, y1] (pixels) or [row0, col0, row1, col1] "
           "(cells), actions = one heading code per block (0 none / keep the heading, 1 up, 2 down, 3 left, 4 right)")
#: the same for 3 or 4 blocks ({n}: how many)
_SPACES_N = ("observations = the joint state of the {n} blocks [x0, y0, x1, y1, …] (pixels) or [row0, col0, …] "
             "(cells) in block order, actions = one heading code per block (0 none / keep the heading, 1 up, "
             "2 down, 3 left, 4 right)")


def _who(eps: list[EpisodeArrays]) -> tuple[str, str]:
    """Who made the episodes: ``human``, ``simulated`` or both; and the methods, ``BIBR``, ``joint`` or both."""
    sim = {bool(ep.metadata["simulated"]) for ep in eps}
    who = "human and simulated" if len(sim) > 1 else "simulated" if sim == {True} else "human"
    methods = sorted({ep.metadata["method"] for ep in eps})
    named = " and ".join({"bibr": "BIBR", "joint": "joint", "ibr": "iterated best response by groups"}.get(m, m)
                         for m in methods)
    return who, named


def describe(part: str, eps: list[EpisodeArrays]) -> tuple[str, str]:
    """``(algorithm_name, description)`` of a dataset, true to its episodes: human or simulated
    demonstrators (``bibr-tui simulate``), BIBR or joint demonstrations."""
    who, methods = _who(eps)
    n = len(eps[0].metadata["home"])
    task = "bilateral GridWorld task" if n == 2 else f"GridWorld task of {n} blocks (teaching by groups, bibr-tui)"
    spaces_text = _SPACES if n == 2 else _SPACES_N.format(n=n)
    source = {"human": "people", "simulated": "simulated participants (bibr-tui simulate, docs/simulation.md)",
              "human and simulated": "people and simulated participants (bibr-tui simulate; episode metadata "
                                     "'simulated' says which)"}[who]
    if part == "demos":
        return (f"{who} demonstrations ({methods})",
                f"Demonstrations ({methods}) by {source} of the {task} of Chen et al. (CASE 2017), "
                f"recorded by bibr-tui: {spaces_text}.")
    return (f"Random Forest policies ({methods}) learned from {who} demonstrations",
            f"Rollouts of the Random Forest policies learned ({methods}) from demonstrations by {source} of the "
            f"{task} of Chen et al. (CASE 2017), recorded by bibr-tui: {spaces_text}.")


def env_spec(eps: list[EpisodeArrays], motion: str):
    """The datasets' ``EnvSpec``: ``bibr_tui/Bibr-v0`` with every map of ``eps`` (``maps``, named by
    each episode's ``env_map``; ``map`` the first), the motion model, and ``max_cycles`` no shorter
    than the longest episode nor than any map's rollout horizon."""
    from gymnasium.envs.registration import EnvSpec

    maps: dict[str, list[str]] = {}
    for ep in eps:
        maps.setdefault(ep.metadata["env_map"], list(ep.map_rows))
    from bibr_tui.learning.rollout import horizon_for

    longest = max(len(ep.t_ms) for ep in eps)
    horizon = max(horizon_for(world_for_record({"map_rows": rows, "motion": {"motion": motion}}))
                  for rows in maps.values())
    return EnvSpec(id=ENV_ID, entry_point=ENV_ENTRY_POINT, kwargs={
        "map": eps[0].metadata["env_map"], "motion": motion, "maps": maps, "max_cycles": max(longest, horizon)})


def requirements() -> list[str]:
    """What ``recover_environment()`` needs: this bibr-tui (its rules made the data) and the env's libraries."""
    from bibr_tui import __version__

    return [f"bibr-tui=={__version__}", "gymnasium>=1.0,<2", "pettingzoo>=1.24,<2"]


def export_minari(sessions: Iterable[dict[str, Any]], dataset_id: str, *, include_rollouts: bool = True,
                  motion: str | None = None, root: str | os.PathLike[str] | None = None,
                  author: str | None = None, author_email: str | None = None, code_permalink: str | None = None,
                  on_episode: Callable[[RecordedEpisode], None] | None = None,
                  blocks: int | None = None) -> dict[str, Any]:
    """Write the episodes of ``sessions`` as Minari datasets ``<dataset_id>-demos-v0`` and (with
    ``include_rollouts``) ``<dataset_id>-rollouts-v0`` (:func:`dataset_ids`; a ``-v<N>`` at the end
    of ``dataset_id`` is kept as their version), in the arrow format, without an environment.

    ``motion`` picks the motion model when the sessions mix both (an error otherwise: positions of
    the two are in different units); ``blocks`` (2, 3 or 4) the number of blocks when they mix games
    of several (an error otherwise: the spaces differ in shape). ``root`` is the datasets folder (default: Minari's,
    ``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``). A dataset that exists already is never
    written over. ``on_episode`` is called once per recorded episode (a progress bar).

    Returns a summary: ``{"motion", "blocks", "datasets": {part: {"id", "path", "episodes", "steps"}},
    "skipped": [{session, game, round, kind, number, reason}]}``; a part without episodes is not
    written (``"id": None``)."""
    ids = dataset_ids(dataset_id)
    _require_minari()
    from minari.storage import get_dataset_path

    if not include_rollouts:
        ids.pop("rollouts")
    with _datasets_root(root):
        taken = [i for i in ids.values() if get_dataset_path(i).exists()]
        if taken:
            raise BibrError(f"Minari dataset {taken[0]} exists already in {get_dataset_path()}; "
                            "choose another name (nothing was written)")
        got = _collect(sessions, include_rollouts, motion, on_episode, blocks)
        with _all_or_nothing([get_dataset_path(i) for i in ids.values()]):
            return _write_minari(got, ids, author, author_email, code_permalink)


@contextlib.contextmanager
def _all_or_nothing(made: list[Path]):
    """The datasets ``made`` (folders that do not exist yet) are all written, or none is left: a
    failure (a full disk, an interruption) removes those already begun, and a namespace folder made
    for them with what Minari put in it (``namespace_metadata.json``); the error goes on."""
    parents = {p.parent for p in made if not p.parent.exists()}
    try:
        yield
    except BaseException:
        for path in [*made, *parents]:
            shutil.rmtree(path, ignore_errors=True)
        raise


def _write_minari(got: _Collected, ids: dict[str, str], author: str | None, author_email: str | None,
                  code_permalink: str | None) -> dict[str, Any]:
    """The datasets of :func:`export_minari`, in Minari's datasets folder as it is set now."""
    import minari
    from minari.storage import get_dataset_path

    summary: dict[str, Any] = {"motion": got.motion, "blocks": got.blocks, "datasets": {}, "skipped": got.skipped}
    for part, did in ids.items():
        eps = got.parts[part]
        if not eps:
            summary["datasets"][part] = {"id": None, "path": None, "episodes": 0, "steps": 0}
            continue
        assert got.motion is not None
        obs_space, act_space = spaces_for(got.motion, got.blocks or 2)
        algorithm, description = describe(part, eps)
        with warnings.catch_warnings():
            # the author fields are the caller's to give (--author, …); the eval env is the env
            warnings.filterwarnings("ignore", message=r".*(code_permalink|author|author_email|eval_env)` is set to None")
            ds = minari.create_dataset_from_buffers(
                dataset_id=did, buffer=[_buffer(ep, k) for k, ep in enumerate(eps)],
                env=env_spec(eps, got.motion), observation_space=obs_space, action_space=act_space,
                algorithm_name=algorithm, author=author, author_email=author_email, code_permalink=code_permalink,
                description=description, data_format="arrow", requirements=requirements(),
            )
        ds.storage.update_episode_metadata([ep.metadata for ep in eps], range(len(eps)))
        summary["datasets"][part] = {"id": did, "path": str(get_dataset_path(did)), "episodes": len(eps),
                                     "steps": int(sum(len(ep.t_ms) for ep in eps))}
    return summary


# --- .npz in imitation's layout -----------------------------------------------------------------

#: per-episode metadata kept as one array each in the .npz (``episode_<key>``), besides the JSON
NPZ_EPISODE_KEYS = ("session", "participant", "simulated", "game", "game_label", "map", "motion", "method",
                    "practice", "round", "kind", "number", "status", "end_reason")


def rollouts_path(path: str | os.PathLike[str]) -> Path:
    """Where :func:`export_npz` writes the rollouts of a demonstrations file ``path``."""
    p = _npz_path(path)
    return p.with_name(p.name[: -len(".npz")] + "-rollouts.npz")


def _npz_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path).expanduser()
    return p if p.name.endswith(".npz") else p.with_name(p.name + ".npz")


def npz_arrays(eps: list[EpisodeArrays]) -> dict[str, Any]:
    """The arrays of one ``.npz``: imitation's ``obs, acts, infos, terminal, indices, rews`` (the
    layout its ``imitation.data.serialize.load`` reads), then pickle-free copies of the infos and
    the episodes' metadata."""
    import numpy as np

    lengths = [len(ep.t_ms) for ep in eps]
    infos = np.empty(sum(lengths), dtype=object)
    k = 0
    for ep in eps:
        for j in range(len(ep.t_ms)):
            infos[k] = {"t_ms": float(ep.t_ms[j]), "controllers": ep.controllers[j].tolist(),
                        "bumped": [bool(b) for b in ep.bumped[j]], "blocked": [bool(b) for b in ep.blocked[j]]}
            k += 1
    out: dict[str, Any] = {
        "obs": np.concatenate([ep.observations for ep in eps]),
        "acts": np.concatenate([ep.actions for ep in eps]),
        "infos": infos,
        "terminal": np.array([ep.terminated for ep in eps], dtype=bool),
        "indices": np.cumsum(lengths[:-1], dtype=np.int64),
        "rews": np.concatenate([ep.rewards for ep in eps]),
        # the same infos without pickle (np.load(..., allow_pickle=False) reads these)
        "t_ms": np.concatenate([ep.t_ms for ep in eps]),
        "controllers": np.concatenate([ep.controllers for ep in eps]),
        "bumped": np.concatenate([ep.bumped for ep in eps]),
        "blocked": np.concatenate([ep.blocked for ep in eps]),
        "truncated": np.array([bool(ep.truncations[-1]) for ep in eps], dtype=bool),
        "episode_metadata": np.array(json.dumps([ep.metadata for ep in eps], ensure_ascii=False)),
    }
    for key in NPZ_EPISODE_KEYS:
        vals = [ep.metadata[key] for ep in eps]
        if all(isinstance(v, bool) for v in vals):
            out[f"episode_{key}"] = np.array(vals, dtype=bool)
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            out[f"episode_{key}"] = np.array(vals, dtype=np.int64)
        else:
            out[f"episode_{key}"] = np.array(["" if v is None else str(v) for v in vals], dtype=str)
    return out


def _write_temp(path: Path, arrays: dict[str, Any]) -> Path:
    """``arrays`` as a compressed .npz in a hidden temporary file beside ``path``, flushed to the
    disk; removed again if that fails (a full disk)."""
    import numpy as np

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return Path(tmp)


def _write_new(files: dict[Path, dict[str, Any]]) -> None:
    """Write each ``path: arrays`` as a compressed .npz, all or none: every file is written to a
    temporary file first, then each is linked to its name (never over an existing file); a failure
    anywhere (a full disk) leaves none of them."""
    temps: list[Path] = []
    linked: list[Path] = []
    try:
        for path, arrays in files.items():
            temps.append(_write_temp(path, arrays))
        for path, tmp in zip(files, temps):
            try:
                os.link(tmp, path)  # fails if path exists: nothing is written over
            except FileExistsError:
                raise BibrError(f"{path} exists already; choose another file (nothing was written over)") from None
            linked.append(path)
    except BaseException:
        for path in linked:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
        raise
    finally:
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


def export_npz(sessions: Iterable[dict[str, Any]], path: str | os.PathLike[str], *, include_rollouts: bool = True,
               motion: str | None = None,
               on_episode: Callable[[RecordedEpisode], None] | None = None,
               blocks: int | None = None) -> dict[str, Any]:
    """Write the demonstrations of ``sessions`` to ``path`` (``.npz`` is added if missing) and, with
    ``include_rollouts``, the rollouts to ``<stem>-rollouts.npz`` beside it, in the layout of the
    ``imitation`` library's trajectories (loadable with ``imitation.data.serialize.load``; numpy
    alone reads it). Files that exist are never written over. ``motion`` and ``blocks`` as in
    :func:`export_minari`.

    Returns ``{"motion", "blocks", "files": {part: {"path", "episodes", "steps"}}, "skipped": [...]}``."""
    targets = {"demos": _npz_path(path)}
    if include_rollouts:
        targets["rollouts"] = rollouts_path(path)
    taken = [p for p in targets.values() if p.exists()]
    if taken:
        raise BibrError(f"{taken[0]} exists already; choose another file (nothing was written)")
    got = _collect(sessions, include_rollouts, motion, on_episode, blocks)
    summary: dict[str, Any] = {"motion": got.motion, "blocks": got.blocks, "files": {}, "skipped": got.skipped}
    files: dict[Path, dict[str, Any]] = {}
    for part, target in targets.items():
        eps = got.parts[part]
        if not eps:
            summary["files"][part] = {"path": None, "episodes": 0, "steps": 0}
            continue
        files[target] = npz_arrays(eps)
        summary["files"][part] = {"path": str(target), "episodes": len(eps),
                                  "steps": int(sum(len(ep.t_ms) for ep in eps))}
    _write_new(files)  # both files or neither
    return summary
