"""What ``paper`` and ``run`` share: the options that override a recipe, and running it.

Every option defaults to ``None`` ("keep the recipe's value"); the help text
names the value the recipe gives, so the defaults it shows are the ones that run.
"""

from __future__ import annotations

import argparse
import math
import warnings
from pathlib import Path

from ..experiments.short_names import SHORT_NAMES

__all__ = ["SWITCHING", "SWITCHING_CHOICES", "OPTION_KEYS", "positive", "finite", "add_recipe_options", "add_yes_option",
           "add_host_option", "warn_if_exposed", "overrides_from_args", "run_recipe", "print_summary", "parse_assignment"]

#: ``--switching``'s values: the recipe's ``controller.switching`` values.
SWITCHING = ("sign", "tanh", "sat")
#: Older ``--switching`` names and the value each stands for (read with a :class:`DeprecationWarning`).
OLD_SWITCHING = {"smooth": "tanh"}
#: Every ``--switching`` value read, and the recipe value it gives.
SWITCHING_CHOICES = {**{v: v for v in SWITCHING}, **OLD_SWITCHING}


def _switching(text: str) -> str:
    """``--switching``'s argparse type: an older name becomes its recipe value, with a DeprecationWarning."""
    if text in OLD_SWITCHING:
        import warnings

        warnings.warn(f"--switching {text} is the older name of controller.switching = {OLD_SWITCHING[text]}; "
                      f"write --switching {OLD_SWITCHING[text]}", DeprecationWarning, stacklevel=1)
        return OLD_SWITCHING[text]
    return text


