"""Model-based constrained computed torque: the ideal reference baseline.

McClamroch & Wang, "Feedback stabilization and tracking of constrained robots",
IEEE TAC 33(5), 1988; Yoshikawa, "Dynamic hybrid position/force control of robot
manipulators", IEEE J. Robotics and Automation 3(5), 1987.
"""

from __future__ import annotations

import numpy as np

from ..model.robot import RobotModel
from ..task.reference import Reference
from ..task.surfaces import Surface
from ._common import check_non_negative, check_surface, solve_or_pinv
from .base import Controller, Measurement

__all__ = ["ConstrainedComputedTorque"]


class ConstrainedComputedTorque(Controller):
    r"""Constrained computed torque with a force integrator (exact-model reference).

    With the model's ``H``, ``C q̇ + g``, ``J`` and ``J̇q̇`` (the controller's own
    :class:`~sliding_force.model.robot.RobotModel`), the unit normal ``J_φX = N`` and the
    tangent projector ``Q_X`` of the known surface::

        ΔX = X − X_d,   ΔẊ = Ẋ − Ẋ_d,   ΔF = ∫(λ − λ_d) dt
        a_X = Q_X (Ẍ_d − K_v ΔẊ − K_p ΔX) − Nᵀ(N Nᵀ)⁻¹ J̇_φX Ẋ      [m/s²]
        q̈*  = J⁻¹ (a_X − J̇q̇)                                       [rad/s²]
        λ_c = λ_d − K_I ΔF                                           [N]
        τ   = H q̈* + C q̇ + g − J_φᵀ λ_c,     J_φ = N J               [N·m]

    The normal part of ``a_X`` is the acceleration the constraint imposes
    (zero on a plane), so ``J_φ q̈* = −J̇_φ q̇``.  With the plant
    ``H q̈ + C q̇ + g = τ + J_φᵀ λ`` and an exact model this gives
    ``H (q̈ − q̈*) = J_φᵀ (λ − λ_c)`` and, on the constraint, ``λ = λ_c``: the
    tangential error obeys ``ë + K_v ė + K_p e = 0`` and
    ``ΔḞ = −K_I ΔF`` (so ``ΔF ≡ 0`` from ``ΔF(t₀) = 0``).  These closed forms are
    what the tests check.  ``X`` and ``Ẋ`` are measured; the model gives ``J``,
    ``J̇q̇``, ``H``, ``C q̇ + g``.  With an inexact model (Jacobian or payload
    error) none of this holds exactly: that is the point of the comparison.

    Internal state ``z = ΔF``, shape ``(r,)``.

    Args:
        model: The controller's model (``H``, ``C``, ``g``, ``J``, ``J̇q̇``);
            it is copied, so the controller owns its ``pin.Data``.
        surface: The known surface.
        reference: Desired path and force.
        Kp: ``K_p`` [1/s²] (default 400: ω = 20 rad/s).
        Kv: ``K_v`` [1/s] (default 40: critically damped with ``Kp = 400``).
        KI: ``K_I`` [1/s] (default 10).
        damping: ``d`` of the damped pseudo-inverse for a non-square ``J`` [m].

    Raises:
        ValueError: If a gain is negative or the surface's dimension is not the task's.
    """

    name = "computed_torque"
    needs_model = True
    needs_ik = False

    def __init__(self, model: RobotModel, surface: Surface, reference: Reference, *, Kp: float = 400.0,
                 Kv: float = 40.0, KI: float = 10.0, damping: float = 1e-6):
        check_surface(surface, model)
        check_non_negative(Kp=Kp, Kv=Kv, KI=KI)
        self.model = model.copy()
        self.surface = surface
        self.reference = reference
        self.Kp, self.Kv, self.KI = float(Kp), float(Kv), float(KI)
        self.damping = float(damping)
        self.n, self.m, self.r = model.nv, model.m, surface.r
        self.n_states = self.r

    def task_acceleration(self, t: float, y: Measurement) -> np.ndarray:
        """``a_X = Q_X(Ẍ_d − K_v ΔẊ − K_p ΔX) − Nᵀ(N Nᵀ)⁻¹ J̇_φX Ẋ`` [m/s²]."""
        d = self.reference.sample(t)
        Q_X = self.surface.tangent_projector(y.X)
        N = self.surface.normal_jacobian(y.X)
        a_t = Q_X @ (d.Xddot - self.Kv * (y.Xdot - d.Xdot) - self.Kp * (y.X - d.X))
        a_n = -N.T @ np.linalg.solve(N @ N.T, self.surface.normal_jacobian_dot(y.X, y.Xdot) @ y.Xdot)
        return a_t + a_n

    def force_command(self, t: float, dF: np.ndarray) -> np.ndarray:
        """``λ_c = λ_d − K_I ΔF`` [N]."""
        return self.reference.sample(t).force - self.KI * dF

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        model = self.model
        kin = model.kinematics(y.q, y.v)
        J = kin.J
        rhs = self.task_acceleration(t, y) - kin.Jdot_qdot
        qdd = solve_or_pinv(J, rhs, self.damping)
        Jphi = self.surface.normal_jacobian(y.X) @ J
        H = model.mass_matrix(y.q)
        return H @ qdd + model.nonlinear_effects(y.q, y.v) - Jphi.T @ self.force_command(t, z)

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``ΔḞ = λ − λ_d``."""
        return y.force - self.reference.sample(t).force

    def parameters(self) -> dict:
        return {"Kp": self.Kp, "Kv": self.Kv, "KI": self.KI, "model": self.model.name}

