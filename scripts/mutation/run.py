#!/usr/bin/env python3
"""Mutation testing of the core (bibr_tui/world, learning, records, report, study) with mutmut 3.

    python -m pip install 'mutmut==3.8.1'
    python scripts/mutation/run.py [--scope all|rules] [--jobs 2] [--work DIR] [--source-rev REV]
                                   [--tests-rev REV] [--with-tests FILE ...] [--report FILE]
                                   [MUTANT_PATTERN ...]

What it does:

1. copies bibr_tui/, maps/, pyproject.toml and tests/ of the work tree (or, with ``--source-rev`` /
   ``--tests-rev REV``, those of a git revision: ``--tests-rev HEAD`` gives the score *before* new
   tests; ``--with-tests FILE ...`` then lays work-tree test files over them) into a scratch folder (``--work``, default
   ``$TMPDIR/bibr-mutation-<scope>``), and writes ``scripts/mutation/setup.cfg`` there as its
   ``setup.cfg``, keeping only the test files that exist (it names those it leaves out: an older
   ``--tests-rev`` may lack some) and narrowing ``only_mutate`` to the scope;
2. runs ``nice -n 19 mutmut run --max-children JOBS`` there (mutmut generates the mutants, maps
   every function to the tests that execute it, then runs, per mutant, only those tests);
3. reads mutmut's results and prints the score: killed (a test failed, or the tests timed out)
   over all mutants less those listed in ``scripts/mutation/equivalent.toml`` (each with its one-line
   reason); every other survivor is listed (``--diffs``: with its diff). ``--report FILE`` writes all
   of it as JSON, with the test that killed each mutant (kill_recorder.py, a pytest plugin).

Scopes: ``all`` mutates every module of the five packages; ``rules`` mutates world/ and learning/
whole and the modules with rules: study/game.py, study/headless.py, records/store.py.

Run by hand, not in CI (it takes tens of minutes on two cores). Re-running in the same --work
folder reuses mutmut's cached results; pass mutant names or globs (``'bibr_tui.study.game.*'``)
to re-run just those. ``--fresh`` starts from scratch.
"""

from __future__ import annotations

import argparse
import configparser
import functools
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
import tomllib
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SCOPES = {
    "all": ["bibr_tui/world/*.py", "bibr_tui/learning/*.py", "bibr_tui/records/*.py", "bibr_tui/report/*.py",
            "bibr_tui/study/*.py"],
    "rules": ["bibr_tui/world/*.py", "bibr_tui/learning/*.py", "bibr_tui/study/game.py",
              "bibr_tui/study/headless.py", "bibr_tui/records/store.py"],
    # a quick check that the set-up works (one small module)
    "smoke": ["bibr_tui/learning/rollout.py"],
}
KILLED = {"killed", "timeout"}


