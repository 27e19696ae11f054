"""Experiments made of many runs: sweeps (grids, Monte Carlo), their reports, the baseline comparison.

Import the modules themselves (``sliding_force.experiments.sweep``, ``.report``, ``.compare``).
"""

__all__: list[str] = []
