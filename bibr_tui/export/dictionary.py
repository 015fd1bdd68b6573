"""The export's tables and columns, defined once.

Every column of every table of ``bibr-tui export`` is one :class:`Column` below: its name, type,
unit, meaning and the paper's section it comes from. The writers take their headers and the
Parquet schema from here (a row lacking a column is a bug and fails loudly), ``datadictionary.csv``
is :func:`dictionary_rows`, and the table in docs/export.md is :func:`markdown_table` (a test keeps
the two equal). Add a column here and nowhere else but the row builder of :mod:`.tables`.

Types: ``string``, ``int``, ``float``, ``bool``, ``timestamp`` (ISO 8601 UTC in CSV, a UTC timestamp in
Parquet); every column may be empty (null) where the meaning says so. Each table names its key
(:attr:`Table.key`, unique) and the keys it refers to (:attr:`Table.refs`): ``datapackage.json``
(:mod:`.datapackage`) declares both. Section numbers are those of Chen et al., CASE 2017 (none: the app's own bookkeeping).
"""

from __future__ import annotations

from dataclasses import dataclass

TYPES = ("string", "int", "float", "bool", "timestamp")


@dataclass(frozen=True)
class Column:
    name: str
    type: str
    unit: str
    meaning: str
    #: the paper's section, table or figure; empty: the app's own bookkeeping
    paper: str = ""

    def __post_init__(self) -> None:
        if self.type not in TYPES:
            raise ValueError(f"column {self.name}: unknown type {self.type!r}")


@dataclass(frozen=True)
class Table:
    name: str
    #: one line: what a row is
    row: str
    #: the columns that identify a row
    key: tuple[str, ...]
    columns: tuple[Column, ...]
    #: the table whose key the first columns of :attr:`key` are (its rows' parent), or empty
    parent: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.columns)


def _c(name: str, type_: str, unit: str, meaning: str, paper: str = "") -> Column:
    return Column(name, type_, unit, meaning, paper)


_SESSION_ID = _c("session_id", "string", "", "the session: `<participant>_<UTC time>_<6 hex>` (simulated: "
                 "`sim-<protocol>-<seed>-<n>`); the session file's name")
_GAME = _c("game", "int", "", "the game's number in the session, from 1, in the order played (practice included)",
           "§V-B, §V-C")
_ROUND = _c("round", "int", "", "the round's number in its game, from 1", "§IV-B, §V-B")
_EPISODE = _c("episode", "int", "", "the episode's number in its round, from 1: the demonstrations in the order "
              "given (every attempt, also abandoned and timed-out ones), then the rollout", "§V-B")
_MOTION = _c("motion", "string", "", "the motion model: `pixels` (the paper's: 2 px per 20 ms tick in 30 px "
             "cells) or `cells` (one cell per tick; every schema-1 file)", "§V-A")
_UNITS = _c("units", "string", "", "the unit of every position of the row: `px` (pixels model) or `cell` "
            "(cells model)", "§V-A")


#: the wide tables' per-block columns are of blocks 0 and 1 (a two-block game's left and right block); a
#: game of 3 or 4 blocks has every block's values in the long tables (``round_blocks``, ``episode_blocks``)
_WIDE = " (3 or 4 blocks: blocks 0 and 1 here, every block in `{table}`)"


def _pair(stem: str, type_: str, unit: str, meaning: str, paper: str = "", *,
          table: str = "episode_blocks") -> tuple[Column, Column]:
    """``stem_0`` and ``stem_1``: one column per block (0 the left, WASD; 1 the right, arrows)."""
    wide = _WIDE.format(table=table)
    return (_c(f"{stem}_0", type_, unit, f"{meaning}, left block (0){wide}", paper),
            _c(f"{stem}_1", type_, unit, f"{meaning}, right block (1){wide}", paper))


