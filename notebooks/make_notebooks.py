"""Write the example notebooks from the cells below (so that they stay reviewable as code), executed.

    python notebooks/make_notebooks.py              # write and execute (~15 s each, most of it the viewer screenshot)
    python notebooks/make_notebooks.py --no-execute # write them without outputs
    python notebooks/make_notebooks.py --only paper_reproduction.ipynb   # that one only

The ``.ipynb`` files are committed executed, with small outputs: figures as PNG, and the 3-D viewer
(a Meshcat page of a few MB) replaced by a PNG screenshot of it (headless Chromium; without one, a
line saying how to see it) and a note of the command that writes the page.  ``tests/test_notebooks.py``
executes them again and checks that they still run and show their figures and the viewer.  Each uses
only the public API.  The playground's notebook is always stored without outputs (:data:`UNEXECUTED`).
A rewrite keeps the stored cells' ids, so that its diff holds the changed cells and outputs only.
"""

from __future__ import annotations

import argparse
import base64
import copy
import subprocess
import tempfile
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent


def md(text: str):
    return new_markdown_cell(text.strip())


def code(text: str):
    return new_code_cell(text.strip())


PAPER = [
    md("""
# The paper's wall task

Parra-Vega et al. (IFAC 2005): a 2-DOF arm slides up and down the wall `x = 0.45 m`
while pressing `λ_d = 20 + 7.5 sin(4.83 t)` N, with the Cartesian sliding PD law and a
Jacobian estimate whose link lengths are 25 % too long. This notebook runs 1.5 s of the
paper's 5 s (to keep it quick), draws the paper's Figs. 1–3 and embeds the 3-D replay.
"""),
    code("""
%matplotlib inline
from sliding_force import CartesianSlidingPD, paper_wall, simulate
from sliding_force.analysis.metrics import summary
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.viz.plots import cartesian_errors, contact_force, joint_torques
"""),
    code("""
scenario = paper_wall()
estimate = scaled_link_lengths(scenario.robot, 1.25)   # J-hat: links 25 % too long
controller = CartesianSlidingPD(estimate, scenario.surface, scenario.reference)
result = simulate(scenario, controller, duration=1.5)
print(result.status, f"{result.wall_time_s * 1e3:.0f} ms wall for {result.duration:g} s simulated")
"""),
    md("""
The metrics over [1 s, 1.5 s]. `sliding-force paper` runs the whole 5 s and measures over [1 s, 5 s]:
its times to 1 mm and to 0.1 mm are these, its force RMS and smallest `λ` cover the longer window.
"""),
    code("""
m = summary(result, t_from=1.0)
for key in ("tangential_rms_m", "time_to_1mm_s", "time_to_0_1mm_s", "force_rms_N", "max_abs_phi_m",
            "min_lambda_N"):
    print(f"{key:20s} {m[key]:.4g}")
"""),
    md("## Fig. 1: Cartesian errors"),
    code("cartesian_errors(result);"),
    md("## Fig. 2: joint torques"),
    code("joint_torques(result);"),
    md("## Fig. 3: contact force"),
    code("contact_force(result);"),
    md("""
## The run in 3-D

Meshcat's static page with its animation (no server): the orange arm, the wall, the
desired path (green), the end effector's trace (blue) and the contact force on the arm
(red arrow, scaled so that the run's largest force spans 30 % of the arm's reach; the cell prints
the scale). Drag to orbit; *Open Controls → Animations* replays it.
The same page is written by `sliding-force view RUN_DIR --html run.html`.
"""),
    code("""
from sliding_force.viz import Frames, Viewer, notebook_html

viewer = Viewer(scenario.robot, scenario.surface, live=False)
page = viewer.animation_html(Frames.from_result(result), fps=30)
print(f"force arrow: {viewer.force_scale * 1e3:.2f} mm per newton")
notebook_html(page, height=420)
"""),
]

