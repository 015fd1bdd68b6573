"""``datapackage.json``: the export's tables as a Frictionless Tabular Data Package.

One resource per table of :mod:`.dictionary`, each with its Table Schema: the fields with their
types, units and meanings, the primary key (:attr:`~.dictionary.Table.key`), the foreign key to its
parent table (:attr:`~.dictionary.Table.parent`: the parent's key, which a child's key begins with)
and the missing value (the CSV's empty field). A reader that knows the standard (``frictionless``,
R's ``frictionless``, ``datapackage-py``) gets the types and keys without the prose of
docs/export.md; ``frictionless validate DIR/datapackage.json`` checks every row against them
(tests/core/test_export_datapackage.py). Spec: https://specs.frictionlessdata.io/tabular-data-package/.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from bibr_tui.export.dictionary import TABLE_BY_NAME, TABLES, Column, Table

DATAPACKAGE = "datapackage.json"

#: the dictionary's types as Table Schema's; booleans are written ``true`` / ``false``
FIELD_TYPES = {"string": "string", "int": "integer", "float": "number", "bool": "boolean", "timestamp": "datetime"}


def field(c: Column) -> dict[str, Any]:
    """A column as a Table Schema field."""
    out: dict[str, Any] = {"name": c.name, "type": FIELD_TYPES[c.type], "description": c.meaning}
    if c.type == "bool":
        out.update(trueValues=["true"], falseValues=["false"])
    if c.type == "timestamp":
        out["format"] = "any"  # ISO 8601 with its zone, as recorded (seconds or milliseconds)
    if c.unit:
        out["unit"] = c.unit  # not a Table Schema property: kept for people, ignored by validators
    if c.paper:
        out["paper_section"] = c.paper
    return out


def schema(t: Table) -> dict[str, Any]:
    """A table's Table Schema: fields, primary key, the foreign key to its parent, missing values."""
    out: dict[str, Any] = {"fields": [field(c) for c in t.columns], "primaryKey": list(t.key),
                           "missingValues": [""]}
    if t.parent:
        ref = TABLE_BY_NAME[t.parent].key
        out["foreignKeys"] = [{"fields": list(ref), "reference": {"resource": t.parent, "fields": list(ref)}}]
    return out


def resource(t: Table, fmt: str, rows: int | None = None) -> dict[str, Any]:
    """A table's resource: its file (``<table>.csv`` or ``.parquet``) and schema."""
    out: dict[str, Any] = {"name": t.name, "path": f"{t.name}.{fmt}", "profile": "tabular-data-resource",
                           "title": t.row, "format": fmt}
    if fmt == "csv":
        out.update(mediatype="text/csv", encoding="utf-8",
                   dialect={"delimiter": ",", "lineTerminator": "\n", "quoteChar": '"', "doubleQuote": True,
                            "header": True})
    else:
        out["mediatype"] = "application/vnd.apache.parquet"
    out["schema"] = schema(t)
    if rows is not None:
        out["rows"] = rows  # not a Data Package property: the rows written
    return out


def datapackage(fmt: str, counts: Mapping[str, int] | None = None) -> dict[str, Any]:
    """The descriptor of an export in ``fmt`` (``csv`` or ``parquet``); ``counts``: rows per table."""
    from bibr_tui import __version__

    return {
        "profile": "tabular-data-package",
        "name": "bibr-tui-export",
        "title": "Sessions of the bilateral GridWorld study (bibr-tui export)",
        "description": "Tidy tables of bibr-tui session records (Chen et al., CASE 2017, replicated): "
                       "columns, units and meanings in datadictionary.csv and docs/export.md.",
        "created_by": f"bibr-tui {__version__}",
        "resources": [resource(t, fmt, None if counts is None else counts.get(t.name)) for t in TABLES],
    }
