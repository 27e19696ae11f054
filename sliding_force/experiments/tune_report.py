"""The tuning folder's report: ``report.md``, ``history.png`` and ``boxplots.png``.

``report.md`` gives the study (trials, best score and its parts, simulated runs
per second), the tuned gains against the base recipe's, the held-out check
before and after per level (converged fraction, worst and median tangential
and force RMS, torque total variation), the predicted period bounds and, when
a period study ran, the largest period at which every run converged, and the
commands that replay the held-out check as sweeps.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .sweep import outcome  # noqa: E402

__all__ = ["write_report", "history_plot", "check_boxplots", "level_table", "largest_stable_period"]


def largest_stable_period(period_rows: Mapping[float, list]) -> float | None:
    """Largest period up to which (every smaller period too) every run converged; ``None`` if the first fails."""
    best = None
    for p in sorted(period_rows):
        if period_rows[p] and all(outcome(r) == "converged" for r in period_rows[p]):
            best = p
        else:
            break
    return best


def history_plot(study, path: Path) -> None:
    """Score of every completed trial and the best so far, against the trial number."""
    from optuna.trial import TrialState

    trials = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    x = [t.number for t in trials]
    y = [t.value for t in trials]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(x, y, ".", color="#888", label="trial")
    if y:
        ax.step(x, np.maximum.accumulate(y), where="post", color="#c0392b", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("score (higher is better; < −2: a training run failed)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title(f"study {study.study_name}: {len(trials)} trials")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _finite(rows, key):
    return [r[key] for r in rows if r.get("status") == "ok" and math.isfinite(r[key])]


def check_boxplots(before: list, after: list, path: Path) -> None:
    """Box plots of tangential RMS, force RMS and torque TV of the held-out runs, before and after, per level."""
    levels = sorted({r["delta"] for r in before + after})
    metrics = (("tangential_rms_m", "tangential RMS [m]"), ("force_rms_N", "force RMS [N]"),
               ("torque_tv_per_s", "torque TV [N·m/s]"))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (key, label) in zip(axes, metrics):
        data, pos, colours, ticks = [], [], [], []
        for i, level in enumerate(levels):
            for j, (rows, colour) in enumerate(((before, "#e9a23b"), (after, "#2a9d4b"))):
                vals = _finite([r for r in rows if r["delta"] == level], key)
                data.append(vals if vals else [np.nan])
                pos.append(3 * i + j)
                colours.append(colour)
            n_b = sum(outcome(r) == "diverged" for r in before if r["delta"] == level)
            n_a = sum(outcome(r) == "diverged" for r in after if r["delta"] == level)
            ticks.append(f"{level:g}" + (f"\n(lost {n_b}/{n_a})" if n_b or n_a else ""))
        bp = ax.boxplot(data, positions=pos, widths=0.8, patch_artist=True, showfliers=True)
        for patch, c in zip(bp["boxes"], colours):
            patch.set_facecolor(c)
        ax.set_xticks([3 * i + 0.5 for i in range(len(levels))], ticks)
        if any(np.isfinite(v).any() and np.nanmax(v) > 0 for v in map(np.asarray, data)):
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no run finished", transform=ax.transAxes, ha="center")
        ax.set_xlabel("δ")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ("#e9a23b", "#2a9d4b")]
    fig.legend(handles, ["before (base gains)", "after (tuned)"], loc="lower center", ncol=2)
    fig.suptitle("held-out seeds (runs that lost contact are counted below the axis: before/after)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _g(x: float | None, fmt: str = ".3g") -> str:
    return "–" if x is None or not math.isfinite(x) else format(x, fmt)


def level_table(before: list, after: list) -> list[str]:
    """Markdown rows: per level, before and after: converged, worst/median tangential and force RMS, worst torque TV."""
    lines = ["| δ | gains | converged | lost contact | worst tangential RMS [m] | median tangential RMS [m] "
             "| worst force RMS [N] | median force RMS [N] | worst torque TV [N·m/s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    levels = sorted({r["delta"] for r in before + after})
    for level in levels:
        for label, rows in (("before", before), ("after", after)):
            rs = [r for r in rows if r["delta"] == level]
            if not rs:
                continue
            n_conv = sum(outcome(r) == "converged" for r in rs)
            n_lost = sum(r.get("status") != "ok" for r in rs)
            e, f, tv = _finite(rs, "tangential_rms_m"), _finite(rs, "force_rms_N"), _finite(rs, "torque_tv_per_s")
            lines.append(
                f"| {level:g} | {label} | {n_conv}/{len(rs)} | {n_lost} | {_g(max(e) if e else math.nan)} "
                f"| {_g(float(np.median(e)) if e else math.nan)} | {_g(max(f) if f else math.nan)} "
                f"| {_g(float(np.median(f)) if f else math.nan)} | {_g(max(tv) if tv else math.nan, '.4g')} |")
    return lines


def _bounds_lines(spec, gains_by_label: dict, period_rows: dict) -> list[str]:
    from ..analysis.sampled_loop import sampling_bounds
    from .sweep_params import recipe_for

    lines = ["## Sampling period", "",
             "Predicted bounds at the start `q₀` (estimate's inertia; `docs/tuning.md`, \"Two sampled loops\"): "
             "force loop `T_s·G < 1`, joint damping `T_s·ρ(M̂_c D) < 2`.", "",
             "| gains | G [1/s] | T_s·G at the tuned period | force-loop bound [ms] | ρ(M̂_c D) [1/s] "
             "| T_s·ρ | damping bound [ms] | largest period where all converged [ms] |",
             "|---|---|---|---|---|---|---|---|"]
    for label, gains in gains_by_label.items():
        try:
            recipe = recipe_for({**spec.run_base(duration=spec.test_duration, gains=gains), "estimate.delta": 0.0})
            b = sampling_bounds(recipe)
        except Exception as exc:  # a bound that cannot be computed is reported, not fatal
            lines.append(f"| {label} | {type(exc).__name__}: {exc} | | | | | | |")
            continue
        rows = period_rows.get(label)
        best = largest_stable_period(rows) if rows else None
        measured = ("none" if best is None else f"{best * 1e3:g}") if rows else "not run"
        lines.append(f"| {label} | {_g(b['G_per_s'])} | {_g(spec.period * b['G_per_s'])} | {_g(b['force_bound_s'] * 1e3)} "
                     f"| {_g(b['damping_rate_per_s'])} | {_g(spec.period * b['damping_rate_per_s'])} "
                     f"| {_g(b['damping_bound_s'] * 1e3)} | {measured} |")
    if period_rows:
        periods = sorted({p for rows in period_rows.values() for p in rows})
        lines += ["", f"Period study: δ = {spec.delta:g}, {len(next(iter(period_rows['after'].values())))} held-out "
                  f"seeds per period, {spec.test_duration:g} s; converged runs per period:", "",
                  "| period [ms] | " + " | ".join(period_rows) + " |", "|---|" + "---|" * len(period_rows)]
        for p in periods:
            cells = []
            for label in period_rows:
                rs = period_rows[label].get(p, [])
                cells.append(f"{sum(outcome(r) == 'converged' for r in rs)}/{len(rs)}")
            lines.append(f"| {p * 1e3:g} | " + " | ".join(cells) + " |")
    return lines + [""]


def write_report(spec, study, result, out_dir, *, period_rows: dict | None = None) -> str:
    """Write ``history.png``, ``boxplots.png`` (with the check) and ``report.md``; return the Markdown."""
    from optuna.trial import TrialState

    out = Path(out_dir)
    history_plot(study, out / "history.png")
    best = study.best_trial
    s = best.user_attrs.get("score", {})
    states: defaultdict[str, int] = defaultdict(int)
    for t in study.get_trials(deepcopy=False):
        states[t.state.name.lower()] += 1
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    sim_s = sum(t.user_attrs.get("simulated_s", 0.0) for t in complete)
    trial_wall = sum(t.user_attrs.get("wall_s", 0.0) for t in complete)
    n_runs = sum("refused" not in t.user_attrs for t in complete) * (spec.train_seeds + len(spec.corner_scales))
    lines = [f"# Tuning report: {spec.name}", "",
             f"Base recipe `{spec.scenario}` with {dict(spec.base) or 'no overrides'}; sampled at "
             f"T_s = {spec.period * 1e3:g} ms (plant step {'= T_s' if spec.dt is None else f'{spec.dt * 1e3:g} ms'}); "
             f"Ĵ error `{spec.uncertainty}` δ = {spec.delta:g}; {spec.train_seeds} training seeds "
             f"(seeds {100_000}+){_corners(spec)}, {spec.train_duration:g} s runs; "
             f"{spec.test_seeds} held-out seeds (0..{spec.test_seeds - 1}), "
             f"{spec.test_duration:g} s runs.", "",
             f"Study: {', '.join(f'{n} {k}' for k, n in sorted(states.items()))} trials, "
             f"{sum('refused' in t.user_attrs for t in complete)} of them refused unsimulated by the bound check "
             f"(T_s·G > {spec.force_limit:g} or T_s·ρ > {spec.damping_limit:g}) (Optuna TPE, storage "
             f"`{_short_url(result.storage, out)}`); {n_runs} training runs, {sim_s:.0f} simulated s in {trial_wall:.0f} s of "
             f"trial wall time ({n_runs / trial_wall if trial_wall else math.nan:.1f} runs/s, "
             f"{sim_s / trial_wall if trial_wall else math.nan:.1f} simulated s/s per worker); this call: "
             f"{result.wall_s:.0f} s wall, {result.runs_per_s:.2f} training runs/s over all workers.", "",
             f"Best trial #{best.number}: score {best.value:.4g} (failures F = {_g(s.get('failures'))}, "
             f"{s.get('n_converged')}/{s.get('n_runs')} converged, worst tangential RMS "
             f"{_g(s.get('worst_tangential_rms_m'))} m, worst force RMS {_g(s.get('worst_force_rms_N'))} N, worst torque TV "
             f"{_g(s.get('worst_torque_tv_per_s'), '.4g')} N·m/s).", "",
             "![optimiser history](history.png)", "", "## Gains", "",
             "`gains.toml` holds the tuned `[controller]` table; `tuned_recipe.toml` the whole recipe.", "",
             "| gain | base | tuned |", "|---|---|---|"]
    base_gains = _base_values(spec)
    for g in spec.space:
        b, t = base_gains.get(g.key), result.gains[g.key]
        if g.choices:
            lines.append(f"| `{g.key}` | {b} | {t} |")
        else:
            lines.append(f"| `{g.key}` | {_g(b, '.4g')} | {t:.4g} |")
    lines.append("")
    if result.before or result.after:
        check_boxplots(result.before, result.after, out / "boxplots.png")
        lines += ["## Held-out check", "",
                  f"{spec.test_seeds} seeds per level never used in training; converged: finished, tangential RMS "
                  "< 0.1 mm and force RMS < 1 N over [1 s, T].", ""]
        lines += level_table(result.before, result.after)
        lines += ["", "![before and after](boxplots.png)", "", "Replay (or resume) the check as sweeps:", "",
                  "```",
                  f"sliding-force sweep {out}/check_before.toml --out {out}/check_before",
                  f"sliding-force sweep {out}/check_after.toml --out {out}/check_after",
                  f"sliding-force sweep-report {out}/check_after",
                  "```", ""]
    lines += _bounds_lines(spec, {"before": None, "after": result.gains}, period_rows or {})
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return text


def _corners(spec) -> str:
    c = spec.corner_scales
    return f" and the {len(c)} corners of the per-link box (link scales {spec.delta:g} off)" if c else ""


def _short_url(url: str, out: Path) -> str:
    local = f"sqlite:///{(out / 'study.db').resolve()}"
    return "DIR/study.db" if url in ("", local) else url.split("@")[-1]  # never print a password


def _base_values(spec) -> dict:
    from .sweep_params import recipe_for

    recipe = recipe_for(spec.run_base(duration=spec.test_duration))
    out = {}
    for gain in spec.space:
        v = recipe.value(gain.key)
        out[gain.key] = v if gain.choices else (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None)
    return out
