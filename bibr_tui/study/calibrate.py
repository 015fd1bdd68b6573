"""``bibr-tui calibrate``: the second participant model's population parameters from recorded key logs.

What a session record holds (docs/data-format.md) and what it tells (docs/simulation.md, *Calibration*).
Only demonstrations that completed are read (one that ran into the time limit is no demonstration of
the task; in the simulator they are the demonstrator caught in a loop of presses).

- **planned turns** — a key that turns a moving block by a right angle, measured against the turning
  window it was meant for: the block's distance, along its way, from the middle of the nearest cell
  whose side opening the key turns into, in ms (2 px per 20 ms tick); at a corner, a key pressed after
  the block came to rest against the wall ahead counts from the tick it was at the middle. The first
  tick the turn can be decided is the later of the tick the block's centre entered that cell and the
  tick after the block's previous key (a correction: the turn is decided after it); a key on that tick
  is *censored* (the press was due then or earlier), and a turn that could be decided only at or past
  the window's middle is not timed (it was aimed at no middle). A turn begun by a wrong first key is
  timed from that key's tick (:func:`_wrong_keys`), and a one-handed turn only while every other block
  holds or is home (:func:`_others_still`: while it moves by its policy, the plan can change on any
  tick). One-handed (BIBR) turns give ``timing_bias_ms``,
  ``timing_sd_ms`` and ``practice_rate`` by maximum likelihood: a press goes out at a whole tick, so a
  measured error has the normal's mass over its tick (N(bias, (sd · n^-rate)²) at the n-th
  demonstration), a censored one the mass below, both divided by the mass inside the window's late
  edge (a later press is not measured), plus a uniform share for presses not aimed at that window.
  Each participant with at least 40 turns is fitted on its own, its own rate too, unless that fit ran
  away (:func:`rate_runaway`: its rate at the model's bound, or its SD at n = 1 outside 1-300 ms; then
  it is fitted at the pooled rate and named on stderr). Then the rates are partially pooled
  (:func:`pooled_partially`): every participant with at least 8 turns has its rate estimated freely, with
  its sampling variance, each is shrunk toward the population's random-effects mean by how little its
  turns tell (an empirical-Bayes shrinkage; a rate that ran away, or turns too little spread over the
  session, tell nothing), and its SD and bias are fitted at the shrunk rate; the population's
  means are the means of those fits, the rate the random-effects mean (a fit of the turns pooled over
  participants is not: its rate, in particular, came out low), or with fewer than 3 rates of finite
  variance the means of the fits with 40 turns, or with fewer than 3 of them the pooled fit's. Joint turns give
  each joint participant's own joint SD (:func:`fit_joint_timing`: a turn of the block focus is not on
  is pressed when focus comes back, a switch cost after the earliest decision, so a participant's turns
  pile up on one tick; every timed joint turn is in the likelihood, decided on the earliest tick, on
  the pile's, later, or aimed at no window, and a press on a tick another block entered a new cell is
  censored there (the joint demonstrator decides again then); the pile's tick is the likelihood's best
  (:func:`pile_search`); a pile is accepted only when this model beats the same
  without a pile by a likelihood-ratio test, and a fit that ran away is no estimate: such a participant
  gives no joint fit of its own, named on stderr), and ``dual_task_sd_ms`` = √(the mean joint SD² - the
  mean one-handed SD² of the own fits) / exp(s²/2), s its spread's default (:func:`_own_dual`); with
  fewer than 3 of either, the pooled joint fit's √(joint SD² - one-handed SD²) (bias and rate fixed;
  the uniform share also takes presses that focus made late);
- **corrections** — one-handed, while the other block holds or is home (so no bump is a deliberate
  wait): the time from the tick a block starts pushing into a wall to the block's next key, one tick
  less (a decision is made at the tick after the one seen); a key within a tick of the onset is no
  reaction to it (the right key after a wrong one, a press already under way). A shifted lognormal by maximum likelihood:
  ``correction_floor_ms``, ``correction_median_ms`` (at the first demonstration; it shrinks with
  practice, the pooled rate) and ``correction_sigma``;
- **wrong keys** — a key that leaves the heading, followed one tick later by the block's key for a
  right angle to the old heading, a third way: ``wrong_turn``, their share of the timed one-handed turns
  (whatever the other block did).
- **routes** — one-handed, while the other block holds or is home: the way chosen in each cell a block
  enters for the first time (the first key there that changed its heading, if it points into a way out;
  else the way it left), among the ways it had, scored as the participant model scores them: ``temperature``'s mean
  and spread by maximum marginal likelihood (each participant's temperature drawn as the model draws
  it, integrated out; a drawn reversal may be called off, the shares carried out fitted with it);
- **attention** — joint play has no tractable likelihood for ``focus_dwell_ms`` and ``switch_cost_ms``
  (the key log shows presses, not where attention was), so they are fitted by indirect inference: four
  summary statistics of joint play (the mean gap between the two hands' presses, the share of gaps
  under 250 ms, bump onsets per demonstration, the share of joint turns more than 60 ms late; each a
  mean over participants of their own) are simulated — joint demonstrations on the maps the
  participants played, by participants drawn from the other parameters' estimates — on a 3 x 3 grid of
  the searched range, a quadratic surface is fitted to each, and the pair whose surfaces are nearest the
  observed statistics (each scaled by its standard error) is the estimate. Both are named not
  identified, with no interval (:data:`ATTENTION_NOTE`: not identified apart from the correction latency,
  nor from each other).

The spreads of ``timing_sd_ms`` and ``timing_bias_ms`` come from each participant's own estimates
(their variance less their sampling variance), that of ``temperature`` from its random-effects fit.
Every interval is a 90 % bootstrap interval over participants (the attention pair gets none), but for the timing SD, bias
and practice rate when they are means of the participants' own fits: Student's t over those fits (for the SD,
Cox's interval of a lognormal mean: :func:`cox_interval`; for a partially pooled rate, the random-effects
mean ± t × its SE); and for the
dual-task SD when it is made from the own fits: Welch's t interval of its difference of mean squares
(:func:`own_dual_interval`); and for ``wrong_turn``: the share's delta-method interval on the log scale with
Student's t (:func:`wrong_turn_interval`). Each own timing fit is the best of a few fixed starts (:func:`fit_own_timing`). The other spreads are not
identified by this calibration (named, with the reason, in its output and the file).
"""

from __future__ import annotations

import bisect
import math
import random
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bibr_tui.errors import CalibrationError
from bibr_tui.study.participant import NAMES, SPECS, Population, format_params
from bibr_tui.world.blocks import KEYMAP

#: a turn key is measured against the window within this many ms of it (half a cell at 2 px per 20 ms)
WINDOW_MS = 150.0
#: bootstrap resamples of the participants (the intervals): 100, as the recovery runs that checked the
#: intervals' coverage used (docs/simulation.md); 200 took calibrate on 30 sessions over its 2 minutes
BOOTSTRAP = 100
#: a participant estimate of its own timing needs at least this many planned turns
MIN_OWN_TURNS = 8
#: ... and of its own practice rate too, this many (else the rate is the pooled fit's)
MIN_OWN_RATE_TURNS = 40
#: ... whose demonstration numbers n have at least this SD of log n: the rate is the SD's slope over
#: log n, not identified by turns all late in a session (a 3-4-block study taught by pairs has its
#: one-handed turns only in a later game: one such participant's own fit gave an SD of 2,328 ms at n = 1;
#: turns over demonstrations 1-10 have 0.7, over 30-45 0.12)
MIN_OWN_RATE_LOG_SD = 0.3

NOT_IDENTIFIED = {
    "focus_dwell_ms": "not identified: too little joint play (its fit needs joint demonstrations of at least "
                      "5 participants with bumps and two-handed presses)",
    "switch_cost_ms": "not identified: as focus_dwell_ms",
    "temperature": "not identified: fewer than 20 one-handed route choices (while the other block holds)",
}
_OPPOSITE = {"up": "down", "down": "up", "left": "right", "right": "left"}
_DELTA = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}


#: what the parameter-recovery runs (docs/simulation.md, *Parameter recovery*) say of an estimate, added to
#: its note: 5 settings x 30 participants, seed 1 (the sessions the estimators were developed on) and a
#: fresh seed 3, after the temperature's choices were read as the way steered and its likelihood got
#: three shares of reversals carried out (issue 22, 2026-12-21); the dual-task SD's also on seed 4, held
#: back until its pile test was made (commit 87ce300); the timing parameters', the dual-task SD's and the
#: practice rate's also on seed 4 again and on seed 5, held back until the practice rate's runaway guard
#: was made (commit 6389e61); every one's on seed 6, held back until the own timing fits searched from
#: several starts and the dual-task SD got its Welch interval (commits 923b35b, fd59984); every one's on seed
#: 7, held back until turns begun by a wrong key were timed from its tick and one-handed turns only while the
#: other block holds or is home (commits d094dc5, 0617e67); every one's on seed 8, held back until wrong_turn's
#: and the timing SD's intervals were made to cover the population (commits f2ba203, 17c97d7); the dual-task
#: SD's on seed 9, held back until its pile tick was chosen by likelihood and the rates partially pooled
#: (commits 3c3a705, b7e8760)
RECOVERY = {
    "timing_sd_ms": "recovery: r 0.97, covered 3/5 on seed 1 (the misses two samples below their population: "
                    "48.8 -> 39.9 for a sample that drew 39.0; 60 -> 52.5 [45.3, 59.6] for 54.3); r 1.00, 5/5 on seed 3; "
                    "r 1.00, 4/5 on seed 4; r 0.99, 4/5 on seed 5 and on the held-back seed 6; r 0.91, 3/5 on the held-back "
                    "seed 7 (48.8 -> 33.1 [28.5, 37.7] for 11 participants who drew 34.8, a one-in-6,700 sample; 26.2 -> 23.0 "
                    "[20.0, 25.9] for a sample of 23.9): not met there, 4/5 with Cox's interval (commit 17c97d7: "
                    "Student's t covered 0.88 of 500 synthetic populations, 50 misses above the truth for 9 below); "
                    "r 0.99, 4/5 on the held-back seed 8 (60 -> 49.8 [44.5, 56.1]: a sample of 54.8, own fits low "
                    "at wide SDs)",
    "timing_bias_ms": "recovery: r 1.00, covered 4/5 on seeds 1 and 3; r 1.00, 5/5 on seed 4; r 0.99, 4/5 on "
                      "seed 5 and on the held-back seed 6; r 1.00, 5/5 on the held-back seed 7; r 1.00, 4/5 on the held-back "
                      "seed 8",
    "dual_task_sd_ms": "recovery (own joint fits with the pile test, else the pooled fit; commits 87ce300, 6389e61, "
                       "and fd59984, the Welch interval): r 0.96, covered 4/5 on seed 1; r 0.98, 5/5 on seed 3; r "
                       "0.90, 5/5 on seed 4; r 0.92, 3/5 on seed 5 (4/5 with the Welch interval); r 0.66, 5/5 on the "
                       "held-back seed 6 (wide "
                       "intervals: 10 -> 31.7 [0, 47.4]); r 0.74, 5/5 on the held-back seed 7 (10 -> 33.6 [0, 50]); "
                       "r 0.85, 3/5 on the held-back seed 8 (47.5 -> 76.1 [52.5, 93.9], 22.5 -> 0 [0, 14.2]); with the "
                       "pile tick by likelihood over every joint turn and the rates partially pooled (commits 3c3a705, "
                       "b7e8760; no joint fit refused) r 0.96, 5/5 on seed 6 and r 0.81, 4/5 on seed 7, and r 0.68, 1/5 "
                       "on the held-back seed 9 (35 -> 56.2 [37.6, 69.9], 10 -> 36.5 [18.5, 48.1]): not met, not "
                       "trustworthy",
    "correction_floor_ms": "recovery: not identified at 30 participants (r -0.71 and -0.35 on seeds 1 and 3, -0.89 "
                           "on seed 6, 0.73 on seed 8; 0 ms in four settings of each, three of seed 8's)",
    "correction_median_ms": "recovery: not identified at 30 participants (r 0.50 and -0.29 on seeds 1 and 3, 0.33 "
                            "on seed 6, 0.62 on seed 8)",
    "correction_sigma": "recovery: not identified at 30 participants (r -0.22 and 0.72 on seeds 1 and 3, -0.42 on "
                        "seed 6, 0.26 on seed 8)",
    "wrong_turn": "recovery: r 0.99, covered 5/5 on seed 1 and 4/5 on seed 3; r 0.97, 5/5 on the held-back seed 6; "
                  "r 0.92, 3/5 on the held-back seed 7 (0.0625 -> 0.0501 [0.0418, 0.0587] for a sample of 0.0524, 0.045 "
                  "-> 0.060 [0.048, 0.071] for 0.0515): not met there, nor with the log-scale t interval (commit f2ba203: "
                  "the percentile bootstrap covered 0.864 of 2,000 synthetic populations, it 0.895); r 0.99, 5/5 on the "
                  "held-back seed 8",
    "practice_rate": "recovery: r 1.00, covered 5/5 on seed 1; r 0.99, 4/5 on seed 3; with the runaway guard "
                     "(commit 6389e61) r 0.99, 5/5 on seed 4 (0.84 before it: 0.3 -> 0.944 [0, 2.16]) and r 0.94, "
                     "4/5 on seed 5; r 0.94, 3/5 on the held-back seed 6 (0.075 -> 0.0176 [0, 0.0494] for a sample "
                     "that drew 0.0698): not met there; with turns begun by a wrong key timed from its tick and one-handed "
                     "turns only while the other block holds or is home (commits d094dc5, 0617e67) the own rates' mean "
                     "error on seeds 5 and 6 went from -0.012 to +0.001, seed 6 (scripts) 5/5, and r 0.94, 5/5 on the "
                     "held-back seed 7 (0.3 -> 0.433 [0.266, 0.6] for a sample of 0.319); r 0.99, 4/5 on the "
                     "held-back seed 8",
    "focus_dwell_ms": "recovery: r 0.94 and 0.73 over the five estimates on seeds 1 and 3 (1,100 for a true 800 on "
                      "both), 0.62 on seed 6, 0.67 on seed 7, 0.34 on seed 8, no interval",
    "switch_cost_ms": "recovery: r 0.91 and 0.72 over the five estimates on seeds 1 and 3 (198 ms for a true 80 on "
                      "seed 3), 0.94 on seed 6, 0.75 on seed 7, 0.27 on seed 8, no interval; with the correction latency at its truth one setting's "
                      "estimate went from 75 to 191 ms for a true 135, with every other parameter at its truth to 174",
    "temperature": "recovery: r 0.98, covered 4/5 on seed 1 (1.18 -> 0.95 for a sample that drew 0.97); r 1.00, "
                   "4/5 on seed 3 (0.2 -> 0.281 [0.216, 0.334] for a sample that drew 0.25); r 0.99, 5/5 on the "
                   "held-back seed 6; r 1.00, 5/5 on the held-back seed 7; r 0.99, 5/5 on the held-back seed 8",
}


