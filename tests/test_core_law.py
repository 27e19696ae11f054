"""The compiled law equals its numpy statement (tests/oracle.py) to 1e-12, every option, three arms."""

from __future__ import annotations

import itertools
import zlib

import numpy as np
import pytest
from law_inputs import arm_scenarios, estimates, random_measurement
from oracle import NumpySlidingPD, close

from sliding_force import _core
from sliding_force.controllers import CartesianSlidingPD
from sliding_force.controllers.base import Measurement
from sliding_force.model.uncertainty import make_estimate

RTOL = 1e-12


@pytest.fixture(scope="module")
def arms(paper):
    return arm_scenarios(paper)


OPTIONS = list(itertools.product(("sign", "tanh", "sat"), ("joint", "task"), (True, False)))


def compare_law(sc, est, rng, n_states=4, callback=False, **kw):
    py = NumpySlidingPD(est, sc.surface, sc.reference, **kw)
    cc = _core.controller(CartesianSlidingPD(est, sc.surface, sc.reference, **kw))
    assert cc.is_python == callback
    y0 = random_measurement(rng, sc, 0.0)
    z0_py = py.reset(0.0, y0)
    z0_cc = cc.reset(0.0, y0.q, y0.v, y0.X, y0.Xdot, y0.force)
    np.testing.assert_array_equal(z0_cc, z0_py)
    worst = 0.0
    for _ in range(n_states):
        t = float(rng.uniform(0.01, 2.0))
        y = random_measurement(rng, sc, t)
        z = rng.standard_normal(py.n_states) * np.r_[np.full(py.m, 0.01), np.full(2 * py.r, 0.5)]
        args = (t, z, y.q, y.v, y.X, y.Xdot, y.force)
        qr_py = py.nominal_reference(t, z, y)[0]
        tau_py, zd_py = py.torque(t, z, y), py.state_derivative(t, z, y)
        tau_cc, zd_cc = cc.torque(*args), cc.state_derivative(*args)
        assert close(cc.nominal_reference(*args), qr_py), (cc.nominal_reference(*args), qr_py)
        assert close(tau_cc, tau_py), (tau_cc, tau_py)
        assert close(zd_cc, zd_py), (zd_cc, zd_py)
        worst = max(worst, float(np.max(np.abs(tau_cc - tau_py)) / max(1.0, np.max(np.abs(tau_py)))))
    return worst


@pytest.mark.parametrize("switching, reading, projection", OPTIONS)
@pytest.mark.parametrize("arm", ["paper", "planar_incline", "ur5_table"])
def test_compiled_law_equals_the_numpy_law(arms, arm, switching, reading, projection):
    sc = arms[arm]
    rng = np.random.default_rng(zlib.crc32(f"{arm}-{switching}-{reading}-{projection}".encode()))
    kw = {"switching": switching, "reading": reading, "tangent_projection": projection, "eps_p": 0.02, "eps_f": 0.5,
          "kappa_p": 7.0, "kappa_f": 3.0, "mu": 0.7}
    for est in estimates(sc.robot).values():
        compare_law(sc, est, rng, **kw)
        compare_law(sc, est, rng, damping=0.03, **kw)


@pytest.mark.parametrize("arm", ["planar_incline", "ur5_table"])
@pytest.mark.parametrize("posture_gain, fixed", [(0.0, False), (5.0, False), (2.0, True)])
def test_compiled_null_space_terms_equal_the_numpy_law(arms, arm, posture_gain, fixed):
    sc = arms[arm]
    rng = np.random.default_rng(7)
    posture = sc.q0 + 0.1 if fixed else None
    for est in estimates(sc.robot).values():
        compare_law(sc, est, rng, posture_gain=posture_gain, null_damping=4.0, posture=posture, switching="tanh")


def test_matrix_gain_and_curved_surface(arms):
    sc = arms["ur5_sphere"]
    rng = np.random.default_rng(11)
    A = rng.standard_normal((6, 6))
    Kd = A @ A.T + 6 * np.eye(6)
    for reading in ("joint", "task"):
        compare_law(sc, make_estimate(sc.robot, "scale", scale=0.75), rng, Kd=Kd, reading=reading, switching="sat")


