"""Joint-space orthogonalized sliding PID force-position control.

Parra-Vega & Arimoto, "A passivity-based adaptive sliding mode position-force
control for robot manipulators", Int. J. Adaptive Control and Signal Processing
10(4-5), 1996 (the orthogonalization principle of Arimoto, Liu & Naniwa, 1993),
in the model-free second-order sliding PID form the IFAC 2005 paper builds on.
"""

from __future__ import annotations

import time

import numpy as np

from ..model.robot import RobotModel
from ..task.reference import Reference
from ..task.surfaces import Surface
from ._common import check_non_negative, check_surface, gain_matrix, solve_or_pinv
from .base import SWITCHING, Controller, Measurement, switching_function

__all__ = ["JointSlidingPID"]


class JointSlidingPID(Controller):
    r"""The paper's sliding PD structure in joint coordinates, with ``q_d(t)`` from inverse kinematics.

    The desired joint trajectory comes from the controller's kinematic model::

        q_d = IK(X_d(t)),   q̇_d = Ĵ(q_d)⁻¹ Ẋ_d,   q̈_d = Ĵ(q_d)⁻¹ (Ẍ_d − J̇q̇_d)

    (:meth:`RobotModel.inverse_kinematics`, warm-started from the last
    solution).  With ``Ĵ_φ = N Ĵ(q)`` and the joint-space projector
    ``Q = I − Ĵ_φᵀ(Ĵ_φ Ĵ_φᵀ)⁻¹ Ĵ_φ`` (paper eq. 6)::

        Δq = q − q_d,   Δq̇ = q̇ − q̇_d,   ΔF = ∫(λ − λ_d) dt
        S_p  = Q (Δq̇ + α Δq),   S_dp = S_p(t₀) e^{−κ_p (t−t₀)},   S_qp = S_p − S_dp
        S_qf = ΔF − ΔF(t₀) e^{−κ_f (t−t₀)},   S_vf = S_qf + γ_F ∫ sw(S_qf)
        q̇_r = Q (q̇_d − α Δq + S_dp − γ_p ∫ sw(S_qp)) + β Ĵ_φᵀ S_vf
        Ŝ   = q̇ − q̇_r
        τ   = −K_d Ŝ + Ĵ_φᵀ(−λ_d + η ΔF) + γ_F Ĵ_φᵀ(tanh(μ S_qf) + η ∫ sw(S_qf))

    ``S_p`` is projected with ``Q`` (the joint analogue of the tangent
    projection of ``docs/theory.md``, "Tangent projection").  ``X``, ``Ẋ`` are measured but the position
    loop closes on ``q``: with an inexact kinematic model, ``f(q_d) ≠ X_d`` and
    the arm tracks the wrong point, however good the loop is.  The cost of the
    inverse kinematics is counted: :attr:`ik_solves`, :attr:`ik_iterations`
    (Newton iterations) and :attr:`ik_time_s` since the last :meth:`reset`.

    The IK cache (one solution per time instant, the last one as the next
    guess) does not change the torque: each solution is converged to
    ``ik_tol``, so ``torque`` stays a function of ``(t, z, y)``.

    Units: ``α``, ``κ_p``, ``κ_f``, ``η`` [1/s]; ``γ_p`` [rad/s²]; ``γ_F`` [N];
    ``β`` [(rad/s)/(N·s)]; ``K_d`` [N·m·s/rad].  Defaults are the paper's gains.

    Internal states ``z = (∫ sw(S_qp), ΔF, ∫ sw(S_qf))``, sizes ``(n, r, r)``.

    Args:
        model: The controller's kinematic model (``Ĵ``, and ``f`` for the IK).
        surface: The known surface.
        reference: Desired path and force.
        alpha, Kd, eta, gamma_p, gamma_F, beta, kappa_p, kappa_f, mu: Gains as above.
        switching: ``"sign"``, ``"tanh"`` or ``"sat"`` inside the integrals.
        eps_p: Boundary-layer width for ``S_qp`` [rad/s] (smoothed switching).
        eps_f: Boundary-layer width for ``S_qf`` [N·s] (smoothed switching).
        ik_tol: Tolerance of the inverse kinematics [m].
        damping: ``d`` of the damped pseudo-inverse for a non-square ``Ĵ`` [m].

    Raises:
        ValueError: For an unknown switching, a negative gain, or a surface
            whose dimension differs from the task's.
        UnreachableTarget: (from :meth:`desired_joint`) if ``X_d(t)`` is out of
            the model's reach.
    """

    name = "joint_sliding_pid"
    gain_choices = {"switching": SWITCHING}
    needs_model = False
    needs_ik = True

    def __init__(self, model: RobotModel, surface: Surface, reference: Reference, *, alpha: float = 20.0,
                 Kd=150.0, eta: float = 10.0, gamma_p: float = 5.0, gamma_F: float = 4.0, beta: float = 2.0,
                 kappa_p: float = 10.0, kappa_f: float = 10.0, mu: float = 1.0, switching: str = "sign",
                 eps_p: float = 1e-3, eps_f: float = 1e-3, ik_tol: float = 1e-12, damping: float = 1e-6):
        check_surface(surface, model)
        if switching not in SWITCHING:
            raise ValueError(f"unknown switching {switching!r}; choose one of {', '.join(SWITCHING)}")
        check_non_negative(alpha=alpha, Kd=Kd, eta=eta, gamma_p=gamma_p, gamma_F=gamma_F, beta=beta,
                           kappa_p=kappa_p, kappa_f=kappa_f, mu=mu)
        self.model = model.copy()
        self.surface = surface
        self.reference = reference
        n, r = model.nv, surface.r
        self.n, self.m, self.r = n, model.m, r
        self.n_states = n + 2 * r
        self.alpha, self.eta, self.gamma_p, self.gamma_F, self.beta = map(float, (alpha, eta, gamma_p, gamma_F, beta))
        self.kappa_p, self.kappa_f, self.mu = float(kappa_p), float(kappa_f), float(mu)
        self.Kd = gain_matrix(Kd, n, "Kd")
        self.switching = switching
        self._sw_p = switching_function(switching, eps_p)
        self._sw_f = switching_function(switching, eps_f)
        self.ik_tol = float(ik_tol)
        self.damping = float(damping)
        self._ik = _CountingKinematics(self.model)
        self.t0 = 0.0
        self.S_p0 = np.zeros(n)
        self.dF0 = np.zeros(r)
        self._q_guess = None
        self._cache_t = None
        self._cache = None
        self.ik_solves = 0
        self.ik_iterations = 0
        self.ik_time_s = 0.0

    # -- inverse kinematics -----------------------------------------------------------

    def desired_joint(self, t: float):
        """``(q_d, q̇_d, q̈_d)`` at ``t`` from the inverse kinematics of ``X_d(t)``."""
        if t == self._cache_t:
            return self._cache
        d = self.reference.sample(t)
        start = time.perf_counter()
        calls = self._ik.position_calls
        q_d = RobotModel.inverse_kinematics(self._ik, d.X, self._q_guess, tol=self.ik_tol)
        self.ik_iterations += self._ik.position_calls - calls - 1
        self.ik_solves += 1
        J = self.model.jacobian(q_d)
        qdot_d = solve_or_pinv(J, d.Xdot, self.damping)
        kin = self.model.kinematics(q_d, qdot_d)
        qddot_d = solve_or_pinv(kin.J, d.Xddot - kin.Jdot_qdot, self.damping)
        self.ik_time_s += time.perf_counter() - start
        self._q_guess = q_d
        self._cache_t, self._cache = t, (q_d, qdot_d, qddot_d)
        return self._cache

    # -- pieces of the law -------------------------------------------------------------

    def constraint_projector(self, Jphi: np.ndarray) -> np.ndarray:
        """``Q = I − Ĵ_φᵀ(Ĵ_φ Ĵ_φᵀ)⁻¹ Ĵ_φ``, shape ``(n, n)``."""
        return np.eye(self.n) - Jphi.T @ np.linalg.solve(Jphi @ Jphi.T, Jphi)

    def _errors(self, t: float, y: Measurement):
        q_d, qdot_d, _ = self.desired_joint(t)
        Jphi = self.surface.normal_jacobian(y.X) @ self.model.jacobian(y.q)
        Q = self.constraint_projector(Jphi)
        dq = y.q - q_d
        S_p = Q @ ((y.v - qdot_d) + self.alpha * dq)
        S_dp = self.S_p0 * np.exp(-self.kappa_p * (t - self.t0))
        return dq, qdot_d, Jphi, Q, S_p, S_dp

    def nominal_reference(self, t: float, z: np.ndarray, y: Measurement):
        """``(q̇_r, Ĵ_φ, S_qf)``."""
        n, r = self.n, self.r
        I_p, dF, I_f = z[:n], z[n : n + r], z[n + r :]
        dq, qdot_d, Jphi, Q, S_p, S_dp = self._errors(t, y)
        S_qf = dF - self.dF0 * np.exp(-self.kappa_f * (t - self.t0))
        S_vf = S_qf + self.gamma_F * I_f
        qdot_r = Q @ (qdot_d - self.alpha * dq + S_dp - self.gamma_p * I_p) + self.beta * (Jphi.T @ S_vf)
        return qdot_r, Jphi, S_qf

    # -- Controller interface ------------------------------------------------------------

    def reset(self, t0: float, y0: Measurement) -> np.ndarray:
        """Solve the first IK from ``q(t₀)``, store ``S_p(t₀)``; return ``z(t₀) = 0``."""
        self.t0 = float(t0)
        self._q_guess = np.array(y0.q, dtype=float)
        self._cache_t = self._cache = None
        self.ik_solves, self.ik_iterations, self.ik_time_s = 0, 0, 0.0
        self.S_p0 = np.zeros(self.n)
        self.dF0 = np.zeros(self.r)
        *_, S_p, _ = self._errors(t0, y0)
        self.S_p0 = S_p.copy()
        return np.zeros(self.n_states)

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        n, r = self.n, self.r
        dF, I_f = z[n : n + r], z[n + r :]
        qdot_r, Jphi, S_qf = self.nominal_reference(t, z, y)
        lam_d = self.reference.sample(t).force
        S_hat = y.v - qdot_r
        return -self.Kd @ S_hat + Jphi.T @ (
            -lam_d + self.eta * dF + self.gamma_F * (np.tanh(self.mu * S_qf) + self.eta * I_f))

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``(sw(S_qp), λ − λ_d, sw(S_qf))``."""
        n, r = self.n, self.r
        dF = z[n : n + r]
        *_, S_p, S_dp = self._errors(t, y)
        S_qf = dF - self.dF0 * np.exp(-self.kappa_f * (t - self.t0))
        lam_d = self.reference.sample(t).force
        return np.concatenate((self._sw_p(S_p - S_dp), y.force - lam_d, self._sw_f(S_qf)))

    def parameters(self) -> dict:
        return {"alpha": self.alpha, "Kd": float(self.Kd[0, 0]), "eta": self.eta, "gamma_p": self.gamma_p,
                "gamma_F": self.gamma_F, "beta": self.beta, "kappa_p": self.kappa_p, "kappa_f": self.kappa_f,
                "mu": self.mu, "switching": self.switching, "ik_tol": self.ik_tol}


class _CountingKinematics:
    """The controller's model, seen through a counter of ``position`` calls.

    :meth:`RobotModel.inverse_kinematics` evaluates ``position`` once per Newton
    iteration plus once at the end; running it on this view counts the
    iterations without touching the model itself.
    """

    def __init__(self, model: RobotModel):
        self._model = model
        self.position_calls = 0

    def position(self, q: np.ndarray) -> np.ndarray:
        self.position_calls += 1
        return self._model.position(q)

    def __getattr__(self, name):
        return getattr(self._model, name)
