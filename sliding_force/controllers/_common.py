"""Small checks shared by the baseline controllers."""

from __future__ import annotations

import numpy as np

from ..model.robot import RobotModel
from ..task.surfaces import Surface


def check_surface(surface: Surface, model: RobotModel) -> None:
    """Raise ``ValueError`` if the surface does not live in the model's task space."""
    if surface.dim != model.m:
        raise ValueError(
            f"the surface lives in {surface.dim}-D task space but the task has {model.m} axes "
            f"({model.axes_names}); give the surface in task coordinates"
        )


def check_non_negative(**gains) -> None:
    """Raise ``ValueError`` naming the first gain that is negative (or NaN)."""
    for label, value in gains.items():
        if not np.all(np.asarray(value, dtype=float) >= 0):
            raise ValueError(f"{label} must be non-negative; got {value}")


def gain_matrix(value, size: int, label: str) -> np.ndarray:
    """A scalar gain times ``I``, or a given ``(size, size)`` matrix.

    Raises:
        ValueError: For another shape.
    """
    G = np.asarray(value, dtype=float)
    if G.ndim == 0:
        return float(G) * np.eye(size)
    if G.shape != (size, size):
        raise ValueError(f"{label} must be a scalar or ({size}, {size}); got shape {G.shape}")
    return G


def solve_or_pinv(J: np.ndarray, x: np.ndarray, damping: float) -> np.ndarray:
    """``J⁻¹ x`` for a square ``J``, else ``Jᵀ(J Jᵀ + d² I)⁻¹ x``."""
    if J.shape[0] == J.shape[1]:
        return np.linalg.solve(J, x)
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), x)