@dataclass
class PersonData:
    """What one session holds for calibration."""

    session_id: str
    turns: list[tuple[int, float]] = field(default_factory=list)        # one-handed: (demo n, error ms)
    joint_turns: list[tuple[int, float]] = field(default_factory=list)  # joint: (demo n, error ms)
    # turns pressed on the first tick the block's centre was in the window's cell, the first tick the
    # turn can be decided: censored (the press was due then or earlier); one-handed and joint
    censored: list[tuple[int, float]] = field(default_factory=list)
    joint_censored: list[tuple[int, float]] = field(default_factory=list)
    # every joint turn as (demo n, error ms, the error a press on its earliest decision tick would have,
    # whether another block entered a new cell on the press's tick): the focus-return likelihood
    # (:func:`fit_joint_timing`) needs where each turn could first be decided, and where again
    joint_timed: list[tuple] = field(default_factory=list)
    corrections: list[tuple[int, float]] = field(default_factory=list)  # one-handed: (demo n, latency ms)
    wrong: int = 0  # one-handed turns that began with the wrong key
    # one-handed turns timed whatever the other block did (``turns`` and ``censored`` hold those made while
    # it held or was home: :func:`_others_still`): ``wrong_turn``'s denominator
    timed: int = 0
    tick_ms: float = 20.0
    # joint play, for the attention fit: latencies after bump onsets, gaps between the two hands'
    # presses, and the maps played (map rows -> [the world, joint demonstrations on it])
    joint_corrections: list[float] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)
    joint_onsets: int = 0
    joint_demos: int = 0
    joint_maps: dict = field(default_factory=dict)
    joint_n: list[int] = field(default_factory=list)
    # one-handed route choices while the other block holds or is home: (energies of the options, the
    # index of the one taken, the index of the way back and of the way straight on, -1 for none), for
    # the temperature
    choices: list[tuple[tuple[float, ...], int, int, int]] = field(default_factory=list)
    # what of the session was read only in part, and why (games of 3 or 4 blocks: :data:`N_BLOCKS_LEFT_OUT`)
    left_out: list[str] = field(default_factory=list)

    def timed_turns(self) -> int:
        """``wrong_turn``'s denominator: :attr:`timed`, or for a participant built without it (by hand)
        the turns and censored turns it holds."""
        return self.timed or len(self.turns) + len(self.censored)


# --- reading the records -----------------------------------------------------------------------------------


#: the schema versions with key timing: 2, and 3 (games of 2-4 blocks, teaching by groups; records/store.py)
KEY_TIMING_VERSIONS = (2, 3)
#: what a game of 3 or 4 blocks gives calibration, and what not (docs/simulation.md, *Calibration*)
N_BLOCKS_LEFT_OUT = ("its turn timing (one-handed and two-handed rounds), wrong keys and corrections (while "
                     "every other block holds or is home) are read; left out: its route choices (the group "
                     "demonstrator of 3-4 blocks draws a route by its arrival around the other blocks' predicted "
                     "paths, not by the cost-to-go the temperature's likelihood scores) and its two-handed "
                     "rounds' hand gaps, bumps and late turns (the attention fit's emulator plays the two-block "
                     "joint game)")


def unusable(rec: dict[str, Any]) -> str | None:
    """Why a session record cannot be calibrated from, or None."""
    version = rec.get("schema_version")
    if version not in KEY_TIMING_VERSIONS:
        return ("a version-1 record (no key timing)" if version == 1 else
                f"schema version {version!r} (calibrate reads {' and '.join(map(str, KEY_TIMING_VERSIONS))})")
    games = [g for g in rec.get("games", []) if (g.get("motion") or {}).get("motion") == "pixels"]
    if not games:
        return "no game in the pixel world (the cells model has no turning window)"
    if not any(e.get("keys") for g in games for r in g["rounds"] for e in r["demonstrations"]):
        return "no demonstration with a key log"
    if not any(e.get("keys") and e.get("status") == "complete" for g in games for r in g["rounds"]
               for e in r["demonstrations"]):
        return "no complete demonstration with a key log"
    return None


def extract(rec: dict[str, Any]) -> PersonData:
    """The turns, corrections and wrong keys of one session (module docstring). A round that teaches
    one block is one-handed, one that teaches two (joint play, or teaching by groups of two) two-handed;
    a game of 3 or 4 blocks is read in part (:data:`N_BLOCKS_LEFT_OUT`, named in ``left_out``)."""
    from bibr_tui.world.motion import world_for_record

    out = PersonData(rec["session_id"], tick_ms=float(rec["settings"]["tick_ms"]))
    n = 0
    for k, g in enumerate(rec["games"]):
        pixels = (g.get("motion") or {}).get("motion") == "pixels"
        world = world_for_record(g) if pixels else None
        two = g.get("n_blocks", 2) == 2
        if world is not None and not two:
            out.left_out.append(f"games[{k}] {g['label']!r} ({g['n_blocks']} blocks): {N_BLOCKS_LEFT_OUT}")
        for r in g["rounds"]:
            taught = tuple(r["demonstrated_agents"])
            for ep in r["demonstrations"]:
                n += 1
                if world is not None and ep.get("keys") and ep.get("status") == "complete":
                    _episode(out, world, ep, taught, len(taught) == 2, n, two_blocks=two)
                    if len(taught) == 2 and two:
                        out.joint_maps.setdefault(tuple(g["map_rows"]), [world, 0])[1] += 1
    return out


def _applied(ep: dict[str, Any], agents: tuple[int, ...]) -> list[tuple[float, int, str]]:
    keys = []
    for k in ep["keys"]:
        name = k["key"].lower() if len(k["key"]) == 1 else k["key"]
        if k.get("outcome", "applied") != "applied" or name not in KEYMAP:
            continue
        # a game of 3 or 4 blocks records the block a key steered (its hands take the round's taught
        # blocks); a two-block game's key map says it
        block = k["block"] if "block" in k else KEYMAP[name][0]
        if block in agents:
            keys.append((float(k["t_ms"]), block, KEYMAP[name][1]))
    return keys


def _episode(out: PersonData, world, ep: dict[str, Any], agents: tuple[int, ...], joint: bool, n: int, *,
             two_blocks: bool = True) -> None:
    """One complete demonstration's data into ``out``; ``two_blocks`` False (a game of 3 or 4 blocks):
    without its route choices and two-handed statistics (:data:`N_BLOCKS_LEFT_OUT`)."""
    ticks = ep["ticks"]
    times = [t["t_ms"] for t in ticks]
    keys = _applied(ep, agents)
    wrong = _wrong_keys(world, ticks, times, keys, out.tick_ms)
    last: dict[int, int] = {}  # each block's previous key (not a wrong first one): its tick
    for idx, (t, i, h) in enumerate(keys):
        j = bisect.bisect_right(times, t)
        before = last.get(i, -1)
        if idx not in wrong and 1 <= j < len(ticks) and ticks[j]["actions"][i] == h != ticks[j - 1]["actions"][i]:
            last[i] = j
        if idx in wrong or not 1 <= j < len(ticks) or ticks[j]["actions"][i] != h:
            continue  # a wrong first key, after the last tick, or overridden within its tick
        if idx - 1 in wrong:  # a turn begun by a wrong first key: timed from that key's tick (_wrong_keys)
            j -= 1
        err = _turn_error(world, ticks, j, i, h, out.tick_ms)
        if err is None:
            continue
        earliest = max(_entered(world, ticks, j, i), before + 1)
        early = err - (j - earliest) * out.tick_ms
        if early >= 0:
            continue  # its earliest decision came at or after the window's middle: not aimed at it
        if not joint:
            out.timed += 1
            if not _others_still(ticks, i, earliest - 1, j):
                continue  # another block moved on its own while the turn was due: not timed (_others_still)
        if err == early:
            (out.joint_censored if joint else out.censored).append((n, err))
        else:
            (out.joint_turns if joint else out.turns).append((n, err))
        if joint:
            out.joint_timed.append((n, err, early, _moved(world, ticks, j, i)))
    if not joint:
        out.wrong += len(wrong)
    elif two_blocks:
        _joint_episode(out, ticks, times, keys, agents, n)
    if not joint:
        out.corrections += [(n, lat) for lat in _corrections(ticks, times, keys, agents, out.tick_ms)]
        for i in agents if two_blocks else ():
            out.choices += _route_choices(world, ticks, i, _heading_keys(ticks, times, keys, wrong, i))


def _others_still(ticks: list, i: int, first: int, last: int) -> bool:
    """Whether every block but ``i`` held or was home (``hold``, ``done``) on ticks ``first``..``last``: a
    one-handed turn is timed only then. While the other block moves by its learned policy the demonstrator
    plans around it, and a move of it can change the plan on any tick: the turn is then decided late, at
    or past the window's middle (the participant model's intent due at once, ``due`` 0), and pressed on
    that tick, where calibrate, which cannot see the decision, counts its error from the cell's entry as
    a planned press aimed at the middle (docs/simulation.md, *Parameter recovery*, 2026-12-21, the
    practice rate's low bias: in one seen session 30 of 236 such turns against 0 of 120 with the other
    block held; a participant whose practised SD is 5 ms had presses at +20 to +60 ms from them, and its
    own rate came out 0.05 for a drawn 0.45). The route choices and corrections are read under the same
    condition for the same reason."""
    return all(c in ("hold", "done") for k in range(max(0, first), last + 1)
               for o, c in enumerate(ticks[k]["controllers"]) if o != i)


def _moved(world, ticks: list, j: int, i: int) -> bool:
    """Whether a block other than ``i`` entered a new cell on tick ``j``: the joint demonstrator decides
    again then (:func:`fit_joint_timing`). In K10's decision logs (seed 6's setting 3, seed 7's setting 2;
    docs/simulation.md, *Parameter recovery*, 2026-12-22) 329 of 448 and 168 of 235 turns re-decided and
    pressed on the tick of their decision were pressed on such a tick, and 123 of 9,771 and 103 of 6,778
    other timed joint turns."""
    return any(world.cell_of(tuple(now)) != world.cell_of(tuple(before))
               for o, (now, before) in enumerate(zip(ticks[j]["positions"], ticks[j - 1]["positions"])) if o != i)


def _entered(world, ticks: list, j: int, i: int) -> int:
    """The tick from which block ``i``'s centre has been in the cell it is in after tick ``j``."""
    cell = world.cell_of(tuple(ticks[j]["positions"][i]))
    k = j
    while k > 0 and world.cell_of(tuple(ticks[k - 1]["positions"][i])) == cell:
        k -= 1
    return k


def _joint_episode(out: PersonData, ticks: list, times: list, keys: list, agents: tuple[int, ...], n: int) -> None:
    """A joint demonstration's latencies after bump onsets (each taught block), the gaps between
    consecutive presses of different hands (after the first keys), and its bump onsets."""
    out.joint_demos += 1
    out.joint_n.append(n)
    for i in agents:
        mine = [t for t, a, _ in keys if a == i]
        for j, tk in enumerate(ticks):
            if tk["bumped"][i] and (j == 0 or not ticks[j - 1]["bumped"][i]):
                out.joint_onsets += 1
                k = bisect.bisect_right(mine, times[j] + out.tick_ms)
                if k < len(mine):
                    out.joint_corrections.append(mine[k] - times[j] - out.tick_ms)
    moved = [(t, a) for t, a, _ in keys if t > 0]
    out.gaps += [t2 - t1 for (t1, a1), (t2, a2) in zip(moved, moved[1:]) if a1 != a2]


def _wrong_keys(world, ticks: list, times: list, keys: list, tick_ms: float) -> set[int]:
    """The wrong first keys of timed turns (their indices in ``keys``): a key that left the heading of
    a moving block, followed the next tick by the block's key for a turn at a window (measured as the
    turn would have been from the first key's tick), a third way.

    The turn such a key begins is timed from the wrong key's tick, as if the right key had gone out then
    (:func:`_episode`): the participant model presses the wrong key on the tick its planned offset puts
    the turn on and the right one a tick later (``participant._decide``), so the offset is the first
    key's. Timed at the right key's own tick, as before 2026-12-21, a turn after a reversal came out as
    the mirror image of its offset, 20 ms - offset (the block had moved a step back, and the error is
    read along the reversed heading), and one after a key into the other side was not timed (a turn to
    the reversed heading); the mirror images sat far from a participant's late, practised presses and
    took its practice rate low (docs/simulation.md, *Parameter recovery*, 2026-12-21, the practice
    rate's low bias). ``wrong_turn`` is their share of the timed turns, these among them."""
    out = set()
    for idx, ((t1, i1, h1), (t2, i2, h2)) in enumerate(zip(keys, keys[1:])):
        j = bisect.bisect_right(times, t1)
        if i1 != i2 or not 1 <= j < len(ticks) - 1 or bisect.bisect_right(times, t2) != j + 1:
            continue
        prev = ticks[j - 1]["actions"][i1]
        if prev is not None and h1 not in (prev, h2) and _turn_error(world, ticks, j, i1, h2, tick_ms) is not None:
            out.add(idx)
    return out


