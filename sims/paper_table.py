"""The measured table of the paper reproduction (the README's table).

Runs the paper scenario for each case (Jacobian error, reading of eq. 15,
switching, control mode) and prints one Markdown row per case:
tangential RMS and force RMS over [1 s, T], time to 1 mm, torque TV per second,
max |φ|, min λ, wall time per simulated second, and the verdict.

    python sims/paper_table.py                   # the full table, T = 5 s
    python sims/paper_table.py --duration 20 --cases default   # the wind-up check
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor

import sliding_force as sf
from sliding_force import metrics
from sliding_force.recipe import paper_controller

CONTROLS = {"continuous": ("continuous", 1e-3), "sampled 1 ms": ("sampled", 1e-3), "sampled 0.1 ms": ("sampled", 1e-4)}


def verdict(m: dict) -> str:
    if m["status"] != "ok":
        return "diverged: " + m["status"]
    if m["force_rms_N"] > 1.0 or m["tangential_rms_m"] > 1e-4:
        return "chatters"
    return "converges"


def run_case(case):
    u, reading, switching, control, duration = case
    mode, period = CONTROLS[control]
    scn = sf.paper_wall()
    ctrl = paper_controller(scn, uncertainty=u, switching=switching, reading=reading)
    res = sf.simulate(scn, ctrl, duration=duration, control=mode, period=period, dt=1e-4, on_failure="return")
    return case, metrics.summary(res)


def fmt(x, spec=".3g"):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--cases", choices=("all", "default"), default="all",
                        help="all: every combination; default: the default reading, continuous only")
    parser.add_argument("--jobs", type=int, default=os.cpu_count())
    args = parser.parse_args()
    if args.cases == "all":
        cases = list(itertools.product((0.25, -0.25), ("task", "joint"), ("sign", "tanh"), CONTROLS, [args.duration]))
    else:
        cases = list(itertools.product((0.25, -0.25), ("joint",), ("sign", "tanh"), ("continuous",), [args.duration]))
    print(f"paper scenario, T = {args.duration:g} s, dt = 0.1 ms (RK4); metrics over [1 s, T]\n")
    print("| Ĵ links | reading | switching | control | tangential RMS [m] | force RMS [N] | time to 1 mm [s] "
          "| torque TV [N·m/s] | max abs φ [m] | min λ [N] | wall s per sim s | verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    with ProcessPoolExecutor(args.jobs) as pool:
        for (u, reading, switching, control, _), m in pool.map(run_case, cases):
            print(f"| x{1 + u:g} | {reading} | {'smooth' if switching == 'tanh' else switching} | {control} "
                  f"| {fmt(m['tangential_rms_m'])} | {fmt(m['force_rms_N'])} | {fmt(m['time_to_1mm_s'])} "
                  f"| {fmt(m['torque_tv_per_s'], '.4g')} | {fmt(m['max_abs_phi_m'], '.2g')} | {fmt(m['min_lambda_N'], '.4g')} "
                  f"| {fmt(m['wall_time_per_sim_s'], '.3g')} | {verdict(m)} |", flush=True)


if __name__ == "__main__":
    main()