def _xy(stem: str, meaning: str) -> tuple[Column, ...]:
    out: list[Column] = []
    wide = _WIDE.format(table="episode_blocks")
    for i, side in ((0, "left block (0)"), (1, "right block (1)")):
        out.append(_c(f"{stem}_x_{i}", "int", "units", f"{meaning}, {side}: horizontal, to the right from the "
                      f"map's left edge (pixels: of the block's top-left corner; cells: the column){wide}", "§V-A"))
        out.append(_c(f"{stem}_y_{i}", "int", "units", f"{meaning}, {side}: vertical, down from the map's top "
                      f"edge (pixels: of the block's top-left corner; cells: the row){wide}", "§V-A"))
    return tuple(out)


SESSIONS = Table("sessions", "one session file (one participant's run of a protocol)", ("session_id",), (
    _SESSION_ID,
    _c("participant_id", "string", "", "the participant's pseudonymous id"),
    _c("simulated", "bool", "", "true for sessions of `bibr-tui simulate` (the scripted demonstrator with noise)"),
    _c("protocol", "string", "", "the protocol's name: `factorial` (Experiment 2), `pilot` (Experiment 1), "
       "`play`, or a protocol file's", "§V-B, §V-C"),
    _c("condition", "string", "", "the participant's method: `bibr`, `joint`, or `within` when each game has "
       "its own (Experiment 1); `ibr-k1`, `ibr-k2`: teaching 3 or 4 blocks by groups of one or two", "§V-B, §V-C, §VI"),
    _c("seed", "int", "", "the seed every random number of the session derives from"),
    _c("schema_version", "int", "", "the session file's schema version (1: before motion models, cells; 2: "
       "two blocks; 3: a game of 3 or 4 blocks, or teaching by groups)"),
    _c("app_version", "string", "", "the bibr-tui version that recorded the session"),
    _c("started_at", "timestamp", "UTC", "when the session started"),
    _c("finished_at", "timestamp", "UTC", "when the session finished; empty while unfinished"),
    _c("finished", "bool", "", "finished_at is set (`bibr-tui report` uses only finished sessions)"),
    _c("protocol_source", "string", "", "`bundled` or the protocol file: its name (its path as recorded "
       "with `--include-paths`)"),
    _c("assignment", "string", "", "how the condition was drawn (`random`, `balanced`, …)", "§V-C"),
    _MOTION,
    _UNITS,
    _c("tick_ms", "float", "ms", "milliseconds per tick (the paper's 20 ms for pixels)", "§V-A"),
    _c("demos_per_round", "int", "", "demonstrations asked for per round (the paper's 5)", "§V-B"),
    _c("max_rounds", "int", "", "rounds per game at most", "§V-B, §V-C"),
    _c("n_estimators", "int", "", "trees of each random forest policy", "§V-B"),
    _c("time_limit_s", "float", "s", "seconds before a demonstration times out and is repeated"),
    _c("stop_on_success", "bool", "", "a game ends at its first successful rollout"),
    _c("aggregate_rounds", "bool", "", "each round's policy learns from every round so far (not the last only)",
       "§IV-B"),
    _c("horizon_per_free_cell", "int", "ticks", "a rollout's tick limit per free cell of the map"),
    _c("stopped_by", "string", "", "why the last run of an unfinished session ended: `quit`, `SIGTERM`, "
       "`SIGHUP`, `SIGINT`, `crash`; empty otherwise"),
    _c("n_stops", "int", "", "stops of the session before its end, across resumes"),
    _c("n_moves", "int", "", "moves of the session file to another data dir after a failed save"),
    _c("n_games", "int", "", "games recorded"),
    _c("has_survey", "bool", "", "the exit survey was answered", "§V-C-3"),
    _c("data_dir", "string", "", "the data dir the file was read from: its folder's name (its full path with "
       "`--include-paths`)"),
    _c("copies", "int", "", "identical copies of this session file found in the data dirs (1: no duplicate)"),
))

