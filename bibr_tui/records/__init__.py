"""The session record: written by a study run, read by the report, the export, replay and the env.

``store`` writes it (atomic writes, the per-session lock, leftovers); ``read`` is the one reader
(bounded reads, the strict check, the data dirs' listing). Nothing here imports the study.
"""
