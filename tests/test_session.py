"""The engine as a session: advanced in chunks it is the one-call run bit for bit; changes and pushes
are events that a saved recipe replays bit for bit; a push's physics against Pinocchio."""

import dataclasses
import gc

import numpy as np
import pinocchio as pin
import pytest

import sliding_force as sf
from sliding_force.cli import main
from sliding_force.errors import SimulationInterrupted
from sliding_force.io import load_run
from sliding_force.sim.events import Event
from sliding_force.sim.session import Session as EngineSession

FIELDS = ("t", "q", "v", "X", "Xdot", "X_d", "Xdot_d", "lam", "lam_d", "tau", "phi", "z", "normal")


def assert_same_run(a, b):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f
        assert np.array_equal(x, y), f"{f} differs (max {np.max(np.abs(x - y)) if x.size else 0:.3g})"
    assert a.status == b.status
    for f in ("tool_axis", "tool_axis_d", "orientation_error"):
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None) == (y is None) and (x is None or np.array_equal(x, y)), f


_REALISM = {"sim.control": "sampled", "sim.period": 0.001, "plant.friction": "given", "plant.viscous": 0.3,
            "plant.coulomb": 0.2, "sensor.force_noise": 0.3, "sensor.force_bias": 0.1, "sensor.force_filter": 1,
            "sensor.force_cutoff": 100.0, "sensor.actuation_delay": 1, "sensor.seed": 7}
_UR5_REALISM = {"sim.control": "sampled", "sim.period": 0.0002, "plant.friction": "given", "plant.viscous": 0.3,
                "plant.coulomb": 0.2, "sensor.force_noise": 0.3, "sensor.force_bias": 0.1, "sensor.seed": 7}

CASES = {
    "paper continuous rk4": ("paper", {"sim.duration": 0.3}),
    "paper sampled midpoint": ("paper", {"sim.duration": 0.3, "sim.control": "sampled", "sim.period": 0.001,
                                         "sim.integrator": "midpoint"}),
    "paper continuous midpoint": ("paper", {"sim.duration": 0.2, "sim.integrator": "midpoint"}),
    "paper sampled rk4 with realism": ("paper", {"sim.duration": 0.3, **_REALISM}),
    "ur5 table continuous rk4": ("ur5_table", {"sim.duration": 0.05}),
    "ur5 table sampled midpoint with realism": ("ur5_table", {"sim.duration": 0.05, **_UR5_REALISM,
                                                              "sim.integrator": "midpoint"}),
    "ur5 sphere orientation channel": ("ur5_sphere_tool", {"sim.duration": 0.05}),
}


def _parts(name, overrides):
    recipe = sf.Recipe.from_file(name).with_overrides(overrides)
    built = recipe.build()
    return recipe, built


def _simulator(recipe, built):
    sc = built.scenario
    return sf.Simulator(sc.robot, sc.surface, recipe.build_controller(sc, built.estimate_model), sc.reference,
                        **built.simulator_options)


@pytest.mark.parametrize("case", list(CASES))
def test_a_session_advanced_in_chunks_is_the_one_call_run_bit_for_bit(case):
    recipe, built = _parts(*CASES[case])
    sc = built.scenario
    one = _simulator(recipe, built).run(sc.q0, sc.v0, built.duration)
    assert one.ok  # a whole run, not one stopped early
    rng = np.random.default_rng(3)
    for chunks in ("random steps", "1/60 s", "single steps then the rest"):
        s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
        if chunks == "random steps":  # the log read between chunks: the rows so far, and the run goes on the same
            while s.running:
                s.advance(steps=int(rng.integers(0, 40)))
                part = s.result()
                n = len(part.t)
                assert 1 <= n <= len(one.t) and part.t[-1] <= s.t
                for f in ("t", "q", "v", "lam", "tau"):
                    assert np.array_equal(getattr(part, f), getattr(one, f)[:n]), f
        elif chunks == "1/60 s":
            while s.running:
                s.advance(1 / 60)
        else:
            for _ in range(7):
                s.advance(steps=1)
            s.advance()
        assert not s.running and s.step == s.n_steps
        assert_same_run(s.result(), one)


