"""Small builders for hand-made worlds and episodes."""

from __future__ import annotations

from bibr_tui.world.maps import parse_map


def world(*rows: str, name: str = "t"):
    return parse_map(f"name: {name}\n\n" + "\n".join(rows) + "\n", "<test>")


# A 1-row corridor world: agents face each other.
CORRIDOR = ("#######", "#A...B#", "#b###a#", "#######")
