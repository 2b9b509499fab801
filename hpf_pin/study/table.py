"""The results table of a study: ``results.csv``, one row per run, appended and flushed as runs
finish (an interrupted study keeps what it did), and ``results.parquet`` written from it.

Columns: ``run``, ``point``, ``sample``, one per swept or drawn field (its dotted path),
``status`` (ok, diverged or failed), every metric (:data:`~hpf_pin.study.worker.METRICS`),
``diverged`` (the message, or empty), ``error`` (why a run failed), ``warnings``,
``wall_time_s`` (the run on its worker, build included), ``seed`` and ``run_id``.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Iterable, Optional, Sequence

from ..errors import ConfigError
from .worker import METRICS

__all__ = ["ResultsTable", "columns", "read_rows", "check_table"]

_INTS = ("point", "sample", "seed", "steps", "torque_limit_steps")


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


def _whole_rows(text: str) -> str:
    """The part of a CSV text up to the end of its last whole record: its last newline outside quotes (a
    field such as an error message may hold newlines in quotes; a row torn inside one is not whole)."""
    end = pos = 0
    quoted = False
    for piece in text.split("\n"):  # each piece but the last is followed by a newline
        pos += len(piece) + 1
        if piece.count('"') % 2:  # an escaped quote ("") counts twice
            quoted = not quoted
        if not quoted and pos <= len(text):
            end = pos
    return text[:end]


def read_rows(path: Path) -> tuple[list[str], list[dict]]:
    """(header, rows as str dicts) of a results.csv; a torn last row (no newline after it) is left out."""
    text = _whole_rows(path.read_text(encoding="utf-8"))
    if not text:
        return [], []
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader)
    rows = [dict(zip(header, r)) for r in reader if len(r) == len(header)]
    return header, rows


def _check_header(path: Path, header: list[str], want: list[str]) -> None:
    if header != want:
        raise ConfigError(f"--resume: {path} has other columns than this study's (another study ran there, or it "
                          "swept other fields); choose another --out")


def check_table(out: Path, fields: Sequence[str], resume: bool) -> bool:
    """Whether out/results.csv holds a study already; ConfigError if it does without ``resume``, or with other
    columns than a study of ``fields`` writes (callable before an engine starts)."""
    path = Path(out) / "results.csv"
    if not (path.is_file() and path.stat().st_size > 0):
        return False
    if not resume:
        raise ConfigError(f"--out: {path} exists (a study ran there); pass --resume to continue it, "
                          "or choose another --out")
    _check_header(path, read_rows(path)[0], columns(fields))
    return True


class ResultsTable:
    """``results.csv`` in ``out``: opened new, or (``resume``) continued after its whole rows."""

    def __init__(self, out: Path, fields: Sequence[str], resume: bool = False):
        self.path = Path(out) / "results.csv"
        self.columns = columns(fields)
        self.done: set[str] = set()  # run_ids with a row
        if check_table(out, fields, resume):
            _, rows = read_rows(self.path)
            self._truncate_torn()
            self.done = {r["run_id"] for r in rows if r.get("status") in ("ok", "diverged", "failed")}
            self._file = open(self.path, "a", newline="", encoding="utf-8")
        else:
            self._file = open(self.path, "w", newline="", encoding="utf-8")
            csv.writer(self._file).writerow(self.columns)
            self._flush()
        self._writer = csv.writer(self._file)

    def _truncate_torn(self) -> None:
        """Cut a last row the interrupted study did not finish."""
        data = self.path.read_bytes()
        cut = len(_whole_rows(data.decode("utf-8", errors="replace")).encode("utf-8", errors="replace"))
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
        import pyarrow as pa

        from ..runfolder import replacing

        # the fixed columns typed as they are (a column empty in every row would be inferred as null);
        # the fields' types are inferred (numbers, or strings where a field mixes numbers and words)
        types = {c: pa.string() for c in ("run", "status", "diverged", "error", "warnings", "run_id")}
        types.update({c: pa.int64() for c in _INTS})
        types.update({c: pa.float64() for c in METRICS + ["wall_time_s"] if c not in _INTS})
        opts = pacsv.ConvertOptions(column_types=types, strings_can_be_null=False)
        table = pacsv.read_csv(self.path, convert_options=opts)
        out = self.path.with_suffix(".parquet")
        with replacing(out) as tmp:
            pq.write_table(table, tmp)
        return out
