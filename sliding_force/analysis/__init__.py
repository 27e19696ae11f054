"""Analysis of runs: metrics, the force-loop gain, the null-space motion of redundant arms."""

from . import metrics
from .force_loop import force_loop_gain, max_stable_period
from .redundancy import null_space_motion, period_drift

__all__ = ["metrics", "force_loop_gain", "max_stable_period", "null_space_motion", "period_drift"]
