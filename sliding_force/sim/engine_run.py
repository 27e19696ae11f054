"""Whole runs in the compiled engine: a :class:`~sliding_force.sim.simulator.Simulator`'s run, or many.

:func:`run_simulator` is what :meth:`Simulator.run` does for ``rk4`` and
``midpoint``: the start made consistent, the handles made
(:mod:`sliding_force._core`), one call of the engine's loop with the GIL
released, and its log turned into a
:class:`~sliding_force.sim.result.SimulationResult` (with the wording of a
divergence).  :func:`run_simulators` runs many on threads; a run's result does
not depend on the batch or the thread count.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

import numpy as np

from .. import _core
from .._core import engine
from ..errors import SimulationDiverged, SimulationInterrupted
from .result import SimulationResult

__all__ = ["run_simulator", "run_simulators", "run_config", "handles", "divergence_cause", "whole_multiple",
           "DEFAULT_DURATION"]

#: Simulated time of a run when none is given [s] (the one statement of that default).
DEFAULT_DURATION: float = 5.0


def whole_multiple(value: float, step: float, what: str) -> int:
    """``value / step`` as a whole number ``k >= 1`` (within ``1e-9``), or a ``ValueError`` naming ``what``."""
    if not 0 < value < math.inf:
        raise ValueError(f"{what} must be a finite number > 0 [s]; got {value}")
    ratio = value / step
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"{what} {value:g} s is not a whole multiple of the integration step dt = {step:g} s; "
            f"choose dt = {value:g}/k for a whole k, or a {what} of k*{step:g} s"
        )
    return k


def divergence_cause(finite: bool, vmax: float, dmax: float, lmin: float, *, max_velocity: float,
                     max_constraint_error: float, contact_tolerance: float) -> str | None:
    """Why a state can no longer be trusted (``None`` if it can), checked in this order.

    Args:
        finite: Whether every entry of the state, torque and acceleration is finite.
        vmax: Largest joint speed [rad/s].
        dmax: Largest distance to the surface [m].
        lmin: Smallest contact force [N].
    """
    if not finite:
        return "nan or inf in the state"
    if vmax > max_velocity:
        return f"blow-up: joint speed {vmax:.3g} rad/s above {max_velocity:g}"
    if dmax > max_constraint_error:
        return f"constraint failure: {dmax:.3g} m from the surface"
    if lmin < -contact_tolerance:
        return f"contact lost: lambda = {lmin:.4g} N < 0"
    return None


def progress_bar(n_steps: int, enabled: bool):
    """A tqdm bar over ``n_steps`` steps (shown after 2 s), or ``None``."""
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=n_steps, unit="step", delay=2.0, mininterval=0.5, desc="simulating", leave=False)


def run_config(sim, n_steps: int, t0: float) -> engine.RunConfig:
    """The engine's ``RunConfig`` of ``sim`` for ``n_steps`` steps from ``t0``, filled by field name."""
    sensor = sim.sensor_options.engine_config(sim.period) if sim.sensor_options.active else engine.SensorConfig()
    return _core.fill(engine.RunConfig(), sim, sampled=sim.control == "sampled", n_steps=int(n_steps),
                      t0=float(t0), sensor=sensor)


def _shares(ctrl, attr: str, obj) -> bool:
    """Whether the controller's ``attr`` is ``obj`` itself (then the engine shares one handle)."""
    return getattr(ctrl, attr, None) is obj


def handles(sim):
    """``(plant, controller, reference)`` handles of ``sim`` (one surface handle for plant and law when shared)."""
    s = _core.surface(sim.surface)
    ref = _core.reference(sim.reference)
    ctrl = _core.controller(sim.controller,
                            surface_handle=s if _shares(sim.controller, "surface", sim.surface) else None,
                            reference_handle=ref if _shares(sim.controller, "reference", sim.reference) else None)
    return _core.plant(sim.robot, sim.surface, sim.baumgarte, surface_handle=s, options=sim.plant_options), ctrl, ref


def _engine_label(ctrl_handle, sim) -> str:
    python = ctrl_handle.is_python or not _core.is_compiled(sim.surface)
    return "compiled+callbacks" if python else "compiled"


