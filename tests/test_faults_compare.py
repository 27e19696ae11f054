"""``compare`` stopped midway keeps every run it finished, and the same command resumes it; a killed worker's
run runs again (the sweep's pool: sliding_force/experiments/_pool.py)."""

import os
import signal

import pytest
from faults import cli, kill_a_worker, spawn, wait_for_line

from sliding_force.experiments import compare as compare_module
from sliding_force.experiments._pool import MAX_ATTEMPTS
from sliding_force.experiments.compare import read_csv

ARGS = ["--duration", "0.3", "--cases", "exact_cont,jhat1.25_1ms", "--controllers", "sliding_pd_task,hybrid,impedance",
        "--no-figures"]


@pytest.mark.slow
def test_an_interrupted_compare_keeps_its_runs_and_resumes(tmp_path):
    out = tmp_path / "c"
    proc = spawn(["compare", "--out", out, *ARGS])
    try:
        wait_for_line(proc.stdout, "sliding_pd_task")  # the first run is done (and written)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    kept = read_csv(out / "comparison.csv")
    kept_lines = (out / "comparison.csv").read_text().splitlines()[1:]
    assert 1 <= len(kept) < 6
    assert f"interrupted: {len(kept)} runs are in {out}/comparison.csv; the same command resumes" in err
    assert (out / "comparison.md").is_file()
    done = cli(["compare", "--out", out, *ARGS])
    assert done.returncode == 0, done.stderr
    assert f"resuming: {len(kept)} of 6 runs are in {out}/comparison.csv" in done.stdout
    assert sum(line.startswith(("exact_cont", "jhat1.25_1ms")) for line in done.stdout.splitlines()) == 6 - len(kept)
    rows = read_csv(out / "comparison.csv")
    assert [(r.case, r.controller) for r in rows] == [(c, k) for c in ("exact_cont", "jhat1.25_1ms")
                                                      for k in ("sliding_pd_task", "hybrid", "impedance")]
    final = (out / "comparison.csv").read_text().splitlines()
    assert all(line in final for line in kept_lines)  # the kept rows as they were (not rerun: wall times differ)


def test_a_folder_with_another_comparison_is_refused(tmp_path, capsys):
    from faults import refused

    from sliding_force.cli import main

    out = tmp_path / "c"
    one = ["--cases", "exact_cont", "--controllers", "sliding_pd_task", "--no-figures", "--quiet"]
    assert main(["compare", "--out", str(out), "--duration", "0.1", *one]) == 0
    refused(capsys, ["compare", "--out", out, "--duration", "0.2", *one],
            "holds a comparison with other settings")


def test_a_comparison_csv_of_another_version_is_refused_naming_its_columns(tmp_path, capsys):
    """A table whose columns are not this version's (here: one dropped, one renamed) is refused on resume with
    the columns named (it used to say "cannot be read back ('old_name')", a bare KeyError), and read_csv names
    a line with a missing field."""
    import csv

    from faults import refused

    from sliding_force.cli import main

    out = tmp_path / "c"
    one = ["--duration", "0.1", "--cases", "exact_cont", "--controllers", "sliding_pd_task", "--no-figures", "--quiet"]
    assert main(["compare", "--out", str(out), *one]) == 0
    table = out / "comparison.csv"
    with table.open(newline="") as fh:
        lines = list(csv.reader(fh))
    header = lines[0]
    assert read_csv(table)[0].controller == "sliding_pd_task"
    old = [[v for k, v in zip(header, line) if k != "wall_time_s"] for line in lines]
    old[0] = ["us_per_eval" if k == "us_per_call" else k for k in old[0]]
    with table.open("w", newline="") as fh:
        csv.writer(fh).writerows(old)
    line = refused(capsys, ["compare", "--out", out, *one], "cannot be read back")
    assert "missing: us_per_call, wall_time_s; unexpected: us_per_eval" in line
    with table.open("w", newline="") as fh:
        csv.writer(fh).writerows([header, lines[1][:-1]])
    with pytest.raises(ValueError, match="line 2: 23 fields, the header has 24"):
        read_csv(table)


@pytest.mark.slow
def test_a_killed_compare_worker_is_noticed_and_its_run_runs_again(tmp_path):
    # 12 continuous runs of 5 s (about 0.5 s each) on 2 workers: the workers are busy for a few seconds.
    cases, controllers = ("exact_cont", "jhat1.25_cont"), ("sliding_pd_task", "sliding_pd_joint", "hybrid",
                                                           "impedance", "computed_torque", "first_order_smc")
    out = tmp_path / "c"
    code, victim, stdout, err, seen = kill_a_worker(["compare", "--out", out, "--duration", "5", "--cases",
                                                     ",".join(cases), "--controllers", ",".join(controllers),
                                                     "--no-figures", "--workers", "2"])
    assert code == 0, err
    assert "Traceback" not in err
    assert f"a compare worker (pid {victim}) died (killed by SIGKILL)" in err, (seen, stdout, err)  # in a run or between
    rows = read_csv(out / "comparison.csv")
    assert [(r.case, r.controller) for r in rows] == [(c, k) for c in cases for k in controllers]  # every run, once
    assert not any(r.status.startswith("error") for r in rows)
    assert "(12 runs)" in stdout


def _kill_own_worker_for(controller):
    real = compare_module.run_case

    def run_case(spec, case, **kw):
        if spec.name == controller:
            os.kill(os.getpid(), signal.SIGKILL)  # as a segfault or the OOM killer would
        return real(spec, case, **kw)

    return run_case


@pytest.mark.slow
def test_a_run_that_kills_its_compare_worker_every_time_becomes_an_error_row(tmp_path, monkeypatch):
    from sliding_force.errors import WorkerLost

    monkeypatch.setattr(compare_module, "run_case", _kill_own_worker_for("hybrid"))  # the pool forks: workers see it
    controllers = ["sliding_pd_task", "hybrid", "impedance"]
    with pytest.warns(WorkerLost) as caught:
        rows = compare_module.run_comparison(tmp_path / "c", duration=0.3, cases=["exact_cont"],
                                             controllers=controllers, workers=2)
    assert [r.controller for r in rows] == controllers
    bad = rows[1]
    assert bad.status == (f"error: WorkerDied: the worker process running this run died {MAX_ATTEMPTS} times "
                          "(last: killed by SIGKILL)")
    assert bad.simulated_s == 0.0 and all(x != x for x in (bad.tangential_rms_m, bad.force_rms_N))  # NaN: no run
    assert all(r.status == "ok" for r in (rows[0], rows[2]))
    assert sum("a compare worker" in str(w.message) and "died" in str(w.message) for w in caught) == MAX_ATTEMPTS
    table = (tmp_path / "c" / "comparison.md").read_text()
    assert "| exact_cont | hybrid | stopped at 0 s: error: WorkerDied: the worker process running this run died" in table
    assert (tmp_path / "c" / "overlay_exact_cont.png").is_file()  # drawn from the two runs that have a trace
    back = read_csv(tmp_path / "c" / "comparison.csv")
    assert [(r.controller, r.status) for r in back] == [(r.controller, r.status) for r in rows]  # read back as written
