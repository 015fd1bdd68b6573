"""The same participant id in a second browser tab (issue 21, item 1): headless Chromium against a real
``bibr-tui serve``. The first tab starts a session; the second types the same id and gets no session of
its own (one participant, one condition): the data dir keeps one session, with its condition and seed,
and the server's console tells the researcher which session the participant, asked to call them, has
(the page itself says only that the id has a session: tests/app/test_reentry.py checks the kiosk's words).
Before, the second tab started a second session with a new seed and a new condition draw.

Skipped, with the reason, when Chromium or its driver is absent (as tests/system/test_browser.py).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from browsers import chromium, require_chromium, start_server, stop_server, wait_for, wait_for_the_terminal

require_chromium()
pytestmark = pytest.mark.slow  # a real browser against a real server (docs/testing.md, "Markers")

from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.keys import Keys

PID = "again-01"


@pytest.fixture
def server(tmp_path):
    """``bibr-tui serve`` on a free port; yields (url, data dir, a function giving its stderr after the stop)."""
    data = tmp_path / "data"
    proc, url = start_server(data)
    done: dict[str, str] = {}

    def stop() -> str:
        if "err" not in done:
            done["err"] = stop_server(proc)[1]
        return done["err"]

    yield url, data, stop
    stop()


@pytest.fixture
def browser(tmp_path):
    driver = chromium(tmp_path / "chromium-profile")
    yield driver
    driver.quit()


def sessions(data: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((data / "sessions").glob("*.json"))]


def start_as(browser, url: str, pid: str) -> None:
    """Open the page and start with ``pid`` (the id field has the focus)."""
    browser.get(url)
    wait_for_the_terminal(browser)
    for keys in ([Keys.END], [Keys.BACKSPACE] * 40, [pid], [Keys.ENTER]):
        chain = ActionChains(browser)
        for k in keys:
            chain.send_keys(k)
        chain.perform()
        time.sleep(0.4)


def test_the_same_id_in_a_second_tab_starts_no_second_session(server, browser):
    url, data, stop = server
    start_as(browser, url, PID)
    (first,) = wait_for(lambda: sessions(data), 30, "the first tab's session saved")
    browser.switch_to.new_window("tab")
    start_as(browser, url, PID)
    time.sleep(3.0)  # what a second session would need to be saved
    (again,) = sessions(data)
    assert (again["session_id"], again["condition"], again["seed"]) == \
        (first["session_id"], first["condition"], first["seed"]), "one participant, one condition"
    browser.close()
    err = stop()
    assert f"participant {PID} has a session already: {first['session_id']}" in err, err
    assert "the participant was asked to call you" in err
