"""Simulated session files are the golden ones, byte for byte but for their timestamps (issue 27 item 3):
the speed work on simulated participants changes nothing they do or record.

The digests were written by ``scripts/sim_golden.py`` (10 participants a case) with the code of
f1b7859, before that work; this test runs the first participants of three of its cases: both BIBR and
joint (factorial, seed 2: participant 1 is joint, 2 BIBR) with either participant model, and a pilot
session (both methods, 6 rounds x 5 demonstrations) of model 2. tests/core/test_simulate.py's golden
test covers factorial seed 1 (two BIBR participants). The whole check, by hand:
``python scripts/sim_golden.py --participants 10 --check FILE``.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.study.headless import NoiseModel
from bibr_tui.study.participant import Population
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.simulate import simulate


def blank_times(text: str) -> str:
    """The text with started_at / finished_at emptied (as scripts/sim_golden.py blanks them)."""
    return re.sub(r'"(started_at|finished_at)":\s*"[^"]*"', r'"\1":""', text)


#: (protocol, model, seed, participants) -> the sha256 of each session file, timestamps blanked
GOLDEN = {
    ("factorial", "1", 2, 2): ("390cdfec97ba4bcf6f3b47b9fa8212746a854a8f5e84b4a18317f04e224a72ca",
                               "ada609580b3b65a1544b748896900a35792903d5e8414cb512c8950741801ced"),
    ("factorial", "2", 2, 2): ("a4b55bcad921074602239260ecf53bd1fee49e1b231abd0872b546155739628f",
                               "4bc9c52b8da1f0357b2747e99d1696ef8bef4a209352def523c5fd7e9b1e30a0"),
    ("pilot", "2", 1, 1): ("ca54a2390e7a16220277e24720cb4660251366f40a4e02e692e6077a140debd3",),
}


@pytest.mark.parametrize("case", list(GOLDEN), ids=lambda c: f"{c[0]}-model{c[1]}-seed{c[2]}")
def test_simulated_sessions_are_the_golden_ones(tmp_path, case):
    protocol, model, seed, participants = case
    noise = NoiseModel() if model == "1" else Population()
    paths = simulate(load_protocol(protocol), SessionStore(tmp_path), participants=participants, seed=seed,
                     noise=noise)
    got = tuple(hashlib.sha256(blank_times(Path(p).read_text(encoding="utf-8")).encode()).hexdigest()
                for p in paths)
    assert got == GOLDEN[case]


def test_the_digest_ignores_the_timestamps_and_nothing_else():
    a = '{"started_at": "2026-12-20T23:41:00Z", "x": 1, "finished_at":"2026-12-20T23:42:00Z"}'
    b = '{"started_at": "2027-01-01T00:00:00Z", "x": 1, "finished_at":"2027-01-01T00:01:00Z"}'
    assert blank_times(a) == blank_times(b)
    assert blank_times(a) != blank_times(a.replace('"x": 1', '"x": 2'))
