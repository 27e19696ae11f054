"""The comparison the paper claims: its law against the baselines, case by case.

Every controller runs the paper's wall task (:func:`~sliding_force.task.scenario.paper_wall`)
in each :class:`Case`: a Jacobian error (link lengths of the controller's model
scaled by ``jacobian_scale``), an optional payload at the tip that only the
plant carries (unknown to every controller), and continuous or sampled control.
Each controller gets its own estimate model: the scaled copy of the true robot,
without the payload.  For the model-based baselines that estimate is also where
``H``, ``C`` and ``g`` come from, so a Jacobian-error case is a wrong-kinematics
case for them too.

The data flow is the project's: scenario → simulator(robot, surface, controller)
→ :class:`~sliding_force.sim.simulator.SimulationResult` → :func:`~sliding_force.analysis.metrics.summary`.
Every controller runs as the engine runs it (compiled when it has a compiled law, called back
otherwise); its cost is ``torque`` + ``state_derivative`` timed inside the engine at the run's
last state.  The runs go on a process pool (one worker per core), each written as it finishes.

Used by ``sliding-force compare`` and ``sims/compare_baselines.py``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..analysis import metrics as _metrics
from ..controllers import (
    Controller,
    Measurement,
)
from ..model.robot import RobotModel
from ..sim.simulator import SimulationResult
from ..task.scenario import Scenario
from .compare_table import CSV_COLUMNS, ComparisonRow, read_csv, write_csv, write_markdown

__all__ = [
    "Case",
    "CASES",
    "ControllerSpec",
    "CONTROLLERS",
    "ComparisonRow",
    "TimedController",
    "with_payload",
    "run_case",
    "run_comparison",
    "write_csv",
    "write_markdown",
    "read_csv",
    "CSV_COLUMNS",
]


# -- cases ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One condition of the comparison.

    Attributes:
        name: Short label (file names, table rows).
        jacobian_scale: Link lengths of every controller's model times this (1 = exact).
        payload_kg: Point mass at the task frame carried by the plant only [kg].
        control: ``"continuous"`` or ``"sampled"``.
        period: Control period in sampled mode [s].
    """

    name: str
    jacobian_scale: float = 1.0
    payload_kg: float = 0.0
    control: str = "continuous"
    period: float = 1e-3

    @property
    def description(self) -> str:
        parts = ["exact Ĵ" if self.jacobian_scale == 1.0 else f"Ĵ links x{self.jacobian_scale:g}"]
        if self.payload_kg:
            parts.append(f"{self.payload_kg:g} kg unknown payload")
        parts.append("continuous" if self.control == "continuous" else f"sampled {self.period * 1e3:g} ms")
        return ", ".join(parts)


def _cases() -> tuple[Case, ...]:
    out = []
    for control in ("continuous", "sampled"):
        tag = "cont" if control == "continuous" else "1ms"
        out += [
            Case(f"exact_{tag}", 1.0, 0.0, control),
            Case(f"jhat1.25_{tag}", 1.25, 0.0, control),
            Case(f"jhat0.75_{tag}", 0.75, 0.0, control),
            Case(f"payload1kg_{tag}", 1.0, 1.0, control),
        ]
    return tuple(out)


#: The cases: Ĵ error 0 %, +25 %, −25 %, a 1 kg unknown payload; continuous and 1 ms.
CASES: tuple[Case, ...] = _cases()


def with_payload(robot: RobotModel, mass: float) -> RobotModel:
    """A copy of ``robot`` carrying a point mass at its task frame.

    The mass is added to the inertia of the joint that carries the task frame,
    at the frame's placement: ``I_j ← I_j + Inertia(m, p_frame, 0)``.

    Args:
        robot: The robot (not modified).
        mass: Payload [kg].

    Raises:
        ValueError: If ``mass`` is negative.
    """
    if not mass >= 0:
        raise ValueError(f"payload mass must be non-negative; got {mass} kg")
    new = robot.copy()
    model = new.model
    frame = model.frames[new.frame_id]
    joint = frame.parentJoint
    model.inertias[joint] = model.inertias[joint] + pin.Inertia(float(mass), frame.placement.translation.copy(),
                                                                np.zeros((3, 3)))
    new.data = model.createData()
    new.name = f"{robot.name} + {mass:g} kg at {robot.frame}"
    return new


