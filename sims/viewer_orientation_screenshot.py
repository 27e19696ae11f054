"""PNG screenshot of the UR5 holding its tool axis along the sphere's normal, for the README (needs chromium).

    python sims/viewer_orientation_screenshot.py [--duration 5] [--out docs/orientation]

Runs the shipped ``ur5_sphere_tool`` recipe and writes ``viewer_ur5_sphere_tool.png``
(the run at t = 2.5 s: arm, sphere, path, trace, force arrow, the tool frame as a
triad and the desired tool axis as a green arrow along the inward normal).
"""

import argparse
import tempfile
from pathlib import Path

from sliding_force.recipe import Recipe
from sliding_force.viz import Frames, Viewer, find_chromium, screenshot

p = argparse.ArgumentParser()
p.add_argument("--duration", type=float, default=5.0)
p.add_argument("--time", type=float, default=2.5, help="instant shown [s]")
p.add_argument("--out", type=Path, default=Path("docs/orientation"))
args = p.parse_args()
if find_chromium() is None:
    raise SystemExit("needs chromium (apt-get install chromium)")

recipe = Recipe.from_file("ur5_sphere_tool").with_overrides({"sim.duration": args.duration})
built = recipe.build()
result = recipe.run(built=built)
frames = Frames.from_result(result)
sc = built.scenario
args.out.mkdir(parents=True, exist_ok=True)
name = "viewer_ur5_sphere_tool.png"
with tempfile.TemporaryDirectory() as tmp:
    page = Path(tmp) / "page.html"
    page.write_text(Viewer(sc.robot, sc.surface, live=False).snapshot_html(frames, args.time))
    screenshot(page.as_uri(), args.out / name)
print(f"wrote {args.out / name} (t = {args.time:.2f} s)")
