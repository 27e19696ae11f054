"""Saving and loading runs: figures, ``trajectory.csv``, ``metrics.json``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .analysis import metrics as _metrics
from .sim.result import SimulationResult

__all__ = ["save_run", "load_trajectory", "to_jsonable", "read_toml"]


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


def save_run(result: SimulationResult, out_dir: str | Path, *, title: str = "", figures: bool = True,
             extra: dict | None = None) -> dict:
    """Write a run's outputs to ``out_dir`` and return its metrics.

    Files: ``fig1_cartesian_errors.png``, ``fig2_joint_torques.png``,
    ``fig3_force.png`` (when ``figures``), ``trajectory.csv`` and
    ``metrics.json`` (the metrics of :func:`sliding_force.analysis.metrics.summary`,
    plus ``settings``: the run's ``info`` and ``extra``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.save_csv(out / "trajectory.csv")
    summary = _metrics.summary(result)
    payload = dict(summary)
    payload["settings"] = {**result.info, **(extra or {})}
    (out / "metrics.json").write_text(json.dumps(to_jsonable(payload), indent=2) + "\n")
    if figures and len(result.t) > 1:
        from .viz.plots import paper_figures

        paper_figures(result, out, title=title)
    return summary


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` into a dict of columns."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no trajectory.csv at {str(path)!r}; give a folder written by 'sliding-force paper' or 'run'")
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.asarray(data[name]) for name in data.dtype.names}