# -- controllers ------------------------------------------------------------------------


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the comparison: a registered controller and the gains that differ from the paper recipe's.

    Attributes:
        name: Row label.
        controller: Registry name (:mod:`sliding_force.controllers.registry`).
        gains: Gains over the base recipe's (for ``sliding_pd``: the paper's;
            for another controller: its own defaults).
        description: One line for the report.
    """

    name: str
    controller: str
    gains: Mapping = field(default_factory=dict)
    description: str = ""

    def recipe(self, case: Case, *, duration: float, dt: float | None = None, base=None):
        """The :class:`~sliding_force.recipe.Recipe` of this controller in ``case`` (over the paper recipe)."""
        from ..recipe import Recipe

        base = Recipe.from_file("paper") if base is None else base
        overrides = {"estimate.model": "scale", "estimate.scale": case.jacobian_scale, "sim.control": case.control,
                     "sim.period": case.period, "sim.dt": dt, "sim.duration": duration}
        if self.controller != base.controller.name:
            overrides["controller.name"] = self.controller
        overrides.update({f"controller.{k}": v for k, v in self.gains.items()})
        return base.with_overrides(overrides)

    def build(self, scenario: Scenario, estimate: RobotModel) -> Controller:
        """The controller on ``scenario`` with the model ``estimate`` (the gains of :meth:`recipe`)."""
        return self.recipe(CASES[0], duration=1.0).build_controller(scenario, estimate)


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in (
        ControllerSpec("sliding_pd_task", "sliding_pd", {"reading": "task"},
                       "the paper's law, task reading (b) of eq. 15, sign switching"),
        ControllerSpec("sliding_pd_joint", "sliding_pd", {"reading": "joint"},
                       "the paper's law, joint (literal) reading (a) of eq. 15 (package default), sign switching"),
        ControllerSpec("sliding_pd_joint_tanh", "sliding_pd", {"reading": "joint", "switching": "tanh"},
                       "the paper's law, joint reading, tanh boundary layer (docs/theory.md, 'Boundary layers')"),
        ControllerSpec("computed_torque", "computed_torque", {},
                       "constrained computed torque (McClamroch & Wang 1988), model = estimate"),
        ControllerSpec("joint_sliding_pid", "joint_sliding_pid", {},
                       "joint-space orthogonalized sliding PID (Parra-Vega & Arimoto 1996), q_d from IK"),
        ControllerSpec("hybrid", "hybrid", {}, "hybrid position/force (Raibert & Craig 1981), S = I - Q_X, no model"),
        ControllerSpec("first_order_smc", "first_order_smc", {},
                       "first-order sliding mode, K_s = 10 N tangential sgn, with model gravity"),
        ControllerSpec("first_order_smc_model_free", "first_order_smc", {"Ks": 70.0, "gravity_compensation": False},
                       "first-order sliding mode, K_s = 70 N, no model (does not reach sliding)"),
        ControllerSpec("impedance", "impedance", {}, "impedance (Hogan 1985), K = 5000 N/m, D = 300 N s/m, model gravity"),
        ControllerSpec("adaptive_force", "adaptive_force", {},
                       "Slotine-Li adaptive force-position, regressor of 10 parameters per body (docs/baselines.md)"),
        ControllerSpec("approx_jacobian_adaptive", "approx_jacobian_adaptive", {},
                       "Slotine-Li through J-hat^-1, force PI outside the sliding variable (docs/baselines.md)"),
    )
}


class TimedController(Controller):
    """A transparent wrapper that times ``torque`` and ``state_derivative`` of ``inner``.

    Attributes:
        calls: Number of ``torque`` calls since :meth:`reset`.
        seconds: Wall time spent in ``torque`` + ``state_derivative`` [s].
    """

    def __init__(self, inner: Controller):
        self.inner = inner
        self.name = inner.name
        self.needs_model = inner.needs_model
        self.needs_ik = inner.needs_ik
        self.n_states = inner.n_states
        self.calls = 0
        self.seconds = 0.0

    def reset(self, t0: float, y0: Measurement) -> np.ndarray:
        self.calls, self.seconds = 0, 0.0
        return self.inner.reset(t0, y0)

    def torque(self, t, z, y):
        start = time.perf_counter()
        tau = self.inner.torque(t, z, y)
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return tau

    def state_derivative(self, t, z, y):
        start = time.perf_counter()
        zdot = self.inner.state_derivative(t, z, y)
        self.seconds += time.perf_counter() - start
        return zdot

    def parameters(self) -> dict:
        return self.inner.parameters()

    @property
    def us_per_call(self) -> float:
        """Mean cost of one ``torque`` + ``state_derivative`` evaluation [µs]."""
        return 1e6 * self.seconds / self.calls if self.calls else math.nan


# -- one run ----------------------------------------------------------------------------


def law_cost(controller, result: SimulationResult, *, budget: float = 0.02) -> float:
    """Cost of one ``torque`` + ``state_derivative`` of ``controller`` inside the engine [µs].

    Timed by the engine (:func:`sliding_force._core.bench.time_law`) at the last logged state of
    ``result``, as the run calls it (compiled, or through the callback of a Python controller),
    for about ``budget`` seconds.
    """
    from .. import _core
    from .._core import bench

    # the law the run advanced when the controller keeps it (a compiled baseline: reset, warm-started IK)
    handle = controller.__dict__.get("_compiled") or _core.controller(controller)
    k = len(result.t) - 1
    args = (float(result.t[k]), np.ascontiguousarray(result.z[k]), np.ascontiguousarray(result.q[k]),
            np.ascontiguousarray(result.v[k]), np.ascontiguousarray(result.X[k]),
            np.ascontiguousarray(result.Xdot[k]), np.ascontiguousarray(result.lam[k]))
    try:
        first = bench.time_law(handle, *args, repeats=5)
        repeats = int(min(20000, max(5, budget / max(first, 1e-9))))
        return 1e6 * bench.time_law(handle, *args, repeats=repeats)
    except Exception:  # noqa: BLE001 - a law that cannot be evaluated there (an orientation channel, a diverged state)
        return math.nan


def run_case(spec: ControllerSpec, case: Case, *, scenario: Scenario | None = None, duration: float = 5.0,
             dt: float | None = None) -> tuple[SimulationResult, ComparisonRow]:
    """Run one controller in one case.

    Args:
        spec: The controller (see :data:`CONTROLLERS`).
        case: The condition.
        scenario: The task, built from the paper recipe (default: built here).
        duration: Simulated time [s].
        dt: Integration step [s] (RK4; default: the recipe's rule); the control period must be a multiple of it.

    Returns:
        The run's result (``status`` says whether it reached the end) and its row.
    """
    recipe = spec.recipe(case, duration=duration, dt=dt)
    built = recipe.build(scenario)
    plant = built.scenario if not case.payload_kg else dataclasses.replace(
        built.scenario, robot=with_payload(built.scenario.robot, case.payload_kg))
    inner = built.controller
    result = recipe.run(built=dataclasses.replace(built, scenario=plant), controller=inner)
    t_from = min(1.0, 0.5 * duration)
    m = _metrics.summary(result, t_from=t_from)
    ik = (inner.ik_iterations / inner.ik_solves) if getattr(inner, "ik_solves", 0) else math.nan
    row = ComparisonRow(
        controller=spec.name, case=case.name, jacobian_scale=case.jacobian_scale, payload_kg=case.payload_kg,
        control=case.control, period_s=case.period if case.control == "sampled" else math.nan,
        duration_s=float(duration), t_from_s=t_from, status=result.status, simulated_s=result.duration,
        tangential_rms_m=m["tangential_rms_m"], tangential_peak_m=m["tangential_peak_m"],
        force_rms_N=m["force_rms_N"], force_peak_N=m["force_peak_N"], time_to_1mm_s=m["time_to_1mm_s"],
        torque_tv_per_s=_metrics.torque_total_variation_per_s(result, t_from=t_from),
        torque_hf_fraction=m["torque_hf_fraction"],
        peak_abs_tau_Nm=m["peak_abs_tau_Nm"], min_lambda_N=m["min_lambda_N"],
        us_per_call=law_cost(inner, result), ik_iterations_per_solve=ik, needs_model=bool(inner.needs_model),
        needs_ik=bool(inner.needs_ik), wall_time_s=float(result.wall_time_s),
    )
    return result, row


@dataclass(frozen=True)
class _Trace:
    """What an overlay figure draws of a run (sent back from a worker instead of the whole result):
    ``e_tan`` is ``‖Q_X ΔX‖`` as one column (its norm is itself)."""

    t: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    tau: np.ndarray
    e_tan: np.ndarray

    @classmethod
    def of(cls, result: SimulationResult, points: int = 2000) -> _Trace:
        """The drawn signals, each reduced to its min and max over ``points`` bins (the figure's envelope:
        a 900-pixel axis shows no more, and a chattering torque keeps its band)."""
        e_tan = np.linalg.norm(result.tangential_error(), axis=1, keepdims=True)
        columns = (result.lam[:, :1], result.lam_d[:, :1], result.tau[:, :1], e_tan)
        n = len(result.t)
        if n <= 2 * points:
            return cls(result.t, *columns)
        edges = np.linspace(0, n, points + 1).astype(int)
        index = np.empty(2 * points, dtype=int)
        signal = [np.empty((2 * points, 1)) for _ in columns]
        for b in range(points):
            lo, hi = edges[b], edges[b + 1]
            index[2 * b], index[2 * b + 1] = lo, hi - 1
            for out, x in zip(signal, columns):
                out[2 * b, 0], out[2 * b + 1, 0] = x[lo:hi, 0].min(), x[lo:hi, 0].max()
        return cls(result.t[index], *signal)

    def tangential_error(self) -> np.ndarray:
        return self.e_tan


_SCENARIO: list = []  # a worker's paper scenario, built once


def _run_one(spec: ControllerSpec, case: Case, duration: float, dt: float | None, trace: bool):
    """One run in a worker: ``(row, trace for the overlay or None)``."""
    if not _SCENARIO:
        from ..recipe import Recipe

        _SCENARIO.append(Recipe.from_file("paper").build_scenario())
    result, row = run_case(spec, case, scenario=_SCENARIO[0], duration=duration, dt=dt)
    return row, _Trace.of(result) if trace else None


def _run_tasks(tasks: list) -> list:
    """Tasks ``(key, spec, case, duration, dt, trace)`` run in a worker: ``[(key, row, trace or None)]``."""
    return [(key, *_run_one(*args)) for key, *args in tasks]


def _lost_rows(tasks: list, exc: Exception) -> list:
    """The rows of runs given up (their worker died every time): status ``error: <cause>``, no metrics."""
    from ..controllers import registry

    rows = []
    for key, spec, case, duration, _, _ in tasks:
        info = registry.get(spec.controller)
        nan = math.nan
        rows.append((key, ComparisonRow(
            controller=spec.name, case=case.name, jacobian_scale=case.jacobian_scale, payload_kg=case.payload_kg,
            control=case.control, period_s=case.period if case.control == "sampled" else nan,
            duration_s=float(duration), t_from_s=min(1.0, 0.5 * duration), status=f"error: {type(exc).__name__}: {exc}",
            simulated_s=0.0, tangential_rms_m=nan, tangential_peak_m=nan, force_rms_N=nan, force_peak_N=nan,
            time_to_1mm_s=nan, torque_tv_per_s=nan, torque_hf_fraction=nan, peak_abs_tau_Nm=nan, min_lambda_N=nan,
            us_per_call=nan, ik_iterations_per_solve=nan, needs_model=info.needs_model, needs_ik=info.needs_ik,
            wall_time_s=0.0), None))
    return rows


def _completed(tasks: list, workers: int):
    """Run ``tasks`` (``(key, spec, case, duration, dt, trace)``) and yield ``(key, row, trace)`` as each finishes.

    On a process pool of ``workers`` (:func:`sliding_force.experiments._pool.run_pool`, the sweep's: its
    workers die with this process and are ended when the caller stops early (Ctrl-C, SIGTERM, an error);
    a run whose worker dies runs again, up to three times, then it is an ``error`` row, trace ``None``);
    in this process for one worker.
    """
    if workers <= 1 or len(tasks) <= 1:
        for key, *args in tasks:
            yield (key, *_run_one(*args))
        return
    from ._pool import run_pool

    for done in run_pool([[task] for task in tasks], workers, _run_tasks, _lost_rows, what="compare"):
        yield from done


def run_comparison(out_dir: str | Path, *, duration: float = 5.0, controllers: Sequence[str] | None = None,
                   cases: Sequence[str] | None = None, dt: float | None = None, figures: bool = True,
                   command: str = "", progress: Callable[[str], None] | None = None, workers: int | None = None,
                   bar: bool = False) -> list[ComparisonRow]:
    """Every controller in every case; writes ``comparison.csv``, ``comparison.md``, ``overlay_<case>.png``.

    The runs go on ``workers`` processes (default: one per core); the table is rewritten (whole,
    atomically) as each run finishes, so a stopped comparison keeps every run it finished, and the
    same call resumes it: runs already in ``comparison.csv`` are kept, not rerun (a case whose
    overlay is missing reruns its kept runs for the figure only).  The settings are recorded in
    ``comparison.json``; a folder that holds a comparison with other settings is refused.

    Args:
        out_dir: Output folder (created).
        duration: Simulated time of each run [s].
        controllers: Names from :data:`CONTROLLERS`, or any registered controller
            (with its default gains); default: every entry of :data:`CONTROLLERS`.
        cases: Names from :data:`CASES` (default: all).
        dt: Integration step [s] (default: the recipe's rule).
        figures: Write one overlay figure per case.
        command: The command line, recorded in ``comparison.md``.
        progress: Called with one line per finished run (and one when resuming).
        workers: Processes (default: :func:`sliding_force._core.default_threads`; 1 runs here).
        bar: Show a progress bar over the whole set on stderr (runs done, not converged, time left).

    Raises:
        ValueError: For an unknown controller or case name, or a folder with another comparison's settings.
    """
    import json

    from .. import _core
    from ..analysis.verdict import verdict
    from ..controllers import registry
    from ..io import atomic_write

    extra = {n: ControllerSpec(n, n, {}, registry.get(n).description) for n in registry.names() if n not in CONTROLLERS}
    specs = _select(controllers, CONTROLLERS if controllers is None else {**CONTROLLERS, **extra}, "controller")
    chosen = _select(cases, {c.name: c for c in CASES}, "case")
    if workers is not None and not workers >= 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"duration": float(duration), "dt": None if dt is None else float(dt)}
    kept = _kept_rows(out, settings)
    atomic_write(out / "comparison.json", lambda fh: fh.write(json.dumps(settings) + "\n"))
    wanted = {(c.name, s.name) for c in chosen for s in specs}
    kept = {k: r for k, r in kept.items() if k in wanted}
    if kept and progress is not None:
        progress(f"resuming: {len(kept)} of {len(wanted)} runs are in {out}/comparison.csv; running the others")
    done: dict = dict(kept)

    def table() -> list[ComparisonRow]:
        return [done[(c.name, s.name)] for c in chosen for s in specs if (c.name, s.name) in done]

    # The runs to make: the missing ones, and the kept runs of a case whose overlay must be drawn again.
    redraw = {c.name for c in chosen if figures and (not (out / f"overlay_{c.name}.png").is_file()
                                                     or any((c.name, s.name) not in kept for s in specs))}
    tasks = [((c.name, s.name), s, c, float(duration), dt, c.name in redraw)
             for c in chosen for s in specs if (c.name, s.name) not in kept or c.name in redraw]
    traces: dict = {c: {} for c in redraw}
    new = sum(key not in kept for key, *_ in tasks)
    progress_bar = None
    if bar and new:
        import sys

        from tqdm.auto import tqdm

        progress_bar = tqdm(total=len(wanted), initial=len(kept), unit="run", desc="compare", file=sys.stderr)
    failures = 0
    try:
        for key, row, trace in _completed(tasks, workers or _core.default_threads()):
            case_name, spec_name = key
            if case_name in redraw:
                traces[case_name][spec_name] = trace
                if len(traces[case_name]) == len(specs):
                    case = next(c for c in chosen if c.name == case_name)
                    drawn = [s.name for s in specs if traces[case_name][s.name] is not None]  # not an error row's
                    _overlay([traces[case_name][s] for s in drawn], drawn, case, out / f"overlay_{case_name}.png")
                    del traces[case_name]
            if key in kept:
                continue  # rerun for the figure only: the kept row stays
            done[key] = row
            rows = table()
            write_csv(rows, out / "comparison.csv")  # whole, after every run: a stop keeps what finished
            write_markdown(rows, out / "comparison.md", command=command)
            summary = {"status": row.status, "tangential_rms_m": row.tangential_rms_m,
                       "force_rms_N": row.force_rms_N, "simulated_s": row.simulated_s}
            kind = verdict(summary)
            failures += kind != "converged"
            if progress_bar is not None:
                progress_bar.update(1)
                progress_bar.set_postfix(not_converged=failures, refresh=False)
            if progress is not None:
                said = kind if kind in ("converged", "chatters") else f"{kind} at {row.simulated_s:.3g} s"
                line = (f"{case_name:18s} {spec_name:28s} {said:24s} "
                        f"tan RMS {row.tangential_rms_m:.3g} m, force RMS {row.force_rms_N:.3g} N, "
                        f"TV {row.torque_tv_per_s:.4g} N·m/s ({row.wall_time_s:.1f} s)")
                if progress_bar is not None:
                    progress_bar.clear()
                    progress(line)
                    progress_bar.refresh()
                else:
                    progress(line)
    finally:
        if progress_bar is not None:
            progress_bar.close()
    rows = table()
    write_csv(rows, out / "comparison.csv")
    write_markdown(rows, out / "comparison.md", command=command)
    return rows


def _kept_rows(out: Path, settings: dict) -> dict:
    """The rows of an earlier comparison in ``out`` with the same settings, by ``(case, controller)``."""
    import json

    from ..errors import CorruptFile

    meta, table = out / "comparison.json", out / "comparison.csv"
    if not table.is_file():
        return {}
    if not meta.is_file():
        raise ValueError(f"{out} holds a comparison.csv without its comparison.json (written by an older version); "
                         "give another --out or remove it")
    try:
        held = json.loads(meta.read_text())
        rows = read_csv(table)
    except (ValueError, KeyError, TypeError) as exc:
        raise CorruptFile(f"{table} or {meta} cannot be read back ({exc}); give another --out or remove them",
                          table) from None
    if held != settings:
        raise ValueError(f"{out} holds a comparison with other settings ({held}, asked {settings}); give another "
                         "--out, or the same --duration and --dt to resume it")
    return {(r.case, r.controller): r for r in rows}


def _select(names, available: dict, what: str) -> list:
    if names is None:
        return list(available.values())
    unknown = [n for n in names if n not in available]
    if unknown:
        raise ValueError(f"unknown {what} {unknown[0]!r}; choose from {', '.join(available)}")
    return [available[n] for n in names]


def _overlay(results, labels, case: Case, path: Path) -> None:
    import matplotlib.pyplot as plt

    from ..viz.plots import overlay

    fig = overlay(results, labels, title=f"{case.name}: {case.description}")
    fig.savefig(path, dpi=100)
    plt.close(fig)
