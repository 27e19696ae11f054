"""The 5 s sampled paper run for instruction counts (callgrind repeats them exactly, under any load).

    # the engine's loop (extension built with -DSLIDING_FORCE_NOSTRIP=ON, symbols kept)
    valgrind --tool=callgrind --collect-atstart=no --toggle-collect='sf::Loop::advance*' \\
        python sims/callgrind_paper_run.py engine 1
    # the floor (sims/paper_floor.c): count with 0 and with 10 runs; per run = difference / 10
    valgrind --tool=callgrind python sims/callgrind_paper_run.py floor 0
    valgrind --tool=callgrind python sims/callgrind_paper_run.py floor 10

Both run ``paper_floor.paper_simulator()``: links ×1.25 in Ĵ, tanh (ε 0.01), sampled at 1 ms, RK4 1 ms.
``ur5_table N`` / ``panda_table N`` run the set-up of ``sims/bench_engine.py``'s MuJoCo ratio instead (the
scenario's recipe continuous at dt 0.1 ms, 2000 RK4 steps, the law and the KKT solve at every stage), N times:

    valgrind --tool=callgrind --collect-atstart=no --toggle-collect='sf::Loop::advance*' \
        python sims/callgrind_paper_run.py ur5_table 1
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import paper_floor  # noqa: E402


def main() -> None:
    which, runs = sys.argv[1], int(sys.argv[2])
    if which in ("ur5_table", "panda_table"):
        arm_run(which, runs)
        return
    paper, sim = paper_floor.paper_simulator()
    q, v = sim.consistent_state(paper.q0, paper.v0)
    if which == "floor":
        floor = paper_floor.PaperFloor(sim)
        floor.run(q, v, 5.0)
        for _ in range(runs):
            floor.again()
        return
    from sliding_force._core import engine
    from sliding_force.sim.engine_run import handles, run_config

    p, c, ref = handles(sim)
    cfg = run_config(sim, 5000, 0.0)
    for _ in range(runs):
        engine.run(p, c, ref, q, v, cfg)


def arm_run(name: str, runs: int, steps: int = 2000) -> None:
    import sliding_force as sf
    from sliding_force._core import engine
    from sliding_force.recipe import load_scenario_file
    from sliding_force.sim.engine_run import handles, run_config
    from sliding_force.task.scenario_file import shipped_scenario

    spec = load_scenario_file(shipped_scenario(name))
    sc = spec.scenario
    sim = sf.Simulator(sc.robot, sc.surface, spec.make_controller(estimate=spec.estimate.copy()), sc.reference,
                       dt=1e-4)
    q, v = sim.consistent_state(sc.q0, sc.v0)
    p, c, ref = handles(sim)
    cfg = run_config(sim, steps, 0.0)
    for _ in range(runs):
        engine.run(p, c, ref, q, v, cfg)


if __name__ == "__main__":
    main()