UNCERTAINTY = [
    md("""
# Jacobian uncertainty: a small study

The controller only knows `Ĵ`, here the paper arm's Jacobian with every link length
scaled by `s`. A few runs of 1 s on the paper's wall task, one per scale, with the
public API only (a plain loop; larger sweeps belong in `sims/`).
"""),
    code("""
%matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from sliding_force import CartesianSlidingPD, paper_wall, simulate
from sliding_force.analysis.metrics import summary
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.viz.plots import overlay
"""),
    code("""
scenario = paper_wall()
scales = [0.75, 1.0, 1.25]
results = []
for s in scales:
    controller = CartesianSlidingPD(scaled_link_lengths(scenario.robot, s), scenario.surface, scenario.reference)
    results.append(simulate(scenario, controller, duration=1.0, on_failure="return"))
print(f"{'scale':>6} {'status':>8} {'tangential RMS [m]':>19} {'to 1 mm [s]':>12} {'force RMS [N]':>14}")
for s, r in zip(scales, results):
    m = summary(r, t_from=0.5)
    print(f"{s:6.2f} {m['status']:>8} {m['tangential_rms_m']:19.3g} {m['time_to_1mm_s']:12.3g} "
          f"{m['force_rms_N']:14.3g}")
"""),
    md("Tangential error, force error and the first joint torque of each run:"),
    code("overlay(results, [f'links x {s:g}' for s in scales], title='Paper wall task, 1 s');"),
    code("""
fig, ax = plt.subplots(figsize=(6, 3.5))
rms = [summary(r, t_from=0.5)["tangential_rms_m"] for r in results]
ax.semilogy(scales, np.maximum(rms, 1e-12), "o-")
ax.set_xlabel("link scale s in Ĵ")
ax.set_ylabel("tangential RMS over [0.5, 1] s [m]")
ax.grid(True, which="both", alpha=0.3)
fig.tight_layout()
"""),
]

ANY_URDF = [
    md("""
# Any URDF arm: the paper's arm on a floor, task axes `zx`

`RobotModel.from_urdf(path, frame, axes)` takes any fixed-base URDF, the name of the
task frame and the world axes of the task coordinates. Here the paper's URDF is loaded
again with the axes in the order `(z, x)`, and the task is a different one: slide along
the floor `z = −0.2 m`, pressing `15 + 5 sin(3 t)` N. Surfaces, paths and forces are
given in those task coordinates.
"""),
    code("""
%matplotlib inline
import numpy as np

from sliding_force import (CartesianSlidingPD, FrameNotFound, Plane, Reference, RobotModel, Scenario,
                           SinusoidalForce, SinusoidalPath, simulate)
from sliding_force.analysis.metrics import summary
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.task.scenario import urdf_path
from sliding_force.viz.plots import cartesian_errors, contact_force
"""),
    code("""
path = urdf_path("paper_2dof")        # any .urdf file works here
robot = RobotModel.from_urdf(path, frame="tip", axes="zx")
print(robot.name, "n =", robot.nv, "task axes", robot.axes_names)
try:
    RobotModel.from_urdf(path, frame="gripper", axes="zx")
except FrameNotFound as exc:          # a wrong frame name lists the frames the URDF has
    print(exc)
"""),
    code("""
floor = Plane(point=[-0.2, 0.45], normal=[1.0, 0.0])     # (z, x): free space is z > -0.2
reference = Reference(
    SinusoidalPath(center=np.array([-0.2, 0.45]), direction=np.array([0.0, 1.0]), amplitude=0.08, omega=2.0),
    SinusoidalForce(15.0, 5.0, 3.0),
)
q0 = robot.inverse_kinematics(np.array([-0.2, 0.46]), np.array([0.5, -1.9]))   # 10 mm off the path, on the floor
scenario = Scenario("paper_arm_floor", robot, floor, reference, q0, np.zeros(robot.nv), duration=1.0)
controller = CartesianSlidingPD(scaled_link_lengths(robot, 1.25), floor, reference)
result = simulate(scenario, controller)
m = summary(result, t_from=0.5)
print(result.status, {k: float(f"{m[k]:.3g}") for k in ("tangential_rms_m", "force_rms_N", "min_lambda_N")})
"""),
    code("cartesian_errors(result, title='Paper arm on the floor: errors (z, x)');"),
    code("contact_force(result, title='Paper arm on the floor: force');"),
    code("""
from sliding_force.viz import Frames, Viewer, notebook_html

notebook_html(Viewer(robot, floor, live=False).animation_html(Frames.from_result(result)), height=380)
"""),
]

