"""The record of one run: time series of the plant, the reference and the controller."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult"]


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
        dX = self.X - self.X_d
        normal_part = np.einsum("nrm,nm->nr", self.normal, dX)
        return dX - np.einsum("nrm,nr->nm", self.normal, normal_part)

    def csv_columns(self) -> list[str]:
        n = self.v.shape[1]
        nq = self.q.shape[1]
        r = self.lam.shape[1]
        sfx = (lambda i: "") if r == 1 else (lambda i: str(i + 1))
        return (
            ["t"] + [f"q{i + 1}" for i in range(nq)] + [f"dq{i + 1}" for i in range(n)]
            + list(self.axes) + [f"{a}_d" for a in self.axes]
            + [f"lambda{sfx(i)}" for i in range(r)] + [f"lambda_d{sfx(i)}" for i in range(r)]
            + [f"tau{i + 1}" for i in range(n)] + [f"phi{sfx(i)}" for i in range(r)]
        )

    def save_csv(self, path: str | Path) -> Path:
        """Write ``t, q1..qn, dq1..dqn, <axes>, <axes>_d, lambda, lambda_d, tau1..taun, phi``."""
        path = Path(path)
        data = np.column_stack([self.t, self.q, self.v, self.X, self.X_d, self.lam, self.lam_d, self.tau, self.phi])
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.csv_columns())
            writer.writerows(data.tolist())
        return path
