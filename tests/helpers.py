"""Small builders for hand-made worlds and episodes."""

from __future__ import annotations

from bibr_tui.world.maps import parse_map


def world(*rows: str, name: str = "t"):
    return parse_map(f"name: {name}\n\n" + "\n".join(rows) + "\n", "<test>")


# A 1-row corridor world: agents face each other.
CORRIDOR = ("#######", "#A...B#", "#b###a#", "#######")


def make_app(*, data_dir, manual_clock: bool = True, **config):
    """The app as the CLI builds it (``create_app`` over an ``AppConfig``), on the manual clock unless
    ``manual_clock=False``: the one way the tests build it."""
    from bibr_tui.ui.app import AppConfig, create_app

    return create_app(AppConfig(data_dir=data_dir, manual_clock=manual_clock, **config))
