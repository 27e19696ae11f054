"""Curved surfaces, paths on them, and the drift term: checked against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from sliding_force import CartesianSlidingPD, RobotModel, Simulator, SinusoidalForce, SinusoidalPath
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.task.contact import surface_scenario
from sliding_force.task.paths import CirclePath, ProjectedPath, check_on_surface
from sliding_force.task.scenario import urdf_path
from sliding_force.task.surfaces import Cylinder, ImplicitSurface, Sphere, Surface, joint_constraint

RNG = np.random.default_rng(3)


def ellipsoid(with_hessian: bool):
    """φ = (xᵀ A x − 1)/2 with A = diag(1/a²): an ellipsoid of semi-axes a."""
    A = np.diag(1.0 / np.array([0.3, 0.2, 0.25]) ** 2)
    c = np.array([0.4, 0.0, 0.1])
    return ImplicitSurface(
        lambda X: 0.5 * ((X - c) @ A @ (X - c) - 1.0),
        lambda X: A @ (X - c),
        dim=3,
        hessian=(lambda X: A) if with_hessian else None,
        name="ellipsoid",
    )


SURFACES = {
    "sphere": Sphere([0.4, 0.1, 0.0], 0.2),
    "sphere_inside": Sphere([0.4, 0.1, 0.0], 0.2, side="inside"),
    "circle": Sphere([0.5, 0.0], 0.2),
    "cylinder": Cylinder([0.4, 0.1, 0.0], [0.0, 1.0, 1.0], 0.15),
    "ellipsoid_hessian": ellipsoid(True),
    "ellipsoid_fd": ellipsoid(False),
}


def _points(surface: Surface, k: int = 5):
    base = getattr(surface, "center", getattr(surface, "point", np.array([0.4, 0.0, 0.1])))
    return [base + RNG.uniform(0.1, 0.3, surface.dim) * RNG.choice([-1, 1], surface.dim) for _ in range(k)]


def _fd(f, x, h=1e-6):
    cols = []
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("name", SURFACES)
def test_gradient_and_hessian_match_finite_differences(name):
    s = SURFACES[name]
    for X in _points(s):
        np.testing.assert_allclose(s.gradient(X), _fd(s.value, X), atol=1e-8)
        np.testing.assert_allclose(s.hessian(X), _fd(s.gradient, X), atol=1e-6)


def test_fd_hessian_of_user_surface_equals_given_hessian():
    a, b = ellipsoid(True), ellipsoid(False)
    for X in _points(a):
        np.testing.assert_allclose(b.hessian(X), a.hessian(X), rtol=1e-7, atol=1e-6)


@pytest.mark.parametrize("name", SURFACES)
def test_normal_jacobian_dot_is_time_derivative_of_normal(name):
    s = SURFACES[name]
    for X in _points(s, 3):
        Xdot = RNG.normal(size=s.dim)
        h = 1e-6
        fd = (s.normal_jacobian(X + h * Xdot) - s.normal_jacobian(X - h * Xdot)) / (2 * h)
        np.testing.assert_allclose(s.normal_jacobian_dot(X, Xdot), fd, atol=1e-6)


@pytest.mark.parametrize("name", ["sphere", "cylinder", "ellipsoid_fd"])
def test_drift_term_is_derivative_of_Jphi_qdot_along_a_trajectory(name):
    """J̇_φ q̇ = d/dt (J_φ(q) q̇) along q(t) = q₀ ⊕ t v (q̈ = 0), UR-like 3-DOF spatial arm."""
    from sliding_force.model.arms import load_arm

    robot = load_arm("ur5").locked(["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"], {"wrist_2_joint": -1.57})
    s = SURFACES[name]
    q0 = np.array([0.2, -1.0, 1.4])
    v = np.array([0.7, -0.4, 0.9])

    def Jphi_qdot(t):
        q = robot.integrate(q0, t * v)
        kin = robot.kinematics(q, v)
        return joint_constraint(s, kin.X, kin.Xdot, kin.J, kin.Jdot_qdot)[1] @ v

    kin = robot.kinematics(q0, v)
    _, _, drift = joint_constraint(s, kin.X, kin.Xdot, kin.J, kin.Jdot_qdot)
    h = 1e-4
    fd = (-Jphi_qdot(2 * h) + 8 * Jphi_qdot(h) - 8 * Jphi_qdot(-h) + Jphi_qdot(-2 * h)) / (12 * h)
    assert abs(drift[0]) > 1e-2  # curvature makes it non-trivial
    np.testing.assert_allclose(drift, fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("name", ["sphere", "sphere_inside", "cylinder", "ellipsoid_hessian"])
def test_projection_lands_on_surface(name):
    s = SURFACES[name]
    for Y in _points(s):
        X = s.project(Y)
        assert abs(s.value(X)[0]) < 1e-12
        # The exact projections are closest points: Y − X is along the normal.
        if not isinstance(s, ImplicitSurface):
            r = Y - X
            np.testing.assert_allclose(r - (s.normal_jacobian(X)[0] @ r) * s.normal_jacobian(X)[0], 0, atol=1e-12)


@pytest.mark.parametrize("name", ["sphere", "circle", "cylinder", "ellipsoid_hessian"])
def test_projected_path_is_on_surface_with_consistent_derivatives(name):
    s = SURFACES[name]
    c = getattr(s, "center", getattr(s, "point", np.array([0.4, 0.0, 0.1])))
    direction = np.ones(s.dim) / np.sqrt(s.dim)
    base = SinusoidalPath(c + 0.3 * np.eye(s.dim)[-1] + 0.05, direction, 0.1, 2.0)
    path = ProjectedPath(base, s)
    assert check_on_surface(path, s, 2.0) < 1e-12
    h = 1e-4
    for t in np.linspace(0.0, 2.0, 7):
        X, Xd, Xdd = path(t)
        fd_v = (path(t + h)[0] - path(t - h)[0]) / (2 * h)
        fd_a = (path(t + h)[1] - path(t - h)[1]) / (2 * h)
        np.testing.assert_allclose(Xd, fd_v, atol=1e-7)
        np.testing.assert_allclose(Xdd, fd_a, atol=1e-5)


def test_exact_projected_motion_equals_generic_finite_difference_one():
    """Closed-form ``project_motion`` of sphere and cylinder vs the base class's O(h⁴) differences."""
    for s in (SURFACES["sphere"], SURFACES["cylinder"]):
        Y, Yd, Ydd = s.project(np.array([0.55, 0.2, 0.2])) * 1.1, RNG.normal(size=3), RNG.normal(size=3)
        exact = s.project_motion(Y, Yd, Ydd)
        generic = Surface.project_motion(s, Y, Yd, Ydd)
        for a, b in zip(exact, generic, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-8)


