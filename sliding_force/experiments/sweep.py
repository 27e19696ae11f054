"""Batch runs: grids and Monte Carlo samples of recipes.

A :class:`SweepSpec` names a scenario file (``scenario``: a shipped name such
as ``"ur5_table"``, ``"paper_wall"`` for the shipped ``paper``, or a path) whose
:class:`~sliding_force.recipe.Recipe` is the base of every run, and the
parameters its runs change.  A parameter is any recipe key
(``"controller.alpha"``, ``"sim.period"``, ``"estimate.delta"``,
``"scenario.force.mean"``, ...) or one of the short names of
:data:`PARAMETERS` (``"gain_alpha"``, ``"period"``, ``"delta"``, ...).  The
base recipe's tables stay as they are unless the spec names them: a sweep with
an empty grid runs exactly ``sliding-force run --scenario FILE``.

:meth:`SweepSpec.runs` expands the spec to full parameter dicts (every short
name, resolved from the run's recipe, plus the recipe keys the spec names);
:func:`recipe_for` turns one back into its recipe, and :func:`run_one` into one
row: the parameters, the seed, every metric of ``metrics.json``, the
``status`` and, for a failure, the ``cause``.

:func:`run_sweep` runs the pending runs on local processes (all cores by
default) or on a Dask cluster (``scheduler="tcp://host:port"``) and appends the
rows to ``rows.csv`` (:mod:`sliding_force.experiments.sweep_store`) the moment
their task finishes.  Runs that share a scenario and simulation settings go in
tasks of several runs, each task one call of the compiled engine's batch
(:func:`run_batch`, :func:`sliding_force._core.run_simulators`, on threads).  A restart with the same
spec and output folder skips the runs already there, so a killed sweep loses
at most the tasks in flight.

The rows do not depend on the executor: a run's outcome is a function of its
parameters only (seeded uncertainty, deterministic simulation, and a batch
whose arithmetic does not depend on which runs share it), and the table is
ordered by the run index of the spec.
"""

from __future__ import annotations

import functools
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
from .sweep_params import PARAMETERS, _recipe_key, _resolve, base_recipe, parse_parameters, recipe_for
from .sweep_store import ROWS_FILE, RowWriter, read_rows

__all__ = [
    "run_batch",
    "PARAMETERS",
    "SweepSpec",
    "load_spec",
    "recipe_for",
    "base_recipe",
    "run_one",
    "run_sweep",
    "read_rows",
    "parse_parameters",
    "outcome",
    "ROWS_FILE",
    "RUNS_DIR",
]

#: Folder of a sweep's saved runs (``run_sweep(..., save_runs=True)``): ``DIR/runs/RUN_ID/``.
RUNS_DIR = "runs"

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
        base: Parameters shared by every run (``scenario`` picks the base recipe,
            default ``"paper_wall"``).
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
            for k in keys:
                if k != "scenario":
                    try:
                        _recipe_key(k)
                    except ValueError as exc:
                        raise ValueError(f"{exc} (in [{where}])") from None
        for k, dist in self.random.items():
            if not isinstance(dist, (list, tuple)) or not dist or dist[0] not in ("uniform", "loguniform", "choice"):
                raise ValueError(f"random parameter {k!r}: give ['uniform', lo, hi], ['loguniform', lo, hi] "
                                 f"or ['choice', [values]]; got {dist!r}")
        if self.random and self.samples < 1:
            raise ValueError("a sweep with [random] parameters needs samples >= 1")

    def extra_keys(self) -> list[str]:
        """The recipe keys the spec names that are not short parameters (extra columns of the rows)."""
        keys = []
        for k in (*self.base, *self.grid, *self.random):
            if k not in PARAMETERS and not k.startswith("gain_") and k not in keys:
                keys.append(k)
        return keys

    def columns(self) -> list[str]:
        """The columns of this sweep's ``rows.csv``."""
        return _META + list(PARAMETERS) + self.extra_keys() + _RESULT

    def runs(self) -> list[dict]:
        """The runs, in order: each the full parameter dict of its recipe.

        Raises:
            ValueError: For a value the recipe refuses (the message names the key).
        """
        grid_points = [dict(zip(self.grid, values)) for values in itertools.product(*self.grid.values())] or [{}]
        draws = self._draws() if self.random else [{}]
        extra = self.extra_keys()
        out = []
        for point in grid_points:
            for draw in draws:
                given = {"scenario": "paper_wall", **self.base, **point, **draw}
                recipe = recipe_for(given)
                params = _resolve(recipe, str(given["scenario"]), extra)
                params.update({k: v for k, v in given.items() if k.startswith("gain_") and k not in PARAMETERS})
                out.append(params)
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


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec from TOML.

    Format::

        name = "paper_uncertainty"
        samples = 0          # Monte Carlo draws (with [random])
        seed = 0
        [base]
        scenario = "paper_wall"            # the base recipe: a scenario file or a shipped name
        uncertainty = "per_link"
        control = "sampled"
        "controller.Kd_inertia_rate" = 50  # any recipe key, quoted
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
    base = dict(data.get("base", {}))
    if "scenario" in base and isinstance(base["scenario"], str) and base["scenario"].endswith(".toml"):
        p = Path(base["scenario"])
        if not p.is_absolute() and not p.is_file() and (path.parent / p).is_file():
            base["scenario"] = str((path.parent / p).resolve())
    return SweepSpec(name=data.get("name", path.stem), base=base, grid=grid,
                     random={k: tuple(v) for k, v in data.get("random", {}).items()},
                     samples=int(data.get("samples", 0)), seed=int(data.get("seed", 0)))


