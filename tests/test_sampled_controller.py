"""SampledController: the engine's sampled law outside the engine.

Driven by the package's own plant stepped from Python (EnginePlant: RK4 over the
engine's plant evaluation), it must give the engine's sampled run bit for bit: every
array of the record equal, not close.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracle_baselines import NumpyJointSlidingPID

from sliding_force.plants import EnginePlant, run_sampled
from sliding_force.recipe import Recipe
from sliding_force.sim.sampled_controller import SampledController

ARRAYS = ("t", "q", "v", "X", "Xdot", "X_d", "Xdot_d", "lam", "lam_d", "tau", "phi", "z", "normal")
SAMPLED = {"sim.control": "sampled", "sim.period": 1e-3}


def outside_run(recipe):
    built = recipe.build()
    plant = EnginePlant.from_recipe(recipe, built=built)
    return run_sampled(plant, SampledController.from_recipe(recipe, built=built), recipe.sim.duration)


def assert_identical(a, b):
    assert a.status == b.status
    for k in ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        assert np.array_equal(x, y), (k, float(np.max(np.abs(x - y))))


@pytest.mark.parametrize("name, overrides", [
    ("paper", {**SAMPLED, "sim.duration": 0.2}),
    # every engine step logged, between samples too
    ("paper", {**SAMPLED, "sim.duration": 0.03, "sim.output_period": 1e-4, "estimate.scale": 1.4}),
    # tuned gains with joint friction and torque limits that bind
    ("sims/realism/tuned_gains.toml", {"sim.duration": 0.1, "plant.friction": "given", "plant.viscous": 0.5,
                                       "plant.coulomb": 1.0, "plant.torque_limit": "given", "plant.effort": 40.0}),
    ("sims/realism/tuned_gains.toml", {"sim.duration": 0.1, "plant.contact": "compliant", "plant.stiffness": 1e6,
                                       "plant.damping": 200.0}),
    # X-hat = f-hat(q) of the estimate (links x1.25) in place of the tracker's X, in both loops
    ("sims/realism/tuned_gains.toml", {"sim.duration": 0.1, "sensor.task_source": "encoders"}),
    # the UR5's shipped gains lose contact at 1 ms: the same cause at the same instant
    ("ur5_table", {**SAMPLED, "sim.duration": 0.05}),
    # the compiled regressor law (its estimates adapting: links x1.25)
    ("paper", {**SAMPLED, "sim.duration": 0.05, "controller.name": "adaptive_force", "estimate.scale": 1.25}),
])
def test_driven_by_the_package_plant_it_is_the_engines_sampled_run_bit_for_bit(name, overrides):
    recipe = Recipe.from_file(name).with_overrides(overrides)
    assert_identical(outside_run(recipe), recipe.run())


def test_a_python_controller_too():
    recipe = Recipe.from_file("paper").with_overrides({**SAMPLED, "sim.duration": 0.05,
                                                       "controller.name": "joint_sliding_pid"})
    engine = recipe.run()
    assert engine.info["engine"] == "compiled"  # a compiled baseline
    assert_identical(outside_run(recipe), engine)
    # Its numpy statement (tests/oracle_baselines.py), a controller written in Python, called back in both loops.
    runs = []
    for outside in (False, True):
        built = recipe.build()
        c = built.controller
        python = NumpyJointSlidingPID(c.model, c.surface, c.reference, **c.parameters())
        built = dataclasses.replace(built, controller=python)
        runs.append(run_sampled(EnginePlant.from_recipe(recipe, built=built), SampledController(python, 1e-3),
                                recipe.sim.duration) if outside else recipe.run(built=built))
    assert runs[0].info["engine"] == "compiled+callbacks"
    assert_identical(runs[1], runs[0])


def test_torque_limit_and_the_first_step_holds_z():
    recipe = Recipe.from_file("paper").with_overrides(SAMPLED)
    b = recipe.build()
    robot, sc = b.scenario.robot, b.scenario
    ctrl = SampledController(b.controller, 1e-3, torque_limit=5.0)
    q, v = sc.q0, np.zeros(robot.nv)
    X, Xdot, w = robot.position(q), np.zeros(robot.m), np.array([-20.0, 0.0])  # the wall pushes along its normal (-1, 0)
    z0 = ctrl.reset(0.0, q, v, w, X=X, Xdot=Xdot).copy()
    tau = ctrl.step(0.0, q, v, w, X=X, Xdot=Xdot)
    assert np.all(np.abs(tau) <= 5.0) and np.any(np.abs(tau) == 5.0)
    assert np.array_equal(ctrl.z, z0)  # the first sample does not advance z
    # z after the second sample: z0 + T_s zdot(0), zdot from the law reset at t0 = 0 (S_qp(t0) = 0).
    y0 = ctrl.measurement(0.0, q, v, w, X, Xdot)
    law = b.controller
    law.reset(0.0, y0)
    zdot = law.state_derivative(0.0, z0, y0)
    y1 = ctrl.measurement(1e-3, q, v, w, X, Xdot)
    tau1 = law.torque(1e-3, z0 + 1e-3 * zdot, y1)
    tau = ctrl.step(1e-3, q, v, w, X=X, Xdot=Xdot)
    assert np.array_equal(ctrl.z, z0 + 1e-3 * zdot)
    assert np.array_equal(tau, np.clip(tau1, -5.0, 5.0))


def test_normal_force_from_a_wrench():
    recipe = Recipe.from_file("ur5_table")
    b = recipe.build()
    ctrl = SampledController.from_recipe(recipe, built=b)
    X = b.scenario.robot.position(b.scenario.q0)
    # The table's outward normal is +z: a wrench [f; m] pushing up by 17 N gives lambda = 17 N.
    assert ctrl.normal_force(X, np.array([3.0, -2.0, 17.0, 0.5, 0.1, 0.0]))[0] == 17.0
    assert ctrl.normal_force(X, np.array([3.0, -2.0, 17.0]))[0] == 17.0
    with pytest.raises(ValueError, match="wrench has 4 entries"):
        ctrl.normal_force(X, np.zeros(4))


def test_encoders_source_reads_the_estimated_forward_kinematics():
    recipe = Recipe.from_file("paper").with_overrides(SAMPLED)
    b = recipe.build()
    robot, est = b.scenario.robot, b.estimate_model
    q, v = b.scenario.q0, np.array([0.3, -0.2])
    ctrl = SampledController(b.controller, 1e-3, task_source="encoders", kinematics=est)
    y = ctrl.measurement(0.0, q, v, np.array([-20.0, 0.0]))
    assert np.allclose(y.X, 1.25 * robot.position(q), rtol=0, atol=1e-15)  # every link x1.25: f-hat = 1.25 f
    assert np.allclose(y.Xdot, 1.25 * robot.jacobian(q) @ v, rtol=0, atol=1e-14)
    # With the exact model the two sources are the same measurement.
    exact = Recipe.from_file("paper").with_overrides({**SAMPLED, "estimate.model": "exact"}).build()
    c = SampledController(exact.controller, 1e-3, task_source="encoders")
    ye = c.measurement(0.0, q, v, np.array([-20.0, 0.0]))
    assert np.allclose(ye.X, robot.position(q), rtol=0, atol=1e-15)


def test_bad_input_is_refused():
    b = Recipe.from_file("paper").build()
    with pytest.raises(ValueError, match="period must be a finite number > 0"):
        SampledController(b.controller, 0.0)
    with pytest.raises(ValueError, match="task_source is 'gps'"):
        SampledController(b.controller, 1e-3, task_source="gps")
    with pytest.raises(ValueError, match=r"torque_limit must be positive, a scalar or shape \(2,\)"):
        SampledController(b.controller, 1e-3, torque_limit=[1.0, 2.0, 3.0])
    ctrl = SampledController(b.controller, 1e-3)
    q = b.scenario.q0
    with pytest.raises(ValueError, match="pass X= and Xdot="):
        ctrl.step(0.0, q, np.zeros(2), np.zeros(2))
    recipe = Recipe.from_file("paper").with_overrides(SAMPLED)
    bb = recipe.build()
    with pytest.raises(ValueError, match="same T_s"):
        run_sampled(EnginePlant.from_recipe(recipe, built=bb), SampledController(bb.controller, 2e-3), 0.01)
    with pytest.raises(ValueError, match="whole number of control periods"):
        run_sampled(EnginePlant.from_recipe(recipe, built=bb), SampledController(bb.controller, 1e-3), 0.0105)
    with pytest.raises(ValueError, match="control='sampled'"):
        EnginePlant.from_recipe(Recipe.from_file("paper"))
    with pytest.raises(ValueError, match=r"call hold\(tau, z\) .* before advance\(\)"):
        EnginePlant.from_recipe(recipe, built=bb).advance()  # nothing held yet


def test_encoders_source_in_the_engine_converges_to_x_hat_not_x():
    recipe = Recipe.from_file("sims/realism/tuned_gains.toml").with_overrides(
        {"sim.duration": 2.0, "sensor.task_source": "encoders"})
    b = recipe.build()
    assert b.controller.parameters()["task_source"] == "encoders"
    result = recipe.run(built=b)
    assert result.ok and result.info["engine"] == "compiled+callbacks"
    est = b.estimate_model
    late = result.t >= 1.0
    # The law tracks its own X-hat = f-hat(q) = 1.25 f(q) (every link x1.25) along the wall: z-hat -> z_d,
    # so the true z lags by z_d / 1.25 - z_d; the tracker's run tracks the true z.
    zhat = np.array([est.position(q)[1] for q in result.q[late]])
    assert np.sqrt(np.mean((zhat - result.X_d[late, 1]) ** 2)) < 1e-4
    ztrue_err = result.X[late, 1] - result.X_d[late, 1]
    np.testing.assert_allclose(ztrue_err, result.X_d[late, 1] / 1.25 - result.X_d[late, 1], atol=2e-4)
    with pytest.raises(ValueError, match="sensor.task_source is 'gps'"):
        recipe.with_overrides({"sensor.task_source": "gps"})
