"""Where the compiled laws are compared with their numpy oracles (tests/test_core_law.py, test_baselines_compiled.py):
the arms, random measurements near each arm's start, and one estimate of each model."""

import numpy as np

from sliding_force.controllers.base import Measurement
from sliding_force.model.uncertainty import make_estimate
from sliding_force.recipe import load_scenario_file
from sliding_force.task.scenario_file import shipped_scenario


def arm_scenarios(paper) -> dict:
    """Scenario per arm: the paper arm (square, ``paper``), the 3-DOF planar arm, the UR5 on a table (redundant)
    and on a sphere."""
    out = {"paper": paper}
    for name in ("planar_incline", "ur5_table", "ur5_sphere"):
        out[name] = load_scenario_file(shipped_scenario(name)).scenario
    return out


def random_measurement(rng, sc, t) -> Measurement:
    """A measurement at ``t`` near ``sc``'s start: ``q0`` + 0.05 N(0, 1) rad, 0.5 N(0, 1) rad/s, 20 + N(0, 1) N."""
    robot = sc.robot
    q = sc.q0 + 0.05 * rng.standard_normal(robot.nq)
    v = 0.5 * rng.standard_normal(robot.nv)
    kin = robot.kinematics(q, v)
    force = np.array([20.0 + rng.standard_normal()])
    return Measurement(t, q, v, kin.X, kin.Xdot, force)


def estimates(robot) -> dict:
    """One estimate of ``robot`` per model: exact, links x1.25, per-link δ = 0.2, multiplicative δ = 0.2."""
    return {
        "exact": make_estimate(robot, "exact"),
        "scale": make_estimate(robot, "scale", scale=1.25),
        "per_link": make_estimate(robot, "per_link", delta=0.2, seed=3),
        "multiplicative": make_estimate(robot, "multiplicative", delta=0.2, seed=1),
    }
