"""A real terminal that speaks the kitty keyboard protocol, on a French (AZERTY) layout (issue 28).

kitty (Debian 12's 0.26.5) runs ``bibr-tui play`` in a virtual X display (Xvfb) whose keyboard layout is
``fr``; xdotool presses keys by their X keycode, i.e. by their place on the keyboard: keycode 25 is the
key at QWERTY's W (it types z on AZERTY), 52 the key at QWERTY's Z (it types w). kitty reports the first
as ``z`` with the base-layout key ``w`` (its "default" layout is libxkbcommon's, us, unless
``XKB_DEFAULT_LAYOUT`` says otherwise), so the app, on its default QWERTY map, steers the left block up
with it; the key that types w is not a movement key there.

Skipped where kitty, Xvfb, xdotool or setxkbmap are not installed (``apt-get install kitty xvfb xdotool
x11-xkb-utils``). The X server runs with ``-noreset``: without it the layout goes back to us whenever the
last client (kitty, setxkbmap) disconnects.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

TOOLS = ("kitty", "Xvfb", "xdotool", "setxkbmap")
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not all(shutil.which(t) for t in TOOLS),
                                 reason=f"needs {', '.join(TOOLS)} (apt-get install kitty xvfb xdotool x11-xkb-utils)")]

#: the X keycodes of the keys at QWERTY's W and Z (evdev)
AT_QWERTY_W, AT_QWERTY_Z = "25", "52"


def wait_for(condition, what: str, timeout: float = 30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"never: {what}")


@pytest.fixture
def french_display(tmp_path):
    number = 90 + os.getpid() % 100
    display = f":{number}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24", "-noreset", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = {**os.environ, "DISPLAY": display}
    env.pop("XKB_DEFAULT_LAYOUT", None)
    try:
        wait_for(lambda: subprocess.run(["setxkbmap", "fr"], env=env, capture_output=True).returncode == 0,
                 "the X display")
        query = subprocess.run(["setxkbmap", "-query"], env=env, capture_output=True, text=True).stdout
        assert "fr" in query.split("layout:")[1].split()[0], query
        yield env
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def xdotool(env, *args: str) -> None:
    subprocess.run(["xdotool", *args], env=env, check=True, capture_output=True, timeout=30)


def test_kitty_on_azerty_reports_the_physical_w_and_it_moves_the_left_block_up(french_display, tmp_path):
    env = french_display
    data = tmp_path / "data"
    command = [sys.executable, "-m", "bibr_tui", "play", "symmetric", "--method", "joint", "--seed", "3",
               "--participant", "kitty", "--data-dir", str(data)]
    kitty = subprocess.Popen(["kitty", "--config", "NONE", "-o", "remember_window_size=no", *command], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        window = wait_for(lambda: subprocess.run(["xdotool", "search", "--onlyvisible", "--class", "kitty"], env=env,
                                                 capture_output=True, text=True).stdout.split(), "kitty's window")
        wait_for(lambda: subprocess.run(["xdotool", "windowfocus", window[-1]], env=env,
                                        capture_output=True).returncode == 0, "the focus on kitty's window")
        time.sleep(4)  # the app's first frame (the instructions)
        xdotool(env, "key", "Return")
        time.sleep(1.5)
        xdotool(env, "key", "Return")  # the round card
        time.sleep(1.5)  # past the demonstration's settle time
        xdotool(env, "key", "--delay", "300", AT_QWERTY_Z, AT_QWERTY_W)
        time.sleep(1.0)
        xdotool(env, "key", "--delay", "800", "ctrl+q", "y")  # quit, and confirm (y is where it is on QWERTY)
        kitty.wait(timeout=30)
    finally:
        if kitty.poll() is None:
            kitty.kill()
            kitty.wait()
    (session,) = (data / "sessions").glob("*.json")
    rec = json.loads(session.read_text())
    demo = rec["games"][0]["rounds"][0]["demonstrations"][0]
    assert [(k["key"], k["outcome"]) for k in demo["keys"]][:2] == [("w", "unknown"), ("w", "applied")]
    # the record keeps the character typed and the key's place
    assert [(k.get("typed"), k.get("physical")) for k in demo["keys"][:2]] == [(None, "z"), ("z", "w")]
    assert demo["ticks"] and demo["ticks"][0]["actions"][0] == "up"
