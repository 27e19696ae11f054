"""The package's own plant, stepped from Python: the engine's plant evaluation under a held torque.

:class:`EnginePlant` advances the constrained (or compliant) plant of
:mod:`sliding_force._core` by RK4 on the engine's evaluation
(``Plant.evaluate``: terms, then the KKT solve), with the same operations in the same
order as the compiled loop's sampled branch (``Loop::run``, ``Loop::step_rk4``): the
same stages, the same sums, ``q`` advanced by the arm's own ``integrate``.  Driving it
with a :class:`~sliding_force.sim.sampled_controller.SampledController` through
:func:`~sliding_force.plants.base.run_sampled` gives the engine's sampled run bit for
bit (``tests/test_sampled_controller.py``), one Python call per plant evaluation: a
check of the controller outside the engine, not a fast simulator.
"""

from __future__ import annotations

import numpy as np

from .base import Plant, Recorder, Sensed

__all__ = ["EnginePlant"]


class EnginePlant(Plant):
    """The engine's plant (rigid or compliant contact, friction, torque limits), RK4 from Python.

    Args:
        simulator: A :class:`~sliding_force.sim.simulator.Simulator` in sampled mode with the
            ``"rk4"`` integrator: its robot, surface, reference (for the record), steps,
            drift correction, plant options and divergence thresholds are used; its
            controller is not.
        q0: Initial configuration (made consistent, :meth:`Simulator.consistent_state`).
        v0: Initial joint velocity (default zero).

    Raises:
        ValueError: For continuous control, another integrator, or sensor options (the
            simulated sensor runs in the compiled loop only).
    """

    def __init__(self, simulator, q0, v0=None):
        from .. import _core

        sim = simulator
        if sim.control != "sampled":
            raise ValueError("EnginePlant steps a sampled loop: build the simulator with control='sampled'")
        if sim.integrator != "rk4":
            raise ValueError(f"EnginePlant integrates by RK4 (the engine's default); got {sim.integrator!r}")
        if sim.sensor_options.active:
            raise ValueError("the [sensor] noise, filters, encoders and delays run in the compiled loop only; "
                             "a SampledController reads the plant's state as given")
        self.sim = sim
        self.period = float(sim.period)
        self.dt = float(sim.dt)
        self.steps_per_sample = int(sim.steps_per_sample)
        self.steps_per_output = int(sim.steps_per_output)
        self._q0, self._v0 = sim.consistent_state(q0, v0)
        sim.plant_options.check_step(sim.robot, sim.surface, self._q0, sim.dt, sim.integrator)
        s = _core.surface(sim.surface)
        self._surface = s
        self._plant = _core.plant(sim.robot, sim.surface, sim.baumgarte, surface_handle=s, options=sim.plant_options)
        self._reference = _core.reference(sim.reference)
        effort = sim.plant_options.effort_limits(sim.robot) if sim.plant_options.active else None
        self._effort = None if effort is None else np.asarray(effort, dtype=float)
        self._rigid = sim.plant_options.contact == "rigid"
        self._integrate = self._plant_integrate(sim.robot)
        self.start()

    @classmethod
    def from_recipe(cls, recipe, *, built=None) -> EnginePlant:
        """The plant of ``recipe`` (its scenario, ``[sim]``, ``[plant]``), started at its ``q0``."""
        from ..sim.simulator import Simulator

        b = recipe.build() if built is None else built
        sc = b.scenario
        sim = Simulator(sc.robot, sc.surface, b.controller, sc.reference, **b.simulator_options)
        return cls(sim, sc.q0, sc.v0)

    @staticmethod
    def _plant_integrate(robot):
        """``q ⊕ dq`` as the engine's arm does it: ``q + dq`` on a vector space, ``pin.integrate`` otherwise."""
        if robot.nq == robot.nv:
            return lambda q, dq: q + dq
        return robot.integrate

    # -- Plant ------------------------------------------------------------------------------

    def start(self, t0: float = 0.0) -> None:
        self.t0 = float(t0)
        self.k = 0
        self.q = self._q0.copy()
        self.v = self._v0.copy()
        self.status = "ok"
        self._hold: np.ndarray | None = None  # the torque held and the law's state, from hold()
        self._z: np.ndarray | None = None
        self._first = None
        self.log = Recorder()

    @property
    def t(self) -> float:
        """Time now [s] (``t0 + k dt``, as the engine counts it)."""
        return self.t0 + self.k * self.dt

    def _eval(self, q, v, tau):
        return self._plant.evaluate(q, v, tau)

    def sense(self) -> Sensed:
        tau = self._hold if self._hold is not None else np.zeros(self.sim.robot.nv)
        e = self._eval(self.q, self.v, tau)  # the force under the torque still held
        return Sensed(self.t, self.q.copy(), self.v.copy(), e["X"], e["Xdot"], e["lam"] @ self._normal(e["X"]))

    def _normal(self, X):
        return np.asarray(self._surface.normal(X), dtype=float)

    def hold(self, tau, z) -> bool:
        tau = np.array(tau, dtype=float)
        if self._effort is not None:
            tau = np.clip(tau, -self._effort, self._effort)
        self._hold = tau
        self._z = z
        return self._stage()

    def _held(self) -> tuple[np.ndarray, np.ndarray]:
        """The torque and the law's state held (``ValueError`` before the first :meth:`hold`)."""
        if self._hold is None or self._z is None:
            raise ValueError("EnginePlant steps under a held torque: call hold(tau, z) (z: the controller's state) "
                             "before advance()")
        return self._hold, self._z

    def _stage(self) -> bool:
        """The evaluation at the current step, its record and the divergence check."""
        tau, z = self._held()
        self._first = e = self._eval(self.q, self.v, tau)
        if self.k % self.steps_per_output == 0:
            t = self.t
            X_d, Xdot_d, _, lam_d = self._reference.sample(t)
            self.log.add(t=t, q=self.q, v=self.v, X=e["X"], Xdot=e["Xdot"], X_d=X_d, Xdot_d=Xdot_d, lam=e["lam"],
                         lam_d=lam_d, tau=tau, phi=e["dist"], z=z, normal=self._normal(e["X"]))
        return self._check(e, tau, z)

    def _check(self, e, tau: np.ndarray, z: np.ndarray) -> bool:
        from ..sim.simulator import divergence_cause

        sim, v = self.sim, self.v
        finite = bool(np.isfinite(self.q.sum() + v.sum() + np.sum(z) + tau.sum() + e["a"].sum()))
        vmax = float(np.max(np.abs(v))) if v.size else 0.0
        dmax = float(np.max(np.abs(e["dist"]))) if self._rigid else 0.0
        lmin = float(np.min(e["lam"])) if self._rigid else 0.0
        cause = divergence_cause(finite, vmax, dmax, lmin, max_velocity=sim.max_velocity,
                                 max_constraint_error=sim.max_constraint_error,
                                 contact_tolerance=sim.contact_tolerance)
        if cause is not None:
            self.status = cause
        return cause is None

    def advance(self) -> bool:
        self._held()
        for i in range(self.steps_per_sample):
            self._rk4(self._first)
            self.k += 1
            if i + 1 < self.steps_per_sample and not self._stage():
                return False
        return True

    def _rk4(self, first) -> None:
        """``Loop::step_rk4`` under the held torque (the law's state is held: no ``z`` stages)."""
        dt, h2 = self.dt, 0.5 * self.dt
        q, v, hold, step = self.q, self.v, self._hold, self._integrate
        q2 = step(q, h2 * v)
        v2 = v + h2 * first["a"]
        s2 = self._eval(q2, v2, hold)
        q3 = step(q, h2 * v2)
        v3 = v + h2 * s2["a"]
        s3 = self._eval(q3, v3, hold)
        q4 = step(q, dt * v3)
        v4 = v + dt * s3["a"]
        s4 = self._eval(q4, v4, hold)
        s = dt / 6.0
        self.q = step(q, s * (v + 2.0 * v2 + 2.0 * v3 + v4))
        self.v = v + s * (first["a"] + 2.0 * s2["a"] + 2.0 * s3["a"] + s4["a"])

    def result(self, *, wall_time_s: float, info: dict):
        sim = self.sim
        meta = sim._info(sim.controller, (self.k * self.dt), self.t0)
        meta["engine"] = "python loop over the engine's plant"
        meta.update(info)
        return self.log.result(axes=sim.robot.axes_names, joint_names=sim.robot.joint_names, status=self.status,
                               wall_time_s=wall_time_s, info=meta)
