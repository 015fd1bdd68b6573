"""What ``bibr-tui play`` has imported when its first frame is drawn (issue 27 item 4: start-up within 1.3x
a bare Textual app). The app is run in a real pseudo-terminal; a hook on Textual's terminal driver writes
the names in ``sys.modules`` to a file as the first frame that shows "How to play" goes out, and ends the
process. Neither scikit-learn nor SciPy, NumPy or pandas may be among them: the forests are needed at the
end of the first round, not for the instructions (each of them costs a good part of a second to import).
Nor the report, the export, the analysis or replay: sub-commands and a screen the play never shows. Nor
the later screens' style rules (screens.tcss); and the set-up's objects are frozen out of the garbage
collector's sight (the app's first collections walked them all: ~100 ms of CPU)."""

from __future__ import annotations

import json
import os
import select
import sys
import time

import pytest

ptyprocess = pytest.importorskip("ptyprocess")

#: the first frame's hook: the rest of argv is bibr-tui's own
HOOK = """
import json, os, sys
from textual.drivers import linux_driver
write = linux_driver.LinuxDriver.write
def first_frame(self, data):
    write(self, data)
    if "How to play" in data:
        import gc
        tcss = sorted(os.path.basename(path) for path, _ in self._app.stylesheet.source if path.endswith(".tcss"))
        with open(os.environ["BIBR_TEST_MODULES_OUT"], "w") as f:
            json.dump({"modules": sorted(sys.modules), "tcss": tcss, "frozen": gc.get_freeze_count()}, f)
        os._exit(0)
linux_driver.LinuxDriver.write = first_frame
from bibr_tui.cli import main
sys.exit(main(sys.argv[1:]))
"""

HEAVY = ("sklearn", "scipy", "numpy", "pandas", "pyarrow")
NOT_FOR_THE_FIRST_FRAME = ("bibr_tui.report", "bibr_tui.export", "bibr_tui.analysis", "bibr_tui.ui.screens.replay")


def at_the_first_frame(tmp_path) -> dict:
    """What the process holds as the first frame goes out: ``modules`` (sys.modules), ``tcss`` (the style
    files the app's stylesheet has) and ``frozen`` (objects out of the garbage collector's sight)."""
    out = tmp_path / "modules.json"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST", "TEXTUAL"))}
    env.update(HOME=str(tmp_path), TERM="xterm-256color", BIBR_TEST_MODULES_OUT=str(out))
    proc = ptyprocess.PtyProcess.spawn([sys.executable, "-c", HOOK, "play", "symmetric", "--keys", "qwerty",
                                        "--data-dir", str(tmp_path / "data")], env=env, dimensions=(24, 80))
    seen = bytearray()
    try:
        end = time.monotonic() + 90
        while proc.isalive() and time.monotonic() < end:  # read all the time: a full pty would block the app
            if select.select([proc.fd], [], [], 0.1)[0]:
                try:
                    seen += os.read(proc.fd, 65536)
                except OSError:
                    break
    finally:
        if proc.isalive():
            proc.terminate(force=True)
    assert out.exists(), f"no first frame with 'How to play'; the terminal got: {bytes(seen[-2000:])!r}"
    return json.loads(out.read_text())


def test_play_draws_its_first_frame_without_the_heavy_libraries_or_other_commands(tmp_path):
    seen = at_the_first_frame(tmp_path)
    modules = seen["modules"]
    assert "bibr_tui.ui.app" in modules and "textual.app" in modules  # the hook saw the real app's frame
    heavy = sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert heavy == [], heavy
    others = sorted(m for m in modules if m.startswith(NOT_FOR_THE_FIRST_FRAME))
    assert others == [], others
    # the later screens' rules are not parsed for it (bibr_tui/ui/screens.tcss: BibrApp.push_screen adds
    # them), and what the set-up made is frozen out of the collector's sight (bibr_tui.cli.resume_collector)
    assert seen["tcss"] == ["app.tcss"], seen["tcss"]
    assert seen["frozen"] > 10_000, seen["frozen"]
