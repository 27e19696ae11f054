"""How the controller's Jacobian estimate ``Ĵ`` differs from the true ``J``.

An uncertainty model returns a new :class:`~sliding_force.robot.RobotModel` (its
own ``pin.Model`` and ``pin.Data``) whose Jacobian is the controller's ``Ĵ``.
The controller measures ``X`` and ``Ẋ`` (as from an external sensor); only the
map between joint and task velocities is uncertain.
"""

from __future__ import annotations

import numpy as np

from .robot import RobotModel

__all__ = ["exact", "scaled_link_lengths"]


def exact(robot: RobotModel) -> RobotModel:
    """The known-Jacobian case: an independent copy of the true model."""
    return robot.copy()


def scaled_link_lengths(robot: RobotModel, scale) -> RobotModel:
    """A copy of ``robot`` with every link length multiplied by ``scale``.

    "Link ``k``" is everything rigidly attached to joint ``k``: the placements of
    its child joints and of the frames it carries (the task frame among them).
    The placement of the first joint on the world is left alone (``J`` does not
    depend on it).  NOTES.md: "25 % error" is ``scale = 1.25`` (and ``0.75``).

    Args:
        robot: The true model.
        scale: One factor for all links, or one per joint (shape ``(njoints − 1,)``).

    Raises:
        ValueError: If ``scale`` has the wrong length or is not positive.
    """
    est = robot.copy()
    model = est.model
    n_links = model.njoints - 1
    s = np.broadcast_to(np.asarray(scale, dtype=float), (n_links,)) if np.ndim(scale) == 0 else np.asarray(scale, float)
    if s.shape != (n_links,):
        raise ValueError(f"scale has {s.size} entries; give one, or one per joint ({n_links})")
    if not np.all(s > 0):
        raise ValueError(f"link scales must be positive; got {s.tolist()}")
    for j in range(1, model.njoints):
        parent = model.parents[j]
        if parent > 0:
            placement = model.jointPlacements[j]
            placement.translation = placement.translation * s[parent - 1]
            model.jointPlacements[j] = placement
    for frame in model.frames:
        if frame.parentJoint > 0:
            placement = frame.placement
            placement.translation = placement.translation * s[frame.parentJoint - 1]
            frame.placement = placement
    est.data = model.createData()
    est.name = f"{robot.name} (links x {np.round(s, 4).tolist()})"
    return est
