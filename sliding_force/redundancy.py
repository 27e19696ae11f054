"""Null-space motion of a redundant arm (``n > m``) in a finished run.

The task fixes ``X = f(q)`` only; the joints can still move along the
self-motion manifold ``{q : f(q) = X}`` with ``q̇ ∈ ker J``.  The controller
(:class:`~sliding_force.controllers.CartesianSlidingPD`) damps that motion
(``K_d`` and ``−K_null (I − Ĵ⁺Ĵ) q̇``) but holds no posture: gravity, which the
model-free law does not compensate, moves the arm along the manifold towards
a gravity equilibrium, through a damped (gradient-flow) motion.  These
functions measure that motion so that a run can show it stays bounded.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .robot import RobotModel

__all__ = ["NullSpaceMotion", "null_space_projector", "null_space_motion", "period_drift"]


def null_space_projector(J: np.ndarray) -> np.ndarray:
    """``N = I − J†J``: orthogonal projector on ``ker J``, shape ``(n, n)``."""
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


class NullSpaceMotion(NamedTuple):
    """Null-space motion along a run.

    Attributes:
        t: Time [s], shape ``(N,)``.
        speed: ``‖N(q) q̇‖`` [rad/s], shape ``(N,)``.
        displacement: ``∫ N(q) q̇ dt`` (trapezoidal) [rad], shape ``(N, n)``.
        excursion: ``max_t ‖displacement(t)‖`` [rad].
    """

    t: np.ndarray
    speed: np.ndarray
    displacement: np.ndarray
    excursion: float


def null_space_motion(robot: RobotModel, result) -> NullSpaceMotion:
    """Null-space speed and accumulated displacement of ``result`` (true ``J``).

    Args:
        robot: The true robot of the run.
        result: A :class:`~sliding_force.simulator.SimulationResult`.
    """
    model = robot.copy()
    vn = np.array([null_space_projector(model.jacobian(q)) @ v for q, v in zip(result.q, result.v)])
    t = np.asarray(result.t)
    disp = np.zeros_like(vn)
    if len(t) > 1:
        disp[1:] = np.cumsum(0.5 * (vn[1:] + vn[:-1]) * np.diff(t)[:, None], axis=0)
    return NullSpaceMotion(t, np.linalg.norm(vn, axis=1), disp, float(np.max(np.linalg.norm(disp, axis=1))))


def period_drift(result, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint change over each period of a periodic task: ``‖q(t) − q(t − T)‖``.

    Once the task has converged onto a ``T``-periodic path, ``X(t) = X(t − T)``,
    so any change of ``q`` over one period is self-motion.  A drifting arm keeps
    it away from zero; a bounded one settles to a periodic motion and it decays.

    Args:
        result: A :class:`~sliding_force.simulator.SimulationResult`.
        period: ``T`` [s]; a whole multiple of the output period.

    Returns:
        ``(t, d)``: the end time of each whole period ``k T`` [s] and
        ``d_k = ‖q(k T) − q((k − 1) T)‖`` [rad], shapes ``(K,)``.

    Raises:
        ValueError: If the run is shorter than one period or ``T`` is not a whole
            number of output samples.
    """
    t = np.asarray(result.t)
    dt = float(t[1] - t[0])
    k = int(round(period / dt))
    if k < 1 or abs(k * dt - period) > 1e-9 * max(1.0, period):
        raise ValueError(f"period {period:g} s is not a whole number of output samples ({dt:g} s)")
    idx = np.arange(k, len(t), k)
    if idx.size == 0:
        raise ValueError(f"the run ({t[-1] - t[0]:g} s) is shorter than one period ({period:g} s)")
    q = np.asarray(result.q)
    return t[idx], np.linalg.norm(q[idx] - q[idx - k], axis=1)