REAL_ARM = [
    md("""
# A real arm's task: the tool held on the normal, on a plant with friction, noise and delay

Two options of a run's recipe beyond the paper's position task:

* `[orientation]`: the tool axis held along the surface normal while the UR5 traces a latitude
  circle on a sphere (`ur5_sphere_tool`), with `Ĵ`'s links 25 % too long and its joint frames
  tilted 5° (so the angular rows of `Ĵ` are wrong too);
* `[plant]` and `[sensor]`: the paper's task sampled at 1 ms with joint friction, a noisy,
  filtered force sensor and one sample of measurement delay, with the paper's gains and with
  gains tuned for that plant.
"""),
    code("""
%matplotlib inline
from sliding_force.analysis.metrics import summary
from sliding_force.recipe import Recipe
from sliding_force.viz.plots import contact_force, orientation_error
"""),
    code("""
tool = Recipe.from_file("ur5_sphere_tool").with_overrides({"sim.duration": 2.0, "estimate.axis_tilt_deg": 5.0})
print(tool.estimate.label(), "|", tool.orientation.task, "axis, target", tool.orientation.target)
result = tool.run()
m = summary(result)
print(result.status, {k: float(f"{m[k]:.3g}") for k in ("tangential_rms_m", "force_rms_N", "orientation_rms_deg",
                                                         "orientation_peak_deg")})
"""),
    code("orientation_error(result, title='UR5 on the sphere: tool axis against the normal');"),
    code("""
from sliding_force.viz import Frames, Viewer, notebook_html

built = tool.build()
notebook_html(Viewer(built.scenario.robot, built.scenario.surface, live=False).animation_html(
    Frames.from_result(result)), height=380)
"""),
    md("""
## The paper's task on a plant like a real arm

Joint friction (viscous and smoothed Coulomb), a 0.2 N force sensor behind a 200 Hz
second-order filter, and one sample of measurement delay, sampled at 1 ms
(`docs/realism.md` has every effect alone and together).
"""),
    code("""
real = {"sim.control": "sampled", "sim.period": 1e-3, "sim.duration": 2.0,
        "controller.switching": "tanh", "controller.eps_p": 0.01, "controller.eps_f": 0.01,
        "plant.friction": "given", "plant.viscous": [1.0, 0.5], "plant.coulomb": [2.0, 1.0],
        "sensor.force_noise": 0.2, "sensor.force_filter": 2, "sensor.force_cutoff": 200.0,
        "sensor.measurement_delay": 1}
paper = Recipe.from_file("paper").with_overrides(real)
tuned = Recipe.from_file("../sims/realism/real_arm_gains.toml").with_overrides(real)
for label, recipe in (("paper gains", paper), ("tuned for this plant", tuned)):
    r = recipe.run()   # a run that loses contact returns with its cause in r.status
    s = summary(r)
    print(f"{label:22s} {r.status:40s} force RMS {s['force_rms_N']:.3g} N, tangential RMS {s['tangential_rms_m']:.3g} m")
contact_force(r, title='Paper task, real-arm plant, tuned gains');
"""),
]


PLAYGROUND = [
    md("""
# The playground in a notebook

`sliding-force play` serves one page (Meshcat's viewer of the arm beside a control panel and live
plots) and runs the recipe's session paced to wall time. The same playground runs inside a notebook:
`Playground.start()` serves it from this kernel (on 127.0.0.1) and `iframe()` shows the page below.
Every control sets a recipe key; the page and this notebook steer the same run. (In a stored copy of
this notebook the frame is empty: its server stopped with the kernel.)
"""),
    code("""
%matplotlib inline
import tempfile
from pathlib import Path

from sliding_force.recipe import Recipe
from sliding_force.viz.playground import Playground

out = Path(tempfile.mkdtemp())
pg = Playground(Recipe.from_file("paper").with_overrides({"controller.switching": "tanh"}), out=out, rtf=2.0)
print(pg.start())
pg.iframe(height=720)
"""),
    md("""
Steer it from here as the page does: a step of the desired force to 30 N (with no oscillation),
a 40 N push along the wall, then save the run folder (its recipe holds the changes as events).
"""),
    code("""
r = pg.runner
r.wait_until(0.5)
pg.command({"op": "set", "key": "scenario.force.amplitude", "value": 0}, wait=True)
pg.command({"op": "set", "key": "scenario.force.mean", "value": 30}, wait=True)
t_step = r.session.t
r.wait_until(t_step + 0.6)
pg.command({"op": "push", "magnitude": 40, "direction": 90, "duration": 0.05}, wait=True)
r.wait_until(r.session.t + 0.6)
pg.command({"op": "save", "name": "steered"}, wait=True)
pg.stop()
print("events:", [(round(e.t, 3), e.key) for e in r.session.events])
print("saved:", r.saves[-1])
"""),
    code("""
from sliding_force.io import load_run
from sliding_force.viz.plots import contact_force

saved = load_run(r.saves[-1])
rerun = Recipe.from_file(Path(r.saves[-1]) / "recipe.toml").run()   # the same run, bit for bit
print("rerun identical:", (rerun.lam == saved.lam).all())
contact_force(rerun, title="Steered in the playground: force step to 30 N, then a push");
"""),
]


