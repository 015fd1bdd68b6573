"""bibr-tui export: the tidy tables read back with the standard library, against the session JSON,
row by row — every tick of every episode, every key, every survey answer — for both motion models
and the version-1 files; Parquet equal to CSV; the export folder's refusals; bad files skipped."""

from __future__ import annotations

import csv
import hashlib
import json
import shutil
import sys
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.export.dictionary import (
    DICTIONARY_COLUMNS,
    DOC_BEGIN,
    DOC_END,
    TABLE_BY_NAME,
    TABLES,
    dictionary_rows,
    markdown_table,
)
from bibr_tui.records.store import SessionStore
from bibr_tui.study.headless import NO_NOISE
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate

V1 = Path(__file__).parents[1] / "data" / "v1"
DOC = Path(__file__).parents[2] / "docs" / "export.md"

SMALL = """
name = "small"
conditions = ["bibr", "joint"]
[defaults]
demos_per_round = 2
max_rounds = 2
[[games]]
label = "warm-up"
map = "pilot"
practice = true
[[games]]
label = "one"
map = "symmetric"
[[games]]
label = "two"
map = "asymmetric"
"""

#: the keys of docs/data-format.md, written out here rather than taken from bibr_tui.world.blocks
KEYS = {"w": (0, "up"), "s": (0, "down"), "a": (0, "left"), "d": (0, "right"),
        "up": (1, "up"), "down": (1, "down"), "left": (1, "left"), "right": (1, "right")}
SURVEY = {"ratings": {"one": 2, "two": 5},
          "comments": {"one": " easy, \"mostly\"\n", "two": "two hands…\nexhausting; à la fin, 50 %"}}


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Path:
    """A data dir: 2 simulated participants in pixels, 1 in cells, and one person's session (a copy of
    a simulated one, with an exit survey whose comments need CSV quoting)."""
    root = tmp_path_factory.mktemp("lab")
    store = SessionStore(root / "data")
    proto = parse_protocol(SMALL, "<protocol>")
    simulate(proto, store, participants=2, seed=5, noise=NoiseModel())
    simulate(proto, store, participants=1, seed=6, noise=NO_NOISE, motion="cells")
    rec = json.loads((store.sessions_dir / "sim-small-5-001.json").read_text())
    rec.update(session_id="p-person_20260101T000000Z_abcdef", participant_id="p-person", simulated=False,
               survey=SURVEY)
    # an AZERTY keyboard's w: no movement key there, logged by its own name (not the left hand's up)
    first = rec["games"][0]["rounds"][0]["demonstrations"][0]
    first["keys"].insert(0, {"t_ms": 0.0, "key": "w", "outcome": "unknown"})
    (store.sessions_dir / f"{rec['session_id']}.json").write_text(json.dumps(rec), encoding="utf-8")
    return store.data_dir


def records(data_dir: Path) -> list[dict]:
    return [json.loads(p.read_text(encoding="utf-8")) for p in sorted((data_dir / "sessions").glob("*.json"))]