def test_advance_by_seconds_stops_at_whole_samples_without_drift():
    recipe, built = _parts("paper", {"sim.duration": 0.1, "sim.control": "sampled", "sim.period": 0.001})
    sc = built.scenario
    s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
    steps = [s.advance(1 / 60) for _ in range(5)]
    per_sample = s.simulator.steps_per_sample
    assert all(k % per_sample == 0 for k in steps) and s.step % per_sample == 0
    assert s.step == per_sample * int(5 / 60 / 0.001)  # 83 samples: 5/60 s rounded down to a sample, no drift
    with pytest.raises(ValueError, match="finite number of seconds >= 0"):
        s.advance(-1.0)
    with pytest.raises(ValueError, match="whole number >= 0"):
        s.advance(steps=1.5)


def test_state_is_the_current_instant_and_the_log_row_there():
    recipe, built = _parts("paper", {"sim.duration": 0.05})
    sc = built.scenario
    s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
    s.advance(steps=200)
    st, res = s.state(), s.result()
    assert st.t == res.t[-1] == pytest.approx(0.02)
    for name, f in (("q", "q"), ("v", "v"), ("X", "X"), ("Xdot", "Xdot"), ("lam", "lam"), ("tau", "tau"), ("z", "z")):
        np.testing.assert_array_equal(getattr(st, name), getattr(res, f)[-1])


def test_ctrl_c_stops_a_session_with_its_partial_run(monkeypatch):
    recipe, built = _parts("paper", {"sim.duration": 1.0})
    sc = built.scenario
    s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
    import signal

    def interrupt(t, q, lam, X):  # the observer sends SIGINT once, mid-run
        if t >= 0.3 and not fired:
            fired.append(t)
            signal.raise_signal(signal.SIGINT)

    fired = []
    s.simulator.observer = interrupt
    with pytest.raises(SimulationInterrupted) as info:
        s.advance()
    assert info.value.result.status == "interrupted" and 0.3 <= info.value.result.t[-1] < 1.0
    assert not s.running and s.status == "interrupted"
    del info, s  # the traceback's frames hold the session: let it go before the interpreter ends
    gc.collect()


# -- set(): checked as the recipe checks it, events, replay ----------------------------------


def test_set_refuses_keys_fixed_at_the_start_by_name_and_bad_values_leaving_the_session_untouched():
    s = sf.Session(sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.1}))
    s.advance(0.02)
    before = s.state()
    for key, match in (("sim.dt", r"sim.dt cannot change in a running session"),
                       ("scenario.robot.urdf", r"scenario.robot.urdf cannot change"),
                       ("scenario.surface.type", r"scenario.surface.type cannot change"),
                       ("controller.name", r"controller.name cannot change")):
        with pytest.raises(ValueError, match=match):
            s.set(key, 1.0)
    with pytest.raises(ValueError, match=r"controller.alpha.*finite and >= 0"):
        s.set("controller.alpha", -3.0)
    with pytest.raises(ValueError, match="sensor noise, filters"):  # the recipe's own rule: continuous control
        s.set("sensor.force_noise", 0.5)
    with pytest.raises(ValueError, match="not on the surface"):
        s.set("scenario.path.center", [0.5, 0.0])
    after = s.state()
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)
    assert s.events == []
    s.advance()
    assert_same_run(s.result(), sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.1}).run())


STEERS = {
    "continuous": ({"sim.duration": 0.4}, [
        (0.1, "controller.alpha", 30.0), (0.15, "controller.Kd", 120.0), (0.2, "scenario.force.mean", 25.0),
        (0.25, "wrench", ([0.0, 15.0], 0.02)), (0.3, "estimate.scale", 1.1), (0.32, "plant.friction", "given"),
        (0.32, "plant.viscous", 0.2), (0.35, "scenario.path.omega", 3.0)]),
    "sampled with sensor": ({"sim.duration": 0.4, "sim.control": "sampled", "sim.period": 0.001,
                             "sensor.force_noise": 0.2}, [
        (0.1, "sensor.force_noise", 0.5), (0.12, "sensor.force_bias", 0.3), (0.15, "controller.eta", 12.0),
        (0.2, "wrench", ([-5.0, 10.0], 0.03)), (0.3, "sensor.actuation_delay", 1), (0.31, "controller.mu", 2.0),
        (0.37, "sensor.measurement_delay", 1)]),
}


def _steer(recipe, plan):
    s = sf.Session(recipe)
    for t, key, value in plan:
        s.advance(t - s.t)
        if key == "wrench":
            s.apply_wrench(*value)
        else:
            s.set(key, value)
    s.advance()
    return s