def _result(sim, out: dict, duration: float, t0: float, wall: float, label: str, recipe=None):
    status = out["status"]
    if status == "ok":
        cause = "ok"
    elif status == "diverged":
        # The engine checks only blow-ups on a compliant contact, and never lambda < 0 on a unilateral one.
        contact = sim.plant_options.contact
        rigid = contact == "rigid"
        cause = divergence_cause(out["finite"], out["vmax"], out["dmax"] if contact != "compliant" else 0.0,
                                 out["lmin"] if rigid else 0.0, max_velocity=sim.max_velocity,
                                 max_constraint_error=sim.max_constraint_error,
                                 contact_tolerance=sim.contact_tolerance) or "diverged"
    elif status == "numerical failure":
        cause = f"numerical failure (RuntimeError: {out['error']})"
    elif status == "interrupted":
        cause = "interrupted"
    elif isinstance(out["exception"], KeyboardInterrupt):  # Ctrl-C inside a Python callback
        cause = "interrupted"
    else:
        exc = out["exception"]
        if isinstance(exc, (np.linalg.LinAlgError, FloatingPointError, RuntimeError)):
            cause = f"numerical failure ({type(exc).__name__}: {exc})"
        else:
            raise exc
    arrays = {k: out[k] for k in ("t", "q", "v", "X", "Xdot", "X_d", "Xdot_d", "lam", "lam_d", "tau", "phi", "z",
                                  "normal")}
    for a in arrays.values():
        a.setflags(write=False)
    info = sim._info(sim.controller, duration, t0)
    info["engine"] = label
    _contact_info(sim, out, info)
    if getattr(sim.controller, "orientation", None) is not None:
        from ..task.orientation import orientation_track

        arrays.update(orientation_track(sim.robot, sim.controller, arrays["t"], arrays["q"]))
    result = SimulationResult(**arrays, axes=sim.robot.axes_names, joint_names=tuple(sim.robot.joint_names),
                              status=cause, wall_time_s=wall, info=info, recipe=recipe)
    return result, out["t_end"]


def phase_switches(ctrl_handle) -> list[tuple[float, str]]:
    """``[(t, phase name), ...]``: the switches of a controller with phases (:mod:`sliding_force.task.phases`)."""
    from ..task.phases import PHASE_NAMES

    return [(float(t), PHASE_NAMES[int(p)]) for t, p in engine.phase_switches(ctrl_handle)]


_CONTACT_KINDS = {-1: "open", 1: "touchdown", 2: "bounce"}


def _contact_info(sim, out: dict, info: dict) -> None:
    """The phase switches (``info["phases"]``) and a unilateral contact's events (``info["contact_events"]``)."""
    if "phase_switches" in out:
        info["phases"] = [{"t": t, "phase": name} for t, name in out["phase_switches"]]
    if sim.plant_options.contact == "unilateral":
        info["contact_events"] = [
            {"t": float(row[0]), "kind": _CONTACT_KINDS[int(row[1])], "impulse_Ns": float(row[2]),
             "energy_before_J": float(row[3]), "energy_after_J": float(row[4])} for row in out.get("contact", ())]


def _has_phases(sim) -> bool:
    return getattr(sim.controller, "phases", None) is not None


def _observer(observer, n_steps: int, steps_per_output: int, progress: bool):
    """The observer the engine calls at output instants: the simulator's, and a progress bar's update."""
    if not progress:
        return observer, None
    bar = progress_bar(n_steps, True)

    def watch(t, q, lam, X):
        bar.update(steps_per_output)
        if observer is not None:
            observer(t, q, lam, X)

    return watch, bar


def run_simulator(sim, q0, v0=None, duration: float | None = None, *, t0: float = 0.0, on_failure: str = "raise",
                  progress: bool = False, consistency_tolerance: float = 1e-3) -> SimulationResult:
    """A :class:`~sliding_force.sim.simulator.Simulator`'s whole run in the engine (``rk4`` or ``midpoint``).

    Same arguments, result and errors as :meth:`Simulator.run` (``duration``
    ``None``: :data:`DEFAULT_DURATION`).

    Raises:
        ValueError: If a compliant wall is unstable at this step (:meth:`~sliding_force.sim.realism.PlantOptions.check_step`).
        SimulationDiverged: On divergence with ``on_failure="raise"``.
        SimulationInterrupted: On Ctrl-C or SIGTERM (the engine runs Python's signal
            handlers every 4096 steps), with the partial run.
        InconsistentInitialState: If the start cannot be made consistent.
    """
    duration = DEFAULT_DURATION if duration is None else duration
    if on_failure not in ("raise", "return"):
        raise ValueError(f"on_failure must be 'raise' or 'return'; got {on_failure!r}")
    n_steps = whole_multiple(duration, sim.dt, "duration")
    wall0 = _time.perf_counter()
    q, v = sim.consistent_state(q0, v0, tolerance=consistency_tolerance)
    sim.plant_options.check_step(sim.robot, sim.surface, q, sim.dt, sim.integrator)  # a compliant wall's step bound
    p, c, ref = handles(sim)
    observer, bar = _observer(sim.observer, n_steps, sim.steps_per_output, progress)
    try:
        out = engine.run(p, c, ref, q, v, run_config(sim, n_steps, t0), observer=observer)
    finally:
        if bar is not None:
            bar.close()
    if _has_phases(sim):
        out["phase_switches"] = phase_switches(c)
    result, t_end = _result(sim, out, duration, t0, _time.perf_counter() - wall0, _engine_label(c, sim))
    if result.status == "interrupted":
        raise SimulationInterrupted(t_end, result)
    if not result.ok and on_failure == "raise":
        raise SimulationDiverged(t_end, result.status, result)
    return result


