"""The orientation error of a run with an orientation channel (``docs/theory.md``, "Orientation")."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["orientation_track", "orientation_error_angle"]


def orientation_error_angle(R: np.ndarray, target: np.ndarray, axis_index: int) -> float:
    """The error angle [rad]: ``‖log3(R R_dᵀ)‖`` for a rotation target ``(3, 3)``, or the
    angle between the tool axis ``R e_k`` and an axis target ``(3,)``."""
    target = np.asarray(target, dtype=float)
    if target.ndim == 2:
        return float(np.linalg.norm(pin.log3(R @ target.T)))
    a = R[:, axis_index]
    return float(np.arctan2(np.linalg.norm(np.cross(target, a)), float(target @ a)))


def orientation_track(robot, controller, t: np.ndarray, q: np.ndarray) -> dict:
    """Tool axis, its target and the error angle along a logged run.

    Args:
        robot: The true robot (its ``rotation(q)`` is the measured tool frame).
        controller: A controller with an orientation channel (``orientation_target(t)``).
        t: Output instants [s], ``(N,)``.
        q: Joint positions, ``(N, nq)``.

    Returns:
        ``{"tool_axis": (N, 3), "tool_axis_d": (N, 3), "orientation_error": (N,) [rad]}``.
    """
    k = controller.orientation.axis_index
    N = len(t)
    axis, axis_d, err = np.empty((N, 3)), np.empty((N, 3)), np.empty(N)
    for i in range(N):
        R = robot.rotation(q[i])
        target, _ = controller.orientation_target(float(t[i]))
        axis[i] = R[:, k]
        axis_d[i] = target[:, k] if target.ndim == 2 else target
        err[i] = orientation_error_angle(R, target, k)
    out = {"tool_axis": axis, "tool_axis_d": axis_d, "orientation_error": err}
    for a in out.values():
        a.setflags(write=False)
    return out
