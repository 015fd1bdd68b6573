"""The readers of bibr-tui run against fuzz cases (tests/fuzz_cases.py), shared by the fuzz tests of two
and of three or four blocks (tests/core/test_fuzz_readers.py, tests/core/test_nblock_fuzz.py): the CLI
in-process, a tally of what broke, and a data dir of a batch of cases beside good sessions. The fixture
that builds every replayed episode's screen instead of running the app is ``screens_built``
(tests/conftest.py)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import traceback
from pathlib import Path

from bibr_tui.cli import main

#: cases per data dir of the readers of many files
BATCH = 50


def run(argv: list[str]) -> tuple[int | str, str, str]:
    """``bibr-tui ARGV`` in-process: (exit status or "traceback", stdout, stderr + the traceback)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc: int | str = main(argv)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 1
        except BaseException:  # noqa: BLE001 (counted: a traceback is what the test looks for)
            rc = "traceback"
            err.write(traceback.format_exc())
    return rc, out.getvalue(), err.getvalue()


def unsafe(text: str) -> set[str]:
    """The characters of ``text`` that could drive a terminal (all but printable ones, space, newline)."""
    return {c for c in set(text) if not c.isprintable() and c not in " \n"}


class Tally:
    """Cases run and what broke, per reader."""

    def __init__(self) -> None:
        self.cases = 0
        self.tracebacks: list[str] = []
        self.other: list[str] = []

    def check(self, reader: str, what: str, rc, out: str, err: str, ok) -> None:
        if rc == "traceback":
            self.tracebacks.append(f"{reader} {what}: {err.strip().splitlines()[-1][:200]}")
        elif bad := unsafe(out + err):
            self.other.append(f"{reader} {what}: printed control characters {sorted(map(hex, map(ord, bad)))}")
        elif (why := ok(rc, out, err)) is not None:
            self.other.append(f"{reader} {what}: {why}")

    def verdict(self) -> str:
        return (f"{self.cases} cases, {len(self.tracebacks)} tracebacks, {len(self.other)} other failures\n"
                + "\n".join([*self.tracebacks, *self.other][:40]))


def skipped_lines(err: str) -> dict[str, str]:
    """``path: reason`` of every ``bibr-tui: skipped PATH: REASON`` line."""
    out = {}
    for line in err.splitlines():
        if line.startswith("bibr-tui: skipped "):
            path, _, why = line[len("bibr-tui: skipped "):].partition(".json: ")
            out[path + ".json"] = why
    return out


def batch_dir(tmp: Path, k: int, batch, good: dict) -> tuple[Path, list[Path]]:
    """``tmp/batch<k>/sessions``: three good sessions (one named with escapes, one not UTF-8) and the
    batch's cases as ``case<j>.json``; the data dir and the cases' paths."""
    d = tmp / f"batch{k}"
    (d / "sessions").mkdir(parents=True)
    (d / "sessions" / "good.json").write_text(json.dumps({**good, "session_id": "good"}))
    # file names a terminal would obey, and one that is not UTF-8: a good session each
    (d / "sessions" / "\x1b]0;x\x07\x1b[2J.json").write_text(json.dumps({**good, "session_id": "esc"}))
    with open(os.path.join(os.fsencode(d / "sessions"), b"\xff\xfe.json"), "w") as f:
        f.write(json.dumps({**good, "session_id": "notutf8"}))
    paths = []
    for j, (_name, case) in enumerate(batch):
        p = d / "sessions" / f"case{j:03d}.json"
        p.write_bytes(case.data)
        paths.append(p)
    return d, paths
