"""The results table of a sweep: one CSV row per cell, rewritten atomically as cells finish.

Columns: ``key`` and ``experiment``, then the cells' parameters and metrics (in the order
they were first seen), then ``elapsed_s``, ``worker``, ``status`` (``ok`` or ``error``) and
``error`` (the exception, for a failed cell).

Why a whole rewrite rather than appended lines: after every finished cell the complete table
goes to a temporary file beside ``results.csv`` which is then renamed over it
(:mod:`cinav.io.atomic`), so an interrupted run — Ctrl-C, a killed process, a full disk —
leaves the previous complete table and never a half-written line; a retried cell replaces
its failed row in place; and the header can grow when a later cell has a metric the first
ones had not. The cost is a write of the table per cell, which is small next to a cell
(a 1000-cell table is about 200 kB).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

from cinav.errors import DatasetError
from cinav.io import atomic_write_text

__all__ = ["BACK", "FRONT", "ResultsTable", "format_value"]

FRONT = ("key", "experiment")
BACK = ("elapsed_s", "worker", "status", "error")


def format_value(value: object) -> str:
    """A cell of the CSV: ``repr`` of floats (round-trips exactly), ``str`` of the rest."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value)
    return "" if value is None else str(value)


class ResultsTable:
    """Rows of ``results.csv`` by cell key, in the order they were first written.

    Parameters
    ----------
    path : path-like
        The CSV file (read by :meth:`load`, written by :meth:`save`).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.rows: dict[str, dict[str, str]] = {}
        self.columns: list[str] = []  # the middle columns: parameters, then metrics

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ResultsTable:
        """The table at ``path``; empty if the file does not exist.

        Raises
        ------
        DatasetError
            If the file has no ``key`` and ``status`` columns (it is not a sweep's table).
        """
        table = cls(path)
        if not table.path.exists():
            return table
        text = table.path.read_text(encoding="utf-8")
        if not text.strip():
            return table
        reader = csv.DictReader(io.StringIO(text, newline=""))
        header = reader.fieldnames or []
        if "key" not in header or "status" not in header:
            raise DatasetError(
                f"{table.path}: not a sweep results table (expected the columns 'key' and "
                f"'status', got {', '.join(header[:6])})"
            )
        table.columns = [c for c in header if c not in FRONT + BACK]
        for row in reader:
            if row.get("key"):
                table.rows[row["key"]] = {k: v or "" for k, v in row.items() if k is not None}
        return table

    def status(self, key: str) -> str | None:
        """``"ok"``, ``"error"`` or ``None`` (no row) of the cell ``key``."""
        row = self.rows.get(key)
        return None if row is None else row.get("status") or None

    def add_columns(self, names: Iterable[str]) -> None:
        for name in names:
            if name not in self.columns and name not in FRONT + BACK:
                self.columns.append(name)

    def upsert(self, row: Mapping[str, object]) -> None:
        """Add or replace the row of ``row["key"]`` (values formatted for the CSV)."""
        self.add_columns(row)
        self.rows[str(row["key"])] = {k: format_value(v) for k, v in row.items()}

    @property
    def header(self) -> list[str]:
        return [*FRONT, *self.columns, *BACK]

    def to_csv(self) -> str:
        buf = io.StringIO(newline="")
        writer = csv.DictWriter(buf, fieldnames=self.header, restval="", lineterminator="\n")
        writer.writeheader()
        for row in self.rows.values():
            writer.writerow({k: row.get(k, "") for k in self.header})
        return buf.getvalue()

    def save(self) -> Path:
        """Write the whole table atomically (temporary file, fsync, rename)."""
        return atomic_write_text(self.path, self.to_csv())
