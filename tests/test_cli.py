import csv
import json

import pytest

from sliding_force.cli import main


def test_paper_command_writes_every_output(tmp_path, capsys):
    out = tmp_path / "paper"
    code = main(["paper", "--out", str(out), "--duration", "0.05", "--quiet"])
    assert code == 0
    for name in ("fig1_cartesian_errors.png", "fig2_joint_torques.png", "fig3_force.png", "trajectory.csv",
                 "metrics.json"):
        assert (out / name).is_file(), name
    with (out / "trajectory.csv").open() as fh:
        header = next(csv.reader(fh))
    assert header == ["t", "q1", "q2", "dq1", "dq2", "x", "z", "x_d", "z_d", "lambda", "lambda_d", "tau1", "tau2",
                      "phi", "xdot", "zdot", "xdot_d", "zdot_d", "n_x", "n_z", "state1", "state2", "state3", "state4"]
    units = json.loads((out / "trajectory.units.json").read_text())
    assert list(units) == header and units["t"] == "s" and units["lambda"] == "N" and units["xdot"] == "m/s"
    m = json.loads((out / "metrics.json").read_text())
    for key in ("tangential_rms_m", "tangential_peak_m", "time_to_1mm_s", "time_to_0_1mm_s", "force_rms_N",
                "force_peak_N", "max_abs_phi_m", "min_lambda_N", "torque_tv_per_s", "wall_time_s", "status"):
        assert key in m, key
    assert m["status"] == "ok"
    assert m["settings"]["estimate"] == "links x1.25"
    assert (out / "recipe.toml").is_file()


def test_sampled_period_must_be_a_multiple(tmp_path, capsys):
    code = main(["paper", "--out", str(tmp_path), "--control", "sampled", "--period", "0.00015", "--dt", "1e-4",
                 "--quiet"])
    assert code == 2
    assert "not a whole multiple" in capsys.readouterr().err


def test_bad_uncertainty(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--uncertainty", "-1.5", "--quiet"]) == 2
    assert "non-positive" in capsys.readouterr().err


def test_diverging_run_reports_its_status(tmp_path):
    out = tmp_path / "div"
    code = main(["paper", "--out", str(out), "--control", "sampled", "--period", "0.002", "--dt", "0.0001",
                 "--duration", "1", "--quiet", "--no-figures"])
    m = json.loads((out / "metrics.json").read_text())
    assert code == 1 and m["status"] != "ok"
    assert (out / "trajectory.csv").stat().st_size > 0


def test_negative_period_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        main(["paper", "--out", str(tmp_path), "--period", "-1"])
