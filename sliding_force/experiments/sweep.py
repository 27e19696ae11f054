"""Batch runs: grids and Monte Carlo samples over uncertainty, gains, sampling and switching.

A :class:`SweepSpec` expands to a list of runs, each a flat ``dict`` of
parameters (:data:`PARAMETERS` gives the names and defaults).  :func:`run_one`
turns one such dict into one row: the parameters, the seed, every metric of
``metrics.json``, the ``status`` and, for a failure, the ``cause``.

:func:`run_sweep` runs the pending runs on local processes (all cores by
default) or on a Dask cluster (``scheduler="tcp://host:port"``) and appends the
rows to ``rows.csv`` the moment their task finishes.  Sampled runs with one
plant step per period go in tasks of several runs simulated in lockstep
(:func:`run_batch`, :mod:`sliding_force.sim.batch`); others one by one.  A restart
with the same spec and output folder skips the runs already there, so a killed
sweep loses at most the tasks in flight.  CSV rather than Parquet: one line per finished run can be
appended and flushed on its own, and a half-written last line (a kill during
a write) is detected and dropped; Parquet files are written whole.

The rows do not depend on the executor: a run's outcome is a function of its
parameters only (seeded uncertainty, deterministic simulation, and a batch
whose arithmetic does not depend on which runs share it), and the table is
ordered by the run index of the spec.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import metrics as _metrics

__all__ = [
    "run_batch",
    "PARAMETERS",
    "SweepSpec",
    "load_spec",
    "run_one",
    "run_sweep",
    "read_rows",
    "outcome",
    "build_run",
    "ROWS_FILE",
]

ROWS_FILE = "rows.csv"

#: Every parameter a run has, with its default.  ``gain_<name>`` entries are
#: passed to :class:`~sliding_force.controllers.CartesianSlidingPD` as ``<name>``.
PARAMETERS: dict[str, Any] = {
    "scenario": "paper_wall",  # or a shipped scenario file's name, or a path to one
    "uncertainty": "scale",  # one of sliding_force.model.uncertainty.MODELS
    "scale": 1.25,
    "delta": 0.0,
    "seed": 0,
    "estimate_urdf": "",
    "control": "sampled",
    "period": 1e-3,
    "dt": 0.0,  # 0: the period (sampled; one RK4 step per sample) or 1e-4 s (continuous)
    "duration": 5.0,
    "integrator": "rk4",  # the plant's: "rk4" or "midpoint" (two evaluations per step instead of four)
    "switching": "tanh",
    "reading": "joint",
    "tangent_projection": True,
    "gain_alpha": 20.0,
    "gain_Kd": 150.0,
    "gain_eta": 10.0,
    "gain_gamma_p": 5.0,
    "gain_gamma_F": 4.0,
    "gain_beta": 2.0,
    "gain_kappa_p": 10.0,
    "gain_kappa_f": 10.0,
    "gain_mu": 1.0,
    "gain_eps_p": 1e-3,
    "gain_eps_f": 1e-3,
}

_META = ["index", "run_id"]
_RESULT = list(_metrics.METRIC_KEYS) + ["cause"]
COLUMNS = _META + list(PARAMETERS) + _RESULT


def _canonical(params: Mapping[str, Any]) -> str:
    return json.dumps({k: params[k] for k in sorted(params)}, sort_keys=True, default=float)


def run_id(params: Mapping[str, Any]) -> str:
    """A stable 12-hex-digit id of a run's parameters."""
    return hashlib.sha256(_canonical(params).encode()).hexdigest()[:12]


