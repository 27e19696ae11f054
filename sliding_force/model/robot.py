"""Robot model: a URDF loaded into Pinocchio, one task frame and its task axes.

The task coordinates are ``X = f(q) ∈ Rᵐ``: the position of one frame along
``m`` world axes (``"xz"`` for the paper's planar arm, ``"xyz"`` for a spatial
arm).  The task Jacobian ``J = ∂f/∂q ∈ R^{m×n}`` is made of the matching rows of
Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian.

A :class:`RobotModel` owns its ``pin.Model`` and one ``pin.Data``.  The simulator
and every controller each hold their own :class:`RobotModel` (use :meth:`copy`),
so that no two users share a ``pin.Data`` behind each other's back.
"""

from __future__ import annotations

import copy as _copy
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFound, ModelError, UnreachableTarget
from .urdf_checks import check_inertias, check_joints, check_task_size, check_urdf_joints, reduced_model

__all__ = ["RobotModel", "Kinematics", "parse_axes", "reduced_model"]

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

def parse_axes(axes: str | Sequence[str]) -> tuple[int, ...]:
    """Turn ``"xz"`` (or ``["x", "z"]``) into world-axis indices ``(0, 2)``.

    Raises:
        ValueError: For an unknown or repeated axis, or an empty selection.
    """
    names = list(axes)
    if not names:
        raise ValueError("task axes are empty; give one or more of 'x', 'y', 'z', e.g. 'xz'")
    bad = [a for a in names if a not in _AXIS_INDEX]
    if bad:
        raise ValueError(f"unknown task axis {bad[0]!r}; task axes are letters of 'xyz', e.g. 'xz'")
    if len(set(names)) != len(names):
        raise ValueError(f"task axes {''.join(names)!r} repeat an axis; name each axis once")
    return tuple(_AXIS_INDEX[a] for a in names)


class Kinematics(NamedTuple):
    """Task-space kinematics at one state.

    Attributes:
        X: Task position ``f(q)``, shape ``(m,)`` [m].
        J: Task Jacobian ``∂f/∂q``, shape ``(m, n)``.
        Xdot: Task velocity ``J q̇``, shape ``(m,)`` [m/s].
        Jdot_qdot: Drift ``J̇ q̇`` (task acceleration at ``q̈ = 0``), shape ``(m,)`` [m/s²].
    """

    X: np.ndarray
    J: np.ndarray
    Xdot: np.ndarray
    Jdot_qdot: np.ndarray


