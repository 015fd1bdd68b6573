from __future__ import annotations

import json
import os
import sys
from collections import Counter
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.errors import SessionExists
from bibr_tui.records.store import SessionStore
from bibr_tui.study import simulate as simulate_module
from bibr_tui.study.game import Game, GameSettings
from bibr_tui.study.headless import NO_NOISE, geometric
from bibr_tui.study.protocol import load_protocol, parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate
from bibr_tui.world.motion import make_world
from builders import SMALL_PROTOCOL, child_pids, read_record, strip_times


@pytest.mark.slow
def test_jobs_2_gives_the_same_files_as_jobs_1(tmp_path, session_validator):
    """Two participants: with --jobs 2 each is simulated in a process of its own, and the files are those
    of --jobs 1 (but for the times they record)."""
    from bibr_tui.study.protocol import parse_protocol

    a, b = SessionStore(tmp_path / "a"), SessionStore(tmp_path / "b")
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    pa = simulate(proto, a, participants=2, seed=5, noise=NoiseModel(), jobs=1)
    pb = simulate(proto, b, participants=2, seed=5, noise=NoiseModel(), jobs=2)
    assert [p.rsplit("/", 1)[1] for p in pa] == [p.rsplit("/", 1)[1] for p in pb] == \
        ["sim-small-5-001.json", "sim-small-5-002.json"]
    for x, y in zip(pa, pb):
        rx, ry = json.loads(open(x).read()), json.loads(open(y).read())
        session_validator.validate(rx)
        assert rx["simulated"] is True and rx["survey"] is None and rx["finished_at"]
        assert strip_times(rx) == strip_times(ry)


def test_a_simulated_participant_is_the_same_for_the_same_seed(tmp_path):
    """docs/simulation.md: the same --seed gives the same sessions. One participant of the small
    protocol, twice in two data dirs, jobs 1: the same session seed, condition and key logs (the
    session's own seed is derived from --seed and the participant's number, never drawn afresh)."""
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import simulate_participant

    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    recs = [json.loads(simulate_participant(proto, SessionStore(tmp_path / d), 5, 1, NoiseModel()).read_text())
            for d in ("a", "b")]
    assert strip_times(recs[0]) == strip_times(recs[1])


def test_simulated_sessions_are_never_overwritten(tmp_path):
    store = SessionStore(tmp_path)
    simulate(load_protocol("factorial"), store, participants=1, seed=9, noise=NoiseModel())
    with pytest.raises(SessionExists, match="exist already"):
        simulate(load_protocol("factorial"), store, participants=1, seed=9, noise=NoiseModel())


def test_the_noise_makes_joint_demonstrations_noisier_than_none(tmp_path):
    from bibr_tui.study.simulate import noisy_demonstration
    from bibr_tui.world.maps import resolve_map

    # the pilot-spiral map needs no coordination: a noiseless joint demonstration never has to wait (bump)
    w = make_world(resolve_map("pilot-spiral"), "pixels")
    quiet = [noisy_demonstration(Game(w, "joint", label="a", seed=0, index=1), k,
                                 NO_NOISE) for k in range(5)]
    noisy = [noisy_demonstration(Game(w, "joint", label="a", seed=0, index=1), k,
                                 NoiseModel(timing_sd_ms=60, reaction_ms=400, wrong_turn=0.2)) for k in range(5)]
    bumps = lambda eps: sum(sum(e.metrics.bumps) for e in eps)  # noqa: E731
    assert bumps(quiet) == 0 and bumps(noisy) > 0
    assert all(e.status == "complete" for e in quiet + noisy)


def test_geometric_delays_have_the_documented_mean():
    import random

    rng = random.Random(1)
    xs = [geometric(rng, 1.5) for _ in range(20000)]
    assert abs(sum(xs) / len(xs) - 1.5) < 0.05 and geometric(rng, 0) == 0


def test_cli_simulate_then_report(tmp_path, capsys):
    d = str(tmp_path)
    assert main(["simulate", "--participants", "2", "--seed", "1", "--data-dir", d]) == 0
    assert main(["report", "--data-dir", d, "--include-simulated", "--format", "json"]) == 0
    out = capsys.readouterr().out
    rep = json.loads(out[out.index("{"):])
    assert sum(rep["factorial"][m][meth]["subjects"] for m in ("symmetric", "asymmetric")
               for meth in ("bibr", "joint")) == 4
    assert main(["report", "--data-dir", d]) == 0
    assert "2 simulated sessions" in capsys.readouterr().out.replace("\n", " ")


