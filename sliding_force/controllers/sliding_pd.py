"""The paper's Cartesian sliding PD force-position controller (eqs. 9-19).

Parra-Vega et al., "Cartesian sliding PD force-position control for constrained
robots under Jacobian uncertainty", IFAC 2005, in the reading of ``docs/theory.md``
("The law as implemented").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .._linalg import solve
from ..model.robot import RobotModel
from ..task.reference import Reference
from ..task.surfaces import Surface
from .base import SWITCHING, Controller, Measurement, switching_function

__all__ = ["CartesianSlidingPD", "READINGS"]

READINGS = ("task", "joint")


class CartesianSlidingPD(Controller):
    r"""Cartesian sliding PD force-position control under Jacobian uncertainty.

    Errors ``ΔX = X − X_d``, ``ΔẊ = Ẋ − Ẋ_d``, ``ΔF = ∫(λ − λ_d)``.  Position
    channel (eq. 10)::

        S_p  = ΔẊ + α ΔX                      (Q_X S_p with tangent projection)
        S_dp = S_p(t₀) e^{−κ_p (t − t₀)}
        S_qp = S_p − S_dp
        v_p  = Ẋ_d − α ΔX + S_dp − γ_p ∫ sw(S_qp)     (Q_X v_p with tangent projection)

    Force channel (eqs. 9, 14)::

        S_qf = ΔF − ΔF(t₀) e^{−κ_f (t − t₀)}
        S_vf = S_qf + γ_F ∫ sw(S_qf)

    Nominal reference (eq. 15), in one of two readings (``docs/theory.md``, "Readings of eq. 15")::

        "joint" (a, literal):  q̇_r = Q Ĵ⁻¹ v_p + β Ĵ_φᵀ S_vf,  Q = I − Ĵ_φᵀ(Ĵ_φ Ĵ_φᵀ)⁻¹ Ĵ_φ
        "task"  (b):           q̇_r = Ĵ⁻¹ (v_p + β J_φXᵀ S_vf)

    and the torque (eq. 19, ``J_{φ+}`` read as ``J_φ``)::

        Ŝ = q̇ − q̇_r
        τ = −K_d Ŝ + Ĵ_φᵀ(−λ_d + η ΔF) + γ_F Ĵ_φᵀ (tanh(μ S_qf) + η ∫ sw(S_qf))

    ``sw`` is ``sign`` in the paper; a boundary layer (``tanh`` or ``sat``) is
    offered (``docs/theory.md``, "Boundary layers").  The controller knows the surface and an estimate
    ``Ĵ`` of the Jacobian only, so every joint-space constraint Jacobian in the
    law is the estimate ``Ĵ_φ = J_φX Ĵ`` (the paper writes ``J_φ``; it does not
    say which one a controller without ``J`` would use).  ``X`` and ``Ẋ`` are
    measured.  No ``H``, ``C``, ``g`` and no inverse kinematics are used.

    Tangent projection (``docs/theory.md``, "Tangent projection"; on by default): on the surface the normal
    parts of ``ΔX`` and ``ΔẊ`` are solver residue, and ``∫ sgn(S_qp)`` winds up
    along the normal.  With ``tangent_projection=True``, ``S_p`` and ``v_p`` are
    projected with ``Q_X``, so the position channel acts only in the tangent
    plane; ``False`` gives the paper's plain form.

    Redundant arms (``n > m``): ``Ĵ⁻¹`` is the damped pseudo-inverse
    ``Ĵᵀ(Ĵ Ĵᵀ + d² I)⁻¹``; ``−K_null (I − Ĵ⁺Ĵ) q̇`` damps the null space, and
    the nominal reference gets the null-space posture term
    ``q̇_r ← q̇_r − k_n (I − Ĵ⁺Ĵ)(q ⊖ q_ref)`` (``q_ref``: the configuration at
    :meth:`reset` unless given), so that ``−K_d Ŝ`` holds a posture.  Damping
    alone leaves the self-motion free: gravity, which the law does not
    compensate, drifts it (``sims/null_space_20s.py``: 0.06 → 0.09 rad per
    path period over 20 s for the 3-DOF planar arm without it, 1e-7 rad with
    ``k_n = 5``).  It uses ``Ĵ`` and ``q`` only: the law stays model-free.
    Neither term exists for a square arm.

    Internal states ``z = (∫ sw(S_qp), ΔF, ∫ sw(S_qf))``, sizes ``(m, r, r)``.

    Args:
        jacobian_model: The controller's model; its Jacobian is ``Ĵ``
            (see :mod:`sliding_force.model.uncertainty`).  Used for nothing else.
        surface: The known surface.
        reference: Desired path and force.
        alpha: ``α`` [1/s] (paper: 20).
        Kd: ``K_d`` [N·m·s/rad], scalar or ``(n, n)`` SPD (paper: 150 I).
        eta: ``η`` [1/s] (paper: 10).
        gamma_p: ``γ_p`` [m/s²] (paper: 5).
        gamma_F: ``γ_F`` [N] (paper: 4).
        beta: ``β`` [(rad/s)/(N·s)] (paper: 2).
        kappa_p: ``κ_p`` [1/s], not given in the paper (default 10).
        kappa_f: ``κ_f`` [1/s], not given in the paper (default 10).
        mu: ``μ`` [1/(N·s)] in ``tanh(μ S_qf)``, not given in the paper (default 1).
        switching: ``"sign"`` (paper), ``"tanh"`` or ``"sat"``.
        eps_p: Boundary-layer width for ``S_qp`` [m/s] (smoothed switching only).
        eps_f: Boundary-layer width for ``S_qf`` [N·s] (smoothed switching only).
        reading: ``"joint"`` (default) or ``"task"`` (see above).  Measured on the
            paper's task (``sims/paper_table.py``, README): with ``sign``
            switching, continuous control and 25 % error, "joint" leaves a
            force RMS error of 0.30-0.33 N and "task" 0.39-0.55 N; "task" has a
            force-loop gain about 10x higher (:mod:`sliding_force.analysis.force_loop`),
            so it needs a control period 10x shorter when sampled.
        tangent_projection: Project the position channel on the tangent plane.
        damping: ``d`` of the damped pseudo-inverse [m]; 0 uses the exact inverse
            for a square ``Ĵ``.
        null_damping: ``K_null`` [N·m·s/rad] (redundant arms only).
        posture_gain: ``k_n`` [1/s] of the null-space posture (redundant arms only).
        posture: ``q_ref``, shape ``(nq,)``; default: ``q`` at :meth:`reset`.

    Raises:
        ValueError: For an unknown ``switching`` or ``reading``, a surface whose
            dimension differs from the task's, or non-positive widths.
    """

    name = "sliding_pd"
    gain_choices = {"switching": SWITCHING, "reading": READINGS}
    needs_model = False
    needs_ik = False

    def __init__(
        self,
        jacobian_model: RobotModel,
        surface: Surface,
        reference: Reference,
        *,
        alpha: float = 20.0,
        Kd: float | np.ndarray = 150.0,
        eta: float = 10.0,
        gamma_p: float = 5.0,
        gamma_F: float = 4.0,
        beta: float = 2.0,
        kappa_p: float = 10.0,
        kappa_f: float = 10.0,
        mu: float = 1.0,
        switching: str = "sign",
        eps_p: float = 1e-3,
        eps_f: float = 1e-3,
        reading: str = "joint",
        tangent_projection: bool = True,
        damping: float = 0.0,
        null_damping: float = 10.0,
        posture_gain: float = 5.0,
        posture=None,
    ):
        if reading not in READINGS:
            raise ValueError(f"unknown reading {reading!r} of eq. 15; choose 'task' or 'joint'")
        if switching not in SWITCHING:
            raise ValueError(f"unknown switching {switching!r}; choose one of {', '.join(SWITCHING)}")
        if surface.dim != jacobian_model.m:
            raise ValueError(
                f"the surface lives in {surface.dim}-D task space but the task has {jacobian_model.m} axes "
                f"({jacobian_model.axes_names}); give the surface in task coordinates"
            )
        self.model = jacobian_model
        self.surface = surface
        self.reference = reference
        n, m, r = jacobian_model.nv, jacobian_model.m, surface.r
        self.n, self.m, self.r = n, m, r
        self.n_states = m + 2 * r
        self.alpha = float(alpha)
        self.Kd = np.asarray(Kd, dtype=float) * (np.eye(n) if np.ndim(Kd) == 0 else 1.0)
        if self.Kd.shape != (n, n):
            raise ValueError(f"Kd must be a scalar or ({n}, {n}); got shape {self.Kd.shape}")
        self.eta = float(eta)
        self.gamma_p = float(gamma_p)
        self.gamma_F = float(gamma_F)
        self.beta = float(beta)
        self.kappa_p = float(kappa_p)
        self.kappa_f = float(kappa_f)
        self.mu = float(mu)
        self.switching = switching
        self.eps_p = float(eps_p)
        self.eps_f = float(eps_f)
        self._sw_p = switching_function(switching, eps_p)
        self._sw_f = switching_function(switching, eps_f)
        self.reading = reading
        self.tangent_projection = bool(tangent_projection)
        self.damping = float(damping)
        self.null_damping = float(null_damping)
        if not posture_gain >= 0:
            raise ValueError(f"posture_gain must be >= 0 [1/s]; got {posture_gain}")
        self.posture_gain = float(posture_gain)
        self._fixed_posture = posture is not None
        if posture is not None:
            posture = np.asarray(posture, dtype=float)
            if posture.shape != (jacobian_model.nq,):
                raise ValueError(f"posture has shape {posture.shape}; the arm has nq = {jacobian_model.nq}")
        self.posture = posture
        self.redundant = n > m
        self._damp2 = self.damping**2 * np.eye(m)
        self._eye_n = np.eye(n)
        self._zdot = np.zeros(self.n_states)
        # Set by reset():
        self.t0 = 0.0
        self.S_p0 = np.zeros(m)
        self.dF0 = np.zeros(r)

    @property
    def force_integral_index(self) -> int:
        """Index of ``ΔF`` in the states ``z`` (see :mod:`sliding_force.analysis.force_loop`)."""
        return self.m

    # -- pieces of the law (public so that tests can check each) ----------------------

    def split_states(self, z: np.ndarray):
        """``(∫sw(S_qp), ΔF, ∫sw(S_qf))`` views of ``z``."""
        m, r = self.m, self.r
        return z[:m], z[m : m + r], z[m + r :]

    def position_surface(self, t: float, y: Measurement):
        """``(S_p, S_dp, S_qp, ΔX, Q_X)`` at ``t``: eq. 10 and its sliding surfaces."""
        d = self.reference.sample(t)
        dX = y.X - d.X
        S_p = (y.Xdot - d.Xdot) + self.alpha * dX
        Q_X = self.surface.tangent_projector(y.X)
        if self.tangent_projection:
            S_p = Q_X @ S_p
        S_dp = self.decaying_surface(t)
        return S_p, S_dp, S_p - S_dp, dX, Q_X

    def decaying_surface(self, t: float) -> np.ndarray:
        """``S_dp = S_p(t₀) e^{−κ_p (t − t₀)}`` (eq. 10)."""
        return self.S_p0 * math.exp(-self.kappa_p * (t - self.t0))

    def force_surface(self, t: float, dF: np.ndarray) -> np.ndarray:
        """``S_qf = ΔF − ΔF(t₀) e^{−κ_f (t − t₀)}`` (eq. 9's force sliding surface)."""
        return dF - self.dF0 * math.exp(-self.kappa_f * (t - self.t0))

    def inverse_jacobian(self, Jh: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``Ĵ⁻¹ x`` (square, undamped) or ``Ĵᵀ(Ĵ Ĵᵀ + d² I)⁻¹ x``."""
        if not self.redundant and self.damping == 0.0:
            return solve(Jh, x)
        return Jh.T @ solve(Jh @ Jh.T + self._damp2, x)

    def constraint_projector(self, Jphi: np.ndarray) -> np.ndarray:
        """Joint-space ``Q = I − J_φᵀ(J_φ J_φᵀ)⁻¹ J_φ`` (eq. 6), shape ``(n, n)``."""
        return self._eye_n - Jphi.T @ solve(Jphi @ Jphi.T, Jphi)

    def nominal_reference(self, t: float, z: np.ndarray, y: Measurement):
        """``(q̇_r, Ĵ, Ĵ_φ, S_qf)``: eq. 15 in the chosen reading."""
        m, r = self.m, self.r
        I_p, dF, I_f = z[:m], z[m : m + r], z[m + r :]
        d = self.reference.sample(t)
        dX = y.X - d.X
        v_p = d.Xdot - self.alpha * dX + self.decaying_surface(t) - self.gamma_p * I_p
        if self.tangent_projection:
            v_p = self.surface.tangent_projector(y.X) @ v_p
        S_qf = self.force_surface(t, dF)
        S_vf = S_qf + self.gamma_F * I_f
        N = self.surface.normal_jacobian(y.X)
        Jh = self.model.jacobian(y.q)
        Jphi = N @ Jh
        if self.reading == "task":
            qdot_r = self.inverse_jacobian(Jh, v_p + self.beta * (N.T @ S_vf))
        else:
            qdot_r = self.constraint_projector(Jphi) @ self.inverse_jacobian(Jh, v_p) + self.beta * (Jphi.T @ S_vf)
        if self.redundant and self.posture_gain > 0:
            qdot_r = qdot_r + self.posture_velocity(y.q, Jh)
        return qdot_r, Jh, Jphi, S_qf

    def posture_velocity(self, q: np.ndarray, Jh: np.ndarray) -> np.ndarray:
        """``−k_n (I − Ĵ⁺Ĵ)(q ⊖ q_ref)`` [rad/s], shape ``(n,)`` (redundant arms)."""
        dq = pin.difference(self.model.model, self.posture, q)
        return -self.posture_gain * (self.null_space_projector(Jh) @ dq)

    def null_space_projector(self, Jh: np.ndarray) -> np.ndarray:
        """``I − Ĵ⁺Ĵ`` with the (damped) pseudo-inverse of :meth:`inverse_jacobian`, shape ``(n, n)``."""
        return self._eye_n - Jh.T @ solve(Jh @ Jh.T + self._damp2, Jh)

    # -- Controller interface ---------------------------------------------------------

    def reset(self, t0: float, y0: Measurement) -> np.ndarray:
        """Store ``t₀``, ``S_p(t₀)`` and ``ΔF(t₀) = 0``; return ``z(t₀) = 0``."""
        self.t0 = float(t0)
        if not self._fixed_posture:
            self.posture = np.array(y0.q, dtype=float)
        self.S_p0 = np.zeros(self.m)
        self.dF0 = np.zeros(self.r)
        S_p, *_ = self.position_surface(t0, y0)
        self.S_p0 = S_p.copy()
        return np.zeros(self.n_states)

    def torque(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """Eq. 19."""
        qdot_r, Jh, Jphi, S_qf = self.nominal_reference(t, z, y)
        m, r = self.m, self.r
        dF, I_f = z[m : m + r], z[m + r :]
        lam_d = self.reference.sample(t).force
        tau = self.Kd @ (qdot_r - y.v) + Jphi.T @ (
            self.eta * dF - lam_d + self.gamma_F * (np.tanh(self.mu * S_qf) + self.eta * I_f)
        )
        if self.redundant:
            tau -= self.null_damping * (self.null_space_projector(Jh) @ y.v)
        return tau

    def state_derivative(self, t: float, z: np.ndarray, y: Measurement) -> np.ndarray:
        """``(sw(S_qp), λ − λ_d, sw(S_qf))``."""
        m, r = self.m, self.r
        _, _, S_qp, _, _ = self.position_surface(t, y)
        S_qf = self.force_surface(t, z[m : m + r])
        out = self._zdot
        out[:m] = self._sw_p(S_qp)
        out[m : m + r] = y.force - self.reference.sample(t).force
        out[m + r :] = self._sw_f(S_qf)
        return out.copy()

    def parameters(self) -> dict:
        Kd = self.Kd
        return {
            "alpha": self.alpha, "Kd": float(Kd[0, 0]) if np.allclose(Kd, Kd[0, 0] * np.eye(self.n)) else Kd.tolist(),
            "eta": self.eta, "gamma_p": self.gamma_p, "gamma_F": self.gamma_F, "beta": self.beta,
            "kappa_p": self.kappa_p, "kappa_f": self.kappa_f, "mu": self.mu, "switching": self.switching,
            "eps_p": self.eps_p, "eps_f": self.eps_f, "reading": self.reading,
            "tangent_projection": self.tangent_projection,
            **({"null_damping": self.null_damping, "posture_gain": self.posture_gain} if self.redundant else {}),
        }
