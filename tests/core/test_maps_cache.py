"""``bibr-tui maps`` from its plan cache (issue 27 item 4): the same listing with a cold cache, a warm one, a
corrupted one and one that cannot be written; a changed map file is recomputed. And the light parser:
``bibr-tui NAME …`` built with that sub-command alone parses and helps as the full parser does."""

from __future__ import annotations

import copy
import json
import os
import shutil
from pathlib import Path

import pytest

from bibr_tui import cli
from bibr_tui.cli import maps as maps_cli
from bibr_tui.world import maps

#: a two-block map that conflicts, a four-block one that names its pairs, one too large for pixels
SOME = ("symmetric", "quad-doorway", "pilot-large")


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A bundled-maps folder of :data:`SOME` (copies: a test may change one)."""
    d = tmp_path / "maps"
    d.mkdir()
    for name in SOME:
        shutil.copy(maps.bundled_maps_dir() / f"{name}.txt", d / f"{name}.txt")
    monkeypatch.setattr(maps, "bundled_map_paths", lambda: {p.stem: p for p in sorted(d.glob("*.txt"))})
    return d


#: compute_entry's answers by map file name and content, for the module's tests of what the cache reads,
#: refuses and rewrites (``plan_once``); each planned its three maps two or three times (1.6-1.9 CPU s a
#: test). The two tests of equal listings plan afresh each time: that planning twice gives the same entry
#: is theirs to show.
_PLANNED: dict[tuple[str, bytes], dict] = {}


@pytest.fixture
def plan_once(monkeypatch):
    compute = maps_cli.compute_entry

    def planned_once(path: Path) -> dict:
        key = (Path(path).name, Path(path).read_bytes())
        if key not in _PLANNED:
            _PLANNED[key] = compute(path)
        return copy.deepcopy(_PLANNED[key])

    monkeypatch.setattr(maps_cli, "compute_entry", planned_once)


def listing(capsys, cache: Path | None, monkeypatch) -> str:
    """``bibr-tui maps``'s output with the plan cache in ``cache`` (``None``: no cache at all)."""
    if cache is None:
        with monkeypatch.context() as m:
            m.setattr(maps_cli, "map_entry", lambda path, _cache: maps_cli.compute_entry(path))
            assert cli.main(["maps"]) == 0
    else:
        monkeypatch.setenv(maps_cli.ENV_CACHE_DIR, str(cache))
        assert cli.main(["maps"]) == 0
    return capsys.readouterr().out


def cache_files(cache: Path) -> list[Path]:
    return sorted((cache / "plans").glob("*.json"))


def test_cold_warm_and_uncached_listings_are_equal(folder, tmp_path, capsys, monkeypatch):
    reference = listing(capsys, None, monkeypatch)
    assert "quad-doorway" in reference and "conflict A-B A-D B-C C-D" in reference
    cache = tmp_path / "cache"
    assert listing(capsys, cache, monkeypatch) == reference  # cold: computed, then written
    assert len(cache_files(cache)) == len(SOME)
    with monkeypatch.context() as m:  # warm: nothing is computed (a computation would fail here)
        m.setattr(maps_cli, "compute_entry", lambda path: pytest.fail(f"{path} recomputed"))
        assert listing(capsys, cache, monkeypatch) == reference


def test_the_bundled_listing_is_the_same_from_the_cache(tmp_path, capsys, monkeypatch):
    reference = listing(capsys, None, monkeypatch)
    cold = listing(capsys, tmp_path / "cache", monkeypatch)
    assert cold == reference == listing(capsys, tmp_path / "cache", monkeypatch)
    assert len(cache_files(tmp_path / "cache")) == len(maps.bundled_map_paths())


@pytest.mark.parametrize("garbage", [b"", b'{"title": "sym', b"\xff\xfe\x00binary", b"[]", b'{"title": 1}',
                                     b"null"])
def test_a_corrupt_cache_file_is_ignored_and_rewritten(plan_once, folder, tmp_path, capsys, monkeypatch, garbage):
    cache = tmp_path / "cache"
    reference = listing(capsys, cache, monkeypatch)
    for f in cache_files(cache):
        f.write_bytes(garbage)
    (cache / "plans" / ".leftover.json.tmp").write_bytes(b'{"half":')  # a write cut short
    assert listing(capsys, cache, monkeypatch) == reference
    for f in cache_files(cache):
        assert maps_cli._well_formed(json.loads(f.read_text()))


