import numpy as np
import pytest

import sliding_force as sf
from sliding_force.controllers import Measurement, switching_function
from sliding_force.model.uncertainty import exact, scaled_link_lengths


def measurement_on_reference(paper, t, force=20.0):
    """A state exactly on the desired path at time t (true kinematics)."""
    d = paper.reference.sample(t)
    q = paper.robot.inverse_kinematics(d.X, paper.q0)
    v = np.linalg.solve(paper.robot.jacobian(q), d.Xdot)
    kin = paper.robot.kinematics(q, v)
    return Measurement(t, q, v, kin.X, kin.Xdot, np.array([force]))


@pytest.mark.parametrize("reading", ["task", "joint"])
@pytest.mark.parametrize("switching", ["sign", "tanh"])
def test_zero_errors_give_only_the_feedforward_torque(paper, reading, switching):
    ctrl = sf.CartesianSlidingPD(exact(paper.robot), paper.surface, paper.reference, reading=reading, switching=switching)
    t = 0.37
    y = measurement_on_reference(paper, t)
    z = ctrl.reset(t, y)
    np.testing.assert_allclose(ctrl.S_p0, 0, atol=1e-12)
    tau = ctrl.torque(t, z, y)
    lam_d = paper.reference.sample(t).force
    Jphi = paper.surface.normal_jacobian(y.X) @ paper.robot.jacobian(y.q)
    np.testing.assert_allclose(tau, -Jphi.T @ lam_d, atol=1e-9)
    zdot = ctrl.state_derivative(t, z, y)
    np.testing.assert_allclose(zdot[:2], 0, atol=1e-12)  # sw(0) = 0
    assert zdot[2] == pytest.approx(y.force[0] - lam_d[0])


def test_no_reaching_phase(paper):
    """S_qp(t0) = 0 whatever the initial error (the point of S_dp)."""
    ctrl = sf.CartesianSlidingPD(scaled_link_lengths(paper.robot, 1.25), paper.surface, paper.reference,
                                 tangent_projection=False)
    kin = paper.robot.kinematics(paper.q0, np.array([0.3, -0.1]))
    y = Measurement(0.0, paper.q0, np.array([0.3, -0.1]), kin.X, kin.Xdot, np.array([10.0]))
    ctrl.reset(0.0, y)
    S_p, S_dp, S_qp, dX, _ = ctrl.position_surface(0.0, y)
    assert np.linalg.norm(S_p) > 1e-3
    np.testing.assert_allclose(S_qp, 0, atol=1e-15)
    # ... and S_dp decays with kappa_p.
    _, S_dp_later, _, _, _ = ctrl.position_surface(0.1, y)
    np.testing.assert_allclose(S_dp_later, S_dp * np.exp(-ctrl.kappa_p * 0.1), rtol=1e-12)


def test_joint_projector_properties(paper, rng):
    ctrl = sf.CartesianSlidingPD(scaled_link_lengths(paper.robot, 0.75), paper.surface, paper.reference)
    for _ in range(5):
        Jphi = rng.normal(size=(1, 2))
        Q = ctrl.constraint_projector(Jphi)
        np.testing.assert_allclose(Q @ Q, Q, atol=1e-14)
        np.testing.assert_allclose(Q @ Jphi.T, 0, atol=1e-14)
        np.testing.assert_allclose(Jphi @ Q, 0, atol=1e-14)


def test_joint_reading_moves_tangentially_under_the_estimate(paper):
    """Reading (a): the position part of q̇_r has no normal component under Ĵ."""
    est = scaled_link_lengths(paper.robot, 1.25)
    ctrl = sf.CartesianSlidingPD(est, paper.surface, paper.reference, reading="joint")
    y = measurement_on_reference(paper, 0.2)
    z = ctrl.reset(0.0, y)
    z[:] = 0.0
    qdot_r, Jh, Jphi, S_qf = ctrl.nominal_reference(0.2, z, y)
    np.testing.assert_allclose(Jphi @ qdot_r, 0, atol=1e-12)