#: Stored without outputs: the playground's page is served by the kernel that ran it (in a stored copy its
#: frame would be empty, and its printed save folder a temporary one).
UNEXECUTED = {"playground.ipynb"}

NOTEBOOKS = {
    "paper_reproduction.ipynb": PAPER,
    "uncertainty_study.ipynb": UNCERTAINTY,
    "any_urdf.ipynb": ANY_URDF,
    "real_arm_and_tool.ipynb": REAL_ARM,
    "playground.ipynb": PLAYGROUND,
}


#: An output larger than this [characters] is not stored as it is (the viewer's page is a few MB).
MAX_OUTPUT_CHARS = 200_000


def _viewer_png(html: str) -> str | None:
    """A base64 PNG screenshot of the viewer page embedded in ``html`` (an iframe's ``srcdoc``), or ``None``."""
    import html as _html
    import re

    from sliding_force.viz import find_chromium, screenshot

    m = re.search(r'srcdoc="(.*?)"', html, flags=re.S)
    if find_chromium() is None or m is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "viewer.html"
        page.write_text(_html.unescape(m.group(1)))
        try:
            png = screenshot(page.as_uri(), Path(tmp) / "viewer.png", size=(720, 400), timeout=300.0)
        except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:  # a busy machine: store the note alone
            print(f"no screenshot of the viewer: {exc}")
            return None
        return base64.b64encode(png.read_bytes()).decode()


def _small_outputs(nb) -> None:
    """Replace each large output (the viewer's page) by a screenshot and a one-line note; drop timings."""
    for cell in nb.cells:
        cell.get("metadata", {}).pop("execution", None)
        if cell.cell_type != "code":
            continue
        outputs = []
        for out in cell.get("outputs", []):
            html = out.get("data", {}).get("text/html", "")
            if "MeshCat.Viewer" in html and len(html) > MAX_OUTPUT_CHARS:
                note = (f"The 3-D replay (a Meshcat page, {len(html) / 1e6:.1f} MB) is not stored: run the cell to "
                        "see it, or write it with <code>sliding-force view RUN_DIR --html run.html</code>.")
                png = _viewer_png(html)
                if png is not None:
                    outputs.append(nbformat.v4.new_output("display_data", data={
                        "image/png": png, "text/plain": "a screenshot of the 3-D replay"}))
                outputs.append(nbformat.v4.new_output("display_data", data={
                    "text/html": f"<p><i>{note}</i></p>", "text/plain": note}))
                continue
            outputs.append(out)
        cell["outputs"] = outputs


def _keep_cell_ids(nb, path: Path) -> None:
    """Give each cell the id of its counterpart in the stored notebook, so that a rewrite's diff shows what
    changed, not a new random id per cell (nbformat draws one for every new cell).

    Counterparts: the same cell (type and source), or a cell of the same type in the place of an edited one.
    """
    import difflib

    if not path.exists():
        return
    stored = nbformat.read(path, as_version=4).cells
    ops = difflib.SequenceMatcher(a=[(c.cell_type, c.source) for c in stored],
                                  b=[(c.cell_type, c.source) for c in nb.cells], autojunk=False).get_opcodes()
    for tag, i1, i2, j1, j2 in ops:
        if tag in ("equal", "replace"):
            olds = list(stored[i1:i2])
            for cell in nb.cells[j1:j2]:  # in order, the next unused stored cell of the same type
                old = next((c for c in olds if c.cell_type == cell.cell_type), None)
                if old is not None:
                    olds.remove(old)
                    if "id" in old:
                        cell["id"] = old["id"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-execute", action="store_true", help="write the notebooks without running them")
    ap.add_argument("--only", nargs="*", default=None, help="these notebooks only (file names)")
    args = ap.parse_args()
    for name, cells in NOTEBOOKS.items():
        if args.only and name not in args.only:
            continue
        nb = new_notebook(cells=copy.deepcopy(cells), metadata={
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python"},
        })
        _keep_cell_ids(nb, HERE / name)
        execute = not args.no_execute and name not in UNEXECUTED
        if execute:
            import nbclient

            # coalesce_streams: one output per stream, however the kernel's messages were timed
            nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", coalesce_streams=True,
                                    resources={"metadata": {"path": str(HERE)}}).execute()
            _small_outputs(nb)
        nbformat.validate(nb)
        nbformat.write(nb, HERE / name)
        size = (HERE / name).stat().st_size
        print(f"wrote {HERE / name} ({'executed, ' if execute else ''}{size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
