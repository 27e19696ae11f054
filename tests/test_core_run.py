"""Whole runs in the compiled engine equal the Python simulator; batches do not depend on their company."""

from __future__ import annotations

import numpy as np
import oracle
import pytest

import sliding_force as sf
from sliding_force import _core
from sliding_force.controllers import ImpedanceControl
from sliding_force.model.uncertainty import make_estimate
from sliding_force.recipe import load_scenario_file
from sliding_force.sim import engine_run as er
from sliding_force.task.scenario_file import shipped_scenario
from sliding_force.task.surfaces import ImplicitSurface


def python_run(sc, ctrl, duration, **options):
    """The Python loop and the numpy law of tests/oracle.py (the oracle of these tests)."""
    run_keys = {"on_failure", "t0"}
    run_opts = {k: options.pop(k) for k in list(options) if k in run_keys}
    sim = sf.Simulator(sc.robot, sc.surface, ctrl, sc.reference, **options)
    twin = oracle.numpy_twin(ctrl) if type(ctrl) is sf.CartesianSlidingPD else ctrl
    return oracle.python_run(sim, sc.q0, sc.v0, duration, controller=twin, **run_opts)


def engine_run(sc, ctrl, duration, **options):
    run_keys = {"on_failure", "t0"}
    run_opts = {k: options.pop(k) for k in list(options) if k in run_keys}
    sim = sf.Simulator(sc.robot, sc.surface, ctrl, sc.reference, **options)
    return er.run_simulator(sim, sc.q0, sc.v0, duration, **run_opts)


def assert_runs_match(a, b, tol):
    assert a.status == b.status
    np.testing.assert_array_equal(a.t, b.t)
    for key in ("q", "v", "X", "lam", "tau", "z", "phi"):
        x, y = getattr(a, key), getattr(b, key)
        assert x.shape == y.shape, key
        if y.size == 0:
            continue
        scale = max(1.0, float(np.max(np.abs(y))))
        assert float(np.max(np.abs(x - y))) <= tol * scale, (key, float(np.max(np.abs(x - y))))
    for key in ("X_d", "Xdot_d", "lam_d", "normal"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=0, atol=1e-14)


def pd(sc, est=None, **kw):
    return sf.CartesianSlidingPD(est or make_estimate(sc.robot, "scale", scale=1.25), sc.surface, sc.reference, **kw)


@pytest.mark.parametrize("options", [
    {"control": "continuous", "dt": 1e-4, "integrator": "rk4"},
    {"control": "continuous", "dt": 1e-4, "integrator": "midpoint"},
    {"control": "sampled", "period": 1e-3, "dt": 1e-4, "integrator": "rk4"},
    {"control": "sampled", "period": 1e-3, "dt": 1e-3, "integrator": "midpoint"},
])
@pytest.mark.parametrize("switching", ["tanh", "sign"])
def test_paper_run_equals_the_python_simulator(paper, options, switching):
    kw = {"switching": switching, "eps_p": 0.01, "eps_f": 0.01}
    a = engine_run(paper, pd(paper, **kw), 0.1, **options)
    b = python_run(paper, pd(paper, **kw), 0.1, **options)
    # sign switching amplifies rounding through the discontinuity; tanh keeps the runs within ~1e-12.
    assert_runs_match(a, b, 1e-9 if switching == "tanh" else 1e-6)
    assert a.info["engine"] == "compiled"


@pytest.mark.parametrize("name", ["ur5_table", "planar_incline", "ur5_sphere"])
def test_any_arm_run_equals_the_python_simulator(name):
    spec = load_scenario_file(shipped_scenario(name))
    sc = spec.scenario
    opts = {"control": "continuous", "dt": 1e-4}
    a = engine_run(sc, spec.make_controller(estimate=spec.estimate.copy()), 0.05, **opts)
    b = python_run(sc, spec.make_controller(estimate=spec.estimate.copy()), 0.05, **opts)
    assert_runs_match(a, b, 1e-9)


def test_python_controller_and_implicit_surface_run_through_callbacks(paper):
    wall = ImplicitSurface(lambda X: 0.45 - X[0], lambda X: np.array([-1.0, 0.0]), 2, name="wall")
    sc = sf.Scenario("implicit_wall", paper.robot, wall, paper.reference, paper.q0, paper.v0, 0.1)
    opts = {"control": "sampled", "period": 1e-3, "dt": 1e-4}
    a = engine_run(sc, ImpedanceControl(paper.robot.copy(), wall, paper.reference), 0.05, **opts)
    b = python_run(sc, ImpedanceControl(paper.robot.copy(), wall, paper.reference), 0.05, **opts)
    assert a.info["engine"] == "compiled+callbacks"
    assert_runs_match(a, b, 1e-11)
    # The paper's law on the callback surface: compiled law, Python surface.
    a = engine_run(sc, pd(sc, switching="tanh"), 0.05, **opts)
    b = python_run(sc, pd(sc, switching="tanh"), 0.05, **opts)
    assert_runs_match(a, b, 1e-9)


