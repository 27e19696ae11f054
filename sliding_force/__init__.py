"""sliding-force: Cartesian sliding PD force-position control of arms on rigid surfaces."""

from . import metrics
from .arms import load_arm
from .contact import contact_configuration, surface_scenario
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
from .paths import CirclePath, ProjectedPath
from .robot import Kinematics, RobotModel
from .scenario_file import load_scenario_file
from .scenarios import PAPER, Desired, PaperSetup, Reference, Scenario, SinusoidalForce, SinusoidalPath, paper_wall
from .simulator import SimulationResult, Simulator, simulate
from .surfaces import Cylinder, ImplicitSurface, Plane, Sphere, Surface

__version__ = "0.1.0"

__all__ = [
    "CartesianSlidingPD", "Controller", "Measurement",
    "FrameNotFound", "InconsistentInitialState", "ModelError", "SimulationDiverged", "SingularConfiguration",
    "SlidingForceError", "UnreachableTarget",
    "Kinematics", "RobotModel",
    "PAPER", "Desired", "PaperSetup", "Reference", "Scenario", "SinusoidalForce", "SinusoidalPath", "paper_wall",
    "SimulationResult", "Simulator", "simulate",
    "Plane", "Surface", "Sphere", "Cylinder", "ImplicitSurface",
    "load_arm", "contact_configuration", "surface_scenario", "CirclePath", "ProjectedPath", "load_scenario_file",
    "metrics",
]
