"""A running simulation you advance, inspect and change: the compiled loop kept between calls.

:class:`Session` holds the engine's closed loop (``sliding_force._core._engine.Session``)
between calls, the way ``mj_step``, dm_control's ``Environment.step`` and Drake's
``Simulator.AdvanceTo`` do::

    s = Session(simulator, q0, duration=5.0)
    s.advance(1 / 60)                  # whole steps (sampled control: whole samples), GIL released
    s.state().lam                      # t, q, v, X, Xdot, lam, tau, z at the current instant
    s.apply_wrench([0.0, 20.0], 0.05)  # a push on the task frame
    s.advance()                        # to the end
    s.result()                         # a SimulationResult of everything so far

A whole run is a session advanced to its end (:meth:`Simulator.run` is that loop in one call), so
a session advanced in chunks of any size equals the one-call run bit for bit.  Changes (another
controller or reference, the sensor's noise, bias and delays, the plant's friction, a push) act
as :mod:`sliding_force.sim.events` describes: on every evaluation after the current instant.  This
class changes engine objects; :class:`sliding_force.Session` changes a recipe's keys (checked as
the recipe checks them), records each change as an event and saves the run.
"""

from __future__ import annotations

import copy
import math
import time as _time
from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..errors import SimulationDiverged, SimulationInterrupted
from . import engine_run
from .engine_run import whole_multiple as _whole_multiple
from .events import WRENCH, Event
from .integrators import FIXED_STEP
from .realism import PlantOptions, SensorOptions
from .result import SimulationResult
from .simulator import Simulator

if TYPE_CHECKING:
    from ..task.reference import Reference

__all__ = ["Session", "SessionState", "Event"]


@runtime_checkable
class _HasReference(Protocol):
    """A controller that keeps the reference it follows (the paper's law, its phase supervisor)."""

    reference: Reference


def _follows_reference(handle, controller) -> bool:
    """Whether the running law follows a new reference in place: the compiled sliding PD law (a compiled
    baseline is given a new controller instead, as a controller written in Python)."""
    from ..controllers._common import CompiledBaseline

    return not handle.is_python and not isinstance(controller, CompiledBaseline)


