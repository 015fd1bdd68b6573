"""Baselines for the pty benchmarks, run in the same pseudo-terminal as bibr-tui.

- ``minimal``: the smallest Textual app (one Static); it exits after its first frame is drawn
  plus ``--hold`` seconds. Startup, RSS and idle CPU baseline.
- ``static``: the naive maze: a Static holding the whole map as text, re-rendered every tick by
  Textual's ``set_interval`` while an agent walks, for ``--seconds``; it writes each tick's time since
  start to ``--ticks-out``. Jitter, bytes-per-tick and CPU baseline.
"""

from __future__ import annotations

import argparse
import json
import time

from textual.app import App, ComposeResult
from textual.widgets import Static


class Minimal(App):
    def __init__(self, hold: float):
        super().__init__()
        self.hold = hold

    def compose(self) -> ComposeResult:
        yield Static("hello from a minimal Textual app")

    def on_mount(self) -> None:
        self.set_timer(self.hold, self.exit)


class StaticMaze(App):
    def __init__(self, rows: list[str], tick_ms: float, seconds: float, ticks_out: str, cw: int = 8, ch: int = 2):
        super().__init__()
        self.rows = rows
        self.cw, self.ch = cw, ch
        self.tick_ms = tick_ms
        #: the run's length in ms: the last tick is the first at or after it (it was a number of fired ticks,
        #: seconds / tick: set_interval skips the slots of late ticks, so a 15 s run took 46 s on a quiet
        #: machine and 76 s under half a core, docs/benchmarks.md)
        self.length_ms = seconds * 1000
        self.ticks_out = ticks_out
        self.times: list[float] = []
        self.free = [(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch != "#"]

    def compose(self) -> ComposeResult:
        yield Static(self.text(0), id="maze")

    def text(self, k: int) -> str:
        agent = self.free[k % len(self.free)]
        lines = []
        w = " " * self.cw
        for r, row in enumerate(self.rows):
            line = "".join(f"[b blue]{'█' * self.cw}[/]" if (r, c) == agent else (f"[on grey50]{w}[/]" if ch == "#" else w)
                           for c, ch in enumerate(row))
            lines.extend([line] * self.ch)
        return "\n".join(lines)

    def on_mount(self) -> None:
        self.t0 = time.monotonic()
        self.k = 0
        self.set_interval(self.tick_ms / 1000, self.tick)

    def tick(self) -> None:
        self.k += 1
        self.times.append((time.monotonic() - self.t0) * 1000)
        self.query_one("#maze", Static).update(self.text(self.k))
        if self.times[-1] >= self.length_ms:
            with open(self.ticks_out, "w") as f:
                json.dump({"t0_monotonic_s": self.t0, "tick_ms": self.tick_ms, "t_ms": self.times}, f)
            self.exit()


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=("minimal", "static"))
    ap.add_argument("--hold", type=float, default=0.0)
    ap.add_argument("--tick-ms", type=float, default=50)
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--ticks-out", default="/dev/null")
    ap.add_argument("--map", default="symmetric")
    ap.add_argument("--cell", default="8x2", help="terminal columns x rows per map cell (ours at 80x24: 8x2)")
    a = ap.parse_args()
    if a.kind == "minimal":
        Minimal(a.hold).run()
    else:
        from bibr_tui.world.maps import resolve_map

        cw, ch = (int(v) for v in a.cell.split("x"))
        StaticMaze(list(resolve_map(a.map).rows), a.tick_ms, a.seconds, a.ticks_out, cw, ch).run()
