"""``bibr-tui export``: the session records as tidy tables (CSV, Parquet) and as datasets.

- :mod:`.dictionary`: every table's columns, defined once (the writers, ``datadictionary.csv`` and
  docs/export.md all come from it);
- :mod:`.tables`: one session record as the rows of every table (pure);
- :mod:`.writers`: the CSV and Parquet files, written a session at a time;
- :mod:`.command`: the command line, the export folder's checks, reading the data dirs;
- :mod:`.datasets`: Minari and ``.npz`` demonstration datasets for imitation learning.

Nothing here imports Textual; the data dirs are only read (:mod:`bibr_tui.records.read`).
"""
