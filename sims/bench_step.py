"""Benchmark of the per-step path: µs per controller call and per plant step.

Every sweep pays for these many thousand times.  Prints medians over repeats
(the machine may be shared; compare ratios measured in one run).

    python sims/bench_step.py
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

import sliding_force as sf
from sliding_force.controllers import Measurement
from sliding_force.model.uncertainty import scaled_link_lengths


def median_us(fn, number: int, repeat: int) -> float:
    times = timeit.repeat(fn, number=number, repeat=repeat)
    return statistics.median(times) / number * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--number", type=int, default=2000, help="calls per repeat")
    parser.add_argument("--repeat", type=int, default=7, help="repeats (the median is printed)")
    args = parser.parse_args()

    scn = sf.paper_wall()
    rows = []
    for switching in ("sign", "tanh"):
        for reading in ("task", "joint"):
            ctrl = sf.CartesianSlidingPD(scaled_link_lengths(scn.robot, 1.25), scn.surface, scn.reference,
                                         switching=switching, reading=reading)
            kin = scn.robot.kinematics(scn.q0, np.array([0.1, -0.2]))
            y = Measurement(0.3, scn.q0, np.array([0.1, -0.2]), kin.X, kin.Xdot, np.array([20.0]))
            z = ctrl.reset(0.0, y) + 1e-3
            t_torque = median_us(lambda: ctrl.torque(0.3, z, y), args.number, args.repeat)
            t_deriv = median_us(lambda: ctrl.state_derivative(0.3, z, y), args.number, args.repeat)
            rows.append((f"controller torque() [{switching}, {reading}]", t_torque))
            rows.append((f"controller state_derivative() [{switching}, {reading}]", t_deriv))

    ctrl = sf.CartesianSlidingPD(scaled_link_lengths(scn.robot, 1.25), scn.surface, scn.reference)
    for control in ("continuous", "sampled"):
        sim = sf.Simulator(scn.robot, scn.surface, ctrl, scn.reference, control=control, dt=1e-4, period=1e-4)
        q, v = sim.consistent_state(scn.q0, scn.v0)
        z = ctrl.reset(0.0, Measurement(0.0, q, v, *scn.robot.kinematics(q, v)[::2], np.array([20.0])))
        tau_hold = None if control == "continuous" else np.array([30.0, 5.0])
        force = np.array([20.0])
        t_eval = median_us(lambda: sim._evaluate(0.1, q, v, z, tau_hold, force), args.number, args.repeat)
        first = sim._evaluate(0.1, q, v, z, tau_hold, force)
        t_rk4 = median_us(lambda: sim._rk4(0.1, q, v, z, tau_hold, first), args.number // 4, args.repeat)
        rows.append((f"plant evaluation (dynamics{' + controller' if tau_hold is None else ''}) [{control}]", t_eval))
        rows.append((f"RK4 step, 3 more evaluations [{control}]", t_rk4))

    kin_q, kin_v = scn.q0, np.array([0.1, -0.2])
    rows.append(("robot.kinematics(q, v)", median_us(lambda: scn.robot.kinematics(kin_q, kin_v), args.number, args.repeat)))
    rows.append(("robot.dynamics_terms(q, v)",
                 median_us(lambda: scn.robot.dynamics_terms(kin_q, kin_v), args.number, args.repeat)))

    width = max(len(r[0]) for r in rows)
    print(f"{'what':<{width}}  median µs per call")
    for name, us in rows:
        print(f"{name:<{width}}  {us:8.2f}")


if __name__ == "__main__":
    main()
