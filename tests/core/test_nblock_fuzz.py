"""The readers' fuzz (tests/core/test_fuzz_readers.py) on records of three and four blocks (schema version 3):
the generic mutations of tests/fuzz_cases.py, and targeted ones of every field version 3 adds or widens —
``n_blocks``, each per-block list (one too few, one too many, emptied), a key's ``block``, the taught
blocks, a forest's block, ``first_agent``, a rollout's ``success_rate`` — each a value out of the game's
range or of another length. Every reader of a data dir (report text and json, export csv and npz, the
welcome's list) names each bad file in one line and goes on; ``replay`` of each case gives one line or
builds every episode's screen; never a traceback, nothing unsafe printed. The cases are counted."""

from __future__ import annotations

import json
import os

import pytest

import fuzz_cases
import nblock_sessions as nb
from fuzz_harness import BATCH, Tally, batch_dir, run, skipped_lines

SCALE = int(os.environ.get("BIBR_FUZZ_SCALE", "1"))
GENERIC_CASES = 60 * SCALE  # per base record


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[str, dict]:
    """A 3-block session (one block a round) and a 4-block one (two a round), cells model (small files)."""
    out = {}
    for n, k in ((3, 1), (4, 2)):
        game = nb.nblock_game(nb.world(n, "cells"), group_size=k)
        path = nb.write_session(tmp_path_factory.mktemp(f"b{n}"), nb.nblock_session([game]))
        out[f"v3-{n}"] = json.loads(path.read_text(encoding="utf-8"))
    return out


def _targeted(rec: dict, prefix: str) -> list[fuzz_cases.Case]:
    """The mutations of the fields schema version 3 adds or widens (module docstring)."""
    n = rec["games"][0]["n_blocks"]
    g = ("games", 0)
    demo = (*g, "rounds", 0, "demonstrations", 0)
    ro = (*g, "rounds", 0, "rollout")
    lists = [(*demo, "start_positions"), (*demo, "final_positions"), (*ro, "final_positions"),
             *((*demo, "ticks", 0, f) for f in ("positions", "actions", "controllers", "bumped", "blocked")),
             *((*ro, "ticks", -1, f) for f in ("positions", "actions", "bumped")),
             *((*demo, "metrics", m) for m in ("steps", "turns", "bumps", "collisions")), (*ro, "metrics", "steps")]
    values: list[tuple[tuple, str, object]] = [
        *((( *g, "n_blocks"), f"n_blocks={v!r}", v) for v in (1, 2, n + 1 if n < 4 else 3, 5, "3", True, None, 3.0)),
        (((*g, "n_blocks"), "n_blocks deleted", KeyError)),
        *(((*demo, "keys", 0, "block"), f"block={v!r}", v) for v in (n, -1, True, "0", 1.5, [0])),
        *(((*g, "rounds", 0, "demonstrated_agents"), f"taught={v!r}", v)
          for v in ([n], [0, 0], [1, 0], [0, 1, 2], [], [True])),
        *(((*g, "rounds", 0, "training", 0, "agent"), f"agent={v!r}", v) for v in (n, -1, True)),
        *(((*g, "first_agent"), f"first_agent={v!r}", v) for v in (n, 4, -1)),
        *(((*ro, "success_rate"), f"success_rate={v!r}", v) for v in (0.5 if n == 3 else 1 / 3, 1.5, -1.0)),
        (((*g, "method"), "method=ibr in version 2", "ibr-v2")),
    ]
    out = []
    for path, what, value in values:
        r = json.loads(json.dumps({**rec, "session_id": f"{prefix}{len(out)}"}))
        parent = r
        for k in path[:-1]:
            parent = parent[k]
        if value is KeyError:
            del parent[path[-1]]
        elif value == "ibr-v2":
            r["schema_version"] = 2
        else:
            parent[path[-1]] = value
        out.append(fuzz_cases.Case(f"{what} at {'.'.join(map(str, path))}", json.dumps(r).encode()))
    for path in lists:
        for how in ("one too few", "one too many", "emptied"):
            r = json.loads(json.dumps({**rec, "session_id": f"{prefix}{len(out)}"}))
            parent = r
            for k in path[:-1]:
                parent = parent[k]
            v = parent[path[-1]]
            parent[path[-1]] = v[:-1] if how == "one too few" else [*v, v[-1]] if how == "one too many" else []
            out.append(fuzz_cases.Case(f"{how} at {'.'.join(map(str, path))}", json.dumps(r).encode()))
    return out


