"""The session record: written by a study run, read by the report, the export, replay and the env.

``store`` writes it (atomic writes, the per-session lock, leftovers); ``read`` is the one reader
(bounded reads, the strict check, the data dirs' listing, and the one upgrade of older versions:
every record read is in the current shape); ``views`` gives the readers typed access to it
(:class:`~bibr_tui.records.views.SessionRecord` and its games, rounds and episodes, the motion
model's units and axes, the one tick period); ``episodes`` names, lists and finds a session's
episodes as replay and the export number them. Nothing here imports the study.
"""