@pytest.mark.parametrize("case", list(STEERS))
def test_a_saved_steered_session_replays_bit_for_bit(case, tmp_path):
    overrides, plan = STEERS[case]
    recipe = sf.Recipe.from_file("paper").with_overrides(overrides)
    s = _steer(recipe, plan)
    steered = s.result()
    assert [e.key for e in s.events] == [key for _, key, _ in plan]
    assert not np.array_equal(steered.lam, recipe.run().lam)  # the changes changed the run
    s.save(tmp_path / "steered")
    import tomllib

    saved = tomllib.loads((tmp_path / "steered" / "recipe.toml").read_text())["events"]  # the [[events]] array
    assert [(e["t"], e["key"]) for e in saved] == [(ev.t, ev.key) for ev in s.events]
    replayed = sf.Recipe.from_toml(tmp_path / "steered" / "recipe.toml").run()
    assert_same_run(replayed, steered)
    # the command line replays it too
    assert main(["run", "--scenario", str(tmp_path / "steered" / "recipe.toml"), "--out", str(tmp_path / "cli"),
                 "--quiet", "--no-figures"]) == 0
    assert_same_run(load_run(tmp_path / "cli"), steered)
    # the viewer replays the saved session's frames (`sliding-force view DIR`)
    from sliding_force.viz import load_saved_run

    _, _, frames = load_saved_run(tmp_path / "steered")
    np.testing.assert_array_equal(frames.q, steered.q)
    np.testing.assert_array_equal(frames.lam, steered.lam)
    # and a session of the saved recipe meets the events as it passes them, in any chunks
    again = sf.Session(sf.Recipe.from_toml(tmp_path / "steered" / "recipe.toml"))
    while again.running:
        again.advance(0.013)
    assert_same_run(again.result(), steered)
    assert again.events == s.events


def test_a_change_acts_after_the_current_instant():
    recipe = sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.1, "sim.control": "sampled",
                                                          "sim.period": 0.001, "sim.output_period": 0.0005})
    s = sf.Session(recipe)
    s.advance(0.05)
    s.set("scenario.force.mean", 30.0)
    s.advance()
    res, plain = s.result(), recipe.run()
    i = int(np.argmin(np.abs(res.t - 0.05)))
    np.testing.assert_array_equal(res.lam_d[: i + 1], plain.lam_d[: i + 1])  # the row at t still shows 20 N
    np.testing.assert_allclose(res.lam_d[i + 1:] - plain.lam_d[i + 1:], 10.0, rtol=1e-12)
    np.testing.assert_array_equal(res.tau[: i + 2], plain.tau[: i + 2])  # the torque held until the next sample
    assert not np.array_equal(res.tau[i + 2: i + 4], plain.tau[i + 2: i + 4])


def test_scheduled_events_in_a_scenario_file_and_their_checks(tmp_path):
    text = (sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.2}).to_toml()
            + '\n[[events]]\nt = 0.1\nkey = "scenario.force.mean"\nvalue = 25.0\n'
            + '\n[[events]]\nt = 0.05\nkey = "wrench"\nvalue = [0.0, 20.0]\nduration = 0.01\n')
    (tmp_path / "s.toml").write_text(text)
    r = sf.Recipe.from_toml(tmp_path / "s.toml")
    assert [e.t for e in r.events] == [0.05, 0.1]  # time order
    assert sf.Recipe.from_dict(r.to_dict()) == r
    res = r.run()
    assert res.lam_d[-1, 0] == pytest.approx(25.0 + 7.5 * np.sin(4.83 * 0.2))
    bad = sf.Recipe.from_file("paper").to_dict()
    for events, match in (
            ([{"t": 0.1, "key": "sim.dt", "value": 1e-3}], r"\[\[events\]\] sim.dt at t = 0.1 s: sim.dt cannot change"),
            ([{"t": 0.10005, "key": "controller.alpha", "value": 3.0}], "not on the step grid"),
            ([{"t": 9.0, "key": "controller.alpha", "value": 3.0}], "after the run's end"),
            ([{"t": 1.0, "key": "controller.alpha", "value": -3.0}], "finite and >= 0"),
            ([{"t": 1.0, "key": "wrench", "value": [1.0, 2.0]}], "duration > 0"),
            ([{"t": 1.0, "key": "controller.alpha"}], "missing value")):
        with pytest.raises(ValueError, match=match):
            sf.Recipe.from_dict({**bad, "events": events})
    assert sf.Recipe.from_file("paper").with_overrides(
        {"events": [Event(1.0, "wrench", [0.0, 5.0], 0.05)], "events.0.value": "[0.0, 7.0]"}).events[0].value == (0.0, 7.0)