@dataclass(frozen=True)
class SweepSpec:
    """A grid, or a Monte Carlo sample, of runs.

    Args:
        name: Label of the sweep.
        base: Parameters shared by every run (keys of :data:`PARAMETERS`).
        grid: ``{parameter: [values]}``; the runs are the Cartesian product, in
            the order the keys are given (the last key varies fastest).
        random: ``{parameter: ("uniform", lo, hi) | ("loguniform", lo, hi) |
            ("choice", [values])}``, drawn ``samples`` times with ``seed``; each
            drawn run also gets its own ``seed`` (for the uncertainty model).
        samples: Number of Monte Carlo draws (with ``random``); each is combined
            with every grid point.
        seed: Seed of the Monte Carlo draws.

    Raises:
        ValueError: For an unknown parameter or distribution.
    """

    name: str = "sweep"
    base: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, list] = field(default_factory=dict)
    random: Mapping[str, tuple] = field(default_factory=dict)
    samples: int = 0
    seed: int = 0

    def __post_init__(self):
        for where, keys in (("base", self.base), ("grid", self.grid), ("random", self.random)):
            unknown = [k for k in keys if k not in PARAMETERS]
            if unknown:
                raise ValueError(
                    f"unknown sweep parameter {unknown[0]!r} in [{where}]; parameters are: {', '.join(PARAMETERS)}"
                )
        for k, dist in self.random.items():
            if not isinstance(dist, (list, tuple)) or not dist or dist[0] not in ("uniform", "loguniform", "choice"):
                raise ValueError(f"random parameter {k!r}: give ['uniform', lo, hi], ['loguniform', lo, hi] "
                                 f"or ['choice', [values]]; got {dist!r}")
        if self.random and self.samples < 1:
            raise ValueError("a sweep with [random] parameters needs samples >= 1")

    def runs(self) -> list[dict]:
        """The runs, in order: each a full parameter dict."""
        grid_points = [dict(zip(self.grid, values)) for values in itertools.product(*self.grid.values())] or [{}]
        draws = self._draws() if self.random else [{}]
        out = []
        for point in grid_points:
            for draw in draws:
                params = dict(PARAMETERS)
                params.update(self.base)
                params.update(point)
                params.update(draw)
                out.append(_coerce(params))
        return out

    def _draws(self) -> list[dict]:
        rng = np.random.default_rng(self.seed)
        child_seeds = np.random.SeedSequence(self.seed).generate_state(self.samples)
        draws = []
        for i in range(self.samples):
            d = {"seed": int(child_seeds[i])}
            for k, dist in self.random.items():
                kind = dist[0]
                if kind == "uniform":
                    d[k] = float(rng.uniform(dist[1], dist[2]))
                elif kind == "loguniform":
                    d[k] = float(np.exp(rng.uniform(np.log(dist[1]), np.log(dist[2]))))
                else:
                    d[k] = dist[1][int(rng.integers(len(dist[1])))]
            draws.append(d)
        return draws


def _coerce(params: dict) -> dict:
    """Parameters with the types of their defaults (TOML and CSV give strings and ints)."""
    out = {}
    for k, v in params.items():
        default = PARAMETERS[k]
        if isinstance(default, bool):
            out[k] = v if isinstance(v, bool) else str(v).lower() in ("true", "1", "yes")
        elif isinstance(default, int):
            out[k] = int(v)
        elif isinstance(default, float):
            out[k] = float(v)
        else:
            out[k] = str(v)
    return out


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec from TOML.

    Format::

        name = "paper_uncertainty"
        samples = 0          # Monte Carlo draws (with [random])
        seed = 0
        [base]
        uncertainty = "per_link"
        control = "sampled"
        [grid]
        delta = [0.0, 0.1, 0.25]
        seed = {range = 50}  # 0..49; any grid entry may be {range = N} or {linspace = [a, b, n]}
        [random]
        gain_beta = ["uniform", 0.5, 4.0]

    Raises:
        FileNotFoundError: If the file does not exist.
        ValueError: For a malformed spec (the message names the entry).
    """
    from ..io import read_toml

    path = Path(path)
    data = read_toml(path, "sweep spec")
    known = {"name", "base", "grid", "random", "samples", "seed"}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"{path}: unknown top-level key {sorted(unknown)[0]!r}; keys are {', '.join(sorted(known))}")
    grid = {}
    for k, v in data.get("grid", {}).items():
        if isinstance(v, dict) and "range" in v:
            grid[k] = list(range(int(v["range"])))
        elif isinstance(v, dict) and "linspace" in v:
            a, b, n = v["linspace"]
            grid[k] = [float(x) for x in np.linspace(a, b, int(n))]
        elif isinstance(v, list):
            grid[k] = v
        else:
            raise ValueError(f"{path}: grid entry {k!r} must be a list, {{range = N}} or {{linspace = [a, b, n]}}")
    return SweepSpec(name=data.get("name", path.stem), base=data.get("base", {}), grid=grid,
                     random={k: tuple(v) for k, v in data.get("random", {}).items()},
                     samples=int(data.get("samples", 0)), seed=int(data.get("seed", 0)))


# -- one run -----------------------------------------------------------------------------


def _scenario(name: str):
    """``"paper_wall"``, a shipped scenario file's name (``"ur5_table"``) or a TOML path."""
    from ..task import scenario as scenarios
    from ..task.scenario_file import load_scenario_file

    if name == "paper_wall":
        return scenarios.paper_wall()
    return load_scenario_file(name).scenario