def test_zero_error_gives_the_feedforward_torque_in_the_engine(paper):
    """At the desired state with z = 0, τ = −Ĵ_φᵀ λ_d (the fixed point of eq. 19)."""
    robot = paper.robot
    d = paper.reference.sample(0.0)
    q = robot.inverse_kinematics(d.X, paper.q0)
    J = robot.jacobian(q)
    v = np.linalg.solve(J, d.Xdot)
    cc = _core.controller(CartesianSlidingPD(robot.copy(), paper.surface, paper.reference))
    X, Xdot = robot.position(q), J @ v
    cc.reset(0.0, q, v, X, Xdot, d.force)
    tau = cc.torque(0.0, np.zeros(4), q, v, X, Xdot, d.force)
    Jphi = paper.surface.normal_jacobian(X) @ J
    np.testing.assert_allclose(tau, -Jphi.T @ d.force, rtol=1e-10, atol=1e-10)


def test_a_python_controller_is_a_callback(paper):
    from oracle_baselines import NumpyImpedance as ImpedanceControl  # a controller written in Python

    cc = _core.controller(ImpedanceControl(paper.robot.copy(), paper.surface, paper.reference))
    assert cc.is_python
    kin = paper.robot.kinematics(paper.q0, np.zeros(2))
    tau = cc.torque(0.1, np.zeros(0), paper.q0, np.zeros(2), kin.X, kin.Xdot, np.array([20.0]))
    py = ImpedanceControl(paper.robot.copy(), paper.surface, paper.reference)
    np.testing.assert_array_equal(tau, py.torque(0.1, np.zeros(0), Measurement(0.1, paper.q0, np.zeros(2), kin.X,
                                                                                 kin.Xdot, np.array([20.0]))))


def test_the_package_controller_is_the_compiled_law(paper, rng):
    """CartesianSlidingPD's methods return the engine's numbers; its pieces equal the oracle's."""
    est = make_estimate(paper.robot, "scale", scale=1.25)
    kw = {"switching": "tanh", "reading": "task"}
    ctrl, ref = CartesianSlidingPD(est, paper.surface, paper.reference, **kw), NumpySlidingPD(est, paper.surface,
                                                                                              paper.reference, **kw)
    y0 = random_measurement(rng, paper, 0.0)
    np.testing.assert_array_equal(ctrl.reset(0.0, y0), ref.reset(0.0, y0))
    assert close(ctrl.S_p0, ref.S_p0) and close(ctrl.posture, ref.posture)
    y = random_measurement(rng, paper, 0.3)
    z = 0.01 * rng.standard_normal(4)
    for got, want in zip(ctrl.position_surface(0.3, y), ref.position_surface(0.3, y), strict=True):
        assert close(got, want)
    for got, want in zip(ctrl.nominal_reference(0.3, z, y), ref.nominal_reference(0.3, z, y), strict=True):
        assert close(got, want)
    J = ctrl.nominal_reference(0.3, z, y)[2]
    assert close(ctrl.constraint_projector(J), ref.constraint_projector(J))
    assert close(ctrl.torque(0.3, z, y), ref.torque(0.3, z, y))
    ctrl.alpha = 30.0  # a changed gain rebuilds the compiled law (keeping the reset)
    ref.alpha = 30.0
    assert close(ctrl.torque(0.3, z, y), ref.torque(0.3, z, y))


def test_a_model_overriding_the_jacobian_is_called_back(paper, rng):
    from sliding_force.model.robot import RobotModel

    class Rotated(RobotModel):
        def jacobian(self, q):
            c, s = np.cos(0.2), np.sin(0.2)
            return np.array([[c, -s], [s, c]]) @ super().jacobian(q)

    est = paper.robot.copy()
    est.__class__ = Rotated
    worst = compare_law(paper, est, rng, callback=True)
    assert worst <= RTOL


def test_a_python_error_in_a_callback_reaches_python(paper):
    class Broken(CartesianSlidingPD):
        def torque(self, t, z, y):
            raise KeyError("broken on purpose")

    cc = _core.controller(Broken(paper.robot.copy(), paper.surface, paper.reference))
    kin = paper.robot.kinematics(paper.q0, np.zeros(2))
    with pytest.raises(KeyError, match="broken on purpose"):
        cc.torque(0.1, np.zeros(4), paper.q0, np.zeros(2), kin.X, kin.Xdot, np.array([20.0]))


# -- the crossing: the law's gains are one bound struct, filled by field name -----------------


def _keyword_defaults(cls) -> dict:
    import inspect

    return {p.name: p.default for p in inspect.signature(cls.__init__).parameters.values() if p.kind == p.KEYWORD_ONLY}


