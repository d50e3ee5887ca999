"""The campaign table ``DIR/results.csv``: one row per run, appended as runs finish.

CSV (the standard library's writer; no dataframe dependency for one flat table): floats are written
with ``repr`` (shortest string that round-trips exactly), so a replayed run can be compared with its
row bit for bit. Every row is flushed and fsync'ed when it is written: an interrupted campaign keeps
every finished run, and a torn last line (a kill in the middle of a write) is dropped on reading.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

__all__ = ["TEXT_COLUMNS", "TableWriter", "format_value", "read_table", "write_table"]

#: columns kept as text; every other column is a number
TEXT_COLUMNS = frozenset({"run_id", "controller", "sensors", "status", "message"})


def format_value(v: Any) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return "" if v is None else str(v)


def _parse(col: str, s: str) -> Any:
    if col in TEXT_COLUMNS:
        return s
    if s == "":
        return math.nan
    try:
        return int(s)
    except ValueError:
        return float(s)


class TableWriter:
    """Append rows to ``path`` (header written when the file is new or empty)."""

    def __init__(self, path: str | Path, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            _drop_torn_tail(self.path)
        self._fh: TextIO = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115
        self._w = csv.writer(self._fh, lineterminator="\n")
        if new:
            self._w.writerow(self.columns)
            self._sync()

    def append(self, row: Mapping[str, Any]) -> None:
        self._w.writerow([format_value(row.get(c, math.nan)) for c in self.columns])
        self._sync()

    def _sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _drop_torn_tail(path: Path) -> None:
    """Cut an unterminated last line (a write interrupted by a kill)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])


def read_table(path: str | Path) -> tuple[list[str], list[dict[str, Any]]]:
    """Columns and rows (numbers parsed) of a table; a torn last line is ignored."""
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(text.splitlines())
    try:
        columns = next(reader)
    except StopIteration:
        return [], []
    rows = []
    for rec in reader:
        if len(rec) != len(columns):
            continue
        rows.append({c: _parse(c, v) for c, v in zip(columns, rec)})
    return columns, rows


def write_table(path: str | Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a whole table atomically (temporary file, then rename)."""
    p = Path(path)
    tmp = p.with_suffix(p.suffix + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(list(columns))
        for r in rows:
            w.writerow([format_value(r.get(c, math.nan)) for c in columns])
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, p)
