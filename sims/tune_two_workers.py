"""Two worker processes on one SQLite study, one of them killed and restarted (docs/tuning.md, "Workers and resume").

Worker A starts the study (``sliding-force tune ... --workers 1 --no-check``);
worker B joins it with only the storage (``sliding-force tune --join --out DIR``),
as a second machine would with ``--storage URL``.  A is killed (SIGKILL) in
the middle of a trial and started again with the same command.  Prints who ran
which trial, the states, and whether the study reached its trials.

    python sims/tune_two_workers.py --out out/tune_two_workers
"""

from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

EXE = [str(Path(sys.executable).parent / "sliding-force")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/tune_two_workers"))
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--kill-after", type=float, default=10.0, help="seconds before worker A is killed")
    args = ap.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    cmd_a = EXE + ["tune", "--scenario", "paper_wall", "--set", "controller.switching=tanh", "--delta", "0.25",
                   "--train-seeds", "6", "--train-duration", "1.5", "--trials", str(args.trials), "--startup-trials", "6",
                   "--workers", "1", "--no-check", "--quiet", "--grace", "5", "--out", str(args.out)]
    cmd_b = EXE + ["tune", "--join", "--grace", "5", "--out", str(args.out)]
    print("A:", " ".join(["sliding-force"] + cmd_a[1:]))
    print("B:", " ".join(["sliding-force"] + cmd_b[1:]))
    t0 = time.time()
    a = subprocess.Popen(cmd_a, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    while not (args.out / "study.db").is_file():
        time.sleep(0.2)
    time.sleep(3.0)  # the spec is stored right after the file appears
    b = subprocess.Popen(cmd_b, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(args.kill_after)
    a.send_signal(signal.SIGKILL)
    a.wait()
    print(f"killed A after {time.time() - t0:.0f} s")
    a2 = subprocess.run(cmd_a, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out_b, _ = b.communicate()
    print(f"A restarted: exit {a2.returncode}; {a2.stdout.strip().splitlines()[-1] if a2.stdout.strip() else ''}")
    print(f"B: exit {b.returncode}; {out_b.strip().splitlines()[-1] if out_b.strip() else ''}")

    from sliding_force.experiments.tune import open_study, storage_url

    study, spec = open_study(storage_url(args.out))
    states = Counter(t.state.name for t in study.trials)
    workers = Counter(t.user_attrs.get("worker", "?") for t in study.trials if t.state.name == "COMPLETE")
    print(f"{len(study.trials)} trials: {dict(states)}; complete trials per worker (host:pid): {dict(workers)}")
    print(f"best score {study.best_value:.4g} (trial {study.best_trial.number}); "
          f"{'reached' if states['COMPLETE'] >= spec.n_trials else 'did NOT reach'} {spec.n_trials} complete trials; "
          f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