def test_latitude_circle_lies_on_sphere_and_off_circle_is_refused():
    s = SURFACES["sphere"]
    a = 0.6
    path = CirclePath(s.center + [0, 0, s.radius * np.cos(a)], s.radius * np.sin(a), [1, 0, 0], [0, 1, 0], omega=1.0)
    assert check_on_surface(path, s, 7.0) < 1e-15
    wrong = CirclePath(s.center + [0, 0, s.radius * np.cos(a)], 1.01 * s.radius * np.sin(a), [1, 0, 0], [0, 1, 0], 1.0)
    with pytest.raises(ValueError, match="not on the surface"):
        check_on_surface(wrong, s, 1.0)


def test_bad_surfaces_and_paths_are_refused():
    with pytest.raises(ValueError, match="radius must be positive"):
        Sphere([0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="side must be"):
        Sphere([0, 0, 0], 1.0, side="above")
    with pytest.raises(ValueError, match="3-D task space"):
        Cylinder([0, 0], [0, 1], 0.1)
    with pytest.raises(ValueError, match="axis is zero"):
        Cylinder([0, 0, 0], [0, 0, 0], 0.1)
    with pytest.raises(ValueError, match="needs callables"):
        ImplicitSurface(1.0, lambda X: X, dim=2)
    with pytest.raises(ValueError, match="parallel"):
        CirclePath([0, 0, 0], 0.1, [1, 0, 0], [2, 0, 0], 1.0)
    with pytest.raises(ValueError, match="projection is undefined"):
        Sphere([0, 0, 0], 1.0).project_motion(np.zeros(3), np.ones(3), np.ones(3))
    flat = ImplicitSurface(lambda X: X[0] ** 2 + 1.0, lambda X: np.array([2 * X[0], 0.0]), dim=2)
    with pytest.raises(ValueError, match="could not project"):
        flat.project(np.array([0.0, 0.0]))


def test_short_run_on_a_circle_keeps_phi_below_1e_8():
    """3-DOF planar arm pressing on the outside of a circle, 25 % Jacobian error: max |φ| < 1e-8 m."""
    robot = RobotModel.from_urdf(urdf_path("planar_3dof"), "tip", "xz")
    circle = Sphere([0.75, 0.0], 0.15)  # free space outside the disc
    path = CirclePath(circle.center, circle.radius, [1, 0], [0, 1], omega=2.0, phase=np.pi, sweep=0.4)
    sc = surface_scenario(
        robot,
        circle,
        path,
        SinusoidalForce(15.0, 3.0, 4.0),
        q_guess=np.array([0.5, -1.0, -0.5]),
        duration=0.5,
        initial_error=[0.0, 0.005],
    )
    ctrl = CartesianSlidingPD(scaled_link_lengths(robot, 1.25), circle, sc.reference, switching="tanh")
    res = Simulator(robot, circle, ctrl, sc.reference, dt=2.5e-4).run(sc.q0, sc.v0, 0.5)
    assert res.ok
    assert np.max(np.abs(res.phi)) < 1e-8
    assert np.min(res.lam) > 0
    # The tangential error shrinks from its 5 mm start (about e^{-κ_p t}, κ_p = 10/s).
    err = np.linalg.norm(res.tangential_error(), axis=1)
    assert err[-1] < 0.05 * err[0]


@pytest.mark.parametrize("name", ["sphere", "cylinder", "ellipsoid_fd"])
def test_constraint_jacobian_is_gradient_of_phi_of_q_on_the_surface(name):
    """On φ = 0, J_φ = J_φX J equals ∂(φ/‖∇φ‖)(f(q))/∂q, by finite differences in q."""
    from sliding_force.model.arms import load_arm
    from sliding_force.task.contact import contact_configuration

    robot = load_arm("ur5")
    s = SURFACES[name]
    q = contact_configuration(robot, s, np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0]))
    kin = robot.kinematics(q, np.zeros(robot.nv))
    _, Jphi, _ = joint_constraint(s, kin.X, kin.Xdot, kin.J, kin.Jdot_qdot)
    fd = _fd(lambda qq: s.distance(robot.position(qq)), q, h=1e-6)
    np.testing.assert_allclose(Jphi, fd, atol=1e-8)
