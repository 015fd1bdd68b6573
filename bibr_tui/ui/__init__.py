"""The Textual app: a thin layer of screens and widgets over :mod:`bibr_tui.study`."""
