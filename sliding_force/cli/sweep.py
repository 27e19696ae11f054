"""``sliding-force sweep``, ``sweep-report`` and ``sweep-replay``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_yes_option, positive

__all__ = ["register"]

#: The sub-commands this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "sweep": "run a batch of runs from a TOML spec (local cores or a Dask cluster)",
    "sweep-report": "plots and worst cases of a finished sweep",
    "sweep-replay": "re-run one row of a sweep with figures",
}


def register(sub) -> None:
    p = sub.add_parser("sweep", help=SUMMARY["sweep"],
                       description="Run every pending run of SPEC into DIR/rows.csv; a restart skips finished runs. "
                                   "Every run starts from the recipe of the spec's scenario file ([base] scenario, "
                                   "default paper_wall) and changes only the recipe keys the spec names.")
    p.add_argument("spec", type=Path, help="sweep spec (TOML)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--save-runs", action="store_true",
                   help="also save every run (recipe.toml, trajectory.csv, ...) to DIR/runs/RUN_ID/")
    p.add_argument("--timeout", type=positive, default=10.0,
                   help="seconds to wait for the Dask scheduler (default 10)")
    add_yes_option(p)
    p.set_defaults(func=_sweep)

    r = sub.add_parser("sweep-report", help=SUMMARY["sweep-report"],
                       description="Box plots of the errors against uncertainty, a stability map, worst cases.")
    r.add_argument("dir", type=Path, help="a folder written by 'sliding-force sweep'")
    r.add_argument("--x", default=None, help="recipe key (or its rows.csv column) on the box plots' x axis, e.g. estimate.delta "
                                           "(default: the uncertainty level)")
    r.add_argument("--map", nargs=2, metavar=("X", "Y"), default=None,
                   help="stability map axes, recipe keys or columns (default: sim.period and the first other "
                        "varied parameter)")
    r.add_argument("--worst", type=int, default=5, help="how many worst cases to list")
    r.set_defaults(func=_report)

    x = sub.add_parser("sweep-replay", help=SUMMARY["sweep-replay"],
                       description="Re-run the run RUN_ID of the sweep in DIR from its recipe and write it as "
                                   "'sliding-force run' does (recipe.toml, trajectory.csv, metrics.json, figures).")
    x.add_argument("dir", type=Path)
    x.add_argument("run_id")
    x.add_argument("--out", type=Path, required=True)
    x.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    x.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    add_yes_option(x)
    x.set_defaults(func=_replay)


def _sweep(args: argparse.Namespace) -> int:
    import sys

    from ..experiments.sweep import OUTCOMES, load_spec, outcome, read_rows, run_sweep
    from ..sim.work import check

    spec = load_spec(args.spec)  # every value checked: a typo is refused here, before any run
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1; got {args.workers}")
    work = check(spec.work(), yes=args.yes)
    if not args.quiet:
        print(f"work: {work.describe()} (at most)", file=sys.stderr, flush=True)
    try:
        rows = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
                         save_runs=args.save_runs, timeout=args.timeout)
    except KeyboardInterrupt:
        done = len(read_rows(args.out))
        print(f"interrupted: {done}/{spec.count()} runs are in {args.out}/rows.csv; the same command resumes",
              file=sys.stderr, flush=True)
        raise
    from ..analysis.verdict import verdict

    counts = {k: 0 for k in OUTCOMES}
    lost = 0
    for row in rows:
        counts[outcome(row)] += 1
        lost += verdict(row) == "lost contact"
    total = spec.count()
    print(f"{len(rows)}/{total} runs in {args.out}/rows.csv: "
          + ", ".join(f"{n} {k}" + (f" ({lost} lost contact)" if k == "diverged" and lost else "")
                      for k, n in counts.items() if n or k != "error"))
    if counts["error"]:
        print(f"sliding-force: {counts['error']} runs raised an error (status 'error', the cause column says why); "
              "they are not counted as diverged", file=sys.stderr)
    return 0 if len(rows) == total and not counts["error"] else 1


def _report(args: argparse.Namespace) -> int:
    from ..experiments.report import write_report

    text = write_report(args.dir, x=args.x, stability_axes=args.map, n_worst=args.worst)
    print(text)
    return 0


def _replay(args: argparse.Namespace) -> int:
    from ..errors import CorruptFile, SimulationInterrupted, SlidingForceError
    from ..experiments.sweep import read_rows, recipe_for
    from ..io import prepare_run_dir, save_run
    from ..sim.work import check

    rows = {r["run_id"]: r for r in read_rows(args.dir)}
    if args.run_id not in rows:
        raise ValueError(f"no run {args.run_id!r} in {args.dir}/rows.csv; it has {len(rows)} runs")
    try:  # a row edited by hand (or a scenario file changed since): name the row, not only the value
        recipe = recipe_for(rows[args.run_id])
        built = recipe.build()
    except (ValueError, FileNotFoundError, SlidingForceError) as exc:
        raise CorruptFile(f"{args.dir}/rows.csv, run {args.run_id}: its parameters no longer make a run ({exc})",
                          args.dir / "rows.csv") from None
    check(recipe.work(built.scenario), yes=args.yes)
    prepare_run_dir(args.out, overwrite=args.overwrite)
    try:
        result = recipe.run(built=built, progress=True)
    except SimulationInterrupted as exc:
        if exc.result is not None:
            save_run(exc.result, args.out, extra={"sweep_run_id": args.run_id, "sweep_dir": str(args.dir)})
        raise
    summary = save_run(result, args.out, extra={"sweep_run_id": args.run_id, "sweep_dir": str(args.dir)})
    if not args.no_figures:
        from ..viz.plots import paper_figures

        paper_figures(result, args.out, title=f"sweep run {args.run_id}")
    from ..analysis.verdict import explain

    print(f"status {summary['status']}; {explain(summary)}; Ĵ {recipe.estimate.label()}; "
          f"tangential RMS {summary['tangential_rms_m']:.3g} m; "
          f"force RMS {summary['force_rms_N']:.3g} N; wrote {args.out}/")
    return 0 if result.ok else 1