GAMES = Table("games", "one game of a session", ("session_id", "game"), (
    _SESSION_ID, _GAME,
    _c("label", "string", "", "the game's label in the protocol (`symmetric`, `asymmetric`, …); the survey's "
       "key", "§V-C"),
    _c("map", "string", "", "the map's name", "§V-A, Fig. 1, Fig. 2"),
    _c("map_sha256", "string", "", "SHA-256 of the map's grid (rows joined by newlines, one after the last)"),
    _c("map_rows", "int", "cells", "the map's height", "§V-A"),
    _c("map_cols", "int", "cells", "the map's width", "§V-A"),
    _MOTION, _UNITS,
    _c("cell_px", "int", "units", "a map cell's side (30 in pixels, 1 in cells)", "§V-A"),
    _c("step_px", "int", "units", "a moving block's advance per tick (2 in pixels, 1 in cells)", "§V-A"),
    _c("block_px", "int", "units", "a block's side (18 in pixels, 1 in cells)"),
    _c("n_blocks", "int", "", "the game's blocks: 2 (the paper's game), or 3 or 4 (the map's A B C D; teaching "
       "by groups, docs/multilateral.md)", "§VI"),
    _c("method", "string", "", "`bibr` (one block demonstrated at a time), `joint` (both at once), or `ibr` "
       "(3 or 4 blocks taught a group of one or two at a time, the others on their policies)", "§IV-B, §V, §VI"),
    _c("group_size", "int", "", "`ibr`: the blocks taught per round, 1 or 2 (two hands); empty for `bibr` and "
       "`joint`", "§VI"),
    _c("group_order", "string", "", "`ibr`: how the groups go through the blocks, `round-robin` (0, 1, … in "
       "turn) or `random` (a permutation drawn per participant); empty for `bibr` and `joint`", "§VI"),
    _c("block_sequence", "string", "", "`ibr`: the blocks' sequence the groups go through, space-separated "
       "(`2 0 3 1`: round 1 teaches block 2, or blocks 0 and 2 with groups of two); empty for `bibr` and `joint`",
       "§VI"),
    _c("practice", "bool", "", "the practice game (left out of the paper's analysis)", "§V-C"),
    _c("status", "string", "", "`in_progress`, `succeeded` (a rollout succeeded and the protocol stops on "
       "success), `rounds_exhausted`, `abandoned`"),
    _c("n_rounds", "int", "", "rounds recorded"),
), parent="sessions")

ROUNDS = Table("rounds", "one round of a game: its demonstrations, then the rollout of the policy learned",
               ("session_id", "game", "round"), (
    _SESSION_ID, _GAME, _ROUND,
    *_pair("demonstrated", "bool", "", "the person demonstrated this block in the round (BIBR: one; joint: "
           "both)", "§IV-B", table="round_blocks"),
    _c("n_demonstrations", "int", "", "demonstrations recorded in the round, every attempt"),
    _c("n_complete", "int", "", "complete demonstrations (the ones learned from)", "§V-B"),
    _c("has_rollout", "bool", "", "the round's policy was learned and rolled out"),
    _c("rollout_status", "string", "", "`success` or `failure`; empty without rollout", "§V-B"),
    _c("rollout_success_rate", "float", "", "share of blocks home at the rollout's end: 0, 0.5 or 1 (3 or 4 "
       "blocks: k / n_blocks)", "Table I"),
    *_pair("training_rows", "int", "rows", "state-action rows the block's forest was fitted on at the end of "
           "the round; empty when not fitted", "§IV-B", table="round_blocks"),
    *_pair("training_random_state", "int", "", "the random_state of that forest", table="round_blocks"),
), parent="games")

