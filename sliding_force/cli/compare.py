"""``sliding-force compare``: the paper's law against the baselines.

Writes ``comparison.csv``, ``comparison.md`` and ``overlay_<case>.png``; the
experiment itself is :func:`sliding_force.experiments.compare.run_comparison`.
"""

from __future__ import annotations

import functools
import shlex
import sys
from pathlib import Path

from .common import positive

__all__ = ["register", "run"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "compare": "every controller on the paper's task, in every case (table + overlays)",
}


def _names(text: str) -> list[str]:
    return [t for t in (s.strip() for s in text.split(",")) if t]


def register(sub) -> None:
    """Add ``sliding-force compare`` to the sub-command parsers."""
    from ..experiments.compare import CASES, CONTROLLERS

    p = sub.add_parser(
        "compare", help=SUMMARY["compare"],
        description="Run the paper's law and the baselines on the paper's wall task with J-hat error 0 %, "
                    "+-25 % and a 1 kg payload unknown to the controllers, continuous and sampled at 1 ms. "
                    "Writes comparison.csv, comparison.md and one overlay figure per case.")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--duration", type=positive, default=5.0, help="simulated seconds per run (default 5)")
    p.add_argument("--dt", type=positive, default=None,
                   help="integration step in seconds (default: the recipe's rule, 1e-4 here)")
    p.add_argument("--controllers", type=_names, default=None,
                   help="comma-separated subset of: " + ", ".join(CONTROLLERS)
                        + "; or any registered controller (sliding-force run --help lists them)")
    p.add_argument("--cases", type=_names, default=None,
                   help="comma-separated subset of: " + ", ".join(c.name for c in CASES))
    p.add_argument("--workers", type=int, default=None,
                   help="processes running the runs (default: one per core; 1 runs them in this process)")
    p.add_argument("--no-figures", action="store_true", help="skip the overlay figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no line per run")
    p.set_defaults(func=run)


def _command(args) -> str:
    """The command line that reproduces ``args`` (recorded in ``comparison.md``)."""
    parts = ["sliding-force", "compare", "--out", str(args.out), "--duration", f"{args.duration:g}"]
    if args.dt is not None:
        parts += ["--dt", f"{args.dt:g}"]
    if args.controllers:
        parts += ["--controllers", ",".join(args.controllers)]
    if args.cases:
        parts += ["--cases", ",".join(args.cases)]
    if args.no_figures:
        parts.append("--no-figures")
    return " ".join(shlex.quote(p) for p in parts)


def run(args) -> int:
    from ..experiments.compare import run_comparison
    from ..io import check_writable_dir

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1; got {args.workers}")
    check_writable_dir(args.out)  # before the runs, not after them
    command = _command(args)
    try:
        rows = run_comparison(args.out, duration=args.duration, controllers=args.controllers, cases=args.cases,
                              dt=args.dt, figures=not args.no_figures, command=command,
                              progress=None if args.quiet else functools.partial(print, flush=True),
                              workers=args.workers, bar=not args.quiet)
    except KeyboardInterrupt:
        from ..experiments.compare import read_csv

        table = args.out / "comparison.csv"
        done = len(read_csv(table)) if table.is_file() else 0
        print(f"interrupted: {done} runs are in {table}; the same command resumes", file=sys.stderr, flush=True)
        raise
    if not args.quiet:
        print(f"wrote {args.out}/comparison.csv, comparison.md ({len(rows)} runs)")
    return 0
