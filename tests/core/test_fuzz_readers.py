"""Every reader of bibr-tui against mutated session files and protocols: one line for every bad input,
and never a traceback (issue 21, item 5).

The cases (tests/fuzz_cases.py) are mutations of real records — a version-1 file of tests/data and a
version-2 session made here by the simulator — and of the bundled protocols: nesting 200,000 deep,
integers of 5,000 digits, NaN, truncation, lone surrogates, control characters, and at every key
path a deletion or a value of another type. The readers run in-process through ``cli.main`` (a few
in subprocesses at the end):

- the readers of many files (``report``, ``export`` as csv and npz, the welcome screen's list of
  unfinished sessions) read the cases in batches beside a good session: each bad file is named on
  stderr in one line and skipped, the good one is still read, the exit status is 0;
- ``replay`` of each case alone: exit 2 and one line on stderr, or (the mutation left a usable
  record) every episode's screen is built;
- ``protocols check`` of each protocol case: exit 2 and one ``PATH:LINE: message`` line, or valid;
- ``maps check`` of ``/dev/zero`` and of a FIFO returns at once.

Nothing printed holds a control character but the newline (file names, ids and texts from files are
made terminal-safe). Each test counts its cases and tracebacks and fails naming every case that broke;
``BIBR_FUZZ_SCALE=10`` runs ten times as many (the counts in docs/reliability.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import traceback
from pathlib import Path

import pytest

import fuzz_cases
from builders import SMALL_PROTOCOL
from fuzz_harness import BATCH, Tally, batch_dir, run, skipped_lines

SCALE = int(os.environ.get("BIBR_FUZZ_SCALE", "1"))
RECORD_CASES = 150 * SCALE  # per base record
PROTOCOL_CASES = 300 * SCALE  # per bundled protocol
DATA = Path(__file__).parents[1] / "data"
REPO = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[str, dict]:
    """The real records the cases mutate: version 1 (cells, from tests/data) and version 2 (the
    simulator's, cells model to keep it small)."""
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.protocol import parse_protocol
    from bibr_tui.study.simulate import NoiseModel, simulate

    store = SessionStore(tmp_path_factory.mktemp("base") / "data")
    (path,) = simulate(parse_protocol(SMALL_PROTOCOL, "<protocol>"), store, participants=1, seed=11,
                       noise=NoiseModel(), motion="cells")
    return {"v1": json.loads((DATA / "v1" / "sim-tiny-v1-3-001.json").read_text()),
            "v2": json.loads(Path(path).read_text())}


@pytest.fixture(scope="module")
def all_cases(bases) -> list[tuple[str, fuzz_cases.Case]]:
    """The record cases of both bases, named ``base/index:mutation``: built once for the module's two
    tests that read them (building them, json.dumps with an indent, took about 2 CPU s)."""
    return [(f"{name}/{k}:{case.name}", case) for b, (name, rec) in enumerate(sorted(bases.items()))
            for k, case in enumerate(fuzz_cases.record_cases(rec, RECORD_CASES, seed=b, prefix=f"{name}-m"))]


def test_the_readers_of_a_data_dir_name_and_skip_every_bad_file(bases, all_cases, tmp_path):
    """report (text and json), export (csv, npz) and the welcome screen's list over batches of cases
    beside good sessions: no traceback, exit 0, every file used or named as skipped in one line, the
    good sessions always read, nothing unsafe printed, the CSV files valid UTF-8."""
    from bibr_tui.records.store import SessionStore, scan_sessions

    cases = all_cases
    tally = Tally()
    for k in range(0, len(cases), BATCH):
        batch = cases[k:k + BATCH]
        d, paths = batch_dir(tmp_path, k, batch, bases["v2"])
        tally.cases += len(batch)
        names = {str(p): name for p, (name, _c) in zip(paths, batch)}

        def each_file_once(rc, out, err, expect_good=True):
            if rc != 0:
                return f"exit {rc}: {err[-300:]}"
            skipped = skipped_lines(err)
            if expect_good and any("good.json" in p or "esc" in p for p in skipped):
                return f"a good session was skipped: {skipped}"
            lines = [ln for ln in err.splitlines() if ln and not ln.startswith("bibr-tui: ")]
            return f"stderr lines that are not bibr-tui's: {lines[:3]}" if lines else None

        for fmt in ("text", "json"):
            rc, out, err = run(["report", "--data-dir", str(d), "--include-simulated", "--format", fmt])
            tally.check("report", f"{fmt} batch {k}", rc, out, err, each_file_once)
            if fmt == "json" and rc == 0:
                src = json.loads(out)["sources"]
                if src["sessions_read"] + len(src["skipped"]) != src["files"]:
                    tally.other.append(f"report batch {k}: {src['files']} files, {src['sessions_read']} read, "
                                       f"{len(src['skipped'])} skipped")
                for s in src["skipped"]:
                    if "\n" in s["reason"]:
                        tally.other.append(f"report {names.get(s['path'])}: a reason of several lines")
        rc, out, err = run(["export", str(tmp_path / f"csv{k}"), "--data-dir", str(d), "--include-simulated"])
        tally.check("export csv", f"batch {k}", rc, out, err, each_file_once)
        if rc == 0:
            sessions = (tmp_path / f"csv{k}" / "sessions.csv").read_bytes().decode("utf-8")  # strict: no surrogate
            if "\ngood," not in sessions:
                tally.other.append(f"export csv batch {k}: the good session is not exported")
        rc, out, err = run(["export", str(tmp_path / f"npz{k}"), "--format", "npz", "--data-dir", str(d),
                            "--include-simulated"])
        tally.check("export npz", f"batch {k}", rc, out, err, each_file_once)
        try:
            unfinished, unreadable = scan_sessions(SessionStore(d))
        except BaseException:  # noqa: BLE001
            tally.tracebacks.append(f"welcome batch {k}: {traceback.format_exc().splitlines()[-1]}")
        else:
            for path, why in unreadable:
                if "\n" in why:
                    tally.other.append(f"welcome {names.get(path)}: a reason of several lines")
    print(f"data dir readers: {tally.verdict()}")
    assert not tally.tracebacks and not tally.other, tally.verdict()


def test_replay_gives_one_line_for_every_bad_session(all_cases, tmp_path, screens_built):
    """replay of each case: exit 2 with one line on stderr (``bibr-tui: error: …``), or exit 0 with
    every episode's screen built; never a traceback, nothing unsafe printed."""
    tally = Tally()

    def one_line_or_replayed(rc, out, err):
        if rc == 0:
            return None
        lines = err.splitlines()
        if rc != 2 or len(lines) != 1 or not lines[0].startswith("bibr-tui: error: "):
            return f"exit {rc}, stderr {err[-300:]!r}"
        return None

    for k, (name, case) in enumerate(all_cases):
        path = tmp_path / f"case{k}.json"
        path.write_bytes(case.data)
        tally.cases += 1
        rc, out, err = run(["replay", str(path)])
        tally.check("replay", name, rc, out, err, one_line_or_replayed)
        path.unlink()
    print(f"replay: {tally.verdict()}; {len(screens_built)} cases replayable")
    assert not tally.tracebacks and not tally.other, tally.verdict()
    assert screens_built, "no case was replayed at all: the fixture does not reach the screens"


def test_protocols_check_gives_one_line_for_every_bad_protocol(tmp_path):
    tally = Tally()
    for seed, name in enumerate(("factorial", "pilot")):
        text = (REPO / "bibr_tui" / "protocols" / f"{name}.toml").read_text()
        for k, case in enumerate(fuzz_cases.protocol_cases(text, PROTOCOL_CASES, seed=seed)):
            path = tmp_path / f"{name}-{k}.toml"
            path.write_bytes(case.data)
            tally.cases += 1

            def one_line(rc, out, err, path=path):
                if rc == 0:
                    return None if out == "1 protocol file valid\n" else f"exit 0 with {out!r}"
                lines = out.splitlines()
                if rc != 2 or len(lines) != 1 or not lines[0].startswith(f"{path}:") or err:
                    return f"exit {rc}, out {out[-200:]!r}, err {err[-200:]!r}"
                return None

            rc, out, err = run(["protocols", "check", str(path)])
            tally.check("protocols check", f"{name}/{k}:{case.name}", rc, out, err, one_line)
            path.unlink()
    print(f"protocols: {tally.verdict()}")
    assert not tally.tracebacks and not tally.other, tally.verdict()


def _returns_within(seconds: float, argv: list[str]) -> tuple[int | str, str, str]:
    result: list = []
    t = threading.Thread(target=lambda: result.append(run(argv)), daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"bibr-tui {' '.join(argv)} did not return within {seconds} s"
    return result[0]


def test_maps_check_refuses_dev_zero_and_a_fifo_at_once(tmp_path):
    """The old reader read /dev/zero until memory ran out (2.4 GB in 4 s) and hung on a FIFO."""
    fifo = tmp_path / "map.txt"
    os.mkfifo(fifo)
    rc, out, err = _returns_within(10, ["maps", "check", "/dev/zero", str(fifo)])
    assert rc == 2
    assert out.splitlines() == ["/dev/zero:1:1: is a device, not a regular file",
                                f"{fifo}:1:1: is a FIFO, not a regular file"]


def test_a_protocol_or_a_session_that_is_a_fifo_is_refused_at_once(tmp_path, screens_built):
    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    rc, out, err = _returns_within(10, ["protocols", "check", str(fifo)])
    assert (rc, out) == (2, f"{fifo}:1: is a FIFO, not a regular file\n")
    sessions = tmp_path / "d" / "sessions"
    sessions.mkdir(parents=True)
    os.mkfifo(sessions / "s.json")
    rc, out, err = _returns_within(10, ["replay", str(sessions / "s.json")])
    assert (rc, err) == (2, f"bibr-tui: error: no session file {sessions / 's.json'}\n")  # it is no regular file
    rc, out, err = _returns_within(10, ["report", "--data-dir", str(tmp_path / "d")])
    assert rc == 0 and f"bibr-tui: skipped {sessions / 's.json'}: not a regular file" in err


@pytest.mark.parametrize("kind", ["deep", "huge_int"])
def test_in_a_subprocess_a_deep_or_huge_file_gives_one_line_in_every_reader(bases, tmp_path, kind):
    """The two inputs that gave tracebacks in every reader (RecursionError, ValueError of int()), in
    real processes: report, export, replay, protocols check and maps check."""
    deep = "[" * 200_000 + "]" * 200_000
    big = "9" * 5000
    sessions = tmp_path / "d" / "sessions"
    sessions.mkdir(parents=True)
    bad = sessions / "bad.json"
    bad.write_text(deep if kind == "deep" else
                   json.dumps({**bases["v2"], "seed": 0}).replace('"seed": 0', f'"seed": {big}'))
    (sessions / "good.json").write_text(json.dumps({**bases["v2"], "session_id": "good"}))
    proto = tmp_path / "p.toml"
    proto.write_text(f"x = {deep}" if kind == "deep" else f'name = "p"\nseed = {big}\n')
    env = {**os.environ, "PYTHONPATH": str(REPO)}

    def cli(*argv):
        return subprocess.run([sys.executable, "-m", "bibr_tui", *argv], capture_output=True, text=True, env=env,
                              timeout=120)

    for argv in (["report", "--data-dir", str(tmp_path / "d"), "--include-simulated"],
                 ["export", str(tmp_path / "e"), "--data-dir", str(tmp_path / "d"), "--include-simulated"]):
        r = cli(*argv)
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-500:]
        assert [ln for ln in r.stderr.splitlines() if "bad.json" in ln] == [
            f"bibr-tui: skipped {bad}: " + ("nested 200000 deep, over the limit of 64" if kind == "deep" else
                                            "an integer of 5000 digits, over the limit of 64")]
    r = cli("replay", str(bad))
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and "Traceback" not in r.stderr
    r = cli("protocols", "check", str(proto))
    assert r.returncode == 2 and len(r.stdout.splitlines()) == 1 and r.stdout.startswith(f"{proto}:1: ")