ROUND_BLOCKS = Table("round_blocks", "one block in one round (n_blocks rows per round): taught or not, and its "
                     "forest", ("session_id", "game", "round", "block"), (
    _SESSION_ID, _GAME, _ROUND,
    _c("block", "int", "", "0 … n_blocks − 1: two blocks, 0 the left (blue, W A S D) and 1 the right (yellow, "
       "arrow keys); 3 or 4 blocks, the map's A B C D", "§V-A"),
    _c("demonstrated", "bool", "", "the person taught this block in the round (BIBR: one; joint: both; ibr: the "
       "round's group of one or two)", "§IV-B"),
    _c("trained", "bool", "", "the block's forest was fitted at the end of the round", "§IV-B"),
    _c("training_rows", "int", "rows", "state-action rows that forest was fitted on; empty when not fitted",
       "§IV-B"),
    _c("training_random_state", "int", "", "the random_state of that forest; empty when not fitted"),
    _c("training_classes", "string", "", "the headings among the forest's labels, space-separated in the order "
       "up, down, left, right; empty when not fitted"),
), parent="rounds")

EPISODES = Table("episodes", "one demonstration or rollout", ("session_id", "game", "round", "episode"), (
    _SESSION_ID, _GAME, _ROUND, _EPISODE,
    _c("kind", "string", "", "`demonstration` (a person's) or `rollout` (the learned policy's)", "§V-B"),
    _c("attempt", "int", "", "the episode's number among its kind in the round, from 1 (the rollout: 1)"),
    _c("status", "string", "", "demonstration: `complete`, `abandoned`, `timed_out`; rollout: `success`, "
       "`failure`"),
    _MOTION, _UNITS,
    _c("started_at", "timestamp", "UTC", "demonstration: the wall-clock time of its first movement key (t_ms 0; "
       "to the millisecond); empty for rollouts, for demonstrations never started, for simulated sessions and "
       "for records older than this field"),
    _c("started_s", "float", "s", "started_at in seconds since the session's started_at (time on cards and "
       "between demonstrations: the difference of two episodes' started_s less the first's duration_ms)"),
    _c("n_ticks", "int", "ticks", "ticks recorded (rows of `ticks` per block)", "§V-A"),
    _c("duration_ms", "float", "ms", "the last tick's t_ms (demonstration: its active time from the first "
       "movement key; rollout: n_ticks × tick_ms, the animation's schedule); empty without ticks"),
    _c("n_keys", "int", "", "key presses logged (rows of `keys`, whatever their `outcome`); empty for rollouts"),
    _c("n_keys_applied", "int", "", "key presses that set a block's heading (`outcome` `applied`); empty for "
       "rollouts and for records older than the key log's `outcome`"),
    *_xy("start", "the position before the first tick"),
    *_xy("final", "the position after the last tick"),
    *_pair("steps", "int", "ticks", "steps: ticks at whose start the block was not home", "§V-A, Table I"),
    *_pair("turns", "int", "", "turns: ticks whose action differs from the block's previous one",
           "§V-A, Table I"),
    *_pair("bumps", "int", "", "bumps: ticks whose move a wall or the map's edge stopped", "Table I"),
    *_pair("collisions", "int", "", "ticks whose move another block stopped"),
    _c("success", "bool", "", "rollout: every block home at the end; empty for demonstrations", "§V-C-1"),
    _c("success_rate", "float", "", "rollout: share of blocks home, 0 / 0.5 / 1 (3 or 4 blocks: k / n_blocks); "
       "empty for demonstrations", "Table I"),
    _c("horizon", "int", "ticks", "rollout: its tick limit; empty for demonstrations"),
    _c("end_reason", "string", "", "rollout: `success`, `loop` (a repeated state: the policy cycles) or "
       "`horizon`; empty for demonstrations"),
    _c("loop_start", "int", "", "rollout ended by `loop`: the tick (from 0) whose positions the final ones "
       "repeat; the metrics count the cycle up to the horizon"),
    _c("transport", "string", "", "demonstration in the app: how the keys arrived, `terminal` or `web` (a "
       "browser via bibr-tui serve: network delay is in the key times); empty if not recorded"),
    _c("late_ticks", "int", "ticks", "demonstration in the app: ticks that fired over a quarter period late; "
       "empty if not recorded"),
    _c("n_stalls", "int", "", "times the app's clock stood still during the episode (recorded stalls)"),
    _c("stalled_ms", "float", "ms", "the stalls' total length"),
), parent="rounds")

