"""The two blocks' vocabulary, in one place: names, colours, glyphs, keys and the words for them.

Block 0 is the left manipulator (the paper's Fig. 2 draws it blue and steers it with W A S D),
block 1 the right one (yellow, the arrow keys). Everything that names a block, draws it or maps a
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
    #: "Left" / "Right": the HUD's and the result card's short name
    name: str
    #: colour name for prose ("solid blue") and the hex colour the maze paints it in
    colour_words: str
    colour: str
    #: the 16-colour theme's colour
    ansi_colour: str
    #: the character of a fully covered cell, so the blocks are told apart without colour
    glyph: str
    #: the goal's outline corners, drawn as words in help text
    goal_outline: str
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
    index=0, name="Left", colour_words="solid blue", colour="#3d8bff", ansi_colour="ansi_bright_blue",
    glyph="█", goal_outline="square outline ┌──┐",
    keys={"up": "w", "down": "s", "left": "a", "right": "d"}, keys_text="W A S D",
)
RIGHT = Block(
    index=1, name="Right", colour_words="shaded yellow", colour="#ffd21f", ansi_colour="ansi_bright_yellow",
    glyph="▓", goal_outline="rounded outline ╭──╮",
    keys={"up": "up", "down": "down", "left": "left", "right": "right"}, keys_text="the arrow keys",
)
BLOCKS: tuple[Block, Block] = (LEFT, RIGHT)

#: key name → (block index, heading), for every movement key
KEYMAP: dict[str, tuple[int, str]] = {
    key: (block.index, heading) for block in BLOCKS for heading, key in block.keys.items()
}


def key_for(agent: int, heading: str) -> str:
    """The key that gives block ``agent`` the heading ``heading``."""
    return BLOCKS[agent].keys[heading]


def keys_text(agents) -> str:
    """The keys for the blocks in ``agents``, in words: "W A S D", "the arrow keys", or
    "W A S D and the arrow keys"."""
    agents = sorted(agents)
    return " and ".join(BLOCKS[i].keys_text for i in agents)