def _cases(bases) -> list[tuple[str, str, fuzz_cases.Case]]:
    """(base, name, case) of every case: the generic ones and the targeted ones of each base."""
    out = []
    for b, (name, rec) in enumerate(sorted(bases.items())):
        generic = fuzz_cases.record_cases(rec, GENERIC_CASES, seed=100 + b, prefix=f"{name}-g")
        for k, case in enumerate([*generic, *_targeted(rec, f"{name}-t")]):
            out.append((name, f"{name}/{k}:{case.name}", case))
    return out


@pytest.fixture(scope="module")
def all_cases(bases) -> list[tuple[str, str, fuzz_cases.Case]]:
    """:func:`_cases`, built once for the module's two tests that read them (0.7 CPU s each time; the
    data dir test built them once per base)."""
    return _cases(bases)


def test_the_targeted_cases_are_each_refused_by_the_checker(bases):
    """Every targeted case is a bad record (none of them slips through as usable)."""
    from bibr_tui.records.read import check_record

    n_cases = 0
    for name, rec in bases.items():
        for case in _targeted(rec, "t"):
            assert check_record(json.loads(case.data)) is not None, case.name
            n_cases += 1
    print(f"targeted: {n_cases} cases, all refused")
    assert n_cases == 2 * 79  # per base: 31 values, 16 lists × 3


def test_the_readers_of_a_data_dir_name_and_skip_every_bad_n_block_file(bases, all_cases, tmp_path):
    from bibr_tui.records.store import SessionStore, scan_sessions

    tally = Tally()
    for base in sorted(bases):
        cases = [(name, case) for b, name, case in all_cases if b == base]
        for k in range(0, len(cases), BATCH):
            batch = cases[k:k + BATCH]
            d, _paths = batch_dir(tmp_path / base, k, batch, bases[base])
            tally.cases += len(batch)

            def each_file_once(rc, out, err):
                if rc != 0:
                    return f"exit {rc}: {err[-300:]}"
                skipped = skipped_lines(err)
                if any("good.json" in p or "esc" in p for p in skipped):
                    return f"a good session was skipped: {skipped}"
                lines = [ln for ln in err.splitlines() if ln and not ln.startswith("bibr-tui: ")]
                return f"stderr lines that are not bibr-tui's: {lines[:3]}" if lines else None

            for argv in (["report", "--format", "text"], ["report", "--format", "json"],
                         ["export", str(tmp_path / f"csv-{base}-{k}")],
                         ["export", str(tmp_path / f"npz-{base}-{k}"), "--format", "npz"]):
                rc, out, err = run([*argv, "--data-dir", str(d), "--include-simulated"])
                tally.check(argv[0], f"{' '.join(argv[1:2])} {base} batch {k}", rc, out, err, each_file_once)
            if rc == 0 and not (tmp_path / f"npz-{base}-{k}" / "demonstrations.npz").exists():
                tally.other.append(f"export npz {base} batch {k}: no dataset of the good sessions")
            _unfinished, unreadable = scan_sessions(SessionStore(d))
            tally.other += [f"welcome {p}: a reason of several lines" for p, why in unreadable if "\n" in why]
    print(f"N-block data dir readers: {tally.verdict()}")
    assert tally.cases == 2 * (GENERIC_CASES + 79)
    assert not tally.tracebacks and not tally.other, tally.verdict()


def test_replay_gives_one_line_or_every_screen_for_each_n_block_case(all_cases, tmp_path, screens_built):
    tally = Tally()

    def one_line_or_replayed(rc, out, err):
        if rc == 0:
            return None
        lines = err.splitlines()
        if rc != 2 or len(lines) != 1 or not lines[0].startswith("bibr-tui: error: "):
            return f"exit {rc}, stderr {err[-300:]!r}"
        return None

    for k, (_base, name, case) in enumerate(all_cases):
        path = tmp_path / f"case{k}.json"
        path.write_bytes(case.data)
        tally.cases += 1
        rc, out, err = run(["replay", str(path)])
        tally.check("replay", name, rc, out, err, one_line_or_replayed)
        path.unlink()
    print(f"N-block replay: {tally.verdict()}; {len(screens_built)} cases replayable")
    assert not tally.tracebacks and not tally.other, tally.verdict()
    assert screens_built
