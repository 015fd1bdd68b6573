"""``datapackage.json`` (docs/export.md): the export as a Frictionless Tabular Data Package that the
``frictionless`` library validates — every row's types, the primary keys' uniqueness, the foreign
keys — and that catches a broken table."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.export.dictionary import TABLES
from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate
from builders import SMALL_PROTOCOL

# (found, not imported, at collection: every xdist worker collects this module, and only one of them runs it)
if importlib.util.find_spec("frictionless") is None:
    pytest.skip("could not import 'frictionless' (in the test extra)", allow_module_level=True)


@pytest.fixture(scope="module")
def export_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pkg")
    store = SessionStore(root / "data")
    proto = parse_protocol(SMALL_PROTOCOL, "<protocol>")
    for k, condition in enumerate(("bibr", "joint")):
        simulate(proto, store, participants=1, seed=40 + k, noise=NoiseModel(), condition=condition, motion="cells")
    rec = json.loads(next((store.sessions_dir).glob("*.json")).read_text())
    rec.update(session_id="p-x_20260101T000000Z_abcdef", participant_id="p-x", simulated=False,
               survey={"ratings": {"one": 2}, "comments": {"one": "fine, \"mostly\"\n"}})
    (store.sessions_dir / f"{rec['session_id']}.json").write_text(json.dumps(rec))
    assert main(["export", str(root / "e"), "--data-dir", str(store.data_dir), "--include-simulated"]) == 0
    return root / "e"


def validate(folder: Path):
    import frictionless

    return frictionless.validate(str(folder / "datapackage.json"))


def errors(report) -> list[tuple[str, str]]:
    return [(task.name, e.type) for task in report.tasks for e in task.errors]


def test_the_export_is_a_valid_data_package(export_dir):
    report = validate(export_dir)
    assert report.valid, errors(report)[:10]
    pkg = json.loads((export_dir / "datapackage.json").read_text())
    assert [r["name"] for r in pkg["resources"]] == [t.name for t in TABLES]
    by_name = {r["name"]: r for r in pkg["resources"]}
    assert by_name["ticks"]["schema"]["primaryKey"] == ["session_id", "game", "round", "episode", "tick", "block"]
    assert by_name["episode_blocks"]["schema"]["foreignKeys"] == [
        {"fields": ["session_id", "game", "round", "episode"],
         "reference": {"resource": "episodes", "fields": ["session_id", "game", "round", "episode"]}}]
    fields = {f["name"]: f for f in by_name["sessions"]["schema"]["fields"]}
    assert fields["started_at"]["type"] == "datetime" and fields["finished"]["type"] == "boolean"
    assert by_name["survey"]["rows"] == 2 and by_name["ticks"]["rows"] > 100


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _edit(path: Path, fn) -> None:
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    path.write_text("".join(fn(lines)), encoding="utf-8")


def test_a_duplicate_key_a_dangling_row_and_a_bad_value_are_caught(export_dir, tmp_path):
    bad = _copy(export_dir, tmp_path / "bad")
    _edit(bad / "episode_blocks.csv", lambda ls: [*ls, ls[1]])  # a row twice: the primary key is not unique
    # a tick of an episode that is not in `episodes`: the foreign key fails
    _edit(bad / "ticks.csv", lambda ls: [ls[0], ls[1].replace(",1,", ",99,", 1), *ls[2:]])
    _edit(bad / "sessions.csv", lambda ls: [ls[0], ls[1].replace(",true,", ",yes,", 1), *ls[2:]])
    found = {t for _, t in errors(validate(bad))}
    assert {"primary-key", "foreign-key", "type-error"} <= found, found
