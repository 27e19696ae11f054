"""Wall-time cost of the live viewer on the paper's run (public API only).

    python sims/viewer_overhead.py [--duration 0.5] [--repeats 3] [--fps 25]

Runs the paper's wall task plain and watched by a LiveView (alternating), and
prints the median wall times and the frames drawn.
"""

import argparse
import statistics

from sliding_force.controllers import CartesianSlidingPD
from sliding_force.model.uncertainty import scaled_link_lengths
from sliding_force.sim.simulator import simulate
from sliding_force.task.scenario import paper_wall
from sliding_force.viz import Frames, LiveView, Viewer, watch

p = argparse.ArgumentParser()
p.add_argument("--duration", type=float, default=0.5)
p.add_argument("--repeats", type=int, default=3)
p.add_argument("--fps", type=float, default=15.0)
p.add_argument("--foreground", action="store_true", help="draw in the simulation's thread")
args = p.parse_args()

sc = paper_wall()
viewer = Viewer(sc.robot, sc.surface, live=True)
first = simulate(sc, CartesianSlidingPD(scaled_link_lengths(sc.robot, 1.25), sc.surface, sc.reference), duration=0.01)
viewer.draw(Frames.from_result(first))
plain, watched, drawn, drawing = [], [], [], []
for _ in range(args.repeats):
    ctrl = CartesianSlidingPD(scaled_link_lengths(sc.robot, 1.25), sc.surface, sc.reference)
    plain.append(simulate(sc, ctrl, duration=args.duration).wall_time_s)
    live = LiveView(viewer, fps=args.fps, background=not args.foreground)
    ctrl = CartesianSlidingPD(scaled_link_lengths(sc.robot, 1.25), sc.surface, sc.reference)
    watched.append(simulate(sc, watch(ctrl, live), duration=args.duration).wall_time_s)
    live.close()
    drawn.append(live.frames_drawn)
    drawing.append(live.time_drawing_s)
a, b = statistics.median(plain), statistics.median(watched)
print(f"plain   {a:.3f} s wall for {args.duration} s simulated "
      f"(median of {args.repeats}: {[round(x, 3) for x in plain]})")
print(f"watched {b:.3f} s wall ({[round(x, 3) for x in watched]}), frames drawn {drawn}, "
      f"time drawing {[round(x, 3) for x in drawing]} s")
where = "in the simulation's thread" if args.foreground else "in the drawing thread, beside the simulation"
print(f"overhead {100 * (b / a - 1):+.1f} % (median); sending frames took {statistics.median(drawing):.3f} s {where}")
