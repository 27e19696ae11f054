"""The tests' oracle of the regressor baselines: their numpy statement, moved here when the engine took over.

:class:`NumpyAdaptive` is ``AdaptiveForcePosition`` (and, with ``beta = 0`` and
the ``"inverse_jacobian"`` reference velocity, ``ApproximateJacobianAdaptive``)
as it was written in numpy: Slotine-Li on the constrained task, the force PI
term, the central difference of ``q̇_r`` along the measured motion, the
polarised regressor from Pinocchio's ``computeJointTorqueRegressor`` and the
projected gradient law (the equations: ``docs/baselines.md``).  The compiled law
(``sliding_force/_core/adaptive_force.cpp``) is checked against it at random
states and over whole runs (``tests/test_adaptive_baselines.py``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from oracle import solve

from sliding_force.controllers.base import Controller, Measurement

__all__ = ["NumpyAdaptive", "numpy_twin", "dynamic_parameters", "torque_regressor", "reference_regressor"]


def dynamic_parameters(model: pin.Model) -> np.ndarray:
    """``θ = (π_1, …, π_N)``, ``π_i = model.inertias[i].toDynamicParameters()``."""
    return np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])


def torque_regressor(model: pin.Model, data: pin.Data, q, v, a) -> np.ndarray:
    """``Y(q, v, a)`` with ``Y θ = rnea(q, v, a)`` (Pinocchio's ``computeJointTorqueRegressor``)."""
    return pin.computeJointTorqueRegressor(model, data, q, v, a).copy()


def reference_regressor(model: pin.Model, data: pin.Data, q, v, qdot_r, qddot_r) -> np.ndarray:
    """``Y_r = Y(q, 0, q̈_r) + ¼ [Y(q, q̇ + q̇_r, 0) − Y(q, q̇ − q̇_r, 0)]`` (polarisation of ``C(q, v) v``)."""
    zero = np.zeros(model.nv)
    Y = torque_regressor(model, data, q, zero, qddot_r)
    Y += 0.25 * torque_regressor(model, data, q, v + qdot_r, zero)
    Y -= 0.25 * torque_regressor(model, data, q, v - qdot_r, zero)
    return Y


class NumpyAdaptive(Controller):
    """The regressor baselines in numpy, on a package controller's model, surface, reference and gains.

    Args:
        package: An ``AdaptiveForcePosition`` (or its subclass ``ApproximateJacobianAdaptive``): its
            constructor holds the gains, their defaults and their checks (their one home); the law
            below is this file's own statement of it.
    """

    name = "numpy_adaptive"
    needs_model = True

    def __init__(self, package):
        self.model = package.model.copy()  # its own pin.Data
        self._pin_data = self.model.model.createData()
        self.surface, self.reference = package.surface, package.reference
        n, r = self.model.nv, self.surface.r
        self.n, self.m, self.r = n, self.model.m, r
        self.alpha, self.eta = package.alpha, package.eta
        self.reference_velocity = package.reference_velocity
        # β acts in the orthogonal reference velocity only (q̇_r and q̈_r alike)
        self.beta = package.beta if self.reference_velocity == "orthogonal" else 0.0
        self.Kd = np.asarray(package.Kd, dtype=float)
        self.projection_time, self.fd_step, self.damping = package.projection_time, package.fd_step, package.damping
        self.theta0 = dynamic_parameters(self.model.model)
        w = np.abs(self.theta0) + package.bound_floor
        self.theta_min = self.theta0 - package.bound * w
        self.theta_max = self.theta0 + package.bound * w
        self.Gamma_diag = package.gamma_theta * w**2
        self.n_states = r + self.theta0.size
        self._eye = np.eye(n)
        self._damp_I = self.damping**2 * np.eye(self.m)

    def split(self, z):
        r = self.r
        return z[:r], np.clip(z[r:], self.theta_min, self.theta_max)

    def reference_velocity_at(self, t, q, X, dF, desired=None):
        """``(q̇_r, Ĵ_φ)``: ``Ẋ_r = Ẋ_d − α Q_X ΔX``; ``Q Ĵ⁻¹ Ẋ_r + β Ĵ_φᵀ ΔF`` or ``Ĵ⁻¹ Ẋ_r``."""
        if desired is None:
            d = self.reference.sample(t)
            desired = (d.X, d.Xdot)
        X_d, Xdot_d = desired
        J = self.model.jacobian(q)
        N = self.surface.normal_jacobian(X)
        Jphi = N @ J
        Xdot_r = Xdot_d - self.alpha * (self.surface.tangent_projector(X) @ (X - X_d))
        if J.shape[0] == J.shape[1]:
            qdot = solve(J, Xdot_r)
        else:  # damped pseudo-inverse Ĵᵀ(Ĵ Ĵᵀ + d² I)⁻¹
            qdot = J.T @ solve(J @ J.T + self._damp_I, Xdot_r)
        if self.reference_velocity == "orthogonal":
            G = Jphi @ Jphi.T
            Q = self._eye - (Jphi.T @ Jphi / G[0, 0] if self.r == 1 else Jphi.T @ solve(G, Jphi))
            qdot = Q @ qdot + self.beta * (Jphi.T @ dF)
        return qdot, Jphi

    def motion_terms(self, t, z, y):
        """``(q̇_r, q̈_r − β Ĵ_φᵀ Δλ, Ĵ_φ, Y_r⁰, Ŝ)``: the central difference at ``(q ⊕ ±h q̇, X ± h Ẋ)``, fixed ``ΔF``."""
        dF = z[: self.r]
        h = self.fd_step
        d = self.reference.sample(t)
        shift = h * d.Xdot + 0.5 * h * h * d.Xddot
        qdot_r, Jphi = self.reference_velocity_at(t, y.q, y.X, dF, (d.X, d.Xdot))
        plus, _ = self.reference_velocity_at(t + h, self.model.integrate(y.q, h * y.v), y.X + h * y.Xdot, dF,
                                             (d.X + shift, d.Xdot + h * d.Xddot))
        minus, _ = self.reference_velocity_at(t - h, self.model.integrate(y.q, -h * y.v), y.X - h * y.Xdot, dF,
                                              (d.X - h * d.Xdot + 0.5 * h * h * d.Xddot, d.Xdot - h * d.Xddot))
        qddot_base = (plus - minus) / (2.0 * h)
        Y0 = reference_regressor(self.model.model, self._pin_data, y.q, y.v, qdot_r, qddot_base)
        return qdot_r, qddot_base, Jphi, Y0, y.v - qdot_r

    def terms(self, t, z, y):
        """``(Ŝ, Y_r, Ĵ_φ)`` at the measured force (``Y_r`` is affine in ``q̈_r``)."""
        qdot_r, qddot_base, Jphi, Y0, S = self.motion_terms(t, z, y)
        if self.beta == 0.0:
            return S, Y0, Jphi
        delta = self.beta * (Jphi.T @ (y.force - self.reference.sample(t).force))
        m, d, zero = self.model.model, self._pin_data, np.zeros(self.n)
        Y = Y0 + torque_regressor(m, d, y.q, zero, delta) - torque_regressor(m, d, y.q, zero, zero)
        return S, Y, Jphi

    def nominal_reference(self, t, z, y):
        """``(q̇_r, q̈_r, Ĵ_φ)``."""
        qdot_r, qddot_base, Jphi, _, _ = self.motion_terms(t, z, y)
        return qdot_r, qddot_base + self.beta * (Jphi.T @ (y.force - self.reference.sample(t).force)), Jphi

    def projected_rate(self, theta, rate):
        """``rate``, 0 where ``θ̂_i`` is at a bound and ``rate_i`` points out, plus the pull-back ``(θ_bound − θ̂_i)/T_p``."""
        hi, lo = theta >= self.theta_max, theta <= self.theta_min
        out = hi & (rate > 0) | lo & (rate < 0)
        back = (np.minimum(self.theta_max - theta, 0.0) + np.maximum(self.theta_min - theta, 0.0)) / self.projection_time
        return np.where(out, 0.0, rate) + back

    def reset(self, t0: float, y0: Measurement) -> np.ndarray:
        return np.concatenate((np.zeros(self.r), self.theta0))

    def torque(self, t, z, y):
        """``τ = −K_d Ŝ + Y_r θ̂ + Ĵ_φᵀ(−λ_d + η ΔF)``."""
        dF, theta = self.split(z)
        S, Y, Jphi = self.terms(t, z, y)
        lam_d = self.reference.sample(t).force
        return -self.Kd @ S + Y @ theta + Jphi.T @ (-lam_d + self.eta * dF)

    def state_derivative(self, t, z, y):
        """``(λ − λ_d, Proj(−Γ Y_rᵀ Ŝ))``."""
        S, Y, _ = self.terms(t, z, y)
        rate = -self.Gamma_diag * (Y.T @ S)
        return np.concatenate((y.force - self.reference.sample(t).force, self.projected_rate(z[self.r:], rate)))


def numpy_twin(ctrl) -> NumpyAdaptive:
    """The numpy oracle of an ``AdaptiveForcePosition`` (or its subclass), with its model, surface, reference and gains."""
    return NumpyAdaptive(ctrl)