def build_run(params: Mapping[str, Any], scenario=None):
    """``(scenario, controller, simulator options)`` for one run's parameters.

    ``scenario`` reuses an already built scenario (the runs of a batch share one).
    """
    from ..controllers import CartesianSlidingPD
    from ..model.uncertainty import make_estimate

    p = _coerce(dict(PARAMETERS, **params))
    scenario = _scenario(p["scenario"]) if scenario is None else scenario
    estimate = make_estimate(scenario.robot, p["uncertainty"], scale=p["scale"], delta=p["delta"], seed=p["seed"],
                             path=p["estimate_urdf"] or None)
    gains = {k[5:]: v for k, v in p.items() if k.startswith("gain_")}
    controller = CartesianSlidingPD(estimate, scenario.surface, scenario.reference, switching=p["switching"],
                                    reading=p["reading"], tangent_projection=p["tangent_projection"], **gains)
    dt = p["dt"] if p["dt"] > 0 else (p["period"] if p["control"] == "sampled" else 1e-4)
    options = {"control": p["control"], "period": p["period"], "dt": dt, "duration": p["duration"],
               "integrator": p["integrator"]}
    return scenario, controller, options


def _row(params: dict, result=None, error: Exception | None = None, wall: float = 0.0) -> dict:
    row = {"run_id": run_id(params), **params}
    if error is None:
        row.update(_metrics.summary(result))
        row["cause"] = "" if result.ok else result.status
    else:
        row.update({k: math.nan for k in _metrics.METRIC_KEYS})
        row["status"] = "error"
        row["cause"] = f"{type(error).__name__}: {error}"
        row["wall_time_s"] = wall
    return row


def run_one(params: Mapping[str, Any]) -> dict:
    """Run one parameter set with the plain simulator; return its row (never raises for a failing run)."""
    from ..sim.simulator import simulate

    params = _coerce(dict(PARAMETERS, **params))
    t0 = time.perf_counter()
    try:
        scenario, controller, options = build_run(params)
        return _row(params, simulate(scenario, controller, on_failure="return", **options))
    except Exception as exc:  # a run that raises is a row with its cause; the sweep goes on
        return _row(params, error=exc, wall=time.perf_counter() - t0)


def _batch_key(params: dict):
    """Runs with equal keys may share a batch (:func:`sliding_force.sim.batch.simulate_batch`); ``None``: never."""
    dt = params["dt"] if params["dt"] > 0 else params["period"]
    if params["control"] != "sampled" or abs(dt - params["period"]) > 1e-15:
        return None
    return tuple(params[k] for k in ("scenario", "period", "duration", "integrator", "switching", "reading",
                                     "tangent_projection"))


def run_batch(param_list: list[Mapping[str, Any]]) -> list[dict]:
    """Rows of several runs that share a :func:`_batch_key`, simulated in lockstep.

    Falls back to :func:`run_one` for runs that cannot be batched. A run's row
    does not depend on which runs share its batch.
    """
    from ..sim.batch import batchable, simulate_batch

    params = [_coerce(dict(PARAMETERS, **p)) for p in param_list]
    keys = {_batch_key(p) for p in params}
    if len(keys) != 1 or None in keys:
        return [run_one(p) for p in params]
    t0 = time.perf_counter()
    try:
        scenario = _scenario(params[0]["scenario"])
        controllers = [build_run(p, scenario)[1] for p in params]
    except Exception:
        return [run_one(p) for p in params]
    if not batchable(scenario, controllers):
        return [run_one(p) for p in params]
    try:
        p0 = params[0]
        results = simulate_batch(scenario, controllers, period=p0["period"], duration=p0["duration"],
                                 integrator=p0["integrator"])
    except Exception as exc:
        return [_row(p, error=exc, wall=(time.perf_counter() - t0) / len(params)) for p in params]
    return [_row(p, r) for p, r in zip(params, results)]


def outcome(row: Mapping[str, Any], *, position_bound: float = 1e-4, force_bound: float = 1.0) -> str:
    """``"converged"``, ``"chatters"`` (finished, errors above the bounds) or ``"diverged"``."""
    if row.get("status") != "ok":
        return "diverged"
    try:
        e, f = float(row["tangential_rms_m"]), float(row["force_rms_N"])
    except (TypeError, ValueError):
        return "diverged"
    return "converged" if (e < position_bound and f < force_bound) else "chatters"


# -- storage -----------------------------------------------------------------------------


