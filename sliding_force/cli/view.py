"""``sliding-force view DIR``: replay a saved run in Meshcat, or export it as one HTML file."""

from __future__ import annotations

from pathlib import Path

from .common import add_host_option, positive, warn_if_exposed

__all__ = ["register", "run"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "view": "replay a saved run in Meshcat (or export it as HTML)",
}


def register(sub) -> None:
    """Add ``sliding-force view`` to the sub-command parsers."""
    p = sub.add_parser(
        "view", help=SUMMARY["view"],
        description="Replay a run folder written by 'sliding-force paper', 'run' or 'sweep-replay' in the Meshcat "
                    "viewer, whose URL is printed, or write a self-contained HTML animation with --html. The arm "
                    "and the surface are rebuilt from the folder's recipe.toml. "
                    "Needs the extra: pip install 'sliding-force[viewer]'.")
    p.add_argument("run_dir", type=Path, help="folder of a saved run (recipe.toml, result.npz, trajectory.csv)")
    p.add_argument("--html", type=Path, default=None, help="write the animation to this HTML file (no server)")
    p.add_argument("--speed", type=positive, default=1.0, help="playback speed, 1 = real time, 0.5 = half (default 1)")
    p.add_argument("--fps", type=positive, default=30.0, help="frames per second of the playback (default 30)")
    p.add_argument("--no-wait", action="store_true", help="play at once instead of waiting for a browser")
    p.add_argument("--zmq-url", default=None,
                   help="join a running meshcat-server instead of starting one (it must answer within --timeout)")
    p.add_argument("--timeout", type=positive, default=10.0,
                   help="seconds to wait for the viewer's server to start or answer (default 10)")
    add_host_option(p)
    p.add_argument("--urdf", type=Path, default=None,
                   help="URDF of the run's robot, for folders written before recipe.toml existed")
    p.add_argument("--frame", default=None, help="task frame of that robot")
    p.add_argument("--axes", default=None, help="task axes of that robot, e.g. xz")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..viz import Viewer, load_saved_run, require_meshcat

    require_meshcat()  # a clear message naming the extra before any work
    robot, surface, frames = load_saved_run(args.run_dir, urdf=args.urdf, frame=args.frame, axes=args.axes)
    if args.html is not None:
        viewer = Viewer(robot, surface, live=False)
        path = viewer.export_html(frames, args.html, fps=args.fps)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB): open it in a browser, no server needed")
        return 0
    warn_if_exposed(args.host)
    viewer = Viewer(robot, surface, live=True, zmq_url=args.zmq_url, host=args.host, timeout=args.timeout)
    print(f"viewer: {viewer.url}", flush=True)
    viewer.draw(frames)
    if not args.no_wait:
        print("waiting for a browser to open the viewer (Ctrl-C to stop)...", flush=True)
        viewer.wait_for_browser()
    viewer.play(frames, speed=args.speed, fps=args.fps)
    # Leave the whole animation in the page: it stays playable (Open Controls > Animations) after we exit.
    viewer.vis.set_animation(viewer.animation(frames, fps=args.fps), play=False)
    print(f"played {frames.t[-1] - frames.t[0]:.3g} s at speed {args.speed:g}; the page keeps the animation")
    return 0