@pytest.mark.parametrize("reading", ["joint", "task"])
def test_force_integral_enters_as_eq_19_says(paper, reading):
    """A change of ΔF changes τ by K_d β (Ĵ_φᵀ or Ĵ⁻¹J_φXᵀ) ΔF + Ĵ_φᵀ(η ΔF + γ_F tanh(μ ΔF)), pushing out."""
    est = scaled_link_lengths(paper.robot, 1.25)
    ctrl = sf.CartesianSlidingPD(est, paper.surface, paper.reference, reading=reading)
    y = measurement_on_reference(paper, 0.2)
    z0 = ctrl.reset(0.2, y)
    z1 = z0.copy()
    dF = 0.01  # N·s
    z1[2] = dF
    dtau = ctrl.torque(0.2, z1, y) - ctrl.torque(0.2, z0, y)
    Jh = est.jacobian(y.q)
    N = paper.surface.normal_jacobian(y.X)
    dqr = np.linalg.solve(Jh, N.T @ [ctrl.beta * dF]) if reading == "task" else (N @ Jh).T @ [ctrl.beta * dF]
    expected = ctrl.Kd @ dqr + (N @ Jh).T @ [ctrl.eta * dF + ctrl.gamma_F * np.tanh(ctrl.mu * dF)]
    np.testing.assert_allclose(dtau, expected, atol=1e-12)
    # Too much force (ΔF > 0) makes the arm push out of the wall (along +normal).
    J = paper.robot.jacobian(y.q)
    assert (N @ np.linalg.solve(J.T, dtau))[0] > 0


@pytest.mark.parametrize("kind, x, expected", [
    ("sign", np.array([-2.0, 0.0, 3.0]), [-1, 0, 1]),
    ("tanh", np.array([-2e-3, 0.0, 1e-3]), np.tanh([-2.0, 0.0, 1.0])),
    ("sat", np.array([-2e-3, 0.5e-3, 1e-3]), [-1.0, 0.5, 1.0]),
])
def test_switching_functions(kind, x, expected):
    np.testing.assert_allclose(switching_function(kind, 1e-3)(x), expected, atol=1e-15)


def test_step_is_forward_euler_of_the_pure_functions(paper):
    ctrl = sf.CartesianSlidingPD(scaled_link_lengths(paper.robot, 1.25), paper.surface, paper.reference)
    y0 = measurement_on_reference(paper, 0.0, force=18.0)
    y1 = measurement_on_reference(paper, 0.001, force=23.0)
    ctrl.start(0.0, y0)
    ctrl.step(0.0, y0)
    tau1 = ctrl.step(0.001, y1)
    z0 = ctrl.reset(0.0, y0)
    z1 = z0 + 0.001 * ctrl.state_derivative(0.0, z0, y0)
    np.testing.assert_allclose(tau1, ctrl.torque(0.001, z1, y1), atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"reading": "diagonal"}, "unknown reading"),
    ({"switching": "relay"}, "unknown switching"),
    ({"switching": "tanh", "eps_p": 0.0}, "width must be positive"),
    ({"Kd": np.eye(3)}, "Kd must be"),
])
def test_bad_controller_arguments(paper, kwargs, message):
    with pytest.raises(ValueError, match=message):
        sf.CartesianSlidingPD(exact(paper.robot), paper.surface, paper.reference, **kwargs)


def test_surface_dimension_must_match_task(paper):
    with pytest.raises(ValueError, match="3-D task space but the task has 2 axes"):
        sf.CartesianSlidingPD(exact(paper.robot), sf.Plane([0, 0, 0], [1, 0, 0]), paper.reference)


@pytest.mark.parametrize("Kd, want", [(150.0, 150.0), (np.diag([3.0, 3.0]), 3.0), (np.diag([3.0, 3.0 + 1e-9]), 3.0),
                                      (np.diag([3.0, 4.0]), [[3.0, 0.0], [0.0, 4.0]]),
                                      (np.array([[3.0, 1e-3], [0.0, 3.0]]), [[3.0, 1e-3], [0.0, 3.0]])])
def test_the_reported_Kd_is_a_number_when_it_is_close_to_one_times_the_identity(paper, Kd, want):
    ctrl = sf.CartesianSlidingPD(exact(paper.robot), paper.surface, paper.reference, Kd=Kd)
    got = ctrl.parameters()["Kd"]
    assert got == want and type(got) is type(want)
