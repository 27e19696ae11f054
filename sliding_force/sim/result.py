"""The record of one run: time series of the plant, the reference and the controller."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SimulationResult", "ResultLog"]


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one run, sampled at the output period.

    Arrays have one row per output instant ``N``; ``n`` joints, ``m`` task
    axes, ``r`` constraints, ``p`` controller states.

    Attributes:
        t: Time [s], shape ``(N,)``.
        q: Joint positions, ``(N, nq)``.
        v: Joint velocities, ``(N, n)``.
        X: Task position, ``(N, m)`` [m].
        Xdot: Task velocity, ``(N, m)`` [m/s].
        X_d: Desired task position, ``(N, m)`` [m].
        Xdot_d: Desired task velocity, ``(N, m)`` [m/s].
        lam: Contact force ``λ`` [N], ``(N, r)``.
        lam_d: Desired contact force ``λ_d`` [N], ``(N, r)``.
        tau: Applied joint torque, ``(N, n)`` [N·m].
        phi: Signed distance to the surface ``φ/‖∇φ‖`` [m], ``(N, r)``.
        z: Controller states, ``(N, p)``.
        normal: Unit outward normal at ``X``, ``(N, r, m)``.
        axes: Task axis names, e.g. ``"xz"``.
        joint_names: Joint names.
        status: ``"ok"`` or the cause that stopped the run.
        wall_time_s: Wall-clock time of the run [s].
        info: Settings of the run (control mode, steps, controller parameters).
        recipe: The :class:`~sliding_force.recipe.Recipe` that ran, when the run was made from one.
        tool_axis: With an orientation channel: the tool axis ``R e_k`` in the world, ``(N, 3)``.
        tool_axis_d: Its desired direction, ``(N, 3)``.
        orientation_error: The orientation error angle [rad], ``(N,)``: ``‖log3(R R_dᵀ)‖``
            (full task) or the angle between the tool axis and its target (axis task).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    X: np.ndarray
    Xdot: np.ndarray
    X_d: np.ndarray
    Xdot_d: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    tau: np.ndarray
    phi: np.ndarray
    z: np.ndarray
    normal: np.ndarray
    axes: str
    joint_names: tuple
    status: str = "ok"
    wall_time_s: float = 0.0
    info: dict = field(default_factory=dict)
    recipe: Any = None
    tool_axis: np.ndarray | None = None
    tool_axis_d: np.ndarray | None = None
    orientation_error: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        """True if the run reached its end time."""
        return self.status == "ok"

    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def tangential_error(self) -> np.ndarray:
        """``Q_X ΔX`` at each output instant, ``(N, m)`` [m]."""
        columns = self._tangential_columns()
        if columns is None:
            dX = self.X - self.X_d
            normal_part = np.einsum("nrm,nm->nr", self.normal, dX)
            return dX - np.einsum("nrm,nr->nm", self.normal, normal_part)
        return np.stack(columns, axis=1)

    def _tangential_columns(self) -> list[np.ndarray] | None:
        """The columns of :meth:`tangential_error` for up to two rows and two axes (the paper's arm, a plane or
        a wall and its line), else ``None``: the two sums of numpy's einsum as it adds them, term by term from
        zero, bit for bit (tests/test_metrics_batch.py), one column at a time, without einsum's per-element
        call; for three terms einsum's inner loop adds in another order."""
        normal = self.normal
        r, m = normal.shape[1:]
        if r > 2 or m > 2:
            return None
        dX = [self.X[:, j] - self.X_d[:, j] for j in range(m)]
        part = []  # n_i · ΔX of each row i
        for i in range(r):
            p = 0.0 + normal[:, i, 0] * dX[0]
            if m == 2:
                p = p + normal[:, i, 1] * dX[1]
            part.append(p)
        out = []
        for j in range(m):
            along = 0.0 + normal[:, 0, j] * part[0]
            if r == 2:
                along = along + normal[:, 1, j] * part[1]
            out.append(dX[j] - along)
        return out

    def csv_columns(self) -> list[str]:
        """Column names of :meth:`save_csv`, in order (their units: :meth:`csv_units`)."""
        return list(self.csv_units())

    def csv_units(self) -> dict[str, str]:
        """``{column: unit}`` of :meth:`save_csv` (``rad`` or ``m`` for joints: revolute or prismatic)."""
        n, nq, r, p = self.v.shape[1], self.q.shape[1], self.lam.shape[1], self.z.shape[1]
        sfx = (lambda i: "") if r == 1 else (lambda i: str(i + 1))
        cols: dict[str, str] = {"t": "s"}
        cols.update({f"q{i + 1}": "rad or m" for i in range(nq)})
        cols.update({f"dq{i + 1}": "rad/s or m/s" for i in range(n)})
        cols.update({a: "m" for a in self.axes})
        cols.update({f"{a}_d": "m" for a in self.axes})
        cols.update({f"lambda{sfx(i)}": "N" for i in range(r)})
        cols.update({f"lambda_d{sfx(i)}": "N" for i in range(r)})
        cols.update({f"tau{i + 1}": "N·m or N" for i in range(n)})
        cols.update({f"phi{sfx(i)}": "m" for i in range(r)})
        cols.update({f"{a}dot": "m/s" for a in self.axes})
        cols.update({f"{a}dot_d": "m/s" for a in self.axes})
        cols.update({f"n{sfx(i)}_{a}": "1" for i in range(r) for a in self.axes})
        cols.update({f"state{i + 1}": "controller's (see its docstring)" for i in range(p)})
        return cols

    def save_csv(self, path: str | Path) -> Path:
        """Write ``t, q, dq, <axes>, <axes>_d, lambda, lambda_d, tau, phi, <axes>dot, <axes>dot_d, normal, states``.

        Floats are written at full (``repr``) precision; :meth:`csv_units` names the units.
        """
        path = Path(path)
        with path.open("w", newline="") as fh:
            self.write_csv(fh)
        return path

    def write_csv(self, fh) -> None:
        """Write what :meth:`save_csv` writes to the open text file ``fh``."""
        N = len(self.t)
        data = np.column_stack([self.t, self.q, self.v, self.X, self.X_d, self.lam, self.lam_d, self.tau, self.phi,
                                self.Xdot, self.Xdot_d, self.normal.reshape(N, -1), self.z.reshape(N, -1)])
        writer = csv.writer(fh)
        writer.writerow(self.csv_columns())
        writer.writerows(data.tolist())


