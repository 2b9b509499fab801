"""The results table of a study: ``results.csv``, one row per run, appended and flushed as runs
finish (an interrupted study keeps what it did), and ``results.parquet`` written from it.

Columns: ``run``, ``point``, ``sample``, one per swept or drawn field (its dotted path),
``status`` (ok, diverged or failed), every metric (:data:`~hpf_pin.study.worker.METRICS`),
``diverged`` (the message, or empty), ``error`` (why a run failed), ``warnings``,
``wall_time_s`` (the run on its worker, build included), ``seed`` and ``run_id``.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Iterable, Optional, Sequence

from ..errors import ConfigError
from .worker import METRICS

__all__ = ["ResultsTable", "columns", "read_rows", "check_resumable"]


def columns(fields: Sequence[str]) -> list[str]:
    """The table's columns for a study sweeping ``fields``."""
    head = ["run", "point", "sample"]
    clash = [f for f in fields if f in head or f in METRICS]
    if clash:
        raise ConfigError(f"--set/--sample: {clash[0]}: a field may not be named like a column of the table")
    return head + list(fields) + ["status"] + METRICS + ["diverged", "error", "warnings", "wall_time_s", "seed",
                                                         "run_id"]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    if isinstance(v, (list, tuple, dict)):
        import json

        return json.dumps(v)
    return str(v)


def read_rows(path: Path) -> tuple[list[str], list[dict]]:
    """(header, rows as str dicts) of a results.csv; a torn last line (no newline) is left out."""
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    lines = text.splitlines(keepends=True)
    if not lines:
        return [], []
    reader = csv.reader(lines)
    header = next(reader)
    rows = [dict(zip(header, r)) for r in reader if len(r) == len(header)]
    return header, rows


def _check_header(path: Path, header: list[str], want: list[str]) -> None:
    if header != want:
        raise ConfigError(f"--resume: {path} has other columns than this study's (another study ran there, or it "
                          "swept other fields); choose another --out")


def check_resumable(out: Path, fields: Sequence[str]) -> None:
    """ConfigError now (before an engine starts) if out/results.csv exists with other columns than a study of
    ``fields`` writes."""
    path = Path(out) / "results.csv"
    if path.is_file() and path.stat().st_size > 0:
        _check_header(path, read_rows(path)[0], columns(fields))


class ResultsTable:
    """``results.csv`` in ``out``: opened new, or (``resume``) continued after its whole rows."""

    def __init__(self, out: Path, fields: Sequence[str], resume: bool = False):
        self.path = Path(out) / "results.csv"
        self.columns = columns(fields)
        self.done: set[str] = set()  # run_ids with a row
        self.rows: list[dict] = []  # every row, old ones as strings
        exists = self.path.is_file() and self.path.stat().st_size > 0
        if exists and not resume:
            raise ConfigError(f"--out: {self.path} exists (a study ran there); pass --resume to continue it, "
                              "or choose another --out")
        if exists:
            header, rows = read_rows(self.path)
            _check_header(self.path, header, self.columns)
            self._truncate_torn()
            self.rows = rows
            self.done = {r["run_id"] for r in rows if r.get("status") in ("ok", "diverged", "failed")}
            self._file = open(self.path, "a", newline="", encoding="utf-8")
        else:
            self._file = open(self.path, "w", newline="", encoding="utf-8")
            csv.writer(self._file).writerow(self.columns)
            self._flush()
        self._writer = csv.writer(self._file)

    def _truncate_torn(self) -> None:
        """Cut a last line the interrupted study did not finish."""
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):
            with open(self.path, "r+b") as f:
                f.truncate(cut)

    def _flush(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        """Write one whole row and flush it to disk."""
        self._writer.writerow([_cell(row.get(c)) for c in self.columns])
        self._flush()
        self.rows.append(row)
        self.done.add(row["run_id"])

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> "ResultsTable":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def write_parquet(self, fields: Iterable[str] = ()) -> Optional[Path]:
        """results.parquet from results.csv (pyarrow infers each column's type); None without pyarrow."""
        try:
            import pyarrow.csv as pacsv
            import pyarrow.parquet as pq
        except ImportError:
            return None
        from ..runfolder import replacing

        strings = {c: __import__("pyarrow").string() for c in ("run", "status", "diverged", "error", "warnings",
                                                                 "run_id")}
        opts = pacsv.ConvertOptions(column_types=strings, strings_can_be_null=False)
        table = pacsv.read_csv(self.path, convert_options=opts)
        out = self.path.with_suffix(".parquet")
        with replacing(out) as tmp:
            pq.write_table(table, tmp)
        return out