# -- one run -----------------------------------------------------------------------------


def _row(params: dict, result=None, error: Exception | None = None, wall: float = 0.0, metrics_from: float = 1.0) -> dict:
    row = {"run_id": run_id(params), **params}
    if error is None:
        row.update(_metrics.summary(result, t_from=metrics_from))
        row["cause"] = "" if result.ok else result.status
    else:
        row.update({k: math.nan for k in _metrics.METRIC_KEYS})
        row["status"] = "error"
        row["cause"] = f"{type(error).__name__}: {error}"
        row["wall_time_s"] = wall
    return row


def _save(result, save_dir, params) -> None:
    if save_dir is not None:
        from ..io import save_run

        save_run(result, Path(save_dir) / run_id(params), figures=False)


def run_one(params: Mapping[str, Any], save_dir: str | Path | None = None, *, metrics_from: float = 1.0) -> dict:
    """Run one parameter set with the plain simulator; return its row (never raises for a failing run).

    Args:
        params: The run's parameters (a spec's run, a row, or a few short names over ``paper_wall``).
        save_dir: Also save the run (:func:`sliding_force.io.save_run`) to ``save_dir/RUN_ID``.
        metrics_from: Start of the metrics' window [s] (:func:`sliding_force.analysis.metrics.summary`).
    """
    params = dict(params)
    t0 = time.perf_counter()
    try:
        recipe = recipe_for(params)
        if set(params) - {"scenario"} != set(PARAMETERS) - {"scenario"}:  # a few names given: resolve the rest
            params = {**_resolve(recipe, str(params.get("scenario", "paper_wall")), []),
                      **{k: v for k, v in params.items() if k not in PARAMETERS}}
        result = recipe.run()
        _save(result, save_dir, params)
        return _row(params, result, metrics_from=metrics_from)
    except Exception as exc:  # a run that raises is a row with its cause; the sweep goes on
        params.setdefault("scenario", "paper_wall")
        return _row(params, error=exc, wall=time.perf_counter() - t0)


def _batch_key(params: dict):
    """Runs with equal keys share one call of the engine's batch (:func:`sliding_force._core.run_simulators`).

    They need the same scenario and simulation settings; controllers, gains
    and estimates may differ (each run brings its own).
    """
    shared = ("scenario", "control", "period", "dt", "duration", "integrator")
    extra = sorted((k, repr(v)) for k, v in params.items() if "." in k and not k.startswith(("estimate.", "controller.")))
    return tuple(params.get(k) for k in shared) + tuple(extra)


