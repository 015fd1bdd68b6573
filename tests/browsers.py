"""What the real-browser tests share: headless Chromium through Selenium, a real ``bibr-tui serve`` on
a free loopback port, and polling with a bound. A test module calls :func:`require_chromium` first
(it skips the module, saying why, where Chromium or its driver is absent: ``.ci/install-browser``
installs Debian's ``chromium`` and ``chromium-driver``)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CHROMEDRIVER = Path("/usr/bin/chromedriver")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def require_chromium() -> None:
    """Skip the calling module unless textual-serve, Selenium, Chromium and its driver are all there."""
    pytest.importorskip("textual_serve", reason="the web extra (bibr-tui[web]) is not installed")
    pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    if not (CHROMEDRIVER.exists() and CHROMIUM):
        pytest.skip("no Chromium: /usr/bin/chromedriver or chromium is missing (install them with "
                    ".ci/install-browser, i.e. apt-get install chromium chromium-driver)", allow_module_level=True)


def chromium(profile: Path):
    """A headless Chromium with no background networking (this machine's network is closed), its own
    empty profile, 1280×860. The caller quits it."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--no-proxy-server",
                 "--window-size=1280,860", f"--user-data-dir={profile}"):
        opts.add_argument(flag)
    opts.binary_location = CHROMIUM
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    driver.set_page_load_timeout(30)
    return driver


def start_server(data: Path, *flags: str) -> tuple[subprocess.Popen, str]:
    """``bibr-tui serve --port 0 --data-dir DATA FLAGS…``: the process and the URL it printed. ``--keys qwerty``
    unless FLAGS name a layout: a browser reports no physical keys, so a layout left unnamed would start
    every session with the key calibration (the tests here type W A S D)."""
    keys = [] if "--keys" in flags else ["--keys", "qwerty"]
    proc = subprocess.Popen([sys.executable, "-m", "bibr_tui", "serve", "--port", "0", "--data-dir", str(data),
                             *keys, *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    line = proc.stdout.readline()
    m = re.search(r"http://[^/\s]+/", line)
    assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
    return proc, m.group(0)


def stop_server(proc: subprocess.Popen) -> tuple[str, str]:
    """SIGTERM (if still running), then its output; asserts a clean exit without a traceback."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, (out, err)
    assert "Traceback" not in out + err, out + err
    return out, err


def wait_for(pred, timeout: float, what: str):
    """Poll ``pred`` every 0.1 s until it returns something true; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def wait_for_the_terminal(browser) -> None:
    """The page has drawn the app's first frame and given its terminal the keyboard focus (then 2 s for
    the app to settle: keys sent before its screen is up are lost)."""
    from selenium.webdriver.common.by import By

    wait_for(lambda: "-first-byte" in browser.find_element(By.TAG_NAME, "body").get_attribute("class"), 30,
             "the first frame")
    wait_for(lambda: browser.execute_script(
        "return document.activeElement && document.activeElement.classList.contains('xterm-helper-textarea')"),
        10, "the terminal to have the focus")
    time.sleep(2.0)