def _turn_error(world, ticks: list, j: int, i: int, h: str, tick_ms: float) -> float | None:
    """A right-angle turn of a moving block at tick ``j``: its distance past the middle of the turning
    window it was meant for, in ms (negative: early), or None."""
    prev = ticks[j - 1]["actions"][i]
    if prev is None or prev == h or _OPPOSITE[prev] == h:
        return None
    before, now = ticks[j - 1]["positions"][i], ticks[j]["positions"][i]
    if ticks[j - 1]["blocked"][i]:
        return None
    if ticks[j - 1]["bumped"][i] or before == now:
        return _late_at_a_corner(world, ticks, j, i, h, tick_ms)
    m = world.motion
    centre = (m.cell_px - m.block_px) // 2
    axis = 0 if prev in ("left", "right") else 1  # the coordinate along the way
    sign = 1 if prev in ("right", "down") else -1
    row, col = world.cell_of(tuple(now))
    free = world.map.free
    best = None
    for d in (-1, 0, 1):
        cell = (row, col + d) if axis == 0 else (row + d, col)
        opening = (cell[0] + _DELTA[h][0], cell[1] + _DELTA[h][1])
        if cell not in free or opening not in free:
            continue
        middle = (cell[1] if axis == 0 else cell[0]) * m.cell_px + centre
        e = sign * (now[axis] - middle) / m.step_px * tick_ms
        if best is None or abs(e) < abs(best):
            best = e
    return best if best is not None and abs(best) <= WINDOW_MS else None


def _late_at_a_corner(world, ticks: list, j: int, i: int, h: str, tick_ms: float) -> float | None:
    """A turn at a corner pressed after the block, having passed the window's middle, came to rest
    against the wall ahead: the time since it was at the middle (found going back while it kept its
    heading and moved on from there), or None (not such a turn: e.g. a correction after an early turn,
    which never moved along its heading)."""
    prev = ticks[j - 1]["actions"][i]
    m = world.motion
    axis = 0 if prev in ("left", "right") else 1
    row, col = world.cell_of(tuple(ticks[j]["positions"][i]))
    opening = (row + _DELTA[h][0], col + _DELTA[h][1])
    if opening not in world.map.free:
        return None
    middle = (col if axis == 0 else row) * m.cell_px + (m.cell_px - m.block_px) // 2
    for k in range(j - 1, max(-1, j - 1 - int(WINDOW_MS / tick_ms) - 1), -1):
        if ticks[k]["actions"][i] != prev:
            return None
        pos, nxt = ticks[k]["positions"][i], ticks[k + 1]["positions"][i]
        if pos[axis] == middle and nxt != pos:
            return (j - k) * tick_ms if (j - k) * tick_ms <= WINDOW_MS else None
    return None


def _heading_keys(ticks: list, times: list, keys: list, wrong: set[int], i: int) -> dict[int, str]:
    """Block ``i``'s keys that changed its heading, by the tick they acted on (not a wrong first key,
    nor one overridden within its tick): the ways it was steered, for :func:`_route_choices`."""
    out: dict[int, str] = {}
    for idx, (t, b, h) in enumerate(keys):
        j = bisect.bisect_right(times, t)
        if b != i or idx in wrong or not 0 <= j < len(ticks) or ticks[j]["actions"][i] != h:
            continue
        if j == 0 or ticks[j - 1]["actions"][i] != h:
            out.setdefault(j, h)
    return out


def _route_choices(world, ticks: list, i: int, steered: dict[int, str] | None = None
                   ) -> list[tuple[tuple[float, ...], int, int, int]]:
    """Block ``i``'s way out of each cell it enters for the first time, while the other block holds or
    is home: the options' energies as the participant model scores them (1 + the neighbour's distance
    to the goal - this cell's, around the cells the other covers, + 1 for a turn from the heading it
    came in with), the one taken, and which options are the way back and the way straight on (-1: none;
    :func:`fit_temperature_population` needs them: a drawn reversal may be called off).

    The way taken is the way the block was *steered* in the cell — the first key (``steered``: by the
    tick it acted on, :func:`_heading_keys`) that changed its heading while its centre was in the cell,
    if it points into one of the options — and otherwise (no such key, or a first key into a wall: a
    later key into an option is not looked for) the way it left the cell. A turn pressed too early or
    too late runs into a wall; the participant model's correction comes after the correction latency,
    and if its visit of the cell has run out by then (two cell steps' time) it takes the cheapest way
    instead: the block leaves by a way it did not choose (docs/simulation.md, *Parameter recovery*; on
    the seed-1 recovery run's setting 3, 10 of 51 drawn costly turns left straight on). (An overshoot
    past an opening into the next cell — a turn pressed more than half a cell late — is still read as
    the way it left.)"""
    steered = steered or {}
    grid = world.map
    path: list[tuple] = []  # (cell, heading on entering, the other's cells, tick index)
    for j, tk in enumerate(ticks):
        cell = world.cell_of(tuple(tk["positions"][i]))
        if not path or path[-1][0] != cell:
            if tk["controllers"][1 - i] not in ("hold", "done"):
                path.append((cell, None, None, j))
                continue
            other = frozenset(world.cells_under(tuple(tk["positions"][1 - i])))
            path.append((cell, ticks[j - 1]["actions"][i] if j else None, other, j))
    seen: set = set()
    out = []
    for k in range(len(path) - 1):
        cell, heading, other, entered = path[k]
        nxt = path[k + 1][0]
        key = next((steered[j] for j in range(entered, path[k + 1][3]) if j in steered), None)
        if cell in seen or other is None or cell == grid.goals[i]:
            seen.add(cell)
            continue
        seen.add(cell)
        dist = grid.distances_to(grid.goals[i], frozenset(c for c in other if c != cell))
        here = dist.get(cell)
        if here is None:
            continue
        options, taken, back, ahead = [], None, -1, -1
        if key is not None and (cell[0] + _DELTA[key][0], cell[1] + _DELTA[key][1]) in dist:
            nxt = (cell[0] + _DELTA[key][0], cell[1] + _DELTA[key][1])  # the way steered, not the way out
        for a, (dr, dc) in _DELTA.items():
            n = (cell[0] + dr, cell[1] + dc)
            if n in dist:
                if n == nxt:
                    taken = len(options)
                if heading is not None:
                    back = len(options) if a == _OPPOSITE[heading] else back
                    ahead = len(options) if a == heading else ahead
                options.append(1 + dist[n] - here + (heading is not None and a != heading))
        if taken is not None and len(options) > 1:
            out.append((tuple(float(e) for e in options), taken, back, ahead))
    return out


def fit_temperature(choices: list[tuple[tuple[float, ...], int]]) -> float | None:
    """Maximum likelihood of the softmax temperature from route choices (None: too few choices with
    more than one option, or none ever off the cheapest way)."""
    import numpy as np
    from scipy.optimize import minimize_scalar

    if len(choices) < 20:
        return None
    width = max(len(c[0]) for c in choices)
    energy = np.full((len(choices), width), np.inf)
    taken = np.array([c[1] for c in choices])
    for r, (e, *_) in enumerate(choices):
        energy[r, :len(e)] = np.array(e) - min(e)

    def nll(log_t):
        z = -energy / math.exp(log_t)
        z = z - z.max(axis=1, keepdims=True)
        logp = z[np.arange(len(choices)), taken] - np.log(np.exp(z).sum(axis=1))
        return float(-logp.sum())

    res = minimize_scalar(nll, bounds=(math.log(0.01), math.log(SPECS["temperature"].hi)), method="bounded")
    return math.exp(res.x)


#: Gauss-Hermite nodes for the participants' own temperatures (the random-effects fit)
_NODES = 15


def _choice_kinds(groups: Sequence[Sequence[tuple]]):
    """The distinct route choices — (energies from their least, taken, way back, way straight on; -1:
    none) — and how often each participant made each (participants x kinds)."""
    import numpy as np

    def kind(c):
        back, ahead = c[2:4] if len(c) > 2 else (-1, -1)
        return tuple(x - min(c[0]) for x in c[0]), c[1], back, ahead

    kinds = sorted({kind(c) for g in groups for c in g})
    index = {k: u for u, k in enumerate(kinds)}
    counts = np.zeros((len(groups), len(kinds)))
    for p, g in enumerate(groups):
        for c in g:
            counts[p, index[kind(c)]] += 1
    return kinds, counts


def fit_temperature_population(groups: Sequence[Sequence[tuple]], start: Sequence[float] | None = None
                               ) -> dict[str, Any] | None:
    """Maximum marginal likelihood of the population's temperature — its mean and spread — from each
    participant's route choices: a participant's temperature is drawn as the model draws it (the mean x
    exp(s z - s²/2), z standard normal), the choices are softmax given it, and z is integrated out
    (Gauss-Hermite). A softmax fitted to the choices pooled is not the mean: its choice share e^(-1/T)
    is convex in T at low temperatures and concave at high, so the pooled fit leans to the
    participants who choose most (or least) freely.

    A drawn reversal of a moving block is a correction, pressed after the correction latency, and called
    off if the block has left the cell by then (participant model, 39d08a3): where the way straight on is
    open, the block then goes straight on; at a corner it waits against the wall until the cell's visit
    runs out, and then takes the cheapest way. So a reversal is seen with probability q x its softmax
    share, and the way it falls back on with its own share + (1 - q) x the reversal's; q, the share of
    drawn reversals carried out, is fitted with the temperature, three of them (:func:`_carried_out`:
    they depend on the correction latency, not identified). A choice given as (energies, taken)
    has no way back to call off. ``start``: a fit's ``theta`` to search from, once (a bootstrap
    resample's, from the full data's fit; else three starts). None with fewer than :data:`MIN_PEOPLE`
    participants of at least 10 choices, or fewer than 20 choices in all."""
    groups = [g for g in groups if len(g) >= 10]
    if len(groups) < MIN_PEOPLE or sum(map(len, groups)) < 20:
        return None
    return _fit_temperature(_choice_arrays(groups), groups, start)


def _logsumexp(a, axis: int, keepdims: bool = False):
    """log(sum(exp(a))) along ``axis``, as scipy.special.logsumexp gives it for real arrays with -inf
    entries, at a fraction of its cost per call (the temperature's fits call it some 60,000 times in a
    calibration: 88 of calibrate's 545 s under pyinstrument, 2026-12-21)."""
    import numpy as np

    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    out = np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m
    return out if keepdims else np.squeeze(out, axis=axis)


def _fit_temperature(arrays, groups: Sequence[Sequence[tuple]], start: Sequence[float] | None):
    """:func:`fit_temperature_population` on the choices' arrays (:func:`_choice_arrays`); ``groups``:
    the participants' choices, for the pooled fit the searches start from when ``start`` is None."""
    import numpy as np
    from scipy.optimize import minimize

    energy, taken, back, ahead, fall, counts = arrays
    mixed = back >= 0
    z, w = np.polynomial.hermite_e.hermegauss(_NODES)
    logw = np.log(w / w.sum())
    rows = np.arange(len(taken))
    cheapest_back = mixed & (energy[rows, np.maximum(back, 0)] == 0)

    def nll(theta):
        mean, s = math.exp(theta[0]), math.exp(theta[1])
        q = _carried_out(theta, ahead, cheapest_back)
        temps = np.maximum(mean * np.exp(s * z - s * s / 2), 1e-3)
        a = -energy[None] / temps[:, None, None]
        logp = a - _logsumexp(a, axis=2, keepdims=True)
        p_taken, p_back = np.exp(logp[:, rows, taken]), np.exp(logp[:, rows, np.maximum(back, 0)])
        seen = np.where(mixed & (taken == back), q * p_taken,
                        np.where(mixed & (taken == fall), p_taken + (1 - q) * p_back, p_taken))
        per = counts @ np.log(np.maximum(seen, 1e-300)).T  # participants x nodes
        return float(-_logsumexp(per + logw[None, :], axis=1).sum())

    if start is None:
        pooled = fit_temperature([c for g in groups for c in g]) or 0.5
        starts = [[math.log(pooled), math.log(s0)] + [math.log(q0 / (1 - q0))] * 3
                  for s0, q0 in ((0.1, 0.5), (0.4, 0.5), (0.1, 0.05))]
    else:
        starts = [list(start)]
    best = None
    for x0 in starts:
        res = minimize(nll, x0, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 800})
        if best is None or res.fun < best.fun:
            best = res
    mean = min(SPECS["temperature"].hi, math.exp(best.x[0]))
    return {"mean": mean, "spread": min(2.0, math.exp(best.x[1])), "theta": [float(x) for x in best.x]}



class ChoiceTable:
    """The route choices of a set of participants as :func:`_choice_arrays` gives them, made once, so a
    bootstrap resample's temperature fit (:meth:`fit`) takes its participants' rows of the counts and
    the choices they made instead of building the arrays again (10.7 of calibrate's 545 s under
    pyinstrument). A resample's arrays are then the same as :func:`_choice_arrays` would build from it:
    the same choices in the same order (the kinds no participant of the resample made are left out)."""

    def __init__(self, people: Sequence[PersonData]):
        self.arrays = _choice_arrays([p.choices for p in people]) if any(p.choices for p in people) else None
        self.row = {id(p): k for k, p in enumerate(people)}

    def fit(self, people: Sequence[PersonData], start: Sequence[float] | None = None) -> dict[str, Any] | None:
        """:func:`fit_temperature_population` of ``people`` (each one of the table's)."""
        groups = [p.choices for p in people if len(p.choices) >= 10]
        if self.arrays is None or len(groups) < MIN_PEOPLE or sum(map(len, groups)) < 20:
            return None
        rows = [self.row[id(p)] for p in people if len(p.choices) >= 10]
        *per_kind, counts = self.arrays
        counts = counts[rows]
        made = counts.sum(axis=0) > 0
        return _fit_temperature([x[made] for x in per_kind] + [counts[:, made]], groups, start)


def _carried_out(theta, ahead, cheapest_back):
    """The share of drawn reversals carried out, per choice (:func:`fit_temperature_population`'s
    ``theta[2:5]``): one where the way straight on is open and going back is not the cheapest way, one
    where it is the cheapest, one at a corner. (Two, straight on and corner, read setting 3 of the seed-1
    recovery run at 1.40 for a sample that drew 1.58; split as here, the share carried out came out
    0.20 and 0.36 and the temperature 1.49: docs/simulation.md, *Parameter recovery*.)"""
    import numpy as np

    def share(x):
        return 1 / (1 + np.exp(-np.clip(x, -50, 50)))

    return np.where(ahead >= 0, np.where(cheapest_back, share(theta[4]), share(theta[2])), share(theta[3]))


