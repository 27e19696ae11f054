"""Saving and loading runs.

A run folder holds:

* ``recipe.toml``: the :class:`~sliding_force.recipe.Recipe` that ran, every
  default filled in (``sliding-force run --scenario DIR/recipe.toml`` reruns it);
* ``trajectory.csv``: the time series at full precision, one column per
  signal, with their units in ``trajectory.units.json``;
* ``result.npz`` and ``result.json``: every array and field of the
  :class:`~sliding_force.sim.result.SimulationResult`, so that
  :func:`load_run` restores it exactly;
* ``metrics.json``: :func:`sliding_force.analysis.metrics.summary` and the settings;
* the figures, unless switched off.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .analysis import metrics as _metrics
from .sim.result import SimulationResult

__all__ = ["save_run", "load_run", "load_trajectory", "to_jsonable", "read_toml", "write_toml", "RESULT_ARRAYS"]

#: The array fields of a SimulationResult, as stored in ``result.npz``.
RESULT_ARRAYS = ("t", "q", "v", "X", "Xdot", "X_d", "Xdot_d", "lam", "lam_d", "tau", "phi", "z", "normal")


def read_toml(path: str | Path, what: str, error: type[Exception] = ValueError) -> dict:
    """Parse the TOML file ``path`` (a ``what``: "scenario file", "sweep spec", ...).

    Raises:
        FileNotFoundError: If there is no such file.
        error: If it is not valid TOML (the message names the file and the fault).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not valid TOML: {exc}") from exc


def to_jsonable(obj):
    """Plain-JSON version of ``obj`` (NaN and inf become ``null``)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_toml(data: dict, path: str | Path | None = None) -> str:
    """TOML text of ``data`` (top-level scalars, then one table per dict); written to ``path`` when given.

    Floats are written with ``repr`` (they read back exactly); ``None`` values are left out.

    Raises:
        ValueError: For a value TOML cannot hold.
    """
    lines = [f"{k} = {_toml_value(v, k)}" for k, v in data.items() if not isinstance(v, dict) and v is not None]
    for key, table in data.items():
        if isinstance(table, dict):
            lines += ["", f"[{key}]"]
            lines += [f"{k} = {_toml_value(v, f'{key}.{k}')}" for k, v in table.items() if v is not None]
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


def _toml_value(v, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "nan" if math.isnan(f) else ("inf" if f == math.inf else "-inf" if f == -math.inf else repr(f))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x, key) for x in (v.tolist() if isinstance(v, np.ndarray) else v)) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x, key)}" for k, x in v.items()) + "}"
    raise ValueError(f"{key}: TOML cannot hold {type(v).__name__} {v!r}")


def save_run(result: SimulationResult, out_dir: str | Path, *, recipe=None, title: str = "", figures: bool = True,
             extra: dict | None = None) -> dict:
    """Write a run's outputs to ``out_dir`` (see the module docstring) and return its metrics.

    Args:
        result: The run.
        out_dir: Output folder (created).
        recipe: The recipe that ran (default: ``result.recipe``); ``recipe.toml`` is written when there is one.
        title: Title of the figures.
        figures: Write ``fig1_cartesian_errors.png``, ``fig2_joint_torques.png``, ``fig3_force.png``.
        extra: More settings for ``metrics.json``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recipe = result.recipe if recipe is None else recipe
    if recipe is not None:
        recipe.to_toml(out / "recipe.toml")
    result.save_csv(out / "trajectory.csv")
    (out / "trajectory.units.json").write_text(json.dumps(result.csv_units(), indent=1, ensure_ascii=False) + "\n")
    np.savez(out / "result.npz", **{k: getattr(result, k) for k in RESULT_ARRAYS})
    meta = {"axes": result.axes, "joint_names": list(result.joint_names), "status": result.status,
            "wall_time_s": result.wall_time_s, "info": to_jsonable(result.info)}
    (out / "result.json").write_text(json.dumps(meta, indent=1, ensure_ascii=False) + "\n")
    summary = _metrics.summary(result)
    payload = dict(summary)
    payload["settings"] = {**result.info, **(extra or {})}
    if recipe is not None:
        payload["settings"]["estimate"] = recipe.estimate.label()
    (out / "metrics.json").write_text(json.dumps(to_jsonable(payload), indent=2) + "\n")
    if figures and len(result.t) > 1:
        from .viz.plots import paper_figures

        paper_figures(result, out, title=title)
    return summary


def load_run(directory: str | Path) -> SimulationResult:
    """The :class:`~sliding_force.sim.result.SimulationResult` saved in ``directory`` by :func:`save_run`.

    Every array is restored exactly; ``info`` as JSON gives it back (arrays as
    lists); ``recipe`` from ``recipe.toml`` (``None`` if the folder has none).

    Raises:
        FileNotFoundError: If the folder has no ``result.npz`` (written by older versions: use
            :func:`load_trajectory`).
    """
    d = Path(directory)
    if not (d / "result.npz").is_file():
        raise FileNotFoundError(f"no result.npz in {str(d)!r}; give a folder written by save_run "
                                "('sliding-force run', 'paper', 'sweep-replay')")
    with np.load(d / "result.npz") as npz:
        arrays = {k: npz[k] for k in RESULT_ARRAYS}
    for a in arrays.values():
        a.setflags(write=False)
    meta = json.loads((d / "result.json").read_text())
    recipe = None
    if (d / "recipe.toml").is_file():
        from .recipe import Recipe

        recipe = Recipe.from_toml(d / "recipe.toml")
    return SimulationResult(**arrays, axes=meta["axes"], joint_names=tuple(meta["joint_names"]),
                            status=meta["status"], wall_time_s=float(meta["wall_time_s"]), info=meta["info"],
                            recipe=recipe)


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` into a dict of columns."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no trajectory.csv at {str(path)!r}; give a folder written by 'sliding-force paper' or 'run'")
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.asarray(data[name]) for name in data.dtype.names}
