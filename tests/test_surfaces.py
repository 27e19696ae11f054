import numpy as np
import pytest

from sliding_force.task.surfaces import Plane, joint_constraint


def test_plane_basics():
    plane = Plane([0.45, 0.0], [-2.0, 0.0])
    np.testing.assert_allclose(plane.normal, [-1.0, 0.0])
    assert plane.value(np.array([0.40, 0.3]))[0] == pytest.approx(0.05)  # free space: phi > 0
    assert plane.value(np.array([0.50, 0.3]))[0] == pytest.approx(-0.05)
    np.testing.assert_allclose(plane.project(np.array([0.3, 0.2])), [0.45, 0.2])


def test_tangent_projector_is_an_orthogonal_projector(rng):
    plane = Plane(rng.normal(size=3), rng.normal(size=3))
    Q = plane.tangent_projector(np.zeros(3))
    np.testing.assert_allclose(Q @ Q, Q, atol=1e-15)
    np.testing.assert_allclose(Q, Q.T, atol=1e-15)
    np.testing.assert_allclose(Q @ plane.normal_jacobian(np.zeros(3)).T, 0, atol=1e-15)
    assert np.linalg.matrix_rank(Q) == 2


def test_generic_hessian_and_normal_dot_for_plane_are_zero(rng):
    plane = Plane(rng.normal(size=2), rng.normal(size=2))
    X, V = rng.normal(size=2), rng.normal(size=2)
    from sliding_force.task.surfaces import Surface

    # The base-class formulas, applied to the plane's value and gradient.
    np.testing.assert_allclose(Surface.hessian(plane, X), 0, atol=1e-9)
    np.testing.assert_allclose(Surface.normal_jacobian_dot(plane, X, V), 0, atol=1e-9)


def test_joint_constraint_is_normal_times_jacobian(paper, rng):
    q, v = paper.q0, rng.normal(size=2)
    kin = paper.robot.kinematics(q, v)
    d, Jphi, drift = joint_constraint(paper.surface, kin.X, kin.Xdot, kin.J, kin.Jdot_qdot)
    np.testing.assert_allclose(Jphi, -kin.J[:1], atol=1e-15)  # wall normal is -x
    np.testing.assert_allclose(drift, -kin.Jdot_qdot[:1], atol=1e-15)
    assert abs(d[0]) < 1e-12


@pytest.mark.parametrize("point, normal, message", [([0, 0], [0, 0], "zero"), ([0, 0, 0], [1, 0], "coordinates")])
def test_bad_planes(point, normal, message):
    with pytest.raises(ValueError, match=message):
        Plane(point, normal)