def test_two_hands_pay_for_different_presses_not_for_mirror_images():
    """Bimanual coordination (docs/simulation.md): mirror-symmetric presses are grouped at no cost,
    different ones interfere."""
    from bibr_tui.study.headless import noisy_demonstration

    only_hands = NoiseModel(timing_sd_ms=0, reaction_ms=250, wrong_turn=0, bimanual_delay_ms=300,
                            mirror_intrusion=0)

    from bibr_tui.world.maps import parse_map

    # both blocks go right, then turn at the same moment: the same way up (homologous fingers: w and the
    # up arrow, a mirror image), or one up and one down (different)
    rows = {"mirror": ["...a.#...b", "A....#B...", ".....#...."],
            "different": ["...a.#....", "A....#B...", ".....#...b"]}

    def extra_steps(name):
        w = make_world(parse_map("name: t\n\n" + "\n".join(rows[name]) + "\n"), "pixels")
        calm = noisy_demonstration(Game(w, "joint", label=name, seed=0, index=1), 1, NO_NOISE)
        hands = noisy_demonstration(Game(w, "joint", label=name, seed=0, index=1), 1, only_hands)
        return sum(hands.metrics.steps) - sum(calm.metrics.steps)

    assert extra_steps("mirror") == 0, "mirror images: no two-handed cost"
    assert extra_steps("different") > 0, "different presses at once: the later waits"


def test_with_no_noise_joint_and_one_handed_demonstrations_take_the_same_path():
    """The joint and the BIBR demonstrator plan the same way: on the pilot mazes (no coordination) each
    block's noiseless demonstration has the same steps and turns either way."""
    from bibr_tui.study.headless import noisy_demonstration
    from bibr_tui.world.maps import resolve_map

    w = make_world(resolve_map("pilot-spiral"), "pixels")
    joint = noisy_demonstration(Game(w, "joint", label="p", seed=0, index=1), 3, NO_NOISE)
    left = noisy_demonstration(Game(w, "bibr", label="p", seed=0, index=1), 3, NO_NOISE)

    right = noisy_demonstration(Game(w, "bibr", label="p", seed=0, index=1, settings=GameSettings(bibr_first="right")),
                                3, NO_NOISE)
    assert (joint.metrics.steps[0], joint.metrics.turns[0]) == (left.metrics.steps[0], left.metrics.turns[0])
    assert (joint.metrics.steps[1], joint.metrics.turns[1]) == (right.metrics.steps[1], right.metrics.turns[1])
    assert sum(joint.metrics.bumps) == sum(left.metrics.bumps) == 0


@pytest.mark.slow
def test_simulate_noise_none_is_the_scripted_optimum(tmp_path):
    d = str(tmp_path / "none")
    assert main(["simulate", "--participants", "2", "--seed", "4", "--protocol", "pilot", "--noise", "none",
                 "--data-dir", d]) == 0
    for p in sorted((tmp_path / "none" / "sessions").glob("*.json")):
        rec = json.loads(p.read_text())
        assert rec["settings"]["noise"]["timing_sd_ms"] == 0 and rec["settings"]["noise"]["reaction_ms"] == 0
        for g in rec["games"]:
            for r in g["rounds"]:
                for e in r["demonstrations"]:
                    assert e["status"] == "complete"
                    if not g["practice"]:  # the pilot's mazes need no waiting (the practice doorway does)
                        assert e["metrics"]["bumps"] == [0, 0]


# --- nothing to simulate ------------------------------------------------------------------------

def test_simulate_clashes_only_with_the_sessions_it_would_write(tmp_path):
    """Simulating 0 participants with seed 5 writes nothing, so an existing sim-small-5-001.json is no
    clash: the result is [] (a check one participant too far would refuse)."""
    store = SessionStore(tmp_path)
    store.ensure()
    store.path_for("sim-small-5-001").write_text("{}")
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    assert simulate(proto, store, participants=0, seed=5, noise=NoiseModel()) == []


