"""The rows of a sweep on disk: ``rows.csv``, one flushed line per finished run.

CSV rather than Parquet: one line per finished run can be appended and flushed
on its own, and a half-written last line (a kill during a write) is detected
and dropped; Parquet files are written whole.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

from ..analysis import metrics as _metrics

__all__ = ["ROWS_FILE", "RowWriter", "read_rows", "format_value"]

ROWS_FILE = "rows.csv"


def format_value(v) -> str:
    """CSV text of a row value: ``repr`` floats (exact), ``true``/``false``, ``""`` for NaN and ``None``."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def read_rows(out_dir: str | Path, parse_parameters=None) -> list[dict]:
    """The finished rows of a sweep folder, in run-index order.

    A last line cut short by a kill is dropped.

    Args:
        out_dir: The sweep folder.
        parse_parameters: ``{column: text} -> {column: value}`` for the parameter
            columns (default: :func:`sliding_force.experiments.sweep_params.parse_parameters`).
    """
    if parse_parameters is None:
        from .sweep_params import parse_parameters
    path = Path(out_dir) / ROWS_FILE
    if not path.is_file():
        return []
    lines = path.read_text().split("\n")
    if lines and lines[-1] != "":
        lines = lines[:-1]  # no final newline: the last line was being written
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        return []
    results = set(_metrics.METRIC_KEYS) | {"cause", "index", "run_id"}
    rows = []
    for fields in reader:
        if len(fields) != len(header):
            continue
        raw = dict(zip(header, fields))
        row = {"index": int(raw["index"]), "run_id": raw["run_id"]}
        row.update(parse_parameters({k: v for k, v in raw.items() if k not in results}))
        for k in _metrics.METRIC_KEYS:
            v = raw.get(k, "")
            row[k] = v if k == "status" else (float(v) if v not in ("", "nan") else math.nan)
        row["cause"] = raw.get("cause", "")
        rows.append(row)
    rows.sort(key=lambda r: r["index"])
    return rows


class RowWriter:
    """Appends rows to ``rows.csv`` with the given columns; refuses a file with other columns."""

    def __init__(self, path: Path, columns: list[str]):
        self.columns = list(columns)
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            with path.open() as fh:
                header = fh.readline().rstrip("\n").split(",")
            if header != self.columns:
                raise ValueError(f"{path} was written by another version of the sweep table; use a new --out folder")
            # Drop a half-written last line so the next row starts on its own line.
            data = path.read_bytes()
            if data and not data.endswith(b"\n"):
                path.write_bytes(data[: data.rfind(b"\n") + 1])
        self.fh = path.open("a", newline="")
        self.writer = csv.writer(self.fh, lineterminator="\n")
        if new:
            self.writer.writerow(self.columns)
            self._flush()

    def write(self, rows: list[dict]) -> None:
        """Append rows, then flush and fsync once (a task's rows land together)."""
        for row in rows:
            self.writer.writerow([format_value(row.get(c, "")) for c in self.columns])
        self._flush()

    def _flush(self):
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self):
        self.fh.close()