EPISODE_BLOCKS = Table("episode_blocks", "one block in one episode (n_blocks rows per episode: two in the paper's "
                       "game): who drove it, where it went and its metrics",
                       ("session_id", "game", "round", "episode", "block"), (
    _SESSION_ID, _GAME, _ROUND, _EPISODE,
    _c("block", "int", "", "0 … n_blocks − 1: two blocks, 0 the left (blue, W A S D) and 1 the right (yellow, "
       "arrow keys); 3 or 4 blocks, the map's A B C D", "§V-A"),
    _c("kind", "string", "", "`demonstration` or `rollout`", "§V-B"),
    _c("status", "string", "", "the episode's: demonstration `complete`, `abandoned`, `timed_out`; rollout "
       "`success`, `failure`"),
    _c("participant_id", "string", "", "the session's participant (as in `sessions`)"),
    _c("protocol", "string", "", "the session's protocol (as in `sessions`; `bibr-tui report` leaves `play` out)",
       "§V-B, §V-C"),
    _c("condition", "string", "", "the session's condition: `within` (Experiment 1, Table I), `bibr` or `joint` "
       "(Experiment 2, Fig. 3-7) (as in `sessions`)", "§V-B, §V-C"),
    _c("simulated", "bool", "", "the session is simulated (as in `sessions`)"),
    _c("finished", "bool", "", "the session is finished (as in `sessions`; `bibr-tui report` uses only these)"),
    _c("map", "string", "", "the game's map (as in `games`)", "§V-A, Fig. 1, Fig. 2"),
    _c("method", "string", "", "the game's method, `bibr`, `joint` or `ibr` (as in `games`)", "§IV-B, §V"),
    _c("practice", "bool", "", "the game is the practice game (as in `games`)", "§V-C"),
    _c("n_blocks", "int", "", "the game's blocks, 2 to 4 (as in `games`)", "§VI"),
    _MOTION, _UNITS,
    _c("driver", "string", "", "who drove the block in the episode: `person` (the participant's keys), `policy` "
       "(a learned policy: BIBR's other block, every block of a rollout), `waiting` (held still: BIBR's "
       "untaught block before its first policy), `arbitrary` (an untaught block's arbitrary moves); empty when "
       "the block was home from the start", "§IV-B"),
    _c("demonstrated", "bool", "", "the round's demonstrated block (BIBR: the one the person teaches this round; "
       "joint: both); for a rollout, the block whose policy the round learned. Table I's demonstration metrics are "
       "those of the demonstrated blocks", "§IV-B, Table I"),
    _c("start_x", "int", "units", "the block's position before the first tick, horizontal, to the right (pixels: "
       "its top-left corner's; cells: the column)", "§V-A"),
    _c("start_y", "int", "units", "the block's position before the first tick, vertical, down (pixels: its "
       "top-left corner's; cells: the row)", "§V-A"),
    _c("final_x", "int", "units", "the block's position after the last tick, horizontal, as start_x", "§V-A"),
    _c("final_y", "int", "units", "the block's position after the last tick, vertical, as start_y", "§V-A"),
    _c("steps", "int", "ticks", "steps: ticks at whose start the block was not home", "§V-A, Table I"),
    _c("turns", "int", "", "turns: ticks whose action differs from the block's previous one", "§V-A, Table I"),
    _c("bumps", "int", "", "bumps, counted as `bump_count` says", "Table I"),
    _c("bump_count", "string", "", "how `bumps` counts: `tick` (every tick a wall stopped the move) or `hit` (a "
       "run of stopped moves with one heading counts once)", "Table I"),
    _c("collisions", "int", "", "ticks whose move another block stopped"),
    _c("home", "bool", "", "the block is on its goal at the episode's end; empty when the recorded map cannot "
       "be rebuilt", "§V-C-1"),
    _c("success", "bool", "", "rollout: every block home at the end (the episode's); empty for demonstrations",
       "§V-C-1"),
), parent="episodes")