def _format(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def read_rows(out_dir: str | Path) -> list[dict]:
    """The finished rows of a sweep folder, in run-index order.

    A last line cut short by a kill is dropped.
    """
    path = Path(out_dir) / ROWS_FILE
    if not path.is_file():
        return []
    text = path.read_text()
    lines = text.split("\n")
    if lines and lines[-1] != "":
        lines = lines[:-1]  # no final newline: the last line was being written
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        return []
    rows = []
    for fields in reader:
        if len(fields) != len(header):
            continue
        rows.append(_parse_row(dict(zip(header, fields))))
    rows.sort(key=lambda r: r["index"])
    return rows


def _parse_row(raw: dict) -> dict:
    row = {"index": int(raw["index"]), "run_id": raw["run_id"]}
    row.update(_coerce({k: raw[k] for k in PARAMETERS if k in raw}))
    for k in _metrics.METRIC_KEYS:
        v = raw.get(k, "")
        if k == "status":
            row[k] = v
        else:
            row[k] = float(v) if v not in ("", "nan") else math.nan
    row["cause"] = raw.get("cause", "")
    return row


class _RowWriter:
    def __init__(self, path: Path):
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            with path.open() as fh:
                header = fh.readline().rstrip("\n").split(",")
            if header != COLUMNS:
                raise ValueError(f"{path} was written by another version of the sweep table; use a new --out folder")
            # Drop a half-written last line so the next row starts on its own line.
            data = path.read_bytes()
            if data and not data.endswith(b"\n"):
                path.write_bytes(data[: data.rfind(b"\n") + 1])
        self.fh = path.open("a", newline="")
        self.writer = csv.writer(self.fh, lineterminator="\n")
        if new:
            self.writer.writerow(COLUMNS)
            self._flush()

    def write(self, rows: list[dict]) -> None:
        """Append rows, then flush and fsync once (a task's rows land together)."""
        for row in rows:
            self.writer.writerow([_format(row.get(c, "")) for c in COLUMNS])
        self._flush()

    def _flush(self):
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self):
        self.fh.close()


# -- execution ---------------------------------------------------------------------------


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    max_runs: int | None = None,
    batch_size: int | None = None,
) -> list[dict]:
    """Run every pending run of ``spec``; return all rows of ``out_dir``, in run order.

    Args:
        spec: The sweep.
        out_dir: Output folder (``spec.json`` and ``rows.csv`` are written there).
        workers: Local worker processes (default: all cores); ``1`` runs in this process.
        scheduler: Address of a Dask scheduler (``"tcp://127.0.0.1:8786"``); the
            runs then go to that cluster.
        progress: Show a progress bar (runs done, failures, time left).
        max_runs: Run at most this many pending runs, then return (for tests
            and staged sweeps).
        batch_size: Runs simulated together in one task (sampled runs with one
            plant step per period; :mod:`sliding_force.sim.batch`); default: enough
            tasks for four per worker, at most 64 runs each.

    Raises:
        ValueError: If ``out_dir`` holds a different sweep.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = spec.runs()
    ids = [run_id(p) for p in runs]
    if len(set(ids)) != len(ids):
        raise ValueError("the spec gives the same run twice (identical parameters); remove the duplicate")
    spec_file = out / "spec.json"
    spec_json = json.dumps({"name": spec.name, "run_ids": ids}, indent=1)
    if spec_file.exists() and json.loads(spec_file.read_text())["run_ids"] != ids:
        raise ValueError(f"{out} holds rows of a different sweep; use another --out folder or the same spec")
    spec_file.write_text(spec_json)

    done = {r["run_id"] for r in read_rows(out)}
    pending = [(i, p) for i, p in enumerate(runs) if ids[i] not in done]
    if max_runs is not None:
        pending = pending[:max_runs]
    writer = _RowWriter(out / ROWS_FILE)
    bar = None
    if progress and pending:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(runs), initial=len(done),
                   unit="run", desc=spec.name, file=sys.stderr)
    failures = 0
    try:
        for task_rows in _execute(pending, workers=workers, scheduler=scheduler, batch_size=batch_size):
            for index, row in task_rows:
                row["index"] = index
            rows = [row for _, row in task_rows]
            writer.write(rows)
            failures += sum(outcome(row) != "converged" for row in rows)
            if bar is not None:
                bar.update(len(rows))
                bar.set_postfix(not_converged=failures, refresh=False)
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    return read_rows(out)


def _indexed_batch(items):
    rows = run_batch([p for _, p in items])
    return [(index, row) for (index, _), row in zip(items, rows)]


def _chunks(pending: list, workers: int, batch_size: int | None) -> list[list]:
    """Pending runs grouped by batch key, in spec order, cut into chunks."""
    groups: dict = {}
    for item in pending:
        key = _batch_key(item[1])  # the spec's runs are full, coerced parameter dicts
        groups.setdefault(("single", item[0]) if key is None else key, []).append(item)
    size = batch_size or max(1, min(64, math.ceil(len(pending) / (4 * max(1, workers)))))
    return [items[i : i + size] for items in groups.values() for i in range(0, len(items), size)]


def _execute(pending: list, *, workers: int | None, scheduler: str | None, batch_size: int | None = None) -> Iterable:
    if not pending:
        return
    workers = workers or os.cpu_count() or 1
    chunks = _chunks(pending, workers, batch_size)
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(_indexed_batch, chunks, pure=False)
            for fut in as_completed(futures):
                yield fut.result()
        return
    if workers == 1:
        for chunk in chunks:
            yield _indexed_batch(chunk)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_indexed_batch, chunk) for chunk in chunks]
        for fut in as_completed(futures):
            yield fut.result()
