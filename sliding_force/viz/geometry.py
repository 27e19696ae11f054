"""Geometry for the viewer: the arm's visual model, meshcat shapes of Pinocchio geometries, placements, colours."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..model.robot import RobotModel

__all__: list[str] = []

# three.js cylinders are along y; URDF/coal cylinders are along z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _visual_model(robot: RobotModel, package_dirs=()):
    """Pinocchio's visual GeometryModel of the robot's URDF, or ``None`` (no URDF or no visuals).

    ``package://NAME/...`` mesh paths are looked up in ``package_dirs``, then in
    the URDF's folder and its five parents (``share/PKG/robots/NAME/urdf/x.urdf``
    finds ``package://PKG/robots/NAME/meshes/...``).  When the meshes cannot be
    found, a warning says so and the arm is drawn as sticks.
    """
    path = getattr(robot, "urdf_path", None)
    if path is None:
        return None
    folder = Path(path).resolve().parent
    dirs = [str(d) for d in package_dirs] + [str(d) for d in [folder, *folder.parents][:6]]
    try:
        gm = pin.buildGeomFromUrdf(robot.model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        warnings.warn(f"could not load the visuals of {str(path)!r} ({exc}); drawing the arm as sticks. "
                      "Pass package_dirs=[folder holding the mesh package] to Viewer", stacklevel=3)
        return None
    return gm if gm.ngeoms > 0 else None


def _meshcat_geometry(obj, g):
    """(meshcat geometry, local 4×4 transform) of a Pinocchio GeometryObject, or ``(None, None)``."""
    shape = obj.geometry
    kind = type(shape).__name__
    scale = np.diag([*np.asarray(obj.meshScale, float), 1.0])
    mesh_path = str(getattr(obj, "meshPath", ""))
    suffix = Path(mesh_path).suffix.lower()
    if suffix in (".stl", ".dae", ".obj") and Path(mesh_path).is_file():
        reader = {".stl": g.StlMeshGeometry, ".dae": g.DaeMeshGeometry, ".obj": g.ObjMeshGeometry}[suffix]
        return reader.from_file(mesh_path), scale
    if kind == "Cylinder":
        return g.Cylinder(2 * shape.halfLength, float(shape.radius)), _Y_TO_Z
    if kind == "Capsule":
        return g.Cylinder(2 * shape.halfLength + 2 * shape.radius, float(shape.radius)), _Y_TO_Z
    if kind == "Box":
        return g.Box(list(2 * np.asarray(shape.halfSide, float))), np.eye(4)
    if kind == "Sphere":
        return g.Sphere(float(shape.radius)), np.eye(4)
    return None, None


def _stick_pose(a, b):
    """Placement and scale of a unit cylinder (along y) drawn from ``a`` to ``b``."""
    d = b - a
    L = float(np.linalg.norm(d))
    M = _frame_y_along(0.5 * (a + b), d / L if L > 0 else np.array([0, 1.0, 0]))
    return M @ np.diag([1.0, max(L, 1e-6), 1.0, 1.0])


def _frame_y_along(origin, direction):
    """4×4 rigid transform at ``origin`` whose y axis is the unit ``direction``."""
    y = np.asarray(direction, float)
    helper = np.array([0, 0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0, 0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = x, y, z, origin
    return M


def _translation(p):
    M = np.eye(4)
    M[:3, 3] = p
    return M


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255], dtype=np.float32) / 255.0


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)