def run_batch(param_list: list[Mapping[str, Any]], save_dir: str | Path | None = None, *,
              threads: int = 1, metrics_from: float = 1.0) -> list[dict]:
    """Rows of several runs that share a :func:`_batch_key`, in one call of the compiled engine.

    The runs go to :func:`sliding_force._core.run_simulators` (``threads``
    threads, the GIL released); a run's row does not depend on which runs share
    its batch.  Falls back to :func:`run_one` when the runs cannot be built
    together (or use a scipy integrator).  ``metrics_from`` [s] starts the
    metrics' window (as in :func:`run_one`).
    """
    import dataclasses

    from .. import _core
    from ..sim.simulator import Simulator

    params = [dict(p) for p in param_list]
    keys = {_batch_key(p) for p in params}
    if len(params) == 1 or len(keys) != 1:
        return [run_one(p, save_dir, metrics_from=metrics_from) for p in params]
    t0 = time.perf_counter()
    try:
        recipes = [recipe_for(p) for p in params]
        if recipes[0].sim.integrator not in ("rk4", "midpoint"):
            return [run_one(p, save_dir, metrics_from=metrics_from) for p in params]
        scenario = recipes[0].build_scenario()
        builts = [r.build(scenario) for r in recipes]
        sims = [Simulator(scenario.robot, scenario.surface, b.controller, scenario.reference, **b.simulator_options)
                for b in builts]
    except Exception:
        return [run_one(p, save_dir, metrics_from=metrics_from) for p in params]
    try:
        results = _core.run_simulators(sims, [scenario.q0] * len(sims), [scenario.v0] * len(sims),
                                       builts[0].duration, threads=threads)
    except Exception as exc:
        return [_row(p, error=exc, wall=(time.perf_counter() - t0) / len(params)) for p in params]
    results = [dataclasses.replace(r, recipe=rec) for r, rec in zip(results, recipes)]
    for p, r in zip(params, results):
        _save(r, save_dir, p)
    return [_row(p, r, metrics_from=metrics_from) for p, r in zip(params, results)]


def outcome(row: Mapping[str, Any], *, position_bound: float = 1e-4, force_bound: float = 1.0) -> str:
    """``"converged"``, ``"chatters"`` (finished, errors above the bounds) or ``"diverged"``."""
    if row.get("status") != "ok":
        return "diverged"
    try:
        e, f = float(row["tangential_rms_m"]), float(row["force_rms_N"])
    except (TypeError, ValueError):
        return "diverged"
    return "converged" if (e < position_bound and f < force_bound) else "chatters"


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
    save_runs: bool = False,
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
        batch_size: Runs simulated together in one task (runs with one
            scenario and simulation settings; :func:`run_batch`); default: enough
            tasks for four per worker, at most 64 runs each.
        save_runs: Also save every run (recipe, trajectory, metrics; no figures)
            to ``out_dir/runs/RUN_ID/`` (:func:`sliding_force.io.save_run`).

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
    writer = RowWriter(out / ROWS_FILE, spec.columns())
    bar = None
    if progress and pending:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(runs), initial=len(done),
                   unit="run", desc=spec.name, file=sys.stderr)
    failures = 0
    try:
        for task_rows in _execute(pending, workers=workers, scheduler=scheduler, batch_size=batch_size,
                                  save_dir=out / RUNS_DIR if save_runs else None):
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


def _indexed_batch(items, save_dir=None):
    rows = run_batch([p for _, p in items], save_dir)
    return [(index, row) for (index, _), row in zip(items, rows)]


def _chunks(pending: list, workers: int, batch_size: int | None) -> list[list]:
    """Pending runs grouped by batch key, in spec order, cut into chunks."""
    groups: dict = {}
    for item in pending:
        key = _batch_key(item[1])  # the spec's runs are full, coerced parameter dicts
        groups.setdefault(("single", item[0]) if key is None else key, []).append(item)
    size = batch_size or max(1, min(64, math.ceil(len(pending) / (4 * max(1, workers)))))
    return [items[i : i + size] for items in groups.values() for i in range(0, len(items), size)]


def _execute(pending: list, *, workers: int | None, scheduler: str | None, batch_size: int | None = None,
             save_dir: Path | None = None) -> Iterable:
    if not pending:
        return
    workers = workers or os.cpu_count() or 1
    chunks = _chunks(pending, workers, batch_size)
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(functools.partial(_indexed_batch, save_dir=save_dir), chunks, pure=False)
            for fut in as_completed(futures):
                yield fut.result()
        return
    if workers == 1:
        for chunk in chunks:
            yield _indexed_batch(chunk, save_dir)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_indexed_batch, chunk, save_dir) for chunk in chunks]
        for fut in as_completed(futures):
            yield fut.result()
