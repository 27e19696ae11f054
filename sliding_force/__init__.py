"""sliding-force: Cartesian sliding PD force-position control of arms on rigid surfaces."""

from .controllers import CartesianSlidingPD, Controller, Measurement
from .errors import (
    FrameNotFound,
    InconsistentInitialState,
    ModelError,
    SimulationDiverged,
    SingularConfiguration,
    SlidingForceError,
    UnreachableTarget,
)
from .robot import Kinematics, RobotModel
from .scenarios import PAPER, Desired, PaperSetup, Reference, Scenario, SinusoidalForce, SinusoidalPath, paper_wall
from .simulator import SimulationResult, Simulator, simulate
from .surfaces import Plane, Surface

__version__ = "0.1.0"

__all__ = [
    "CartesianSlidingPD", "Controller", "Measurement",
    "FrameNotFound", "InconsistentInitialState", "ModelError", "SimulationDiverged", "SingularConfiguration",
    "SlidingForceError", "UnreachableTarget",
    "Kinematics", "RobotModel",
    "PAPER", "Desired", "PaperSetup", "Reference", "Scenario", "SinusoidalForce", "SinusoidalPath", "paper_wall",
    "SimulationResult", "Simulator", "simulate",
    "Plane", "Surface",
]
