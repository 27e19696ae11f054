"""PNG screenshots of the paper's run in the viewer, for the README (needs chromium).

    python sims/viewer_screenshots.py [--duration 5] [--out docs]

Writes viewer_paper.png (the run at t = 1.2 s: arm, wall, path, trace, force
arrow), viewer_paper_end.png (at the end) and viewer_paper.html (the animation).
"""

import argparse
import tempfile
from pathlib import Path

from sliding_force import CartesianSlidingPD, paper_wall, simulate
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.viz import Frames, Viewer, find_chromium, screenshot

p = argparse.ArgumentParser()
p.add_argument("--duration", type=float, default=5.0)
p.add_argument("--out", type=Path, default=Path("docs"))
p.add_argument("--html", action="store_true", help="also write the animation as viewer_paper.html")
args = p.parse_args()
if find_chromium() is None:
    raise SystemExit("needs chromium (apt-get install chromium)")

sc = paper_wall()
result = simulate(sc, CartesianSlidingPD(scaled_link_lengths(sc.robot, 1.25), sc.surface, sc.reference),
                  duration=args.duration)
frames = Frames.from_result(result)
args.out.mkdir(parents=True, exist_ok=True)
with tempfile.TemporaryDirectory() as tmp:
    for name, t in (("viewer_paper.png", 1.2), ("viewer_paper_end.png", result.t[-1])):
        page = Path(tmp) / "page.html"
        page.write_text(Viewer(sc.robot, sc.surface, live=False).snapshot_html(frames, t))
        screenshot(page.as_uri(), args.out / name)
        print(f"wrote {args.out / name} (t = {t:.2f} s)")
if args.html:
    path = Viewer(sc.robot, sc.surface, live=False).export_html(frames, args.out / "viewer_paper.html")
    print(f"wrote {path}")
