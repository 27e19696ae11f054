"""Step, steer and save a running simulation of a recipe: :class:`Session`.

::

    import sliding_force as sf

    s = sf.Session(sf.Recipe.from_file("paper"))
    s.advance(2.0)                          # whole steps (sampled control: whole samples)
    s.set("scenario.force.mean", 25.0)      # checked as the recipe checks it; an event
    s.apply_wrench([0.0, 20.0], 0.05)       # a 50 ms push on the task frame; an event
    s.advance()                             # to the end of the recipe's duration
    s.save("runs/steered")                  # recipe.toml gets the [[events]]

``sliding-force run --scenario runs/steered/recipe.toml`` then replays the session bit for bit,
and ``sliding-force view runs/steered`` replays it in the viewer.  A recipe that schedules events
(``[[events]]`` in a scenario file or a sweep spec) meets them here as it would in
:meth:`~sliding_force.recipe.Recipe.run`: a session advanced past an event's time stops at its step
and applies it.  When a change acts: :mod:`sliding_force.sim.events`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .errors import SimulationDiverged, SimulationInterrupted
from .recipe import Recipe, mid_run_refusal, scalar_gain_change
from .sim.events import PHASE, WRENCH, Event
from .sim.integrators import FIXED_STEP
from .sim.result import SimulationResult
from .sim.session import Session as EngineSession
from .sim.session import SessionState
from .sim.simulator import Simulator

__all__ = ["Session", "SessionState"]


class Session:
    """A recipe's run, advanced, inspected and changed between steps.

    Args:
        recipe: The run (its ``[[events]]`` are met as the session passes their times).
        duration: The run's end [s] (default: ``sim.duration``); a whole multiple of the step.
        on_failure: ``"raise"`` (default): :meth:`advance` raises
            :class:`~sliding_force.errors.SimulationDiverged` when the run stops on a divergence;
            ``"return"``: it returns, and :attr:`status` names the cause.
        observer: Called at every output instant as ``observer(t, q, λ, X)`` (a live view).

    Raises:
        ValueError: For a scipy integrator (a session runs in the compiled loop).
        InconsistentInitialState, UnreachableTarget: If the start cannot be made.
    """

    def __init__(self, recipe: Recipe, *, duration: float | None = None, on_failure: str = "raise", observer=None):
        if recipe.sim.integrator not in FIXED_STEP:
            raise ValueError(f"a session runs in the compiled loop: set sim.integrator to "
                             f"{' or '.join(repr(i) for i in FIXED_STEP)} (not {recipe.sim.integrator!r})")
        built = recipe.build()
        sc = built.scenario
        self._start = dataclasses.replace(recipe, events=())
        self._recipe = self._start
        self._overrides: dict = {}  # scalar gains set in place since self._recipe was made (made when needed)
        self._built = built
        sim = Simulator(sc.robot, sc.surface, built.controller, sc.reference, observer=observer,
                        **built.simulator_options)
        self._engine = EngineSession(sim, sc.q0, sc.v0, built.duration if duration is None else duration,
                                     on_failure=on_failure)
        self._dt = sim.dt
        self._pending = list(recipe.events)
        self.events: list[Event] = []  #: The changes made so far, in order.
        self._meet_events(self._engine.step)

    # -- time ---------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """The current time [s]."""
        return self._engine.t

    @property
    def running(self) -> bool:
        """Neither at the end nor stopped."""
        return self._engine.running

    @property
    def status(self) -> str:
        """``"ok"`` or the cause that stopped the run."""
        return self._engine.status

    @property
    def phase(self) -> str | None:
        """The phase supervisor's phase now (``"approach"``, ``"slide"``, ...), ``None`` for a run
        without ``[phases]``."""
        return self._engine.phase if self._recipe.phases.enabled else None

    @property
    def simulator(self) -> Simulator:
        """The running simulator: its reference, surface and controller as the changes left them."""
        return self._engine.simulator

    @property
    def recipe(self) -> Recipe:
        """The recipe as it runs now (the changes applied, no events)."""
        if self._overrides:
            self._recipe, self._overrides = self._recipe.with_overrides(self._overrides), {}
        return self._recipe

    def advance(self, seconds: float | None = None, *, steps: int | None = None) -> int:
        """Go on: ``seconds`` (to the last whole step, sampled: whole sample, not after the time asked in
        all), ``steps=n``, or to the end; scheduled events are met at their steps on the way.

        The GIL is released while the loop runs; Ctrl-C stops it as in a whole run.

        Returns:
            The steps taken.

        Raises:
            SimulationInterrupted: On Ctrl-C or SIGTERM, with the partial run.
            SimulationDiverged: If the run stops on a divergence (``on_failure="raise"``).
        """
        target = self._engine.target_step(seconds, steps=steps)
        k0 = self._engine.step
        try:
            while self._pending and round(self._pending[0].t / self._dt) <= target and self._engine.running:
                self._engine.advance_to_step(round(self._pending[0].t / self._dt))
                self._meet_events(self._engine.step)
            self._engine.advance_to_step(target)
        except (SimulationInterrupted, SimulationDiverged) as exc:
            if exc.result is not None:
                exc.result = self._with_recipe(exc.result)
            raise
        return self._engine.step - k0

    def _meet_events(self, k: int) -> None:
        while self._pending and round(self._pending[0].t / self._dt) <= k:
            e = self._pending.pop(0)
            if e.key == WRENCH:
                self.apply_wrench(e.value, e.duration)
            else:
                self.set(e.key, e.value)

    # -- looking -----------------------------------------------------------------------------------

    def state(self) -> SessionState:
        """The current instant: ``t, q, v, X, Xdot, lam, tau, z`` (copies)."""
        return self._engine.state()

    def result(self) -> SimulationResult:
        """A :class:`~sliding_force.sim.result.SimulationResult` of everything so far; its recipe holds the
        events made so far (running it replays this session up to now, then goes on unsteered)."""
        return self._with_recipe(self._engine.result())

    def _with_recipe(self, result: SimulationResult) -> SimulationResult:
        recipe = dataclasses.replace(self._start, events=tuple(self.events))
        return dataclasses.replace(result, recipe=recipe)

    def save(self, directory: str | Path) -> dict:
        """Write the run so far to ``directory`` (:func:`sliding_force.io.save_run`: the data; figures are the
        caller's, :func:`sliding_force.viz.plots.paper_figures`): its ``recipe.toml`` carries the events as
        ``[[events]]``.

        Returns:
            The run's metrics.
        """
        from .io import save_run

        return save_run(self.result(), directory)  # data only: save_run draws no figures

    # -- changing -------------------------------------------------------------------------------

    def set(self, key: str, value) -> None:
        """Set the recipe key ``key`` to ``value`` from now on (an event at the current time).

        Checked as the recipe checks it (:meth:`~sliding_force.recipe.Recipe.changed`); keys fixed
        when a run starts (the arm, the surface, ``sim.*``, ...) are refused by name.  A controller
        change acts from the next control sample (continuous: the next step).  ``set("phase",
        "retreat")`` commands the phase supervisor of a run with ``[phases]`` from its next sample
        (:meth:`sliding_force.sim.session.Session.command_phase`; an event, as the others).

        Raises:
            ValueError: For a refused change, in one line; the session is left untouched.
        """
        if not self._engine.running:
            raise ValueError(f"the session has stopped at t = {self.t:g} s ({self.status}): nothing more changes")
        if key == PHASE:  # the phase supervisor's command ([phases])
            self._engine.command_phase(value)
            self.events.append(Event(self.t, PHASE, value))
            return
        gain = scalar_gain_change(self._recipe, key, value)  # a scalar gain: checked, then set in place
        if gain is not None and self._engine.set_gain(*gain):
            self._overrides.pop(key, None)
            self._overrides[key] = gain[1]
        else:
            reason = mid_run_refusal(key)
            if reason is not None:
                raise ValueError(reason)
            self._recipe, self._built = self.recipe.steer(self._engine, self._built, key, value)
        self.events.append(Event(self.t, key, value))

    def apply_wrench(self, wrench, duration: float) -> None:
        """Push the task frame with ``wrench`` for ``duration`` [s] from now (an event).

        Args:
            wrench: The task's ``m`` forces [N] on its axes, then 3 torques [N·m] (world) where the
                task has an orientation channel.
            duration: [s], a whole number of steps.

        Raises:
            ValueError: For a wrench of the wrong size, or a duration off the step grid.
        """
        if not self._engine.running:
            raise ValueError(f"the session has stopped at t = {self.t:g} s ({self.status}): nothing more changes")
        event = Event(self.t, WRENCH, wrench, duration)
        self._engine.apply(event)
        self.events.append(event)