def test_divergence_has_the_python_cause_and_time(paper):
    kw = {"switching": "tanh", "eps_p": 0.01, "eps_f": 0.01, "beta": 20.0}  # unstable at 1 ms
    opts = {"control": "sampled", "period": 1e-3, "dt": 1e-3, "on_failure": "return"}
    a = engine_run(paper, pd(paper, **kw), 0.3, **opts)
    b = python_run(paper, pd(paper, **kw), 0.3, **opts)
    assert not b.ok
    assert a.status == b.status
    assert a.t[-1] == b.t[-1]
    with pytest.raises(sf.SimulationDiverged, match="contact lost|blow-up|constraint failure|nan") as info:
        engine_run(paper, pd(paper, **kw), 0.3, control="sampled", period=1e-3, dt=1e-3)
    assert info.value.result.status == b.status


def test_a_python_exception_in_a_run_is_raised(paper):
    class Broken(sf.CartesianSlidingPD):
        calls = 0

        def torque(self, t, z, y):
            Broken.calls += 1
            if Broken.calls > 20:
                raise KeyError("broken on purpose")
            return super().torque(t, z, y)

    with pytest.raises(KeyError, match="broken on purpose"):
        engine_run(paper, Broken(paper.robot.copy(), paper.surface, paper.reference), 0.1)
    assert Broken.calls == 21

    class Singular(sf.CartesianSlidingPD):
        def torque(self, t, z, y):
            raise np.linalg.LinAlgError("singular on purpose")

    res = engine_run(paper, Singular(paper.robot.copy(), paper.surface, paper.reference), 0.1, on_failure="return")
    assert res.status == "numerical failure (LinAlgError: singular on purpose)"


def batch(paper, seeds, threads, **kw):
    kw = {"switching": "sign", **kw}
    sims = [sf.Simulator(paper.robot, paper.surface, pd(paper, make_estimate(paper.robot, "per_link", delta=0.25,
                                                                             seed=s), **kw),
                         paper.reference, control="sampled", period=1e-3, dt=1e-3) for s in seeds]
    return er.run_simulators(sims, [paper.q0] * len(sims), [paper.v0] * len(sims), 0.3, threads=threads)


def test_a_run_does_not_depend_on_its_batch_or_the_thread_count(paper):
    alone = batch(paper, [4], 1)[0]
    among = batch(paper, [1, 2, 3, 4, 5, 6, 7], 2)
    among3 = batch(paper, [4, 9, 8], 3)
    for key in ("q", "v", "lam", "tau", "z", "phi"):
        np.testing.assert_array_equal(getattr(alone, key), getattr(among[3], key))
        np.testing.assert_array_equal(getattr(alone, key), getattr(among3[0], key))
    single = engine_run(paper, pd(paper, make_estimate(paper.robot, "per_link", delta=0.25, seed=4), switching="sign"),
                        0.3, control="sampled", period=1e-3, dt=1e-3)
    np.testing.assert_array_equal(alone.q, single.q)
    assert {k: v for k, v in alone.info.items()} == single.info


def test_a_diverging_run_stops_alone_in_a_batch(paper):
    res = batch(paper, [0, 1], 2, beta=20.0)
    good = batch(paper, [2], 1)[0]
    assert good.ok
    assert all(not r.ok for r in res)
    single = python_run(paper, pd(paper, make_estimate(paper.robot, "per_link", delta=0.25, seed=1), switching="sign",
                                  beta=20.0), 0.3, control="sampled", period=1e-3, dt=1e-3, on_failure="return")
    assert res[1].status == single.status and res[1].t[-1] == single.t[-1]


@pytest.mark.parametrize("control", ["continuous", "sampled"])
def test_scipy_checking_path_agrees_with_rk4(paper, control):
    """A scipy method stepped from Python on the engine's right-hand side tracks the engine's RK4."""
    kw = {"switching": "tanh", "eps_p": 0.01, "eps_f": 0.01}
    opts = {"control": control, "period": 1e-3, "dt": 1e-3 if control == "sampled" else 1e-4}
    a = engine_run(paper, pd(paper, **kw), 0.02, **opts)
    b = sf.simulate(paper, pd(paper, **kw), duration=0.02, integrator="RK45", **opts)
    assert b.info["engine"].startswith("scipy")
    np.testing.assert_allclose(b.q, a.q, atol=1e-8)
    np.testing.assert_allclose(b.lam, a.lam, rtol=1e-5, atol=1e-5)


def test_progress_bar_and_observer_are_called(paper):
    seen = []
    sim = sf.Simulator(paper.robot, paper.surface, pd(paper), paper.reference, dt=1e-4,
                       observer=lambda t, q, lam, X: seen.append(t))
    res = sim.run(paper.q0, paper.v0, 0.01, progress=True)
    np.testing.assert_array_equal(np.array(seen), res.t)