def _choice_arrays(groups: Sequence[Sequence[tuple]]):
    """The distinct choices of :func:`fit_temperature_population` as arrays: each option's energy (inf
    past its options), the way taken, the way back (a reversal; -1: none), the way straight on (-1: a
    corner), where a called-off reversal falls back on (straight on, or at a corner the cheapest other
    way), and each participant's count of each choice."""
    import numpy as np

    kinds, counts = _choice_kinds(groups)
    width = max(len(k[0]) for k in kinds)
    energy = np.full((len(kinds), width), np.inf)
    for u, k in enumerate(kinds):
        energy[u, :len(k[0])] = k[0]
    taken, back, ahead = (np.array([k[j] for k in kinds]) for j in (1, 2, 3))
    fall = np.array([a if a >= 0 else min((x, j) for j, x in enumerate(e) if j != b)[1] if b >= 0 else -1
                     for e, _, b, a in kinds])
    return energy, taken, back, ahead, fall, counts


def _corrections(ticks: list, times: list, keys: list, agents: tuple[int, ...], tick_ms: float) -> list[float]:
    """Latencies from each bump onset to the block's next key, while every other block holds or is home."""
    out = []
    for i in agents:
        mine = [t for t, a, _ in keys if a == i]
        for j, tk in enumerate(ticks):
            onset = tk["bumped"][i] and (j == 0 or not ticks[j - 1]["bumped"][i])
            if not onset or any(c not in ("hold", "done") for o, c in enumerate(tk["controllers"]) if o != i):
                continue
            k = bisect.bisect_right(mine, times[j] + tick_ms)  # a key within a tick is no reaction to it
            if k < len(mine):
                out.append(mine[k] - times[j] - tick_ms)
    return out


# --- the fits ------------------------------------------------------------------------------------------------


def _share(logit) -> float:
    """A share from its logit, the logit bounded to ±50 (where the logistic is 0 or 1 to the float)."""
    return 1 / (1 + math.exp(-min(50.0, max(-50.0, logit))))


def _joint_sd(log_sd) -> float:
    """A joint fit's SD from its log, the log bounded to -5..8 (an SD of 0.0067 ms to 2,981 ms)."""
    return math.exp(min(8.0, max(-5.0, log_sd)))


def _timing_nll(theta, n, e, c, tick_ms: float, fixed: dict) -> float:
    import numpy as np
    from scipy.special import ndtr

    bias, log_sd, rate, logit_p = theta
    bias = fixed.get("bias", bias)
    rate = fixed.get("rate", rate)
    p = fixed.get("aimed", _share(logit_p))
    sd = math.exp(log_sd) * n ** -rate
    # a press goes out at a whole tick: the error e (a multiple of the tick) is the due moment plus the
    # offset rounded to the tick, so its probability is the normal's mass over that tick. The late side is
    # cut at the window's edge (a later press is not measured); the early side is censored, not cut: a
    # press due before the turn can be decided goes out at once (``c``: the offset was that or less)
    half = tick_ms / 2
    upper = ndtr((e + half - bias) / sd)
    mass = np.where(c, upper, upper - ndtr((e - half - bias) / sd)) / ndtr((WINDOW_MS - bias) / sd)
    dens = p * mass + (1 - p) * tick_ms / (2 * WINDOW_MS)
    return float(-np.log(np.maximum(dens, 1e-300)).sum())


def fit_timing(data: list[tuple[int, float]], tick_ms: float, fixed: dict | None = None,
               censored: Sequence[tuple[int, float]] = (), start: dict[str, float] | None = None) -> dict[str, float]:
    """Maximum likelihood of the planned-turn timing (module docstring): bias, sd, rate, share aimed.
    ``censored``: turns pressed on the first tick they could be decided (the press was due then or
    earlier); ``start``: a fit to start the search from (a bootstrap resample's, from the full data's)."""
    import numpy as np
    from scipy.optimize import minimize

    fixed = fixed or {}
    if len(data) + len(censored) < 3:
        return {}
    both = list(data) + list(censored)
    n = np.array([d[0] for d in both], dtype=float)
    e = np.array([d[1] for d in both], dtype=float)
    c = np.array([False] * len(data) + [True] * len(censored))
    x0 = [float(np.median(e)), math.log(max(5.0, _iqr_sd(sorted(e.tolist())))), 0.05, 2.0]
    if start:
        x0 = [start["bias"], math.log(start["sd"]), start["rate"],
              math.log(max(1e-9, start["aimed"]) / max(1e-9, 1 - start["aimed"]))]
    res = minimize(_timing_nll, x0, args=(n, e, c, tick_ms, fixed), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 2000})
    bias, log_sd, rate, logit_p = res.x
    return {"bias": fixed.get("bias", bias), "sd": math.exp(log_sd), "rate": fixed.get("rate", rate),
            "aimed": fixed.get("aimed", _share(logit_p))}


#: the own timing fit's starts besides the data's own (:func:`fit_own_timing`), from the model, not from
#: recovery figures: an SD at n = 1 of one tick (a press goes out at a whole tick: a normal narrower than
#: that can put nearly every press on one tick, the spike the search falls into from a start under it) and
#: of three (the turning band's ±60 ms), each with the practice rate at the model's lower bound (0: none)
#: and at its default (``SPECS["practice_rate"].mean``); the bias at the errors' median, the share aimed at
#: the data start's
OWN_START_TICKS = (1.0, 3.0)
OWN_START_RATES = (0.0, SPECS["practice_rate"].mean)
#: a later start's end replaces the best so far only when its -log L is lower by more than the search's own
#: tolerance (``fatol``): within it the ends are ties (a rate running away along a flat ridge ends at 6.1
#: from one start and 4.1 from another, -log L equal to 1e-11), and the earlier start, the data's first, is kept
OWN_START_TIE = 1e-4


def timing_nll(fit: dict[str, float], data: Sequence[tuple[int, float]], tick_ms: float,
               censored: Sequence[tuple[int, float]] = ()) -> float:
    """The negative log-likelihood of :func:`fit_timing`'s model at ``fit`` (bias, sd, rate, aimed)."""
    import numpy as np

    both = list(data) + list(censored)
    n = np.array([d[0] for d in both], dtype=float)
    e = np.array([d[1] for d in both], dtype=float)
    c = np.array([False] * len(data) + [True] * len(censored))
    aimed = min(max(fit["aimed"], 1e-12), 1 - 1e-12)
    theta = [fit["bias"], math.log(fit["sd"]), fit["rate"], math.log(aimed / (1 - aimed))]
    return _timing_nll(theta, n, e, c, tick_ms, {})


