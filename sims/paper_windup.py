"""Wind-up check (docs/theory.md, "Tangent projection"): a 20 s run must end with errors no larger than at 5 s.

Prints, for the default reading and both switchings at ±25 % Jacobian error,
the tangential and force RMS errors over [1, 5] s and over [16, 20] s (4 s
windows, so that both span several periods of the path and of the force), the
peak tangential error in each, and the size of the controller's integrals
``‖z‖`` at 5 s and 20 s (a wind-up shows as a growing ``‖z‖``).

    python sims/paper_windup.py [--duration 20] [--no-tangent-projection]
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import sliding_force as sf
from sliding_force import metrics
from sliding_force.recipe import paper_controller


def window_rms(res, t_a, t_b):
    m = (res.t >= t_a) & (res.t <= t_b)
    if not m.any():  # the run stopped before the window
        return math.nan, math.nan, math.nan
    etan = metrics.tangential_error_norm(res)[m]
    df = (res.lam - res.lam_d)[m]
    return float(np.sqrt(np.mean(etan**2))), float(np.max(etan)), float(np.sqrt(np.mean(df**2)))


def run(case):
    u, switching, duration, projection = case
    scn = sf.paper_wall()
    ctrl = paper_controller(scn, uncertainty=u, switching=switching, tangent_projection=projection)
    res = sf.simulate(scn, ctrl, duration=duration, dt=1e-4, on_failure="return")
    i5 = int(np.searchsorted(res.t, 5.0))
    return case, res.status, window_rms(res, 1, 5), window_rms(res, duration - 4, duration), \
        float(np.linalg.norm(res.z[min(i5, len(res.t) - 1)])), float(np.linalg.norm(res.z[-1])), float(res.t[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--no-tangent-projection", action="store_true")
    parser.add_argument("--jobs", type=int, default=os.cpu_count())
    args = parser.parse_args()
    cases = list(itertools.product((0.25, -0.25), ("sign", "tanh"), [args.duration], [not args.no_tangent_projection]))
    T = args.duration
    w = f"[{T - 4:g},{T:g}] s"
    print(f"| Ĵ links | switching | status | tangential RMS [1,5] s | tangential RMS {w} | tangential peak [1,5] s "
          f"| tangential peak {w} | force RMS [1,5] s | force RMS {w} | ‖z‖ at 5 s | ‖z‖ at end |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with ProcessPoolExecutor(args.jobs) as pool:
        for (u, sw, _, _), status, (e5, p5, f5), (e20, p20, f20), z5, z20, t_end in pool.map(run, cases):
            print(f"| x{1 + u:g} | {'smooth' if sw == 'tanh' else sw} | {status} (t = {t_end:g} s) | {e5:.3g} | {e20:.3g} "
                  f"| {p5:.3g} | {p20:.3g} | {f5:.3g} | {f20:.3g} | {z5:.3g} | {z20:.3g} |", flush=True)


if __name__ == "__main__":
    main()