def test_a_wrong_but_well_shaped_entry_is_refused(plan_once, folder, tmp_path, capsys, monkeypatch):
    """Well-formed JSON of the wrong shape (a block more than the map has, a pair out of range, a
    heading that is no heading) is recomputed, not printed."""
    cache = tmp_path / "cache"
    reference = listing(capsys, cache, monkeypatch)
    for k, f in enumerate(cache_files(cache)):
        entry = json.loads(f.read_text())
        plans = entry["plans"]["cells"]
        if k == 0:
            entry["n_blocks"] = 5
        elif plans["status"] == "ok":
            plans["headings"][0] = "uxd"
        else:
            plans["pairs"] = [[0, 9]]
        f.write_text(json.dumps(entry))
    assert listing(capsys, cache, monkeypatch) == reference


def test_an_unwritable_cache_still_lists(plan_once, folder, tmp_path, capsys, monkeypatch):
    reference = listing(capsys, None, monkeypatch)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert listing(capsys, blocker / "cache", monkeypatch) == reference  # cannot be made: uncached
    read_only = tmp_path / "ro"
    listing(capsys, read_only, monkeypatch)
    for f in cache_files(read_only):
        f.write_bytes(b"corrupt")
    os.chmod(read_only / "plans", 0o500)  # (root writes through it: the blocker above is unwritable for all)
    try:
        assert listing(capsys, read_only, monkeypatch) == reference  # cannot be rewritten: still right
    finally:
        os.chmod(read_only / "plans", 0o700)


def test_a_changed_map_is_recomputed(plan_once, folder, tmp_path, capsys, monkeypatch):
    cache = tmp_path / "cache"
    before = listing(capsys, cache, monkeypatch)
    path = folder / "symmetric.txt"
    text = path.read_text()
    assert "A 204 / 4  B 204 / 4  conflict" in before
    # the same map with its description changed, and block A's goal a cell nearer: another listing
    changed = text.replace("description:", "description: Changed.", 1)
    assert changed != text
    path.write_text(changed)
    after = listing(capsys, cache, monkeypatch)
    assert after != before and "Changed." in after
    assert after == listing(capsys, None, monkeypatch)
    assert len(cache_files(cache)) == len(SOME) + 1  # the old entry stays (another key), unused


def test_a_changed_grid_changes_the_plans(plan_once, folder, tmp_path, capsys, monkeypatch):
    cache = tmp_path / "cache"
    before = listing(capsys, cache, monkeypatch)
    path = folder / "symmetric.txt"
    text = path.read_text()
    assert "\nA...##...B\n" in text
    path.write_text(text.replace("\nA...##...B\n", "\n.A..##...B\n", 1))  # block A starts a cell nearer
    assert maps.check_file(path) == []
    after = listing(capsys, cache, monkeypatch)
    assert after == listing(capsys, None, monkeypatch)
    assert [ln for ln in after.splitlines() if "A 204 / 4  B 204 / 4" in ln] != \
        [ln for ln in before.splitlines() if "A 204 / 4  B 204 / 4" in ln]


def test_version_answers_without_the_parser(capsys):
    assert cli.main(["--version"]) == 0
    fast = capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        cli.build_parser().parse_args(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out == fast == f"bibr-tui {cli.__version__}\n"
    from bibr_tui.cli import common

    assert cli.PROG == common.PROG


@pytest.mark.parametrize("name", cli.COMMANDS)
def test_one_sub_command_alone_parses_and_helps_as_the_full_parser(name, capsys):
    full, alone = cli.build_parser(), cli.build_parser(name)
    assert full.commands == alone.commands == cli.COMMANDS
    outs = []
    for parser in (full, alone):
        with pytest.raises(SystemExit):
            parser.parse_args([name, "--help"])
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1] and outs[0]
    for parser in (full, alone):
        with pytest.raises(SystemExit):
            parser.parse_args([name, "--no-such-flag"])
        outs.append(capsys.readouterr().err)
    assert outs[2] == outs[3] and "bibr-tui: error:" in outs[2]
