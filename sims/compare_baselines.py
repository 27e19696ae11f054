"""The baseline comparison: the paper's law against the baselines, every case.

    python sims/compare_baselines.py --out results/compare --duration 5

is the same experiment as ``sliding-force compare`` (both call
:func:`sliding_force.experiments.compare.run_comparison`); this script adds the chattering
summary (torque TV per second, first-order sliding mode vs the paper's law)
printed at the end.  A full 5 s run of 8 controllers x 8 cases takes several
minutes per core; use ``--duration 1`` while developing.
"""

from __future__ import annotations

import argparse
import math
import sys

from sliding_force.experiments.compare import CASES, CONTROLLERS, run_comparison


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    p.add_argument("--controllers", default=None, help="comma-separated: " + ", ".join(CONTROLLERS))
    p.add_argument("--cases", default=None, help="comma-separated: " + ", ".join(c.name for c in CASES))
    args = p.parse_args(argv)

    def split(text):
        return text.split(",") if text else None

    command = "python sims/compare_baselines.py " + " ".join(argv if argv is not None else sys.argv[1:])
    rows = run_comparison(args.out, duration=args.duration, controllers=split(args.controllers),
                          cases=split(args.cases), command=command, progress=print)
    by = {(r.case, r.controller): r for r in rows}
    print("\nchattering (torque TV per second over the window):")
    for case in dict.fromkeys(r.case for r in rows):
        smc, pd = by.get((case, "first_order_smc")), by.get((case, "sliding_pd_joint"))
        if smc and pd:
            ratio = smc.torque_tv_per_s / pd.torque_tv_per_s if pd.torque_tv_per_s else math.nan
            print(f"  {case:18s} first_order_smc {smc.torque_tv_per_s:9.4g}  sliding_pd_joint "
                  f"{pd.torque_tv_per_s:9.4g}  ratio {ratio:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