def fit_own_timing(data: list[tuple[int, float]], tick_ms: float, fixed: dict | None = None,
                   censored: Sequence[tuple[int, float]] = ()) -> dict[str, float]:
    """A participant's own :func:`fit_timing`, the best (lowest -log L) of Nelder-Mead searches from the
    data's start and from the fixed starts :data:`OWN_START_TICKS` × :data:`OWN_START_RATES` (the rates
    only where the rate is free). One start is not enough: a participant whose presses nearly all fall on
    one tick has a spike of SD ~ 0 beside its sane optimum, and the search from an SD under a tick (the
    data start's, from the errors' spread) collapses onto it (docs/simulation.md, *Parameter recovery*:
    three of seed 5's setting 1, SDs at n = 1 of 0.02-0.77 ms where a fit at a fixed rate found 6-10 ms
    with a lower -log L); the runaway guard (:func:`rate_runaway`) stays the last line after it."""
    fixed = fixed or {}
    best = fit_timing(data, tick_ms, fixed, censored=censored)
    if not best:
        return best
    errors = sorted(e for _, e in [*data, *censored])
    bias = errors[len(errors) // 2]
    rates = OWN_START_RATES if "rate" not in fixed else (fixed["rate"],)
    score, aimed = timing_nll(best, data, tick_ms, censored), best["aimed"]
    for ticks in OWN_START_TICKS:
        for rate in rates:
            start = {"bias": bias, "sd": ticks * tick_ms, "rate": rate, "aimed": aimed}
            fit = fit_timing(data, tick_ms, fixed, censored=censored, start=start)
            nll = timing_nll(fit, data, tick_ms, censored)
            if nll < score - OWN_START_TIE:
                best, score = fit, nll
    return best


def _iqr_sd(xs: list[float]) -> float:
    q1, q3 = xs[len(xs) // 4], xs[(3 * len(xs)) // 4]
    return (q3 - q1) / 1.349


#: a joint participant's turns are fitted on their own (:func:`fit_joint_timing`) with at least this many
MIN_JOINT_TURNS = 20


def _joint_arrays(rows: Sequence[tuple], tick_ms: float):
    """A joint participant's turns as arrays, each distinct turn once with its count: demo n, error ms, the
    earliest decision's error ms, ``K`` (its ticks from the earliest decision to the press), ``kmax`` (the
    last tick inside the window), ``moved`` (another block entered a new cell on the press's tick: the
    fourth item of a row, False when a row has three) and the count."""
    import numpy as np

    keyed = np.array([(r[0], r[1], r[2], bool(r[3]) if len(r) > 3 else False) for r in rows], dtype=float)
    rows_u, count = np.unique(keyed, axis=0, return_counts=True)
    n, e, a, moved = rows_u[:, 0], rows_u[:, 1], rows_u[:, 2], rows_u[:, 3] > 0
    k = np.round((e - a) / tick_ms).astype(int)
    kmax = np.floor((WINDOW_MS - a) / tick_ms + 1e-9).astype(int)
    return JointArrays((n, e, a, k, np.maximum(kmax, k), moved, count.astype(float)))


class JointArrays(tuple):
    """:func:`_joint_arrays`' seven arrays, keeping what :func:`_joint_nll` computes of them that no parameter
    changes — the tick's edges, the window's top, the masks of each pile tick ``c``, the SD's scale at each
    practice rate — so that each of a search's evaluations (about 10^5 a participant: :func:`pile_search`)
    does not make them again: the same numbers from the same operations, fewer of them a call."""

    def __new__(cls, arrays: tuple):
        from scipy.special import ndtr

        self = super().__new__(cls, arrays)
        self.ndtr = ndtr
        self._kept: dict = {}
        return self

    def fixed(self, tick_ms: float) -> tuple:
        """The tick's late and early edges (``e`` ± half a tick), the window's top, ``(k == 0) | moved`` and
        ``kmax + 1``."""
        got = self._kept.get(("fixed", tick_ms))
        if got is None:
            _n, e, a, k, kmax, moved, _count = self
            half = tick_ms / 2
            got = self._kept[("fixed", tick_ms)] = (e + half, e - half, a + kmax * tick_ms + half,
                                                     (k == 0) | moved, kmax + 1)
        return got

    def at(self, c: int) -> tuple:
        """The masks and counts of pile tick ``c``: ``k < c``, ``(k == c) | moved``, the later ticks
        ``max(kmax - c, 1)``, ``k > c``, ``k - c - 1``, ``c <= kmax``, ``kmax > c``."""
        got = self._kept.get(c)
        if got is None:
            import numpy as np

            _n, _e, _a, k, kmax, moved, _count = self
            got = self._kept[c] = (k < c, (k == c) | moved, np.maximum(kmax - c, 1), k > c, k - c - 1, c <= kmax,
                                   kmax > c)
        return got

    def scale(self, rate: float):
        """``n ** -rate``: the SD's factor at each turn's demonstration."""
        got = self._kept.get(("rate", rate))
        if got is None:
            got = self._kept[("rate", rate)] = self[0] ** -rate
        return got


def _joint_nll(theta, arrays: tuple, c: int, tick_ms: float, rate: float) -> float:
    """:func:`fit_joint_timing`'s negative log-likelihood of every timed joint turn (``arrays``:
    :func:`_joint_arrays`) at the pile tick ``c`` (0: no pile, nothing returned). ``theta``: bias, log SD,
    and the logits (against the attended share's 0) of the shares returned at ``c``, returned later and
    aimed at no window."""
    import numpy as np

    if not isinstance(arrays, JointArrays):
        arrays = JointArrays(arrays)
    count = arrays[6]
    e_late, e_early, window_top, first_or_moved, span = arrays.fixed(tick_ms)
    before_c, at_c_or_moved, later, after_c, beyond, c_inside, room_after = arrays.at(c)
    ndtr = arrays.ndtr
    bias, log_sd = float(theta[0]), float(theta[1])
    logits = [0.0] + [min(50.0, max(-50.0, float(x))) for x in theta[2:5]]
    top_logit = max(logits) if c else max(0.0, logits[3])
    w = [math.exp(x - top_logit) if c or j in (0, 3) else 0.0 for j, x in enumerate(logits)]
    w0, w1, w2, u = (x / sum(w) for x in w)
    sd = _joint_sd(log_sd) * arrays.scale(rate)
    below = ndtr((e_late - bias) / sd)  # the press due by its tick (censored there)
    mass = below - ndtr((e_early - bias) / sd)  # the normal's mass over its tick
    top = ndtr((window_top - bias) / sd)  # a press inside the window
    attended = np.where(first_or_moved, below, mass)
    returned = np.where(before_c, 0.0, np.where(at_c_or_moved, below, mass))
    # (later: decided on one of the ticks c + 1 .. kmax, each as likely)
    late = np.where(after_c, (below + beyond * mass) / later, 0.0)
    lik = w0 * attended + w1 * returned + w2 * late + u / span
    seen = w0 * top + w1 * np.where(c_inside, top, 0.0) + w2 * np.where(room_after, top, 0.0) + u
    return float(-(count * np.log(np.maximum(lik / seen, 1e-300))).sum())


#: the pile test's level (:func:`pile_test`): the chance that a participant whose turns have no pile is given
#: one anyway, over all the pile ticks the likelihood chose among (Bonferroni)
PILE_LEVEL = 0.01
#: a participant's own joint SD (at n = 1) outside these bounds is no estimate (:func:`runaway`): above, a
#: normal wider than the turning window (the turns the likelihood sees lie inside it) is flat over them and
#: not told from the uniform share; below, every press falls on one tick (1/20 of a tick)
JOINT_SD_BOUNDS = (1.0, 2 * WINDOW_MS)


def _search(args: tuple, c: int, starts: list[list[float]], xatol: float = 1e-3):
    """The best of Nelder-Mead searches of :func:`_joint_nll` at pile tick ``c`` from ``starts``
    (``args``: the arrays, the tick, the rate)."""
    from scipy.optimize import minimize

    best = None
    for x0 in starts:
        res = minimize(_joint_nll, x0, args=(args[0], c, *args[1:]), method="Nelder-Mead",
                       options={"xatol": xatol, "fatol": 10 * xatol / 100, "maxiter": 2000})
        if best is None or res.fun < best.fun:
            best = res
    return best


def _grid(args: tuple, c: int, count: int = 2, shares: Sequence[float] = (-2.2, 0.0, 2.2),
          uniform: Sequence[float] = (-3.0, 0.0)) -> list[list[float]]:
    """The ``count`` best points at pile tick ``c`` of a coarse grid — the bias on every tick from the median
    earliest decision to the window's late edge, SDs of 20-150 ms, the shares returned at ``c`` and later
    about 10 %, 33 % or 66 % (none at ``c`` 0), the uniform share 5 % or 50 % — as starting points: the
    likelihood has a local optimum for a normal narrow enough to take one tick's count, wherever that tick
    is (the pile's too), and a search from a bias near the default does not leave it; none narrower than
    a tick (a search from there falls into such a spike: 600 turns of SD 40 ms half of them piled on tick
    9, at c 9 -log L 1,055 from the spike, 999 from the truth)."""
    import numpy as np

    a, tick_ms = args[0][2], args[1]
    first = float(np.median(a))
    grid = [[first + j * tick_ms, math.log(sd), lb, lb - 1.0, lu]
            for j in range(-1, int((WINDOW_MS - first) / tick_ms) + 2) for sd in (20.0, 60.0, 150.0)
            for lb in ((0.0,) if c == 0 else shares) for lu in uniform]
    return sorted(grid, key=lambda x: _joint_nll(x, args[0], c, *args[1:]))[:count]


def _no_pile(args: tuple, bias0: float):
    """The fit without a pile (every aimed press decided on its earliest tick): the best of searches from
    an SD of 40 ms at ``bias0`` and the two best points of a grid (:func:`_grid`)."""
    return _search(args, 0, [[bias0, math.log(40.0), 0.0, 0.0, -3.0], *_grid(args, 0)])


#: how many candidate pile ticks :func:`pile_search` searches closely (the best by a rough search)
CLOSE_CANDIDATES = 2


def pile_search(rows: Sequence[tuple], tick_ms: float, rate: float = 0.0, bias0: float = -20.0):
    """The pile tick ``c`` of a joint participant's turns by maximum likelihood (:func:`fit_joint_timing`'s
    likelihood, every timed turn in it at every candidate, so the candidates' likelihoods compare), with
    the fit at it and the fit without a pile: ``(c, fit at c, no-pile fit, candidates)``, or None with no
    turn pressed after its earliest decision tick. The candidates are the ticks 1 .. the latest press;
    each is searched roughly (a tolerance of 0.05) from the best of an SD of 40 ms at ``bias0``, the best
    point of a grid (:func:`_grid`) and the no-pile fit with the pile's share at 10 % (unless its SD is
    under half a tick: a spike on one tick, the trap :func:`_grid` names), and the
    :data:`CLOSE_CANDIDATES` best again closely from their rough ends."""
    arrays = _joint_arrays(rows, tick_ms)
    k = arrays[3]
    if not len(k) or int(k.max()) < 1:
        return None
    args = (arrays, tick_ms, rate)
    none = _no_pile(args, bias0)
    b, s, _, _, u = none.x
    plain = [bias0, math.log(40.0), 0.0, -1.0, -3.0]
    rough = {}
    for c in range(1, int(k.max()) + 1):
        starts = [plain, *_grid(args, c, 1, (0.0,), (-3.0,))] + ([[b, s, -2.2, -3.2, u]] if s > math.log(tick_ms / 2) else [])
        rough[c] = _search(args, c, [min(starts, key=lambda x: _joint_nll(x, arrays, c, tick_ms, rate))], 0.05)
    close = {c: _search(args, c, [list(rough[c].x)])
             for c in sorted(rough, key=lambda j: rough[j].fun)[:CLOSE_CANDIDATES]}
    c = min(close, key=lambda j: (close[j].fun, j))
    return c, close[c], none, len(rough)


def switch_ticks(rows: Sequence[tuple], tick_ms: float, rate: float = 0.0, bias0: float = -20.0) -> int | None:
    """The pile tick of :func:`pile_search` (the ticks from a turn's earliest decision to focus's return),
    or None."""
    found = pile_search(rows, tick_ms, rate, bias0)
    return None if found is None else found[0]


def pile_test(candidates: int) -> float:
    """The likelihood ratio (2 × the log-likelihood gained) a pile must reach to be accepted: under no pile
    the shares returned at the pile tick and later are both 0, at the edge of their ranges, so for one
    tick fixed in advance the ratio is ¼χ²₀ + ½χ²₁ + ¼χ²₂ (Self and Liang 1987, two parameters on the
    boundary); :func:`pile_search` chose the tick from the same presses among ``candidates`` ticks, so each
    is tested at :data:`PILE_LEVEL` / ``candidates`` (Bonferroni: the chance that any of them passes by
    chance is at most the level)."""
    from scipy.optimize import brentq
    from scipy.stats import chi2

    level = PILE_LEVEL / max(1, candidates)
    return float(brentq(lambda x: chi2.sf(x, 1) / 2 + chi2.sf(x, 2) / 4 - level, 1e-6, 200.0))


def runaway(fit: dict[str, float], c: int, earliest: float, tick_ms: float) -> str | None:
    """Why a joint fit is no estimate, or None: its SD at a bound (:data:`JOINT_SD_BOUNDS`), its bias
    outside the turning window (the normal's middle where no turn is measured), or its pile past the
    window's late edge for a turn decidable at ``earliest`` ms (the turns' median). (A pile on the window's
    last tick is kept: its later neighbour is not measured, which makes :func:`switch_ticks` read that
    tick more readily, but the likelihood-ratio test does not lean on neighbours; on seed 1's sessions a
    participant's true pile at +140 ms passed it with a ratio of 74.)"""
    lo, hi = JOINT_SD_BOUNDS
    if not lo < fit["sd"] < hi:
        return f"its fit ran away (SD {fit['sd']:.3g} ms, outside {lo:g}-{hi:g})"
    if abs(fit["bias"]) >= WINDOW_MS:
        return f"its fit ran away (bias {fit['bias']:+.4g} ms, outside the turning window's ±{WINDOW_MS:g})"
    if earliest + c * tick_ms > WINDOW_MS:
        return (f"its pile at tick {c} lies past the turning window ({earliest + c * tick_ms:+.0f} ms for the "
                f"median turn, the window's edge +{WINDOW_MS:g})")
    return None


#: a joint participant without a pile beyond chance gets the fit without a pile unless its uniform share (presses
#: aimed at no window) is at least this: presses spread uniformly over the window gave 0.64-0.97 (seeds 0-3 of
#: ``test_presses_spread_uniformly_have_no_pile``), the seen participants of seed 6's and seed 7's setting 4
#: whose piles were refused 0-0.06 (docs/simulation.md, *Parameter recovery*, 2026-12-22)
NO_PILE_AIMLESS = 0.5


def fit_joint_timing(rows: Sequence[tuple], tick_ms: float, rate: float, bias0: float = -20.0) -> dict[str, Any]:
    """One participant's joint-play turn timing by maximum likelihood, every timed joint turn in it, as the
    participant model makes them (``participant.Focus``, ``_decide``). A turn's intent appears on its
    earliest decision tick (the block's centre in the window's cell); it is decided there when focus is
    on its block, and the press goes out at the later of that tick and the due moment + N(bias, (sd ·
    n^-rate)²), to the tick: on the earliest tick the mass below it (censored), on a later tick the
    normal's mass over it (*attended*). When focus is on the other block, its dwell over, the move starts
    that tick and ends ``c`` ticks later (ceil(switch cost / tick)), when the turn is decided: the press
    is at the later of ``c`` and the due moment — no press before ``c``, on ``c`` the mass below it, later
    the mass over its tick (*returned*; ``c`` is the participant's own, one for all its turns). A later
    decision (the dwell not over, focus moving away), or a press aimed at no window, falls anywhere in the
    window: a uniform share over its ticks. And the joint demonstrator decides again when another block
    enters a new cell (its joint cost-to-go changes): a turn so re-decided after its due moment is pressed
    on that tick, so a press on a tick another block entered a new cell is read as censored there in
    either component (the mass below it; the records say which ticks, ``rows``' fourth item). Each
    component is conditioned on its press coming inside the window (a later one is not timed).

    The pile tick ``c`` is chosen by maximum likelihood over the ticks 1 .. the latest press
    (:func:`pile_search`): every candidate's likelihood is of the same turns. The pile is accepted only
    when its likelihood beats the same without it (no turn returned) by :func:`pile_test`; else the fit is
    the one without a pile (``switch_ticks`` 0: in the model focus that comes back before a turn is due
    leaves no pile, and every press is then an attended one's; before 2026-12-22, when the likelihood
    kept only the turns pressed by the pile, such a participant got no fit), unless that fit puts at
    least :data:`NO_PILE_AIMLESS` of the presses in the uniform share (then its normal is of a few
    presses, not of the participant's timing: no fit). The fit must not have run
    away (:func:`runaway`). Else, or with fewer than :data:`MIN_JOINT_TURNS` turns, ``{"refused": why}``:
    the participant gives no joint fit of its own. The SD is the joint one, √(timing
    SD² + dual-task SD²) at n = 1, with the practice rate at ``rate`` (the population's). ``rows``: (demo
    n, error ms, the earliest decision's error ms[, another block entered a new cell on the press's
    tick])."""
    import numpy as np

    if len(rows) < MIN_JOINT_TURNS:
        return {"refused": f"{len(rows)} timed joint turns (at least {MIN_JOINT_TURNS} needed)"}
    found = pile_search(rows, tick_ms, rate, bias0)
    if found is None:
        return {"refused": "no joint turn pressed after its earliest decision tick"}
    c, best, none, candidates = found
    fit = {"bias": float(best.x[0]), "sd": _joint_sd(best.x[1]), "switch_ticks": c,
           "turns": len(rows), "lr": 2 * max(0.0, float(none.fun - best.fun)), "needs": pile_test(candidates)}
    if fit["lr"] < fit["needs"]:  # no pile beyond chance: focus came back before the turns were due
        aimless = _share(float(none.x[4]))  # the uniform share, no pile
        if aimless >= NO_PILE_AIMLESS:
            return {"refused": f"no pile beyond chance (at tick {c}: likelihood ratio {fit['lr']:.3g} against no pile, "
                               f"{fit['needs']:.3g} needed), and without one {aimless:.0%} of its presses aimed at "
                               "no window"} | fit
        fit |= {"bias": float(none.x[0]), "sd": _joint_sd(none.x[1]), "switch_ticks": 0}
    why = runaway(fit, fit["switch_ticks"], float(np.median([r[2] for r in rows])), tick_ms)
    return fit if why is None else {"refused": why} | fit


def own_joint(people: Sequence[PersonData], rate: float, bias0: float,
              refused: dict[str, str] | None = None) -> dict[str, dict[str, float]]:
    """Each participant's own :func:`fit_joint_timing`, by session id (those with enough joint turns and
    an accepted pile); into ``refused`` why each participant with joint turns got none."""
    out = {}
    for p in people:
        if not p.joint_timed:
            continue
        fit = fit_joint_timing(p.joint_timed, p.tick_ms, rate, bias0)
        if "refused" in fit:
            if refused is not None:
                refused[p.session_id] = f"no joint fit of its own (dual_task_sd_ms): {fit['refused']}"
        else:
            out[p.session_id] = fit
    return out


def _own_dual(est: dict[str, float], people: Sequence[PersonData], own_fits: dict, joint_fits: dict) -> bool:
    """The dual-task SD of a sample from the participants' own fits: √(the mean joint SD² of those with a
    joint fit of their own (:func:`own_joint`) - the mean one-handed SD² of those with a timing fit of
    their own rate (:func:`own_timing`)), at least 3 of each, divided by exp(s²/2), s the dual-task SD's
    spread (its default: not identified): that root mean square is mean × exp(s²/2) for values drawn as
    the model draws them (:func:`_mean_of_sd`); True then. Else ``est`` keeps the pooled fit's. (The factorial
    study's joint and BIBR participants are different people: a difference of two samples' means.)"""
    joint = [joint_fits[p.session_id]["sd"] ** 2 for p in people if p.session_id in joint_fits]
    one = [own_fits[p.session_id][0]["sd"] ** 2 for p in people
           if p.session_id in own_fits and own_fits[p.session_id][0]["own_rate"]]
    if len(joint) >= 3 and len(one) >= 3 and "dual_task_sd_ms" in est:
        root = math.sqrt(max(0.0, sum(joint) / len(joint) - sum(one) / len(one)))
        est["dual_task_sd_ms"] = root / math.exp(SPECS["dual_task_sd_ms"].spread ** 2 / 2)
        return True
    return False


def own_dual_interval(people: Sequence[PersonData], own_fits: dict, joint_fits: dict) -> tuple[float, float] | None:
    """The 90 % interval of :func:`_own_dual`'s estimate when it is made from the participants' own fits:
    Welch's t interval of the difference of the two means — the joint participants' own joint SD² and the
    others' own one-handed SD² (k_J and k_O of them, independent draws of the population, each one's own
    sampling error in their spread) — on (k_J, k_O) Welch-Satterthwaite degrees of freedom, its ends taken
    through the estimate's √(·) / exp(s²/2) (monotone: the interval of the difference gives the interval of
    the SD). Not the participant bootstrap: at k_J ≈ 5 its resamples hold fewer than 3 joint fits in about
    one of ten, and those fall back on the pooled fit, another estimator, whose values set the percentile's
    tail (docs/simulation.md, *Parameter recovery*: seed 5's setting 1, [13.0, 38.5] where the resamples of
    the own fits alone give [13.8, 26.0]); and a percentile interval of a mean of 5 is too narrow (z
    against t, as for :func:`own_mean_intervals`). None when :func:`_own_dual` would not use the own fits."""
    from scipy.stats import t as student

    joint = [joint_fits[p.session_id]["sd"] ** 2 for p in people if p.session_id in joint_fits]
    one = [own_fits[p.session_id][0]["sd"] ** 2 for p in people
           if p.session_id in own_fits and own_fits[p.session_id][0]["own_rate"]]
    if len(joint) < 3 or len(one) < 3:
        return None
    parts = []
    for xs in (joint, one):
        m = sum(xs) / len(xs)
        parts.append((m, sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs), len(xs)))
    (mj, vj, kj), (mo, vo, ko) = parts
    se2 = vj + vo
    df = se2 ** 2 / (vj ** 2 / (kj - 1) + vo ** 2 / (ko - 1)) if se2 > 0 else float(kj + ko - 2)
    half = float(student.ppf(0.95, df)) * math.sqrt(se2)
    scale = math.exp(SPECS["dual_task_sd_ms"].spread ** 2 / 2)
    return tuple(math.sqrt(max(0.0, mj - mo + s * half)) / scale for s in (-1, 1))


def fit_correction(data: list[tuple[int, float]], rate: float) -> dict[str, float]:
    """Maximum likelihood of the shifted lognormal — floor, median above it (at n = 1), sigma — plus a
    small uniform share for latencies that are not reactions to the bump (a press already under way)."""
    import numpy as np
    from scipy.optimize import minimize

    if len(data) < 5:
        return {}
    n = np.array([d[0] for d in data], dtype=float)
    x = np.array([d[1] for d in data], dtype=float)
    shrink = rate * np.log(n)
    top = float(x.max()) + 1.0

    def nll(theta):
        floor, mu, sigma = theta[0], theta[1], math.exp(theta[2])
        eps = _share(theta[3])
        y = np.maximum(x - floor, 1e-9)
        logn = np.exp(-(np.log(y) - mu + shrink) ** 2 / (2 * sigma ** 2)) / (y * sigma * math.sqrt(2 * math.pi))
        dens = (1 - eps) * np.where(x > floor, logn, 0.0) + eps / top
        return float(-np.log(dens).sum())

    lo = float(np.percentile(x, 10))
    med = float(np.median(x))
    best = None
    for f0 in (0.5 * lo, 0.8 * lo, 0.95 * lo):  # the floor's likelihood is not smooth: three starts
        x0 = [f0, math.log(max(1.0, med - f0)), math.log(0.5), -3.0]
        res = minimize(nll, x0, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 3000})
        if best is None or res.fun < best.fun:
            best = res
    return {"floor": float(best.x[0]), "median": math.exp(best.x[1]), "sigma": math.exp(best.x[2])}


