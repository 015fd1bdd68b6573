"""The blocks' vocabulary, in one place: names, colours, glyphs, keys and the words for them.

Block 0 is the left manipulator (the paper's Fig. 2 draws it blue and steers it with W A S D),
block 1 the right one (yellow, the arrow keys). Games of three or four blocks (teaching by groups,
docs/multilateral.md) add block C (magenta, checkered ``▚``) and D (green, crossed ``╋``), and call
every block by its map letter; their keys are the round's :class:`~bibr_tui.world.keymaps.Binding`'s
(the taught blocks take the hands), so C and D have none of their own here. Each block is told apart
without colour by its fill glyph and its goal's outline (square, rounded, double, heavy); the rollout
trails' shades ``░ ▒ ▓`` are every block's, and their darkest is B's fill, so a trail is told by colour
only (README). Everything that names a block, draws it or maps a
key to it reads this module: the game (key → heading), the scripted demonstrator (heading → key),
the screens (labels, key hints) and the maze (colours, glyphs).
"""

from __future__ import annotations

from dataclasses import dataclass

#: the four headings, in the order the learning code's action index uses
HEADINGS = ("up", "down", "left", "right")


@dataclass(frozen=True)
class Block:
    index: int
    #: "Left" / "Right": the HUD's and the result card's short name in a two-block game
    name: str
    #: the block's letter on maps ("A" … "D"): its name in a game of three or four blocks
    letter: str
    #: colour name for prose ("solid blue") and the hex colour the maze paints it in
    colour_words: str
    colour: str
    #: the 16-colour theme's colour
    ansi_colour: str
    #: the character of a fully covered cell, so the blocks are told apart without colour
    glyph: str
    #: the goal's outline corners, drawn as words in help text
    goal_outline: str
    #: the goal's outline: corners top-left, top-right, bottom-left, bottom-right, then the
    #: horizontal and vertical sides; and the two ends of a one-line outline (the cells model at 1 line)
    goal_box: str
    #: heading → key name (Textual's key names)
    keys: dict[str, str]
    #: the keys in words: "W A S D" / "the arrow keys"
    keys_text: str

    @property
    def label(self) -> str:
        """"left block (solid blue, W A S D)"."""
        return f"{self.name.lower()} block ({self.colour_words}, {self.keys_text.removeprefix('the ')})"

    def key_for(self, heading: str) -> str:
        return self.keys[heading]


LEFT = Block(
    index=0, name="Left", letter="A", colour_words="solid blue", colour="#3d8bff", ansi_colour="ansi_bright_blue",
    glyph="█", goal_outline="square outline ┌──┐", goal_box="┌┐└┘─│[]",
    keys={"up": "w", "down": "s", "left": "a", "right": "d"}, keys_text="W A S D",
)
RIGHT = Block(
    index=1, name="Right", letter="B", colour_words="shaded yellow", colour="#ffd21f", ansi_colour="ansi_bright_yellow",
    glyph="▓", goal_outline="rounded outline ╭──╮", goal_box="╭╮╰╯─│()",
    keys={"up": "up", "down": "down", "left": "left", "right": "right"}, keys_text="the arrow keys",
)
THIRD = Block(
    index=2, name="C", letter="C", colour_words="checkered magenta", colour="#ff5fd7",
    ansi_colour="ansi_bright_magenta", glyph="▚", goal_outline="double outline ╔══╗", goal_box="╔╗╚╝═║{}",
    keys={}, keys_text="",
)
FOURTH = Block(
    index=3, name="D", letter="D", colour_words="crossed green", colour="#3ddc84",
    ansi_colour="ansi_bright_green", glyph="╋", goal_outline="heavy outline ┏━━┓", goal_box="┏┓┗┛━┃<>",
    keys={}, keys_text="",
)
#: every block a map can have, in block order (the paper's game: the first two)
BLOCKS: tuple[Block, ...] = (LEFT, RIGHT, THIRD, FOURTH)

#: key name → (block index, heading), for every movement key of the two-block game
KEYMAP: dict[str, tuple[int, str]] = {
    key: (block.index, heading) for block in BLOCKS[:2] for heading, key in block.keys.items()
}


def block_name(agent: int, n_blocks: int) -> str:
    """What the screens call block ``agent``: "Left" / "Right" in the paper's two-block game, else its
    map letter ("A" … "D")."""
    block = BLOCKS[agent]
    return block.name if n_blocks == 2 else block.letter


def key_for(agent: int, heading: str) -> str:
    """The key that gives block ``agent`` the heading ``heading``."""
    return BLOCKS[agent].keys[heading]


def keys_text(agents) -> str:
    """The keys for the blocks in ``agents``, in words: "W A S D", "the arrow keys", or
    "W A S D and the arrow keys"."""
    agents = sorted(agents)
    return " and ".join(BLOCKS[i].keys_text for i in agents)
