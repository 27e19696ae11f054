"""Controllers: the paper's law and the baselines it is compared with."""

from .base import SWITCHING, Controller, Measurement, switching_function
from .sliding_pd import READINGS, CartesianSlidingPD

__all__ = ["Controller", "Measurement", "CartesianSlidingPD", "READINGS", "SWITCHING", "switching_function"]
