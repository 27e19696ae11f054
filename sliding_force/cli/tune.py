"""``sliding-force tune``: robust gains for a scenario, a control period and a Jacobian-error level.

    sliding-force tune --scenario paper_wall --set controller.switching=tanh --delta 0.4 --period 0.001 --out out/tune
    sliding-force tune --join out/tune          # another worker on the same study (this or another machine)

The study lives in ``OUT/study.db`` (Optuna, SQLite); running the same
command again resumes it.  ``--storage URL`` puts it in any SQLAlchemy database
shared by several machines.  A scenario without a file: run it once with
``sliding-force run ... --out DIR`` and pass ``--scenario DIR`` (its ``recipe.toml``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import parse_assignment, positive

__all__ = ["register"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "tune": "search robust gains over Jacobian-error seeds (Optuna study), check them on held-out seeds",
}


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, e.g. 0,0.1,0.25; got {text!r}") from exc


def register(sub) -> None:
    """Add ``sliding-force tune``."""
    from ..experiments.tune import TuneSpec
    from ..experiments.tune_score import ScoreWeights

    d, w = TuneSpec(), ScoreWeights()
    p = sub.add_parser(
        "tune", help=SUMMARY["tune"],
        description="Search the sliding PD law's gains for the best robust score over training seeds of the "
                    "Jacobian error (every run converged and in contact first, then the worst tangential RMS, force "
                    "RMS and torque TV), then run held-out seeds before/after as sweeps. Writes gains.toml, "
                    "report.md, history.png, boxplots.png. Rerunning resumes the study in OUT/study.db.")
    p.add_argument("--out", type=Path, required=True, help="output folder (holds the study; rerun to resume)")
    p.add_argument("--scenario", default=None,
                   help=f"scenario file, shipped name, or a run folder / recipe.toml (default: {d.scenario})")
    p.add_argument("--set", type=parse_assignment, action="append", default=[], metavar="KEY=VALUE",
                   help="override of the base recipe (its gains are the 'before'), e.g. controller.switching=tanh, "
                        "controller.eps_p=0.01, scenario.force.mean=30 (repeatable)")
    p.add_argument("--period", type=positive, default=d.period,
                   help=f"[sim.period] control period T_s [s] (default {d.period:g})")
    p.add_argument("--dt", type=positive, default=None,
                   help="[sim.dt] plant integration step [s] (default: one RK4 step per period)")
    p.add_argument("--uncertainty", choices=("per_link", "multiplicative", "scale"), default=d.uncertainty,
                   help=f"[estimate.model] Jacobian-error model (default {d.uncertainty})")
    p.add_argument("--delta", type=float, default=d.delta,
                   help=f"[estimate.delta] error level of the training runs (default {d.delta:g})")
    p.add_argument("--levels", type=_floats, default=None,
                   help="levels of the held-out check (default: 0, the shipped sweep's levels below delta, delta)")
    p.add_argument("--train-seeds", type=int, default=d.train_seeds, help=f"training seeds (default {d.train_seeds})")
    p.add_argument("--test-seeds", type=int, default=d.test_seeds,
                   help=f"held-out seeds 0..N-1 per level (default {d.test_seeds})")
    p.add_argument("--train-duration", type=positive, default=d.train_duration,
                   help=f"simulated time of a training run [s] (default {d.train_duration:g})")
    p.add_argument("--test-duration", type=positive, default=d.test_duration,
                   help=f"simulated time of a held-out run [s] (default {d.test_duration:g})")
    p.add_argument("--metrics-from", type=float, default=d.metrics_from,
                   help=f"start of the training runs' metrics window [s] (default {d.metrics_from:g})")
    p.add_argument("--kd", choices=("inertia", "scalar"), default=d.kd,
                   help="search K_d per joint inertia (Kd_inertia_rate) or as a scalar (default inertia)")
    p.add_argument("--trials", type=int, default=None,
                   help=f"completed trials (default {d.n_trials}; with --join: the study's own)")
    p.add_argument("--startup-trials", type=int, default=d.startup_trials,
                   help=f"random trials before TPE (default {d.startup_trials})")
    p.add_argument("--seed", type=int, default=d.seed, help="sampler seed")
    p.add_argument("--name", default=None, help="study name (default: tune)")
    p.add_argument("--w-tangential", type=float, default=w.tangential, help=f"score weight (default {w.tangential:g})")
    p.add_argument("--w-force", type=float, default=w.force, help=f"score weight (default {w.force:g})")
    p.add_argument("--w-torque-tv", type=float, default=w.torque_tv, help=f"score weight (default {w.torque_tv:g})")
    p.add_argument("--force-limit", type=float, default=d.force_limit,
                   help=f"refuse trials whose predicted T_s*G exceeds this (default {d.force_limit:g}; inf: no check)")
    p.add_argument("--damping-limit", type=float, default=d.damping_limit,
                   help=f"refuse trials whose predicted T_s*rho(M_c K_d) exceeds this (default {d.damping_limit:g})")
    p.add_argument("--corners", type=int, default=d.corners,
                   help=f"also train on the 2^n corners of the per-link box when 2^n <= this (default {d.corners})")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--storage", default=None, help="SQLAlchemy URL of the study (default: sqlite:///OUT/study.db)")
    p.add_argument("--periods", type=_floats, default=[],
                   help="control periods [s] of an extra period study of the base and tuned gains, e.g. 0.001,0.002,0.004")
    p.add_argument("--period-seeds", type=int, default=10, help="held-out seeds per period (default 10)")
    p.add_argument("--no-check", action="store_true", help="skip the held-out check")
    p.add_argument("--join", action="store_true",
                   help="only work on the study in OUT (or --storage) until it has its trials; no report")
    p.add_argument("--grace", type=int, default=60,
                   help="seconds without a heartbeat after which a trial counts as dead (killed worker) and is failed")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_tune)


def _tune(args: argparse.Namespace) -> int:
    from ..experiments.tune import TuneSpec, storage_url, tune, work
    from ..experiments.tune_score import ScoreWeights

    if args.trials is not None and args.trials < 1:
        raise ValueError(f"--trials must be a whole number >= 1; got {args.trials}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1; got {args.workers}")
    if args.join:
        storage = args.storage or storage_url(args.out)
        if args.storage is None and not (args.out / "study.db").is_file():
            raise FileNotFoundError(f"no study in {args.out}/study.db to join; start it with 'sliding-force tune'")
        ran = work(storage, args.name, n_trials=args.trials, grace=args.grace,  # checks the storage first
                   progress=not args.quiet)
        print(f"this worker ran {ran} trials of the study in {storage}")
        return 0
    weights = ScoreWeights(tangential=args.w_tangential, force=args.w_force, torque_tv=args.w_torque_tv)
    spec = TuneSpec(
        scenario=args.scenario or TuneSpec().scenario, base=dict(args.set), period=args.period, dt=args.dt,
        uncertainty=args.uncertainty, delta=args.delta, train_seeds=args.train_seeds, test_seeds=args.test_seeds,
        test_levels=tuple(args.levels or ()), train_duration=args.train_duration, test_duration=args.test_duration,
        metrics_from=args.metrics_from, kd=args.kd, weights=weights,
        n_trials=TuneSpec().n_trials if args.trials is None else args.trials,
        startup_trials=args.startup_trials, seed=args.seed, name=args.name or "tune", corners=args.corners,
        force_limit=args.force_limit, damping_limit=args.damping_limit)
    result = tune(spec, args.out, workers=args.workers, storage=args.storage, run_check=not args.no_check,
                  periods=args.periods, progress=not args.quiet, period_seeds=args.period_seeds, grace=args.grace)
    print(f"{result.n_trials} trials; best score {result.score:.4g} ({_verdicts(result)}); "
          f"{result.runs_per_s:.2f} training runs/s; wrote {args.out}/gains.toml and {args.out}/report.md")
    return 0



def _verdicts(result) -> str:
    """The best trial's training runs by verdict (:mod:`sliding_force.analysis.verdict`), and the check's."""
    score = result.best_score or {}
    n, ok = score.get("n_runs"), score.get("n_converged")
    text = f"{ok}/{n} training runs converged" if n else "no training run scored"
    if result.after:
        from ..analysis.verdict import verdict

        counts: dict = {}
        for row in result.after:
            counts[verdict(row)] = counts.get(verdict(row), 0) + 1
        text += "; held-out check: " + ", ".join(f"{v} {k}" for k, v in counts.items())
    return text
