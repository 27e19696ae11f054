"""Whole scenarios: the true robot, the surface, the reference, the start.

The paper's wall task (``docs/theory.md``, "Conventions") is built by
:func:`paper_wall`; every choice the paper leaves open is a field of
:class:`PaperSetup`, in this one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.robot import RobotModel
from .reference import Desired, Reference, SinusoidalForce, SinusoidalPath
from .surfaces import Plane, Surface

__all__ = [
    "Desired",
    "Reference",
    "SinusoidalPath",
    "SinusoidalForce",
    "Scenario",
    "PaperSetup",
    "PAPER",
    "paper_wall",
    "paper_robot",
    "urdf_path",
    "shipped_file",
]


def shipped_file(name: str, suffix: str, what: str) -> Path:
    """Path of a file shipped in the package's ``urdf/`` folder (``name`` + ``suffix``).

    Raises:
        FileNotFoundError: If none is shipped under that name (the message lists those that are).
    """
    from importlib import resources

    folder = resources.files("sliding_force.urdf")
    path = folder / f"{name}{suffix}"
    if not path.is_file():
        shipped = sorted(p.name[: -len(suffix)] for p in folder.iterdir() if p.name.endswith(suffix))
        raise FileNotFoundError(f"no {what} named {name!r} is shipped; shipped {what}s: {', '.join(shipped)}")
    return Path(str(path))


def urdf_path(name: str) -> Path:
    """Path of a URDF shipped with the package (``"paper_2dof"`` → ``.../urdf/paper_2dof.urdf``).

    Raises:
        FileNotFoundError: If no such URDF is shipped; the message lists those that are.
    """
    return shipped_file(name, ".urdf", "URDF")


@dataclass(frozen=True)
class Scenario:
    """A whole constrained task: the true robot, the surface, the reference, the start.

    Attributes:
        name: Short label.
        robot: The true robot (the simulator's plant).
        surface: The rigid surface.
        reference: Desired path and force.
        q0: Initial configuration, on the surface.
        v0: Initial joint velocity.
        duration: Default simulated time [s].
        description: One line for reports.
    """

    name: str
    robot: RobotModel
    surface: Surface
    reference: Reference
    q0: np.ndarray
    v0: np.ndarray
    duration: float
    description: str = ""
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PaperSetup:
    """The paper's wall task, with every choice the paper leaves open (``docs/theory.md``, "Conventions").

    Lengths in [m], times in [s], forces in [N].  The paper gives the arm, the
    force profile, the 10 mm initial error and the gains; this project fixes:
    vertical plane ``x–z`` with gravity ``−z``, the wall ``x = 0.45``, the path
    ``z_d(t) = 0.10 sin(2t)``, the initial error along the wall, ``B₀ = 0``,
    ``T = 5 s``, and an elbow-up start (``q₂ < 0``).
    """

    wall_x: float = 0.45
    path_amplitude: float = 0.10
    path_omega: float = 2.0
    force_mean: float = 20.0
    force_amplitude: float = 7.5
    force_omega: float = 4.83
    initial_error: float = 0.010
    duration: float = 5.0
    elbow_guess: tuple = (0.7, -1.9)
    urdf: str = "paper_2dof"
    frame: str = "tip"
    axes: str = "xz"


PAPER = PaperSetup()


def paper_robot(setup: PaperSetup = PAPER) -> RobotModel:
    """The paper's 2-DOF arm, task frame ``tip``, task axes ``x, z``."""
    return RobotModel.from_urdf(urdf_path(setup.urdf), setup.frame, setup.axes, name="paper_2dof")


def paper_wall(setup: PaperSetup = PAPER, *, initial_error: float | None = None, duration: float | None = None) -> Scenario:
    """The paper's task: slide up and down the wall ``x = 0.45 m`` pressing ``20 + 7.5 sin(4.83 t)`` N.

    Args:
        setup: The fixed choices (see :class:`PaperSetup`).
        initial_error: Override of the initial error along the wall [m].
        duration: Override of the simulated time [s].
    """
    robot = paper_robot(setup)
    surface = Plane(point=[setup.wall_x, 0.0], normal=[-1.0, 0.0])  # free space is x < wall
    path = SinusoidalPath(
        center=np.array([setup.wall_x, 0.0]), direction=np.array([0.0, 1.0]),
        amplitude=setup.path_amplitude, omega=setup.path_omega,
    )
    force = SinusoidalForce(setup.force_mean, setup.force_amplitude, setup.force_omega)
    reference = Reference(path, force)
    err = setup.initial_error if initial_error is None else initial_error
    X0 = path(0.0)[0] + np.array([0.0, err])
    q0 = robot.inverse_kinematics(X0, np.array(setup.elbow_guess))
    return Scenario(
        name="paper_wall",
        robot=robot,
        surface=surface,
        reference=reference,
        q0=q0,
        v0=np.zeros(robot.nv),
        duration=setup.duration if duration is None else duration,
        description="Paper (IFAC 2005) 2-DOF arm on the wall x = 0.45 m",
    )
