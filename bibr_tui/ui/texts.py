"""What the game screen says, as pure functions of the core's objects (no widgets, no state).

Kept apart from the screen so that each sentence can be read, changed and tested on its own; the
blocks are named, coloured and keyed by :mod:`bibr_tui.world.blocks` only.
"""

from __future__ import annotations

from bibr_tui.i18n import N_, _, ngettext
from bibr_tui.study.game import Game
from bibr_tui.ui import keyinput
from bibr_tui.world.blocks import BLOCKS, block_name, keys_text
from bibr_tui.world.episode import Episode
from bibr_tui.world.keymaps import Binding
from bibr_tui.world.motion import World

#: world/blocks.py's words for the two blocks, marked for translation here (tests/core/test_translations.py
#: checks they match)
BLOCK_WORDS = (N_("Left"), N_("Right"), N_("solid blue"), N_("shaded yellow"))
#: the colour words of blocks C and D (games of 3 or 4 blocks; checked as BLOCK_WORDS is)
MORE_COLOUR_WORDS = (N_("checkered magenta"), N_("crossed green"))
#: a block's controller → the HUD's word for it
ROLES = {"human": N_("you"), "policy": N_("auto"), "hold": N_("waits"), "done": N_("done"), "arbitrary": N_("auto")}


def stats_text(m, controllers: tuple[str, str], width: int, roles_words: dict[str, str] = ROLES) -> str:
    """The HUD's counters: in words when they fit ``width``, else as steps/turns/bumps. ``roles_words``:
    a controller → the word for it (the game says "you", a replay "person")."""
    roles = [_(roles_words.get(c, c)) for c in controllers]
    n = len(controllers)
    names = [_(block_name(i, n)) for i in range(n)]
    full = " │ ".join(f"{names[i]}, {roles[i]}: {count(m.steps[i], 'step')} {count(m.turns[i], 'turn')} "
                      f"{count(m.bumps[i], 'bump')}" for i in range(n))
    if len(full) <= width:
        return full
    short = " │ ".join(f"{names[i]}, {roles[i]}: {m.steps[i]}/{m.turns[i]}/{m.bumps[i]}" for i in range(n))
    if n == 2 or len(short) + 21 <= width:
        return short + "  " + _("(steps/turns/bumps)")
    return " │ ".join(f"{names[i]} {roles[i]} {m.steps[i]}/{m.turns[i]}/{m.bumps[i]}" for i in range(n))


def count(n: int, noun: str) -> str:
    """"1 turn", "0 turns", "5 turns"."""
    words = {"step": ngettext("{n} step", "{n} steps", n), "turn": ngettext("{n} turn", "{n} turns", n),
             "bump": ngettext("{n} bump", "{n} bumps", n)}
    return words[noun].format(n=n) if noun in words else f"{n} {noun}{'' if n == 1 else 's'}"


def game_words(game: Game, games_total: int) -> list[str]:
    """The title's first words: "Game 2/3" and the game's label, "(practice)" after the number unless
    the label says it already ("Game 1/3 · practice", not "Game 1/3 (practice) · practice")."""
    practice = game.practice and "practice" not in game.label.lower()
    return [_("Game {index}/{total}").format(index=game.index, total=games_total)
            + (_(" (practice)") if practice else ""), game.label]


def game_over_card(game: Game, next_label: str) -> tuple[str, str]:
    """The card between two games: its title and text. The practice's end is not a result."""
    nxt = _("Next: the {label} game.").format(label=next_label)
    if game.practice:
        return _("The practice is over"), _("That was the practice: how it went does not count.") + f"\n\n{nxt}"
    end = {"succeeded": _("The learned policy succeeded."), "rounds_exhausted": _("All its rounds have been played."),
           "abandoned": _("The game was given up.")}.get(game.status, "")
    return _("The {label} game is over").format(label=game.label), f"{end}\n\n{nxt}"


def binding_keys(binding: Binding, blocks) -> str:
    """The keys that steer ``blocks`` this round (the round's ``binding``: block → hand), in words of the
    session's key map (bibr_tui/ui/keyinput.py): "W A S D", "the arrow keys", "W A S D and the arrow keys"."""
    return keyinput.keys_text(sorted({binding.hands[b] for b in blocks if b in binding.hands}))


def _and(words: list[str]) -> str:
    """"A", "A and B", "A, B and C"."""
    if len(words) == 1:
        return words[0]
    return _("{first} and {last}").format(first=", ".join(words[:-1]), last=words[-1])


