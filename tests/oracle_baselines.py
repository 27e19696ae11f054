"""The tests' oracle for the compiled classical baselines: their numpy statements.

Crocoddyl's pattern, as tests/oracle.py for the paper's law: the package runs each baseline in the
compiled engine (``sliding_force/_core/<law>.cpp``); these plain numpy re-implementations, moved
here from ``sliding_force/controllers/<law>.py`` when the engine took over (their docstrings, with
the equations and the sources, stay there), are what the compiled laws are checked against, and,
being Python controllers, they run through the engine's callbacks (the path a user's controller
takes).  Each class takes the package class's constructor arguments and keeps its public pieces;
the gains, their defaults and their checks are the package class's (its constructor, their one
home: :class:`_PackageGains`), the law is this file's own statement of it.
"""

from __future__ import annotations

import inspect
import time

import numpy as np

from sliding_force.controllers import (
    ConstrainedComputedTorque,
    FirstOrderSlidingMode,
    HybridPositionForce,
    ImpedanceControl,
    JointSlidingPID,
)
from sliding_force.controllers.base import Controller, Measurement, switching_function
from sliding_force.model.robot import RobotModel
from sliding_force.model.uncertainty import MultiplicativeJacobianError

__all__ = ["NumpyComputedTorque", "NumpyHybrid", "NumpyImpedance", "NumpyFirstOrderSMC", "NumpyJointSlidingPID",
           "solve_or_pinv"]



class _PackageGains(Controller):
    """An oracle built as its package class (``package``): ``cls(model, surface, reference, **gains)``.

    The package controller is constructed with the same arguments (so that its defaults and
    checks apply, and a bad gain raises its error) and its public attributes (the controller's
    own model copy, the surface, the reference, every gain in the package's encoding, sizes) are
    the oracle's.  The constructor's signature is the package's, so that the registry reads the
    same gains and defaults from an oracle class.  :meth:`setup` adds the oracle's own state.
    """

    package: type

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)

        def __init__(self, model, surface, reference, **gains):
            package = cls.package(model, surface, reference, **gains)
            self.__dict__.update({k: v for k, v in vars(package).items() if not k.startswith("_")})
            self.setup()

        __init__.__signature__ = inspect.signature(cls.package.__init__)
        cls.__init__ = __init__
        cls.gain_choices = getattr(cls.package, "gain_choices", {})

    def setup(self) -> None:
        """The oracle's own state after the package's gains (none by default)."""

    def parameters(self) -> dict:
        return self.package.parameters(self)


def solve_or_pinv(J: np.ndarray, x: np.ndarray, damping: float) -> np.ndarray:
    """``J⁻¹ x`` for a square ``J``, else ``Jᵀ(J Jᵀ + d² I)⁻¹ x``."""
    if J.shape[0] == J.shape[1]:
        return np.linalg.solve(J, x)
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), x)


