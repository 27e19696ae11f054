"""Issue 11: nothing lost, nothing exposed.  Bad input, interruptions, two jobs at once, the viewer's socket.

Refusals are checked in-process through ``main`` (exit code 2 and one ``error:`` line); what only a
process shows (signals, exit codes 130/143, children outliving their parent, listening sockets, locks
between two processes) is checked on ``sliding-force`` run as a subprocess.
"""

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sliding_force.cli import main
from sliding_force.experiments.sweep import SweepSpec, outcome, read_rows, run_sweep
from sliding_force.experiments.sweep_store import RowWarning, format_value
from sliding_force.io import load_run

ROOT = Path(__file__).resolve().parents[1]
PAPER_URDF = (ROOT / "urdf" / "paper_2dof.urdf").read_text()
CLI = [sys.executable, "-c", "import sys; from sliding_force.cli import main; sys.exit(main())"]
QUICK = ["--duration", "0.02", "--quiet", "--no-figures"]
# 1.05 s sampled at 1 ms with one RK4 step per sample (0.15 s of wall time), converging: metrics over [1 s, 1.05 s].
SAMPLED_TOML = ('duration = 1.05\ncontrol = "sampled"\nperiod = 1e-3\ndt = 1e-3\nswitching = "tanh"\n'
                "gain_eps_p = 0.01\ngain_eps_f = 0.01")


def refused(capsys, argv, match):
    """``main(argv)`` refuses with exit code 2 and exactly one ``error:`` line matching ``match``."""
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("sliding-force: error: "), err
    assert match in lines[0], lines[0]
    return lines[0]


def spawn(args, **kw):
    return subprocess.Popen(CLI + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kw)


def wait_for_line(stream, text, timeout=60.0):
    """Read ``stream`` until a line containing ``text``; return the lines read."""
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(stream, selectors.EVENT_READ)
    seen, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sel.select(timeout=0.5):
            line = stream.readline()
            if not line:
                break
            seen.append(line)
            if text in line:
                return seen
    raise AssertionError(f"no line with {text!r} within {timeout} s; got {seen}")