def test_the_workers_are_forks_of_a_server_that_imported_what_they_need():
    """On Linux the --jobs workers come from a forkserver that imported PRELOAD once (its server drops a
    module it cannot import without a word, so each must be importable); spawn elsewhere."""
    import importlib

    expected = "forkserver" if sys.platform.startswith("linux") else "spawn"
    assert simulate_module.pool_context().get_start_method() == expected
    for name in simulate_module.PRELOAD:
        importlib.import_module(name)




@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forkserver and /proc are Linux's")
def test_two_jobs_leave_no_process_and_their_workers_cpu_is_this_processs_childrens(tmp_path):
    """After simulate(jobs=2) returns, no process it started is left (the forkserver outlived it, and as
    nobody waited for it its workers' CPU was nobody's child CPU: `time bibr-tui simulate --jobs 2` showed
    the parent's alone); the workers' CPU is among this process's children's."""
    import resource

    proto = parse_protocol(TINY_BALANCED, "<protocol>")
    before, cpu0 = child_pids(), resource.getrusage(resource.RUSAGE_CHILDREN)
    assert len(simulate(proto, SessionStore(tmp_path), participants=2, seed=5, noise=NoiseModel(), jobs=2)) == 2
    assert child_pids() <= before
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert cpu1.ru_utime + cpu1.ru_stime > cpu0.ru_utime + cpu0.ru_stime


def test_simulate_with_two_jobs_and_nothing_to_do_returns_nothing(tmp_path):
    """jobs=2 takes the process-pool path (forkserver, or spawn where there is none); with 0 participants no
    process is started and the result is []."""
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    assert simulate(proto, SessionStore(tmp_path), participants=0, seed=5, noise=NoiseModel(), jobs=2) == []


# --- a balanced protocol simulated, progress, save retries ----------------------------------------------

#: a balanced protocol of one game of one round of one demonstration: as short as a session gets
TINY_BALANCED = """
name = "tiny"
assignment = "balanced"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 1
max_rounds = 1
[[games]]
label = "one"
map = "pilot"
"""


#: a noise model with every parameter away from its default, so that settings.noise shows each one
NOISE = NoiseModel(timing_sd_ms=5.0, reaction_ms=40.0, wrong_turn=0.0, bimanual_window_ms=60.0,
                   bimanual_delay_ms=70.0, mirror_intrusion=0.0)


@pytest.fixture
def four(tmp_path):
    """``simulate`` of 4 participants (seed 1) of TINY_BALANCED with --jobs 1, the progress calls kept.
    Made anew for every test (not once per module): mutmut ties the code a fixture runs to the first test
    that used it, and a shared result would leave the other tests' rules out of its runs."""
    data = tmp_path / "four"
    seen: list[str] = []
    paths = simulate(parse_protocol(TINY_BALANCED), SessionStore(data), participants=4, seed=1,
                     noise=NOISE, progress=seen.append)
    return data, paths, seen


def test_progress_is_told_each_session_file_as_it_is_written(four):
    """``progress`` is called once per participant with that participant's file, in order: the calls are
    exactly the list ``simulate`` returns (sim-tiny-1-001 … -004)."""
    _, paths, seen = four
    assert seen == paths
    assert [Path(p).name for p in seen] == [f"sim-tiny-1-00{n}.json" for n in (1, 2, 3, 4)]


def test_the_noise_parameters_are_recorded_in_settings_noise(four):
    """docs/simulation.md: "the noise parameters are recorded in `settings.noise`" — every field of the
    noise model by its name, with the values given (written out here by hand)."""
    _, paths, _ = four
    for p in paths:
        assert read_record(p)["settings"]["noise"] == {
            "timing_sd_ms": 5.0, "reaction_ms": 40.0, "wrong_turn": 0.0, "bimanual_window_ms": 60.0,
            "bimanual_delay_ms": 70.0, "mirror_intrusion": 0.0}


def test_a_full_block_of_simulated_participants_gives_each_condition_twice(four):
    """Balanced assignment is permuted blocks of each condition twice (docs/protocols.md; BLOCK_REPEATS =
    2): 2 conditions -> blocks of 4, so participants 1-4 (one full block) are 2 bibr + 2 joint, whatever
    the shuffle, each recorded as assigned by the protocol's rule, "balanced". (Seed 1 is one where a block
    made of 3 copies per condition, cut after 4, would give 1 bibr + 3 joint.)"""
    _, paths, _ = four
    recs = [read_record(p) for p in paths]
    assert [r["assignment"] for r in recs] == ["balanced"] * 4
    assert Counter(r["condition"] for r in recs) == {"bibr": 2, "joint": 2}