class RobotModel:
    """A fixed-base arm with one task frame.

    Args:
        model: A Pinocchio model (it is used as given, not copied).
        frame: Name of the task frame (the end effector).
        axes: World axes of the task coordinates, e.g. ``"xz"`` or ``"xyz"``.
        name: A label for reports; defaults to the model's name.

    Raises:
        FrameNotFound: If ``frame`` is not a frame of ``model`` (the message
            lists the frames it has).
        ModelError: For a joint the controller cannot drive (floating base,
            spherical, planar, mimic, ...), a body with an impossible mass or
            inertia, or a task with more axes than the arm has joints.
    """

    #: On an estimate whose model is another robot's with new joint and frame placements only, how it was made
    #: (:class:`~sliding_force.model.uncertainty.PlacementEdit`): the engine makes its arm from that robot's.
    engine_placements: object | None = None
    #: A copy of ``model`` that the estimates made from this robot share as their base's model
    #: (:func:`sliding_force.model.uncertainty._model_as_now`; renewed when ``model`` no longer equals it).
    _model_copy: pin.Model | None = None
    #: That copy's joint and frame placements and parents (:func:`sliding_force.model.uncertainty._placements_now`).
    _placements_kept: tuple | None = None
    #: :attr:`data`, once made.
    _data: pin.Data | None = None

    def __init__(self, model: pin.Model, frame: str, axes: str | Sequence[str] = "xyz", *, name: str | None = None):
        self.model = model
        self.data = model.createData()
        self.axes = parse_axes(axes)
        self.axes_names = "".join("xyz"[i] for i in self.axes)
        self.name = name or model.name
        if not model.existFrame(frame):
            raise FrameNotFound(frame, [f.name for f in model.frames])
        self.frame = frame
        self.frame_id = _frame_id(model, frame)
        check_joints(model)
        check_inertias(model)
        check_task_size(model.nv, self.axes_names)
        self._zero_v = np.zeros(model.nv)
        # Row selection of the task axes: a slice when the axes are evenly spaced
        # (x, z -> 0:3:2), which numpy takes without copying; else an index array.
        self._rows = _row_selector(self.axes)
        self.locked_joints: tuple = ()
        self.package_dirs: tuple = ()
        self.urdf_path: Path | None = None  # set by from_urdf

    # -- construction -------------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        frame: str,
        axes: str | Sequence[str] = "xyz",
        *,
        name: str | None = None,
        lock: Sequence[str] = (),
        q_lock: dict | None = None,
        package_dirs: Sequence[str | Path] = (),
    ) -> RobotModel:
        """Load a URDF file.

        The URDF is checked before Pinocchio reads it: a ``floating`` or
        ``planar`` joint, or a ``<mimic>`` joint that is not locked, is refused
        (Pinocchio would otherwise read a mimic joint as an independent one).

        Args:
            path: Path of the ``.urdf`` file.
            frame: Task frame (a link or fixed-joint name of the URDF).
            axes: Task axes, e.g. ``"xz"``.
            name: Label for reports (defaults to the URDF's robot name).
            lock: Names of joints to lock (removed from the model with
                ``pin.buildReducedModel``), e.g. a gripper's fingers.
            q_lock: Positions of locked joints (name -> value [rad or m]);
                the others are locked at their neutral position.
            package_dirs: Folders in which ``package://`` mesh paths are looked
                up (kept as :attr:`package_dirs` for viewers; kinematics and
                dynamics do not need meshes).

        Raises:
            ModelError: If the file does not exist, Pinocchio cannot parse it,
                it has a floating, planar or unlocked mimic joint, or ``lock``
                names a joint it does not have.
            FrameNotFound: If ``frame`` is not in the URDF.
        """
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file {str(path)!r} does not exist; give the path of a .urdf file")
        from .._inputs import check_size

        check_size(path, "URDF file", "urdf")
        check_urdf_joints(path, lock)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:  # Pinocchio raises RuntimeError on parse errors
            raise ModelError(f"Pinocchio could not read URDF {str(path)!r}: {exc}") from exc
        if lock:
            model = reduced_model(model, lock, q_lock)
        robot = cls(model, frame, axes, name=name)
        robot.urdf_path = path
        robot.locked_joints = tuple(lock)
        robot.package_dirs = tuple(str(d) for d in package_dirs)
        return robot

    def locked(self, joints: Sequence[str], q_lock: dict | None = None) -> RobotModel:
        """A new model with ``joints`` locked (``pin.buildReducedModel``).

        Args:
            joints: Names of the joints to lock.
            q_lock: Positions of the locked joints (name -> value); the others
                are locked at their neutral position.

        Raises:
            ModelError: If a name is not a joint of the model, or every joint is locked.
        """
        new = _copy.copy(self)
        new.model = reduced_model(self.model, joints, q_lock)
        check_task_size(new.model.nv, new.axes_names)
        new.data = new.model.createData()
        new._zero_v = np.zeros(new.model.nv)
        new.locked_joints = tuple(getattr(self, "locked_joints", ())) + tuple(joints)
        return new

    def copy(self) -> RobotModel:
        """An independent copy: its own ``pin.Model`` and its own ``pin.Data``."""
        return self._copy()

    def _copy(self, edit=None) -> RobotModel:
        """:meth:`copy`, with ``edit(model)`` applied to the copy's ``pin.Model``; the copy's ``pin.Data`` is made
        from it when first asked for (:attr:`data`: an estimate that only the engine simulates needs none)."""
        new = _copy.copy(self)
        new.model = self.model.copy()
        if edit is not None:
            edit(new.model)
        new._data = None
        new._zero_v = np.zeros(self.model.nv)
        return new

    @property
    def data(self) -> pin.Data:
        """The ``pin.Data`` of :attr:`model` that this robot's kinematics and dynamics use (made on first use)."""
        data = self._data
        if data is None:
            data = self._data = self.model.createData()
        return data

    @data.setter
    def data(self, value: pin.Data) -> None:
        self._data = value

    # -- sizes and names ----------------------------------------------------------

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom ``n``)."""
        return self.model.nv

    @property
    def m(self) -> int:
        """Number of task coordinates."""
        return len(self.axes)

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [f.name for f in self.model.frames]

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in configuration order."""
        return list(self.model.names)[1:]

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in the world frame [m/s²]."""
        return np.array(self.model.gravity.linear)

    def neutral(self) -> np.ndarray:
        """The model's neutral configuration."""
        return pin.neutral(self.model)

    # -- kinematics ---------------------------------------------------------------

    def position(self, q: np.ndarray) -> np.ndarray:
        """Task position ``X = f(q)`` [m], shape ``(m,)``."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation[self._rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian ``J(q) = ∂f/∂q``, shape ``(m, n)``."""
        return pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)[self._rows]

    def rotation(self, q: np.ndarray) -> np.ndarray:
        """The task frame's rotation ``R(q)`` (world ← frame), shape ``(3, 3)``."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).rotation.copy()

    def angular_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J_ω(q)``: the ``LOCAL_WORLD_ALIGNED`` angular rows (``ω = J_ω q̇`` in the world frame), shape ``(3, n)``."""
        return pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)[3:].copy()

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> Kinematics:
        """Task position, Jacobian, velocity and drift ``J̇q̇`` at ``(q, q̇)``.

        ``J̇q̇`` is the frame's classical linear acceleration at ``q̈ = 0``.
        """
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rows
        pin.forwardKinematics(model, data, q, v, self._zero_v)
        pin.computeJointJacobians(model, data)
        X = pin.updateFramePlacement(model, data, fid).translation[rows]
        J = pin.getFrameJacobian(model, data, fid, _LWA)[rows]
        Jdot_qdot = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear[rows]
        return Kinematics(X, J, J @ v, Jdot_qdot)

    # -- dynamics (for the simulator and model-based baselines) -------------------

    def dynamics_terms(self, q: np.ndarray, v: np.ndarray) -> Kinematics:
        """Task kinematics at ``(q, q̇)`` after ``pin.computeAllTerms``.

        Also leaves ``H``, ``C q̇ + g`` and the joint Jacobians of this model's
        ``pin.Data`` at ``(q, q̇)``, so that :meth:`constrained_acceleration`
        can follow without recomputing them (the simulator's hot path).
        """
        X, J, Jdot_qdot = self.dynamics_task_terms(q, v)
        return Kinematics(X, J, J @ v, Jdot_qdot)

    def dynamics_task_terms(self, q: np.ndarray, v: np.ndarray):
        """``(X, J, J̇q̇)`` as :meth:`dynamics_terms`, without ``Ẋ`` (for batched callers)."""
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rows
        pin.computeAllTerms(model, data, q, v)  # data.a is the acceleration at q̈ = 0
        return (
            pin.updateFramePlacement(model, data, fid).translation[rows],
            pin.getFrameJacobian(model, data, fid, _LWA)[rows],
            pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear[rows],
        )

    def constrained_acceleration(self, tau: np.ndarray, Jphi: np.ndarray, gamma: np.ndarray):
        """Solve ``H q̈ = τ − (C q̇ + g) + J_φᵀ λ`` with ``J_φ q̈ = −γ``.

        Must follow :meth:`dynamics_terms` at the same state.  This is the one
        call of ``pin.forwardDynamics(model, data, τ, J, γ)`` in the Python
        package; the compiled engine (:mod:`sliding_force._core`) makes the same
        solve in C++.

        Returns:
            ``(q̈, λ)``: joint accelerations, shape ``(n,)``, and the contact
            force along the unit normal [N], shape ``(r,)`` (``λ > 0`` pushes
            the arm out of the surface).
        """
        a = pin.forwardDynamics(self.model, self.data, tau, Jphi, gamma)
        return a, self.data.lambda_c.copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia ``H(q)``, shape ``(n, n)``, symmetric."""
        H = pin.crba(self.model, self.data, q)
        return np.triu(H) + np.triu(H, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``C(q, q̇) q̇ + g(q)`` [N·m], shape ``(n,)``."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque ``g(q)`` [N·m], shape ``(n,)``."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis and centripetal torque ``C(q, q̇) q̇`` [N·m], shape ``(n,)``."""
        return self.nonlinear_effects(q, v) - self.gravity(q)

    # -- configuration space ------------------------------------------------------

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q ⊕ dq`` on the configuration manifold (``pin.integrate``)."""
        return pin.integrate(self.model, q, dq)

    def inverse_kinematics(
        self,
        X_target: np.ndarray,
        q_guess: np.ndarray | None = None,
        *,
        tol: float = 1e-12,
        max_iter: int = 200,
        damping: float = 1e-6,
    ) -> np.ndarray:
        """A configuration whose task position is ``X_target`` (damped Newton).

        Iterates ``q ← q ⊕ Jᵀ(J Jᵀ + d² I)⁻¹ (X_target − f(q))`` from ``q_guess``.
        It finds the solution nearest the guess (elbow up or down follows it).

        Args:
            X_target: Task position to reach, shape ``(m,)`` [m].
            q_guess: Starting configuration (default: neutral).
            tol: Task-space distance accepted as reached [m].
            max_iter: Newton iterations before giving up.
            damping: Damping ``d`` of the pseudo-inverse [m].

        Raises:
            UnreachableTarget: If the iteration ends farther than ``tol`` from the
                target; the message gives the distance reached.
        """
        X_target = np.asarray(X_target, dtype=float)
        if X_target.shape != (self.m,):
            raise ValueError(f"X_target has shape {X_target.shape}; the task has {self.m} axes ({self.axes_names})")
        q = self.neutral() if q_guess is None else np.array(q_guess, dtype=float)
        err = np.inf
        for _ in range(max_iter):
            e = X_target - self.position(q)
            err = float(np.linalg.norm(e))
            if err <= tol:
                return q
            J = self.jacobian(q)
            dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(self.m), e)
            # Limit the step so that Newton stays in the basin of the guess.
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = self.integrate(q, dq)
        raise UnreachableTarget(
            f"the task frame {self.frame!r} cannot reach X = {X_target.tolist()} from the given guess: "
            f"the closest it got is {err:.3g} m away after {max_iter} iterations. "
            "Move the target into the workspace or give a better q_guess.",
            residual=err,
        )

    def smallest_singular_value(self, q: np.ndarray) -> float:
        """Smallest singular value of ``J(q)``: distance to a singularity."""
        return float(np.linalg.svd(self.jacobian(q), compute_uv=False)[-1])

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, frame={self.frame!r}, axes={self.axes_names!r}, n={self.nv})"


def _frame_id(model: pin.Model, frame: str) -> int:
    """Id of ``frame``; when a joint and a link share the name, the link (BODY) frame."""
    ids = [i for i, f in enumerate(model.frames) if f.name == frame]
    if len(ids) > 1:
        bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
        return bodies[0] if bodies else ids[0]
    return ids[0]


def _row_selector(axes: tuple[int, ...]):
    if len(axes) == 1:
        return slice(axes[0], axes[0] + 1)
    step = axes[1] - axes[0]
    if step > 0 and all(b - a == step for a, b in zip(axes, axes[1:])):
        return slice(axes[0], axes[-1] + 1, step)
    return np.array(axes)
