"""``sliding-force paper``: the paper's Figs. 1-3, ``trajectory.csv`` and ``metrics.json``."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run", "paper_controller", "add_run_options", "print_summary", "positive"]

SWITCHING_CHOICES = {"sign": "sign", "smooth": "tanh", "tanh": "tanh", "sat": "sat"}


def positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive; got {text}")
    return value


def paper_controller(scenario, *, uncertainty: float = 0.25, switching: str = "sign", reading: str = "joint",
                     tangent_projection: bool = True, **gains):
    """The paper's controller for a scenario, with link lengths in ``Ĵ`` scaled by ``1 + uncertainty``."""
    from ..controllers import CartesianSlidingPD
    from ..model.uncertainty import scaled_link_lengths

    if not 1.0 + uncertainty > 0:
        raise ValueError(f"uncertainty {uncertainty} makes the link scale 1 + u non-positive; use u > -1")
    estimate = scaled_link_lengths(scenario.robot, 1.0 + uncertainty)
    return CartesianSlidingPD(estimate, scenario.surface, scenario.reference, switching=switching, reading=reading,
                              tangent_projection=tangent_projection, **gains)


def add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--uncertainty", type=float, default=0.25,
                   help="Jacobian error: link lengths in J-hat scaled by 1 + u (negative allowed; default 0.25)")
    p.add_argument("--control", choices=("continuous", "sampled"), default="continuous", help="control mode")
    p.add_argument("--period", type=positive, default=1e-3, help="control period T_s in seconds (sampled mode)")
    p.add_argument("--dt", type=positive, default=None,
                   help="integration step in seconds (default: 1e-4, or the period if it is smaller)")
    p.add_argument("--duration", type=positive, default=None, help="simulated time in seconds (default: scenario's)")
    p.add_argument("--switching", choices=tuple(SWITCHING_CHOICES), default="sign",
                   help="sign (the paper) or smooth (tanh boundary layer)")
    p.add_argument("--reading", choices=("joint", "task"), default="joint",
                   help="reading of eq. 15 (NOTES item 4): joint (a, default: measured better) or task (b)")
    p.add_argument("--no-tangent-projection", action="store_true", help="the paper's plain form (NOTES item 1)")
    p.add_argument("--eps-p", type=positive, default=None,
                   help="boundary-layer width for S_qp in m/s (smooth switching; default 1e-3)")
    p.add_argument("--eps-f", type=positive, default=None,
                   help="boundary-layer width for S_qf in N·s (smooth switching; default 1e-3)")
    p.add_argument("--integrator", default="rk4", help="rk4, or a scipy method: Radau, BDF, LSODA, ...")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--view", action="store_true",
                   help="show the run live in Meshcat (URL printed; needs pip install 'sliding-force[viewer]')")


def register(sub) -> None:
    """Add ``sliding-force paper`` to the sub-command parsers."""
    p = sub.add_parser("paper", help="reproduce the paper's wall task (Figs. 1-3)",
                       description="Reproduce the paper's wall task: Figs. 1-3, trajectory.csv, metrics.json.")
    add_run_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..io import save_run
    from ..sim.simulator import simulate
    from ..task.scenario import paper_wall

    scenario = paper_wall()
    widths = {k: getattr(args, k) for k in ("eps_p", "eps_f") if getattr(args, k) is not None}
    controller = paper_controller(scenario, uncertainty=args.uncertainty, switching=SWITCHING_CHOICES[args.switching],
                                  reading=args.reading, tangent_projection=not args.no_tangent_projection, **widths)
    if getattr(args, "view", False):
        from ..viz.viewer import live_controller

        controller = live_controller(scenario, controller, duration=args.duration, wait=True)
    dt = args.dt if args.dt is not None else (min(1e-4, args.period) if args.control == "sampled" else 1e-4)
    result = simulate(scenario, controller, duration=args.duration, control=args.control, period=args.period, dt=dt,
                      integrator=args.integrator, on_failure="return", progress=not args.quiet)
    extra = {"uncertainty": args.uncertainty, "scenario": scenario.name}
    title = f"Ĵ links x{1 + args.uncertainty:g}, {args.control}" + (
        f" {args.period * 1e3:g} ms" if args.control == "sampled" else "") + f", {args.switching}"
    summary = save_run(result, args.out, title=title, figures=not args.no_figures, extra=extra)
    if not args.quiet:
        print_summary(summary, args.out)
    return 0 if result.ok else 1


def print_summary(summary: dict, out: Path) -> None:
    rows = [
        ("status", summary["status"]),
        ("tangential RMS [1 s, T]", f"{summary['tangential_rms_m']:.3g} m"),
        ("tangential peak [1 s, T]", f"{summary['tangential_peak_m']:.3g} m"),
        ("time to 1 mm / 0.1 mm", f"{summary['time_to_1mm_s']:.3g} s / {summary['time_to_0_1mm_s']:.3g} s"),
        ("force error RMS / peak", f"{summary['force_rms_N']:.3g} N / {summary['force_peak_N']:.3g} N"),
        ("max |phi|, min lambda", f"{summary['max_abs_phi_m']:.3g} m, {summary['min_lambda_N']:.4g} N"),
        ("torque TV", f"{summary['torque_tv_per_s']:.4g} N·m/s"),
        ("wall time", f"{summary['wall_time_s']:.3g} s ({summary['wall_time_per_sim_s']:.3g} s per simulated s)"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print(f"wrote {out}/")
