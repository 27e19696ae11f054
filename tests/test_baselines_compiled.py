"""The compiled classical baselines equal their numpy statements (tests/oracle_baselines.py).

Each law at random states on three arms and four estimates (torque and ż to 1e-12 relative), its
pieces, whole runs through the engine's callbacks (the oracle, a Python controller) against the
compiled law (to 1e-9), and a subclass written in Python still called back.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from law_inputs import arm_scenarios, estimates, random_measurement
from oracle import close, rel
from oracle_baselines import (
    NumpyComputedTorque,
    NumpyFirstOrderSMC,
    NumpyHybrid,
    NumpyImpedance,
    NumpyJointSlidingPID,
)

from sliding_force import _core
from sliding_force.controllers import (
    ConstrainedComputedTorque,
    FirstOrderSlidingMode,
    HybridPositionForce,
    ImpedanceControl,
    JointSlidingPID,
    Measurement,
)
from sliding_force.errors import UnreachableTarget
from sliding_force.model.robot import RobotModel
from sliding_force.model.uncertainty import make_estimate
from sliding_force.sim.simulator import simulate

RTOL = 1e-12

#: (package class, oracle class, option sets to try)
LAWS = {
    "computed_torque": (ConstrainedComputedTorque, NumpyComputedTorque,
                        [{}, {"Kp": 900.0, "Kv": 30.0, "KI": 3.0, "damping": 0.02}]),
    "hybrid": (HybridPositionForce, NumpyHybrid,
               [{}, {"gravity_compensation": True, "Kp": 2500.0, "Kv": 200.0, "Ki": 10000.0, "KF": 4.0}]),
    "impedance": (ImpedanceControl, NumpyImpedance,
                  [{}, {"gravity_compensation": False, "stiffness": 3000.0, "damping": 250.0}]),
    "first_order_smc": (FirstOrderSlidingMode, NumpyFirstOrderSMC,
                        [{}, {"switching_space": "joint", "gravity_compensation": False, "Ks": 3.0},
                         {"alpha": 15.0, "Kd": 90.0, "eta": 6.0, "beta": 1.5, "damping": 0.02}]),
    "joint_sliding_pid": (JointSlidingPID, NumpyJointSlidingPID,
                          [{}, {"switching": "tanh", "eps_p": 0.02, "eps_f": 0.5, "kappa_p": 7.0, "kappa_f": 3.0,
                                "mu": 0.7}, {"switching": "sat", "eps_p": 0.05, "damping": 0.03}]),
}


@pytest.fixture(scope="module")
def arms(paper):
    return arm_scenarios(paper)


def compare_law(law, sc, est, rng, n_states=4, callback=False, **kw):
    cls, oracle_cls = LAWS[law][:2]
    ref = oracle_cls(est, sc.surface, sc.reference, **kw)
    ctrl = cls(est, sc.surface, sc.reference, **kw)
    handle = _core.controller(ctrl)
    assert handle.is_python == callback
    assert handle.n_states == ref.n_states
    y0 = random_measurement(rng, sc, 0.0)
    np.testing.assert_array_equal(ctrl.reset(0.0, y0), ref.reset(0.0, y0))
    worst = 0.0
    # time in order (the joint sliding PID's inverse kinematics is warm-started from its last solution)
    for t in np.sort(rng.uniform(0.01, 2.0, n_states)):
        y = random_measurement(rng, sc, float(t))
        z = rng.standard_normal(ref.n_states) * 0.01
        for got, want in ((ctrl.torque(t, z, y), ref.torque(t, z, y)),
                          (ctrl.state_derivative(t, z, y), ref.state_derivative(t, z, y))):
            assert got.shape == want.shape
            if not want.size:
                continue
            assert close(got, want, RTOL), (law, got, want, rel(got, want))
            worst = max(worst, rel(got, want))
    return worst


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("arm", ["paper", "planar_incline", "ur5_table", "ur5_sphere"])
def test_compiled_baseline_equals_its_numpy_statement(arms, arm, law):
    sc = arms[arm]
    rng = np.random.default_rng(zlib.crc32(f"{arm}-{law}".encode()))
    for options in LAWS[law][2]:
        for est in estimates(sc.robot).values():
            compare_law(law, sc, est, rng, **options)


def test_matrix_gains(arms):
    sc = arms["ur5_sphere"]
    rng = np.random.default_rng(5)
    A = rng.uniform(0.1, 1.0, (6, 6))
    Kd = A @ A.T + 6 * np.eye(6)
    B = rng.uniform(0.1, 1.0, (3, 3))  # every entry positive (the gains are checked entry by entry)
    K = B @ B.T * 1000.0 + 2000.0 * np.eye(3)
    est = make_estimate(sc.robot, "scale", scale=0.75)
    compare_law("hybrid", sc, est, rng, Kp=K, Kv=0.1 * K, Ki=2.0 * K)
    compare_law("impedance", sc, est, rng, stiffness=K, damping=0.05 * K)
    compare_law("first_order_smc", sc, est, rng, Kd=Kd, Ks=np.array([1.0, 2.0, 3.0]))
    compare_law("first_order_smc", sc, est, rng, Kd=Kd, Ks=np.arange(1.0, 7.0), switching_space="joint")
    compare_law("joint_sliding_pid", sc, est, rng, Kd=Kd)


def test_a_model_overriding_the_jacobian_is_called_back(paper, rng):
    class Rotated(RobotModel):
        def jacobian(self, q):
            c, s = np.cos(0.2), np.sin(0.2)
            return np.array([[c, -s], [s, c]]) @ super().jacobian(q)

    est = paper.robot.copy()
    est.__class__ = Rotated
    for law in ("hybrid", "impedance", "first_order_smc", "joint_sliding_pid"):
        assert compare_law(law, paper, est, rng, callback=True) <= RTOL
    assert compare_law("computed_torque", paper, est, rng) <= RTOL  # it reads the model's own J, compiled


def test_a_multiplicative_estimate_reaches_computed_torque(paper, rng):
    """J-hat = (I + Δ) J, and J-hat-dot q-dot = (I + Δ) J-dot q-dot (Δ constant), in computed torque as in the paper's
    law: the compiled torque equals the oracle's and moves with Δ (it ignored Δ before)."""
    exact = make_estimate(paper.robot, "exact")
    mult = make_estimate(paper.robot, "multiplicative", delta=0.2, seed=1)
    assert compare_law("computed_torque", paper, mult, rng) <= RTOL
    y = random_measurement(rng, paper, 0.3)
    z = np.array([0.01])
    taus = [ConstrainedComputedTorque(e, paper.surface, paper.reference).torque(0.3, z, y) for e in (exact, mult)]
    assert rel(taus[1], taus[0]) > 1e-2, taus


