import closed_form as cf
import numpy as np
import pytest

import sliding_force as sf
from sliding_force.task.scenario import urdf_path


@pytest.fixture(scope="module")
def robot():
    return sf.RobotModel.from_urdf(urdf_path("paper_2dof"), "tip", "xz")


def random_states(rng, n=20):
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)


def test_kinematics_match_closed_form(robot, rng):
    for q, v in random_states(rng):
        kin = robot.kinematics(q, v)
        np.testing.assert_allclose(kin.X, cf.fk(q), atol=1e-12)
        np.testing.assert_allclose(kin.J, cf.jac(q), atol=1e-12)
        np.testing.assert_allclose(kin.Xdot, cf.jac(q) @ v, atol=1e-12)
        np.testing.assert_allclose(kin.Jdot_qdot, cf.jdot_qdot(q, v), atol=1e-10)
        np.testing.assert_allclose(robot.position(q), cf.fk(q), atol=1e-12)
        np.testing.assert_allclose(robot.jacobian(q), cf.jac(q), atol=1e-12)


def test_dynamics_match_closed_form(robot, rng):
    for q, v in random_states(rng):
        np.testing.assert_allclose(robot.mass_matrix(q), cf.mass(q), atol=1e-10)
        np.testing.assert_allclose(robot.gravity(q), cf.gravity(q), atol=1e-10)
        np.testing.assert_allclose(robot.coriolis(q, v), cf.coriolis(q, v), atol=1e-10)
        np.testing.assert_allclose(robot.nonlinear_effects(q, v), cf.coriolis(q, v) + cf.gravity(q), atol=1e-10)


def test_jacobian_and_drift_against_finite_differences(robot, rng):
    h = 1e-6
    for q, v in random_states(rng, 10):
        J_fd = np.column_stack([(robot.position(q + h * e) - robot.position(q - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(robot.jacobian(q), J_fd, atol=1e-8)
        # J̇q̇ = d/dt (J(q(t)) q̇) along q(t) = q + t q̇ at fixed q̇.
        dJv = (robot.jacobian(q + h * v) @ v - robot.jacobian(q - h * v) @ v) / (2 * h)
        np.testing.assert_allclose(robot.kinematics(q, v).Jdot_qdot, dJv, atol=1e-7)


def test_dynamics_terms_agree_with_kinematics(robot, rng):
    other = robot.copy()
    for q, v in random_states(rng, 5):
        a, b = robot.kinematics(q, v), other.dynamics_terms(q, v)
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, atol=1e-14)


def test_inverse_kinematics_reaches_target(robot):
    X = np.array([0.45, 0.05])
    q = robot.inverse_kinematics(X, np.array([0.7, -1.9]))
    np.testing.assert_allclose(cf.fk(q), X, atol=1e-11)
    assert q[1] < 0  # the guess's elbow is kept


def test_unreachable_target_says_so(robot):
    with pytest.raises(sf.UnreachableTarget, match="cannot reach"):
        robot.inverse_kinematics(np.array([1.0, 0.0]), np.array([0.1, -0.1]))


def test_missing_frame_lists_frames():
    with pytest.raises(sf.FrameNotFound, match="the model has the frames: .*link2.*tip") as info:
        sf.RobotModel.from_urdf(urdf_path("paper_2dof"), "gripper", "xz")
    assert "tip" in info.value.available


def test_missing_urdf(tmp_path):
    with pytest.raises(sf.ModelError, match="does not exist"):
        sf.RobotModel.from_urdf(tmp_path / "nope.urdf", "tip")


def test_unparseable_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(sf.ModelError, match="is not valid XML"):
        sf.RobotModel.from_urdf(bad, "a")


@pytest.mark.parametrize("axes, message", [("xw", "unknown task axis"), ("xx", "repeat"), ("", "empty")])
def test_bad_axes(axes, message):
    with pytest.raises(ValueError, match=message):
        sf.RobotModel.from_urdf(urdf_path("paper_2dof"), "tip", axes)


def test_unknown_shipped_urdf_lists_shipped():
    with pytest.raises(FileNotFoundError, match="paper_2dof"):
        urdf_path("no_such_arm")


def test_copy_has_its_own_data(robot):
    other = robot.copy()
    assert other.data is not robot.data and other.model is not robot.model
    robot.position(np.array([0.1, 0.2]))
    other.position(np.array([1.0, -1.0]))
    np.testing.assert_allclose(robot.data.oMf[robot.frame_id].translation[[0, 2]], cf.fk([0.1, 0.2]), atol=1e-12)
