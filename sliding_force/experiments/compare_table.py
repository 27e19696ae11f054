"""The comparison's table: one :class:`ComparisonRow` per controller and case, as CSV and Markdown."""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["ComparisonRow", "CSV_COLUMNS", "write_csv", "read_csv", "write_markdown"]


@dataclass(frozen=True)
class ComparisonRow:
    """Metrics of one controller in one case (one row of ``comparison.csv``).

    Errors and the torque total variation are over the window ``[t_from, end]``
    (``t_from = min(1 s, duration / 2)``); ``time_to_1mm_s`` is the time after
    which the tangential error stays below 1 mm (NaN: never); ``us_per_call``
    the mean wall time of one ``torque`` + ``state_derivative`` evaluation.
    """

    controller: str
    case: str
    jacobian_scale: float
    payload_kg: float
    control: str
    period_s: float
    duration_s: float
    t_from_s: float
    status: str
    simulated_s: float
    tangential_rms_m: float
    tangential_peak_m: float
    force_rms_N: float
    force_peak_N: float
    time_to_1mm_s: float
    torque_tv_per_s: float
    torque_hf_fraction: float
    peak_abs_tau_Nm: float
    min_lambda_N: float
    us_per_call: float
    ik_iterations_per_solve: float
    needs_model: bool
    needs_ik: bool
    wall_time_s: float


CSV_COLUMNS = tuple(f.name for f in dataclasses.fields(ComparisonRow))



def write_csv(rows: Sequence[ComparisonRow], path: str | Path) -> Path:
    """One line per row, columns :data:`CSV_COLUMNS` (NaN written as ``nan``)."""
    from ..io import atomic_write

    def write(fh):
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for row in rows:
            writer.writerow([getattr(row, c) for c in CSV_COLUMNS])

    return atomic_write(path, write)  # whole or not at all: the table is rewritten after every run


#: How a ``comparison.csv`` field's text becomes the value of a :class:`ComparisonRow` field, by the field's type.
_PARSE: dict[str, Callable[[str], object]] = {"bool": lambda text: text == "True", "str": str, "float": float}


def read_csv(path: str | Path) -> list[ComparisonRow]:
    """The rows of a ``comparison.csv`` written by :func:`write_csv`.

    Raises:
        ValueError: When the file's columns are not :data:`CSV_COLUMNS` (a table written by another version:
            the message names the missing and the unexpected columns), a line has another number of fields
            than the header, or a number does not parse.
    """
    parse = {f.name: _PARSE[str(f.type)] for f in dataclasses.fields(ComparisonRow)}
    rows = []
    with Path(path).open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return []
        if sorted(header) != sorted(CSV_COLUMNS):
            missing = [c for c in CSV_COLUMNS if c not in header]
            unexpected = [c for c in header if c not in CSV_COLUMNS]
            raise ValueError(f"{path} is not a comparison.csv of this version: its columns are not "
                             f"ComparisonRow's (missing: {', '.join(missing) or 'none'}; unexpected: "
                             f"{', '.join(unexpected) or 'none'})")
        for fields in reader:
            if len(fields) != len(header):
                raise ValueError(f"{path}, line {reader.line_num}: {len(fields)} fields, the header has "
                                 f"{len(header)}")
            # Any: each value has its field's type, by _PARSE, which a type checker cannot follow.
            values: dict[str, Any] = {key: parse[key](text) for key, text in zip(header, fields)}
            rows.append(ComparisonRow(**values))
    return rows


def _verdict(r: ComparisonRow) -> str:
    from ..analysis.verdict import verdict

    return verdict({"status": r.status, "tangential_rms_m": r.tangential_rms_m, "force_rms_N": r.force_rms_N})


def _fmt(x: float, unit_scale: float = 1.0, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x * unit_scale:.{digits}g}"


def write_markdown(rows: Sequence[ComparisonRow], path: str | Path, *, command: str = "") -> Path:
    """``comparison.md``: the table (rows controller × case) and the chattering comparison."""
    path = Path(path)
    lines = ["# Baselines on the paper's wall task", ""]
    if command:
        lines += [f"Made by `{command}`.", ""]
    if rows:
        r0 = rows[0]
        lines += [f"Each run: {r0.duration_s:g} s simulated, RK4; errors over [{r0.t_from_s:g} s, end]; "
                  "time to 1 mm: after which the tangential error stays below 1 mm; "
                  "torque TV: Σ‖τ_{k+1} − τ_k‖₁ over the 1 ms output samples of the same window, per second; "
                  "µs/call: one torque + state-derivative evaluation, timed inside the run.", ""]
    lines += ["| case | controller | status | tan RMS [mm] | tan peak [mm] | force RMS [N] | force peak [N] "
              "| t to 1 mm [s] | torque TV [N·m/s] | µs/call | IK it/solve | model? | IK? |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        status = (_verdict(r) if r.status == "ok" else f"stopped at {r.simulated_s:.3g} s: {r.status}")
        lines.append(
            f"| {r.case} | {r.controller} | {status} | {_fmt(r.tangential_rms_m, 1e3)} | "
            f"{_fmt(r.tangential_peak_m, 1e3)} | {_fmt(r.force_rms_N)} | {_fmt(r.force_peak_N)} | "
            f"{_fmt(r.time_to_1mm_s)} | {_fmt(r.torque_tv_per_s, digits=4)} | {_fmt(r.us_per_call)} | "
            f"{_fmt(r.ik_iterations_per_solve)} | {'yes' if r.needs_model else 'no'} | "
            f"{'yes' if r.needs_ik else 'no'} |")
    lines += ["", "## Chattering: torque TV per second, first-order sliding mode vs the paper's law", "",
              "Same case, same window; `*`: the run stopped before the end (TV up to the stop).", "",
              "| case | first_order_smc | sliding_pd_task | sliding_pd_joint | smc / sliding_pd_task | smc / sliding_pd_joint |",
              "|---|---|---|---|---|---|"]
    by = {(r.case, r.controller): r for r in rows}

    def tv(r):
        return r.torque_tv_per_s if r is not None else math.nan

    def cell(r):
        text = _fmt(tv(r), digits=4)
        return text + ("*" if r is not None and r.status != "ok" and text != "—" else "")

    for case in dict.fromkeys(r.case for r in rows):
        smc, pd, pdj = (by.get((case, n)) for n in ("first_order_smc", "sliding_pd_task", "sliding_pd_joint"))
        if smc is None or (pd is None and pdj is None):
            continue
        lines.append(f"| {case} | {cell(smc)} | {cell(pd)} | {cell(pdj)} | {_fmt(tv(smc) / tv(pd))} | "
                     f"{_fmt(tv(smc) / tv(pdj))} |")
    lines += ["", "A dash: the run stopped before the window (see its status) or the metric is undefined.", ""]
    from ..io import atomic_write

    return atomic_write(path, lambda fh: fh.write("\n".join(lines)))
