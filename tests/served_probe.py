"""A Textual app for tests/system/test_serve.py to serve: it writes every key and every terminal size it gets to
the file named by its argument, one JSON line each, so a test sees what the server let through to a real
Textual driver and parser; ``!`` writes a line on its stderr."""

from __future__ import annotations

import json
import os
import sys

from textual import events
from textual.app import App, ComposeResult
from textual.widgets import Static


class Probe(App[None]):
    def __init__(self, out: str):
        super().__init__()
        self.out = open(out, "a", buffering=1, encoding="utf-8")  # noqa: SIM115 - open for the app's life

    def compose(self) -> ComposeResult:
        yield Static("probe")

    def _write(self, **what: object) -> None:
        self.out.write(json.dumps(what) + "\n")

    def on_resize(self, event: events.Resize) -> None:
        self._write(size=[event.size.width, event.size.height])

    def on_key(self, event: events.Key) -> None:
        self._write(key=event.key)
        if event.key == "exclamation_mark":  # a message for the researcher, as a kiosk app's failed save
            os.write(2, b"probe: a line on stderr \x1b[2J while the app runs\n")


if __name__ == "__main__":
    Probe(sys.argv[1]).run()
