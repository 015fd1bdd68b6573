"""sha256 of simulated session files, timestamps blanked: a by-hand check that a speed change to the
simulator changes no byte of what simulated participants record (issue 27 item 3).

Runs ``bibr-tui simulate`` for each case (model 1 and model 2 on the factorial protocol, seeds 1 and
2, and the pilot protocol) into a data dir of its own, blanks ``started_at`` / ``finished_at`` in
every session file and prints one ``sha256  case/file`` line per file, sorted. Write the lines once
with the code before a change, then compare:

    python scripts/sim_golden.py --participants 10 --out /tmp/golden-before.txt
    # ... change the code ...
    python scripts/sim_golden.py --participants 10 --check /tmp/golden-before.txt

The small version of this (2 participants, fewer cases) is tests/core/test_simulate_golden.py.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: (case name, simulate's arguments) — the participants and data dir are added per run
CASES = (
    ("factorial-m1-s1", ["--protocol", "factorial", "--model", "1", "--seed", "1"]),
    ("factorial-m1-s2", ["--protocol", "factorial", "--model", "1", "--seed", "2"]),
    ("factorial-m2-s1", ["--protocol", "factorial", "--model", "2", "--seed", "1"]),
    ("factorial-m2-s2", ["--protocol", "factorial", "--model", "2", "--seed", "2"]),
    ("pilot-m1-s1", ["--protocol", "pilot", "--model", "1", "--seed", "1"]),
    ("pilot-m2-s1", ["--protocol", "pilot", "--model", "2", "--seed", "1"]),
)

_TIMES = re.compile(r'"(started_at|finished_at)":\s*"[^"]*"')


def blank_times(text: str) -> str:
    """The session file's text with its wall-clock timestamps emptied."""
    return _TIMES.sub(r'"\1":""', text)


def digests(data_dir: Path, case: str) -> list[str]:
    """One ``sha256  case/name`` line per session file under data_dir, sorted by name."""
    lines = []
    for path in sorted(data_dir.rglob("*.json")):
        if "assignment" in path.parts:
            continue
        text = blank_times(path.read_text(encoding="utf-8"))
        lines.append(f"{hashlib.sha256(text.encode()).hexdigest()}  {case}/{path.relative_to(data_dir)}")
    return lines


def run(participants: int, jobs: int) -> tuple[list[str], float]:
    """Every case's digest lines and the summed wall time of the simulate runs."""
    lines: list[str] = []
    wall = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for case, args in CASES:
            data = Path(tmp) / case
            cmd = [sys.executable, "-m", "bibr_tui", "simulate", "--participants", str(participants)]
            cmd += ["--jobs", str(jobs), "--data-dir", str(data), *args]
            start = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            wall += time.perf_counter() - start
            lines += digests(data, case)
    return lines, wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=1)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--out", type=Path, help="write the digest lines to this file")
    group.add_argument("--check", type=Path, help="compare with the digest lines of this file")
    args = parser.parse_args(argv)
    lines, wall = run(args.participants, args.jobs)
    text = "\n".join(lines) + "\n"
    print(f"{len(lines)} session files, simulate wall {wall:.1f} s", file=sys.stderr)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    elif args.check:
        want = args.check.read_text(encoding="utf-8").splitlines()
        differ = sorted(set(want) ^ set(lines))
        for line in differ:
            print(("missing  " if line in want else "new      ") + line)
        print(f"{len(differ)} lines differ" if differ else "identical", file=sys.stderr)
        return 1 if differ else 0
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