def _pooled(people: Sequence[PersonData], spreads: dict[str, float] | None = None,
            starts: dict[str, dict] | None = None, choices: ChoiceTable | None = None) -> dict[str, float]:
    """The population means of one sample of participants (and into ``spreads`` the temperature's
    spread, estimated with its mean). ``starts``: the one-handed timing fit is kept there on the first
    call and later calls (bootstrap resamples) start their search from it; ``choices``: the route
    choices of every participant the sample is drawn from (:class:`ChoiceTable`)."""
    tick = people[0].tick_ms if people else 20.0
    one = [t for p in people for t in p.turns]
    out: dict[str, float] = {}
    fit = fit_timing(one, tick, censored=[t for p in people for t in p.censored],
                     start=None if starts is None else starts.get("timing"))
    if fit and starts is not None:
        starts.setdefault("timing", fit)
    if fit:
        out |= {"timing_bias_ms": fit["bias"], "timing_sd_ms": fit["sd"], "practice_rate": max(0.0, fit["rate"])}
        two = [t for p in people for t in p.joint_turns]
        joint = fit_timing(two, tick, {"bias": fit["bias"], "rate": fit["rate"]},
                           censored=[t for p in people for t in p.joint_censored])
        if joint:
            out["dual_task_sd_ms"] = math.sqrt(max(0.0, joint["sd"] ** 2 - fit["sd"] ** 2))
        corr = fit_correction([c for p in people for c in p.corrections], max(0.0, fit["rate"]))
        if corr:
            out |= {"correction_floor_ms": max(0.0, corr["floor"]), "correction_median_ms": corr["median"],
                    "correction_sigma": corr["sigma"]}
        wrong = sum(p.wrong for p in people)
        # the share of the timed turns, those begun by a wrong key among them (:func:`_wrong_keys`)
        timed = sum(p.timed_turns() for p in people)
        out["wrong_turn"] = wrong / max(1, timed)
        start = None if starts is None else starts.get("temperature")
        temperature = (fit_temperature_population([p.choices for p in people], start=start) if choices is None
                       else choices.fit(people, start=start))
        if temperature is not None and starts is not None:
            starts.setdefault("temperature", temperature["theta"])
        if temperature is not None:
            out["temperature"] = temperature["mean"]
            if spreads is not None:
                spreads["temperature"] = temperature["spread"]
    return out


def _mean_of_sd(est: dict[str, float], spreads: dict[str, float]) -> None:
    """The pooled fit's SD is the root of the participants' mean variance, mean × exp(s²/2) for SDs drawn
    as the model draws them (lognormal, log-SD s); the population's mean SD is that / exp(s²/2)."""
    if "timing_sd_ms" in est and "timing_sd_ms" in spreads:
        est["timing_sd_ms"] /= math.exp(spreads["timing_sd_ms"] ** 2 / 2)


def _own_means(est: dict[str, float], people: Sequence[PersonData], own_fits: dict, spreads: dict[str, float]) -> None:
    """The population's mean timing SD, bias and practice rate: the means of the own estimates of the
    participants with enough turns to fit their own rate (:data:`MIN_OWN_RATE_TURNS`; each participant's
    values are drawn with the population's means as their means), with at least 3 of them — partially
    pooled (:func:`pooled_partially`), every participant's fit at its shrunk rate, and the rate the
    random-effects mean of their free rates (:func:`_rate_pool`); else the
    pooled fit, its SD divided by the spread's factor (:func:`_mean_of_sd`)."""
    own = [own_fits[p.session_id][0] for p in people if p.session_id in own_fits]
    own = [f for f in own if f["own_rate"]]
    if len(own) < 3 or "timing_sd_ms" not in est:
        _mean_of_sd(est, spreads)
        return
    est["timing_sd_ms"] = sum(f["sd"] for f in own) / len(own)
    est["timing_bias_ms"] = sum(f["bias"] for f in own) / len(own)
    est["practice_rate"] = max(0.0, sum(f["rate"] for f in own) / len(own))
    pool = _rate_pool(own)
    if pool is not None:
        est["practice_rate"] = max(0.0, pool[0])


def _rate_pool(own: Sequence[dict]) -> tuple[float, float, float] | None:
    """The random-effects pool (:func:`dersimonian_laird`) of partially pooled fits' free rates
    (:func:`pooled_partially`), or None (fits made without it)."""
    if not own or any("rate_var" not in f for f in own):
        return None
    return dersimonian_laird([(f["rate_free"], f["rate_var"]) for f in own])


#: the population means that are means of the participants' own fits, by their key in those fits
OWN_MEANS = {"timing_sd_ms": "sd", "timing_bias_ms": "bias", "practice_rate": "rate"}


def own_mean_intervals(people: Sequence[PersonData], own_fits: dict) -> dict[str, tuple[float, float]]:
    """90 % intervals of the means of the participants' own timing fits (:func:`_own_means`): Student's t
    over those participants (the mean ± t(0.95, k - 1) × their SD / √k), but for the timing SD Cox's
    interval of a lognormal mean (:func:`cox_interval`). The participants are independent
    draws of the population, so this is the interval of a mean of k independent estimates; each one's
    own sampling error (the SD trading off against the rate at a few dozen turns) is in their SD. A
    percentile bootstrap of the same mean is too narrow at k ≈ 15 (by √((k - 1) / k) and z against t:
    about 10 %). Empty with fewer than 3 such participants (the pooled fit is used then)."""
    from scipy.stats import t as student

    own = [own_fits[p.session_id][0] for p in people if p.session_id in own_fits]
    own = [f for f in own if f["own_rate"]]
    if len(own) < 3:
        return {}
    q = float(student.ppf(0.95, len(own) - 1))
    out = {}
    pool = _rate_pool(own)
    if pool is not None:  # partially pooled: the random-effects mean ± t × its SE
        out["practice_rate"] = (max(0.0, pool[0] - q * pool[2]), max(0.0, pool[0] + q * pool[2]))
    for name, key in OWN_MEANS.items():
        if name in out:
            continue
        xs = [float(f[key]) for f in own]
        if name == "timing_sd_ms" and min(xs) > 0:
            out[name] = cox_interval(xs, q)
            continue
        m = sum(xs) / len(xs)
        half = q * math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs))
        lo, hi = m - half, m + half
        out[name] = (max(0.0, lo), max(0.0, hi)) if name == "practice_rate" else (lo, hi)
    return out


def cox_interval(xs: Sequence[float], q: float) -> tuple[float, float]:
    """The interval of the mean of positive values drawn lognormal (Cox's, with Student's ``q`` for z): exp(ȳ
    + S²/2 ± q √(S²/k + S⁴/(2(k - 1)))), ȳ and S² the mean and variance of the k values' logs. The timing
    SD's (:func:`own_mean_intervals`): each participant's SD is drawn lognormal (the model's ``scale``
    draw), so the mean of k ≈ 15 of them is right-skewed, and a sample whose mean fell low has its spread
    low too: a symmetric t interval misses a population above it more often than one below. Participants
    drawn as the simulator draws them, presses from the likelihood's own model, calibrate's own fits
    (docs/simulation.md, *Parameter recovery*, 2026-12-21): the t interval covered the population's mean
    in 441 of 500 populations (0.88), the truth above it 50 times and below 9 (this interval, on the 200 of
    them whose fits were kept: 0.920, 10 and 6, where t gave 0.890, 17 and 5); the draws alone (20,000
    samples) t 0.888, 1,604 above and 626 below, this interval 0.896, 1,258 and 827."""
    k = len(xs)
    logs = [math.log(x) for x in xs]
    m = sum(logs) / k
    s2 = sum((y - m) ** 2 for y in logs) / (k - 1)
    half = q * math.sqrt(s2 / k + s2 * s2 / (2 * (k - 1)))
    return math.exp(m + s2 / 2 - half), math.exp(m + s2 / 2 + half)


def wrong_turn_interval(people: Sequence[PersonData]) -> tuple[float, float] | None:
    """The 90 % interval of ``wrong_turn``, the share of the timed one-handed turns begun by a wrong key
    (:func:`_pooled`: R = Σ wrong / Σ timed over the k participants with timed turns): R × exp(±t(0.95,
    k - 1) × SE / R), SE the ratio's delta-method (linearised) standard error, √(Σ (wrong_i - R
    timed_i)² / ((k - 1) k)) / mean timed. On the log scale, because each participant's wrong-key rate is
    drawn lognormal (the model's ``scale`` draw): the share's sampling distribution is right-skewed, and a
    symmetric interval misses a population above it more often than one below; Student's t, because at k
    ≈ 15 a percentile bootstrap of the share is too narrow (by √((k - 1) / k) and z against t).
    Participants drawn as the simulator draws them, wrong keys binomial over real participants' timed turns
    (docs/simulation.md, *Parameter recovery*, 2026-12-21): the percentile bootstrap over participants
    covered the population's mean in 86.4 % of 2,000 populations (truth above it 178 times, below 94), this
    interval in 89.5 % (122, 87). None with fewer than 3 such participants, or no wrong key at all (the
    bootstrap's interval is kept then)."""
    from scipy.stats import t as student

    rows = [(p.wrong, p.timed_turns()) for p in people]
    rows = [(a, b) for a, b in rows if b]
    k = len(rows)
    if k < 3 or not sum(a for a, _ in rows):
        return None
    share = sum(a for a, _ in rows) / sum(b for _, b in rows)
    mean_timed = sum(b for _, b in rows) / k
    se = math.sqrt(sum((a - share * b) ** 2 for a, b in rows) / ((k - 1) * k)) / mean_timed
    half = float(student.ppf(0.95, k - 1)) * se / share
    return share * math.exp(-half), share * math.exp(half)


def rate_runaway(fit: dict[str, float]) -> str | None:
    """Why a participant's own fit of its practice rate is no estimate of it, or None: the rate at or past
    the model's bound (``SPECS["practice_rate"].hi``, 2: no participant is drawn past it) either way — the
    lower edge, 0, is a value fits scatter around, so a rate a little below it is kept (half the own fits
    of a population at 0 are negative, and refusing them would lift the mean) — or its SD at n = 1 outside
    :data:`JOINT_SD_BOUNDS` (as for a joint fit: wider than the window, flat over the turns it sees; under
    1 ms, every press on one tick). A rate runs away where the SD at the later demonstrations falls under
    a tick's resolution: every press lands on the tick or two its bias puts it on, an SD of 0 fits them as
    well as a few ms, and the likelihood has no bound in the rate (docs/simulation.md, *Parameter
    recovery*: a participant of seed 4's setting 4, drawn rate 0.625, its bias -30 ms between two ticks,
    its turns after the first demonstration 56 and 60 on those two: its own rate 9.13)."""
    hi = SPECS["practice_rate"].hi
    if abs(fit["rate"]) >= hi:
        return f"its fit ran away (rate {fit['rate']:.3g}, at or past the model's ±{hi:g})"
    lo, top = JOINT_SD_BOUNDS
    if not lo < fit["sd"] < top:
        return f"its fit ran away (SD {fit['sd']:.3g} ms at n = 1, outside {lo:g}-{top:g})"
    return None


def own_timing(people: Sequence[PersonData], rate: float,
               refused: dict[str, str] | None = None) -> dict[str, tuple[dict[str, float], int]]:
    """Each participant's own timing estimate, by session id, for those with at least
    :data:`MIN_OWN_TURNS` one-handed turns: its own practice rate too with :data:`MIN_OWN_RATE_TURNS`
    over demonstrations spread as :data:`MIN_OWN_RATE_LOG_SD` says and a fit that did not run away
    (:func:`rate_runaway`), else the rate fixed at ``rate`` (the pooled fit's); into ``refused`` why each
    participant whose own rate ran away got none."""
    out = {}
    for p in people:
        k = len(p.turns) + len(p.censored)
        if k >= MIN_OWN_TURNS:
            logs = [math.log(n) for n, _ in p.turns + p.censored]
            m = sum(logs) / k
            own = k >= MIN_OWN_RATE_TURNS and math.sqrt(sum((x - m) ** 2 for x in logs) / k) >= MIN_OWN_RATE_LOG_SD
            fit = fit_own_timing(p.turns, p.tick_ms, {} if own else {"rate": rate}, censored=p.censored)
            why = rate_runaway(fit) if own and fit else None
            if why is not None:
                own = False
                fit = fit_own_timing(p.turns, p.tick_ms, {"rate": rate}, censored=p.censored)
                if refused is not None:
                    refused[p.session_id] = f"no practice rate of its own: {why}"
            if fit:  # (empty under 3 turns: MIN_OWN_TURNS keeps that from happening here)
                out[p.session_id] = (fit | {"own_rate": own}, len(p.turns) + len(p.censored))
    return out


