"""Simulation: constrained rigid-contact dynamics driven by a controller, and its record."""

from .result import SimulationResult
from .simulator import CONTROL_MODES, Simulator, simulate

__all__ = ["SimulationResult", "Simulator", "simulate", "CONTROL_MODES"]