# -- the push ---------------------------------------------------------------------------------


def _pinocchio_constrained_acceleration(robot, surface, q, v, tau, baumgarte):
    """``q̈`` of ``H q̈ + C q̇ + g = τ + J_φᵀ λ``, ``J_φ q̈ = −(J̇_φ q̇ + 2ω J_φ q̇ + ω² d)`` by Pinocchio
    (kinematics, KKT solve) and the surface's Python statement (``d``, ``J_φ``, ``J̇_φ q̇``)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid, rows = robot.frame_id, list(robot.axes)
    J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
    X = data.oMf[fid].translation[rows]
    J = J6[rows]
    d, Jphi, drift = surface.constraint_terms(X, J @ v, J, acc[rows])
    gamma = drift + 2 * baumgarte * Jphi @ v + baumgarte**2 * d
    return pin.forwardDynamics(model, data, q, v, tau, Jphi, gamma, 0.0).copy(), J, J6[3:]


def test_a_push_is_tau_ext_equal_J_transpose_w_in_the_plant():
    """At a frozen state, the engine's acceleration under the held torque and a wrench equals Pinocchio's
    constrained forward dynamics with τ + Jᵀ w computed here."""
    recipe = sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.1, "sim.control": "sampled",
                                                          "sim.period": 0.001})
    built = recipe.build()
    sc = built.scenario
    s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
    s.advance(0.03)
    st = s.state()
    w = np.array([-4.0, 17.0])
    s.apply_wrench(w, 0.01)
    a_engine = s._engine.acceleration
    a_pin, J, _ = _pinocchio_constrained_acceleration(sc.robot, sc.surface, st.q, st.v, st.tau + 0.0, 50.0)
    a_push, _, _ = _pinocchio_constrained_acceleration(sc.robot, sc.surface, st.q, st.v, st.tau + J.T @ w, 50.0)
    assert np.max(np.abs(a_push - a_pin)) > 1.0  # the push matters
    np.testing.assert_allclose(a_engine, a_push, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(s.state().tau, st.tau)  # the held torque: the controller answers at its next sample


def test_a_push_with_a_torque_on_a_6_dof_arm_with_an_orientation_channel():
    recipe = sf.Recipe.from_file("ur5_sphere_tool").with_overrides(
        {"sim.duration": 0.02, "sim.control": "sampled", "sim.period": 0.0002})
    built = recipe.build()
    sc = built.scenario
    s = EngineSession(_simulator(recipe, built), sc.q0, sc.v0, built.duration)
    s.advance(0.005)
    st = s.state()
    w = np.array([3.0, -2.0, 1.0, 0.4, -0.3, 0.2])
    with pytest.raises(ValueError, match="this task takes 3 forces"):
        s.apply_wrench(w[:5], 0.002)
    s.apply_wrench(w, 0.002)
    tau = st.tau
    a_plain, J, Jw = _pinocchio_constrained_acceleration(sc.robot, sc.surface, st.q, st.v, tau, 50.0)
    a_push, _, _ = _pinocchio_constrained_acceleration(sc.robot, sc.surface, st.q, st.v,
                                                       tau + J.T @ w[:3] + Jw.T @ w[3:], 50.0)
    a_force, _, _ = _pinocchio_constrained_acceleration(sc.robot, sc.surface, st.q, st.v, tau + J.T @ w[:3], 50.0)
    assert np.max(np.abs(a_push - a_force)) > 1e-3 * np.max(np.abs(a_push - a_plain))  # the torque part matters
    np.testing.assert_allclose(s._engine.acceleration, a_push, rtol=1e-8, atol=1e-8)


#: The paper's task sampled at 1 ms with smooth switching: unpushed, its force stays within 5 % of λ_d and its
#: tangential error within 0.1 mm after the start (sims/sweeps/push_recovery.toml).
SMOOTH = {"sim.control": "sampled", "sim.period": 0.001, "sim.dt": 0.001, "controller.switching": "tanh",
          "controller.reading": "joint", "controller.eps_p": 0.01, "controller.eps_f": 0.01}


def test_a_push_ends_after_its_duration_and_the_law_recovers():
    recipe = sf.Recipe.from_file("paper").with_overrides({"sim.duration": 2.0, **SMOOTH})
    s = sf.Session(recipe)
    s.advance(1.0)
    s.apply_wrench([0.0, 30.0], 0.05)
    s.advance()
    res = s.result()
    push = sf.metrics.push_response(res, 1.0)
    plain = recipe.run()
    assert push["push_peak_tangential_m"] > 1e-4  # it took the tool off its path
    assert 0.0 < push["push_recovery_s"] < 1.0
    after = res.t > 1.0 + push["push_recovery_s"]
    assert np.max(np.abs(res.lam - res.lam_d)[after] / np.abs(res.lam_d[after])) <= 0.05
    summary = sf.metrics.summary(dataclasses.replace(res, recipe=s.result().recipe))
    assert summary["push_recovery_s"] == push["push_recovery_s"]
    assert "push_recovery_s" not in sf.metrics.summary(plain)
    assert sf.metrics.push_response(plain, 1.0)["push_recovery_s"] == 0.0  # unpushed: inside the bands


def test_push_response_on_a_made_up_record():
    t = np.linspace(0.0, 2.0, 201)
    N = len(t)
    err = np.where((t >= 1.0) & (t < 1.3), 1e-3, 1e-5)
    lam_d = np.full((N, 1), 20.0)
    lam = lam_d + np.where((t >= 1.0) & (t < 1.5), 3.0, 0.1)[:, None]
    X = np.column_stack([np.zeros(N), err])
    res = sf.SimulationResult(t=t, q=np.zeros((N, 2)), v=np.zeros((N, 2)), X=X, Xdot=np.zeros((N, 2)),
                              X_d=np.zeros((N, 2)), Xdot_d=np.zeros((N, 2)), lam=lam, lam_d=lam_d,
                              tau=np.zeros((N, 2)), phi=np.zeros((N, 1)), z=np.zeros((N, 1)),
                              normal=np.tile([[[1.0, 0.0]]], (N, 1, 1)), axes="xz", joint_names=("a", "b"))
    out = sf.metrics.push_response(res, 1.0)
    assert out["push_peak_tangential_m"] == pytest.approx(1e-3)
    assert out["push_peak_force_N"] == pytest.approx(3.0)
    assert out["push_recovery_s"] == pytest.approx(0.5)  # the force is the last back, at 1.5 s
    assert sf.metrics.push_response(res, 1.6)["push_recovery_s"] == 0.0
    late = dataclasses.replace(res, lam=lam + (t > 1.9)[:, None] * 5.0)
    assert np.isnan(sf.metrics.push_response(late, 1.0)["push_recovery_s"])
    with pytest.raises(ValueError, match="no output instant"):
        sf.metrics.push_response(res, 3.0)


def test_a_gain_set_in_place_is_checked_as_the_recipe_checks_it():
    """``scalar_gain_change`` (the in-place path of ``Session.set``) accepts and refuses what ``Recipe.changed``
    does, with the same message, and names the recipe ``with_overrides`` makes."""
    from sliding_force.recipe import scalar_gain_change

    recipe = sf.Recipe.from_file("paper")
    for key in ("controller.alpha", "controller.gains.eta", "controller.posture_gain", "controller.mu"):
        for value in (30.0, 3, "12.5", 0.0, -1.0, float("nan"), float("inf"), "fast", True, [1.0, 2.0]):
            try:
                expected = recipe.changed(key, value)
            except ValueError as exc:
                with pytest.raises(ValueError) as fast:
                    scalar_gain_change(recipe, key, value)
                assert str(fast.value) == str(exc), (key, value)
                continue
            name, checked = scalar_gain_change(recipe, key, value)
            assert recipe.with_overrides({key: checked}) == expected, (key, value)
            assert expected.controller.resolved_gains()[name] == checked
    for key in ("controller.Kd", "controller.switching", "controller.eps_p", "scenario.force.mean", "sim.dt"):
        assert scalar_gain_change(recipe, key, 1.0) is None
    s = sf.Session(recipe.with_overrides({"sim.duration": 0.05}))
    s.advance(0.01)
    s.set("controller.alpha", 25.0)
    s.set("controller.alpha", 26.0)
    assert s.recipe == recipe.with_overrides({"sim.duration": 0.05, "controller.alpha": 26.0})


def test_the_push_recovery_sweep_schedules_its_push_and_reports_the_response():
    from pathlib import Path

    from sliding_force.experiments.sweep import load_spec, recipe_for, run_batch

    spec = load_spec(Path(__file__).resolve().parents[1] / "sims" / "sweeps" / "push_recovery.toml")
    assert spec.count() == 30 and spec.has_push()
    assert set(sf.metrics.PUSH_METRIC_KEYS) <= set(spec.columns())
    runs = [r for r in spec.runs() if r["scale"] == 1.25 and r["events.0.value"] in ([0.0, 0.0], [0.0, 40.0])]
    rows = run_batch(runs)
    quiet, pushed = sorted(rows, key=lambda r: r["push_peak_force_N"])
    assert quiet["push_recovery_s"] == 0.0 and quiet["push_peak_tangential_m"] < 1e-4
    assert 0.0 < pushed["push_recovery_s"] < 1.0 and pushed["push_peak_force_N"] > 1.0
    recipe = recipe_for(pushed)
    assert [(e.t, e.key, e.value, e.duration) for e in recipe.events] == [(3.0, "wrench", (0.0, 40.0), 0.05)]


@pytest.fixture
def python_computed_torque():
    """The computed torque's numpy statement (tests/oracle_baselines.py) registered: a controller written in Python."""
    from oracle_baselines import NumpyComputedTorque

    from sliding_force.controllers import registry

    registry.register(NumpyComputedTorque, name="computed_torque_numpy")
    yield
    registry.unregister("computed_torque_numpy")