def test_pieces_equal_the_oracle(paper, rng):
    est = make_estimate(paper.robot, "scale", scale=1.25)
    y0 = random_measurement(rng, paper, 0.0)
    y = random_measurement(rng, paper, 0.3)
    ct, ct_ref = (c(est, paper.surface, paper.reference) for c in (ConstrainedComputedTorque, NumpyComputedTorque))
    assert close(ct.task_acceleration(0.3, y), ct_ref.task_acceleration(0.3, y))
    hy, hy_ref = (c(est, paper.surface, paper.reference) for c in (HybridPositionForce, NumpyHybrid))
    z = 0.01 * rng.standard_normal(3)
    assert close(hy.task_force(0.3, z, y), hy_ref.task_force(0.3, z, y))
    assert close(hy.pieces(0.3, z, y)["S"], hy_ref.selection_matrix(y.X))
    sm, sm_ref = (c(est, paper.surface, paper.reference) for c in (FirstOrderSlidingMode, NumpyFirstOrderSMC))
    for got, want in zip(sm.sliding_variable(0.3, z[:1], y), sm_ref.sliding_variable(0.3, z[:1], y), strict=True):
        assert close(got, want)
    assert close(sm.pieces(0.3, z[:1], y)["tau_sw"], sm_ref.switching_torque(*sm_ref.sliding_variable(0.3, z[:1], y)[:2],
                                                                             sm_ref.sliding_variable(0.3, z[:1], y)[3]))
    im, im_ref = (c(est, paper.surface, paper.reference) for c in (ImpedanceControl, NumpyImpedance))
    X0, Xdot0 = im_ref.virtual_target(0.3, y.X)
    p = im.pieces(0.3, np.zeros(0), y)
    assert close(p["X0"], X0) and close(p["Xdot0"], Xdot0)
    js, js_ref = (c(est, paper.surface, paper.reference) for c in (JointSlidingPID, NumpyJointSlidingPID))
    js.reset(0.0, y0)
    js_ref.reset(0.0, y0)
    for got, want in zip(js.desired_joint(0.3), js_ref.desired_joint(0.3), strict=True):
        assert close(got, want)
    z = 0.01 * rng.standard_normal(4)
    for got, want in zip(js.nominal_reference(0.3, z, y), js_ref.nominal_reference(0.3, z, y), strict=True):
        assert close(got, want)
    assert (js.ik_solves, js.ik_iterations) == (js_ref.ik_solves, js_ref.ik_iterations)
    assert js.ik_time_s > 0