TICKS = Table("ticks", "one block in one tick of an episode (n_blocks rows per tick: two in the paper's game)",
              ("session_id", "game", "round", "episode", "tick", "block"), (
    _SESSION_ID, _GAME, _ROUND, _EPISODE,
    _c("kind", "string", "", "`demonstration` or `rollout`", "§V-B"),
    _c("tick", "int", "", "the tick's number in the episode, from 0"),
    _c("block", "int", "", "0 … n_blocks − 1: two blocks, 0 the left (blue, W A S D) and 1 the right (yellow, "
       "arrow keys); 3 or 4 blocks, the map's A B C D", "§V-A"),
    _MOTION, _UNITS,
    _c("x", "int", "units", "the block's position before the tick's move, horizontal, to the right (pixels: "
       "its top-left corner's; cells: the column)", "§V-A"),
    _c("y", "int", "units", "the block's position before the tick's move, vertical, down (pixels: its "
       "top-left corner's; cells: the row)", "§V-A"),
    _c("action", "string", "", "the block's heading in the tick: `up`, `down`, `left`, `right`; empty when it "
       "has none (not started, held, or home)", "§III-B, §V-A"),
    _c("controller", "string", "", "who moved the block: `human`, `policy` (the learned policy; BIBR's other "
       "block), `hold` (stays), `done` (home), `arbitrary`", "§IV-B"),
    _c("bumped", "bool", "", "a wall or the map's edge stopped the block's move (a bump)", "Table I"),
    _c("blocked", "bool", "", "another block stopped the block's move (a collision)"),
    _c("t_ms", "float", "ms", "the time of the tick's move, from the episode's start: demonstration, measured "
       "from its first movement key (the first tick about tick_ms); rollout, the animation's schedule, (tick + 1) "
       "× tick_ms (docs/data-format.md: the record keeps tick × tick_ms)", "§V-A"),
), parent="episodes")

KEYS = Table("keys", "one key press of a demonstration's raw key log",
             ("session_id", "game", "round", "episode", "key_index"), (
    _SESSION_ID, _GAME, _ROUND, _EPISODE,
    _c("key_index", "int", "", "the press's number in the episode's log, from 0"),
    _c("t_ms", "float", "ms", "when the key was pressed, on the episode's time axis (from the first movement "
       "key of a taught block; 0 before it; during a pause, the time at which the clock stands)"),
    _c("key", "string", "", "the key: `w a s d` (left block) or `up down left right` (arrow keys, right "
       "block); another key by its name (`x`, `question_mark`, `escape`, `f5`)", "§V-A"),
    _c("block", "int", "", "the block the key steered: two blocks, the key map's (0 left, 1 right); 3 or 4 blocks, "
       "as recorded (the round's taught blocks take the keys: the first the left hand's, the second the "
       "arrows); empty for another key", "§V-A"),
    _c("heading", "string", "", "the heading the key latches: `up`, `down`, `left`, `right`; empty for "
       "another key", "§V-A"),
    _c("outcome", "string", "", "what became of the press: `applied` (set the heading), `not_taught` (the "
       "block follows its policy this round), `done` (the block is home), `paused`, `countdown` (held; "
       "dropped, never applied later), `settle` (just after the previous demonstration), `autoplay`, "
       "`command` (`p`, `r`, `?`, F1, Enter), `unknown`; empty in older records, whose log holds only "
       "the taught blocks' movement keys", "§IV-B, §V-A"),
    _c("typed", "string", "", "the key the typed character names, where it is not `key` (the QWERTY key of the "
       "press's role: `z` for `w` on AZERTY); empty on QWERTY and in older records"),
    _c("physical", "string", "", "the key's place on a US keyboard, where the terminal reports it (kitty's "
       "keyboard protocol); empty otherwise"),
), parent="episodes")