def positive(text: str) -> float:
    """A finite number > 0 (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number; got {text!r}") from None
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0; got {text}")
    return value


def finite(text: str) -> float:
    """A finite number (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number; got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number; got {text}")
    return value


def parse_assignment(text: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, e.g. controller.alpha=30; got {text!r}")
    return key.strip(), value.strip()


#: Each option of :func:`add_recipe_options` that sets one recipe key, and that key (the help names it): the
#: options of :data:`~sliding_force.experiments.short_names.SHORT_NAMES`, the one table of both short names of
#: a key (this and the sweep's ``rows.csv`` column).  ``--uncertainty U`` sets ``estimate.scale = 1 + U`` (with
#: ``estimate.model = "scale"``), ``--estimate-urdf`` sets ``estimate.urdf`` (with ``estimate.model = "urdf"``);
#: anything else: ``--set KEY=VALUE``.
OPTION_KEYS: dict[str, str] = {dest: key for key, _, dest in SHORT_NAMES if dest}


def add_recipe_options(p: argparse.ArgumentParser, base=None, *, where: str = "the scenario's") -> None:
    """Options that override a recipe; ``base`` is the recipe whose values the help names.

    Each option sets the recipe key of :data:`OPTION_KEYS` its help names; ``--set KEY=VALUE`` sets any key.

    Args:
        p: The sub-command's parser.
        base: The recipe the command starts from (``None``: it depends on ``--scenario``;
            the help then names the values of a recipe with no tables, ``Recipe()``).
        where: How the help refers to the base ("the paper's", "the scenario's").
    """
    from ..controllers import registry
    from ..recipe import MAX_STEP, Recipe
    from ..sim.integrators import FIXED_STEP, SCIPY_METHODS

    shown = base if base is not None else Recipe()
    g = shown.controller.resolved_gains()
    known = where if base is not None else f"{where}; without a scenario file"

    def default(value) -> str:
        return f"(default: {known} {value})" if base is None else f"(default: {where}, {value})"

    def key(dest: str) -> str:
        return f"[{OPTION_KEYS[dest]}]"

    u = shown.estimate
    u_text = "exact" if u.model == "exact" else (f"{u.scale - 1:g}" if u.model == "scale" and isinstance(
        u.scale, float) else u.label())
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--uncertainty", type=finite, default=None,
                   help=f"[estimate.scale = 1 + U, estimate.model = scale] Jacobian error: link lengths in J-hat "
                        f"scaled by 1 + U (negative allowed) {default(u_text)}")
    p.add_argument("--estimate-urdf", help=f"{key('estimate_urdf')} second URDF as the model behind J-hat (sets "
                                           "estimate.model = urdf; instead of --uncertainty)")
    p.add_argument("--controller", choices=registry.names(), default=None,
                   help=f"{key('controller')} registered controller {default(shown.controller.name)}")
    p.add_argument("--control", choices=("continuous", "sampled"), default=None,
                   help=f"{key('control')} control mode {default(shown.sim.control)}")
    p.add_argument("--period", type=positive, default=None,
                   help=f"{key('period')} control period T_s in seconds, sampled mode {default(f'{shown.sim.period:g}')}")
    p.add_argument("--dt", type=positive, default=None,
                   help=f"{key('dt')} integration step in seconds (default: the recipe's, else {MAX_STEP:g}; sampled: "
                        f"the largest step <= {MAX_STEP:g} that divides the period)")
    p.add_argument("--duration", type=positive, default=None,
                   help=f"{key('duration')} simulated time in seconds {default(f'{shown.sim.duration:g}')}")
    p.add_argument("--integrator", default=None,
                   help=f"{key('integrator')} {', '.join(FIXED_STEP)} (compiled), or a scipy method: "
                        f"{', '.join(SCIPY_METHODS)} {default(shown.sim.integrator)}")
    p.add_argument("--switching", choices=SWITCHING, default=None, metavar="{" + ",".join(SWITCHING) + "}",
                   type=_switching,
                   help=f"{key('switching')} sign (the paper), tanh (boundary layer) or sat {default(g.get('switching'))}")
    p.add_argument("--reading", choices=("joint", "task"), default=None,
                   help=f"{key('reading')} reading of eq. 15 (docs/theory.md, 'Readings of eq. 15'): joint (a) or "
                        "task (b) " + default(g.get("reading")))
    p.add_argument("--no-tangent-projection", action="store_true",
                   help=f"{key('no_tangent_projection')} = false: the paper's plain form, without the tangent "
                        "projection (docs/theory.md, 'Tangent projection')")
    p.add_argument("--eps-p", type=positive, default=None,
                   help=f"{key('eps_p')} boundary-layer width for S_qp in m/s, tanh/sat switching {default(g.get('eps_p'))}")
    p.add_argument("--eps-f", type=positive, default=None,
                   help=f"{key('eps_f')} boundary-layer width for S_qf in N·s, tanh/sat switching {default(g.get('eps_f'))}")
    p.add_argument("--Kd", type=finite, help=f"{key('Kd')} K_d gain (scalar) in N·m·s/rad {default(g.get('Kd'))}")
    p.add_argument("--Kd-inertia-rate", type=finite,
                   help=f"{key('Kd_inertia_rate')} K_d = rate * diag(H-hat(q0)), rate in 1/s (light or 7-DOF arms) "
                        + default(shown.controller.Kd_inertia_rate or "unset"))
    p.add_argument("--posture-gain", type=finite,
                   help=f"{key('posture_gain')} null-space posture gain k_n in 1/s, redundant arms "
                        f"{default(g.get('posture_gain'))}")
    p.add_argument("--null-damping", type=finite,
                   help=f"{key('null_damping')} null-space damping in N·m·s/rad, redundant arms "
                        f"{default(g.get('null_damping'))}")
    p.add_argument("--set", type=parse_assignment, action="append", default=[], metavar="KEY=VALUE",
                   help="any recipe key, e.g. controller.mu=2, sim.output_period=0.002, orientation.alpha_o=30, "
                        "plant.friction=urdf, plant.contact=compliant, sensor.force_noise=0.2 (sampled control), "
                        "sensor.actuation_delay=1 (repeatable; per-joint values as plant.viscous=0.5,0.2; "
                        "docs/realism.md)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a run already in --out (its files are deleted first); without it such a folder "
                        "is refused")
    add_yes_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary (nor its warnings)")
    p.add_argument("--view", action="store_true",
                   help="show the run live in Meshcat (URL printed; needs pip install 'sliding-force[viewer]')")
    add_host_option(p)


def warn_if_exposed(host) -> None:
    """Print a warning when the viewer is asked to listen beyond this machine."""
    import sys

    from ..viz.server import is_loopback

    if host is not None and not is_loopback(host):
        print(f"sliding-force: warning: the viewer listens on {host}: anyone who can reach its ports (7000, 6000) "
              "can watch the run and send commands to the page", file=sys.stderr, flush=True)


def add_yes_option(p: argparse.ArgumentParser) -> None:
    """``--yes``: run a job whose estimated work is above the limit (:mod:`sliding_force.sim.work`)."""
    from ..sim.work import LIMIT_BYTES, LIMIT_S

    p.add_argument("--yes", action="store_true",
                   help=f"run even if the estimated work is above {LIMIT_S / 3600:g} h of CPU or "
                        f"{LIMIT_BYTES / 2**30:g} GiB of log per run (the estimate is printed before the run)")


def add_host_option(p: argparse.ArgumentParser) -> None:
    """``--host``: the address the viewer's server listens on (loopback unless widened on purpose)."""
    p.add_argument("--host", default=None,
                   help="address the viewer listens on (default 127.0.0.1, this machine only); e.g. 0.0.0.0 to let "
                        "other machines connect (a warning is printed: anyone who can reach the port sees the run "
                        "and can send it commands)")


def overrides_from_args(args) -> dict:
    """The dotted recipe overrides the options of :func:`add_recipe_options` give (keys: :data:`OPTION_KEYS`)."""
    o: dict = {}
    if getattr(args, "estimate_urdf", None):
        o["estimate.model"] = "urdf"
        o[OPTION_KEYS["estimate_urdf"]] = str(Path(args.estimate_urdf).resolve())
    elif args.uncertainty is not None:
        o["estimate.model"] = "scale"
        o[OPTION_KEYS["uncertainty"]] = 1.0 + args.uncertainty
    for dest in ("controller", "control", "period", "dt", "duration", "integrator", "switching", "reading", "eps_p",
                 "eps_f", "Kd", "posture_gain", "null_damping", "Kd_inertia_rate"):
        if getattr(args, dest, None) is not None:
            o[OPTION_KEYS[dest]] = SWITCHING_CHOICES[args.switching] if dest == "switching" else getattr(args, dest)
    if args.no_tangent_projection:
        o[OPTION_KEYS["no_tangent_projection"]] = False
    for key, value in args.set:
        o[key] = value
    return o


def run_recipe(recipe, args, *, extra: dict | None = None) -> int:
    """Build and run ``recipe`` (live view with ``--view``), save it to ``--out``, print the summary.

    Returns:
        The exit code: 0 if the run reached its end, 1 if it stopped early.
    """
    import sys

    from ..errors import SimulationInterrupted
    from ..io import prepare_run_dir
    from ..sim.work import check

    built = recipe.build()
    work = check(recipe.work(built.scenario), yes=args.yes)
    if not args.quiet:
        print(f"work: {work.describe()}", file=sys.stderr, flush=True)
    prepare_run_dir(args.out, overwrite=args.overwrite)
    controller = built.controller
    if args.view:
        from ..viz.live import live_controller

        warn_if_exposed(args.host)
        controller = live_controller(built.scenario, controller, duration=built.duration, wait=True, host=args.host)
    try:
        result = recipe.run(built=built, controller=controller, progress=not args.quiet)
    except SimulationInterrupted as exc:
        if exc.result is None:
            raise
        _save(exc.result, recipe, built, args, extra)
        print(f"interrupted at t = {exc.time:.6g} s; the partial run is in {args.out}/ (status interrupted)",
              file=sys.stderr, flush=True)
        raise
    with warnings.catch_warnings():
        if args.quiet:  # no summary, so no note about its window either (metrics.json still has the values)
            from ..analysis.metrics import MetricsWindowWarning

            warnings.simplefilter("ignore", MetricsWindowWarning)
        summary = _save(result, recipe, built, args, extra)
    if not args.quiet:
        print_summary(summary, args.out, recipe=recipe)
    return 0 if result.ok else 1


def _save(result, recipe, built, args, extra) -> dict:
    from ..io import save_run

    sim = recipe.sim
    mode = sim.control + (f" {sim.period * 1e3:g} ms" if sim.control == "sampled" else "")
    switching = recipe.controller.resolved_gains().get("switching", "")
    title = f"{built.scenario.name}: Ĵ {recipe.estimate.label()}, {mode}" + (f", {switching}" if switching else "")
    figures = not args.no_figures and result.status != "interrupted"  # an interrupted run exits at once
    summary = save_run(result, args.out, recipe=recipe,
                       extra={"scenario": built.scenario.name, "robot": built.scenario.robot.name,
                              "frame": built.scenario.robot.frame, **(extra or {})})
    if figures:
        from ..viz.plots import paper_figures

        paper_figures(result, args.out, title=title)
    return summary


def _controller_label(recipe) -> str:
    c = recipe.controller
    g = c.resolved_gains()
    parts = [str(g[k]) + (" reading" if k == "reading" else "") for k in ("switching", "reading") if k in g]
    return c.name + (f" ({', '.join(parts)})" if parts else "")


def print_summary(summary: dict, out: Path, *, recipe=None) -> None:
    rows = []
    if recipe is not None:
        sim = recipe.sim
        rows += [
            ("J-hat (estimate)", recipe.estimate.label()),
            ("controller", _controller_label(recipe)),
            ("control, dt", f"{sim.control}" + (f" {sim.period:g} s" if sim.control == "sampled" else "")
             + f", {sim.integrator} dt = {sim.step:g} s"),
        ]
    from ..analysis.verdict import explain

    rows += [
        ("status", summary["status"]),
        ("verdict", explain(summary)),
        ("tangential RMS [1 s, T]", f"{summary['tangential_rms_m']:.3g} m"),
        ("tangential peak [1 s, T]", f"{summary['tangential_peak_m']:.3g} m"),
        ("time to 1 mm / 0.1 mm", f"{summary['time_to_1mm_s']:.3g} s / {summary['time_to_0_1mm_s']:.3g} s"),
        ("force error RMS / peak", f"{summary['force_rms_N']:.3g} N / {summary['force_peak_N']:.3g} N"),
        ("max |phi|, min lambda", f"{summary['max_abs_phi_m']:.3g} m, {summary['min_lambda_N']:.4g} N"),
        ("torque TV", f"{summary['torque_tv_per_s']:.4g} N·m/s"),
        *([("at a torque limit, in contact", f"{summary['saturated_fraction']:.3g}, {summary['contact_fraction']:.3g} "
            "of the time")] if recipe is not None and recipe.plant.active else []),
        ("wall time", f"{summary['wall_time_s']:.3g} s ({summary['wall_time_per_sim_s']:.3g} s per simulated s)"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print(f"wrote {out}/")