def rate_variance(fit: dict[str, float], data: Sequence[tuple[int, float]], tick_ms: float,
                  censored: Sequence[tuple[int, float]] = ()) -> float:
    """The sampling variance of a participant's own practice rate: the rate's element of the inverse of
    the observed information (the Hessian of :func:`timing_nll` in bias, log SD and rate, by central
    differences, the share aimed held at its estimate); infinite when that is not positive definite (a
    rate the turns do not bound: turns all late in a session, a fit along a flat ridge)."""
    import numpy as np

    x0 = np.array([fit["bias"], math.log(max(fit["sd"], 1e-9)), fit["rate"]])
    steps = np.array([0.5, 0.01, 0.005])

    def f(x):
        return timing_nll({"bias": x[0], "sd": math.exp(x[1]), "rate": x[2], "aimed": fit["aimed"]}, data, tick_ms,
                          censored)

    h = np.zeros((3, 3))
    for i in range(3):
        for j in range(i, 3):
            di, dj = np.eye(3)[i] * steps[i], np.eye(3)[j] * steps[j]
            h[i, j] = h[j, i] = (f(x0 + di + dj) - f(x0 + di - dj) - f(x0 - di + dj) + f(x0 - di - dj)) / (
                4 * steps[i] * steps[j])
    if not np.all(np.isfinite(h)) or np.any(np.linalg.eigvalsh(h) <= 0):
        return math.inf
    return float(np.linalg.inv(h)[2, 2])


def dersimonian_laird(pairs: Sequence[tuple[float, float]]) -> tuple[float, float, float] | None:
    """The random-effects mean μ, between-participant variance τ² and μ's standard error of estimates with
    sampling variances ``pairs`` ((estimate, variance); those of infinite variance left out), by
    DerSimonian and Laird's method of moments: weights 1 / v give the fixed-effect mean and Cochran's Q,
    τ² = max(0, (Q - (k - 1)) / (Σw - Σw² / Σw)), then weights 1 / (v + τ²) give μ, its SE 1 / √Σ them.
    None with fewer than 3 of finite variance."""
    known = [(r, v) for r, v in pairs if math.isfinite(v) and v > 0]
    if len(known) < 3:
        return None
    w = [1 / v for _, v in known]
    fixed = sum(wi * r for wi, (r, _) in zip(w, known)) / sum(w)
    q = sum(wi * (r - fixed) ** 2 for wi, (r, _) in zip(w, known))
    scale = sum(w) - sum(x * x for x in w) / sum(w)
    tau2 = max(0.0, (q - (len(known) - 1)) / scale) if scale > 0 else 0.0
    wr = [1 / (v + tau2) for _, v in known]
    return sum(wi * r for wi, (r, _) in zip(wr, known)) / sum(wr), tau2, 1 / math.sqrt(sum(wr))


def shrunk_rates(estimates: dict[str, tuple[float, float]]) -> dict[str, float]:
    """Partial pooling of the participants' own practice rates (an empirical-Bayes shrinkage): ``estimates``
    maps a participant to its own rate and that rate's sampling variance v (infinite: no information); the
    population's mean μ and between-participant variance τ² by :func:`dersimonian_laird`; each
    participant's rate (τ² r + v μ) / (τ² + v): its own where its turns tell it well, the population's
    where they tell it little. Empty with fewer than 3 participants of finite variance."""
    pool = dersimonian_laird(list(estimates.values()))
    if pool is None:
        return {}
    mu, tau2, _ = pool
    return {s: mu if not math.isfinite(v) else (tau2 * r + v * mu) / (tau2 + v) for s, (r, v) in estimates.items()}


def pooled_partially(people: Sequence[PersonData], own_fits: dict) -> dict:
    """:func:`own_timing`'s fits with every participant's practice rate partially pooled
    (:func:`shrunk_rates`) and its SD and bias fitted again at that rate: each participant with at least
    :data:`MIN_OWN_TURNS` turns has its own rate estimated freely (its variance from :func:`rate_variance`;
    infinite when the fit ran away, :func:`rate_runaway`, or its demonstrations are too little spread,
    :data:`MIN_OWN_RATE_LOG_SD`), so a participant with fewer than :data:`MIN_OWN_RATE_TURNS` turns counts
    in the population's means by what its turns tell (before 2026-12-22 it did not: with fewer than 3 at 40
    turns the pooled fit stood for all). A participant whose SD at n = 1 at its shrunk rate is outside
    :data:`JOINT_SD_BOUNDS` keeps its fit from ``own_fits``, left out of the means (its presses nearly all
    on one or two ticks, an SD of 0.0007 or 4e-7 ms: no estimate, and in Cox's interval of the mean SD,
    over the logs, it took seed 9's setting 2 to [128, 2e8] ms for an estimate of 12.5; docs/simulation.md,
    *Parameter recovery*, 2026-12-22).
    Every other returned fit is marked ``own_rate`` (it counts in the means)
    and keeps its free rate and that rate's variance (``rate_free``, ``rate_var``): the population's rate
    is their random-effects mean (:func:`_own_means`, :func:`own_mean_intervals`), not the mean of the
    shrunk rates, whose spread is less than the participants'. ``own_fits`` unchanged with fewer than 3
    rates of finite variance."""
    estimates, free = {}, {}
    for p in people:
        if p.session_id not in own_fits:
            continue
        fit, k = own_fits[p.session_id]
        logs = [math.log(n) for n, _ in p.turns + p.censored]
        spread = math.sqrt(sum((x - sum(logs) / k) ** 2 for x in logs) / k) >= MIN_OWN_RATE_LOG_SD
        if not fit["own_rate"]:  # a search of the free rate from the fit at the pooled rate
            fit = fit_timing(p.turns, p.tick_ms, censored=p.censored, start=fit)
        free[p.session_id] = fit
        ok = spread and rate_runaway(fit) is None
        estimates[p.session_id] = (fit["rate"], rate_variance(fit, p.turns, p.tick_ms, p.censored) if ok else math.inf)
    rates = shrunk_rates(estimates)
    if not rates:
        return own_fits
    out = {}
    lo, hi = JOINT_SD_BOUNDS
    for p in people:
        if p.session_id in rates:
            fit = fit_timing(p.turns, p.tick_ms, {"rate": rates[p.session_id]}, censored=p.censored,
                             start=free[p.session_id] | {"rate": rates[p.session_id]})
            if not lo < fit["sd"] < hi:  # no estimate (as :func:`rate_runaway`): left out of the means
                out[p.session_id] = (own_fits[p.session_id][0] | {"own_rate": False}, own_fits[p.session_id][1])
                continue
            out[p.session_id] = (fit | {"own_rate": True, "rate_free": estimates[p.session_id][0],
                                        "rate_var": estimates[p.session_id][1]}, own_fits[p.session_id][1])
    return out


def _spreads(people: Sequence[PersonData], own_fits: dict[str, tuple[dict[str, float], int]]) -> dict[str, float]:
    """Between-participant spreads of the timing bias (ms) and SD (log-SD): the variance of each
    participant's own estimate (``own_fits``: :func:`own_timing`) less its sampling variance (method of
    moments), 0 at least."""
    own = [own_fits[p.session_id] for p in people if p.session_id in own_fits]
    if len(own) < 3:
        return {}
    biases = [f["bias"] for f, _ in own]
    logs = [math.log(f["sd"]) for f, _ in own]
    se_b = sum(f["sd"] ** 2 / k for f, k in own) / len(own)
    se_l = sum(1 / (2 * k) for _, k in own) / len(own)

    def var(xs):
        m = sum(xs) / len(xs)
        return sum((x - m) ** 2 for x in xs) / (len(xs) - 1)

    return {"timing_bias_ms": math.sqrt(max(0.0, var(biases) - se_b)),
            "timing_sd_ms": math.sqrt(max(0.0, var(logs) - se_l))}


# --- the attention parameters: a fit on summary statistics against simulated joint play ---------------------

#: the range of (focus_dwell_ms, switch_cost_ms) searched, and the design at which joint play is
#: simulated for the emulator: its corners and its centre
ATTENTION_GRID = ((100.0, 600.0, 1100.0), (20.0, 220.0, 420.0))
ATTENTION_DESIGN = tuple((d, s) for d in ATTENTION_GRID[0] for s in ATTENTION_GRID[1])
#: simulated participants per grid point, and joint demonstrations of each (the maps drawn in the
#: participants' proportions)
EMULATOR_PEOPLE = 40
EMULATOR_DEMOS = 4


#: the gap between the two hands' presses and the latency after a bump are capped here (a long wait
#: says little of attention, much of the route)
GAP_CAP_MS = 2000.0
#: a gap shorter than this: the second hand's press without a switch between
SHORT_GAP_MS = 250.0


#: a joint turn this late (ms past the window's middle) is past the turning band: focus came back late
LATE_MS = 60.0
#: how many statistics :func:`attention_stats` gives
N_STATS = 4


def attention_stats(people: Sequence[PersonData]) -> list[float] | None:
    """The summary statistics of joint play that the attention parameters move, each a mean over the
    participants of their own mean (so a participant with more demonstrations weighs no more): the
    gap between the two hands' presses (capped), the share of those gaps under 250 ms, bump onsets per
    demonstration, and the share of joint turns pressed past the turning band (more than 60 ms late).
    (Not the latency after a bump: it is mostly the correction latency, whose estimates are the least
    certain, and would carry their error into these.) None with too few data."""
    rows = [r for r in map(_person_stats, people) if r is not None]
    if len(rows) < 3:
        return None
    return [sum(col) / len(rows) for col in zip(*rows)]


def _person_stats(p: PersonData) -> list[float] | None:
    """One participant's own values of :func:`attention_stats`' statistics."""
    turns = [e for _, e in p.joint_turns] + [e for _, e in p.joint_censored]
    if not (p.joint_demos and len(p.gaps) >= 3 and len(turns) >= 5):
        return None
    gaps = [min(g, GAP_CAP_MS) for g in p.gaps]
    return [sum(gaps) / len(gaps), sum(g < SHORT_GAP_MS for g in gaps) / len(gaps), p.joint_onsets / p.joint_demos,
            sum(e > LATE_MS for e in turns) / len(turns)]


def _emulator(people: Sequence[PersonData], means: dict[str, float], seed: int, spreads: dict[str, float],
              jobs: int = 1):
    """Response surfaces (quadratic) of :func:`attention_stats` over (dwell, switch), from joint play
    simulated at the 3 x 3 grid :data:`ATTENTION_DESIGN` on the maps the participants played: each
    simulated demonstration by a participant drawn from the population of the other parameters'
    estimates (the spreads estimated, the others at their defaults), at a demonstration number drawn from
    the participants' own, with common random numbers across the grid. ``jobs`` processes simulate the
    grid's points (each point its own seeded draws: the same surfaces from any number of processes)."""
    import numpy as np

    counts: dict = {}
    for p in people:
        for rows, (world, k) in p.joint_maps.items():
            counts.setdefault(rows, [world, 0])[1] += k
    maps = [counts[rows][0] for rows in sorted(counts)]
    weights = [counts[rows][1] for rows in sorted(counts)]
    ns = [n for p in people for n in p.joint_n] or [1]
    base = {k: min(SPECS[k].hi, max(SPECS[k].lo, v)) for k, v in means.items()}
    size = (EMULATOR_PEOPLE, EMULATOR_DEMOS)
    tasks = [(maps, weights, ns, people[0].tick_ms, base, spreads, dwell, switch, seed, size)
             for dwell, switch in ATTENTION_DESIGN]
    if jobs <= 1:
        points = list(map(_emulate_point, tasks))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=mp.get_context("spawn")) as pool:
            points = list(pool.map(_emulate_point, tasks))
    xs = [_features(dwell, switch) for (dwell, switch), pt in zip(ATTENTION_DESIGN, points) if pt is not None]
    if len(xs) < len(ATTENTION_DESIGN):
        return None
    coef, *_ = np.linalg.lstsq(np.array(xs), np.array([pt[0] for pt in points]), rcond=None)
    return coef, np.mean(np.array([pt[1] for pt in points]), axis=0)


def _emulate_point(task) -> tuple[list[float], list[float]] | None:
    """:func:`_emulator`'s simulated joint play at one (dwell, switch) of the grid: its statistics and
    their standard errors, or None with too few data."""
    from bibr_tui.study.game import Game
    from bibr_tui.study.participant import person_demonstration

    maps, weights, ns, tick, base, spreads, dwell, switch, seed, (n_people, n_demos) = task
    pop = Population.of(base | {"focus_dwell_ms": dwell, "switch_cost_ms": switch}, spreads)
    rng = random.Random(seed)
    emulated = []
    for _ in range(n_people):
        person, pd = pop.draw(rng), PersonData("emulator", tick_ms=tick)
        for _ in range(n_demos):
            world = rng.choices(maps, weights)[0]  # the maps in the participants' proportions
            n = ns[rng.randrange(len(ns))]
            ep = person_demonstration(Game(world, "joint", label="e", seed=seed, index=1),
                                      rng.randrange(1 << 30), person, n=n, tick_ms=tick)
            if ep.status == "complete":  # as extract reads the records
                _episode(pd, world, _light_record(ep), (0, 1), True, n)
        emulated.append(pd)
    stats = attention_stats(emulated)
    return None if stats is None else (stats, _stats_se(emulated))


def _light_record(ep) -> dict[str, Any]:
    """What :func:`_episode` reads of a joint demonstration's record (its ticks and keys), made from the
    episode without :meth:`~bibr_tui.world.episode.Episode.to_json`'s lists: the ticks' tuples as they
    are (47 of calibrate's 545 s under pyinstrument went into to_json for the emulator, 2026-12-21).
    :func:`_episode` of a joint demonstration compares a tick's positions only with another tick's, so
    it reads the same from either (``test_the_emulator_s_light_record_reads_as_the_record``)."""
    ticks = [{"t_ms": t.t_ms, "positions": t.positions, "actions": t.actions, "controllers": t.controllers,
              "bumped": t.bumped, "blocked": t.blocked} for t in ep.ticks]
    return {"ticks": ticks, "keys": list(ep.keys or [])}


