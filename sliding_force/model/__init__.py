"""The robot: URDF to Pinocchio, arms by name, and the controller's estimate ``Ĵ``."""

from .arms import load_arm
from .robot import Kinematics, RobotModel
from .uncertainty import MODELS, make_estimate

__all__ = ["Kinematics", "RobotModel", "load_arm", "make_estimate", "MODELS"]
