"""What a reader of session files accepts (bibr_tui/records/read.py): ``check_record`` names the first
thing a file lacks that every reader relies on, and a ``SessionSource`` is a record or a problem, never
both or neither. Expected values come from docs/data-format.md, the modules' docstrings and the texts a
researcher reads (the reason a session file is refused), worked out by hand from hand-made records."""

from __future__ import annotations

import pytest

from bibr_tui.records.read import SessionSource


def test_a_session_source_has_a_record_or_a_problem_never_both_or_neither(tmp_path):
    """A file read is used (its record) or skipped (its problem): every reader lists a skipped file
    with its problem, so a source with neither would be skipped without a reason."""
    p = tmp_path / "sessions" / "s.json"
    assert SessionSource(p, tmp_path, "s", None, "not valid JSON").skipped == (str(p), "not valid JSON")
    for record, problem in ((None, None), ({"session_id": "s"}, "not valid JSON")):
        with pytest.raises(ValueError, match="either a record or a problem"):
            SessionSource(p, tmp_path, "s", record, problem)
