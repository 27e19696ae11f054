"""Model-based constrained computed torque: the ideal reference baseline.

McClamroch & Wang, "Feedback stabilization and tracking of constrained robots",
IEEE TAC 33(5), 1988; Yoshikawa, "Dynamic hybrid position/force control of robot
manipulators", IEEE J. Robotics and Automation 3(5), 1987.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..model.robot import RobotModel
from ..task.reference import Reference
from ..task.surfaces import Surface
from ._common import CompiledBaseline, check_non_negative, check_surface
from .base import Measurement

__all__ = ["ConstrainedComputedTorque"]

# The compiled law's gains with their defaults (stated once, in sliding_force/_core/computed_torque.hpp).
_GAINS = _core.engine.ComputedTorqueGains()


class ConstrainedComputedTorque(CompiledBaseline):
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

    The law runs in the compiled engine (``sliding_force/_core/computed_torque.cpp``); its numpy
    statement is the tests' oracle (``tests/oracle_baselines.py``).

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

    def __init__(self, model: RobotModel, surface: Surface, reference: Reference, *, Kp: float = _GAINS.Kp,
                 Kv: float = _GAINS.Kv, KI: float = _GAINS.KI, damping: float = _GAINS.damping):
        check_surface(surface, model)
        check_non_negative(Kp=Kp, Kv=Kv, KI=KI)
        self.model = model.copy()
        self.surface = surface
        self.reference = reference
        self.Kp, self.Kv, self.KI = float(Kp), float(Kv), float(KI)
        self.damping = float(damping)
        self.n, self.m, self.r = model.nv, model.m, surface.r
        self.n_states = self.r

    def compiled_law(self, *, surface_handle=None, reference_handle=None):
        """The engine's computed torque with this controller's gains, on the model's ``H``, ``C``, ``g`` and ``Ĵ``.

        A multiplicative estimate's ``Ĵ = (I + Δ) J`` (and ``Ĵ̇q̇ = (I + Δ) J̇q̇``, ``Δ`` constant) is
        applied as the paper's law applies it; a model that overrides ``jacobian()`` otherwise gives
        no ``Ĵ̇q̇``, so the law keeps that model's own ``J``.
        """
        from .sliding_pd import _premultiplier

        pre = _premultiplier(self.model)
        return _core.engine.computed_torque(
            _core.arm(self.model), surface_handle or _core.surface(self.surface),
            reference_handle or _core.reference(self.reference), _core.fill(_core.engine.ComputedTorqueGains(), self),
            premultiply=np.zeros((0, 0)) if pre is None else pre)

    def task_acceleration(self, t: float, y: Measurement) -> np.ndarray:
        """``a_X = Q_X(Ẍ_d − K_v ΔẊ − K_p ΔX) − Nᵀ(N Nᵀ)⁻¹ J̇_φX Ẋ`` [m/s²]."""
        return self.pieces(t, np.zeros(self.r), y)["a_X"]

    def force_command(self, t: float, dF: np.ndarray) -> np.ndarray:
        """``λ_c = λ_d − K_I ΔF`` [N]."""
        return self.reference.sample(t).force - self.KI * dF

    def parameters(self) -> dict:
        return {"Kp": self.Kp, "Kv": self.Kv, "KI": self.KI, "model": self.model.name}

