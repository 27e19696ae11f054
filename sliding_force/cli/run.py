"""``sliding-force run``: any URDF arm on any surface, same outputs as ``paper``.

Either a scenario file (``--scenario FILE.toml``, or a shipped name such as
``paper``) or the scenario on the command line::

    sliding-force run --robot ur5 --axes xyz \\
        --surface "plane:point=0,0,0.1;normal=0,0,1" \\
        --path "circle:center=0.45,0.1,0.1;radius=0.08;e1=1,0,0;e2=0,1,0;omega=1" \\
        --force 20,5,2 --q-guess 0,-1.2,1.5,-1.9,-1.57,0 --initial-error 0,0.01,0 --out runs/ur5

Command-line options override the file's.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_recipe_options, overrides_from_args, run_recipe

__all__ = ["register", "run", "recipe_from_args"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "run": "any URDF arm on a plane, sphere or cylinder (CLI specs or a TOML scenario)",
}


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, e.g. 0.5,-1,0.2; got {text!r}") from exc


def _names(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def register(sub) -> None:
    """Add ``sliding-force run`` to the sub-command parsers."""
    p = sub.add_parser(
        "run",
        help=SUMMARY["run"],
        description="Simulate a registered controller (default: the sliding PD law) for any fixed-base arm on a surface; "
        "writes figures, trajectory.csv, metrics.json and recipe.toml.",
    )
    p.add_argument("--scenario", help="TOML scenario file, or a shipped scenario name (paper, planar_incline, ...)")
    arm = p.add_mutually_exclusive_group()
    arm.add_argument("--urdf", help="[scenario.robot.urdf] URDF file of the arm (or the name of a shipped one, "
                                    "e.g. planar_3dof)")
    arm.add_argument("--robot", help="[scenario.robot.robot] example-robot-data arm by name: ur3, ur5, ur10, panda, "
                                     "kinova, z1, xarm7")
    p.add_argument("--frame", help="[scenario.robot.frame] task frame (default for --robot: its flange/TCP)")
    p.add_argument("--axes", help="[scenario.robot.axes] task axes, e.g. xz or xyz (default xyz)")
    p.add_argument("--lock", type=_names,
                   help="[scenario.robot.lock] comma-separated joints to lock (e.g. gripper fingers)")
    p.add_argument(
        "--surface",
        help="[scenario.surface] e.g. 'plane:point=0,0,0.1;normal=0,0,1', 'sphere:center=..;radius=..;side=outside', "
        "'cylinder:point=..;axis=..;radius=..'",
    )
    p.add_argument(
        "--path",
        help="[scenario.path] e.g. 'line:center=..;direction=..;amplitude=0.1;omega=2' or "
        "'circle:center=..;radius=..;e1=..;e2=..;omega=1[;sweep=0.5][;project=true]'",
    )
    p.add_argument("--force", type=_floats,
                   help="[scenario.force.mean, .amplitude, .omega] desired force mean[,amplitude[,omega]] in N, N, rad/s")
    p.add_argument("--q-guess", type=_floats,
                   help="[scenario.robot.q_guess] comma-separated guess of the start configuration")
    p.add_argument(
        "--initial-error", type=_floats,
        help="[scenario.start.initial_error] offset of the start from X_d(0) in m (projected on the surface)"
    )
    add_recipe_options(p)
    p.set_defaults(func=run)


def recipe_from_args(args):
    """The :class:`~sliding_force.recipe.Recipe` described by ``args``: the scenario file, then the options."""
    from ..io import read_toml
    from ..recipe import _scenario_path, recipe_from_tables
    from ..task.scenario_file import ScenarioFileError, parse_spec

    if args.scenario:
        path = _scenario_path(args.scenario)
        data = read_toml(path, "scenario file", ScenarioFileError)
        base = path.parent
    else:
        data, base, path = {}, Path.cwd(), None
    robot = dict(data.get("robot", {}))
    if args.urdf or args.robot:
        robot = {k: v for k, v in robot.items() if k not in ("urdf", "robot", "frame", "lock", "q_guess")}
        robot["urdf" if args.urdf else "robot"] = args.urdf or args.robot
    for key, value in (("frame", args.frame), ("axes", args.axes), ("lock", args.lock), ("q_guess", args.q_guess)):
        if value is not None:
            robot[key] = value
    if robot:
        data["robot"] = robot
    if args.surface:
        data["surface"] = parse_spec(args.surface, "--surface")
    if args.path:
        data["path"] = parse_spec(args.path, "--path")
    if args.force:
        if not 1 <= len(args.force) <= 3:
            raise ValueError("--force takes mean[,amplitude[,omega]]")
        data["force"] = dict(zip(("mean", "amplitude", "omega")[: len(args.force)], args.force, strict=True))
    if args.initial_error is not None:
        data["start"] = {"initial_error": args.initial_error}
    if not path and "robot" not in data:
        raise ValueError("give --scenario FILE, or --urdf PATH / --robot NAME with --surface, --path and --force")
    return recipe_from_tables(data, base_dir=base, source=path).with_overrides(overrides_from_args(args))


def run(args) -> int:
    recipe = recipe_from_args(args)
    return run_recipe(recipe, args, extra={"scenario_file": str(args.scenario) if args.scenario else None})