def _array_key(x) -> tuple:
    a = np.asarray(x, dtype=float)
    return a.shape, a.tobytes()


def _config_key(cfg) -> tuple:
    return tuple((name, getattr(cfg, name)) for name in _core.fields(cfg) if name != "sensor")


def run_simulators(sims, q0s, v0s, duration: float, *, t0: float = 0.0, threads: int | None = None,
                   consistency_tolerance: float = 1e-3, plant_handle=None, recipes=None) -> list[SimulationResult]:
    """Many runs at once, on ``threads`` threads (default: :func:`sliding_force._core.default_threads`).

    Every simulator must share one configuration (mode, steps, thresholds);
    each brings its own controller.  A run's result is bit-identical whatever
    runs share the batch and however many threads run it.

    Args:
        sims: ``B`` :class:`~sliding_force.sim.simulator.Simulator` objects.
        q0s, v0s: Initial states, ``B`` of each (made consistent first).
        duration: Simulated time [s].
        plant_handle: One :func:`sliding_force._core.plant` for all runs (when they share robot and surface).
        recipes: ``B`` recipes, each set as its run's ``result.recipe`` (default: none).

    Returns:
        ``B`` :class:`~sliding_force.sim.result.SimulationResult`, in order; a
        diverged run has its cause in ``status`` (nothing is raised).

    Raises:
        ValueError: If the simulators do not share one configuration.
    """
    if not sims:
        return []
    recipes = [None] * len(sims) if recipes is None else list(recipes)
    if len(recipes) != len(sims):
        raise ValueError(f"run_simulators: {len(recipes)} recipes for {len(sims)} runs; give one per run or none")
    if any(_has_phases(s) for s in sims):  # a supervisor's switches are read from its own handle: one run each
        alone = [run_simulator(s, q0, v0, duration, t0=t0, on_failure="return",
                               consistency_tolerance=consistency_tolerance) for s, q0, v0 in zip(sims, q0s, v0s, strict=True)]
        return [r if rec is None else dataclasses.replace(r, recipe=rec) for r, rec in zip(alone, recipes)]
    wall0 = _time.perf_counter()
    first = sims[0]
    n_steps = whole_multiple(duration, first.dt, "duration")
    cfg = run_config(first, n_steps, t0)
    key = _config_key(cfg)
    for s in sims[1:]:
        if _config_key(run_config(s, n_steps, t0)) != key or s.sensor_options != first.sensor_options:
            raise ValueError("the simulators of one batch must share control mode, steps and thresholds")
    s_handle = _core.surface(first.surface)
    shared_plant = plant_handle or _core.plant(first.robot, first.surface, first.baumgarte, surface_handle=s_handle,
                                               options=first.plant_options)
    ref_cache = {}
    states: dict = {}  # the consistent start of the plant's runs, by task frame and (q0, v0): a sweep's runs share it
    runs, labels = [], []
    for s, q0, v0 in zip(sims, q0s, v0s, strict=True):
        same_plant = (s.surface is first.surface and s.baumgarte == first.baumgarte and s.robot.model == first.robot.model
                      and s.plant_options == first.plant_options)
        start = (s.robot.frame_id, tuple(s.robot.axes), _array_key(q0), None if v0 is None else _array_key(v0)) \
            if same_plant else None
        if start in states:
            q, v = (x.copy() for x in states[start])
        else:
            q, v = s.consistent_state(q0, v0, tolerance=consistency_tolerance)
            if start is not None:
                states[start] = (q.copy(), v.copy())
        ref_key = id(s.reference)
        if ref_key not in ref_cache:
            ref_cache[ref_key] = (s.reference, _core.reference(s.reference))
        ref = ref_cache[ref_key][1]
        c = _core.controller(s.controller,
                             surface_handle=s_handle if _shares(s.controller, "surface", first.surface) else None,
                             reference_handle=ref if _shares(s.controller, "reference", s.reference) else None)
        s.plant_options.check_step(s.robot, s.surface, np.asarray(q, dtype=float), s.dt, s.integrator)
        p = shared_plant if same_plant else _core.plant(s.robot, s.surface, s.baumgarte, options=s.plant_options)
        runs.append((p, c, ref, q, v))
        labels.append(_engine_label(c, s))
    outs = engine.run_batch(runs, cfg, threads=threads or _core.default_threads())
    wall = (_time.perf_counter() - wall0) / len(sims)
    return [_result(s, out, duration, t0, wall, label, recipe)[0]
            for s, out, label, recipe in zip(sims, outs, labels, recipes)]
