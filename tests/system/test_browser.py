"""The study in a real browser: headless Chromium (Selenium) against ``bibr-tui serve``.

A participant opens the page, types their id, reads the instructions, plays the first practice
demonstration with real key events at the real 20 ms tick, starts the second and closes the tab in
the middle of it: the session file then holds one complete demonstration and one abandoned, with
``transport: web`` in the key timing when this build records the transport. A screenshot of the
first demonstration's end is saved (``BIBR_BROWSER_SHOTS=DIR`` keeps every step's screenshot there).

Skipped, with the reason, when Chromium or its driver is absent: ``.ci/install-browser`` installs
Debian's ``chromium`` and ``chromium-driver``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from browsers import chromium, require_chromium, start_server, stop_server, wait_for, wait_for_the_terminal

require_chromium()
pytestmark = pytest.mark.slow  # a real browser against a real server (docs/testing.md, "Markers")

from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

TICK_S = 0.020
#: The first practice demonstration with both blocks' keys at once: in BIBR only the block taught in
#: round 1 listens, whichever the draw made it. (left block's key, right block's key, ticks): the left
#: block's shortest way on the symmetric layout (tests/ui_driver.py, LEFT_PATH_SYMMETRIC) and its mirror
#: image for the right block: 207 ticks, turns at the middle of each 7-tick turning window.
PRACTICE_PATH = [("d", Keys.ARROW_LEFT, 45), ("s", Keys.ARROW_DOWN, 45), ("d", Keys.ARROW_LEFT, 45),
                 ("s", Keys.ARROW_DOWN, 60), ("d", Keys.ARROW_LEFT, 15)]


def study_flags() -> set[str]:
    out = subprocess.run([sys.executable, "-m", "bibr_tui", "study", "--help"], capture_output=True, text=True,
                         timeout=60, check=False).stdout
    return set(re.findall(r"--[a-z][a-z-]+", out))


@pytest.fixture
def server(tmp_path):
    data = tmp_path / "data"
    proc, url = start_server(data, "--condition", "bibr")
    yield url, data
    stop_server(proc)


@pytest.fixture
def browser(tmp_path):
    driver = chromium(tmp_path / "chromium-profile")
    yield driver
    driver.quit()


class Participant:
    def __init__(self, driver, shots: Path):
        self.driver = driver
        self.shots = shots
        self.n = 0

    def shot(self, name: str) -> Path:
        self.n += 1
        path = self.shots / f"{self.n:02d}-{name}.png"
        self.driver.save_screenshot(str(path))
        return path

    def keys(self, *keys: str, pause: float = 0.0) -> None:
        chain = ActionChains(self.driver)
        for k in keys:
            chain.send_keys(k)
        chain.perform()
        if pause:
            time.sleep(pause)


def sessions(data: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((data / "sessions").glob("*.json")) if not p.name.startswith(".")]


def demonstrations(rec: dict) -> list[dict]:
    return [d for g in rec["games"] for r in g["rounds"] for d in r["demonstrations"]]


def test_a_participant_plays_a_practice_demonstration_in_chromium_and_a_closed_tab_keeps_the_next(
        server, browser, tmp_path):
    url, data = server
    shots = Path(os.environ.get("BIBR_BROWSER_SHOTS") or tmp_path / "shots")
    shots.mkdir(parents=True, exist_ok=True)
    flags = study_flags()
    p = Participant(browser, shots)

    # what the page sends on its websocket, recorded from before its own scripts run
    browser.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": (
        "window.__sent = []; const send = WebSocket.prototype.send;"
        "WebSocket.prototype.send = function (x) { window.__sent.push(String(x)); return send.call(this, x); };")})
    browser.get(url)
    assert browser.title == "bibr-tui study"
    # the app has drawn, and the page gave its terminal the keyboard focus
    wait_for_the_terminal(browser)
    p.shot("welcome")

    def sent() -> list:
        return [json.loads(x)[0] for x in browser.execute_script("return window.__sent")]

    assert "focus" in sent()  # the page's focus on the first frame tells the app it has the focus
    # another tab in front: the page says blur; back: focus (the app's AppBlur / AppFocus)
    game = browser.current_window_handle
    before = len(sent())
    browser.switch_to.new_window("tab")  # also keeps the browser open when the study's tab closes
    blank = browser.current_window_handle
    time.sleep(0.5)
    browser.switch_to.window(game)
    time.sleep(0.5)
    assert sent()[before:] == ["blur", "focus"], sent()

    # welcome: the participant id field has the focus, its suggested id selected
    p.keys(Keys.END, pause=0.3)
    p.keys(*[Keys.BACKSPACE] * 40, pause=0.3)
    p.keys("web-test-01", pause=0.5)
    p.shot("participant-id")
    p.keys(Keys.ENTER, pause=1.5)  # consent given, the id submitted
    p.shot("instructions")
    p.keys(Keys.ENTER, pause=1.5)  # "Press Enter to begin": the practice round's card
    p.shot("round-card")
    p.keys(Keys.ENTER, pause=1.5)  # "Press W A S D to start"
    p.shot("ready")

    # demonstration 1 at the real tick: keys at their ticks from the first one (which starts the clock).
    # t0 is taken as the first pair is sent, not after WebDriver returns: every later key then reaches the
    # app with about the first one's latency. Taken after, each key was late by the first pair's round trip
    # (27-61 ms measured), at the edge of the 7-tick turning window (60 ms a side): a clean clone's CI run
    # missed the first turn at 61 ms and the demonstration never ended.
    t0 = None
    tick = 0
    for left, right, ticks in PRACTICE_PATH:
        if t0 is None:
            t0 = time.monotonic()
        else:
            time.sleep(max(0.0, t0 + tick * TICK_S - time.monotonic()))
        p.keys(left, right)
        tick += ticks
    time.sleep(max(0.0, t0 + (tick + 30) * TICK_S - time.monotonic()))
    rec = wait_for(lambda: next((r for r in sessions(data) if demonstrations(r)), None), 20,
                   "the first demonstration saved")
    p.shot("after-demonstration-1")
    (first,) = demonstrations(rec)
    assert first["status"] == "complete", first["status"]
    time.sleep(1.0)

    # demonstration 2: start it, then close the tab in the middle of it
    p.keys("d", Keys.ARROW_LEFT, pause=1.0)
    p.shot("demonstration-2")
    browser.close()
    browser.switch_to.window(blank)
    rec = wait_for(lambda: next((r for r in sessions(data) if r.get("stopped_by")), None), 30,
                   "the save after the tab closed")
    demos = demonstrations(rec)
    assert [d["status"] for d in demos] == ["complete", "abandoned"]
    assert rec["participant_id"] == "web-test-01"
    assert rec["stopped_by"] == "SIGHUP"
    assert demos[1]["ticks"], "the abandoned demonstration keeps its ticks"
    timing = json.dumps(demos[0])
    if "--transport" in flags:
        assert '"transport": "web"' in timing, "the key timing records the transport"
    print(f"browser test: demonstration 1 {len(first['ticks'])} ticks, demonstration 2 abandoned after "
          f"{len(demos[1]['ticks'])} ticks; kiosk flags in this build: "
          f"{sorted(flags & {'--kiosk', '--transport'}) or 'none'}; screenshots in {shots}")


@pytest.fixture
def one_place_server(tmp_path):
    proc, url = start_server(tmp_path / "data", "--max-sessions", "1")
    yield url
    stop_server(proc)


BEFOREUNLOAD = ("const e = new Event('beforeunload', {cancelable: true}); window.dispatchEvent(e); "
                "return e.defaultPrevented;")


def test_the_page_asks_before_closing_a_running_session_and_says_when_the_study_is_full(one_place_server, browser):
    """The page's beforeunload handler, with the page's real websocket: it asks (the event's default is
    prevented) while a session runs, and not on a page without one. (Headless Chromium shows no dialog, so
    the handler is run through a dispatched event.) A second tab over ``--max-sessions 1`` gets the study-full
    page; a socket the page opens while the study is full closes with 1013 and the page says it is full."""
    url = one_place_server
    browser.get(url)
    body = browser.find_element(By.TAG_NAME, "body")
    wait_for(lambda: "-first-byte" in body.get_attribute("class"), 30, "the first frame")
    ActionChains(browser).send_keys(Keys.TAB).perform()  # the participant has touched the page
    assert browser.execute_script(BEFOREUNLOAD) is True, "no question before closing a running session"
    assert not browser.find_element(By.CSS_SELECTOR, ".notice.full").is_displayed()

    browser.switch_to.new_window("tab")
    browser.get(url)
    full = browser.find_element(By.CSS_SELECTOR, ".notice.full")
    assert full.is_displayed() and "The study is full" in full.text
    assert not browser.find_element(By.CSS_SELECTOR, ".notice.starting").is_displayed()
    assert browser.execute_script(BEFOREUNLOAD) is False, "a page without a session asks nothing"
    # the websocket's answer when full: 1013, and the page shows it
    browser.execute_script("document.body.classList.remove('-full');"
                           "const u = new URL('ws', document.baseURI); u.protocol = 'ws:'; new WebSocket(u.href);")
    wait_for(lambda: browser.find_element(By.CSS_SELECTOR, ".notice.full").is_displayed(), 10,
             "the study-full notice after close code 1013")
