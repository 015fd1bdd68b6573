"""Writing the tidy tables: CSV (the standard library) or Parquet (pyarrow, the ``parquet`` extra).

A sink takes one session's rows at a time (:meth:`Sink.add`) and writes them as they come, so an
export never holds more than one session. Each table is written to a hidden partial file
(``.<table>.<ext>.partial``) in the export folder and renamed to its name by :meth:`Sink.close`;
an export that fails or is interrupted removes its partial files (:meth:`Sink.abort`) and leaves
the tables of an earlier export as they were.

Values are coerced to their column's type from :mod:`.dictionary` before anything of the session
is written (:func:`prepare`): a session whose record holds a value of the wrong type raises
``TypeError`` and is skipped whole, never half-written.

CSV: UTF-8, a header row, ``\\n`` line ends, RFC 4180 quoting; ``true`` / ``false`` for booleans
(pandas and R read both as logical), an empty field for null, floats as Python's shortest repr,
timestamps as recorded (ISO 8601 UTC, ``2026-01-01T10:00:00Z``). Parquet: int64, float64, bool,
string and ``timestamp[us, UTC]``, all nullable.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Iterable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from bibr_tui.errors import MissingExtra
from bibr_tui.export.dictionary import (
    DICTIONARY_COLUMNS,
    DICTIONARY_NAME,
    TABLES,
    Table,
    dictionary_rows,
)
from bibr_tui.export.tables import Row

PARQUET_HINT = "pip install 'bibr-tui[parquet]'"


def _to_int(v: Any) -> int:
    if isinstance(v, bool):
        raise TypeError(f"{v!r} is not an integer")
    if isinstance(v, float):
        if not v.is_integer():
            raise TypeError(f"{v!r} is not an integer")
        return int(v)
    if isinstance(v, int):
        return v
    raise TypeError(f"{v!r} is not an integer")


def _to_float(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"{v!r} is not a number")
    return float(v)


def _to_bool(v: Any) -> bool:
    if not isinstance(v, bool):
        raise TypeError(f"{v!r} is not true or false")
    return v


#: a lone UTF-16 surrogate: a str can hold one (JSON's "\\ud800"), UTF-8 cannot
_SURROGATE = re.compile("[\ud800-\udfff]")


def _to_str(v: Any) -> str:
    """The text as it is, control characters included (a CSV field quotes them; the tables are data,
    not a terminal), but for lone surrogates, which UTF-8 cannot write: each becomes U+FFFD, the
    replacement character (docs/export.md)."""
    if not isinstance(v, str):
        raise TypeError(f"{v!r} is not a string")
    if v.isascii():
        return v
    return _SURROGATE.sub("\ufffd", v)


def _to_timestamp(v: Any) -> str:
    """An ISO 8601 time with its zone (the records' ``…Z``), kept as its text (the CSV writes it as
    recorded; :func:`parse_timestamp` gives Parquet its value)."""
    parse_timestamp(v)
    return v


def parse_timestamp(v: Any) -> datetime:
    """The UTC time of an ISO 8601 text with a zone; TypeError otherwise."""
    if not isinstance(v, str):
        raise TypeError(f"{v!r} is not a time")
    try:
        t = datetime.fromisoformat(v)
    except ValueError:
        raise TypeError(f"{v!r} is not an ISO 8601 time") from None
    if t.tzinfo is None:
        raise TypeError(f"{v!r} has no time zone")
    return t.astimezone(timezone.utc)


_COERCE = {"int": _to_int, "float": _to_float, "bool": _to_bool, "string": _to_str, "timestamp": _to_timestamp}


def prepare(table: Table, rows: Iterable[Row]) -> list[tuple]:
    """The rows as tuples in the table's column order, each value of its column's type or None.
    KeyError: a row lacks a column (a bug of :mod:`.tables`); TypeError: a value of the wrong type."""
    coerce = [(c.name, _COERCE[c.type]) for c in table.columns]
    out = []
    for row in rows:
        try:
            out.append(tuple(None if (v := row[name]) is None else f(v) for name, f in coerce))
        except TypeError as exc:
            bad = next(name for name, f in coerce if not _ok(f, row[name]))
            raise TypeError(f"{table.name}.{bad}: {exc}") from None
    return out


def _ok(f, v) -> bool:
    try:
        v is None or f(v)
        return True
    except TypeError:
        return False


def _csv_value(v: Any) -> Any:
    if v is None:
        return ""
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, float):
        return repr(v)
    return v


def csv_fields(row: tuple) -> list[Any]:
    """A prepared row (:func:`prepare`) as the CSV's fields (the rules of the module docstring)."""
    return [_csv_value(v) for v in row]


