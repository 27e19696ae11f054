"""Plots and tables of a finished sweep (``sliding-force sweep-report DIR``).

Writes into the sweep folder:

* ``boxplots.png``: tangential and force RMS errors, one box per uncertainty level;
* ``stability_map.png``: outcome (converged / chatters / diverged) over two
  parameters, e.g. control period × a gain, one panel per switching;
* ``report.md``: counts, the largest uncertainty at which every run converged,
  and the worst cases with the command that replays each.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .sweep import PARAMETERS, outcome, read_rows

__all__ = ["write_report", "varied_parameters", "largest_converged_level"]

_OUTCOME_CODE = {"converged": 0, "chatters": 1, "diverged": 2, "error": 3}
_OUTCOME_COLOURS = ["#2a9d4b", "#e9a23b", "#c0392b", "#7f7f7f"]


def _fmt(v) -> str:
    """A level for labels: ``%g`` for numbers, the text for anything else (a list-valued recipe key)."""
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def _parameters(rows: list[dict]) -> list[str]:
    """The parameter columns of ``rows``: the short names, then the recipe keys the spec named."""
    extra = [k for k in (rows[0] if rows else {}) if "." in k]
    return list(PARAMETERS) + extra


def varied_parameters(rows: list[dict]) -> list[str]:
    """Parameters that take more than one value in ``rows`` (short names first, then recipe keys)."""
    return [k for k in _parameters(rows) if len({repr(r.get(k)) for r in rows}) > 1]


def _level_key(rows: list[dict]) -> str:
    varied = varied_parameters(rows)
    for k in ("delta", "scale"):
        if k in varied:
            return k
    return next((k for k in varied if k != "seed"), "delta")


def largest_converged_level(rows: list[dict], key: str) -> float | None:
    """Largest value of ``key`` up to which every run (at every smaller level too) converged.

    Rows with outcome ``"error"`` (the run raised: it says nothing about the
    controller) are left out; the report lists them apart.
    """
    rows = [r for r in rows if outcome(r) != "error"]
    levels = sorted({r[key] for r in rows})
    best = None
    for level in levels:
        if all(outcome(r) == "converged" for r in rows if r[key] == level):
            best = level
        else:
            break
    return best


#: Units of the recipe keys a sweep varies that are not controller gains ("–": dimensionless).
_KEY_UNITS = {"sim.period": "s", "sim.dt": "s", "sim.duration": "s", "estimate.scale": "–", "estimate.delta": "–"}


def _axis_label(key: str) -> str:
    """``key [unit]`` for a swept parameter (short name or recipe key); gains take the paper law's units."""
    from ..controllers import registry
    from .sweep_params import PARAMETERS

    recipe_key = PARAMETERS.get(key, key) or key
    unit = _KEY_UNITS.get(recipe_key, "")
    if not unit and recipe_key.startswith("controller."):
        try:
            unit = registry.get("sliding_pd").units.get(recipe_key.split(".", 1)[1], "")
        except (KeyError, ValueError):
            unit = ""
    return f"{key} [{unit}]" if unit else key


