"""The report's tests, adjusted by Holm's method within three families.

- *the paper's claim* (:func:`~bibr_tui.report.paper.paper_claim`): Fig. 3's success after the first full
  round on the claim's maps (the asymmetric task), the pooled test the paper's headline is about. It is
  the replication's one confirmatory hypothesis, stated before the data (the paper's abstract), so it is
  judged alone at 5 %, not diluted by the exploratory tests: a family of its own (of one, with one map of
  the task: p_holm = p);
- *pooled* (the paper's way: every episode or game one observation): the ultimate failure rate's test,
  Table I's pooled tests (demonstrations, then rollouts), then per map (in the report's order) Fig. 3-7's
  but the claim's;
- *participant level* (:mod:`.levels`): Table I's paired t-tests, then per map Fig. 3-7's tests on the
  participant means.

Table I's mixed models are in no family: each asks the question of its row's paired t-test of the same
participants (in a balanced design it is that test), and counting both would count the question twice;
their ``p_holm`` stays None. A test without a p (for want of data) is left out. Each test keeps its raw
``p`` and gets ``p_holm``, adjusted within its family. Pooled and participant level apart, because the two
conventions ask the same questions of the same data (in Experiment 2, with one game per participant, the
two tests of a figure are the same test): one family of both would count each question twice. Holm's
adjustment holds the family-wise error rate at 5 % whatever the dependence between the tests of a family.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import replace
from typing import Any

from bibr_tui.report.paper import claim_maps
from bibr_tui.report.results import FactorialMap, Pilot, Report
from bibr_tui.report.stats import holm

#: the families, in the order the text names them
FAMILIES = ("claim", "pooled", "participant")


def report_tests(rep: Report) -> Iterator[tuple[str, Any]]:
    """``(path, test)`` of every test of the report (a :class:`~.stats.MethodTest` or a
    :class:`~.stats.MixedEffect`), in the families' order; ``path`` as in the JSON."""
    yield "participants.ultimate_failure_test", rep.participants.ultimate_failure_test
    yield from _pilot_tests(rep.pilot)
    for map_name, fac in rep.factorial.items():
        yield from _map_tests(map_name, fac)


def _pilot_tests(pilot: Pilot) -> Iterator[tuple[str, Any]]:
    for k, t in pilot.demonstration_tests.items():
        yield f"pilot.tests.demonstrations.{k}", t
    for k, t in pilot.rollout_tests.items():
        yield f"pilot.tests.rollouts.{k}", t
    for k, pf in pilot.participant_level.items():
        yield f"pilot.participant_level.{k}.test", pf.test
        if pf.mixed is not None:
            yield f"pilot.participant_level.{k}.mixed_model", pf.mixed


def _map_tests(map_name: str, fac: FactorialMap) -> Iterator[tuple[str, Any]]:
    for k, t in fac.tests.items():
        yield f"factorial.{map_name}.tests.{k}", t
    for k, pf in fac.participant_level.items():
        yield f"factorial.{map_name}.participant_level.{k}.test", pf.test


def is_participant_level(path: str) -> bool:
    """Whether a test of :func:`report_tests` is a participant-level one (the family, or a mixed model)."""
    return ".participant_level." in path


def family_of(path: str) -> str | None:
    """The family of a test of :func:`report_tests` (:data:`FAMILIES`), None for a mixed model."""
    if path.endswith(".mixed_model"):
        return None
    if is_participant_level(path):
        return "participant"
    if path in {f"factorial.{m}.tests.first_full_round_success" for m in claim_maps()}:
        return "claim"
    return "pooled"


def with_holm(rep: Report) -> Report:
    """The report with every test's ``p_holm`` set (Holm within each family of :func:`family_of`)."""
    adjusted = {}
    for family in FAMILIES:
        items = [(path, t) for path, t in report_tests(rep) if family_of(path) == family]
        adjusted.update({path: replace(t, p_holm=q)
                         for (path, t), q in zip(items, holm([t.p for _, t in items]), strict=True)})

    def tests(prefix: str, d: Mapping[str, Any]) -> dict[str, Any]:
        return {k: adjusted[prefix + k] for k in d}

    def levels(prefix: str, d: Mapping[str, Any]) -> dict[str, Any]:
        return {k: replace(pf, test=adjusted[f"{prefix}{k}.test"],
                           mixed=adjusted.get(f"{prefix}{k}.mixed_model", pf.mixed)) for k, pf in d.items()}

    pilot = replace(rep.pilot, demonstration_tests=tests("pilot.tests.demonstrations.", rep.pilot.demonstration_tests),
                    rollout_tests=tests("pilot.tests.rollouts.", rep.pilot.rollout_tests),
                    participant_level=levels("pilot.participant_level.", rep.pilot.participant_level))
    factorial = {m: replace(fac, tests=tests(f"factorial.{m}.tests.", fac.tests),
                            participant_level=levels(f"factorial.{m}.participant_level.", fac.participant_level))
                 for m, fac in rep.factorial.items()}
    participants = replace(rep.participants,
                           ultimate_failure_test=adjusted["participants.ultimate_failure_test"])
    return replace(rep, participants=participants, pilot=pilot, factorial=factorial)
