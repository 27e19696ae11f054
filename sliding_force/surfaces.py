"""Rigid surfaces ``φ(X) = 0`` in task coordinates.

Convention (``NOTES.md``): ``φ > 0`` in free space, so ``∇φ`` points out of the
environment.  For ``r`` scalar constraints (the paper: ``r = 1``):

* ``J_φX = (∂φ/∂X) / ‖∂φ/∂X‖ ∈ R^{r×m}``: the unit outward normal (row-normalised);
* ``J_φ = J_φX J ∈ R^{r×n}``: the constraint Jacobian in joint space;
* ``J̇_φ q̇ = J_φX J̇q̇ + J̇_φX Ẋ``: the drift term, where
  ``J̇_φX = ((I − n nᵀ) ∇²φ Ẋ)ᵀ / ‖∇φ‖`` row by row (zero on a plane);
* ``Q_X = I − J_φXᵀ(J_φX J_φXᵀ)⁻¹ J_φX``: projector on the tangent plane.

A surface subclass gives :meth:`Surface.value` and :meth:`Surface.gradient`; it
may give :meth:`Surface.hessian` (the default takes central differences of the
gradient).  Everything else follows from those.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Surface", "Plane", "joint_constraint"]


class Surface(ABC):
    """A smooth rigid surface ``φ(X) = 0`` in an ``m``-dimensional task space.

    Attributes:
        dim: Task-space dimension ``m`` the surface lives in.
        r: Number of scalar constraints (1 for a surface).
    """

    dim: int
    r: int = 1

    @abstractmethod
    def value(self, X: np.ndarray) -> np.ndarray:
        """``φ(X)``, shape ``(r,)``."""

    @abstractmethod
    def gradient(self, X: np.ndarray) -> np.ndarray:
        """``∂φ/∂X``, shape ``(r, m)``."""

    def hessian(self, X: np.ndarray) -> np.ndarray:
        """``∂²φ/∂X²``, shape ``(r, m, m)``; central differences of the gradient by default."""
        X = np.asarray(X, dtype=float)
        h = 1e-6 * max(1.0, float(np.max(np.abs(X))))
        Hs = np.empty((self.r, self.dim, self.dim))
        for k in range(self.dim):
            e = np.zeros(self.dim)
            e[k] = h
            Hs[:, :, k] = (self.gradient(X + e) - self.gradient(X - e)) / (2 * h)
        return 0.5 * (Hs + Hs.transpose(0, 2, 1))

    # -- derived quantities ---------------------------------------------------------

    def normal_jacobian(self, X: np.ndarray) -> np.ndarray:
        """Unit outward normal(s) ``J_φX``, shape ``(r, m)``."""
        G = self.gradient(X)
        return G / np.linalg.norm(G, axis=1, keepdims=True)

    def normal_jacobian_dot(self, X: np.ndarray, Xdot: np.ndarray) -> np.ndarray:
        """Time derivative ``J̇_φX`` along ``Ẋ``, shape ``(r, m)``."""
        G = self.gradient(X)
        norms = np.linalg.norm(G, axis=1)
        Hs = self.hessian(X)
        out = np.empty_like(G)
        for i in range(self.r):
            n = G[i] / norms[i]
            dG = Hs[i] @ Xdot
            out[i] = (dG - n * (n @ dG)) / norms[i]
        return out

    def distance(self, X: np.ndarray) -> np.ndarray:
        """First-order signed distance ``φ / ‖∇φ‖`` [m], shape ``(r,)``."""
        return self.value(X) / np.linalg.norm(self.gradient(X), axis=1)

    def tangent_projector(self, X: np.ndarray) -> np.ndarray:
        """``Q_X``: orthogonal projector on the tangent plane at ``X``, shape ``(m, m)``."""
        N = self.normal_jacobian(X)
        return np.eye(self.dim) - N.T @ np.linalg.solve(N @ N.T, N)

    def constraint_terms(self, X: np.ndarray, Xdot: np.ndarray, J: np.ndarray, Jdot_qdot: np.ndarray):
        """Joint-space constraint terms; see :func:`joint_constraint`."""
        N = self.normal_jacobian(X)
        drift = N @ Jdot_qdot + self.normal_jacobian_dot(X, Xdot) @ Xdot
        return self.distance(X), N @ J, drift

    def _check_dim(self, X: np.ndarray) -> None:
        if np.shape(X) != (self.dim,):
            raise ValueError(f"{type(self).__name__} lives in {self.dim}-D task space; got a point of shape {np.shape(X)}")


class Plane(Surface):
    """The plane ``φ(X) = n·(X − p) = 0`` with unit outward normal ``n``.

    Args:
        point: A point ``p`` of the plane [m], shape ``(m,)``.
        normal: Outward normal ``n`` (towards free space); it is normalised.

    Raises:
        ValueError: If the shapes differ or the normal is zero.
    """

    def __init__(self, point, normal):
        p = np.asarray(point, dtype=float).reshape(-1)
        n = np.asarray(normal, dtype=float).reshape(-1)
        if p.shape != n.shape:
            raise ValueError(f"plane point has {p.size} coordinates but the normal has {n.size}; give both in task coordinates")
        norm = float(np.linalg.norm(n))
        if not norm > 0:
            raise ValueError("plane normal is zero; give the outward normal (pointing to free space)")
        self.point = p
        self.normal = n / norm
        self.dim = p.size
        self._N = self.normal[None, :]
        self._Q = np.eye(self.dim) - np.outer(self.normal, self.normal)
        self._zero = np.zeros((1, self.dim))
        self._offset = np.array([self.normal @ self.point])

    def value(self, X):
        return self._N @ X - self._offset

    def gradient(self, X):
        return self._N.copy()

    def hessian(self, X):
        return np.zeros((1, self.dim, self.dim))

    def normal_jacobian(self, X):
        return self._N

    def normal_jacobian_dot(self, X, Xdot):
        return self._zero

    def distance(self, X):
        return self._N @ X - self._offset

    def tangent_projector(self, X):
        return self._Q

    def constraint_terms(self, X, Xdot, J, Jdot_qdot):
        N = self._N
        return N @ X - self._offset, N @ J, N @ Jdot_qdot

    def project(self, X: np.ndarray) -> np.ndarray:
        """Closest point of the plane to ``X``."""
        X = np.asarray(X, dtype=float)
        return X - self.normal * (self.normal @ (X - self.point))

    def __repr__(self):
        return f"Plane(point={self.point.tolist()}, normal={self.normal.tolist()})"


def joint_constraint(surface: Surface, X: np.ndarray, Xdot: np.ndarray, J: np.ndarray, Jdot_qdot: np.ndarray):
    """Joint-space constraint terms at one state.

    Returns:
        ``(d, J_φ, Jφdot_qdot)``: the signed distance ``φ/‖∇φ‖`` [m] shape ``(r,)``,
        ``J_φ = J_φX J`` shape ``(r, n)``, and the drift ``J̇_φ q̇ =
        J_φX J̇q̇ + J̇_φX Ẋ`` [m/s²] shape ``(r,)``.
    """
    return surface.constraint_terms(X, Xdot, J, Jdot_qdot)