def read_table(folder: Path, name: str) -> list[dict]:
    """A CSV table read with the csv module, each value parsed by its type in the data dictionary."""
    types = {c.name: c.type for c in TABLE_BY_NAME[name].columns}
    parse = {"int": int, "float": float, "string": str, "bool": {"true": True, "false": False}.__getitem__,
             "timestamp": str}
    with open(folder / f"{name}.csv", encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == TABLE_BY_NAME[name].names
        return [{k: (None if v == "" else parse[types[k]](v)) for k, v in row.items()} for row in reader]


def export(*argv: str) -> int:
    return main(["export", *map(str, argv)])


def xy(pos, motion):
    """docs/export.md: x horizontal, y vertical; cells are recorded [row, col]."""
    return (pos[1], pos[0]) if motion == "cells" else (pos[0], pos[1])


def check_tables(out: Path, recs: list[dict]) -> dict[str, int]:
    """Every table of ``out`` against the session records, row by row; returns the rows per table."""
    tables = {t.name: read_table(out, t.name) for t in TABLES}
    keyed = {}
    for t in TABLES:
        rows = tables[t.name]
        keyed[t.name] = {tuple(r[k] for k in t.key): r for r in rows}
        assert len(keyed[t.name]) == len(rows), f"{t.name}: a key is not unique"
    expected = {t.name: 0 for t in TABLES}
    for s in recs:
        sid = s["session_id"]
        row = keyed["sessions"][(sid,)]
        assert (row["participant_id"], row["simulated"], row["protocol"], row["condition"], row["seed"]) == \
            (s["participant_id"], s["simulated"], s["protocol"], s["condition"], s["seed"])
        assert row["finished"] is bool(s["finished_at"]) and row["n_games"] == len(s["games"])
        assert row["motion"] == s["settings"].get("motion", "cells")
        assert row["tick_ms"] == s["settings"]["tick_ms"] and row["has_survey"] is (s["survey"] is not None)
        expected["sessions"] += 1
        for g_no, g in enumerate(s["games"], 1):
            motion = (g.get("motion") or {}).get("motion", "cells")
            blocks = range(g.get("n_blocks", 2))  # every per-block table: one row per block of the game
            grow = keyed["games"][(sid, g_no)]
            assert (grow["label"], grow["map"], grow["method"], grow["practice"], grow["status"], grow["motion"],
                    grow["units"], grow["map_rows"], grow["n_rounds"], grow["n_blocks"]) == \
                (g["label"], g["map"], g["method"], g["practice"], g["status"], motion,
                 {"pixels": "px", "cells": "cell"}[motion], len(g["map_rows"]), len(g["rounds"]), len(blocks))
            assert (grow["group_size"], grow["group_order"], grow["block_sequence"]) == \
                (g.get("group_size"), g.get("group_order"),
                 " ".join(map(str, g["block_sequence"])) if "block_sequence" in g else None)
            expected["games"] += 1
            for r in g["rounds"]:
                rrow = keyed["rounds"][(sid, g_no, r["index"])]
                assert (rrow["demonstrated_0"], rrow["demonstrated_1"]) == \
                    (0 in r["demonstrated_agents"], 1 in r["demonstrated_agents"])
                assert rrow["n_demonstrations"] == len(r["demonstrations"])
                assert rrow["rollout_status"] == (r["rollout"]["status"] if r["rollout"] else None)
                trained = {t["agent"]: t for t in r["training"]}
                for t in r["training"]:
                    if t["agent"] < 2:
                        assert rrow[f"training_rows_{t['agent']}"] == t["rows"]
                expected["rounds"] += 1
                for i in blocks:
                    row = keyed["round_blocks"][(sid, g_no, r["index"], i)]
                    t = trained.get(i)
                    assert (row["demonstrated"], row["trained"], row["training_rows"], row["training_random_state"]) \
                        == (i in r["demonstrated_agents"], t is not None, t and t["rows"], t and t["random_state"])
                    assert row["training_classes"] == (None if t is None else " ".join(
                        h for h in ("up", "down", "left", "right") if h in t["classes"]))
                    expected["round_blocks"] += 1
                eps = [*r["demonstrations"], *([r["rollout"]] if r["rollout"] else [])]
                for e_no, ep in enumerate(eps, 1):
                    key = (sid, g_no, r["index"], e_no)
                    erow = keyed["episodes"][key]
                    assert (erow["kind"], erow["status"], erow["n_ticks"]) == (ep["kind"], ep["status"],
                                                                              len(ep["ticks"]))
                    for name in ("steps", "turns", "bumps", "collisions"):
                        assert [erow[f"{name}_0"], erow[f"{name}_1"]] == ep["metrics"][name][:2]  # blocks 0, 1
                    for i in (0, 1):
                        assert (erow[f"start_x_{i}"], erow[f"start_y_{i}"]) == xy(ep["start_positions"][i], motion)
                        assert (erow[f"final_x_{i}"], erow[f"final_y_{i}"]) == xy(ep["final_positions"][i], motion)
                    assert erow["success"] == ep.get("success") and erow["horizon"] == ep.get("horizon")
                    assert erow["end_reason"] == ep.get("end_reason")
                    assert erow["n_keys"] == (len(ep["keys"]) if ep["kind"] == "demonstration" else None)
                    expected["episodes"] += 1
                    assert erow["duration_ms"] == (None if not ep["ticks"] else ep["ticks"][-1]["t_ms"]
                                                   if ep["kind"] == "demonstration"
                                                   else len(ep["ticks"]) * s["settings"]["tick_ms"])
                    for i in blocks:
                        brow = keyed["episode_blocks"][(*key, i)]
                        driven = [t["controllers"][i] for t in ep["ticks"] if t["controllers"][i] != "done"]
                        assert brow["driver"] == (None if not driven else {"human": "person", "hold": "waiting"}
                                                  .get(driven[0], driven[0]))
                        assert brow["demonstrated"] is (i in r["demonstrated_agents"])
                        assert [brow[m] for m in ("steps", "turns", "bumps", "collisions")] == \
                            [ep["metrics"][m][i] for m in ("steps", "turns", "bumps", "collisions")]
                        assert (brow["method"], brow["map"], brow["practice"], brow["condition"]) == \
                            (g["method"], g["map"], g["practice"], s["condition"])
                        assert brow["success"] == ep.get("success") and brow["n_blocks"] == len(blocks)
                        assert (brow["start_x"], brow["start_y"]) == xy(ep["start_positions"][i], motion)
                        assert (brow["final_x"], brow["final_y"]) == xy(ep["final_positions"][i], motion)
                        if ep["kind"] == "rollout":
                            assert ep["success_rate"] == sum(keyed["episode_blocks"][(*key, j)]["home"]
                                                             for j in blocks) / len(blocks)
                        expected["episode_blocks"] += 1
                    for t_no, tick in enumerate(ep["ticks"]):
                        for i in blocks:
                            trow = keyed["ticks"][(*key, t_no, i)]
                            assert (trow["x"], trow["y"]) == xy(tick["positions"][i], motion)
                            assert (trow["action"], trow["controller"], trow["bumped"], trow["blocked"]) == \
                                (tick["actions"][i], tick["controllers"][i], tick["bumped"][i], tick["blocked"][i])
                            # one convention: the time of the tick's move (a rollout records k × tick_ms)
                            t_ms = tick["t_ms"] if ep["kind"] == "demonstration" else \
                                (t_no + 1) * s["settings"]["tick_ms"]
                            assert trow["t_ms"] == t_ms and trow["kind"] == ep["kind"]
                            assert trow["motion"] == motion
                            expected["ticks"] += 1
                    for k_no, k in enumerate(ep.get("keys") or []):
                        krow = keyed["keys"][(*key, k_no)]
                        block, heading = KEYS.get(k["key"], (None, None))
                        if k.get("outcome") in ("command", "unknown"):  # no movement key: no role
                            block, heading = None, None
                        if len(blocks) != 2:  # 3 or 4 blocks: the recorded block
                            block = k.get("block")
                        assert (krow["t_ms"], krow["key"], krow["block"], krow["heading"]) == \
                            (k["t_ms"], k["key"], block, heading)
                        assert (krow["typed"], krow["physical"]) == (k.get("typed"), k.get("physical"))
                        expected["keys"] += 1
        for label, rating in ((s["survey"] or {}).get("ratings") or {}).items():
            srow = keyed["survey"][(sid, label, "rating")]
            game = next(n for n, g in enumerate(s["games"], 1) if g["label"] == label and not g["practice"])
            assert (srow["rating"], srow["comment"], srow["game"]) == (rating, None, game)
            assert srow["method"] == s["games"][game - 1]["method"]
            expected["survey"] += 1
        for label, comment in ((s["survey"] or {}).get("comments") or {}).items():
            srow = keyed["survey"][(sid, label, "comment")]
            assert (srow["comment"], srow["rating"]) == (comment, None)
            expected["survey"] += 1
    assert {name: len(rows) for name, rows in tables.items()} == expected
    return expected


def test_every_row_of_every_table_matches_the_session_files(lab, tmp_path, capsys):
    out = tmp_path / "export"
    assert export(out, "--data-dir", lab, "--include-simulated") == 0
    stdout, stderr = capsys.readouterr()
    recs = records(lab)
    assert {r["settings"]["motion"] for r in recs} == {"pixels", "cells"}
    counts = check_tables(out, recs)
    assert counts["ticks"] > 1000 and counts["keys"] > 50 and counts["survey"] == 4
    assert stderr == ""
    assert "exported 4 sessions" in stdout and f"{counts['ticks']:>10,} rows" in stdout
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["rows"] == counts and manifest["sessions"] == 4 and manifest["skipped"] == []
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{t.name}.csv" for t in TABLES] + ["datadictionary.csv", "datapackage.json", "manifest.json"])


def test_a_key_that_is_no_movement_key_has_no_block_or_heading(lab):
    """On AZERTY, ``w`` moves nothing and is logged as ``unknown`` under its own name: the keys table gives
    it no block and no heading (QWERTY's w would be the left block's up)."""
    from bibr_tui.export.tables import session_rows

    rec = next(r for r in records(lab) if r["participant_id"] == "p-person")
    rows = session_rows(rec)["keys"]
    first = rows[0]
    assert (first["key"], first["outcome"], first["block"], first["heading"]) == ("w", "unknown", None, None)
    applied = [r for r in rows if r["outcome"] == "applied"]
    assert applied and all(r["block"] in (0, 1) and r["heading"] for r in applied)  # (movement keys keep theirs)


def test_simulated_sessions_are_left_out_unless_asked(lab, tmp_path):
    assert export(tmp_path / "e", "--data-dir", lab) == 0
    assert [r["session_id"] for r in read_table(tmp_path / "e", "sessions")] == ["p-person_20260101T000000Z_abcdef"]
    check_tables(tmp_path / "e", [r for r in records(lab) if not r["simulated"]])


def test_version_1_files_export_as_the_cells_model(tmp_path):
    data = tmp_path / "v1data"
    (data / "sessions").mkdir(parents=True)
    for p in V1.glob("*.json"):
        shutil.copy(p, data / "sessions" / p.name)
    assert export(tmp_path / "e", "--data-dir", data, "--include-simulated") == 0
    recs = records(data)
    assert {r["schema_version"] for r in recs} == {1}
    counts = check_tables(tmp_path / "e", recs)
    assert counts["sessions"] == 2 and counts["ticks"] > 0
    ticks = read_table(tmp_path / "e", "ticks")
    assert {(t["motion"], t["units"]) for t in ticks} == {("cells", "cell")}
    games = read_table(tmp_path / "e", "games")
    assert {(g["cell_px"], g["step_px"], g["block_px"]) for g in games} == {(1, 1, 1)}


def test_parquet_holds_the_same_rows_and_types_as_csv(lab, tmp_path):
    import pyarrow.parquet as pq

    assert export(tmp_path / "c", "--data-dir", lab, "--include-simulated") == 0
    assert export(tmp_path / "p", "--data-dir", lab, "--include-simulated", "--format", "parquet") == 0
    types = {"int": "int64", "float": "double", "bool": "bool", "string": "string", "timestamp": "timestamp[us, tz=UTC]"}
    for t in TABLES:
        table = pq.read_table(tmp_path / "p" / f"{t.name}.parquet")
        assert table.schema.names == list(t.names)
        assert [str(f.type) for f in table.schema] == [types[c.type] for c in t.columns]
        assert table.schema.field("session_id").metadata[b"meaning"].startswith(b"the session")
        stamps = [c.name for c in t.columns if c.type == "timestamp"]
        rows = [{k: v.isoformat().replace("+00:00", "Z") if k in stamps and v is not None else v
                 for k, v in row.items()} for row in table.to_pylist()]
        assert rows == read_table(tmp_path / "c", t.name), t.name
    assert (tmp_path / "p" / "datadictionary.csv").read_text() == (tmp_path / "c" / "datadictionary.csv").read_text()


def test_parquet_without_pyarrow_names_the_pip_command(lab, tmp_path, monkeypatch, capsys):
    for name in [m for m in sys.modules if m == "pyarrow" or m.startswith("pyarrow.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    assert export(tmp_path / "p", "--data-dir", lab, "--format", "parquet") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'bibr-tui[parquet]'" in err
    assert not (tmp_path / "p").exists()


def test_a_non_empty_folder_is_refused_unless_force(lab, tmp_path, capsys):
    out = tmp_path / "e"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert export(out, "--data-dir", lab) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not empty" in err and "--force" in err
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert export(out, "--data-dir", lab, "--force") == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert len(read_table(out, "sessions")) == 1
    # again with --force: the export's own files are replaced, not appended to
    assert export(out, "--data-dir", lab, "--force", "--include-simulated") == 0
    assert len(read_table(out, "sessions")) == 4
    assert not [p for p in out.iterdir() if p.name.endswith(".partial")]


def test_nothing_is_written_into_a_data_dir(lab, tmp_path, capsys):
    def snapshot(d: Path):
        return {str(p.relative_to(d)): (hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None)
                for p in sorted(d.rglob("*"))}

    before = snapshot(lab)
    assert export(lab / "export", "--data-dir", lab) == 2
    assert "inside the data dir" in capsys.readouterr().err
    assert export(lab, "--data-dir", lab, "--force") == 2
    other = tmp_path / "other-data"
    (other / "sessions").mkdir(parents=True)
    assert export(other, "--data-dir", lab, "--force") == 2
    assert "is a data dir" in capsys.readouterr().err
    assert export(tmp_path / "e", "--data-dir", lab, "--include-simulated") == 0
    assert snapshot(lab) == before


def test_a_bad_file_is_named_and_skipped_and_the_export_goes_on(lab, tmp_path, capsys):
    data = tmp_path / "data"
    shutil.copytree(lab, data)
    sessions = data / "sessions"
    (sessions / "broken.json").write_text('{"schema_version": 2, "session_id": ', encoding="utf-8")
    rec = json.loads((sessions / "sim-small-5-002.json").read_text())
    rec["session_id"] = "sim-small-5-wrongtype"
    rec["games"][1]["rounds"][0]["demonstrations"][0]["ticks"][3]["positions"][0][0] = "far left"
    (sessions / "sim-small-5-wrongtype.json").write_text(json.dumps(rec), encoding="utf-8")
    assert export(tmp_path / "e", "--data-dir", data, "--include-simulated") == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    assert any(str(sessions / "broken.json") in line and "not valid JSON" in line for line in err)
    assert any(str(sessions / "sim-small-5-wrongtype.json") in line and "ticks[3].positions is" in line for line in err)
    # skipped whole: not a row of it in any table
    assert "sim-small-5-wrongtype" not in "".join((tmp_path / "e" / f"{t.name}.csv").read_text() for t in TABLES)
    check_tables(tmp_path / "e", records(lab))
    manifest = json.loads((tmp_path / "e" / "manifest.json").read_text())
    assert len(manifest["skipped"]) == 2


def test_several_data_dirs_duplicates_once_conflicts_named(lab, tmp_path, capsys):
    a, b = tmp_path / "laptop-a", tmp_path / "laptop-b"
    shutil.copytree(lab, a)
    (b / "sessions").mkdir(parents=True)
    shutil.copy(a / "sessions" / "sim-small-5-001.json", b / "sessions")  # identical: a duplicate
    rec = json.loads((a / "sessions" / "sim-small-5-002.json").read_text())
    rec["finished_at"] = None
    (b / "sessions" / "sim-small-5-002.json").write_text(json.dumps(rec))  # differs: a conflict
    extra = json.loads((a / "sessions" / "sim-small-6-001.json").read_text())
    (a / "sessions" / "sim-small-6-001.json").unlink()
    (b / "sessions" / "sim-small-6-001.json").write_text(json.dumps(extra))  # only on laptop b
    assert export(tmp_path / "e", "--data-dir", a, "--data-dir", b, "--include-simulated") == 0
    out, err = capsys.readouterr()
    assert "duplicate: session sim-small-5-001" in err
    conflict = [line for line in err.splitlines() if "conflict" in line]
    assert len(conflict) == 2 and all("sim-small-5-002" in line for line in conflict)
    sessions = {r["session_id"]: r for r in read_table(tmp_path / "e", "sessions")}
    assert sorted(sessions) == ["p-person_20260101T000000Z_abcdef", "sim-small-5-001", "sim-small-6-001"]
    # the data dir's name, never its path (a path holds the user's name) unless --include-paths
    assert sessions["sim-small-5-001"]["copies"] == 2 and sessions["sim-small-6-001"]["data_dir"] == "laptop-b"
    manifest = (tmp_path / "e" / "manifest.json").read_text()
    assert str(tmp_path) not in manifest and json.loads(manifest)["data_dirs"] == ["laptop-a", "laptop-b"]
    check_tables(tmp_path / "e", [r for r in records(lab) if r["session_id"] != "sim-small-5-002"])
    assert "exported 3 sessions (6 files in 2 data dirs; 2 skipped, 1 duplicate)" in out


def test_the_data_dictionary_is_one_definition(lab, tmp_path):
    assert export(tmp_path / "e", "--data-dir", lab) == 0
    with open(tmp_path / "e" / "datadictionary.csv", encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == DICTIONARY_COLUMNS
        rows = list(reader)
    assert rows == dictionary_rows()
    for t in TABLES:
        assert [r["column"] for r in rows if r["table"] == t.name] == list(t.names)
        with open(tmp_path / "e" / f"{t.name}.csv", encoding="utf-8", newline="") as f:
            assert next(csv.reader(f)) == list(t.names)
    assert all(r["meaning"] and r["type"] in ("string", "int", "float", "bool", "timestamp") for r in rows)


def test_docs_export_md_holds_the_generated_dictionary():
    text = DOC.read_text(encoding="utf-8")
    inside = text.split(DOC_BEGIN, 1)[1].split(DOC_END, 1)[0]
    assert inside.strip() == markdown_table().strip(), "regenerate it: python -m bibr_tui.export.dictionary"


def test_an_empty_data_dir_exports_nothing_and_exits_1(tmp_path, capsys):
    """docs/export.md: an export with no session to write writes no table and exits 1, saying why."""
    (tmp_path / "nothing-here").mkdir()
    assert export(tmp_path / "e", "--data-dir", tmp_path / "nothing-here") == 1
    out, err = capsys.readouterr()
    assert "exported 0 sessions" in out and f"no sessions/ folder in {tmp_path / 'nothing-here'}" in err
    assert "nothing was exported: no session files in" in err
    assert list((tmp_path / "e").iterdir()) == []


def test_a_data_dir_that_is_not_there_is_refused_exit_2_and_nothing_is_written(tmp_path, capsys):
    """As report, replay and clean: a mistyped data dir is the person's mistake (exit 2), not an empty export."""
    assert export(tmp_path / "e", "--data-dir", tmp_path / "no-such-dir") == 2
    assert capsys.readouterr().err.strip() == f"bibr-tui: error: no data dir {tmp_path / 'no-such-dir'}"
    assert not (tmp_path / "e").exists()


def test_simulated_files_left_out_are_counted_and_named(lab, tmp_path, capsys):
    """Without --include-simulated the simulated files are counted in the summary; with only those, nothing is
    exported (exit 1) and the error says to add the flag."""
    sim = tmp_path / "sim"
    (sim / "sessions").mkdir(parents=True)
    for p in (lab / "sessions").glob("sim-*.json"):
        shutil.copy(p, sim / "sessions" / p.name)
    assert export(tmp_path / "e", "--data-dir", sim) == 1
    out, err = capsys.readouterr()
    assert "exported 0 sessions (3 files in 1 data dir; 3 simulated left out without --include-simulated, " \
           "0 skipped, 0 duplicates): nothing written" in out
    assert "nothing was exported: 3 simulated session files left out (add --include-simulated)" in err
    assert export(tmp_path / "f", "--data-dir", lab) == 0
    assert "1 session (4 files in 1 data dir; 3 simulated left out" in capsys.readouterr().out


def test_include_paths_keeps_the_full_paths(lab, tmp_path):
    assert export(tmp_path / "e", "--data-dir", lab, "--include-paths") == 0
    assert read_table(tmp_path / "e", "sessions")[0]["data_dir"] == str(lab)
    assert json.loads((tmp_path / "e" / "manifest.json").read_text())["data_dirs"] == [str(lab)]


def test_no_progress_bar_when_stderr_is_not_a_terminal():
    import io

    from bibr_tui.export.command import _progress_factory

    assert _progress_factory(io.StringIO()) is None


def test_help_describes_every_flag(capsys):
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = capsys.readouterr().out
    for flag in ("--data-dir", "--include-simulated", "--format", "--force", "--name"):
        assert flag in text


def test_one_session_in_memory_at_a_time(lab, tmp_path, monkeypatch):
    """Each session's rows are written and its record let go before the next file is read."""
    import dataclasses
    import weakref

    from bibr_tui.records import read as sources

    class Record(dict):
        pass

    real = sources.iter_session_sources
    alive: list = []
    partial = tmp_path / "e" / ".ticks.csv.partial"
    sizes = []

    def one_at_a_time(dirs, *, include_simulated=True):
        for src in real(dirs, include_simulated=include_simulated):
            assert [r for r in alive if r() is not None] == [], "an earlier record is still in memory"
            sizes.append(partial.stat().st_size if partial.exists() else 0)
            rec = Record(src.record)
            alive.append(weakref.ref(rec))
            yield dataclasses.replace(src, record=rec)
            del rec, src

    monkeypatch.setattr(sources, "iter_session_sources", one_at_a_time)
    assert export(tmp_path / "e", "--data-dir", lab, "--include-simulated") == 0
    assert len(alive) == 4 and sizes[0] < sizes[1] < sizes[2] < sizes[3]


def test_a_progress_bar_on_a_terminal(lab, tmp_path):
    import io

    from bibr_tui.export.command import _progress_factory, export_tables

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    result = export_tables([lab], tmp_path / "e", include_simulated=True, progress=_progress_factory(term))
    assert result.reading.sessions == 4
    assert "exporting" in term.getvalue() and "4/4" in term.getvalue()


def test_a_failed_write_leaves_no_partial_table(lab, tmp_path, monkeypatch, capsys):
    from bibr_tui.export import writers

    real = writers.CsvSink._write
    calls = []

    def full_disk(self, table, rows):
        calls.append(table.name)
        if len(calls) == 9:
            raise OSError(28, "No space left on device")
        return real(self, table, rows)

    monkeypatch.setattr(writers.CsvSink, "_write", full_disk)
    out = tmp_path / "e"
    assert export(out, "--data-dir", lab, "--include-simulated") == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err
    assert list(out.iterdir()) == []


def test_a_data_dir_given_twice_is_read_once(lab, tmp_path, capsys):
    assert export(tmp_path / "e", "--data-dir", lab, "--data-dir", f"{lab}/", "--include-simulated") == 0
    out, err = capsys.readouterr()
    assert "exported 4 sessions (4 files in 1 data dir; 0 skipped, 0 duplicates)" in out and err == ""


def test_a_demonstration_records_when_it_started_and_the_export_gives_its_time_in_the_session(tmp_path):
    """issue 25: a people's session stamps each demonstration's first movement key (wall clock, ms); the
    episodes table has it (started_at) and its seconds since the session started (started_s). Simulated
    sessions have no wall clock (their files stay reproducible): empty."""
    from bibr_tui.study.game import Game
    from builders import LANES, demonstrate

    game = Game(LANES, "joint", label="g", seed=1, index=1)
    game.wall_clock = iter(["2026-01-01T10:00:05.250Z", "2026-01-01T10:00:09.000Z"]).__next__
    first, second = demonstrate(game), demonstrate(game)
    assert (first.extra["started_at"], second.extra["started_at"]) == ("2026-01-01T10:00:05.250Z",
                                                                        "2026-01-01T10:00:09.000Z")
    assert "started_at" not in demonstrate(Game(LANES, "joint", label="g", seed=1, index=1)).extra
    rec = json.loads((Path(__file__).parents[1] / "data" / "v1" / sorted(p.name for p in V1.glob("*.json"))[0])
                     .read_text())
    rec["started_at"] = "2026-01-01T10:00:00Z"
    demos = [d for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]
    demos[0]["started_at"], demos[1]["started_at"] = first.extra["started_at"], second.extra["started_at"]
    data = tmp_path / "d" / "sessions"
    data.mkdir(parents=True)
    (data / f"{rec['session_id']}.json").write_text(json.dumps(rec))
    assert export(tmp_path / "e", "--data-dir", data.parent, "--include-simulated") == 0
    rows = [r for r in read_table(tmp_path / "e", "episodes") if r["kind"] == "demonstration"]
    assert [(r["started_at"], r["started_s"]) for r in rows[:2]] == [("2026-01-01T10:00:05.250Z", 5.25),
                                                                      ("2026-01-01T10:00:09.000Z", 9.0)]
    assert {(r["started_at"], r["started_s"]) for r in rows[2:]} <= {(None, None)}


@pytest.fixture(scope="module")
def nblock_lab(tmp_path_factory) -> Path:
    """A data dir of a 3-block (one block a round) and a 4-block (two a round) session, cells model, made
    from real episodes and written by the records' writer (tests/nblock_sessions.py), plus a two-block one."""
    import nblock_sessions as nb

    root = tmp_path_factory.mktemp("nlab")
    for n, k in ((3, 1), (4, 2)):
        game = nb.nblock_game(nb.world(n, "cells"), group_size=k)
        nb.write_session(root / "data", nb.nblock_session([game], session_id=f"p-n{n}_20261221T000000Z_abcdef"))
    simulate(parse_protocol(SMALL, "<protocol>"), SessionStore(root / "data"), participants=1, seed=6,
             noise=NO_NOISE, motion="cells")
    return root / "data"


def test_a_three_and_a_four_block_session_export_one_row_per_block(nblock_lab, tmp_path, capsys):
    """Issue 26 item 6: the long tables one row per block of the game, every value as recorded
    (check_tables); counted by hand: the 3-block game has 3 rounds (one per block) of 2 demonstrations and
    a rollout, the 4-block game 2 rounds (two blocks each), so 9 × 3 + 6 × 4 = 51 block rows of episodes and
    3 × 3 + 2 × 4 = 17 of rounds, beside the two-block session's 2 per episode and per round."""
    out = tmp_path / "export"
    assert export(out, "--data-dir", nblock_lab, "--include-simulated") == 0
    recs = records(nblock_lab)
    counts = check_tables(out, recs)
    two = next(r for r in recs if r["schema_version"] == 2)
    two_eps = sum(len(r["demonstrations"]) + (r["rollout"] is not None) for g in two["games"] for r in g["rounds"])
    two_rounds = sum(len(g["rounds"]) for g in two["games"])
    assert counts["episode_blocks"] == 51 + 2 * two_eps and counts["round_blocks"] == 17 + 2 * two_rounds
    games = {(g["session_id"], g["n_blocks"]) for g in read_table(out, "games")}
    assert {n for sid, n in games if sid.startswith("p-n")} == {3, 4}
    blocks = read_table(out, "episode_blocks")
    assert {b["block"] for b in blocks if b["n_blocks"] == 4} == {0, 1, 2, 3}
    keys = [k for k in read_table(out, "keys") if k["session_id"] == "p-n4_20261221T000000Z_abcdef"
            and k["round"] == 2 and k["heading"] is not None]
    assert keys and {(k["key"] in "wasd", k["block"]) for k in keys} == {(True, 2), (False, 3)}
    assert capsys.readouterr().err == ""


def test_an_n_block_export_is_a_valid_data_package_and_parquet_holds_the_same_rows(nblock_lab, tmp_path):
    frictionless = pytest.importorskip("frictionless")
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    out = tmp_path / "csv"
    assert export(out, "--data-dir", nblock_lab, "--include-simulated") == 0
    report = frictionless.validate(str(out / "datapackage.json"))
    assert report.valid, [(t.name, e.type) for t in report.tasks for e in t.errors][:10]
    pq_out = tmp_path / "parquet"
    assert export(pq_out, "--data-dir", nblock_lab, "--include-simulated", "--format", "parquet") == 0
    for name in ("round_blocks", "episode_blocks", "ticks", "keys"):
        assert pq.read_table(pq_out / f"{name}.parquet").to_pylist() == read_table(out, name)


def test_the_version_3_fixtures_export_row_by_row(tmp_path):
    """tests/data/v3 (the study's schema-3 files, teaching by groups on 3 and 4 blocks): every table row
    against the files (check_tables), one row per block."""
    v3 = Path(__file__).parents[1] / "data" / "v3"
    data = tmp_path / "data" / "sessions"
    data.mkdir(parents=True)
    for p in v3.glob("*.json"):
        shutil.copy(p, data / p.name)
    out = tmp_path / "export"
    assert export(out, "--data-dir", data.parent, "--include-simulated") == 0
    counts = check_tables(out, records(data.parent))
    recs = records(data.parent)
    assert counts["episode_blocks"] == sum(g["n_blocks"] * (len(r["demonstrations"]) + (r["rollout"] is not None))
                                           for s in recs for g in s["games"] for r in g["rounds"])
    assert {g["group_size"] for g in read_table(out, "games")} == {1, 2}


def test_the_n_block_recipe_of_docs_export_md_runs_on_the_version_3_fixtures(tmp_path, monkeypatch):
    """docs/export.md's recipe for 3- and 4-block games, run on an export of tests/data/v3: its means equal
    those worked out from the session files (every block's steps of each map, kind and driver)."""
    pytest.importorskip("pandas")
    from builders import recipe, run_recipe

    v3 = Path(__file__).parents[1] / "data" / "v3"
    data = tmp_path / "data" / "sessions"
    data.mkdir(parents=True)
    for p in v3.glob("*.json"):
        shutil.copy(p, data / p.name)
    assert export(tmp_path / "results", "--data-dir", data.parent, "--include-simulated") == 0
    (means,) = run_recipe("import pandas as pd\n" + recipe("blocks = pd.read_csv"), tmp_path, monkeypatch)
    drivers = {"human": "person", "policy": "policy", "hold": "waiting", "arbitrary": "arbitrary"}
    steps: dict[tuple, list[int]] = {}
    for s in records(data.parent):
        for g in s["games"]:
            for r in g["rounds"]:
                for e in [*r["demonstrations"], *([r["rollout"]] if r["rollout"] else [])]:
                    for i in range(g["n_blocks"]):
                        c = next((t["controllers"][i] for t in e["ticks"] if t["controllers"][i] != "done"), None)
                        if c is not None:
                            steps.setdefault((g["map"], e["kind"], drivers[c]), []).append(e["metrics"]["steps"][i])
    assert {tuple(k) for k in means.index} == set(steps)
    for key, values in steps.items():
        # the recipe rounds to 2 places (10.625 prints 10.62: the float below it)
        assert float(means.loc[key, "steps"]) == pytest.approx(sum(values) / len(values), abs=0.0051), key
