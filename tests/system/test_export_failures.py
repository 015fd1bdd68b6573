"""``bibr-tui export`` on a disk that fills up: one line, exit 1, and nothing of the export left.

Every format runs on a real small filesystem (a tmpfs mounted for the test, as in
tests/system/test_save_failures.py; skipped where the machine does not allow mounting): once too small
for the export (the disk fills up half-way through it), once full before the export starts (the
old parquet export left a 0-byte ``.partial`` then, npz and Minari a traceback, Minari a partial
dataset). The manifest's own write failing after the tables were written is forced with a
monkeypatched ``fsync``."""

from __future__ import annotations

import errno
import json
import os
import subprocess
from pathlib import Path

import pytest

from bibr_tui.cli import main
from bibr_tui.records.store import SessionStore
from bibr_tui.study.protocol import parse_protocol
from bibr_tui.study.simulate import NoiseModel, simulate
from builders import SMALL_PROTOCOL
from helpers import fill_disk, mount_tmpfs

FORMATS = ("csv", "parquet", "npz", "minari")


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Path:
    """Two simulated participants of the cells model: 90-240 KB of export in every format."""
    store = SessionStore(tmp_path_factory.mktemp("lab") / "data")
    simulate(parse_protocol(SMALL_PROTOCOL, "<protocol>"), store, participants=2, seed=7, noise=NoiseModel(),
             motion="cells")
    return store.data_dir


@pytest.fixture
def disk(tmp_path):
    """A real 12 KiB filesystem (3 pages): smaller than any of the exports (npz: its first file fits, the
    second does not)."""
    mnt = tmp_path / "disk"
    mount_tmpfs(mnt, "12k")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def everything_under(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("full", [False, True], ids=["fills-up", "full-at-start"])
@pytest.mark.parametrize("fmt", FORMATS)
def test_a_full_disk_gives_one_line_and_leaves_nothing_of_the_export(lab, disk, fmt, full, capsys):
    if full:
        fill_disk(disk)
    before = everything_under(disk)
    target = disk / "export"
    assert main(["export", str(target), "--format", fmt, "--data-dir", str(lab), "--include-simulated"]) == 1
    out = capsys.readouterr()
    assert out.err.splitlines() == [f"bibr-tui: error: cannot write in {target}: No space left on device; the export "
                                    "was not completed and its partial files were removed"]
    # the export folder itself was made (check_target), empty; nothing else was left on the disk
    assert everything_under(disk) == sorted([*before, "export"])
    assert list(target.iterdir()) == []


def test_the_export_works_on_that_disk_once_there_is_room(lab, tmp_path, capsys):
    """The same command on a disk with room: every file is there (the failures above are the disk's)."""
    for fmt in FORMATS:
        assert main(["export", str(tmp_path / fmt), "--format", fmt, "--data-dir", str(lab),
                     "--include-simulated"]) == 0
    assert (tmp_path / "csv" / "manifest.json").is_file()
    assert (tmp_path / "npz" / "demonstrations.npz").is_file()
    assert (tmp_path / "minari" / "bibr" / "study-demos-v0").is_dir()


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_manifest_that_cannot_be_written_leaves_no_table_and_keeps_the_earlier_export(lab, tmp_path, fmt, capsys,
                                                                                         monkeypatch):
    """The manifest is written last, as one more partial file: its failure (ENOSPC) leaves the tables
    of an earlier export (--force) as they were, and none of the new ones (the old export renamed the
    tables into place first, then raised on the manifest with a traceback)."""
    target = tmp_path / "e"
    assert main(["export", str(target), "--format", fmt, "--data-dir", str(lab), "--include-simulated"]) == 0
    earlier = {p.name: p.read_bytes() for p in target.iterdir()}
    real_fsync = os.fsync

    def fsync(fd):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".manifest.json.partial"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    capsys.readouterr()
    assert main(["export", str(target), "--format", fmt, "--data-dir", str(lab), "--include-simulated",
                 "--force"]) == 1
    assert capsys.readouterr().err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in target.iterdir()} == earlier


@pytest.mark.parametrize("name", ["../outside", "a/b", "x\n", ".hidden", ""])
def test_a_npz_name_that_is_not_a_file_name_is_refused(lab, tmp_path, name, capsys):
    assert main(["export", str(tmp_path / "e"), "--format", "npz", "--name", name, "--data-dir", str(lab),
                 "--include-simulated"]) == 2
    assert capsys.readouterr().err.startswith("bibr-tui: error: bad file name")
    assert not (tmp_path / "outside.npz").exists()


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_lone_surrogate_in_a_text_is_written_as_the_replacement_character(lab, tmp_path, fmt, capsys):
    """A participant id holding a lone surrogate (JSON's "\\udc80", which Python reads into a str and
    UTF-8 cannot write) crashed the CSV export with UnicodeEncodeError; it is written as U+FFFD, and a
    control character as recorded (the tables are data, not a terminal)."""
    data = tmp_path / "data"
    (data / "sessions").mkdir(parents=True)
    src = sorted((lab / "sessions").glob("*.json"))[0]
    rec = json.loads(src.read_text())
    rec["participant_id"] = "\udc80\x1b" + rec["participant_id"]
    (data / "sessions" / src.name).write_text(json.dumps(rec))  # ASCII: the surrogate as "\udc80"
    assert main(["export", str(tmp_path / "e"), "--format", fmt, "--data-dir", str(data), "--include-simulated"]) == 0
    if fmt == "csv":
        sessions = (tmp_path / "e" / "sessions.csv").read_bytes().decode("utf-8")
    else:
        import pyarrow.parquet as pq

        sessions = "\n".join(map(str, pq.read_table(tmp_path / "e" / "sessions.parquet").column("participant_id")))
    assert "\ufffd\x1bsim-" in sessions
