"""pytest plugin for scripts/mutation/run.py (loaded in the mutation runs only).

1. Records which test killed each mutant. mutmut runs a mutant's tests with ``-x`` and the mutant's
   name in ``MUTANT_UNDER_TEST``; the first failing test is the one that killed it. Each failure is
   appended, as ``mutant<TAB>test``, to the file named by ``BIBR_MUTATION_KILLS``.
2. Runs a mutant's tests fastest first (durations from mutmut's own stats): the verdict is the same
   (mutmut stops at the first failure, and a survivor runs them all), but most mutants die in a
   fast unit test instead of after whichever slow test the set order put first.
3. Empties the process-wide cache of joint cost-to-go tables (learning/demonstrator.py) before every
   test. mutmut maps each function to the tests that run it, in one process: with the cache, only
   the first test that needs a map's table would run ``JointValues.__init__``, and its mutants would
   never meet the test that checks the table against the rules (the Bellman test).
"""

from __future__ import annotations

import json
import os
import sys


def pytest_collection_modifyitems(session, config, items):
    if "__mutmut_" not in os.environ.get("MUTANT_UNDER_TEST", ""):
        return
    try:
        with open("mutmut-stats.json", encoding="utf-8") as f:
            durations = json.load(f)["duration_by_test"]
    except (OSError, ValueError, KeyError):
        return
    items.sort(key=lambda item: durations.get(item.nodeid, 0.5))


def pytest_runtest_setup(item):
    demonstrator = sys.modules.get("bibr_tui.learning.demonstrator")
    if demonstrator is not None:
        demonstrator._JOINT_VALUES.clear()


def pytest_runtest_logreport(report):
    if not report.failed:
        return
    mutant = os.environ.get("MUTANT_UNDER_TEST", "")
    out = os.environ.get("BIBR_MUTATION_KILLS")
    if out and "__mutmut_" in mutant:
        with open(out, "a", encoding="utf-8") as f:
            f.write(f"{mutant}\t{report.nodeid}\n")