def _group_who(game: Game) -> str:
    """:func:`who_text` for a game of three or four blocks: the taught blocks and their keys (the round's
    binding), then those that follow their policies and those that wait."""
    demo = game.current_round.demonstrated_agents
    binding = game.binding()
    steer = _and([_("block {letter} ({colour}) with {keys}").format(
        letter=BLOCKS[i].letter, colour=_(BLOCKS[i].colour_words), keys=binding_keys(binding, [i])) for i in demo])
    out = [_("You steer {blocks}.").format(blocks=steer)]
    others = [i for i in range(game.n_blocks) if i not in demo]
    learned = [BLOCKS[i].letter for i in others if game.policies[i] is not None]
    waiting = [BLOCKS[i].letter for i in others if game.policies[i] is None]
    if learned:
        out.append(ngettext("Block {blocks} follows what it has learned.",
                            "Blocks {blocks} follow what they have learned.", len(learned)).format(blocks=_and(learned)))
    if waiting:
        out.append(ngettext("Block {blocks} waits at its start (not taught yet).",
                            "Blocks {blocks} wait at their starts (not taught yet).",
                            len(waiting)).format(blocks=_and(waiting)))
    return " ".join(out)


def who_text(game: Game) -> str:
    """Who steers what in the game's current round."""
    if game.n_blocks > 2:
        return _group_who(game)
    demo = game.current_round.demonstrated_agents
    if len(demo) == 2:
        return _("You steer BOTH blocks at once: the left one ({left_colour}) with {left_keys}, the right one "
                 "({right_colour}) with {right_keys}.").format(
                     left_colour=_(BLOCKS[0].colour_words), left_keys=keyinput.hand_keys_text(0),
                     right_colour=_(BLOCKS[1].colour_words), right_keys=keyinput.hand_keys_text(1))
    i = demo[0]
    other = 1 - i
    mine = _("You steer the left block ({colour}, {keys}).") if i == 0 else \
        _("You steer the right block ({colour}, {keys}).")
    mine = mine.format(colour=_(BLOCKS[i].colour_words), keys=keyinput.hand_keys_text(i).removeprefix("the "))
    if game.policies[other] is not None:
        how = _("The left block moves by itself: it follows what it has learned.") if other == 0 else \
            _("The right block moves by itself: it follows what it has learned.")
    else:
        how = _("The left block moves by itself: it waits at its start (not taught yet).") if other == 0 else \
            _("The right block moves by itself: it waits at its start (not taught yet).")
    return f"{mine} {how}"


def title_text(game: Game, games_total: int, phase: str, round_index: int, demo_shown: int | None) -> str:
    """The title line: game, map, method, round and (demonstrating) the demonstration's number,
    ("rollout"/"result") "Rollout", ("learning") "Learning"."""
    n_total = game.settings.demos_per_round
    method = {"bibr": "BIBR", "joint": _("joint")}.get(game.method, f"IBR k={game.settings.group_size}")
    parts = [*game_words(game, games_total), method,
             _("Round {index}/{total}").format(index=round_index, total=game.settings.max_rounds)]
    if phase in ("ready", "running") and demo_shown is not None:
        parts.append(_("Demo {index}/{total}").format(index=min(demo_shown, n_total), total=n_total))
    elif phase in ("rollout", "result"):
        parts.append(_("Rollout"))
    elif phase == "learning":
        parts.append(_("Learning"))
    return " · ".join(parts)


def demonstrations(n: int) -> str:
    """"1 demonstration", "5 demonstrations"."""
    return ngettext("{n} demonstration", "{n} demonstrations", n).format(n=n)


def round_card(game: Game, glide: str) -> tuple[str, str]:
    """The card at the start of a round: its title and body."""
    rnd = game.current_round
    both = len(rnd.demonstrated_agents) == 2
    title = _("{label}: round {index} of {total}").format(label=game.label, index=rnd.index,
                                                          total=game.settings.max_rounds)
    give = (_("Give {demonstrations}: bring your blocks to their goals.") if both else
            _("Give {demonstrations}: bring your block to its goal.")).format(
                demonstrations=demonstrations(game.settings.demos_per_round))
    body = (who_text(game) + "\n\n" + give + " " + _("A demonstration starts with your first movement key.") + " "
            + glide)
    return title, body


def start_prompt(demonstrated, note: str = "", binding: Binding | None = None) -> str:
    """Under the maze before a demonstration's first key (the keys: the round's ``binding``'s; by default
    the two-block game's)."""
    keys = binding_keys(binding, demonstrated) if binding is not None else keys_text(demonstrated)
    return note + _("Press {keys} to start.").format(keys=keys)


