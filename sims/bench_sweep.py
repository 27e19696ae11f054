"""Sweep throughput: a plain serial loop against the process pool, and a full sweep.

The runs are the paper scenario, sampled at 1 ms (one RK4 plant step per sample),
5 s, per-link Jacobian error δ = 0.1 (every seed runs the full 5 s there), one seed per run.  Prints runs per
second of the serial loop and of the pool (same runs, same machine, one after
the other) and their ratio; with ``--sweep N`` also the wall time of an
N-run sweep through ``run_sweep`` (rows written to a temporary folder).

    python sims/bench_sweep.py                 # 2 x 20 runs
    python sims/bench_sweep.py --sweep 1000    # and the 1000-run sweep
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from sliding_force.sweep import SweepSpec, run_one, run_sweep


def spec(n: int, offset: int = 0) -> SweepSpec:
    return SweepSpec(
        name="bench",
        base={"uncertainty": "per_link", "delta": 0.1, "control": "sampled", "period": 1e-3, "duration": 5.0,
              "switching": "tanh", "gain_eps_p": 0.01, "gain_eps_f": 0.01},
        grid={"seed": list(range(offset, offset + n))},
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs for each of the serial and pool measurements")
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--sweep", type=int, default=0, help="also time a sweep of this many runs")
    args = parser.parse_args()

    runs = spec(args.runs).runs()
    t0 = time.perf_counter()
    for params in runs:
        row = run_one(params)
        if row["status"] != "ok":
            print(f"note: run seed={params['seed']} stopped early: {row['cause']}")
    serial = time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = run_sweep(spec(args.runs, offset=10_000), tmp, workers=args.workers, progress=False)
        pool = time.perf_counter() - t0
    if len(rows) != args.runs:
        raise SystemExit(f"the pool returned {len(rows)} rows for {args.runs} runs")

    print(f"machine: {os.cpu_count()} cores; {args.runs} runs of 5 s, sampled 1 ms")
    print(f"serial loop : {args.runs / serial:6.3f} runs/s  ({serial / args.runs:.3f} s per run)")
    print(f"pool ({args.workers} workers): {args.runs / pool:6.3f} runs/s  ({pool:.1f} s for {args.runs} runs)")
    print(f"pool / serial: {serial / pool:.2f}x")

    if args.sweep:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rows = run_sweep(spec(args.sweep, offset=20_000), tmp, workers=args.workers, progress=True)
            wall = time.perf_counter() - t0
        ok = sum(r["status"] == "ok" for r in rows)
        print(f"{args.sweep}-run sweep: {wall:.1f} s wall ({ok} finished ok)")


if __name__ == "__main__":
    main()