class NumpyComputedTorque(_PackageGains):
    """The numpy statement of :class:`~sliding_force.controllers.ConstrainedComputedTorque` (its docstring has the law).

    With a multiplicative estimate ``Ĵ = (I + Δ) J`` (:class:`MultiplicativeJacobianError`) the law
    runs on ``Ĵ`` and, ``Δ`` being constant, ``Ĵ̇q̇ = (I + Δ) J̇q̇``, as the paper's law runs on that
    ``Ĵ``; the model's ``H``, ``C q̇ + g`` stay its own.
    """

    package = ConstrainedComputedTorque
    name = "computed_torque"
    needs_model = True
    needs_ik = False

    def estimate_kinematics(self, q: np.ndarray, v: np.ndarray):
        """``(Ĵ, Ĵ̇q̇)`` of the controller's model at ``(q, q̇)``."""
        kin = RobotModel.kinematics(self.model, q, v)
        if isinstance(self.model, MultiplicativeJacobianError):
            P = np.eye(self.m) + self.model.Delta
            return P @ kin.J, P @ kin.Jdot_qdot
        return kin.J, kin.Jdot_qdot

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
        J, Jdot_qdot = self.estimate_kinematics(y.q, y.v)
        rhs = self.task_acceleration(t, y) - Jdot_qdot
        qdd = solve_or_pinv(J, rhs, self.damping)
        Jphi = self.surface.normal_jacobian(y.X) @ J
        H = model.mass_matrix(y.q)
        return H @ qdd + model.nonlinear_effects(y.q, y.v) - Jphi.T @ self.force_command(t, z)

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``ΔḞ = λ − λ_d``."""
        return y.force - self.reference.sample(t).force


class NumpyHybrid(_PackageGains):
    """The numpy statement of :class:`~sliding_force.controllers.HybridPositionForce` (its docstring has the law)."""

    package = HybridPositionForce
    name = "hybrid"
    needs_model = False
    needs_ik = False

    def selection_matrix(self, X: np.ndarray) -> np.ndarray:
        """``S = I − Q_X``: the force-controlled directions at ``X``, shape ``(m, m)``."""
        return np.eye(self.m) - self.surface.tangent_projector(X)

    def task_force(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``F_p + F_f`` [N], shape ``(m,)``."""
        d = self.reference.sample(t)
        S = self.selection_matrix(y.X)
        P = np.eye(self.m) - S
        N = self.surface.normal_jacobian(y.X)
        I_e, dF = z[: self.m], z[self.m :]
        F_p = P @ (self.Kp @ (P @ (d.X - y.X)) + self.Kv @ (P @ (d.Xdot - y.Xdot)) + self.Ki @ I_e)
        F_f = S @ (-N.T @ (d.force - self.KF * dF))
        return F_p + F_f

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        tau = self.model.jacobian(y.q).T @ self.task_force(t, z, y)
        if self.gravity_compensation:
            tau = tau + self.model.gravity(y.q)
        return tau

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``(Q_X (X_d − X), λ − λ_d)``."""
        d = self.reference.sample(t)
        e_X = self.surface.tangent_projector(y.X) @ (d.X - y.X)
        return np.concatenate((e_X, y.force - d.force))


class NumpyImpedance(_PackageGains):
    """The numpy statement of :class:`~sliding_force.controllers.ImpedanceControl` (its docstring has the law)."""

    package = ImpedanceControl
    name = "impedance"
    needs_model = True
    needs_ik = False

    def virtual_target(self, t: float, X: np.ndarray):
        """``(X₀, Ẋ₀)`` at ``t``: ``X₀ = X_d − K⁻¹ Nᵀ λ_d`` [m], ``Ẋ₀ = Ẋ_d`` [m/s]."""
        d = self.reference.sample(t)
        N = self.surface.normal_jacobian(X)
        return d.X - np.linalg.solve(self.K, N.T @ d.force), d.Xdot

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        X0, Xdot0 = self.virtual_target(t, y.X)
        F = self.K @ (X0 - y.X) + self.D @ (Xdot0 - y.Xdot)
        tau = self.model.jacobian(y.q).T @ F
        if self.gravity_compensation:
            tau = tau + self.model.gravity(y.q)
        return tau


class NumpyFirstOrderSMC(_PackageGains):
    """The numpy statement of :class:`~sliding_force.controllers.FirstOrderSlidingMode` (its docstring has the law)."""

    package = FirstOrderSlidingMode
    name = "first_order_smc"
    needs_model = True
    needs_ik = False

    def sliding_variable(self, t: float, z: np.ndarray, y: Measurement):
        """``(Ŝ, Ĵ, Ĵ_φ, Q_X)``: ``Ŝ = q̇ − q̇_r`` and what the torque needs with it."""
        d = self.reference.sample(t)
        Q_X = self.surface.tangent_projector(y.X)
        N = self.surface.normal_jacobian(y.X)
        Jh = self.model.jacobian(y.q)
        Jphi = N @ Jh
        qdot_r = solve_or_pinv(Jh, Q_X @ (d.Xdot - self.alpha * (y.X - d.X)), self.damping) + self.beta * (Jphi.T @ z)
        return y.v - qdot_r, Jh, Jphi, Q_X

    def switching_torque(self, S_hat: np.ndarray, Jh: np.ndarray, Q_X: np.ndarray) -> np.ndarray:
        """``τ_sw``: ``−Ĵᵀ Q_X K_s sgn(Q_X Ĵ Ŝ)`` (tangent) or ``−K_s sgn(Ŝ)`` (joint) [N·m]."""
        if self.switching_space == "joint":
            return -self.Ks * np.sign(S_hat)
        return -Jh.T @ (Q_X @ (self.Ks * np.sign(Q_X @ (Jh @ S_hat))))

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        S_hat, Jh, Jphi, Q_X = self.sliding_variable(t, z, y)
        lam_d = self.reference.sample(t).force
        tau = -self.Kd @ S_hat + self.switching_torque(S_hat, Jh, Q_X) + Jphi.T @ (-lam_d + self.eta * z)
        if self.gravity_compensation:
            tau = tau + self.model.gravity(y.q)
        return tau

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``ΔḞ = λ − λ_d``."""
        return y.force - self.reference.sample(t).force


class NumpyJointSlidingPID(_PackageGains):
    """The numpy statement of :class:`~sliding_force.controllers.JointSlidingPID` (its docstring has the law)."""

    package = JointSlidingPID
    name = "joint_sliding_pid"
    needs_model = False
    needs_ik = True

    def setup(self) -> None:
        self._sw_p = switching_function(self.switching, self.eps_p)
        self._sw_f = switching_function(self.switching, self.eps_f)
        self._ik = _CountingKinematics(self.model)
        self.t0 = 0.0
        self.S_p0 = np.zeros(self.n)
        self.dF0 = np.zeros(self.r)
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
