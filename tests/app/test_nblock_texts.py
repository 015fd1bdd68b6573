"""What the screens say in a game of three or four blocks (issue 26 item 2): which blocks are taught this
round, with which keys (the round's binding, never a literal), and which follow their policy or wait."""

from __future__ import annotations

from bibr_tui.study.game import Game, GameSettings
from bibr_tui.ui import texts
from bibr_tui.world.episode import Metrics
from bibr_tui.world.maps import resolve_map


def quad(k: int) -> Game:
    return Game(resolve_map("quad-doorway"), "ibr", label="quad-doorway", seed=1, index=1,
                settings=GameSettings(group_size=k, demos_per_round=2, max_rounds=4))


def test_the_round_card_names_the_taught_blocks_their_keys_and_the_waiting_ones():
    g = quad(2)
    assert texts.who_text(g) == ("You steer block A (solid blue) with W A S D and block B (shaded yellow) with the "
                                 "arrow keys. Blocks C and D wait at their starts (not taught yet).")
    title, body = texts.round_card(g, "")
    assert title == "quad-doorway: round 1 of 4" and "bring your blocks to their goals" in body
    assert texts.title_text(g, 1, "ready", 1, 1) == "Game 1/1 · quad-doorway · IBR k=2 · Round 1/4 · Demo 1/2"


def test_a_single_taught_block_takes_the_left_hands_keys_whichever_it_is():
    g = quad(1)
    g.rounds[-1] = type(g.rounds[-1])(3, g.taught(3))  # round 3: block C alone
    assert g.current_round.demonstrated_agents == (2,)
    binding = g.binding()
    assert texts.start_prompt((2,), "", binding) == "Press W A S D to start."
    assert texts.who_text(g) == ("You steer block C (checkered magenta) with W A S D. Blocks A, B and D wait at "
                                 "their starts (not taught yet).")
    assert texts.wrong_block_hint((2,), binding, 4) == "This round you steer block C only, with W A S D."


def test_the_counters_of_four_blocks_fit_the_line_and_say_who_steers():
    m = Metrics((120, 118, 95, 0), (4, 3, 2, 0), (1, 0, 12, 0), (0, 0, 0, 0))
    line = texts.stats_text(m, ("policy", "policy", "human", "hold"), 78)
    assert len(line) <= 78
    assert line == "A auto 120/4/1 │ B auto 118/3/0 │ C you 95/2/12 │ D waits 0/0/0"
    wide = texts.stats_text(m, ("policy", "policy", "human", "hold"), 200)
    assert wide.startswith("A, auto: 120 steps 4 turns 1 bump │ B, auto:")
