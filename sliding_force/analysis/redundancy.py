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

from ..model.robot import RobotModel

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
        result: A :class:`~sliding_force.sim.simulator.SimulationResult`.
    """
    model = robot.copy()
    vn = np.array([null_space_projector(model.jacobian(q)) @ v for q, v in zip(result.q, result.v, strict=True)])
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
    ``q`` is interpolated linearly between output samples.

    Args:
        result: A :class:`~sliding_force.sim.simulator.SimulationResult`.
        period: ``T`` [s].

    Returns:
        ``(t, d)``: the end time ``t₀ + k T`` of each whole period [s] and
        ``d_k = ‖q(t₀ + k T) − q(t₀ + (k − 1) T)‖`` [rad], shapes ``(K,)``.

    Raises:
        ValueError: If ``period`` is not positive or the run is shorter than one period.
    """
    if not period > 0:
        raise ValueError(f"period must be positive; got {period}")
    t = np.asarray(result.t)
    q = np.asarray(result.q)
    K = int(np.floor((t[-1] - t[0]) / period + 1e-9))
    if K < 1:
        raise ValueError(f"the run ({t[-1] - t[0]:g} s) is shorter than one period ({period:g} s)")
    tk = t[0] + period * np.arange(K + 1)
    qk = np.column_stack([np.interp(tk, t, q[:, j]) for j in range(q.shape[1])])
    return tk[1:], np.linalg.norm(np.diff(qk, axis=0), axis=1)
