"""Robust gain tuning: search the law's gains for the best score over Jacobian-error seeds, then check them.

A :class:`TuneSpec` names a base recipe (a scenario file or a saved
``recipe.toml``, plus recipe overrides), the control period, the uncertainty
model and level ``δ``, the training and held-out seeds, and the gains to
search (:data:`DEFAULT_SPACE`: ``α``, ``K_d`` per inertia or as a scalar,
``η, γ_p, γ_F, β, κ_p, κ_f`` and the boundary-layer widths ``ε_p, ε_f``,
each on a log scale, plus the choices ``Kd_inertia`` and ``reading``).
The training runs are the training seeds and, for a per-link error on a small
arm, the corners of the error box.  A trial whose gains break the predicted
sampled-loop bounds (:func:`bound_check`: ``T_s·G``, ``T_s·ρ(M_c D)``) is
refused unsimulated.  :func:`tune` runs the study, writes ``gains.toml``, and
(:func:`check`) runs the held-out seeds as two sweeps (the base recipe's
gains and the tuned ones) and writes ``report.md`` with the plots.

The optimiser is **Optuna** (TPE, multivariate, with a constant liar for
parallel workers), chosen over CMA-ES from ``cma`` for its RDB storage: a
study in an SQLite file (or any SQLAlchemy URL) survives a kill, is resumed by
running the same command again, and is shared by any number of worker
processes, on one machine or several (:func:`work`, ``sliding-force tune
--join``).  The spec travels with the study (a user attribute), so a joining
worker needs only the storage URL.  A trial is one set of recipe overrides ×
the training seeds, run through the sweep's :func:`~sliding_force.experiments.sweep.run_batch`
(batched runs where the engine allows) and scored by
:func:`~sliding_force.experiments.tune_score.score_rows`.

Determinism: the sampler of the trial that starts when ``k`` trials are
complete is seeded by ``(seed, k)`` and runs are deterministic, so a study run
by one worker is the same study whether or not it was interrupted and resumed
(a trial killed in flight is failed and redone).  With several workers the
order in which trials finish depends on timing, and so does the study.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import socket
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.sampled_loop import damping_loop_radius, sampling_bounds
from ..errors import SlidingForceError
from .sweep import SweepSpec, run_batch
from .tune_score import Score, ScoreWeights, score_rows

__all__ = [
    "Gain", "DEFAULT_SPACE", "SCALAR_KD", "NULL_SPACE_GAINS", "TuneSpec", "TuneResult", "tune", "work", "run_study",
    "evaluate", "check",
    "period_study", "damping_loop_radius", "sampling_bounds", "base_inertia_rate",
    "write_spec_toml", "bound_check", "open_study", "storage_url", "STUDY_FILE", "TRAIN_SEED_OFFSET",
    "TuneSpecError", "StudyStorageError", "check_storage",
]

#: The study's SQLite file in a tuning folder.
STUDY_FILE = "study.db"
#: Training seeds are ``TRAIN_SEED_OFFSET + i``; held-out seeds ``0 .. test_seeds − 1`` (the shipped sweeps' seeds).
TRAIN_SEED_OFFSET = 100_000


@dataclass(frozen=True)
class Gain:
    """One searched gain: a recipe key and its range (or its choices).

    Attributes:
        key: Recipe key (``"controller.alpha"``, ``"controller.Kd_inertia_rate"``, ...).
        low: Lower bound.
        high: Upper bound.
        log: Search on a log scale.
        choices: A categorical option's values instead of a range (``("joint", "task")``).
    """

    key: str
    low: float = 0.0
    high: float = 1.0
    log: bool = True
    choices: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "choices", tuple(self.choices))
        if self.choices:
            return
        if not (self.high > self.low) or (self.log and not self.low > 0):
            raise ValueError(f"gain {self.key}: need low < high (and low > 0 on a log scale); got [{self.low}, {self.high}]")


#: The searched gains and ranges (``K_d`` per inertia: ``K_d = c · diag(Ĥ(q₀))``, ``c`` in 1/s).
DEFAULT_SPACE: tuple[Gain, ...] = (
    Gain("controller.alpha", 2.0, 100.0),
    Gain("controller.Kd_inertia_rate", 5.0, 3000.0),
    Gain("controller.eta", 0.5, 50.0),
    Gain("controller.gamma_p", 0.05, 50.0),
    Gain("controller.gamma_F", 0.05, 50.0),
    Gain("controller.beta", 0.02, 10.0),
    Gain("controller.kappa_p", 1.0, 100.0),
    Gain("controller.kappa_f", 1.0, 100.0),
    Gain("controller.eps_p", 1e-3, 0.3),
    Gain("controller.eps_f", 1e-3, 0.3),
    Gain("controller.Kd_inertia", choices=("diag", "full")),
    Gain("controller.reading", choices=("joint", "task")),
)

#: Added to the default space on a redundant arm (``n > m``): the null-space damping and posture gains.
NULL_SPACE_GAINS: tuple[Gain, ...] = (
    Gain("controller.null_damping", 0.01, 100.0),
    Gain("controller.posture_gain", 0.1, 50.0),
)

#: ``K_d`` as a scalar gain (``kd="scalar"``) instead of per inertia [N·m·s/rad].
SCALAR_KD = Gain("controller.Kd", 0.1, 1000.0)


class TuneSpecError(SlidingForceError, ValueError):
    """A tuning job that cannot run (the message names the option, its value and what is allowed)."""


#: The command-line flag of each :class:`TuneSpec` field, for messages.
_FLAGS = {"n_trials": "--trials"}


def _named(name: str) -> str:
    return f"{name} ({_FLAGS.get(name, '--' + name.replace('_', '-'))})"


def _check_spec(spec) -> None:
    """Every option of a :class:`TuneSpec`, before a study is made (the CLI's ``tune`` and the library's).

    The error level goes through the recipe's own check (:class:`~sliding_force.recipe.EstimateRecipe`), so
    ``tune --delta 5`` is refused with the words ``run --set estimate.delta=5`` is.

    Raises:
        TuneSpecError: Naming the option, its flag and what is allowed.
    """
    from .._checks import finite_numbers
    from ..recipe import EstimateRecipe

    if spec.uncertainty not in ("per_link", "multiplicative", "scale"):
        raise TuneSpecError(f"uncertainty must be per_link, multiplicative or scale; got {spec.uncertainty!r}")
    for name, low in (("n_trials", 1), ("train_seeds", 1), ("test_seeds", 0), ("startup_trials", 0),
                      ("corners", 0), ("seed", 0)):
        v = getattr(spec, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise TuneSpecError(f"{_named(name)} must be a whole number >= {low}; got {v!r}")
    for name in ("period", "train_duration", "test_duration") + (("dt",) if spec.dt is not None else ()):
        v = finite_numbers(getattr(spec, name), _named(name), "a finite number > 0 [s]", TuneSpecError)
        if v.ndim or not v > 0:
            raise TuneSpecError(f"{_named(name)} must be a finite number > 0 [s]; got {getattr(spec, name)!r}")
    delta = finite_numbers(spec.delta, _named("delta"), "a finite number >= 0", TuneSpecError)
    levels = [finite_numbers(x, "a level of --levels", "a finite number >= 0", TuneSpecError)
              for x in spec.test_levels]
    for level, what in ((delta, _named("delta")), *((x, "a level of --levels") for x in levels)):
        if level.ndim or not level >= 0:
            raise TuneSpecError(f"{what} must be a finite number >= 0; got {float(level)!r}")
        if spec.uncertainty != "scale":
            try:  # the recipe's check, the same as run's
                EstimateRecipe(model=spec.uncertainty, delta=float(level))
            except ValueError as exc:
                raise TuneSpecError(f"{what} = {float(level):g}: {exc}") from None
    if spec.uncertainty == "scale" and not 1.0 - float(delta) > 0:
        raise TuneSpecError(f"{_named('delta')} = {float(delta):g} with uncertainty 'scale' makes the link scale "
                            "1 - delta non-positive; give delta < 1")
    mf = finite_numbers(spec.metrics_from, _named("metrics_from"), "a finite number [s]", TuneSpecError)
    if not 0 <= float(mf) < spec.train_duration:
        raise TuneSpecError(f"{_named('metrics_from')} ({spec.metrics_from} s) must lie in [0, train_duration = "
                            f"{spec.train_duration} s)")
    if not spec.test_duration > 1.0:
        raise TuneSpecError(f"test_duration must exceed 1 s (the held-out sweeps' metrics start at 1 s; "
                            f"--test-duration); got {spec.test_duration}")
    for name in ("force_limit", "damping_limit"):
        v = getattr(spec, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:  # inf: no check
            raise TuneSpecError(f"{_named(name)} must be a number > 0 (inf: no check); got {v!r}")


def _space(kd: str, space: Sequence[Gain] | None) -> tuple[Gain, ...]:
    """The searched gains: ``space`` itself, or (empty or ``None``) the default space of ``kd``."""
    if space:
        return tuple(space)
    if kd == "inertia":
        return DEFAULT_SPACE
    if kd == "scalar":
        return tuple(SCALAR_KD if g.key == "controller.Kd_inertia_rate" else g for g in DEFAULT_SPACE
                     if g.key != "controller.Kd_inertia")
    raise ValueError(f"kd must be 'inertia' (K_d = c diag(Ĥ(q0))) or 'scalar'; got {kd!r}")


@dataclass(frozen=True)
class TuneSpec:
    """What to tune, against what, and how it is checked.

    Attributes:
        scenario: Scenario file, shipped name (``"paper_wall"``, ``"ur5_table"``) or a saved ``recipe.toml``.
        base: Recipe overrides on the scenario (recipe keys; older sweep names warn): the "before" gains
            and every option that is not searched (switching, reading, ...).
        period: Control period ``T_s`` [s] (sampled control, zero-order hold).
        dt: Plant integration step [s]; ``None``: one RK4 step per period (the sweeps' fast path).
        uncertainty: Jacobian-error model: ``per_link``, ``multiplicative`` or ``scale``.
        delta: Error level ``δ`` of the training runs.
        train_seeds: Number of training seeds (seeds ``TRAIN_SEED_OFFSET + i``).
        test_seeds: Number of held-out seeds (seeds ``0 .. test_seeds − 1``).
        test_levels: Levels of the held-out check (default: ``0`` and the shipped sweep's levels up to ``δ``, and ``δ``).
        train_duration: Simulated time of a training run [s].
        test_duration: Simulated time of a held-out run [s].
        metrics_from: Start of the training runs' metrics window [s] (the held-out sweeps use
            the sweeps' window, from 1 s).
        kd: ``"inertia"`` (search ``Kd_inertia_rate``) or ``"scalar"`` (search ``Kd``), when ``space`` is not given.
        space: The searched gains; empty (the default): :data:`DEFAULT_SPACE`, or its scalar-``K_d``
            variant (``kd``).
        weights: The score's weights (:class:`~sliding_force.experiments.tune_score.ScoreWeights`).
        corners: Also train on the corners of the per-link box ``[1 − δ, 1 + δ]ⁿ`` (all links at
            an end of their range; ``per_link`` only) when there are at most ``corners`` of them
            (``2ⁿ``; 0: never).  The worst draws lie near corners.
        corner_scales: The corners' link scales (filled by :func:`tune` from the arm).
        force_limit: Largest predicted ``T_s·G`` a trial may have; ``inf``: no check.
        damping_limit: Largest predicted ``T_s·ρ(M_c D)`` a trial may have; ``inf``: no check.
            Both are predicted at ``q₀`` for all links scaled by ``1 ± δ`` and 1, the only place
            model knowledge enters (:func:`bound_check`); a trial beyond them is not simulated
            and scores below every simulated one.
        n_trials: Completed trials the study is run to.
        startup_trials: Random trials before TPE models the results.
        seed: Seed of the sampler.
        name: Study name.

    Raises:
        ValueError: For an unknown model, a level or count out of range, or a bad space.
    """

    scenario: str = "paper_wall"
    base: Mapping[str, Any] = field(default_factory=dict)
    period: float = 1e-3
    dt: float | None = None
    uncertainty: str = "per_link"
    delta: float = 0.25
    train_seeds: int = 16
    test_seeds: int = 50
    test_levels: tuple[float, ...] = ()
    train_duration: float = 2.0
    test_duration: float = 5.0
    metrics_from: float = 1.0
    kd: str = "inertia"
    space: tuple[Gain, ...] = ()
    weights: ScoreWeights = field(default_factory=ScoreWeights)
    corners: int = 16
    corner_scales: tuple = ()
    force_limit: float = 0.5
    damping_limit: float = 1.5
    n_trials: int = 100
    startup_trials: int = 16
    seed: int = 0
    name: str = "tune"

    def __post_init__(self):
        _check_spec(self)
        object.__setattr__(self, "space", _space(self.kd, self.space))
        keys = [g.key for g in self.space]
        if len(set(keys)) != len(keys):
            raise ValueError(f"the search space names a gain twice: {keys}")

    # -- (de)serialisation: the spec is stored with the study ----------------------------------

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["space"] = [dataclasses.asdict(g) for g in self.space]
        d["weights"] = dataclasses.asdict(self.weights)
        d["test_levels"] = list(self.test_levels)
        d["base"] = dict(self.base)
        d["corner_scales"] = [list(c) for c in self.corner_scales]
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> TuneSpec:
        d = dict(d)
        d["space"] = tuple(Gain(**g) for g in d["space"])
        d["weights"] = ScoreWeights(**d["weights"])
        d["test_levels"] = tuple(d.get("test_levels", ()))
        d["corner_scales"] = tuple(tuple(float(x) for x in c) for c in d.get("corner_scales", ()))
        return cls(**d)

    # -- the runs -----------------------------------------------------------------------------

    def levels(self) -> list[float]:
        """Levels of the held-out check."""
        if self.test_levels:
            return sorted({float(x) for x in self.test_levels})
        return sorted({0.0, *[x for x in (0.1, 0.25, 0.4, 0.5) if x < self.delta], float(self.delta)})

    def run_base(self, *, duration: float, gains: Mapping[str, Any] | None = None,
                 period: float | None = None) -> dict:
        """Sweep base parameters of a run of this spec (with ``gains``, recipe keys, on top)."""
        period = self.period if period is None else float(period)
        base = {"scenario": self.scenario, **dict(self.base), "sim.control": "sampled", "sim.period": period,
                "sim.dt": period if self.dt is None else self.dt, "sim.duration": float(duration),
                "estimate.model": self.uncertainty}
        base.update(dict(gains or {}))
        return base

    def training_runs(self, gains: Mapping[str, Any]) -> list[Mapping[str, Any]]:
        """The full parameter dicts of one trial's runs (``gains`` × the training seeds)."""
        seeds = [TRAIN_SEED_OFFSET + i for i in range(self.train_seeds)]
        base = self.run_base(duration=self.train_duration, gains=gains)
        runs: list[Mapping[str, Any]] = []
        runs += SweepSpec(name=self.name, base={**base, "estimate.delta": float(self.delta)},
                         grid={"estimate.seed": seeds}).runs()
        if self.corner_scales:
            corner = {**base, "estimate.model": "scale"}
            runs += SweepSpec(name=self.name, base=corner,
                              grid={"estimate.scale": [list(c) for c in self.corner_scales]}).runs()
        return runs

    def check_spec(self, gains: Mapping[str, Any] | None, name: str) -> dict:
        """The TOML tables of a sweep spec that runs the held-out check (levels × held-out seeds)."""
        base = self.run_base(duration=self.test_duration, gains=gains)
        return {"name": name, "base": base,
                "grid": {"estimate.delta": self.levels(), "estimate.seed": list(range(self.test_seeds))}}


def write_spec_toml(tables: Mapping, path: str | Path) -> str:
    """Write a sweep spec's tables as TOML (dotted recipe keys quoted, as ``load_spec`` reads them)."""
    from ..io import write_toml

    quoted = {k: ({(f'"{kk}"' if "." in kk else kk): vv for kk, vv in v.items()} if isinstance(v, Mapping) else v)
              for k, v in tables.items()}
    return write_toml(quoted, path)


# -- one trial ------------------------------------------------------------------------------------


def evaluate(spec: TuneSpec, gains: Mapping[str, Any]) -> tuple[Score, list[dict], float]:
    """Run one trial (``gains`` × the training seeds) and score it.

    Returns:
        ``(score, rows, wall_time_s)``.
    """
    t0 = time.perf_counter()
    rows = run_batch(spec.training_runs(gains), metrics_from=spec.metrics_from)
    wall = time.perf_counter() - t0
    return score_rows(rows, spec.train_duration, spec.weights), rows, wall


def _suggest(trial, space: Sequence[Gain]) -> dict:
    return {g.key: (trial.suggest_categorical(g.key, list(g.choices)) if g.choices else
                    trial.suggest_float(g.key, g.low, g.high, log=g.log)) for g in space}


def bound_check(spec: TuneSpec, gains: Mapping[str, Any]) -> tuple[float, float, float]:
    """Predicted ``(T_s·G, T_s·ρ(M_c D), excess)`` of ``gains`` at ``q₀``: the largest over ``Ĵ`` with every
    link scaled by ``1 − δ``, 1 and ``1 + δ``.

    ``excess = max(T_s·G / force_limit, T_s·ρ / damping_limit) − 1``; a trial
    with ``excess > 0`` is refused.  The limits leave room below the
    stability bounds 1 and 2: the UR5 kept contact up to ``T_s·G = 0.50``
    and lost it at 0.59, and a damping pole at ``1 − T_s·ρ = −0.5`` still
    rings for a few samples (``docs/tuning.md``, "Two sampled loops").
    """
    if not (math.isfinite(spec.force_limit) or math.isfinite(spec.damping_limit)):
        return math.nan, math.nan, -1.0
    from .sweep_params import recipe_for

    base = spec.run_base(duration=spec.train_duration, gains=gains)
    g = d = 0.0
    for scale in sorted({1.0 - spec.delta, 1.0, 1.0 + spec.delta}):
        if scale > 0:
            b = sampling_bounds(recipe_for({**base, "estimate.model": "scale", "estimate.scale": scale}))
            g, d = max(g, spec.period * b["G_per_s"]), max(d, spec.period * b["damping_rate_per_s"])
    return g, d, max(g / spec.force_limit, d / spec.damping_limit) - 1.0


def _objective(spec: TuneSpec, target: int | None = None):
    def objective(trial) -> float:
        import optuna

        if target is not None and _n_claimed(trial.study, below=trial.number) >= target:
            trial.set_user_attr("surplus", "started when the study had its trials; not simulated")
            raise optuna.TrialPruned()
        gains = _suggest(trial, spec.space)
        g, d, excess = bound_check(spec, gains)
        trial.set_user_attr("Ts_G", g)
        trial.set_user_attr("Ts_rho", d)
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        if excess > 0:
            n = spec.train_seeds + len(spec.corner_scales)
            trial.set_user_attr("refused", f"predicted T_s·G = {g:.3g}, T_s·ρ = {d:.3g} beyond the limits")
            return -(2.0 * 2.0 * n + 1.0 + min(excess, 100.0))  # below every simulated trial, with a slope
        score, rows, wall = evaluate(spec, gains)
        trial.set_user_attr("score", {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                                      for k, v in score.as_dict().items()})
        trial.set_user_attr("simulated_s", float(sum(float(r.get("simulated_s") or 0.0) for r in rows)))
        trial.set_user_attr("wall_s", float(wall))
        trial.set_user_attr("causes", sorted({r["cause"] for r in rows if r.get("cause")})[:3])
        return score.value

    return objective


# -- the study ------------------------------------------------------------------------------------


class StudyStorageError(SlidingForceError, ValueError):
    """A study's storage cannot be used: not a URL, not a database, or a database that is not an Optuna study's.

    Attributes:
        storage: The URL.
    """

    def __init__(self, message: str, storage: str = ""):
        self.storage = storage
        super().__init__(message)


#: The tables of an Optuna RDB study (Optuna 3-5); a database with any other table is not the tuner's.
OPTUNA_TABLES = frozenset({
    "alembic_version", "studies", "study_directions", "study_system_attributes", "study_user_attributes",
    "trial_heartbeats", "trial_intermediate_values", "trial_params", "trial_system_attributes",
    "trial_user_attributes", "trial_values", "trials", "version_info"})
_SQLITE_MAGIC = b"SQLite format 3\x00"


def _sqlite_path(url: str) -> Path | None:
    """The file of an ``sqlite:///FILE`` URL (``None`` for other databases and in-memory ones)."""
    from sqlalchemy.engine import make_url

    u = make_url(url)
    if not u.drivername.startswith("sqlite") or u.database in (None, "", ":memory:"):
        return None
    return Path(u.database)


def check_storage(url: str) -> None:
    """Refuse a storage the tuner must not use, before Optuna opens it (it would create its tables there).

    A URL that does not parse, a file that is not SQLite, an SQLite file that cannot be read, and a database
    whose tables are not all Optuna's (a foreign database: it is never written) are refused; a new or empty
    database, or an Optuna study's, is accepted.

    Raises:
        StudyStorageError: Naming the storage and the fault.
    """
    import sqlalchemy
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError

    try:
        path = _sqlite_path(url)
    except ArgumentError:
        raise StudyStorageError(f"--storage {url!r} is not a database URL; give an SQLAlchemy URL such as "
                                "sqlite:///DIR/study.db or postgresql://user@host/name", url) from None
    if path is not None:
        where = str(path)
        if not path.exists():
            if not path.parent.is_dir():
                raise StudyStorageError(f"the study's folder {path.parent} does not exist; create it or give "
                                        "another --storage", url)
            return
        if not path.is_file():
            raise StudyStorageError(f"{path} is not a file; give the path of a study's SQLite file", url)
        with path.open("rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
        if not head:
            return  # an empty file: SQLite makes a database of it
        if head != _SQLITE_MAGIC:
            raise StudyStorageError(f"{path} is not an SQLite database (it does not start as one: corrupted, or "
                                    "another kind of file); it is left as it is. Move it away, or give another "
                                    "--out", url)
        import sqlite3

        try:
            with contextlib.closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as db:
                tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        except sqlite3.DatabaseError as exc:
            raise StudyStorageError(f"{path} cannot be read as an SQLite database ({exc}); it is left as it is. "
                                    "Move it away, or give another --out", url) from None
    else:
        where = url
        try:
            engine = sqlalchemy.create_engine(url)
            try:
                tables = set(sqlalchemy.inspect(engine).get_table_names())
            finally:
                engine.dispose()
        except NoSuchModuleError:
            raise StudyStorageError(f"--storage {url!r}: no database driver for this URL's scheme is installed", url) \
                from None
        except (SQLAlchemyError, OSError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise StudyStorageError(f"cannot open the study storage {url}: {first}", url) from None
    foreign = sorted(tables - OPTUNA_TABLES)
    if foreign or (tables and "version_info" not in tables):
        names = sorted(tables)
        shown = ", ".join(names[:6]) + (", ..." if len(names) > 6 else "")
        raise StudyStorageError(f"{where} holds a database that is not an Optuna study's (its tables: {shown}); the "
                                "tuner never writes to a foreign database: give another --out or --storage", url)


@contextlib.contextmanager
def _creation_lock(url: str):
    """Serialise opening a study (Optuna creates its schema then, which two processes must not do at once).

    SQLite: an exclusive ``flock`` on ``FILE.lock`` beside the database (freed when the process dies).  Other
    databases are shared across machines, where a file lock cannot reach: :func:`_opened` retries instead.
    """
    import fcntl

    path = _sqlite_path(url)
    if path is None:
        yield
        return
    fd = os.open(path.with_name(path.name + ".lock"), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _storage(url: str, heartbeat: int | None = 10, grace: int | None = 60):
    import optuna

    kwargs = {"connect_args": {"timeout": 120}} if url.startswith("sqlite") else {}
    if heartbeat is None:
        return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
    with warnings.catch_warnings():  # heartbeats are "experimental" in Optuna; they are what fails a killed trial
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(url, engine_kwargs=kwargs, heartbeat_interval=heartbeat, grace_period=grace)


def _sampler(spec: TuneSpec, n_complete: int):
    import optuna

    seed = int(np.random.SeedSequence([spec.seed, n_complete]).generate_state(1)[0])
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True,
                                      n_startup_trials=spec.startup_trials)


def storage_url(out_dir: str | Path) -> str:
    """The SQLite URL of the study in a tuning folder."""
    return f"sqlite:///{(Path(out_dir) / STUDY_FILE).resolve()}"


def open_study(storage: str, name: str | None = None, spec: TuneSpec | None = None, *, grace: int | None = 60):
    """Create or load a study; a new one stores ``spec`` and is seeded with the base gains' trial.

    Args:
        storage: An SQLAlchemy URL (``sqlite:///DIR/study.db``, ``postgresql://...``).
        name: Study name (default: the only study in the storage, or ``spec.name``).
        spec: The spec of a new study; for an existing one it must equal the stored spec.
        grace: Seconds after which a trial without heartbeat is failed (a killed worker's).

    Returns:
        ``(study, spec)``.

    Raises:
        ValueError: If the storage holds another spec under that name, or no study to join.
        StudyStorageError: If the storage is not a URL, not a database, or a foreign database
            (:func:`check_storage`; nothing is written to it).
    """
    from sqlalchemy.exc import SQLAlchemyError

    check_storage(storage)
    last = None
    for attempt in range(5):  # a database shared by machines: another worker may be creating the schema
        try:
            with _creation_lock(storage):
                return _open_study(storage, name, spec, grace=grace)
        except SQLAlchemyError as exc:
            last = exc
            time.sleep(0.2 * (attempt + 1))
    first = str(last).splitlines()[0] if str(last) else type(last).__name__
    raise StudyStorageError(f"cannot open the study in {storage}: {first}", storage) from None


def _open_study(storage: str, name: str | None, spec: TuneSpec | None, *, grace: int | None):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    st = _storage(storage, grace=grace)
    if name is None:
        names = [s.study_name for s in optuna.get_all_study_summaries(st)]
        if spec is not None:
            name = spec.name
        elif len(names) == 1:
            name = names[0]
        else:
            raise ValueError(f"{storage} holds {len(names)} studies ({', '.join(names) or 'none'}); name one")
    study = optuna.create_study(study_name=name, storage=st, direction="maximize", load_if_exists=True)
    stored = study.user_attrs.get("spec")
    if stored is None:
        if spec is None:
            raise ValueError(f"study {name!r} in {storage} has no tuning spec: start it with 'sliding-force tune'")
        study.set_user_attr("spec", json.loads(json.dumps(spec.to_dict())))
        first = _base_trial(spec)
        if first:
            study.enqueue_trial(first)
        return study, spec
    stored_spec = TuneSpec.from_dict(stored)
    if spec is not None:
        given = json.loads(json.dumps(spec.to_dict()))
        diff = [k for k in stored if stored[k] != given.get(k) and k != "n_trials"]
        if diff:
            raise ValueError(f"study {name!r} in {storage} was started with another spec (differs in: {', '.join(diff)}); "
                             "use another output folder, or the same options")
        if given["n_trials"] != stored["n_trials"]:  # going on (or stopping earlier): the only change allowed
            study.set_user_attr("spec", given)
            return study, spec
    return study, stored_spec


def _base_trial(spec: TuneSpec) -> dict:
    """The base recipe's own gains, where they lie in the space (the first trial: the tuner starts from them)."""
    from .sweep_params import recipe_for

    recipe = recipe_for(spec.run_base(duration=spec.train_duration))
    out = {}
    for g in spec.space:
        v = recipe.value(g.key)
        if g.key == "controller.Kd_inertia_rate" and v is None and np.ndim(recipe.value("controller.Kd")) == 0:
            v = base_inertia_rate(recipe)
        if g.choices:
            if v in g.choices:
                out[g.key] = v
            continue
        if isinstance(v, (int, float)) and not isinstance(v, bool) and g.low <= float(v) <= g.high:
            out[g.key] = float(v)
    return out


def base_inertia_rate(recipe) -> float:
    """The ``Kd_inertia_rate`` nearest to a scalar ``K_d``: ``K_d / median_i Ĥ_ii(q₀)`` (exact estimate) [1/s]."""
    scenario = recipe.build_scenario()
    H = scenario.robot.mass_matrix(scenario.q0)
    return float(recipe.controller.resolved_gains()["Kd"]) / float(np.median(np.diag(H)))


def _n_complete(study) -> int:
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def _n_claimed(study, below: int | None = None) -> int:
    """Trials complete, running or waiting to run (numbered below ``below``): those that will count."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING, TrialState.WAITING))
    return sum(1 for t in trials if below is None or t.number < below)


def work(storage: str, name: str | None = None, *, n_trials: int | None = None, grace: int | None = 60,
         progress=None) -> int:
    """One worker: run trials of a study until it has ``n_trials`` complete (default: the spec's).

    Any number of workers (processes, machines) may work on one study at once;
    each runs one trial at a time, and the study ends with exactly ``n_trials``
    complete: a worker starts a trial only while fewer are complete, running or
    waiting, and a trial two workers started at once beyond that is pruned
    unsimulated.  ``progress(study)`` is called after each trial (``True``: a
    progress bar).  Returns the number of trials this worker ran to completion.
    """
    study, spec = open_study(storage, name, grace=grace)
    target = spec.n_trials if n_trials is None else int(n_trials)
    objective = _objective(spec, target)
    own = progress is True  # a bar of this worker's own
    if own:
        progress = _Progress(study, target, spec.name, True)
    try:
        return _work_loop(study, spec, target, objective, progress or None)
    finally:
        if own:
            progress.close()


def _work_loop(study, spec: TuneSpec, target: int, objective, progress) -> int:
    import optuna

    ran = 0
    while (k := _n_complete(study)) < target:
        if _n_claimed(study) >= target:  # the others' running trials will finish it (or fail, and be redone)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                optuna.storages.fail_stale_trials(study)
            time.sleep(0.5)
            continue
        study.sampler = _sampler(spec, k)
        mine: list = []
        study.optimize(objective, n_trials=1, catch=(), gc_after_trial=False,
                       callbacks=[lambda _, trial, mine=mine: mine.append(trial.state)])
        ran += mine == [optuna.trial.TrialState.COMPLETE]
        if progress is not None:
            progress(study)
    return ran


def _work_process(storage: str, name: str, n_trials: int, grace: int | None) -> int:
    return work(storage, name, n_trials=n_trials, grace=grace)


class _Progress:
    """The tuner's progress bar (the sweep's style: done/total, rate, time left) with the best score so far."""

    def __init__(self, study, total: int, name: str, enabled: bool):
        self.bar = None
        if enabled:
            import sys

            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=min(_n_complete(study), total), unit="trial", desc=name,
                            file=sys.stderr)

    def __call__(self, study) -> None:
        if self.bar is None:
            return
        done = _n_complete(study)
        if done <= self.bar.n:
            return
        try:
            self.bar.set_postfix(best=f"{study.best_value:.4g}", refresh=False)
        except ValueError:  # no complete trial yet
            pass
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_study(spec: TuneSpec, storage: str, *, workers: int | None = None, grace: int | None = 60,
              progress: bool = False):
    """Run ``spec``'s study on ``workers`` local processes (default: all cores); return the study.

    The workers die with this process (``PR_SET_PDEATHSIG``, even on ``kill -9``) and are terminated when
    it stops (Ctrl-C, SIGTERM, an error); ``progress`` shows trials done, the best score and the time left.
    """
    study, spec = open_study(storage, spec.name, spec, grace=grace)
    workers = workers or os.cpu_count() or 1
    bar = _Progress(study, spec.n_trials, spec.name, progress)
    try:
        if workers == 1:
            work(storage, spec.name, grace=grace, progress=bar)
        else:
            _run_pool(spec, storage, workers, grace, study, bar)
    finally:
        bar.close()
    return study


def _run_pool(spec: TuneSpec, storage: str, workers: int, grace, study, bar) -> None:
    """``workers`` spawned processes work on the study; a pool that loses a worker is started again.

    A killed worker's trial stays ``RUNNING`` until its heartbeat is ``grace`` seconds old, then it is failed
    and redone; the study is never short of a trial.  At most three restarts, then the error is raised.
    """
    import multiprocessing as mp
    import signal
    from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    from .._process import worker_initializer
    from ..errors import WorkerLost
    from ._pool import terminate

    for restart in range(4):
        # Ctrl-C and SIGTERM blocked while the workers start: they must not run this process's handlers (the
        # mask survives exec; worker_initializer sets theirs, then unblocks).
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                       initializer=worker_initializer, initargs=(os.getpid(),))
            futures = [pool.submit(_work_process, storage, spec.name, spec.n_trials, grace) for _ in range(workers)]
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        try:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=1.0, return_when=FIRST_EXCEPTION)
                bar(study)
                for f in done:
                    f.result()  # a worker's error stops the study (the trials so far are kept)
        except BrokenProcessPool:
            terminate(pool)
            if restart == 3:
                raise SlidingForceError(f"the tune workers died {restart + 1} times; the trials so far are in "
                                        f"{storage}: the same command resumes") from None
            warnings.warn(f"a tune worker died; its trial is failed after {grace} s without a heartbeat and redone, "
                          "the workers start again", WorkerLost, stacklevel=2)
            continue
        except BaseException:
            terminate(pool)
            raise
        pool.shutdown(wait=True)
        return


# -- checks on held-out seeds ---------------------------------------------------------------------


def check(spec: TuneSpec, gains: Mapping[str, Any] | None, out_dir: str | Path, name: str, *,
          workers: int | None = None, progress: bool = False) -> list[dict]:
    """Run the held-out check of ``gains`` (``None``: the base recipe's) as a sweep in ``out_dir/name``.

    Writes the sweep's spec to ``out_dir/name.toml`` first, so that
    ``sliding-force sweep out_dir/name.toml --out out_dir/name`` replays (or resumes) it.
    """
    from .sweep import load_spec, run_sweep

    out = Path(out_dir)
    tables = spec.check_spec(gains, name)
    toml = out / f"{name}.toml"
    write_spec_toml(tables, toml)
    sweep = load_spec(toml)
    _clear_if_other(sweep, out / name)
    return run_sweep(sweep, out / name, workers=workers, progress=progress)


def _clear_if_other(sweep: SweepSpec, folder: Path) -> None:
    """Remove a check's sweep folder that holds another sweep (the best gains changed when the study went on)."""
    import shutil

    from .sweep import run_id

    spec_file = folder / "spec.json"
    if spec_file.is_file() and json.loads(spec_file.read_text()).get("run_ids") != [run_id(r) for r in sweep.runs()]:
        shutil.rmtree(folder)


def period_study(spec: TuneSpec, gains: Mapping[str, Any] | None, periods: Sequence[float], out_dir: str | Path,
                 name: str, *, seeds: int = 10, workers: int | None = None, progress: bool = False) -> dict:
    """Runs of ``gains`` at ``δ`` on ``seeds`` held-out seeds at each control period: one sweep per period.

    The sweep of period ``p`` is ``out_dir/name/p{p*1e3:g}ms.toml`` (spec) and
    its folder beside it (one plant step per period unless ``spec.dt`` is set).

    Returns:
        ``{period: rows}``.
    """
    from .sweep import load_spec, run_sweep

    out = Path(out_dir) / name
    out.mkdir(parents=True, exist_ok=True)
    found = {}
    for p in sorted(float(x) for x in periods):
        tag = f"p{p * 1e3:g}ms"
        steps = math.ceil(spec.test_duration / p - 1e-9)  # the duration and the log's period: whole periods
        base = {**spec.run_base(duration=steps * p, gains=gains, period=p), "estimate.delta": float(spec.delta)}
        # The base recipe logs at the period, so that a step of one period divides it (a sweep checks
        # each value alone over its base recipe).
        from ..recipe import Recipe

        step = base["sim.dt"]
        scenario = out / f"base_{tag}.toml"
        Recipe.from_file(spec.scenario).with_overrides(
            {"sim.control": "sampled", "sim.period": p, "sim.dt": step, "sim.output_period": p,
             "sim.duration": steps * p}).to_toml(scenario)
        base["scenario"] = str(scenario.resolve())
        toml = out / f"{tag}.toml"
        write_spec_toml({"name": f"{name}_{tag}", "base": base, "grid": {"estimate.seed": list(range(seeds))}}, toml)
        sweep = load_spec(toml)
        _clear_if_other(sweep, out / tag)
        found[p] = run_sweep(sweep, out / tag, workers=workers, progress=progress)
    return found


# -- the whole job ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found and wrote.

    Attributes:
        out_dir: The tuning folder.
        gains: The best trial's gains (recipe keys).
        score: The best trial's score.
        n_trials: Completed trials.
        simulated_s: Simulated time of every trial's runs [s].
        wall_s: Wall time of the study [s] (this call).
        runs_per_s: Training runs simulated per second of wall time in this call.
        before: Held-out rows of the base gains (empty without the check).
        after: Held-out rows of the tuned gains.
        storage: The study's storage URL.
        best_score: The best trial's :class:`~sliding_force.experiments.tune_score.Score` as a dict
            (runs, converged, lost, worst errors).
    """

    out_dir: Path
    gains: dict
    score: float
    n_trials: int
    simulated_s: float
    wall_s: float
    runs_per_s: float
    before: list = field(default_factory=list)
    after: list = field(default_factory=list)
    storage: str = ""
    best_score: dict = field(default_factory=dict)


def tune(spec: TuneSpec, out_dir: str | Path, *, workers: int | None = None, storage: str | None = None,
         run_check: bool = True, periods: Sequence[float] = (), period_seeds: int = 10, progress: bool = False,
         grace: int | None = 60) -> TuneResult:
    """Tune ``spec``'s gains into ``out_dir`` (resuming the study found there); check them on held-out seeds.

    Writes ``study.db`` (the Optuna study, unless ``storage`` names another),
    ``base_recipe.toml``, ``gains.toml`` (a ``[controller]`` table),
    ``tuned_recipe.toml``, ``history.png``, and with the check
    ``check_before.toml``/``check_after.toml`` (sweep specs) and their sweeps,
    ``boxplots.png`` and ``report.md``.

    Args:
        spec: The tuning job.
        out_dir: Output folder; running again resumes the study in it.
        workers: Worker processes (default: all cores); each runs one trial at a time.
        storage: An SQLAlchemy URL shared with other workers (default: ``out_dir/study.db``).
        run_check: Run the held-out check and write the report.
        periods: Control periods [s] of an extra sweep of the tuned and base gains (largest stable period).
        period_seeds: Held-out seeds per period of that sweep.
        progress: Progress bars for the check's sweeps.
        grace: Seconds without heartbeat after which a trial is taken as dead and failed.

    Raises:
        ValueError: If ``out_dir`` holds a study of another spec.
    """
    from ..io import check_writable_dir, write_toml
    from .sweep_params import recipe_for
    from .tune_report import write_report

    out = check_writable_dir(out_dir)
    storage = storage or storage_url(out)
    check_storage(storage)  # before anything is written: a foreign database is never touched
    spec = _with_recipe_file(spec, out)
    _preflight(spec)
    t0 = time.perf_counter()
    before_sim = _simulated(open_study(storage, spec.name, spec, grace=grace)[0])
    study = run_study(spec, storage, workers=workers, grace=grace, progress=progress)
    wall = time.perf_counter() - t0
    sim_s = _simulated(study)
    best = study.best_trial
    if "refused" in best.user_attrs:
        warnings.warn(f"every trial was refused unsimulated by the sampled-loop bound check ({best.user_attrs['refused']}"
                      "); the gains written are the least refused trial's: raise --force-limit/--damping-limit or "
                      "narrow the space", stacklevel=2)
    elif not best.user_attrs.get("simulated_s"):  # its runs all raised: no gains from a trial that never ran
        causes = "; ".join(best.user_attrs.get("causes") or []) or "none given"
        raise TuneSpecError(f"no trial simulated a training run (the best trial's runs raised: {causes}); no gains "
                            "were written. Check the options with 'sliding-force run' on the same recipe")
    gains = dict(best.params)
    tuned = recipe_for(spec.run_base(duration=spec.test_duration, gains=gains))
    write_toml({"controller": _controller_table(tuned, spec)}, out / "gains.toml")
    tuned.to_toml(out / "tuned_recipe.toml")
    runs_done = (sim_s - before_sim) / spec.train_duration
    result = TuneResult(out, gains, float(best.value), _n_complete(study), sim_s, wall,
                        runs_done / wall if wall > 0 else math.nan, storage=storage,
                        best_score=dict(best.user_attrs.get("score") or {}))
    before = after = []
    period_rows: dict = {}
    if run_check:
        before = check(spec, None, out, "check_before", workers=workers, progress=progress)
        after = check(spec, gains, out, "check_after", workers=workers, progress=progress)
        if periods:
            period_rows = {
                "before": period_study(spec, None, periods, out, "periods_before", seeds=period_seeds, workers=workers),
                "after": period_study(spec, gains, periods, out, "periods_after", seeds=period_seeds, workers=workers),
            }
        result = dataclasses.replace(result, before=before, after=after)
    write_report(spec, study, result, out, period_rows=period_rows)
    return result


def _preflight(spec: TuneSpec) -> None:
    """Build the first training run of the base gains (what every trial builds) before the study is made.

    Raises:
        TuneSpecError: With the recipe's refusal (the same words ``sliding-force run`` gives).
    """
    from .sweep_params import recipe_for

    try:
        recipe = recipe_for(spec.training_runs(_base_trial(spec))[0])
        recipe.build()
    except (ValueError, FileNotFoundError, SlidingForceError) as exc:
        raise TuneSpecError(f"the training runs cannot be built: {exc}") from None


def _with_recipe_file(spec: TuneSpec, out: Path) -> TuneSpec:
    """``spec`` with its scenario as a saved recipe in ``out`` (so sweeps and joining workers find it).

    On a redundant arm the default space gets :data:`NULL_SPACE_GAINS`.
    """
    from ..recipe import Recipe

    out.mkdir(parents=True, exist_ok=True)
    target = out / "base_recipe.toml"
    recipe = Recipe.from_file(spec.scenario)
    robot = recipe.build_scenario(check_path=False).robot
    if spec.space == _space(spec.kd, ()) and robot.nv > robot.m:
        spec = dataclasses.replace(spec, space=spec.space + NULL_SPACE_GAINS)
    n_links = robot.model.njoints - 1
    if spec.uncertainty == "per_link" and spec.delta > 0 and 0 < 2**n_links <= spec.corners and not spec.corner_scales:
        import itertools

        ends = (1.0 - spec.delta, 1.0 + spec.delta)
        spec = dataclasses.replace(spec, corner_scales=tuple(itertools.product(ends, repeat=n_links)))
    if Path(spec.scenario).resolve() == target.resolve():
        return spec
    text = recipe.to_toml()
    if not target.exists() or target.read_text() != text:
        if target.exists() and (out / STUDY_FILE).exists():
            raise ValueError(f"{out} holds a study of another base recipe ({target}); use another output folder")
        from ..io import atomic_write

        atomic_write(target, lambda fh: fh.write(text))  # whole: other workers may be reading it
    return dataclasses.replace(spec, scenario=str(target.resolve()))


def _simulated(study) -> float:
    return float(sum(t.user_attrs.get("simulated_s", 0.0) for t in study.get_trials(deepcopy=False)))


def _controller_table(recipe, spec: TuneSpec) -> dict:
    c = recipe.controller
    out = {"name": c.name}
    g = c.resolved_gains()
    for key in ("switching", "reading"):
        if key in g:
            out[key] = g[key]
    for gain in spec.space:
        v = recipe.value(gain.key)
        out[gain.key.split(".")[-1]] = v if gain.choices else float(v)
    return out
