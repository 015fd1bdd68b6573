"""The session record: written by a study run, read by the report, the export, replay and the env.

``store`` writes it (atomic writes, the per-session lock, leftovers); ``read`` is the one reader
(bounded reads, the strict check, the data dirs' listing, and the one upgrade of older versions:
every record read is in the current shape); ``views`` gives the readers typed access to it
(:class:`~bibr_tui.records.views.SessionRecord` and its games, rounds and episodes, the motion
model's units and axes, the one tick period); ``episodes`` names, lists and finds a session's
episodes as replay and the export number them. Nothing here imports the study.
"""

# The limits every reader and the writer share, here, not in ``read``: the writer and the assignment need them
# at start-up, and the reader (5-8 ms of imports) is not needed before the first frame (docs/benchmarks.md).

#: Versions this bibr-tui reads (version 1 = the cells model at 100 ms, before motion models; version 3 =
#: version 2 with games of 2-4 blocks, each game's ``n_blocks`` saying how many: docs/data-format.md).
READABLE_SCHEMA_VERSIONS = (1, 2, 3)
#: Session files larger than this are refused rather than loaded.
MAX_SESSION_BYTES = 64 * 2**20
#: The folder of a data dir that holds the session files.
SESSIONS_FOLDER = "sessions"
