import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sliding_force.experiments import sweep
from sliding_force.experiments.sweep import SweepSpec, load_spec, outcome, read_rows, run_one, run_sweep
from sliding_force.model.uncertainty import make_estimate, multiplicative, per_link_scales

WALL = ("wall_time_s", "wall_time_per_sim_s")

# Short runs: 1.05 s sampled at 1 ms, one RK4 step per sample (metrics over [1 s, 1.05 s]),
# over the shipped paper recipe.
SAMPLED = {"control": "sampled", "period": 1e-3, "dt": 1e-3, "switching": "tanh"}
SMALL = SweepSpec(
    name="small",
    base={**SAMPLED, "duration": 1.05, "uncertainty": "per_link", "gain_eps_p": 0.01, "gain_eps_f": 0.01},
    grid={"delta": [0.0, 0.3], "seed": [0, 1, 2]},
)


def strip(rows):
    return [{k: v for k, v in r.items() if k not in WALL} for r in rows]


def same_rows(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(strip(a), strip(b)):
        assert ra.keys() == rb.keys()
        for k in ra:
            va, vb = ra[k], rb[k]
            if isinstance(va, float) and math.isnan(va):
                assert isinstance(vb, float) and math.isnan(vb), k
            else:
                assert va == vb, (k, va, vb)


@pytest.fixture(scope="module")
def reference_rows(tmp_path_factory):
    return run_sweep(SMALL, tmp_path_factory.mktemp("ref"), workers=1, progress=False)


def test_grid_expands_in_order():
    runs = SMALL.runs()
    assert len(runs) == 6
    assert [(r["delta"], r["seed"]) for r in runs] == [(0.0, 0), (0.0, 1), (0.0, 2), (0.3, 0), (0.3, 1), (0.3, 2)]
    assert all(r["duration"] == 1.05 and r["control"] == "sampled" for r in runs)


def test_monte_carlo_is_reproducible():
    spec = SweepSpec(random={"gain_beta": ("uniform", 0.5, 4.0), "delta": ("choice", [0.1, 0.2])}, samples=5, seed=7)
    a, b = spec.runs(), spec.runs()
    assert a == b
    assert len({r["seed"] for r in a}) == 5
    assert all(0.5 <= r["gain_beta"] <= 4.0 for r in a)
    other = SweepSpec(random={"gain_beta": ("uniform", 0.5, 4.0)}, samples=5, seed=8).runs()
    assert [r["gain_beta"] for r in other] != [r["gain_beta"] for r in a]


def test_rows_hold_parameters_metrics_and_status(reference_rows):
    r = reference_rows[0]
    assert r["index"] == 0 and r["delta"] == 0.0 and r["seed"] == 0
    assert r["status"] == "ok" and r["cause"] == ""
    assert r["max_abs_phi_m"] < 1e-8
    assert outcome(r) == "converged"
    assert len(r["run_id"]) == 12


def test_local_pool_gives_the_same_rows(reference_rows, tmp_path):
    same_rows(run_sweep(SMALL, tmp_path, workers=2, progress=False), reference_rows)


def test_restart_skips_finished_runs_and_gives_the_same_table(reference_rows, tmp_path):
    first = run_sweep(SMALL, tmp_path, workers=1, progress=False, max_runs=2)
    assert len(first) == 2
    mtime_rows = {r["run_id"]: r["wall_time_s"] for r in first}
    full = run_sweep(SMALL, tmp_path, workers=2, progress=False)
    same_rows(full, reference_rows)
    for r in full:  # the first two were not run again
        if r["run_id"] in mtime_rows:
            assert r["wall_time_s"] == mtime_rows[r["run_id"]]


def test_killed_sweep_restarts_to_the_same_table(reference_rows, tmp_path):
    code = (
        f"import sys; sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
        "from test_sweep import SMALL\n"
        "from sliding_force.experiments.sweep import run_sweep\n"
        "from sliding_force.experiments.sweep_store import RowWriter\n"
        # The compiled engine finishes these six runs in milliseconds: hold each flushed chunk of
        # rows for a second, so that the kill lands between two chunks (the rows are unchanged).
        "import time; _write = RowWriter.write\n"
        "RowWriter.write = lambda self, rows: (_write(self, rows), time.sleep(1.0))[0]\n"
        f"run_sweep(SMALL, {str(tmp_path)!r}, workers=1, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    rows_file = tmp_path / "rows.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if rows_file.exists() and len(read_rows(tmp_path)) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(read_rows(tmp_path))
    assert 2 <= done < len(SMALL.runs())
    # A half-written last line, as a kill during a write leaves it.
    with rows_file.open("a") as fh:
        fh.write("999,deadbeef,paper_wall,per_")
    same_rows(run_sweep(SMALL, tmp_path, workers=2, progress=False), reference_rows)


def test_dask_cluster_gives_the_same_rows(reference_rows, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        rows = run_sweep(SMALL, tmp_path, scheduler=cluster.scheduler_address, progress=False)
    same_rows(rows, reference_rows)


def test_failures_are_rows_with_their_cause():
    diverged = run_one({"duration": 0.5, "period": 5e-3, "dt": 1e-3, "control": "sampled"})
    assert diverged["status"].startswith("contact lost") and "contact lost" in diverged["cause"]
    assert outcome(diverged) == "diverged"
    error = run_one({"duration": 0.5, "period": 1.5e-3, "dt": 1e-3, "control": "sampled"})
    assert error["status"] == "error" and "not a whole multiple" in error["cause"]
    assert math.isnan(error["force_rms_N"])


def test_out_folder_of_another_sweep_is_refused(reference_rows, tmp_path):
    run_sweep(SMALL, tmp_path, workers=1, progress=False, max_runs=1)
    other = SweepSpec(base={**SAMPLED, "duration": 1.05}, grid={"delta": [0.1]})
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(other, tmp_path, progress=False)


def test_load_spec(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[base]\nduration = 1.0\n[grid]\nseed = {range = 3}\nperiod = {linspace = [1e-4, 3e-4, 3]}\n')
    spec = load_spec(path)
    assert spec.name == "x" and len(spec.runs()) == 9
    assert spec.runs()[1]["period"] == pytest.approx(2e-4)


@pytest.mark.parametrize("text, message", [
    ("[grid]\nbogus = [1]\n", "unknown sweep parameter 'bogus'"),
    ("color = 3\n", "unknown top-level key 'color'"),
    ("[grid]\ndelta = 3\n", "must be a list"),
    ("[random]\ngain_beta = ['normal', 0, 1]\n", "uniform"),
    ("[base\n", "not valid TOML"),
])
def test_bad_specs(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_spec(path)


def test_shipped_specs_load():
    root = os.path.join(os.path.dirname(__file__), "..", "sims", "sweeps")
    assert len(load_spec(os.path.join(root, "paper_uncertainty.toml")).runs()) == 250
    assert len(load_spec(os.path.join(root, "sampling_map.toml")).runs()) == 40


def test_uncertainty_models_are_seeded(paper):
    a, b = per_link_scales(paper.robot, 0.25, 3), per_link_scales(paper.robot, 0.25, 3)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a - 1) <= 0.25) and not np.array_equal(a, per_link_scales(paper.robot, 0.25, 4))
    est = multiplicative(paper.robot, 0.2, seed=1)
    J = paper.robot.jacobian(paper.q0)
    assert np.linalg.norm(est.jacobian(paper.q0) @ np.linalg.inv(J) - np.eye(2), 2) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="unknown uncertainty model"):
        make_estimate(paper.robot, "gaussian")
    with pytest.raises(ValueError, match=r"in \[0, 1\)"):
        per_link_scales(paper.robot, 1.5, 0)


def test_report_writes_plots_and_worst_cases(reference_rows, tmp_path):
    from sliding_force.experiments.report import largest_converged_level, write_report

    run_sweep(SMALL, tmp_path, workers=1, progress=False)
    text = write_report(tmp_path)
    assert (tmp_path / "boxplots.png").stat().st_size > 1000
    assert (tmp_path / "stability_map.png").stat().st_size > 1000
    assert "sliding-force sweep-replay" in text
    assert largest_converged_level(read_rows(tmp_path), "delta") in (0.0, 0.3)
    assert sweep.ROWS_FILE == "rows.csv"
