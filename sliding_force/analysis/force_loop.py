"""Which control period a sampled controller tolerates: the force-loop gain.

On a rigid surface the contact force is algebraic in the torque: a change of
the controller's force integral ``ΔF`` changes ``λ`` at once, by
``∂λ/∂ΔF = −G``.  In continuous time ``ΔḞ = λ − λ_d`` then decays at rate
``G`` [1/s].  Sampled with period ``T_s`` and a force sensor that reads the
force under the torque still held (one sample of delay), the loop is::

    ΔF_{k+1} = ΔF_k − T_s G ΔF_{k−1}    ⇒    z² − z + T_s G = 0

whose roots stay inside the unit circle iff ``T_s G < 1``.  ``G`` is measured
here by a finite difference through the real plant (Pinocchio's constrained
dynamics) and the controller's own torque map, at one state; it is a local,
linear prediction (switching terms and the position loop come on top), to be
checked against simulation (``tests/test_analysis.py`` does, and the sweep's
stability map shows it over periods and gains).
"""

from __future__ import annotations

import numpy as np

from ..controllers.base import Controller, Measurement
from ..task.surfaces import joint_constraint

__all__ = ["force_loop_gain", "max_stable_period"]


def force_loop_gain(scenario, controller: Controller, *, t: float = 0.0, q=None, v=None, h: float = 1e-4) -> float:
    """``G = −∂λ/∂ΔF`` [1/s] of ``controller`` on ``scenario``'s plant at one state.

    Args:
        scenario: A :class:`~sliding_force.task.scenario.Scenario` (its true robot and surface).
        controller: A controller with a ``force_integral_index`` attribute: the
            index of ``ΔF`` in its states.
        t: Time of the state [s].
        q: Configuration (default: the scenario's start).
        v: Joint velocity (default: the scenario's start).
        h: Finite-difference step on ``ΔF`` [N·s].

    Raises:
        ValueError: If the controller does not say where ``ΔF`` is.
    """
    index = getattr(controller, "force_integral_index", None)
    if index is None:
        raise ValueError(f"{type(controller).__name__} has no force_integral_index: it has no force integral ΔF")
    robot = scenario.robot.copy()
    q = scenario.q0 if q is None else np.asarray(q, float)
    v = scenario.v0 if v is None else np.asarray(v, float)
    kin = robot.kinematics(q, v)
    _, Jphi, drift = joint_constraint(scenario.surface, kin.X, kin.Xdot, kin.J, kin.Jdot_qdot)
    y = Measurement(t, q, v, kin.X, kin.Xdot, scenario.reference.sample(t).force)
    z = np.asarray(controller.reset(t, y), dtype=float)

    def force(dF: float) -> float:
        zz = z.copy()
        zz[index] += dF
        robot.dynamics_terms(q, v)
        return float(robot.constrained_acceleration(controller.torque(t, zz, y), Jphi, drift)[1][0])

    return -(force(h) - force(-h)) / (2 * h)


def max_stable_period(gain: float) -> float:
    """Largest period [s] with ``T_s G < 1`` (one-sample sensor delay); ``inf`` if ``G ≤ 0``."""
    return float(1.0 / gain) if gain > 0 else float("inf")
