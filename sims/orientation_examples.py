"""The orientation channel's two examples against the position-only rows: numbers and figures.

    python sims/orientation_examples.py                 # writes docs/orientation/
    python sims/orientation_examples.py --out out/orientation --duration 5

Runs (continuous control, RK4 at 0.1 ms, metrics over [1 s, end]), each at
links x1.25 and x0.75 in J-hat:

* ``ur5_sphere`` (position only) and ``ur5_sphere_tool`` (tool axis held along
  the sphere's inward normal while the UR5 traces the latitude circle);
* ``panda_table`` (position only, its shipped K_d = 100 diag(H)), the same with
  ``Kd_inertia = "full"``, and ``panda_table_tool`` (the whole tool rotation
  held fixed, pointing down; K_d = 100 H).

For the position-only rows the orientation error is measured against the same
target (the tool axis against the normal; the rotation against the fixed
downward one): how far the tool drifts when nothing holds it.  Writes
``summary.md`` (the table), ``<run>_orientation.png`` and ``drift.png``.
Public API only.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sliding_force.analysis.metrics import summary  # noqa: E402
from sliding_force.analysis.orientation import orientation_track  # noqa: E402
from sliding_force.recipe import Recipe  # noqa: E402
from sliding_force.viz.plots import orientation_error  # noqa: E402

RUNS = [
    ("ur5_sphere", {}, "ur5_sphere_tool"),
    ("ur5_sphere_tool", {}, None),
    ("panda_table", {}, "panda_table_tool"),
    ("panda_table", {"controller.Kd_inertia": "full"}, "panda_table_tool"),
    ("panda_table_tool", {}, None),
    # Joint-axis and link-direction errors too (every joint frame of Ĵ's model tilted 5 degrees about
    # a random axis): link-length errors alone leave the angular rows of Ĵ exact.
    ("ur5_sphere_tool", {"estimate.axis_tilt_deg": 5.0}, None),
    ("panda_table_tool", {"estimate.axis_tilt_deg": 5.0}, None),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/orientation", help="output folder (default docs/orientation)")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Orientation channel: the two examples against the position-only rows",
        "",
        f"`python sims/orientation_examples.py --out {args.out} --duration {args.duration:g}`; continuous control, "
        "RK4 at 0.1 ms, metrics over [1 s, end]. Orientation error: the angle between the tool axis and the "
        "inward normal (UR5), or ‖log3(R R_dᵀ)‖ against the fixed downward rotation (Panda); for the "
        "position-only rows the same target is measured but nothing holds it.",
        "",
        "| scenario | overrides | Ĵ links | tangential RMS [m] | force RMS [N] | orientation RMS [deg] | "
        "orientation peak [deg] | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    drift = {}
    for name, overrides, measured_by in RUNS:
        for scale in (1.25, 0.75):
            recipe = Recipe.from_file(name).with_overrides({**overrides, "estimate.model": "scale",
                                                            "estimate.scale": scale,
                                                            "sim.duration": args.duration})
            result = recipe.run()
            s = summary(result)
            if measured_by is not None:  # the position-only run, measured against the orientation target
                ref = Recipe.from_file(measured_by).with_overrides({"estimate.model": "scale", "estimate.scale": scale})
                built = ref.build()
                track = orientation_track(built.scenario.robot, built.controller, result.t, result.q)
                err = np.degrees(track["orientation_error"][result.t >= 1.0])
                rms, peak = float(np.sqrt(np.mean(err**2))), float(err.max())
                drift[(name, tuple(overrides.items()), scale)] = (result.t, np.degrees(track["orientation_error"]))
            else:
                rms, peak = s["orientation_rms_deg"], s["orientation_peak_deg"]
                drift[(name, tuple(overrides.items()), scale)] = (result.t, np.degrees(result.orientation_error))
                if scale == 1.25 and not overrides:
                    fig = orientation_error(result, title=f"Tool orientation — {name}, links x{scale:g} in Ĵ")
                    fig.savefig(out / f"{name}_orientation.png", dpi=110)
                    plt.close(fig)
            ov = ", ".join(f"{k}={v}" for k, v in overrides.items()) or "—"
            lines.append(f"| {name} | {ov} | x{scale:g} | {s['tangential_rms_m']:.3g} | {s['force_rms_N']:.3g} | "
                         f"{rms:.3g} | {peak:.3g} | {result.status} |")
            print(lines[-1], flush=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, arm in zip(axes, ("ur5_sphere", "panda_table"), strict=True):
        for (name, ov, scale), (t, e) in drift.items():
            if name.startswith(arm) and scale == 1.25:
                label = name + (" (" + ", ".join(f"{k}={v}" for k, v in ov) + ")" if ov else "")
                ax.semilogy(t, np.maximum(e, 1e-6), label=label)
        ax.axhline(0.5, color="k", lw=0.6, ls="--")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("orientation error [deg]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Orientation error with and without the orientation channel (links x1.25 in Ĵ)")
    fig.tight_layout()
    fig.savefig(out / "drift.png", dpi=110)
    plt.close(fig)
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out}/summary.md, drift.png and the orientation figures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