def wait_gone(pids, timeout=10.0):
    psutil = pytest.importorskip("psutil")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        if not alive:
            return
        time.sleep(0.1)
    raise AssertionError(f"processes {alive} outlived their parent")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spec_file(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- 1. a typo in a sweep is refused before any run; a run that raises is an error row, apart ------


@pytest.mark.parametrize("entry, match", [
    ('switching = "tanhh"', "[base] switching = 'tanhh': controller.switching is 'tanhh'; choose one of sign"),
    ('scenario = "nosuch"', "[base] scenario = 'nosuch'"),
    ('uncertainty = "bogus"', "[base] uncertainty = 'bogus': estimate.model is 'bogus'"),
    ("duration = -1", "[base] duration = -1: sim.duration must be a finite number > 0"),
])
def test_a_typo_in_a_sweep_is_refused_before_any_run(tmp_path, capsys, entry, match):
    spec = spec_file(tmp_path, f"[base]\n{entry}\n[grid]\ndelta = [0.0]\n")
    refused(capsys, ["sweep", str(spec), "--out", str(tmp_path / "s"), "--quiet"], match)
    assert not (tmp_path / "s" / "rows.csv").exists()


def test_a_run_that_raises_is_an_error_row_reported_apart(tmp_path, capsys):
    # The second start is out of reach: it raises when the run is built, after the spec was accepted.
    spec = spec_file(tmp_path, f"[base]\n{SAMPLED_TOML}\n[grid]\n"
                               '"scenario.start.initial_error" = [[0.0, 0.01], [0.0, 5.0]]\n')
    out = tmp_path / "s"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "1 converged" in captured.out and "0 diverged, 1 error" in captured.out
    assert "raised an error" in captured.err
    rows = read_rows(out)
    assert [outcome(r) for r in rows] == ["converged", "error"]
    assert "UnreachableTarget" in rows[1]["cause"]
    assert main(["sweep-report", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "1 runs raised an error" in report and "UnreachableTarget" in report


# -- 2. two sweeps on one folder: one runs, one is refused, the table is exact ---------------------


def test_two_sweeps_on_one_folder(tmp_path):
    # The second sweep starts once the first holds the lock; 30 s runs (about 1 s each in the
    # compiled engine) keep the first one holding it while the second starts up (~1-2 s).
    spec = spec_file(tmp_path, "[base]\nduration = 30.0\n[grid]\ndelta = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]\n"
                               'uncertainty = ["per_link"]\n')
    out = tmp_path / "s"
    procs = [spawn(["sweep", spec, "--out", out, "--workers", "1", "--quiet"])]
    deadline = time.monotonic() + 60
    while not ((out / ".lock").exists() and "pid" in (out / ".lock").read_text()):
        assert procs[0].poll() is None and time.monotonic() < deadline, procs[0].communicate()
        time.sleep(0.02)
    procs.append(spawn(["sweep", spec, "--out", out, "--workers", "1", "--quiet"]))
    results = [p.communicate(timeout=180) + (p.returncode,) for p in procs]
    codes = sorted(r[2] for r in results)
    assert codes == [0, 2], results
    loser = next(r for r in results if r[2] == 2)
    assert "is in use by another sweep (pid" in loser[1] and "Traceback" not in loser[1]
    rows = read_rows(out)
    assert len(rows) == 6 and len({r["run_id"] for r in rows}) == 6
    assert (out / "rows.csv").read_text().count("\n") == 7  # the header and six rows, nothing appended twice
    assert json.loads((out / "spec.json").read_text())["run_ids"] == [r["run_id"] for r in rows]
    assert not list(out.glob(".*.tmp"))


# -- 3. rows round-trip NaN and inf; a torn or unparseable row is skipped with a warning and rerun ----


SMALL = SweepSpec(name="small", base={"duration": 0.02, "control": "sampled", "period": 1e-3, "dt": 1e-3},
                  grid={"delta": [0.0, 0.1, 0.2], "uncertainty": ["per_link"]})


def test_rows_round_trip_nan_and_inf_and_a_bad_row_is_rerun(tmp_path):
    assert [format_value(v) for v in (math.nan, math.inf, -math.inf, None)] == ["nan", "inf", "-inf", ""]
    out = tmp_path / "s"
    reference = run_sweep(SMALL, out, workers=1, progress=False)
    path = out / "rows.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    fields = next(__import__("csv").reader([lines[1]]))
    fields[header.index("force_rms_N")] = "nan"
    fields[header.index("min_lambda_N")] = "-inf"
    lines[1] = ",".join(fields)
    lines[2] = lines[2].replace(",", ",,", 3)  # unparseable: too many fields
    lines[3] = lines[3].split(",", 1)[0] + ",,,"  # garbage
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(RowWarning) as record:
        rows = read_rows(out)
    assert sorted(str(w.message).split(" line ")[1][:1] for w in record) == ["3", "4"]
    assert len(rows) == 1 and math.isnan(rows[0]["force_rms_N"]) and rows[0]["min_lambda_N"] == -math.inf
    with pytest.warns(RowWarning):
        again = run_sweep(SMALL, out, workers=1, progress=False)  # the two bad rows run again
    assert [r["run_id"] for r in again] == [r["run_id"] for r in reference]
    assert again[0]["min_lambda_N"] == -math.inf  # the kept row, as edited
    for a, b in zip(again[1:], reference[1:]):  # the rerun rows: the same runs again
        assert all(repr(a[k]) == repr(b[k]) for k in a if not k.startswith("wall_time")), (a, b)
    assert len(path.read_text().splitlines()) == 4  # the bad lines were dropped, not kept beside the new ones


# -- 4. the viewer listens on loopback only ---------------------------------------------------------


def listening(pid):
    psutil = pytest.importorskip("psutil")
    procs = [psutil.Process(pid)] + psutil.Process(pid).children(recursive=True)
    socks = []
    for p in procs:
        socks += [c for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    return procs, socks


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "paper"
    assert main(["paper", "--out", str(out), *QUICK]) == 0
    return out


@pytest.mark.parametrize("command", ["view", "paper"])
def test_viewer_listens_on_loopback_only_and_its_server_dies_with_it(saved_run, tmp_path, command):
    pytest.importorskip("meshcat")
    args = ["view", saved_run] if command == "view" else ["paper", "--view", "--out", tmp_path / "p", *QUICK]
    proc = spawn(args)
    try:
        wait_for_line(proc.stdout, "waiting for a browser")
        procs, socks = listening(proc.pid)
        assert len(procs) >= 2 and len(socks) >= 2  # our process and the Meshcat server: web and ZeroMQ
        assert {c.laddr.ip for c in socks} <= {"127.0.0.1", "::1"}, socks
        children = [p.pid for p in procs[1:]]
        if command == "view":
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(timeout=30) == 143
        else:
            proc.kill()  # kill -9: the server still dies with its parent
            proc.wait(timeout=30)
        wait_gone(children)
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()


def test_host_widens_the_viewer_with_a_warning(capsys):
    from sliding_force.cli.common import warn_if_exposed
    from sliding_force.viz.server import is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("::1") and not is_loopback("0.0.0.0")
    warn_if_exposed("0.0.0.0")
    assert "warning: the viewer listens on 0.0.0.0" in capsys.readouterr().err


# -- 5, 6. output folders checked first, files atomic, a folder holding a run refused ---------------


def test_bad_out_folders_are_refused_before_the_run(tmp_path, capsys):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    refused(capsys, ["paper", "--out", str(a_file), *QUICK], "is a file, not a folder")
    refused(capsys, ["paper", "--out", str(a_file / "sub"), *QUICK], f"{a_file} is a file")
    if os.path.isdir("/sys"):
        refused(capsys, ["paper", "--out", "/sys/sliding-force-test", *QUICK], "cannot be written")


def test_a_write_error_names_the_file_and_keeps_what_was_written(tmp_path, capsys, monkeypatch):
    from sliding_force.sim.result import SimulationResult

    def full(self, fh):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(SimulationResult, "write_csv", full)
    out = tmp_path / "run"
    line = refused(capsys, ["paper", "--out", str(out), *QUICK], "trajectory.csv: No space left on device")
    assert "kept" in line
    assert load_run(out).status == "ok" and (out / "metrics.json").is_file()
    assert not (out / "trajectory.csv").exists() and not list(out.glob(".*tmp"))


def test_a_second_run_into_one_folder_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["paper", "--out", str(out), "--duration", "0.02", "--quiet"]) == 0
    assert (out / "fig1_cartesian_errors.png").is_file()
    refused(capsys, ["paper", "--out", str(out), *QUICK], "holds another run")
    assert main(["paper", "--out", str(out), "--overwrite", *QUICK, "--uncertainty", "0"]) == 0
    assert not list(out.glob("*.png"))  # the old figures went with the old run
    assert load_run(out).recipe.estimate.scale == 1.0  # the new run, not the old one (x1.25)


# -- 7. Ctrl-C and SIGTERM keep the partial run; children die with their parent ---------------------


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_is_saved(tmp_path, sig, code):
    out = tmp_path / "run"
    proc = spawn(["run", "--scenario", "paper", "--out", out, "--duration", "60", "--no-figures"])
    wait_for_line(proc.stderr, "work:")
    time.sleep(1.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "partial run" in err
    result = load_run(out)
    assert result.status == "interrupted" and 0 < result.t[-1] < 60
    assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_sweep_takes_its_workers_with_it(tmp_path, sig):
    psutil = pytest.importorskip("psutil")
    # 20 s runs (about 1 s each in the compiled engine): the sweep is still running when it is killed.
    spec = spec_file(tmp_path, '[base]\nduration = 20.0\nuncertainty = "per_link"\n[grid]\ndelta = [0.0, 0.1, 0.2, 0.3]\n')
    proc = spawn(["sweep", spec, "--out", tmp_path / "s", "--workers", "2", "--quiet"])
    try:
        deadline = time.monotonic() + 60
        while len(psutil.Process(proc.pid).children()) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
        assert len(workers) >= 2
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
        wait_gone(workers)  # SIGKILL: the kernel's parent-death signal; SIGTERM: the sweep ends its pool
        if sig == signal.SIGTERM:
            assert proc.returncode == 143 and "the same command resumes" in err and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_the_simulator_returns_the_partial_result_on_interrupt(paper):
    from sliding_force.errors import SimulationInterrupted
    from sliding_force.recipe import paper_controller
    from sliding_force.sim.simulator import Simulator

    calls = []

    def observer(t, q, lam, X):
        calls.append(t)
        if len(calls) == 5:
            raise KeyboardInterrupt

    sim = Simulator(paper.robot, paper.surface, paper_controller(paper), paper.reference, observer=observer)
    with pytest.raises(SimulationInterrupted, match="interrupted at t = 0.004") as info:
        sim.run(paper.q0, paper.v0, 1.0, on_failure="return")
    assert info.value.result.status == "interrupted" and len(info.value.result.t) == 5


# -- 8. values that should be refused, one line each -------------------------------------------------


def urdf(tmp_path, old, new):
    path = tmp_path / "arm.urdf"
    text = PAPER_URDF.replace(old, new, 1)
    assert text != PAPER_URDF
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("extra, match", [
    (["--set", "sim.duration=inf"], "sim.duration must be a finite number > 0"),
    (["--control", "sampled", "--set", "sim.period=inf"], "sim.period must be a finite number > 0"),
    (["--set", "controller.Kd=nan"], "controller.Kd [N·m·s/rad] must be finite and >= 0; got nan"),
    (["--set", "controller.beta=inf"], "controller.beta [(rad/s)/(N·s)] must be finite and >= 0"),
    (["--set", "controller.alpha=-1"], "controller.alpha [1/s] must be finite and >= 0; got -1"),
    (["--set", "scenario.force.mean=nan"], "[force].mean must be a finite number; got nan"),
    (["--set", "scenario.robot.axes=xyz"], "the arm has 2 joints but the task has 3 axes"),
    (["--set", "controller.bogus=1"], "controller 'sliding_pd' has the gains alpha"),
])
def test_bad_values_are_refused(tmp_path, capsys, extra, match):
    refused(capsys, ["run", "--scenario", "paper", "--out", str(tmp_path / "o"), *QUICK, *extra], match)
    assert not (tmp_path / "o" / "result.npz").exists()


@pytest.mark.parametrize("old, new, match", [
    ('<mass value="8.3"/>', '<mass value="-8.3"/>', "has mass -8.3 kg; a moving body needs a finite mass > 0"),
    ('<mass value="5.0"/>', '<mass value="0"/>', "joint 'joint2' (links link2, tip) has mass 0 kg"),
    ('izz="0.025"', 'izz="0.03"', "principal moments of inertia 0.0001, 0.025, 0.03"),
    ('iyy="0.008"', 'iyy="-0.008"', "a rigid body's are >= 0"),
])
def test_impossible_masses_and_inertias_are_refused(tmp_path, capsys, old, new, match):
    refused(capsys, ["run", "--scenario", "paper", "--set", f"scenario.robot.urdf={urdf(tmp_path, old, new)}",
                     "--out", str(tmp_path / "o"), *QUICK], match)


def test_a_one_joint_arm_is_refused(tmp_path, capsys):
    one = tmp_path / "one.urdf"
    one.write_text('<robot name="one"><link name="base"/><link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" '
                   'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link><link name="tip"/>'
                   '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>'
                   '<limit lower="-3" upper="3" effort="100" velocity="10"/></joint><joint name="jt" type="fixed">'
                   '<parent link="l1"/><child link="tip"/><origin xyz="0.5 0 0"/></joint></robot>')
    refused(capsys, ["run", "--urdf", str(one), "--frame", "tip", "--axes", "xz", "--surface",
                     "plane:point=0.45,0;normal=1,0", "--path", "line:center=0.45,0;direction=0,1;amplitude=0.1;omega=2",
                     "--force", "20", "--out", str(tmp_path / "o"), *QUICK], "the arm has 1 joint but the task has 2 axes")


@pytest.mark.parametrize("argv", [["--eps-p", "inf"], ["--duration", "inf"], ["--period", "nan"]])
def test_non_finite_options_are_refused_by_the_parser(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(["paper", "--out", str(tmp_path), *argv])
    assert info.value.code == 2 and "must be a finite number > 0" in capsys.readouterr().err


@pytest.mark.parametrize("text, match", [
    ("[grid]\ndelta = []\n", "[grid] delta is empty"),
    ("samples = 3\n[random]\ndelta = ['loguniform', -0.1, 0.3]\n", "a loguniform needs bounds > 0"),
    ("samples = 3\n[random]\ndelta = ['uniform', 0.3, 0.1]\n", "finite lo <= hi"),
    ("[grid]\nseed = {range = 1e12}\n", "N must be a whole number from 1 to 1000000"),
    ("[grid]\ndelta = [0.1, nan]\n", "[grid] delta = nan: nan is not a value"),
    ('[base]\n"controller.bogus" = 1\n', "[base] controller.bogus = 1: unknown recipe key"),
    ('[grid]\n"scenario.surface" = ["plane"]\n', "[grid] scenario.surface = 'plane'"),
])
def test_bad_sweep_values_are_refused(tmp_path, capsys, text, match):
    refused(capsys, ["sweep", str(spec_file(tmp_path, text)), "--out", str(tmp_path / "s"), "--quiet"], match)


@pytest.mark.parametrize("change, match", [
    ({"surface": "plane"}, "[surface] must be a table; got 'plane'"),
    ({"controller": {"alphaa": 20.0}}, "controller 'sliding_pd' has no gain 'alphaa'"),
])
def test_bad_scenario_tables_are_refused(tmp_path, capsys, change, match):
    import tomllib

    from sliding_force.io import write_toml

    data = tomllib.loads((ROOT / "urdf" / "paper.toml").read_text())
    data.update(change)
    path = tmp_path / "scenario.toml"
    write_toml(data, path)
    refused(capsys, ["run", "--scenario", str(path), "--out", str(tmp_path / "o"), *QUICK], match)


# -- 9. work estimated before anything starts; memory grows with the log -----------------------------


@pytest.mark.parametrize("argv", [["--duration", "1e5"], ["--dt", "1e-9"]])
def test_a_run_that_cannot_finish_is_refused(tmp_path, capsys, argv):
    t0 = time.perf_counter()
    refused(capsys, ["paper", "--out", str(tmp_path / "o"), "--quiet", *argv], "pass --yes to run it anyway")
    assert time.perf_counter() - t0 < 10


def test_a_million_run_grid_is_refused_at_once(tmp_path, capsys):
    spec = spec_file(tmp_path, "[grid]\nseed = {range = 1000}\ndelta = {linspace = [0, 0.5, 1000]}\n"
                               'uncertainty = ["per_link"]\n')
    t0 = time.perf_counter()
    line = refused(capsys, ["sweep", str(spec), "--out", str(tmp_path / "s")], "x 1000000 runs")
    assert "--yes" in line and time.perf_counter() - t0 < 10


def test_the_log_grows_instead_of_being_preallocated(paper):
    from sliding_force.sim.result import ResultLog

    log = ResultLog(10**12, paper.robot, paper.surface, 4)  # duration 1e9 s at 1 ms: would be terabytes
    assert log.t.nbytes <= 4096 * 8
    from sliding_force.recipe import paper_controller
    from sliding_force.sim.simulator import simulate

    a = simulate(paper, paper_controller(paper), duration=5e-3, output_period=1e-4)
    assert len(a.t) == 51 and np.all(np.diff(a.t) > 0)


# -- 10. nothing waits forever ----------------------------------------------------------------------


def test_a_zmq_url_with_no_server_times_out(saved_run, capsys):
    pytest.importorskip("meshcat")
    t0 = time.perf_counter()
    refused(capsys, ["view", str(saved_run), "--zmq-url", f"tcp://127.0.0.1:{free_port()}", "--timeout", "1"],
            "no Meshcat server answered")
    assert time.perf_counter() - t0 < 10


def test_an_unreachable_scheduler_times_out(tmp_path, capsys):
    pytest.importorskip("distributed")
    spec = spec_file(tmp_path, "[base]\nduration = 0.02\n")
    t0 = time.perf_counter()
    refused(capsys, ["sweep", str(spec), "--out", str(tmp_path / "s"), "--quiet", "--scheduler",
                     f"tcp://127.0.0.1:{free_port()}", "--timeout", "2"], "cannot reach the Dask scheduler")
    assert time.perf_counter() - t0 < 20