_FIELDS = ("t", "q", "v", "X", "Xdot", "X_d", "Xdot_d", "lam", "lam_d", "tau", "phi", "z", "normal")


class ResultLog:
    """Output buffers of a run; :meth:`result` makes the :class:`SimulationResult`.

    The buffers start at ``min(n, 4096)`` rows and double when full, so that a
    run asks for memory in proportion to what it has logged, never to the
    duration it was given (an unchecked ``duration = 1e9`` would otherwise ask
    for terabytes before the first step).

    Args:
        n: Number of output instants the run expects.
    """

    def __init__(self, n, robot, surface, nz: int):
        m, r, nv = robot.m, surface.r, robot.nv
        self.n = 0
        self.expected = int(n)
        n = max(1, min(int(n), 4096))
        self.t = np.empty(n)
        self.q = np.empty((n, robot.nq))
        self.v = np.empty((n, nv))
        self.X = np.empty((n, m))
        self.Xdot = np.empty((n, m))
        self.X_d = np.empty((n, m))
        self.Xdot_d = np.empty((n, m))
        self.lam = np.empty((n, r))
        self.lam_d = np.empty((n, r))
        self.tau = np.empty((n, nv))
        self.phi = np.empty((n, r))
        self.z = np.empty((n, nz))
        self.normal = np.empty((n, r, m))
        self.surface = surface

    def _grow(self) -> None:
        size = len(self.t)
        new = max(1, min(2 * size, max(self.expected, size + 1)))
        for k in _FIELDS:
            old = getattr(self, k)
            buf = np.empty((new, *old.shape[1:]))
            buf[:size] = old
            setattr(self, k, buf)

    def record(self, t, q, v, z, first, desired):
        i = self.n
        if i == len(self.t):
            self._grow()
        _, _, tau, lam, kin, dist, _ = first
        self.t[i] = t
        self.q[i] = q
        self.v[i] = v
        self.X[i] = kin.X
        self.Xdot[i] = kin.Xdot
        self.X_d[i] = desired.X
        self.Xdot_d[i] = desired.Xdot
        self.lam[i] = lam
        self.lam_d[i] = desired.force
        self.tau[i] = tau
        self.phi[i] = dist
        self.z[i] = z
        self.normal[i] = self.surface.normal_jacobian(kin.X)
        self.n = i + 1

    def result(self, **meta) -> SimulationResult:
        n = self.n
        arrays = {k: getattr(self, k)[:n].copy() for k in _FIELDS}
        for a in arrays.values():
            a.setflags(write=False)
        return SimulationResult(**arrays, **meta)
