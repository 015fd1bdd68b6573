#!/usr/bin/env python3
"""kill -9 a recording process at random moments; check that nothing saved is ever lost.

    python scripts/kill9.py [--trials 100] [--seed 1] [--data-dir DIR]

Each trial starts a simulated participant (factorial protocol) that prints ``SAVED <n>`` after each
save of its session file, where n is the number of demonstrations in the saved file, and kills it
with SIGKILL after a random 0.05–4 s. Then it checks that

- the session file parses and validates against the shipped JSON Schema;
- it holds at least as many demonstrations as the last ``SAVED`` line reported;
- no temporary file is read as a session (``bibr-tui report``'s loader lists only ``*.json``);
- the session resumes (policies rebuilt exactly) at its last completed demonstration.

Prints one line per failure and a summary; exit 1 if anything failed.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import sys
from pathlib import Path
from bibr_tui.study.protocol import load_protocol
from bibr_tui.records.store import SessionStore
from bibr_tui.study.run import StudyRun
from bibr_tui.study.seeds import derive
from bibr_tui.study.simulate import NoiseModel, play_noisy_game

store = SessionStore(Path(sys.argv[1]))
run = StudyRun.new(load_protocol("factorial"), store, participant_id="k9", session_id=sys.argv[2],
               seed=int(sys.argv[3]), simulated=True)
def saved():
    run.save()
    n = sum(len(r.demonstrations) for g in run.games for r in g.rounds)
    print("SAVED", n, flush=True)
run.save()
print("SAVED 0", flush=True)
while (game := run.next_game()) is not None:
    print("SAVED", sum(len(r.demonstrations) for g in run.games for r in g.rounds), flush=True)
    play_noisy_game(game, derive(run.seed, "noise", game.index), NoiseModel(), on_change=saved)
run.finish()
print("FINISHED", flush=True)
"""


def demonstrations(rec: dict) -> int:
    return sum(len(r["demonstrations"]) for g in rec["games"] for r in g["rounds"])


def trial(k: int, rng: random.Random, data_dir: Path, validator) -> list[str]:
    from bibr_tui.records.read import load_sessions
    from bibr_tui.records.store import SessionStore
    from bibr_tui.study.run import StudyRun

    sid = f"k9-{k:04d}"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(data_dir), sid, str(1000 + k)],
                            stdout=subprocess.PIPE, text=True)
    delay = rng.uniform(0.05, 4.0)
    time.sleep(delay)
    os.kill(proc.pid, signal.SIGKILL)
    out, _ = proc.communicate()
    lines = out.split()
    reported = max((int(lines[i + 1]) for i, w in enumerate(lines) if w == "SAVED"), default=None)
    store = SessionStore(data_dir)
    path = store.path_for(sid)
    problems = []
    if reported is None:
        if path.exists():
            rec = json.loads(path.read_text())
            validator.validate(rec)
        return problems  # killed before the first save was reported
    if not path.exists():
        return [f"trial {k}: SAVED {reported} reported but no session file (killed after {delay:.2f} s)"]
    try:
        rec = json.loads(path.read_text())
        validator.validate(rec)
    except Exception as exc:  # noqa: BLE001
        return [f"trial {k}: the session file does not parse or validate: {exc}"]
    if demonstrations(rec) < reported:
        problems.append(f"trial {k}: {demonstrations(rec)} demonstrations in the file, {reported} reported saved")
    loaded = load_sessions(data_dir)
    if any(u[0].endswith(".tmp") for u in loaded.unreadable) or any(
            s["session_id"].startswith(".") for s in loaded.sessions):
        problems.append(f"trial {k}: a temporary file was read as a session")
    if not rec["finished_at"]:
        try:
            again = StudyRun.resume(store, sid)
            if demonstrations(again.session.to_json()) != demonstrations(rec):
                problems.append(f"trial {k}: resume lost demonstrations")
            again.close()
        except Exception as exc:  # noqa: BLE001
            problems.append(f"trial {k}: resume failed: {exc}")
    return problems


def run_trials(trials: int, seed: int, data_dir: Path) -> dict:
    from importlib.resources import files

    import jsonschema

    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    rng = random.Random(seed)
    failures = []
    for k in range(trials):
        failures += trial(k, rng, data_dir, validator)
    tmp_left = len(list((data_dir / "sessions").glob(".*.tmp"))) if (data_dir / "sessions").exists() else 0
    return {"trials": trials, "failures": failures, "temporary_files_left": tmp_left}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--data-dir", type=Path)
    args = ap.parse_args()
    data_dir = args.data_dir or Path(tempfile.mkdtemp(prefix="bibr-kill9-"))
    t = time.perf_counter()
    res = run_trials(args.trials, args.seed, data_dir)
    for f in res["failures"]:
        print(f)
    print(f"{res['trials']} trials, {len(res['failures'])} failures, {res['temporary_files_left']} temporary files "
          f"left behind (never read as sessions), {time.perf_counter() - t:.0f} s, data in {data_dir}")
    return 1 if res["failures"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