def git_extract(rev: str, paths: list[str], dest: Path) -> None:
    data = subprocess.run(["git", "archive", "--format=tar", rev, *paths], cwd=REPO,
                          check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")


def copy_tree(work: Path, source_rev: str | None, tests_rev: str | None, with_tests: list[str]) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    if source_rev is None:
        for name in ("bibr_tui", "maps"):
            shutil.copytree(REPO / name, work / name, ignore=ignore)
        shutil.copy2(REPO / "pyproject.toml", work / "pyproject.toml")
    else:
        git_extract(source_rev, ["bibr_tui", "maps", "pyproject.toml"], work)
    if tests_rev is None:
        shutil.copytree(REPO / "tests", work / "tests", ignore=ignore)
    else:
        git_extract(tests_rev, ["tests"], work)
    for t in with_tests:
        (work / t).parent.mkdir(parents=True, exist_ok=True)  # a file of a folder the older tests lack
        shutil.copy2(REPO / t, work / t)


def write_config(work: Path, scope: str, only_tests: list[str] | None = None) -> list[str]:
    cfg = configparser.ConfigParser()
    cfg.read(HERE / "setup.cfg")
    sec = cfg["mutmut"]
    sec["only_mutate"] = "\n" + "\n".join(SCOPES[scope])
    listed = only_tests or sec["pytest_add_cli_args_test_selection"].split()
    tests = [t for t in listed if (work / t).is_file()]
    if len(tests) < len(listed):
        print(f"mutation: not in this tests/ tree, left out: {' '.join(t for t in listed if t not in tests)}",
              file=sys.stderr, flush=True)
    if not tests:
        raise SystemExit("mutation: none of the listed test files is in this tests/ tree")
    sec["pytest_add_cli_args_test_selection"] = "\n" + "\n".join(tests)
    with open(work / "setup.cfg", "w") as f:
        cfg.write(f)
    return tests


def read_results(work: Path) -> dict[str, str]:
    from mutmut.stats import status_by_exit_code

    out = {}
    for meta in sorted((work / "mutants" / "bibr_tui").rglob("*.py.meta")):
        data = json.loads(meta.read_text())
        for name, code in data["exit_code_by_key"].items():
            out[name] = status_by_exit_code[code]
    return out


def module_of(name: str) -> str:
    """bibr_tui.world.maps.x__bfs__mutmut_3 -> bibr_tui.world.maps"""
    return re.split(r"\.x[ǁ_]", name, maxsplit=1)[0]


@functools.lru_cache(maxsize=None)
def mutation_of(work: Path, name: str) -> str:
    """The lines a mutant changes, as ``- old`` / ``+ new`` (stripped) joined by `` / ``.

    An entry of equivalent.toml pins this text: mutmut numbers a function's mutants afresh when the
    function changes, so a name alone could come to mean another mutation.
    """
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    here = os.getcwd()
    os.chdir(work)
    try:
        diff = get_diff_for_mutant(name, path=Path(module_of(name).replace(".", "/") + ".py"))
    finally:
        os.chdir(here)
    return " / ".join(f"{line[0]} {line[1:].strip()}" for line in diff.splitlines()
                      if line[:1] in "+-" and not line.startswith(("+++", "---")))


def load_equivalent(work: Path, candidates: list[str]) -> tuple[dict[str, str], list[str]]:
    """The candidates that equivalent.toml lists with the same mutation -> the reason; and the stale
    entries among them (listed for another mutation: the mutant counts as alive until checked again)."""
    table = tomllib.loads((HERE / "equivalent.toml").read_text(encoding="utf-8"))["equivalent"]
    eq: dict[str, str] = {}
    stale = []
    for name in candidates:
        entry = table.get(name)
        if entry is None:
            continue
        if mutation_of(work, name) == entry["mutation"]:
            eq[name] = entry["why"]
        else:
            stale.append(name)
    return eq, stale


def in_sample(name: str, fraction: float) -> bool:
    """A fixed sample of mutants: the same names for every run, whatever the order or the machine."""
    digest = hashlib.sha256(name.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") < fraction * 2**64


def interval(killed: int, n: int) -> tuple[float, float]:
    """95 % Clopper-Pearson interval of a score estimated from a sample of n mutants (scipy)."""
    from scipy.stats import binomtest

    ci = binomtest(killed, n).proportion_ci(confidence_level=0.95, method="exact")
    return ci.low, ci.high


def stratified(by_file: dict[str, Counter]) -> tuple[float, float, float] | None:
    """The score of the whole scope estimated from per-module samples (stratified sampling).

    Module m has N_m mutants, of which n_m were checked; its non-equivalent share and its score p_m are
    estimated from them. The estimate is the sum of the modules' estimated non-equivalent mutants times
    p_m over their sum; its variance sums (W_m^2 p_m (1 - p_m) / (n_m - 1)) (1 - n_m / N_m) (finite
    population correction: a module checked in full adds none). The interval is the normal one.
    """
    strata = []
    for c in by_file.values():
        checked = c["killed"] + c["alive"] + c["equivalent"]
        n = c["killed"] + c["alive"]
        if n:
            strata.append((c["mutants"] * n / checked, n, c["killed"] / n, checked / c["mutants"]))
    total = sum(w for w, *_ in strata)
    if not total:
        return None
    est = sum(w * p for w, _, p, _ in strata) / total
    var = sum((w / total) ** 2 * p * (1 - p) / max(n - 1, 1) * (1 - f) for w, n, p, f in strata)
    half = 1.959964 * var ** 0.5
    return est, max(0.0, est - half), min(1.0, est + half)


def alive_in(report: dict) -> set[str]:
    """The mutants a report's run left alive (checked and not killed)."""
    return {n for n, st in report["statuses"].items() if st not in KILLED and st != "not checked"}


def read_kills(work: Path) -> dict[str, str]:
    """mutant -> the first test that failed on it (kill_recorder.py)."""
    out: dict[str, str] = {}
    path = work / "kills.tsv"
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            mutant, _, test = line.partition("\t")
            out.setdefault(mutant, test)
    return out


def diff_of(work: Path, name: str) -> str:
    r = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=work, capture_output=True, text=True)
    return (r.stdout or r.stderr).strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scope", choices=sorted(SCOPES), default="all")
    ap.add_argument("--jobs", type=int, default=2, help="mutmut --max-children (default 2)")
    ap.add_argument("--work", type=Path, help="scratch folder (default $TMPDIR/bibr-mutation-SCOPE)")
    ap.add_argument("--source-rev", help="take bibr_tui/, maps/ and pyproject.toml from this git revision "
                    "(default: the work tree)")
    ap.add_argument("--tests-rev", help="take tests/ from this git revision (e.g. HEAD: the score before new tests)")
    ap.add_argument("--with-tests", nargs="+", default=[], metavar="FILE",
                    help="then copy these test files from the work tree over them")
    ap.add_argument("--fresh", action="store_true", help="delete the scratch folder first")
    ap.add_argument("--no-run", action="store_true", help="only read the results of an earlier run")
    ap.add_argument("--diffs", action="store_true", help="print the diff of every mutant left alive (mutmut show)")
    ap.add_argument("--report", type=Path, help="write the results as JSON here")
    ap.add_argument("--rerun-survivors-of", type=Path, metavar="REPORT",
                    help="run only the mutants that an earlier --report left alive; the others keep its verdict")
    ap.add_argument("--markdown", type=Path, help="write the list of the baseline's survivors (with "
                    "--rerun-survivors-of) or of this run's, each killed (by which test), equivalent or alive")
    ap.add_argument("--only-tests", nargs="+", metavar="FILE", help="run these test files only (a new folder's "
                    "setup.cfg): with --rerun-survivors-of, whether new tests kill what the old ones left alive, "
                    "without running the old ones again")
    ap.add_argument("--pending", nargs="+", metavar="MODULE", help="run only the mutants of these modules "
                    "(e.g. bibr_tui.world.motion) that an earlier, interrupted run in --work did not check")
    ap.add_argument("--sample", type=float, metavar="FRACTION", help="with --pending: run only this fraction of "
                    "the unchecked mutants, a fixed sample (the mutants whose name's SHA-256 falls below it), so "
                    "the score of a module too big for the time at hand is estimated, with its 95 %% interval")
    ap.add_argument("mutants", nargs="*", help="re-run only these mutant names or globs")
    args = ap.parse_args(argv)
    bad = [t for t in args.only_tests or [] if not (REPO / t).is_file()]
    if bad:  # nargs="+" also takes the mutant names that follow it
        ap.error(f"--only-tests: not a test file: {', '.join(bad)} (give mutant names before --only-tests)")
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print("mutmut is not installed: python -m pip install 'mutmut==3.8.1'", file=sys.stderr)
        return 2
    work = (args.work or Path(tempfile.gettempdir()) / f"bibr-mutation-{args.scope}").resolve()
    if args.fresh and work.exists():
        shutil.rmtree(work)
    baseline = json.loads(args.rerun_survivors_of.read_text()) if args.rerun_survivors_of else None
    started = time.monotonic()
    if not args.no_run:
        if not (work / "bibr_tui").exists():
            if work.exists():
                shutil.rmtree(work)
            work.mkdir(parents=True)
            copy_tree(work, args.source_rev, args.tests_rev, args.with_tests)
        if (work / "setup.cfg").exists():  # written once: a changed configuration makes mutmut start over
            cfg = configparser.ConfigParser()
            cfg.read(work / "setup.cfg")
            tests = cfg["mutmut"]["pytest_add_cli_args_test_selection"].split()
        else:
            tests = write_config(work, args.scope, args.only_tests)
        (work / "mutants").mkdir(exist_ok=True)
        shutil.copy2(HERE / "kill_recorder.py", work / "mutants" / "bibr_kill_recorder.py")
        print(f"mutation: scope {args.scope} in {work}; tests: {' '.join(Path(t).name for t in tests)}", flush=True)
        names = list(args.mutants)
        if args.pending:
            pending = [n for n, st in read_results(work).items()
                       if st == "not checked" and any(n.startswith(m + ".") for m in args.pending)]
            if args.sample is not None:
                pending = [n for n in pending if in_sample(n, args.sample)]
            print(f"mutation: {len(pending)} mutants of {', '.join(args.pending)} not checked yet", flush=True)
            if not pending:
                names = None
            names = (names or []) + pending if names is not None else None
        if baseline is not None:
            names += sorted(alive_in(baseline))
            print(f"mutation: re-running the {len(names)} mutants that {args.rerun_survivors_of} left alive", flush=True)
        cmd = ["mutmut", "run", "--max-children", str(args.jobs), *(names or [])]
        if os.nice(0) < 19:
            cmd = ["nice", "-n", "19", *cmd]
        env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "BIBR_MUTATION_KILLS": str(work / "kills.tsv")}
        if "bibr_kill_recorder" not in (work / "setup.cfg").read_text():
            # a folder made before the plugin was in setup.cfg: load it without changing the configuration
            env["PYTEST_PLUGINS"] = "bibr_kill_recorder"
        rc = subprocess.run(cmd, cwd=work, env=env).returncode if names is not None else 0
        if rc != 0:
            print(f"mutation: mutmut exited {rc}", file=sys.stderr)
            return rc
    elapsed = time.monotonic() - started
    results = read_results(work)
    killed_by = read_kills(work)
    if baseline is not None:
        rerun = alive_in(baseline)
        results = {**baseline["statuses"],
                   **{n: st for n, st in results.items() if n in rerun and st != "not checked"}}
    counts = Counter(results.values())
    checked = {n: st for n, st in results.items() if st != "not checked"}
    eq, stale = load_equivalent(work, sorted(n for n, st in checked.items() if st not in KILLED))
    killed = sum(1 for st in checked.values() if st in KILLED)
    denominator = len(checked) - len(eq)
    survivors = sorted(n for n, st in checked.items() if st not in KILLED and n not in eq)
    score = killed / denominator if denominator else 1.0
    by_file: dict[str, Counter] = {}
    for n, st in results.items():
        module = module_of(n)
        c = by_file.setdefault(module, Counter())
        c["mutants"] += 1
        c["not checked" if st == "not checked" else "killed" if st in KILLED else
          "equivalent" if n in eq else "alive"] += 1
        c["timeout"] += st == "timeout"
    print(f"\nmutation: {len(results)} mutants, {dict(counts)}")
    print(f"  {'module':32s} {'mutants':>7s} {'killed':>7s} {'(t/o)':>6s} {'equiv.':>7s} {'alive':>7s} "
          f"{'unchecked':>9s}  score")
    for module, c in sorted(by_file.items()):
        n = c["killed"] + c["alive"]
        note = "" if not n else f"  {100 * c['killed'] / n:5.1f} %"
        if n and c["not checked"]:
            low, high = interval(c["killed"], n)
            note += f" (sample of {n}: 95 % interval {100 * low:.1f}-{100 * high:.1f} %)"
        print(f"  {module:32s} {c['mutants']:7d} {c['killed']:7d} {c['timeout']:6d} {c['equivalent']:7d} "
              f"{c['alive']:7d} "
              f"{c['not checked']:9d}{note}")
    estimate = stratified(by_file)
    if estimate is not None and any(c["not checked"] for c in by_file.values()):
        est, low, high = estimate
        print(f"mutation: estimated score of the whole scope {100 * est:.1f} % (95 % interval {100 * low:.1f}-"
              f"{100 * high:.1f} %), each module weighted by its size; modules with no checked mutant left out")
    print(f"mutation: score {killed}/{denominator} = {100 * score:.1f} % of the checked non-equivalent mutants "
          f"killed ({len(checked)} checked, {len(eq)} equivalent, {len(survivors)} alive)"
          + ("" if args.no_run else f", {elapsed / 60:.1f} min"))
    timeouts = sum(1 for st in checked.values() if st == "timeout")
    if timeouts:
        print(f"mutation: {timeouts} of the kills are timeouts; counted as survivors instead: "
              f"{killed - timeouts}/{denominator} = {100 * (killed - timeouts) / denominator:.1f} %")
    for n in stale:
        print(f"  stale equivalent entry (listed for another mutation, counted alive): {n}")
    if args.diffs:
        for n in survivors:
            print(f"\n--- {n}: {results[n]}\n{diff_of(work, n)}")
    else:
        for n in survivors:
            print(f"  alive: {n} ({results[n]})")
    if args.report:
        args.report.write_text(json.dumps({
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "scope": args.scope, "source_rev": args.source_rev, "tests_rev": args.tests_rev,
            "with_tests": args.with_tests, "seconds": round(elapsed),
            "counts": dict(counts), "killed": killed, "denominator": denominator, "score": score,
            "estimate": None if estimate is None else dict(zip(("score", "low", "high"), estimate)),
            "modules": {m: dict(c) for m, c in sorted(by_file.items())},
            "equivalent": eq, "stale_equivalent": stale, "alive": {n: results[n] for n in survivors},
            "mutation": {n: mutation_of(work, n) for n in survivors},
            "killed_by": {n: killed_by[n] for n in results if n in killed_by}, "statuses": results,
        }, indent=1))
    if args.markdown:
        listed = sorted(alive_in(baseline or {"statuses": results}))
        lines = ["| mutant | verdict |", "| --- | --- |"]
        for n in listed:
            st = results[n]
            if st in KILLED:
                verdict = f"killed by `{killed_by[n]}`" if n in killed_by else f"{st}"
            elif n in eq:
                verdict = f"equivalent: {eq[n]}"
            else:
                verdict = f"**alive** ({st})"
            lines.append(f"| `{n}` | {verdict} |")
        args.markdown.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