def test_a_forced_condition_beats_the_balanced_blocks_of_simulate(tmp_path):
    """docs/protocols.md: "--condition forces a condition (recorded as assignment: "forced")" — also for a
    balanced protocol: participant 1 simulated with condition "joint" plays joint and says "forced"."""
    path = simulate_module.simulate_participant(parse_protocol(TINY_BALANCED), SessionStore(tmp_path), 1, 1, NOISE,
                                         condition="joint")
    rec = read_record(path)
    assert (rec["condition"], rec["assignment"]) == ("joint", "forced")


def test_a_failing_save_is_tried_again_after_each_pause(monkeypatch):
    """retrying_save: an OSError is followed by a pause and another attempt; a save that fails twice and
    then works returns what the third attempt returned (3 calls, the 2 pauses slept)."""
    slept: list[float] = []
    monkeypatch.setattr(simulate_module, "SAVE_RETRY_S", (0.25, 0.5, 1.0))
    monkeypatch.setattr("time.sleep", slept.append)
    calls = []

    def save():
        calls.append(1)
        if len(calls) < 3:
            raise OSError(28, "No space left on device")
        return Path("done.json")

    assert simulate_module.retrying_save(save, Path("x.json")) == Path("done.json")
    assert len(calls) == 3 and slept == [0.25, 0.5]


def test_a_save_that_always_fails_gives_up_after_the_last_pause_naming_the_path(monkeypatch):
    """With pauses (0.25, 0.5) a save that always fails is tried 3 times (before, between, after the
    pauses), then SaveFailed says "cannot save <path>: <strerror>"."""
    slept: list[float] = []
    monkeypatch.setattr(simulate_module, "SAVE_RETRY_S", (0.25, 0.5))
    monkeypatch.setattr("time.sleep", slept.append)
    calls = []

    def save():
        calls.append(1)
        raise OSError(28, "No space left on device")

    with pytest.raises(simulate_module.SaveFailed, match="cannot save x.json: No space left on device"):
        simulate_module.retrying_save(save, Path("x.json"))
    assert len(calls) == 3 and slept == [0.25, 0.5]


def test_no_state_file_is_left_by_simulated_balancing(four):
    """simulate balances in its own permuted blocks (so that --jobs cannot change who gets what): the data
    dir's assignment/<protocol>.json of the app's balanced assignment is not touched."""
    data, _, _ = four
    assert len(list((data / "sessions").glob("*.json"))) == 4
    assert not (data / "assignment").exists()


#: sha256 of simulated session files, timestamps blanked (tests/data/golden/README.md; rewritten with
#: BIBR_UPDATE_GOLDEN=1 — only for an intended change of what a simulated participant does)
SESSIONS_GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden" / "simulate" / "sessions.sha256"


def _blank_times(text: str) -> str:
    import re

    return re.sub(r'"(started_at|finished_at)":\s*"[^"]*"', r'"\1":""', text)


@pytest.mark.slow
def test_simulated_sessions_are_the_golden_ones_byte_for_byte(tmp_path):
    """Issue 27 item 3: the speed work on simulated participants changes no byte of what they record. Two
    participants of the factorial protocol with each model (seed 1; model 2 at its default population),
    their session files' text with started_at / finished_at blanked, against sha256 sums recorded with the
    code before that work (after the model-2 reversal fix, 39d08a3)."""
    import hashlib

    from bibr_tui.study.participant import Population

    proto = load_protocol("factorial")
    lines = []
    for model, noise in (("1", NoiseModel()), ("2", Population())):
        for path in simulate(proto, SessionStore(tmp_path / model), participants=2, seed=1, noise=noise):
            text = _blank_times(Path(path).read_text(encoding="utf-8"))
            lines.append(f"{hashlib.sha256(text.encode()).hexdigest()}  model-{model}/{Path(path).name}")
    actual = "\n".join(lines) + "\n"
    if os.environ.get("BIBR_UPDATE_GOLDEN") == "1":
        SESSIONS_GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        SESSIONS_GOLDEN.write_text(actual, encoding="utf-8")
        return
    assert actual == SESSIONS_GOLDEN.read_text(encoding="utf-8")
