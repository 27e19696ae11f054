"""Arms by name from ``example-robot-data``, and second models for ``Ĵ``.

The pip package ``example-robot-data`` ships data only (no importable Python
module in its cmeel build): URDFs and meshes under
``site-packages/cmeel.prefix/share/example-robot-data/robots/``.  This module
finds that folder from the installed distribution's file list, and loads an arm
by name with its task frame and the joints a position task does not use
(gripper fingers) locked.

Mesh paths in those URDFs read ``package://example-robot-data/robots/...``; the
package folder that resolves them is ``.../cmeel.prefix/share`` (returned by
:func:`example_robot_data_package_dirs`, stored on the loaded model as
``package_dirs`` for viewers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ModelError
from .robot import RobotModel

__all__ = [
    "ArmSpec",
    "ARMS",
    "example_robot_data_dir",
    "example_robot_data_package_dirs",
    "resolve_package_uri",
    "load_arm",
    "estimate_from_urdf",
    "estimate_from_edited_urdf",
]

_DIST = "example-robot-data"


@dataclass(frozen=True)
class ArmSpec:
    """An arm of ``example-robot-data``.

    Attributes:
        urdf: Path of the URDF under the ``robots`` folder.
        frame: Default task frame (the flange or tool centre point).
        lock: Joints locked by default (fingers: not used by a position task).
        description: One line for ``--help``.
    """

    urdf: str
    frame: str
    lock: tuple = ()
    description: str = ""


#: Named arms.  Names follow ``example_robot_data.load(name)``.
ARMS: dict[str, ArmSpec] = {
    "ur3": ArmSpec("ur_description/urdf/ur3_robot.urdf", "tool0", (), "Universal Robots UR3, 6 DOF"),
    "ur5": ArmSpec("ur_description/urdf/ur5_robot.urdf", "tool0", (), "Universal Robots UR5, 6 DOF"),
    "ur10": ArmSpec("ur_description/urdf/ur10_robot.urdf", "tool0", (), "Universal Robots UR10, 6 DOF"),
    "panda": ArmSpec(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
        "Franka Emika Panda, 7 DOF (fingers locked)",
    ),
    "kinova": ArmSpec(
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_end_effector",
        (),
        "Kinova Jaco j2s6s200, 6 DOF (three continuous joints)",
    ),
    "z1": ArmSpec(
        "z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",), "Unitree Z1, 6 DOF (gripper locked)"
    ),
    "xarm7": ArmSpec("xarm_description/urdf/xarm7.urdf", "link_eef", (), "UFactory xArm7, 7 DOF"),
}


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data``.

    Raises:
        ModelError: If the distribution is not installed or holds no ``robots`` folder.
    """
    from importlib import metadata

    try:
        dist = metadata.distribution(_DIST)
    except metadata.PackageNotFoundError as exc:
        raise ModelError(
            "example-robot-data is not installed; install it with "
            "pip install 'sliding-force[robots]' (or pip install example-robot-data), or pass --urdf PATH"
        ) from exc
    marker = f"share/{_DIST}/robots/"
    for f in dist.files or ():
        text = str(f).replace("\\", "/")
        i = text.find(marker)
        if i >= 0:
            return Path(str(dist.locate_file(text[: i + len(marker) - 1])))
    raise ModelError(f"the installed {_DIST} {dist.version} has no share/{_DIST}/robots folder; reinstall it")


def example_robot_data_package_dirs() -> list[Path]:
    """Folders that resolve ``package://example-robot-data/...`` (the ``share`` folder above it)."""
    return [example_robot_data_dir().parent.parent]


def resolve_package_uri(uri: str, package_dirs: Sequence[str | Path]) -> Path:
    """File of a ``package://NAME/rest`` URI: the first ``dir/NAME/rest`` that exists.

    Raises:
        FileNotFoundError: If no folder holds it (the message lists those tried).
    """
    if not uri.startswith("package://"):
        return Path(uri)
    rel = uri[len("package://") :]
    tried = [Path(d) / rel for d in package_dirs]
    for p in tried:
        if p.exists():
            return p
    raise FileNotFoundError(f"{uri!r} is in none of the package folders {[str(d) for d in package_dirs]}")


def load_arm(
    name: str,
    frame: str | None = None,
    axes: str = "xyz",
    *,
    lock: Sequence[str] | None = None,
    q_lock: dict | None = None,
) -> RobotModel:
    """An ``example-robot-data`` arm by name (``"ur5"``, ``"panda"``, ``"kinova"``, ...).

    Args:
        name: A key of :data:`ARMS`.
        frame: Task frame (default: the arm's flange or TCP, see :data:`ARMS`).
        axes: Task axes.
        lock: Joints to lock (default: the arm's fingers); extra joints can be
            locked to make a redundant arm square.
        q_lock: Positions of locked joints (name -> value).

    Raises:
        ModelError: For an unknown name (the message lists the known ones), or
            if ``example-robot-data`` is not installed.
    """
    key = name.lower()
    if key not in ARMS:
        raise ModelError(f"unknown arm {name!r}; known arms: {', '.join(ARMS)} (or give a URDF path)")
    spec = ARMS[key]
    path = example_robot_data_dir() / spec.urdf
    return RobotModel.from_urdf(
        path,
        frame or spec.frame,
        axes,
        name=key,
        lock=tuple(spec.lock if lock is None else lock),
        q_lock=q_lock,
        package_dirs=example_robot_data_package_dirs(),
    )


def estimate_from_urdf(robot: RobotModel, path: str | Path, *, name: str | None = None) -> RobotModel:
    """A second URDF as the controller's model behind ``Ĵ``.

    The second URDF is loaded with the same task frame, axes and locked joints
    as ``robot``; it must have the same free joints, in the same order.

    Raises:
        ModelError: If it cannot be loaded or its joints differ from ``robot``'s.
    """
    est = RobotModel.from_urdf(
        path, robot.frame, robot.axes_names, name=name or f"estimate {Path(path).name}", lock=robot.locked_joints
    )
    if est.joint_names != robot.joint_names or est.nq != robot.nq:
        raise ModelError(
            f"the estimate URDF {str(path)!r} has joints {est.joint_names}, the robot {robot.joint_names}; "
            "the model behind J-hat must have the same joints in the same order"
        )
    return est


def estimate_from_edited_urdf(robot: RobotModel, edit, *, name: str | None = None) -> RobotModel:
    """The model behind ``Ĵ`` from ``robot``'s URDF edited with ``yourdfpy``.

    ``edit(urdf)`` receives the ``yourdfpy.URDF`` of ``robot.urdf_path``
    (loaded without meshes) and changes it in place, e.g. a joint origin::

        def longer_forearm(urdf):
            j = urdf.joint_map["wrist_1_joint"]
            j.origin[:3, 3] *= 1.1

    The edited URDF is written to a temporary file and loaded by
    :func:`estimate_from_urdf`.

    Raises:
        ModelError: If ``robot`` was not loaded from a URDF, ``yourdfpy`` is not
            installed, or the edited model's joints differ.
    """
    import tempfile

    path = getattr(robot, "urdf_path", None)
    if path is None:
        raise ModelError("the robot was not loaded from a URDF file; load it with RobotModel.from_urdf or load_arm")
    try:
        import yourdfpy
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ModelError("yourdfpy is not installed; pip install 'sliding-force[robots]'") from exc
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    edit(urdf)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / Path(path).name
        urdf.write_xml_file(str(out))
        return estimate_from_urdf(robot, out, name=name or f"{robot.name} (edited)")