def _stats_se(people: Sequence[PersonData]) -> list[float]:
    """The standard errors of :func:`attention_stats` (the SD of the participants' own values / √n)."""
    import numpy as np

    per = [_person_stats(p) for p in people]
    per = [x for x in per if x is not None]
    if len(per) < 2:
        return [0.0] * N_STATS
    return list(np.std(np.array(per), axis=0, ddof=1) / math.sqrt(len(per)))


def _features(dwell: float, switch: float) -> list[float]:
    d, s = dwell / 1000, switch / 1000
    return [1.0, d, s, d * s, d * d, s * s]


def _solve_attention(coef, obs: list[float], scale: list[float]) -> tuple[float, float]:
    """The (dwell, switch) within the grid's range whose emulated statistics are nearest ``obs``."""
    import numpy as np
    from scipy.optimize import minimize

    lo = (ATTENTION_GRID[0][0], ATTENTION_GRID[1][0])
    hi = (ATTENTION_GRID[0][-1], ATTENTION_GRID[1][-1])
    o, sc = np.array(obs), np.maximum(np.array(scale), 1e-9)

    def loss(x):
        pred = np.array(_features(x[0], x[1])) @ coef
        return float((((pred - o) / sc) ** 2).sum())

    # the loss (quartic: it may have more than one minimum) on a 51 x 41 grid of the range, then a local
    # search from the grid's best point
    d, w = np.meshgrid(np.linspace(lo[0], hi[0], 51), np.linspace(lo[1], hi[1], 41))
    d, w = d.ravel() / 1000, w.ravel() / 1000
    feats = np.stack([np.ones_like(d), d, w, d * w, d * d, w * w], axis=1)
    k = int(np.argmin((((feats @ coef - o) / sc) ** 2).sum(axis=1)))
    res = minimize(loss, [d[k] * 1000, w[k] * 1000], method="L-BFGS-B", bounds=list(zip(lo, hi)))
    return float(res.x[0]), float(res.x[1])


def fit_attention(people: Sequence[PersonData], means: dict[str, float], samples: list[list[PersonData]],
                  seed: int, spreads: dict[str, float] | None = None, jobs: int = 1) -> dict[str, float] | None:
    """Dwell and switch cost by indirect inference (module docstring): the point estimate only. The
    participant bootstrap ``samples`` scale the statistics; no interval is given (:data:`ATTENTION_NOTE`)."""
    import numpy as np

    obs = attention_stats(people)
    if obs is None or sum(1 for p in people if p.joint_demos) < MIN_PEOPLE:
        return None
    boot = [st for st in (attention_stats(smp) for smp in samples) if st is not None]
    if len(boot) < 10:
        return None
    emulator = _emulator(people, means, seed, spreads or {}, jobs)
    if emulator is None:
        return None
    coef, emu_se = emulator
    scale = list(np.hypot(np.std(np.array(boot), axis=0), emu_se))
    dwell, switch = _solve_attention(coef, obs, scale)
    return {"focus_dwell_ms": dwell, "switch_cost_ms": switch}


#: the note of an attention estimate (docs/simulation.md, *Parameter recovery*): the fit holds every other
#: parameter at its estimate, the correction latency's too, which is not identified, and the emulated
#: back-offs wait that latency; with it at its truth one setting's switch cost went from 75 to 191 ms (true
#: 135), with everything else at its truth to 174 ms and the dwell to 167 (true 350). So the pair is not
#: identified apart from the correction latency, nor the dwell from the switch cost, and a resampling
#: interval that holds the others fixed would be a pretend one: none is given.
ATTENTION_NOTE = ("not identified separately from the correction latency (not identified itself) and from each "
                  "other: no interval; the estimate, kept for simulate, is indirect inference on joint play's "
                  "hand gaps, bumps and late turns with the other parameters at their estimates")


@dataclass
class Calibration:
    """Estimates (population means and spreads) with 90 % intervals, and what is not identified."""

    means: dict[str, float]
    spreads: dict[str, float]
    intervals: dict[str, dict[str, tuple[float, float]]]
    notes: dict[str, str]
    sessions: int
    skipped: list[tuple[str, str]]
    #: (session file, what of it was left out and why): games of 3 or 4 blocks, read in part
    left_out: list[tuple[str, str]] = field(default_factory=list)
    #: the parameters estimated from the data (the others are at their defaults)
    estimated: set[str] = field(default_factory=set)
    #: session id -> why that participant's joint turns gave no joint fit of its own (:func:`own_joint`)
    refused: dict[str, str] = field(default_factory=dict)
    #: session id -> why that participant's own practice rate was refused (:func:`own_timing`)
    rate_refused: dict[str, str] = field(default_factory=dict)

    def population(self) -> Population:
        return Population.of({n: min(SPECS[n].hi, max(SPECS[n].lo, v)) for n, v in self.means.items()},
                             self.spreads)

    def params_text(self, source: str) -> str:
        return format_params(self.population(), source=source, intervals=self.intervals, notes=self.notes)


#: the fewest participants behind an estimate for it to get an interval
MIN_PEOPLE = 5


def contributors(people: Sequence[PersonData], name: str) -> int:
    """How many participants contribute data to parameter ``name``'s estimate."""
    if name == "dual_task_sd_ms":
        return sum(1 for p in people if p.joint_turns)
    if name.startswith("correction_"):
        return sum(1 for p in people if p.corrections)
    if name == "temperature":
        return sum(1 for p in people if p.choices)
    if name in ("focus_dwell_ms", "switch_cost_ms"):
        return sum(1 for p in people if p.joint_demos)
    return sum(1 for p in people if p.turns)


def _joint_said(own: bool, fits: int, refused: int) -> str | None:
    """What the dual-task SD's note says of the joint participants' own fits (:func:`own_joint`)."""
    if not fits and not refused:
        return None
    if own:
        return f"from {fits} joint participants' own fits ({refused} refused: named on stderr)"
    return (f"the pooled joint fit: {fits} joint participant(s) with a fit of their own, 3 needed ({refused} "
            "refused: named on stderr)")


def _rate_said(own_fits: dict, refused: dict[str, str]) -> str | None:
    """What the practice rate's note says of the participants' own rates (:func:`own_timing`), when any
    was refused."""
    if not refused:
        return None
    kept = sum(1 for f, _ in own_fits.values() if f["own_rate"])
    if any("rate_var" in f for f, _ in own_fits.values()):  # partially pooled (:func:`pooled_partially`)
        return (f"{len(refused)} participant(s)' own rate ran away (named on stderr; each refitted at the population's "
                f"rate, by partial pooling), {kept} in the means")
    return (f"{len(refused)} participant(s)' own rate ran away (named on stderr, refitted at the pooled rate, "
            f"left out of the means), {kept} kept")


def _notes(notes: dict[str, str], people: Sequence[PersonData], pooled: dict[str, float], intervals: dict,
           spreads: dict[str, float], said_first: dict[str, str]) -> None:
    """Each parameter's note into ``notes``: why it is not identified, or what stands behind it, what
    ``said_first`` says of it, and what the recovery runs said of it (:data:`RECOVERY`)."""
    notes |= {n: why for n, why in NOT_IDENTIFIED.items() if n not in pooled}
    for name in NAMES:
        if name not in pooled and name not in notes:
            notes[name] = "not identified: too few usable presses in these sessions"
        elif name in pooled and "mean" not in intervals.get(name, {}) and notes.get(name) != ATTENTION_NOTE:
            notes[name] = (f"estimated from {contributors(people, name)} participant(s) only: no interval "
                           f"(at least {MIN_PEOPLE} needed)")
        elif name in pooled and name not in spreads:
            notes.setdefault(name, "mean estimated; spread not identified (kept at its default)")
    said = dict(RECOVERY)
    for name, first in said_first.items():
        said[name] = f"{first}; {said[name]}"
    for name, text in said.items():
        if name in pooled:
            notes[name] = f"{notes[name]}; {text}" if name in notes else text


def calibrate_people(people: Sequence[PersonData], *, seed: int = 0, bootstrap: int = BOOTSTRAP,
                     skipped: Sequence[tuple[str, str]] = (), jobs: int = 1) -> Calibration:
    """Estimates from the participants' data, with bootstrap intervals over participants; ``jobs``
    processes simulate the attention fit's joint play (the same estimates from any number)."""
    fitted: dict[str, float] = {}
    starts: dict[str, dict] = {}
    choices = ChoiceTable(people)
    pooled = _pooled(people, fitted, starts, choices)
    rate_refused: dict[str, str] = {}
    own_fits = own_timing(people, pooled.get("practice_rate", 0.0), rate_refused)
    own_fits = pooled_partially(people, own_fits)  # fitted once; resampled below
    spreads = _spreads(people, own_fits) | fitted
    _own_means(pooled, people, own_fits, spreads)
    refused: dict[str, str] = {}
    joint_fits = own_joint(people, pooled.get("practice_rate", 0.0), pooled.get("timing_bias_ms", 0.0), refused)
    own_dual = _own_dual(pooled, people, own_fits, joint_fits)  # fitted once; resampled below
    said = {n: t for n, t in (("dual_task_sd_ms", _joint_said(own_dual, len(joint_fits), len(refused))),
                              ("practice_rate", _rate_said(own_fits, rate_refused))) if t is not None}
    rng = random.Random(seed)
    draws: dict[tuple[str, str], list[float]] = {}
    samples = []
    for _ in range(bootstrap):
        sample = [people[rng.randrange(len(people))] for _ in people]
        samples.append(sample)
        fitted = {}
        est = _pooled(sample, fitted, starts, choices)
        sp = _spreads(sample, own_fits) | fitted
        _own_means(est, sample, own_fits, sp)
        _own_dual(est, sample, own_fits, joint_fits)
        for name, v in est.items():
            draws.setdefault((name, "mean"), []).append(v)
        for name, v in sp.items():
            draws.setdefault((name, "spread"), []).append(v)
    intervals: dict[str, dict[str, tuple[float, float]]] = {}
    for (name, what), xs in draws.items():
        if len(xs) < bootstrap // 2 or contributors(people, name) < MIN_PEOPLE:
            continue  # too few participants behind it for a resampling interval
        xs.sort()
        intervals.setdefault(name, {})[what] = (xs[int(0.05 * (len(xs) - 1))], xs[int(math.ceil(0.95 * (len(xs) - 1)))])
    for name, iv in own_mean_intervals(people, own_fits).items():
        if name in intervals:
            intervals[name]["mean"] = iv
    wrong = wrong_turn_interval(people)
    if wrong is not None and "wrong_turn" in intervals:
        intervals["wrong_turn"]["mean"] = wrong
    dual = own_dual_interval(people, own_fits, joint_fits) if own_dual else None
    if dual is not None and "dual_task_sd_ms" in intervals:
        intervals["dual_task_sd_ms"]["mean"] = dual
    notes: dict[str, str] = {}
    attention = fit_attention(people, {n: pooled.get(n, SPECS[n].mean) for n in NAMES}, samples, seed, spreads,
                              jobs)
    if attention is not None:
        pooled |= attention
        notes |= {name: ATTENTION_NOTE for name in attention}
    _notes(notes, people, pooled, intervals, spreads, said)
    means = {n: pooled.get(n, SPECS[n].mean) for n in NAMES}
    return Calibration(means, spreads, intervals, notes, len(people), list(skipped), estimated=set(pooled),
                       refused=refused, rate_refused=rate_refused)


def calibrate_dirs(data_dirs: Iterable[Path], *, seed: int = 0, bootstrap: int = BOOTSTRAP,
                   on_skip: Callable[[str, str], None] | None = None,
                   on_part: Callable[[str, str], None] | None = None, jobs: int = 1) -> Calibration:
    """:func:`calibrate_people` on every usable session of the data dirs; CalibrationError if none.
    ``on_skip``: told each session skipped and why; ``on_part``: each part of a session left out and why."""
    from bibr_tui.records.read import iter_session_sources

    people: list[PersonData] = []
    skipped: list[tuple[str, str]] = []
    left_out: list[tuple[str, str]] = []
    paths: dict[str, str] = {}  # session id -> its file
    dirs = list(data_dirs)
    for src in iter_session_sources(dirs):
        why = src.problem if src.record is None else unusable(src.record)
        if why is None:
            data = extract(src.record)
            if data.turns or data.joint_turns:
                people.append(data)
                paths[data.session_id] = str(src.path)
                for what in data.left_out:
                    left_out.append((str(src.path), what))
                    if on_part:
                        on_part(str(src.path), what)
                continue
            why = "no planned turn in its key logs"
        skipped.append((str(src.path), why))
        if on_skip:
            on_skip(str(src.path), why)
    if not any(p.turns for p in people):
        where = ", ".join(str(d) for d in dirs)
        reason = (f"{len(skipped)} session file(s), none usable" if skipped else "no session files")
        raise CalibrationError(f"nothing to calibrate from in {where}: {reason} (one-handed demonstrations "
                               "with key logs in the pixel world are needed)")
    cal = calibrate_people(people, seed=seed, bootstrap=bootstrap, skipped=skipped, jobs=jobs)
    for sid, why in [*cal.rate_refused.items(), *cal.refused.items()]:
        left_out.append((paths.get(sid, sid), why))
        if on_part:
            on_part(paths.get(sid, sid), why)
    cal.left_out = left_out
    return cal


def report_lines(cal: Calibration) -> list[str]:
    """The estimates as text: one line per parameter."""
    lines = [f"calibrated from {cal.sessions} session(s); {len(cal.skipped)} skipped",
             f"{'parameter':22s} {'mean':>9s} {'90 % interval':>21s} {'spread':>7s} {'90 % interval':>17s}  note"]
    for n in NAMES:
        iv = cal.intervals.get(n, {})
        m = iv.get("mean")
        s = iv.get("spread")
        spread = f"{cal.spreads[n]:7.3g}" if n in cal.spreads else f"{'—':>7s}"
        lines.append(f"{n:22s} {cal.means[n]:9.4g} {_iv(m):>21s} {spread} {_iv(s):>17s}  {cal.notes.get(n, '')}")
    return lines


def _iv(iv: tuple[float, float] | None) -> str:
    return "" if iv is None else f"[{iv[0]:.4g}, {iv[1]:.4g}]"