def test_the_law_struct_and_the_controller_signature_name_the_same_gains():
    kw = _keyword_defaults(CartesianSlidingPD)
    assert set(_core.fields(_core.engine.SlidingPDGains)) == set(kw)
    # every default stated in C++ is the signature's (Kd: a scalar in Python, no C++ default; posture: none)
    g = _core.engine.SlidingPDGains()
    for name in set(kw) - {"Kd", "posture", "orientation"}:
        value = getattr(g, name)
        assert kw[name] == (value.name if hasattr(value, "name") else value), name


def test_the_orientation_struct_and_the_task_dataclass_agree():
    import dataclasses

    from sliding_force.task.orientation import OrientationTask

    engine_fields = set(_core.fields(_core.engine.OrientationGains))
    task_fields = {f.name for f in dataclasses.fields(OrientationTask)}
    derived = set(OrientationTask.ENGINE_DERIVED)
    # every engine field is a field of the same name or derived; what is left of the dataclass feeds a derived one
    assert engine_fields - derived <= task_fields
    assert derived <= engine_fields
    assert task_fields - engine_fields == {"rpy_deg", "direction", "tilt_deg"}
    defaults = _core.engine.OrientationGains()
    for f in dataclasses.fields(OrientationTask):
        if f.name in engine_fields - derived and f.name not in ("task", "target"):
            assert getattr(defaults, f.name) == f.default, f.name


def test_fill_sets_every_field_by_name_and_names_a_missing_one(paper):
    ctrl = CartesianSlidingPD(paper.robot.copy(), paper.surface, paper.reference, alpha=7.0, switching="tanh",
                              reading="task", damping=0.01)
    g = ctrl.engine_gains()
    assert (g.alpha, g.switching.name, g.reading.name, g.damping) == (7.0, "tanh", "task", 0.01)
    assert g.Kd.shape == (2, 2) and g.posture.size == 0
    with pytest.raises(ValueError, match="no field nonsense"):
        _core.fill(_core.engine.SlidingPDGains(), ctrl, nonsense=1.0)
    with pytest.raises(ValueError, match="switching is 'wobble'; choose one of sign, tanh, sat"):
        _core.fill(_core.engine.SlidingPDGains(), ctrl, switching="wobble")
    with pytest.raises(ValueError, match=r"SlidingPDGains\.alpha: no value"):
        _core.fill(_core.engine.SlidingPDGains(), object())


def test_parameters_are_every_keyword_argument(paper):
    ctrl = CartesianSlidingPD(paper.robot.copy(), paper.surface, paper.reference, damping=0.02)
    p = ctrl.parameters()
    assert list(p) == list(_keyword_defaults(CartesianSlidingPD))
    assert p["damping"] == 0.02 and p["posture"] is None and p["orientation"] is None and p["Kd"] == 150.0


def test_the_integral_limit_clips_the_position_integral_where_it_enters_v_p(paper):
    kin = paper.robot.kinematics(paper.q0, np.zeros(2))
    y = Measurement(0.2, paper.q0, np.zeros(2), kin.X, kin.Xdot, np.array([20.0]))
    z = np.array([-0.05, 0.9, 0.3, 0.1])  # (int sw(S_qp) [x, z], dF, int sw(S_qf)); z is the tangent axis
    clipped = z.copy()
    clipped[:2] = np.clip(z[:2], -0.5, 0.5)
    limited = CartesianSlidingPD(paper.robot.copy(), paper.surface, paper.reference, integral_limit=0.5)
    plain = CartesianSlidingPD(paper.robot.copy(), paper.surface, paper.reference)
    for c in (limited, plain):
        c.reset(0.0, y._replace(t=0.0))
    assert close(limited.torque(0.2, z, y), plain.torque(0.2, clipped, y), rtol=1e-15)
    assert not close(plain.torque(0.2, z, y), plain.torque(0.2, clipped, y))
    assert close(limited.torque(0.2, clipped, y), plain.torque(0.2, clipped, y), rtol=1e-15)
    with pytest.raises(ValueError, match="integral_limit must be >= 0"):
        CartesianSlidingPD(paper.robot.copy(), paper.surface, paper.reference, integral_limit=-1.0)


@pytest.mark.parametrize("reading", ("joint", "task"))
def test_the_integral_limit_agrees_with_the_numpy_law(paper, rng, reading):
    # I_p entries ~0.01 (compare_law's states): a limit of 0.005 binds on most of them
    assert compare_law(paper, paper.robot.copy(), rng, n_states=8, reading=reading, integral_limit=0.005) <= RTOL