@pytest.mark.parametrize("name, overrides, plan", [
    ("paper", {"controller.name": "computed_torque_numpy", "sim.duration": 0.08},  # a controller written in Python
     [(0.02, "controller.Kp", 300.0), (0.04, "scenario.force.mean", 22.0), (0.05, "wrench", ([0.0, 10.0], 0.01))]),
    ("paper", {"controller.name": "computed_torque", "sim.duration": 0.08},  # the same law compiled
     [(0.02, "controller.Kp", 300.0), (0.04, "scenario.force.mean", 22.0), (0.05, "wrench", ([0.0, 10.0], 0.01))]),
    ("paper", {"controller.name": "adaptive_force", "sim.duration": 0.08},  # the compiled regressor law
     [(0.02, "controller.gamma_theta", 20.0), (0.04, "scenario.force.mean", 22.0),
      (0.05, "wrench", ([0.0, 10.0], 0.01))]),
    ("ur5_sphere_tool", {"sim.duration": 0.03},  # the orientation channel's gains, a push with a torque
     [(0.02, "orientation.gamma_o", 6.0), (0.022, "wrench", ([1.0, -1.0, 2.0, 0.2, 0.1, -0.1], 0.002)),
      (0.025, "controller.alpha", 21.0)]),
])
def test_steering_a_python_controller_and_the_orientation_channel_replays(name, overrides, plan, tmp_path,
                                                                       python_computed_torque):
    recipe = sf.Recipe.from_file(name).with_overrides(overrides)
    s = _steer(recipe, plan)
    steered = s.result()
    assert steered.ok and not np.array_equal(steered.tau, recipe.run().tau)
    if overrides.get("controller.name") == "computed_torque_numpy":
        assert steered.info["engine"] == "compiled+callbacks"
    s.save(tmp_path / "run")
    assert_same_run(sf.Recipe.from_toml(tmp_path / "run" / "recipe.toml").run(), steered)


def test_the_running_simulator_shows_the_changes_and_the_callers_objects_stay():
    recipe = sf.Recipe.from_file("paper").with_overrides({"sim.duration": 0.05})
    built = recipe.build()
    sc = built.scenario
    sim = _simulator(recipe, built)
    mine = sim.controller
    s = EngineSession(sim, sc.q0, sc.v0, built.duration)
    s.advance(0.01)
    assert s.set_gain("alpha", 31.0)
    new_reference = recipe.with_overrides({"scenario.force.mean": 24.0}).build_reference(sc.surface)
    s.replace_reference(new_reference)
    assert s.simulator.controller.alpha == 31.0 and s.simulator.controller.reference is new_reference
    assert mine.alpha == 20.0 and mine.reference is sc.reference
    s.advance()
    assert s.result().lam_d[-1, 0] == pytest.approx(24.0 + 7.5 * np.sin(4.83 * 0.05))
