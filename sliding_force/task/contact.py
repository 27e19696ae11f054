"""Getting into contact: a configuration on the surface, and whole scenarios.

:func:`contact_configuration` finds ``q`` with ``f(q) = X*`` for a point ``X*``
of the surface (the path's start, or the surface point nearest the arm), by
damped Newton steps from a guess; a redundant arm is pulled towards the guess
in its null space.  :func:`surface_scenario` assembles a
:class:`~sliding_force.task.scenario.Scenario` from an arm, a surface, a path on it
and a force profile.
"""

from __future__ import annotations

import numpy as np

from ..errors import SingularConfiguration, UnreachableTarget
from ..model.robot import RobotModel
from .paths import check_on_surface
from .scenario import Reference, Scenario
from .surfaces import Surface

__all__ = ["contact_configuration", "surface_scenario"]


def contact_configuration(
    robot: RobotModel,
    surface: Surface,
    q_guess: np.ndarray | None = None,
    X_target: np.ndarray | None = None,
    *,
    tol: float = 1e-12,
    max_iter: int = 500,
    damping: float = 1e-4,
    posture_gain: float = 0.1,
    min_singular_value: float = 1e-3,
) -> np.ndarray:
    """A configuration whose task frame is on the surface, near ``q_guess``.

    Iterates the damped Newton step (Levenberg-Marquardt on ``e = X* − f(q)``)::

        q ← q ⊕ [ J⁺ e + k (I − J†J)(q_guess ⊖ q) ],   J⁺ = Jᵀ(J Jᵀ + d² I)⁻¹, J† = pinv(J)

    where ``X*`` is ``X_target`` (on the surface, e.g. the path start) or the
    projection of ``f(q_guess)`` on the surface.  Since ``φ(X*) = 0``, reaching
    ``X*`` is reaching the surface.

    Args:
        robot: The arm.
        surface: The surface (task coordinates).
        q_guess: Starting configuration (default neutral).
        X_target: Point of the surface to reach [m]; default: projection of ``f(q_guess)``.
        tol: Task-space distance accepted [m].
        max_iter: Newton iterations.
        damping: ``d`` [m].
        posture_gain: ``k``, null-space pull towards ``q_guess`` (redundant arms).
        min_singular_value: Smallest acceptable ``σ_min(J)`` at the solution [m/rad].

    Raises:
        ValueError: If ``X_target`` is not on the surface.
        UnreachableTarget: If Newton ends farther than ``tol`` from ``X*`` (out of reach).
        SingularConfiguration: If ``J`` at the solution has ``σ_min`` below
            ``min_singular_value`` (the message gives ``σ_min``).
    """
    q0 = robot.neutral() if q_guess is None else np.array(q_guess, dtype=float)
    if q0.shape != (robot.nq,):
        raise ValueError(f"q_guess has shape {q0.shape}; the robot has nq = {robot.nq}")
    if X_target is None:
        X_target = surface.project(robot.position(q0))
    X_target = np.asarray(X_target, dtype=float)
    if X_target.shape != (robot.m,):
        raise ValueError(f"X_target has shape {X_target.shape}; the task has {robot.m} axes ({robot.axes_names})")
    d0 = float(np.max(np.abs(surface.distance(X_target))))
    if d0 > 1e-9:
        raise ValueError(
            f"X_target {X_target.tolist()} is {d0:.3g} m off the surface; project it first (surface.project)"
        )
    q = q0.copy()
    m, n = robot.m, robot.nv
    err = np.inf
    for _ in range(max_iter):
        e = X_target - robot.position(q)
        err = float(np.linalg.norm(e))
        if err <= tol:
            break
        J = robot.jacobian(q)
        Jp = J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(m))
        dq = Jp @ e
        if n > m and posture_gain > 0:
            back = _difference(robot, q, q0)
            dq = dq + posture_gain * (back - np.linalg.pinv(J) @ (J @ back))
        step = float(np.linalg.norm(dq))
        if step > 0.3:
            dq *= 0.3 / step
        q = robot.integrate(q, dq)
    else:
        raise UnreachableTarget(
            f"the task frame {robot.frame!r} of {robot.name} cannot reach the surface point "
            f"{np.round(X_target, 6).tolist()} from the given guess: the closest it got is {err:.3g} m away "
            f"after {max_iter} damped Newton steps. The surface may be out of reach: move it (or the path start) "
            "into the workspace, or give a better q guess.",
            residual=err,
        )
    sigma = robot.smallest_singular_value(q)
    if sigma < min_singular_value:
        raise SingularConfiguration(
            f"the contact configuration found for {robot.name} is singular: the smallest singular value of J is "
            f"{sigma:.3g} (below {min_singular_value:g}). Start away from the singularity (another q guess, "
            "or a path start not at the workspace boundary).",
            sigma_min=sigma,
        )
    return q


def _difference(robot: RobotModel, q, q_ref):
    import pinocchio as pin

    return pin.difference(robot.model, q, q_ref)


def surface_scenario(
    robot: RobotModel,
    surface: Surface,
    path,
    force,
    *,
    q_guess: np.ndarray | None = None,
    duration: float = 5.0,
    initial_error=None,
    name: str = "surface_task",
    description: str = "",
    check_path: bool = True,
) -> Scenario:
    """A scenario on any surface: the arm starts on it, near the path start.

    Args:
        robot: The true arm.
        surface: The surface (``surface.dim == robot.m``).
        path: ``t -> (X_d, Ẋ_d, Ẍ_d)`` on the surface (checked).
        force: ``t -> λ_d`` [N].
        q_guess: Guess for the start configuration.
        duration: Default simulated time [s].
        initial_error: Offset of the start from ``X_d(0)`` [m], shape ``(m,)``;
            the offset point is projected on the surface (default: none).
        name: Label.
        description: One line.
        check_path: Check the path lies on the surface over ``duration``.

    Raises:
        ValueError: If the dimensions differ or the path is off the surface.
        UnreachableTarget, SingularConfiguration: From :func:`contact_configuration`.
    """
    if surface.dim != robot.m:
        raise ValueError(
            f"the surface lives in {surface.dim}-D but the task has {robot.m} axes ({robot.axes_names}); "
            "give the surface in task coordinates"
        )
    if check_path:
        check_on_surface(path, surface, duration)
    X0 = np.asarray(path(0.0)[0], dtype=float)
    if initial_error is not None:
        X0 = surface.project(X0 + np.asarray(initial_error, dtype=float))
    q0 = contact_configuration(robot, surface, q_guess, X0)
    return Scenario(
        name=name,
        robot=robot,
        surface=surface,
        reference=Reference(path, force),
        q0=q0,
        v0=np.zeros(robot.nv),
        duration=float(duration),
        description=description,
    )