SURVEY = Table("survey", "one answer of the exit survey: a game's difficulty rating or its comment",
               ("session_id", "label", "item"), (
    _SESSION_ID,
    _c("label", "string", "", "the game's label the answer is about (`symmetric`, `asymmetric`, …)", "§V-C-3"),
    _c("game", "int", "", "the number of the non-practice game with that label; empty when none", "§V-C-3"),
    _c("method", "string", "", "that game's method, `bibr` or `joint`", "§V-C-3, Fig. 6"),
    _c("item", "string", "", "`rating` or `comment`"),
    _c("rating", "int", "1-5", "the difficulty, 1 (easiest) to 5 (most difficult); empty for a comment",
       "§V-C-3, Fig. 6"),
    _c("comment", "string", "", "the free-text explanation of the rating, as typed (not neutralised for spreadsheets: a text beginning with = is a formula there); empty for a rating", "§V-C-3"),
), parent="sessions")

TABLES: tuple[Table, ...] = (SESSIONS, GAMES, ROUNDS, ROUND_BLOCKS, EPISODES, EPISODE_BLOCKS, TICKS, KEYS, SURVEY)
TABLE_BY_NAME: dict[str, Table] = {t.name: t for t in TABLES}

DICTIONARY_NAME = "datadictionary"
DICTIONARY_COLUMNS = ("column", "table", "type", "unit", "meaning", "paper_section")


def dictionary_rows() -> list[dict[str, str]]:
    """``datadictionary.csv``: one row per column of every table."""
    return [{"column": c.name, "table": t.name, "type": c.type, "unit": c.unit, "meaning": c.meaning,
             "paper_section": c.paper}
            for t in TABLES for c in t.columns]


def markdown_table() -> str:
    """The data dictionary as the Markdown tables of docs/export.md (one per table)."""
    out: list[str] = []
    for t in TABLES:
        out.append(f"### `{t.name}` — {t.row}")
        out.append("")
        out.append(f"Key: {', '.join(f'`{k}`' for k in t.key)}.")
        out.append("")
        out.append("| column | type | unit | meaning | paper |")
        out.append("|---|---|---|---|---|")
        for c in t.columns:
            meaning = c.meaning.replace("|", "\\|")
            out.append(f"| `{c.name}` | {c.type} | {c.unit} | {meaning} | {c.paper or '—'} |")
        out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


#: docs/export.md holds :func:`markdown_table` between these two lines
DOC_BEGIN = "<!-- data dictionary: generated by `python -m bibr_tui.export.dictionary`; do not edit -->"
DOC_END = "<!-- end of the data dictionary -->"


def update_doc(text: str) -> str:
    """``text`` (docs/export.md) with the part between :data:`DOC_BEGIN` and :data:`DOC_END` regenerated."""
    head, sep, rest = text.partition(DOC_BEGIN)
    if not sep:
        raise ValueError(f"no line {DOC_BEGIN!r}")
    _, sep2, tail = rest.partition(DOC_END)
    if not sep2:
        raise ValueError(f"no line {DOC_END!r}")
    return f"{head}{DOC_BEGIN}\n\n{markdown_table()}\n{DOC_END}{tail}"


if __name__ == "__main__":  # regenerate docs/export.md's dictionary: python -m bibr_tui.export.dictionary [PATH]
    import sys
    from pathlib import Path

    path = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/export.md")
    path.write_text(update_doc(path.read_text(encoding="utf-8")), encoding="utf-8")
    print(f"updated {path}")
