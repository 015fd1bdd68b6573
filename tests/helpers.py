"""Small builders for hand-made worlds and episodes."""

from __future__ import annotations

from bibr_tui.world.maps import parse_map


def world(*rows: str, name: str = "t"):
    return parse_map(f"name: {name}\n\n" + "\n".join(rows) + "\n", "<test>")


# A 1-row corridor world: agents face each other.
CORRIDOR = ("#######", "#A...B#", "#b###a#", "#######")


def make_app(*, data_dir, manual_clock: bool = True, calibrate_keys=False, **config):
    """The app as the CLI builds it (``create_app`` over an ``AppConfig``), on the manual clock unless
    ``manual_clock=False``: the one way the tests build it. Its protocol says ``calibrate_keys = false``
    (a lab that knows its keyboards) unless the test says otherwise (``calibrate_keys=None``: the
    protocol's own, "auto" by default)."""
    from dataclasses import replace

    from bibr_tui.ui.app import AppConfig, create_app

    cfg = AppConfig(data_dir=data_dir, manual_clock=manual_clock, **config)
    if calibrate_keys is not None:
        cfg.protocol = replace(cfg.protocol, calibrate_keys=calibrate_keys)
    return create_app(cfg)


def mount_tmpfs(mnt, size: str) -> None:
    """A real tmpfs of ``size`` (``"12k"``, ``"4m"``) at ``mnt`` (made if missing), or a skip saying why
    where this machine does not allow mounting. The caller unmounts it (``umount -l``)."""
    import subprocess

    import pytest

    mnt.mkdir(exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")


def fill_disk(disk):
    """Fill the filesystem of the folder ``disk`` up to its last byte (ENOSPC); returns the filler file."""
    import errno
    import os
    import uuid

    filler = disk / f"filler-{uuid.uuid4().hex[:6]}"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT, 0o600)
    chunk = b"\0" * 65536
    try:
        while True:
            try:
                os.write(fd, chunk)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                if len(chunk) == 1:
                    break
                chunk = chunk[: len(chunk) // 2]
    finally:
        os.close(fd)
    return filler


def load_benchmarks(monkeypatch, name: str):
    """benchmarks/run.py as a module named ``name`` (it is a script, not a package), in ``sys.modules`` for the
    test's duration (its dataclasses look their module up there)."""
    import importlib.util
    import sys
    from pathlib import Path

    run_py = Path(__file__).resolve().parent.parent / "benchmarks" / "run.py"
    spec = importlib.util.spec_from_file_location(name, run_py)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)
    return module