def time_up_note(limit_s: float) -> str:
    """Before the start prompt of a demonstration that repeats one that ran out of time."""
    return _("Time is up ({limit} s), one more try. ").format(limit=f"{limit_s:g}")


def wrong_block_hint(demonstrated, binding: Binding | None = None, n_blocks: int = 2) -> str:
    """A key that steers nothing this round was pressed: in the two-block game, a key of the block that
    moves by itself; with three or four blocks, a key of the hand that has no block this round."""
    demo = (demonstrated,) if isinstance(demonstrated, int) else tuple(demonstrated)
    mine = binding_keys(binding, demo) if binding is not None else keyinput.hand_keys_text(demo[0])
    if n_blocks == 2:
        other = 1 - demo[0]
        return (_("The left block moves by itself this round. Steer with {keys}.") if other == 0 else
                _("The right block moves by itself this round. Steer with {keys}.")).format(keys=mine)
    blocks = _and([BLOCKS[i].letter for i in demo])
    return ngettext("This round you steer block {blocks} only, with {keys}.",
                    "This round you steer blocks {blocks} only, with {keys}.", len(demo)).format(blocks=blocks, keys=mine)


def result_lines(ep: Episode, world: World, game: Game) -> list[str]:
    """The result card of a rollout: who reached the goal, why the animation stopped, the counts, what
    comes next."""
    flags = ep.success_flags(world)
    n = len(flags)
    lines = [reached_text(flags)]
    held = [i for i in range(n) if ep.ticks and ep.ticks[0].controllers[i] == "hold"]
    if n == 2 and held:
        lines.append(_("(The left block has not been taught yet: it waited at its start.)") if held[0] == 0
                     else _("(The right block has not been taught yet: it waited at its start.)"))
    elif held:
        letters = _and([BLOCKS[i].letter for i in held])
        lines.append(ngettext("(Block {blocks} has not been taught yet: it waited at its start.)",
                              "(Blocks {blocks} have not been taught yet: they waited at their starts.)",
                              len(held)).format(blocks=letters))
    if ep.end_reason == "loop" and ep.loop_start is not None:
        cycle = len(ep.ticks) - ep.loop_start
        what = _("the blocks no longer move") if cycle == 1 else \
            _("the blocks repeat the same {cycle} ticks over and over").format(cycle=cycle)
        lines.append(_("From tick {tick} on {what}, so the animation stops there; the counts below run on to the "
                       "rollout's limit of {horizon} ticks.").format(tick=ep.loop_start, what=what, horizon=ep.horizon))
    lines.append("")
    m = ep.metrics
    for i in range(n):
        lines.append(f"{_(block_name(i, n)):5s}  {_('goal') if flags[i] else _('no goal'):7s}  {_('steps')} "
                     f"{m.steps[i]:4d}  {_('turns')} {m.turns[i]:3d}  {_('bumps')} {m.bumps[i]:4d}")
    lines.append("")
    if game.over:
        lines.append(_("This game is over.") if game.status != "succeeded" else
                     _("The learned policy works: this game is over."))
    else:
        lines.append(_("Next: round {index}.").format(index=game.current_round.index) + " " + who_text(game))
    return lines


def reached_text(flags) -> str:
    """The result card's first line: how many blocks reached their goals."""
    n, home = len(flags), sum(flags)
    if n == 2:
        return {2: _("Both blocks reached their goals."), 1: _("One block reached its goal."),
                0: _("Neither block reached its goal.")}[home]
    if home == n:
        return _("All {n} blocks reached their goals.").format(n=n)
    if home == 0:
        return _("No block reached its goal.")
    return ngettext("{home} of {n} blocks reached its goal.", "{home} of {n} blocks reached their goals.",
                    home).format(home=home, n=n)


def duration_text(ms: float) -> str:
    """"40 ms", "986 ms", "1.4 s", "12 s": milliseconds under a second (a stall at 5 ms ticks is not "0.0 s")."""
    if ms < 999.5:
        return f"{ms:.0f} ms"
    return f"{ms / 1000:.1f} s" if ms < 9950 else f"{ms / 1000:.0f} s"


def stall_text(length_ms: float) -> str:
    """The message line's note before a stall's countdown (one line of 80 columns with it)."""
    return _("The clock stood still {duration} (computer busy or asleep). ").format(duration=duration_text(length_ms))


def too_small_text(need_w: int, need_h: int, w: int, h: int) -> str:
    return _("The terminal is too small for this map: it needs at least {need_w} x {need_h} (columns x rows); it is "
             "{w} x {h}. Enlarge the window (80 x 24 or more shows the blocks best); the clock is paused.").format(
                 need_w=need_w, need_h=need_h, w=w, h=h)