class SessionState(NamedTuple):
    """The current instant of a :class:`Session`.

    Attributes:
        t: Time [s].
        q: Joint positions, ``(nq,)``.
        v: Joint velocities, ``(n,)``.
        X: Task position, ``(m,)`` [m].
        Xdot: Task velocity, ``(m,)`` [m/s].
        lam: Contact force ``λ``, ``(r,)`` [N].
        tau: Applied torque, ``(n,)`` [N·m].
        z: The controller's states, ``(p,)``.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    X: np.ndarray
    Xdot: np.ndarray
    lam: np.ndarray
    tau: np.ndarray
    z: np.ndarray


class Session:
    """The closed loop of ``simulator`` from ``(q₀, q̇₀)``, advanced a chunk at a time.

    Args:
        simulator: The :class:`~sliding_force.sim.simulator.Simulator` (``rk4`` or ``midpoint``).
        q0: Initial configuration (made consistent, :meth:`Simulator.consistent_state`).
        v0: Initial joint velocity (default zero).
        duration: The run's end [s] from ``t0``; a whole multiple of ``dt``.
        t0: Initial time [s].
        on_failure: ``"raise"``: :meth:`advance` raises :class:`SimulationDiverged` when the run
            stops on a divergence; ``"return"``: it returns, and :attr:`status` names the cause.
        consistency_tolerance: See :meth:`Simulator.consistent_state`.

    Raises:
        ValueError: For a scipy integrator (a session runs in the compiled loop), a bad duration or
            ``on_failure``, or a compliant wall unstable at this step.
        InconsistentInitialState: If the start cannot be made consistent.
    """

    def __init__(self, simulator: Simulator, q0, v0=None, duration: float = 5.0, *, t0: float = 0.0,
                 on_failure: str = "raise", consistency_tolerance: float = 1e-3):
        from .. import _core

        if simulator.integrator not in FIXED_STEP:
            raise ValueError(f"a session runs in the compiled loop: use integrator "
                             f"{' or '.join(repr(i) for i in FIXED_STEP)} (not {simulator.integrator!r})")
        if on_failure not in ("raise", "return"):
            raise ValueError(f"on_failure must be 'raise' or 'return'; got {on_failure!r}")
        wall0 = _time.perf_counter()
        sim = simulator
        self.simulator = sim
        self.on_failure = on_failure
        self.t0 = float(t0)
        self.duration = float(duration)
        self.n_steps = _whole_multiple(duration, sim.dt, "duration")
        q, v = sim.consistent_state(q0, v0, tolerance=consistency_tolerance)
        sim.plant_options.check_step(sim.robot, sim.surface, q, sim.dt, sim.integrator)
        plant, ctrl, ref = engine_run.handles(sim)
        self._surface_handle = _core.surface(sim.surface)
        self._label = engine_run._engine_label(ctrl, sim)
        self._ctrl = ctrl
        self._compiled = _follows_reference(ctrl, sim.controller)
        self._shares_reference = engine_run._shares(sim.controller, "reference", sim.reference)
        self._engine = _core.engine.Session(plant, ctrl, ref, q, v, engine_run.run_config(sim, self.n_steps, t0),
                                            observer=sim.observer)
        self._step_every = sim.steps_per_sample if sim.control == "sampled" else 1
        robot = sim.robot
        sizes = (robot.nq, robot.nv, robot.m, robot.m, sim.surface.r, robot.nv, ctrl.n_states)
        ends = np.cumsum((1, *sizes))
        self._state_slices = tuple(zip(ends[:-1].tolist(), ends[1:].tolist()))
        self._exception = None  # a Python callback's exception that stopped the run
        self._asked = 0.0  # seconds asked of advance(seconds) so far: chunks add up without drift
        self._wall = _time.perf_counter() - wall0
        self._raise_if_stopped()

    # -- time -------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """The current time [s]."""
        return self._engine.t

    @property
    def step(self) -> int:
        """The current step ``k`` (``t = t0 + k dt``)."""
        return self._engine.k

    @property
    def takes_reference_in_place(self) -> bool:
        """Whether the running controller follows :meth:`replace_reference` by itself (the compiled law sharing
        the simulator's reference); otherwise give the controller that follows the new reference."""
        return self._compiled and self._shares_reference

    @property
    def running(self) -> bool:
        """Neither at the end nor stopped (divergence, numerical failure, interrupt)."""
        return self._engine.running

    @property
    def status(self) -> str:
        """``"ok"`` or the cause that stopped the run (as :attr:`SimulationResult.status`)."""
        out = self._engine.status
        return out if out in ("ok", "interrupted") else self.result().status

    def advance(self, seconds: float | None = None, *, steps: int | None = None) -> int:
        """Go on from where the session stands.

        ``advance(seconds)`` goes to the last whole step (sampled control: whole control sample)
        not after the time asked in all so far, so that chunks of 1/60 s add up without drift;
        ``advance(steps=n)`` goes ``n`` steps; ``advance()`` goes to the end.  Stops early at the
        run's end or when it stops.  The GIL is released; Ctrl-C stops the run as in
        :meth:`Simulator.run`.

        Returns:
            The steps taken.

        Raises:
            ValueError: For a negative or non-finite ``seconds``, or ``steps`` not a whole number >= 0.
            SimulationInterrupted: On Ctrl-C or SIGTERM, with the partial run.
            SimulationDiverged: If the run stops on a divergence (``on_failure="raise"``).
        """
        return self.advance_to_step(self.target_step(seconds, steps=steps))

    def target_step(self, seconds: float | None = None, *, steps: int | None = None) -> int:
        """The step :meth:`advance` with these arguments goes to (and counts the time asked).

        Raises:
            ValueError: As :meth:`advance`.
        """
        k = self._engine.k
        if steps is not None and seconds is not None:
            raise ValueError("give seconds or steps, not both")
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
                raise ValueError(f"steps must be a whole number >= 0; got {steps!r}")
            target = k + int(steps)
            self._asked = max(self._asked, target * self.simulator.dt)
        elif seconds is None:
            target = self.n_steps
        else:
            if isinstance(seconds, bool) or not (isinstance(seconds, (int, float, np.floating, np.integer))
                                                 and math.isfinite(seconds) and seconds >= 0):
                raise ValueError(f"advance takes a finite number of seconds >= 0; got {seconds!r}")
            self._asked = max(self._asked, k * self.simulator.dt) + float(seconds)
            target = int(math.floor(self._asked / self.simulator.dt + 1e-9))
            target -= target % self._step_every
        return max(k, min(target, self.n_steps))

    def advance_to_step(self, k: int) -> int:
        """Go on to step ``k`` (``t = t0 + k dt``); nothing if the session stands there or later."""
        return self._advance(max(0, int(k) - self._engine.k))

    def _advance(self, n: int) -> int:
        wall0 = _time.perf_counter()
        observer = self.simulator.observer
        taken = self._engine.advance(n, observer) if n else 0
        self._wall += _time.perf_counter() - wall0
        self._raise_if_stopped()
        return taken

    def _raise_if_stopped(self) -> None:
        status = self._engine.status
        if status == "ok":
            return
        result = self.result()
        if result.status == "interrupted":
            raise SimulationInterrupted(self.t, result)
        if self.on_failure == "raise":
            raise SimulationDiverged(self.t, result.status, result)

    # -- looking ------------------------------------------------------------------------------

    def state(self) -> SessionState:
        """The current instant: time, state and the evaluation at it (views of one fresh array)."""
        x = self._engine.state()
        return SessionState(float(x[0]), *(x[a:b] for a, b in self._state_slices))

    def result(self) -> SimulationResult:
        """A :class:`~sliding_force.sim.result.SimulationResult` of everything so far."""
        out = self._engine.log()
        if out["exception"] is not None:  # handed over once by the engine: kept here
            self._exception = out["exception"]
        out["exception"] = self._exception
        if engine_run._has_phases(self.simulator):
            out["phase_switches"] = engine_run.phase_switches(self._ctrl)
        result, _ = engine_run._result(self.simulator, out, self.t - self.t0, self.t0, self._wall, self._label)
        return result

    # -- changing -------------------------------------------------------------------------------

    def replace_controller(self, controller) -> None:
        """Drive the rest of the run with ``controller`` (as many states as the running one).

        The compiled law keeps the run's start (``t0``, ``S_p(t0)``, the posture, ``S_o(t0)``); a
        controller written in Python is reset at the run's first measurement.  The loop's ``z``
        goes on unchanged.

        Raises:
            ValueError: If the controller's states or orientation channel differ.
        """
        from .. import _core

        sim = self.simulator
        shares = engine_run._shares(controller, "reference", sim.reference)
        handle = _core.controller(controller, surface_handle=self._surface_handle if engine_run._shares(
            controller, "surface", sim.surface) else None)
        self._engine.set_controller(handle)
        self._ctrl, self._compiled, self._shares_reference = handle, _follows_reference(handle, controller), shares
        sim.controller = controller
        self._engine.refresh()

    def set_gain(self, name: str, value: float) -> bool:
        """One scalar gain of the running compiled law in place (``alpha``, ``eta``, ... ``alpha_o``).

        The caller checks the value (:class:`sliding_force.Session` through the recipe).

        Returns:
            False if the running controller is not the compiled law or has no such scalar gain.
        """
        done = self._engine.set_gain(name, float(value))
        if done:
            follows = copy.copy(self.simulator.controller)  # the Python face of the running law (not the caller's)
            from ..controllers.phased import PhasedSlidingPD

            law = None
            if isinstance(follows, PhasedSlidingPD):  # under a phase supervisor: its law's gain
                follows.law = law = copy.copy(follows.law)
            setattr(follows if law is None else law, name, float(value))
            self.simulator.controller = follows
            self._engine.refresh()
        return done

    def replace_reference(self, reference, controller=None) -> None:
        """Another desired path and force from now on; the log records it.

        Args:
            reference: The new :class:`~sliding_force.task.reference.Reference`.
            controller: The controller that follows it, for a controller written in Python (the
                compiled law that shares the simulator's reference takes it in place).
        """
        from .. import _core

        sim = self.simulator
        handle = _core.reference(reference)
        law = self.takes_reference_in_place and controller is None
        self._engine.set_reference(handle, law)
        sim.reference = reference
        if law:  # the Python face of the running law follows too (a copy: the caller's controller stays)
            follows = copy.copy(sim.controller)
            if isinstance(follows, _HasReference):  # it does: it shared the simulator's (takes_reference_in_place)
                follows.reference = reference
            sim.controller = follows
        if controller is not None:
            self.replace_controller(controller)
        self._engine.refresh()

    def replace_sensor(self, options: SensorOptions) -> None:
        """The sensor's noise, bias and delays from the next control sample on.

        Raises:
            ValueError: For options the run cannot honour, or a change of anything else (filter,
                rates, encoder, velocity, seed).
        """
        sim = self.simulator
        options.check(sim.control, sim.period, sim.robot)
        old = sim.sensor_options
        fixed = [f for f in ("force_filter", "force_cutoff", "force_period", "encoder_resolution", "velocity",
                             "velocity_cutoff", "seed") if getattr(options, f) != getattr(old, f)]
        if fixed:
            raise ValueError(f"sensor.{fixed[0]} cannot change in a running session (its noise, bias and delays "
                             "can)")
        self._engine.set_sensor(options.engine_config(sim.period))
        sim.sensor_options = options

    def replace_plant(self, options: PlantOptions) -> None:
        """The plant's joint friction from the step that leaves the current instant.

        Raises:
            ValueError: For a change of anything but the friction (torque limits, contact model).
        """
        sim = self.simulator
        old = sim.plant_options
        fixed = [f for f in ("torque_limit", "effort", "contact", "stiffness", "damping")
                 if not np.array_equal(np.asarray(getattr(options, f)), np.asarray(getattr(old, f)))]
        if fixed:
            raise ValueError(f"plant.{fixed[0]} cannot change in a running session (its friction can)")
        args = options.engine_arguments(sim.robot)
        self._engine.set_friction(args.get("viscous", np.zeros(0)), args.get("coulomb", np.zeros(0)),
                                  float(args.get("coulomb_width", 0.0)))
        sim.plant_options = options
        self._engine.refresh()

    def apply_wrench(self, wrench, duration: float) -> None:
        """Push the task frame: ``τ_ext = Jᵀ f (+ J_wᵀ n)`` in the plant (the true ``J``) for ``duration`` [s].

        Args:
            wrench: The task's ``m`` force components [N] (task axes), then, where the controller
                has an orientation channel, 3 torque components [N·m] (world frame).
            duration: How long it acts [s]: whole steps from the current instant (a wrench
                still acting is replaced).

        Raises:
            ValueError: For a wrench of the wrong size or non-finite, or a duration that is not a
                whole number of steps.
        """
        Event(self.t, WRENCH, wrench, duration)  # the event's own checks
        sim = self.simulator
        w = np.asarray(wrench, dtype=float).reshape(-1)
        m = sim.robot.m
        torque = getattr(sim.controller, "orientation", None) is not None
        sizes = (m, m + 3) if torque else (m,)
        if w.size not in sizes:
            raise ValueError(f"the wrench has {w.size} components; this task takes {m} forces [N] on its axes "
                             f"{sim.robot.axes_names}" + (" (and 3 torques [N·m] after them: its orientation "
                                                           "channel)" if torque else ""))
        n = _whole_multiple(duration, sim.dt, "wrench duration")
        self._engine.apply_wrench(w, n)
        self._engine.refresh()

    def command_phase(self, phase: str) -> None:
        """Ask the phase supervisor for ``phase`` (``"approach"``, ``"slide"``, ``"retreat"``, ``"hold"``) from
        its next control sample (:mod:`sliding_force.task.phases`).

        Raises:
            ValueError: If the running controller has no phases, or for an unknown phase.
        """
        from .. import _core
        from ..task.phases import PHASE_NAMES

        if not engine_run._has_phases(self.simulator):
            raise ValueError("this session's controller has no phases (a recipe with a [phases] table has)")
        if phase not in PHASE_NAMES:
            raise ValueError(f"unknown phase {phase!r}; choose one of {', '.join(PHASE_NAMES)}")
        _core.engine.command_phase(self._ctrl, getattr(_core.engine.Phase, phase))

    @property
    def phase(self) -> str:
        """The supervisor's phase at the current instant (its last switch)."""
        switches = engine_run.phase_switches(self._ctrl)
        return switches[-1][1] if switches else "approach"

    def apply(self, event: Event, controller=None) -> None:
        """A wrench event (other events are recipe keys: :meth:`sliding_force.recipe.Recipe.steer`)."""
        if event.key != WRENCH or event.duration is None:  # (a wrench event always has its duration)
            raise ValueError(f"the engine's session applies wrench events; {event.key!r} is a recipe key "
                             "(sliding_force.Session.set)")
        self.apply_wrench(event.value, event.duration)