def _boxplots(rows, key, path: Path):
    levels = sorted({r[key] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, metric, label in ((axes[0], "tangential_rms_m", "tangential RMS [m]"), (axes[1], "force_rms_N", "force RMS [N]")):
        data, labels = [], []
        for level in levels:
            vals = [r[metric] for r in rows if r[key] == level and outcome(r) != "diverged" and math.isfinite(r[metric])]
            n_div = sum(1 for r in rows if r[key] == level and outcome(r) == "diverged")
            data.append(vals if vals else [np.nan])
            labels.append(_fmt(level) + (f"\n({n_div} div.)" if n_div else ""))
        ax.boxplot(data, tick_labels=labels, showfliers=True)
        ax.set_yscale("log")
        ax.set_xlabel(_axis_label(key))
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"errors over [1 s, T] against {key} (diverged runs counted below the axis)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _stability_map(rows, xk, yk, path: Path):
    facet_key = "switching" if "switching" in varied_parameters(rows) and "switching" not in (xk, yk) else None
    facets = sorted({r[facet_key] for r in rows}) if facet_key else [None]
    xs = sorted({r[xk] for r in rows})
    ys = sorted({r[yk] for r in rows})
    fig, axes = plt.subplots(1, len(facets), figsize=(5 * len(facets), 4), squeeze=False)
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(_OUTCOME_COLOURS)
    for ax, facet in zip(axes[0], facets):
        grid = np.full((len(ys), len(xs)), np.nan)
        cells = defaultdict(list)
        for r in rows:
            if facet_key and r[facet_key] != facet:
                continue
            cells[(ys.index(r[yk]), xs.index(r[xk]))].append(_OUTCOME_CODE[outcome(r)])
        for (i, j), codes in cells.items():
            grid[i, j] = max(codes)  # the worst outcome of the cell
        ax.imshow(grid, origin="lower", cmap=cmap, vmin=-0.5, vmax=3.5, aspect="auto")
        xstep, ystep = max(1, len(xs) // 12), max(1, len(ys) // 12)
        ax.set_xticks(range(0, len(xs), xstep), [_fmt(x) for x in xs[::xstep]])
        ax.set_yticks(range(0, len(ys), ystep), [_fmt(y) for y in ys[::ystep]])
        ax.set_xlabel(_axis_label(xk))
        ax.set_ylabel(_axis_label(yk))
        ax.set_title(f"{facet_key} = {facet}" if facet_key else "outcome")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _OUTCOME_COLOURS]
    fig.legend(handles, list(_OUTCOME_CODE), loc="lower center", ncol=4)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _worst(rows, n):
    def badness(r):
        o = _OUTCOME_CODE[outcome(r)]
        f = r["force_rms_N"] if math.isfinite(r["force_rms_N"]) else math.inf
        return (o, f)

    return sorted(rows, key=badness, reverse=True)[:n]


def write_report(out_dir, *, x: str | None = None, stability_axes=None, n_worst: int = 5) -> str:
    """Write ``boxplots.png``, ``stability_map.png`` and ``report.md``; return the Markdown.

    Args:
        x, stability_axes: Axes by recipe key (``"estimate.delta"``) or by their column (``"delta"``).

    Raises:
        FileNotFoundError: If the folder has no rows.
        ValueError: If a named axis is not a sweep parameter.
    """
    from .sweep_params import column_of

    x = None if x is None else column_of(x) or x
    stability_axes = None if stability_axes is None else [column_of(k) or k for k in stability_axes]
    out = Path(out_dir)
    rows = read_rows(out)
    if not rows:
        raise FileNotFoundError(f"no rows in {out}/rows.csv; run 'sliding-force sweep SPEC --out {out}' first")
    for k in [x] + list(stability_axes or []):
        if k is not None and k not in _parameters(rows):
            raise ValueError(f"{k!r} is not a sweep parameter; parameters are: {', '.join(_parameters(rows))}")
    varied = varied_parameters(rows)
    key = x or _level_key(rows)
    lines = [f"# Sweep report: {out}", "", f"{len(rows)} runs; varied: {', '.join(varied) or 'nothing'}.", ""]
    counts: defaultdict[str, int] = defaultdict(int)
    for r in rows:
        counts[outcome(r)] += 1
    lines.append("Outcomes: " + ", ".join(f"{counts[k]} {k}" for k in _OUTCOME_CODE if counts[k]) +
                 " (converged: tangential RMS < 0.1 mm and force RMS < 1 N over [1 s, T]; diverged: the run "
                 "stopped, its cause says why, e.g. contact lost).")
    lines.append("")
    errors = [r for r in rows if outcome(r) == "error"]
    if errors:
        lines += [f"**{len(errors)} runs raised an error** (status `error`): they say nothing about the controller "
                  "and are left out of the conclusions below. First causes:", ""]
        lines += [f"* {r['run_id']}: {r['cause']}" for r in errors[:5]]
        lines.append("")
    _boxplots(rows, key, out / "boxplots.png")
    lines.append(f"![errors against {key}](boxplots.png)")
    lines.append("")
    best = largest_converged_level(rows, key)
    lines.append(f"Largest {key} at which every run converged (and at every smaller {key}): "
                 + (f"**{_fmt(best)}**." if best is not None else "**none** (the smallest level already fails)."))
    lines.append("")
    if stability_axes:
        xk, yk = stability_axes
    else:
        others = [k for k in varied if k not in ("seed", "switching")]
        xk = "period" if "period" in varied else (others[0] if others else key)
        yk = next((k for k in others if k != xk), "seed" if "seed" in varied else None)
    if yk is not None:
        _stability_map(rows, xk, yk, out / "stability_map.png")
        lines += [f"![stability map {xk} x {yk}](stability_map.png)", ""]
    lines += ["## Worst cases", "", "| run | " + " | ".join(varied) + " | status | tangential RMS [m] | force RMS [N] | replay |",
              "|---|" + "---|" * len(varied) + "---|---|---|---|"]
    for r in _worst(rows, n_worst):
        vals = " | ".join(f"{r[k]:g}" if isinstance(r[k], float) else str(r[k]) for k in varied)
        lines.append(f"| {r['run_id']} | {vals} | {outcome(r)}: {r['cause'] or r['status']} | {r['tangential_rms_m']:.3g} "
                     f"| {r['force_rms_N']:.3g} | `sliding-force sweep-replay {out} {r['run_id']} --out replay-{r['run_id']}` |")
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return text