class Sink:
    """Where the tables go; :meth:`add` one session's prepared rows, then :meth:`close`."""

    ext = ""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.counts = {t.name: 0 for t in TABLES}
        self._partials: dict[Path, Path] = {}

    def _partial(self, name: str) -> Path:
        final = self.folder / name
        part = self.folder / f".{name}.partial"
        self._partials[part] = final
        return part

    def add(self, prepared: dict[str, list[tuple]]) -> None:
        for t in TABLES:
            rows = prepared[t.name]
            if rows:
                self._write(t, rows)
                self.counts[t.name] += len(rows)

    def _write(self, table: Table, rows: list[tuple]) -> None:
        raise NotImplementedError

    def _finish(self) -> None:
        raise NotImplementedError

    def _write_dictionary(self) -> None:
        with open(self._partial(f"{DICTIONARY_NAME}.csv"), "w", encoding="utf-8", newline="") as f:
            w = csv.DictWriter(f, fieldnames=DICTIONARY_COLUMNS, lineterminator="\n")
            w.writeheader()
            w.writerows(dictionary_rows())

    def partial(self, name: str) -> Path:
        """The partial file of one more file ``name`` of the export (named by :meth:`commit`, removed
        by :meth:`abort`)."""
        return self._partial(name)

    def names(self) -> list[str]:
        """The names the partial files get, in order."""
        return [final.name for final in self._partials.values()]

    def finish(self) -> None:
        """Finish every partial file (flushed to the disk) and the data dictionary; nothing has its
        name yet. An ``OSError`` (a full disk) here leaves the export to :meth:`abort`."""
        self._finish()
        self._write_dictionary()

    def commit(self) -> list[Path]:
        """Give every partial file its name (after :meth:`finish`); returns the files written."""
        out = []
        for part, final in self._partials.items():
            os.replace(part, final)
            out.append(final)
        self._partials.clear()
        return out

    def close(self) -> list[Path]:
        """:meth:`finish`, then :meth:`commit`."""
        self.finish()
        return self.commit()

    def abort(self) -> None:
        """Remove every partial file; the files of an earlier export stay as they were."""
        try:
            self._finish()
        except Exception:  # noqa: BLE001, S110 (the export already failed; only the partial files matter now)
            pass
        for part in self._partials:
            try:
                part.unlink()
            except OSError:
                pass
        self._partials.clear()

    def _opened(self, open_all) -> None:
        """Run ``open_all`` (the constructor's opening of every partial file); if one fails (a full
        disk, no permission), the ones already made are removed before the error goes on."""
        try:
            open_all()
        except BaseException:
            self.abort()
            raise


class CsvSink(Sink):
    ext = "csv"

    def __init__(self, folder: Path):
        super().__init__(folder)
        self._files = {}
        self._writers = {}
        self._opened(self._open_all)

    def _open_all(self) -> None:
        for t in TABLES:
            # closed by finish / abort
            f = open(self._partial(f"{t.name}.csv"), "w", encoding="utf-8", newline="")  # noqa: SIM115
            self._files[t.name] = f
            w = csv.writer(f, lineterminator="\n")
            w.writerow(t.names)
            self._writers[t.name] = w

    def _write(self, table: Table, rows: list[tuple]) -> None:
        self._writers[table.name].writerows(map(csv_fields, rows))

    def _finish(self) -> None:
        for f in self._files.values():
            if not f.closed:
                f.flush()
                os.fsync(f.fileno())
                f.close()


def import_pyarrow():
    """``(pyarrow, pyarrow.parquet)``, or :class:`MissingExtra` naming the pip command."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise MissingExtra(f"--format parquet needs pyarrow, which is not installed: {PARQUET_HINT}") from None
    return pyarrow, pyarrow.parquet


def arrow_schema(table: Table):
    pa, _ = import_pyarrow()
    types = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "string": pa.string(),
             "timestamp": pa.timestamp("us", tz="UTC")}
    return pa.schema([pa.field(c.name, types[c.type], nullable=True,
                               metadata={"unit": c.unit, "meaning": c.meaning, "paper_section": c.paper})
                      for c in table.columns],
                     metadata={"table": table.name, "row": table.row})


class ParquetSink(Sink):
    """One Parquet file per table, a row group per :data:`BATCH_ROWS` rows (buffered until then)."""

    ext = "parquet"
    BATCH_ROWS = 65536

    def __init__(self, folder: Path):
        super().__init__(folder)
        self._pa, pq = import_pyarrow()
        self._schemas = {t.name: arrow_schema(t) for t in TABLES}
        self._stamps = {t.name: {k for k, c in enumerate(t.columns) if c.type == "timestamp"} for t in TABLES}
        self._writers = {}
        self._buffers: dict[str, list[tuple]] = {t.name: [] for t in TABLES}

        def open_all() -> None:
            for t in TABLES:
                self._writers[t.name] = pq.ParquetWriter(str(self._partial(f"{t.name}.parquet")), self._schemas[t.name])
        self._opened(open_all)

    def _write(self, table: Table, rows: list[tuple]) -> None:
        buf = self._buffers[table.name]
        buf.extend(rows)
        if len(buf) >= self.BATCH_ROWS:
            self._flush(table.name)

    def _flush(self, name: str) -> None:
        buf = self._buffers[name]
        if not buf:
            return
        schema = self._schemas[name]
        columns = list(zip(*buf))
        stamps = self._stamps[name]
        arrays = [self._pa.array([None if v is None else parse_timestamp(v) for v in col] if k in stamps else col,
                                 type=field.type)
                  for k, (col, field) in enumerate(zip(columns, schema))]
        self._writers[name].write_table(self._pa.Table.from_arrays(arrays, schema=schema))
        buf.clear()

    def _finish(self) -> None:
        for name, w in self._writers.items():
            if w.is_open:
                self._flush(name)
                w.close()


SINKS = {"csv": CsvSink, "parquet": ParquetSink}