def test_an_unreachable_target_raises_from_python_and_stops_a_run(paper):
    from sliding_force.task.scenario import Reference, SinusoidalForce, SinusoidalPath

    far = Reference(SinusoidalPath(center=np.array([5.0, 0.0]), direction=np.array([0.0, 1.0]), amplitude=0.0,
                                   omega=0.0), SinusoidalForce(15.0))
    ctrl = JointSlidingPID(paper.robot, paper.surface, far)
    kin = paper.robot.kinematics(paper.q0, np.zeros(2))
    y0 = Measurement(0.0, paper.q0, np.zeros(2), kin.X, kin.Xdot, np.array([15.0]))
    with pytest.raises(UnreachableTarget, match=r"cannot reach X = \[5, 0\]") as info:
        ctrl.reset(0.0, y0)
    assert info.value.residual > 3.0


# -- whole runs: the old Python path (the oracle, called back) == the compiled law ----------------------------


RUNS = [
    ("computed_torque", {}, "continuous"),
    ("hybrid", {"gravity_compensation": True}, "continuous"),
    ("impedance", {}, "continuous"),
    ("first_order_smc", {}, "sampled"),
    ("joint_sliding_pid", {}, "continuous"),
    ("joint_sliding_pid", {"switching": "tanh"}, "sampled"),
]


@pytest.mark.parametrize("law, options, control", RUNS)
def test_a_whole_run_equals_the_callback_run(paper, law, options, control):
    cls, oracle_cls = LAWS[law][:2]
    est = make_estimate(paper.robot, "scale", scale=1.25)
    kw = {"duration": 0.1, "dt": 1e-4, "control": control}
    if control == "sampled":
        kw["period"] = 1e-3
    old = simulate(paper, oracle_cls(est, paper.surface, paper.reference, **options), **kw)
    ctrl = cls(est, paper.surface, paper.reference, **options)
    new = simulate(paper, ctrl, **kw)
    assert old.info["engine"] == "compiled+callbacks" and new.info["engine"] == "compiled"
    assert old.ok and new.ok and len(new.t) == len(old.t)
    for name in ("q", "v", "lam", "tau", "z")[: 5 if new.z.size else 4]:
        assert rel(getattr(new, name), getattr(old, name)) <= 1e-9, (name, rel(getattr(new, name), getattr(old, name)))


def test_a_subclass_written_in_python_is_called_back(paper):
    class Softer(ImpedanceControl):
        def torque(self, t, z, y):
            return 0.5 * super().torque(t, z, y)

    ctrl = Softer(paper.robot, paper.surface, paper.reference)
    assert _core.controller(ctrl).is_python
    res = simulate(paper, ctrl, duration=0.02, dt=1e-4)
    ref = NumpyImpedance(paper.robot, paper.surface, paper.reference)
    assert res.info["engine"] == "compiled+callbacks"
    assert close(res.tau[-1], 0.5 * ref.torque(res.t[-1], np.zeros(0), Measurement(
        res.t[-1], res.q[-1], res.v[-1], res.X[-1], res.Xdot[-1], res.lam[-1])), 1e-12)


# -- the crossing: each law's gains are one bound struct, filled by field name --------------------------------


@pytest.mark.parametrize("law, struct, python_only", [
    ("computed_torque", "ComputedTorqueGains", set()),
    ("hybrid", "HybridGains", set()),
    ("impedance", "ImpedanceGains", set()),
    ("first_order_smc", "FirstOrderSMCGains", set()),
    ("joint_sliding_pid", "JointSlidingPIDGains", set()),
])
def test_the_struct_and_the_signature_name_the_same_gains(law, struct, python_only):
    import inspect

    cls = LAWS[law][0]
    kw = {p.name: p.default for p in inspect.signature(cls.__init__).parameters.values() if p.kind == p.KEYWORD_ONLY}
    g = getattr(_core.engine, struct)()
    fields = set(_core.fields(g)) - {"ik_damping", "ik_max_iter"}
    assert fields == set(kw) - python_only
    for name in fields:
        value = getattr(g, name)
        if isinstance(value, (float, int, bool)) or hasattr(value, "name"):
            assert kw[name] == (value.name if hasattr(value, "name") else value), name
