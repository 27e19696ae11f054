"""``sliding-force play``: the run live in the browser, steered while it runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["register", "run"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "play": "the run live in the browser: Meshcat beside controls and live plots, steered while it runs",
}

#: Simulated time of a playground run when --duration is not given [s].
PLAY_DURATION = 60.0


def register(sub) -> None:
    """Add ``sliding-force play`` (the options of ``run``, and the page's own) to the sub-command parsers."""
    from . import run as run_command

    # The options of `run`, taken from its own parser (one definition): a throwaway parser holds it.
    scratch = argparse.ArgumentParser(add_help=False).add_subparsers()
    run_command.register(scratch)
    run_parser = scratch.choices["run"]
    for action in run_parser._actions:
        if action.dest == "out":  # the folder `save` writes into: optional here
            action.required = False
            action.default = Path("runs/play")
            action.help = "folder the page's save button writes run folders into (default runs/play)"
        elif action.dest == "duration":
            action.help = (f"simulated time of a run in seconds (default {PLAY_DURATION:g}; the run pauses at its end, "
                           "reset starts it again)")
    p = sub.add_parser(
        "play", parents=[run_parser], conflict_handler="resolve",
        help=SUMMARY["play"],
        description="Serve one page on 127.0.0.1 (the URL is printed): Meshcat's viewer of the arm beside a "
                    "control panel (desired force, path speed, Jacobian error, the law's gains, control period, "
                    "sensor, friction, a push, pause, reset, real-time factor, save) and live plots. The run is a "
                    "session paced to wall time; each change is an event of the run, so a saved folder replays "
                    "with 'sliding-force run --scenario DIR/recipe.toml' bit for bit and 'sliding-force view DIR'. "
                    "Takes the options of 'run'. Ctrl-C stops it. Needs pip install 'sliding-force[viewer]'.")
    p.add_argument("--port", type=int, default=0, help="port of the page (default: a free one)")
    p.add_argument("--rtf", type=float, default=1.0, help="real-time factor at the start, 0.1 to 10 (default 1)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames of the arm drawn per second (default 30; fewer spare a slow machine's browser)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..viz import require_meshcat
    from ..viz.playground import Playground
    from ..viz.playground.app import wait_forever
    from ..viz.server import LOOPBACK, is_loopback
    from .run import recipe_from_args

    require_meshcat()
    recipe = recipe_from_args(args)
    duration = args.duration if args.duration is not None else PLAY_DURATION
    if args.host is not None and not is_loopback(args.host):
        print(f"sliding-force: warning: the playground listens on {args.host}: anyone who can reach its port can "
              "watch the run, steer it and save runs on this machine", file=sys.stderr, flush=True)
    pg = Playground(recipe, host=args.host or LOOPBACK, port=args.port, duration=duration, out=args.out,
                    rtf=args.rtf, fps=args.fps)
    url = pg.start()
    print(f"playground: {url}", flush=True)
    print("open it in a browser; Ctrl-C stops", flush=True)
    wait_forever(pg)
    return 0