def test_batch_settings_must_agree(paper):
    s1 = sf.Simulator(paper.robot, paper.surface, pd(paper), paper.reference, control="sampled", dt=1e-3)
    s2 = sf.Simulator(paper.robot, paper.surface, pd(paper), paper.reference, control="continuous", dt=1e-3)
    with pytest.raises(ValueError, match="must share"):
        er.run_simulators([s1, s2], [paper.q0] * 2, [paper.v0] * 2, 0.01)


# -- the crossing: one RunConfig filled by field name; integrators in one table ----------------


def test_the_run_struct_is_filled_from_the_simulator_by_name(paper):
    import inspect

    sim = sf.Simulator(paper.robot, paper.surface, sf.CartesianSlidingPD(paper.robot.copy(), paper.surface,
                                                                         paper.reference),
                       paper.reference, control="sampled", period=2e-3, dt=5e-4, integrator="midpoint",
                       max_velocity=50.0)
    cfg = er.run_config(sim, 100, 0.5)
    assert (cfg.sampled, cfg.period, cfg.dt, cfg.integrator.name, cfg.max_velocity, cfg.n_steps, cfg.t0) == (
        True, 2e-3, 5e-4, "midpoint", 50.0, 100, 0.5)
    # the sampling crosses once, as the period; the engine derives the steps per sample
    assert cfg.steps_per_sample == sim.steps_per_sample == 4
    # and the log's period, separate from the step: the engine derives the steps per row
    assert cfg.output_period == sim.output_period and cfg.steps_per_output == sim.steps_per_output == 2
    cfg.period = 1.1e-3
    with pytest.raises(ValueError, match="control period .* not a whole multiple of the integration step"):
        cfg.validate()
    cfg.period, cfg.output_period = 2e-3, 1.1e-3
    with pytest.raises(ValueError, match="output period .* not a whole multiple of the integration step"):
        cfg.validate()
    # the fields of RunConfig are attributes of the Simulator, or the run's own (steps, start, sensor)
    own = {"sampled", "n_steps", "t0", "sensor"}
    assert set(_core.fields(_core.engine.RunConfig)) - own <= set(vars(sim))
    # dt, the period and the thresholds have one default, the engine's
    sig = inspect.signature(sf.Simulator.__init__).parameters
    d = _core.engine.RunConfig()
    for name in ("dt", "period", "output_period", "max_velocity", "max_constraint_error", "contact_tolerance"):
        assert sig[name].default == getattr(d, name), name
    assert sig["integrator"].default == d.integrator.name


def test_the_integrator_table_names_the_engine_integrators():
    import math

    from sliding_force.sim.integrators import FIXED_STEP, INTEGRATORS, SCIPY_METHODS

    assert list(FIXED_STEP) == list(_core.engine.Integrator.__members__)
    assert INTEGRATORS == tuple(FIXED_STEP) + SCIPY_METHODS
    z = -0.5 + 0.25j  # R(z) is the Taylor polynomial of exp(z) of the method's order
    for f in FIXED_STEP.values():
        order = {4: 4, 2: 2}[f.stages]
        assert f.stability(z) == pytest.approx(sum(z**k / math.factorial(k) for k in range(order + 1)), rel=1e-15)


def test_the_memory_of_dropped_logs_serves_the_next_runs(paper):
    """A dropped log's columns go to the engine's pool (columns of a page or more) and the next runs'
    logs of the same sizes take them back; a run's log is the same from reused memory."""
    from sliding_force._core import engine

    sims = [sf.Simulator(paper.robot, paper.surface, pd(paper, make_estimate(paper.robot, "per_link", delta=0.25,
                                                                             seed=s), switching="sign"),
                         paper.reference, control="sampled", period=1e-3, dt=1e-3) for s in (1, 2)]
    runs = []
    for s in sims:
        q, v = s.consistent_state(paper.q0, paper.v0)
        runs.append((*er.handles(s), q, v))
    cfg = er.run_config(sims[0], 300, 0.0)
    engine.log_pool_release()
    assert engine.log_pool_bytes() == 0
    logs = engine.run_batch(runs, cfg, threads=2)
    pooled = sum(a.nbytes for log in logs for a in log.values() if isinstance(a, np.ndarray) and a.nbytes >= 4096)
    first_q = [log["q"].copy() for log in logs]
    assert pooled > 0 and engine.log_pool_bytes() == 0
    del logs
    assert engine.log_pool_bytes() == pooled  # every column of a page or more kept
    again = engine.run_batch(runs, cfg, threads=2)
    assert engine.log_pool_bytes() == 0  # the same sizes taken back
    for q, log in zip(first_q, again):
        np.testing.assert_array_equal(q, log["q"])
    del again, log
    assert engine.log_pool_release() == pooled and engine.log_pool_bytes() == 0
