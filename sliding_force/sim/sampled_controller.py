"""The sampled controller outside the simulator: one call per control period, the state held inside.

A robot's control loop (1 kHz, joint encoders, a wrist force/torque sensor), a C++
loop or another physics engine calls the law as the engine's sampled mode runs it::

    ctrl = SampledController.from_recipe(recipe)
    ctrl.reset(t0, q, v, wrench, X=X, Xdot=Xdot)          # first measurement; z(t0)
    while running:                                         # every T_s
        tau = ctrl.step(t, q, v, wrench, X=X, Xdot=Xdot)   # send tau; hold it until the next call

At each call ``k ≥ 1`` the law's state advances by the forward-Euler step of the
zero-order hold, ``z_k = z_{k−1} + T_s ż_{k−1}`` (``ż`` held from the previous call),
then ``τ_k = τ(t_k, z_k, y_k)`` (eq. 19) and ``ż_k = ż(t_k, z_k, y_k)``; ``τ_k`` is
clipped to the torque limit.  ``y_k`` is what the sensors read at ``t_k``, under the
torque ``τ_{k−1}`` still applied: that is the engine's sampled loop
(:mod:`sliding_force._core`), and driven by the package's own plant
(:class:`sliding_force.plants.EnginePlant`) this class gives the engine's sampled run
bit for bit.

Measurements (``sensor.task_source`` of the recipe, :data:`TASK_SOURCES`):

* ``"tracker"`` (default; the paper's assumption): ``X`` and ``Ẋ`` come from an external
  tracker and are passed to :meth:`step` (a simulation passes the plant's true ones);
* ``"encoders"``: what an arm with joint encoders only knows, ``X̂ = f̂(q)`` and
  ``Ẋ̂ = ∂f̂/∂q q̇`` from the estimated model's forward kinematics (the model behind
  ``Ĵ``; :class:`~sliding_force.controllers.encoder_task.EncoderTaskMeasurement`, the
  engine's runs use the same); ``X`` and ``Ẋ`` need not be given.

The force is a wrench on the tool at the task frame, in the world frame (a force/torque
sensor's reading rotated into the world, ``(6,)`` as ``[f; m]``, or the task-axis force
``(m,)``): the law uses its normal component ``λ = n̂(X)ᵀ f`` (``n̂`` the surface's unit
outward normal at the measured ``X``; ``λ > 0`` when the surface pushes the tool out).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..controllers.base import Controller, Measurement
from ..controllers.encoder_task import EncoderTaskMeasurement
from .realism import TASK_SOURCES

if TYPE_CHECKING:
    from ..task.surfaces import Surface

__all__ = ["SampledController", "TASK_SOURCES"]


class SampledController:
    """A controller run at the period ``T_s``, holding its state ``z`` itself.

    Args:
        controller: Any :class:`~sliding_force.controllers.base.Controller`; a
            :class:`~sliding_force.controllers.CartesianSlidingPD` runs its compiled law.
        period: Control period ``T_s`` [s].
        surface: The known surface, for the normal of the wrench (default: the controller's).
        torque_limit: Effort limits ``|τ_i| ≤ τ_max,i`` [N·m or N], shape ``(n,)`` or a scalar;
            ``None``: no limit.
        task_source: ``"tracker"`` or ``"encoders"`` (module docstring).
        kinematics: The model whose forward kinematics gives ``X̂ = f̂(q)`` with
            ``"encoders"`` (default: the controller's model, the one behind ``Ĵ``).

    Raises:
        ValueError: For a non-positive period, an unknown task source, a surface or a
            limit of the wrong size, or ``"encoders"`` without a model.
    """

    def __init__(self, controller: Controller, period: float, *, surface: Surface | None = None,
                 torque_limit=None, task_source: str = "tracker", kinematics=None):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"the control period must be a finite number > 0 [s]; got {period!r}")
        if isinstance(controller, EncoderTaskMeasurement):  # a recipe's controller with task_source "encoders"
            task_source, kinematics = "encoders", kinematics or controller.kinematics_model
            controller = controller.controller
        if task_source not in TASK_SOURCES:
            raise ValueError(f"task_source is {task_source!r}; choose one of {', '.join(TASK_SOURCES)}")
        self.controller = controller
        self.period = float(period)
        surface = surface if surface is not None else getattr(controller, "surface", None)
        if surface is None:
            raise ValueError("give the surface (surface=...): the controller has none, and the wrench's normal "
                             "component needs it")
        self.surface: Surface = surface
        self.task_source = task_source
        model = kinematics if kinematics is not None else getattr(controller, "model", None)
        if task_source == "encoders" and model is None:
            raise ValueError("task_source 'encoders' needs the model whose forward kinematics gives X-hat "
                             "(kinematics=...); the controller has none")
        self.kinematics = model
        self._encoders = EncoderTaskMeasurement(controller, model) if task_source == "encoders" else None
        self.m = int(self.surface.dim)
        self.r = int(self.surface.r)
        n = int(getattr(controller, "n", model.nv if model is not None else 0))
        self.torque_limit: np.ndarray | None = None
        if torque_limit is not None:
            lim = np.asarray(torque_limit, dtype=float)
            lim = np.full(n, float(lim)) if lim.ndim == 0 else lim.reshape(-1)
            if lim.shape != (n,) or not np.all(lim > 0):
                raise ValueError(f"torque_limit must be positive, a scalar or shape ({n},); got {torque_limit!r}")
            self.torque_limit = lim
            self._neg_limit = -lim
        from ..task.surfaces import Plane

        # A plane's normal is constant: read once (the hot path then does one dot product).
        self._N = np.array(self.surface.normal_jacobian(np.zeros(self.m)), dtype=float) if type(
            self.surface) is Plane else None
        self._axes = tuple(model.axes) if model is not None else tuple(range(self.m))
        self._lam = np.zeros(self.r)
        self._zdot: np.ndarray | None = None
        self.z = np.zeros(int(controller.n_states))
        self.t: float | None = None  # time of the last call
        self._orientation = int(getattr(controller, "k", 0) or 0) > 0
        from ..controllers._common import CompiledBaseline
        from ..controllers.sliding_pd import CartesianSlidingPD

        self._law = None
        if type(controller) is CartesianSlidingPD or (
                isinstance(controller, CompiledBaseline) and "compiled_law" in type(controller).__dict__):
            self._law = controller.law
        # The compiled step (one call: z += T_s zdot, lambda, tau, zdot, the limit), when the law is the
        # compiled one and the measurement needs nothing from Python.
        self._compiled = None
        if self._law is not None and task_source == "tracker" and not self._orientation:
            from .. import _core

            if hasattr(_core.engine, "SampledLaw"):
                effort = np.zeros(0) if self.torque_limit is None else self.torque_limit
                self._compiled = _core.engine.SampledLaw(self._law, _core.surface(self.surface), self.period,
                                                         effort, [int(a) for a in self._axes])

    # -- construction ------------------------------------------------------------------

    @classmethod
    def from_recipe(cls, recipe, *, built=None) -> SampledController:
        """The recipe's controller at its ``sim.period``, with its plant's torque limit and ``sensor.task_source``.

        Args:
            recipe: A :class:`~sliding_force.recipe.Recipe`.
            built: Its objects already built (:meth:`Recipe.build`), to share the controller.
        """
        b = recipe.build() if built is None else built
        robot = b.scenario.robot
        effort = recipe.plant.effort_limits(robot) if recipe.plant.active else None
        return cls(b.controller, recipe.sim.period, surface=b.scenario.surface, torque_limit=effort,
                   task_source=getattr(recipe.sensor, "task_source", "tracker"), kinematics=b.estimate_model)

    # -- the loop ------------------------------------------------------------------------

    def normal_force(self, X: np.ndarray, wrench) -> np.ndarray:
        """``λ = n̂(X)ᵀ f`` [N], shape ``(r,)``: the wrench's normal component at ``X``.

        Raises:
            ValueError: If the wrench is neither ``(6,)`` nor ``(m,)``.
        """
        return np.array(self._normal_force(X, wrench))

    def _normal_force(self, X, wrench) -> np.ndarray:
        """:meth:`normal_force` in a buffer of this object (overwritten by the next call)."""
        w = np.asarray(wrench, dtype=float).reshape(-1)
        if w.shape[0] == self.m:
            f = w
        elif w.shape[0] == 6:
            f = w[list(self._axes)]
        else:
            raise ValueError(f"the wrench has {w.shape[0]} entries; give the force/torque reading [f; m] (6,) in "
                             f"the world frame, or the force along the task axes ({self.m},)")
        N = self._N if self._N is not None else self.surface.normal_jacobian(X)
        return np.dot(N, f, out=self._lam) if self._N is not None else N @ f

    def measurement(self, t: float, q, v, wrench, X=None, Xdot=None, R=None, omega=None) -> Measurement:
        """What the law reads at ``t``: the task position from the chosen source and ``λ`` from the wrench.

        Raises:
            ValueError: With ``"tracker"`` and no ``X``/``Xdot`` (or no ``R``/``omega`` for an
                orientation channel), or for a wrench of the wrong size.
        """
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if self._encoders is not None:
            y = self._encoders.measured(Measurement(t, q, v, _UNREAD, _UNREAD, _UNREAD, R, omega))
            return y._replace(force=self.normal_force(y.X, wrench))
        if X is None or Xdot is None:
            raise ValueError("task_source 'tracker' reads X and Xdot from an external tracker: pass X= and Xdot= "
                             "(or use task_source='encoders', X-hat from the model's forward kinematics)")
        if self._orientation and (R is None or omega is None):
            raise ValueError("this controller has an orientation channel: pass R= (3 x 3) and omega= (3,)")
        X = np.asarray(X, dtype=float)
        return Measurement(t, q, v, X, np.asarray(Xdot, dtype=float), self.normal_force(X, wrench), R, omega)

    def reset(self, t: float, q, v, wrench, *, X=None, Xdot=None, R=None, omega=None) -> np.ndarray:
        """Start at ``t`` [s] from the first measurement (before any torque): ``z(t₀)``.

        The first :meth:`step` follows at the same ``t`` (the first sample).
        """
        if self._compiled is not None:
            if X is None or Xdot is None:
                raise ValueError(_NEED_X)
            self.z = self._compiled.reset(float(t), *_arrays(q, v, X, Xdot, wrench))
            self.t = None
            return self.z
        y = self.measurement(float(t), q, v, wrench, X, Xdot, R, omega)
        self.z = np.array(self.controller.reset(float(t), y), dtype=float).reshape(-1)
        self._zdot = None
        self.t = None
        return self.z

    def step(self, t: float, q, v, wrench, *, X=None, Xdot=None, R=None, omega=None) -> np.ndarray:
        """One sample at ``t`` [s]: ``z += T_s ż`` (after the first), then ``τ`` [N·m], shape ``(n,)``.

        ``wrench`` is the sensor's reading under the torque still held.  ``z`` advances by
        ``T_s`` per call, as the engine's sampled law does, whatever the spacing of ``t``.

        With a compiled law (``CartesianSlidingPD`` or a compiled baseline, read from a tracker) the whole step is
        one call into the engine and ``τ`` is a read-only view of its buffer, overwritten by the
        next call: copy it to keep it.

        Raises:
            ValueError: As :meth:`measurement`.
        """
        compiled = self._compiled
        if compiled is not None:  # the whole step in the engine
            try:
                return compiled.step(t, q, v, X, Xdot, wrench)
            except TypeError:  # arrays of another dtype or layout, or no X / Xdot
                if X is None or Xdot is None:
                    raise ValueError(_NEED_X) from None
                return compiled.step(t, *_arrays(q, v, X, Xdot, wrench))
        if self._zdot is not None:
            self._zdot *= self.period
            self.z += self._zdot
        law = self._law
        if law is not None and self.task_source == "tracker" and not self._orientation:
            if X is None or Xdot is None:
                raise ValueError(_NEED_X)
            lam = self._normal_force(X, wrench)
            z = self.z
            tau = law.torque(t, z, q, v, X, Xdot, lam)
            self._zdot = law.state_derivative(t, z, q, v, X, Xdot, lam)
        else:
            y = self.measurement(t, q, v, wrench, X, Xdot, R, omega)
            tau = np.array(self.controller.torque(t, self.z, y), dtype=float)
            self._zdot = np.array(self.controller.state_derivative(t, self.z, y), dtype=float)
        if self.torque_limit is not None:
            np.clip(tau, self._neg_limit, self.torque_limit, out=tau)
        self.t = t
        return tau


_NEED_X = ("task_source 'tracker' reads X and Xdot from an external tracker: pass X= and Xdot= "
           "(or use task_source='encoders', X-hat from the model's forward kinematics)")


#: The fields of a measurement not read yet (X, Xdot: the encoders' forward kinematics fills them; the force,
#: from the wrench at that X, follows).
_UNREAD = np.empty(0)
_UNREAD.flags.writeable = False


def _arrays(*xs):
    return tuple(np.ascontiguousarray(x, dtype=float).reshape(-1) for x in xs)
