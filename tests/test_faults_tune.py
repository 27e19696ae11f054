"""Faults of ``sliding-force tune`` as a user meets them: kill -9, workers started together, bad storage, bad options."""

import os
import signal
import sqlite3
import time

import pytest
from faults import children, cli, refused, spawn, wait_gone

# A trial is one training run of 0.3 s (about a second with the bound check); no held-out check.
QUICK = ["--train-seeds", "1", "--train-duration", "0.3", "--metrics-from", "0.1", "--no-check", "--corners", "0"]


def _trials(out):
    optuna = pytest.importorskip("optuna")
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'study.db'}")
    return [t.state.name for t in study.trials]


@pytest.mark.slow
def test_a_killed_tune_takes_its_workers_and_resource_tracker_with_it(tmp_path):
    psutil = pytest.importorskip("psutil")
    proc = spawn(["tune", "--out", tmp_path / "t", *QUICK, "--train-duration", "2", "--trials", "50", "--workers", "2",
                  "--quiet"])
    try:
        kids = children(proc.pid, 3)  # two pool workers and the resource tracker
        deadline = time.monotonic() + 60
        while not (tmp_path / "t" / "study.db").is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        kids = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        wait_gone(kids, timeout=15.0)  # the kernel's parent-death signal ends the workers; the tracker then sees EOF
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_tunes_started_together_on_a_new_folder_share_one_study_of_exactly_n_trials(tmp_path):
    out = tmp_path / "t"
    procs = [spawn(["tune", "--out", out, *QUICK, "--trials", "4", "--workers", "1", "--quiet"]) for _ in range(3)]
    results = [p.communicate(timeout=240) for p in procs]
    for p, (stdout, err) in zip(procs, results):
        assert p.returncode == 0, err
        assert "Traceback" not in err and stdout.startswith("4 trials; best score"), stdout + err
    states = _trials(out)
    assert states.count("COMPLETE") == 4 and set(states) <= {"COMPLETE", "PRUNED"}, states


@pytest.mark.slow
def test_trials_n_is_n_trials_with_a_progress_line(tmp_path):
    out = tmp_path / "t"
    done = cli(["tune", "--out", out, *QUICK, "--trials", "3", "--workers", "2"], timeout=240)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("3 trials; best score ") and "training runs converged" in done.stdout
    bar = done.stderr.replace("\r", "\n")
    assert "tune: 100%" in bar and "3/3" in bar and "trial" in bar and "best=" in bar, done.stderr
    states = _trials(out)  # a trial two workers start at once beyond the 3rd is pruned unsimulated
    assert states.count("COMPLETE") == 3 and set(states) <= {"COMPLETE", "PRUNED"}, states


def _untouched(path, before: bytes):
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # nothing written beside it either


def test_a_study_db_of_random_bytes_is_refused_and_left_alone(tmp_path, capsys):
    out = tmp_path / "t"
    out.mkdir()
    db = out / "study.db"
    db.write_bytes(os.urandom(4096))
    before = db.read_bytes()
    refused(capsys, ["tune", "--out", out, *QUICK, "--trials", "1", "--workers", "1", "--quiet"],
            f"{db} is not an SQLite database")
    _untouched(db, before)


def test_a_foreign_sqlite_database_is_never_written(tmp_path, capsys):
    out = tmp_path / "t"
    out.mkdir()
    db = out / "study.db"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE studies (id INTEGER, owner TEXT)")
        con.execute("INSERT INTO studies VALUES (1, 'someone else')")
    before = db.read_bytes()
    refused(capsys, ["tune", "--out", out, *QUICK, "--trials", "1", "--workers", "1", "--quiet"],
            "is not an Optuna study's (its tables: studies); the tuner never writes to a foreign database")
    _untouched(db, before)
    refused(capsys, ["tune", "--out", tmp_path / "j", "--join", "--storage", f"sqlite:///{db}", "--quiet"],
            "never writes to a foreign database")
    assert db.read_bytes() == before


@pytest.mark.parametrize("url, match", [
    ("notaurl", "--storage 'notaurl' is not a database URL; give an SQLAlchemy URL such as sqlite:///DIR/study.db"),
    ("nosuchdb://host/x", "--storage 'nosuchdb://host/x': no database driver"),
])
def test_a_bad_storage_url_is_refused(tmp_path, capsys, url, match):
    refused(capsys, ["tune", "--out", tmp_path / "t", *QUICK, "--trials", "1", "--storage", url, "--quiet"], match)
    refused(capsys, ["tune", "--out", tmp_path / "t", "--join", "--storage", url, "--quiet"], match)
    assert not (tmp_path / "t").exists() or not any((tmp_path / "t").iterdir())


@pytest.mark.parametrize("argv, match", [
    (["--trials", "0"], "--trials must be a whole number >= 1; got 0"),
    (["--delta", "inf"], "delta (--delta) must be a finite number >= 0; got inf"),
    (["--delta", "nan"], "delta (--delta) must be a finite number >= 0; got nan"),
    (["--train-seeds", "0"], "train_seeds (--train-seeds) must be a whole number >= 1; got 0"),
    (["--levels", "0,inf"], "a level of --levels must be a finite number >= 0; got inf"),
    (["--force-limit", "-1"], "force_limit (--force-limit) must be a number > 0"),
    (["--metrics-from", "5"], "metrics_from (--metrics-from) (5.0 s) must lie in [0, train_duration"),
])
def test_tune_options_are_checked_before_a_study_is_made(tmp_path, capsys, argv, match):
    out = tmp_path / "t"
    refused(capsys, ["tune", "--out", out, *QUICK, "--workers", "1", "--quiet", *argv], match)
    assert not (out / "study.db").exists()


def test_a_per_link_delta_run_refuses_is_refused_by_tune_in_the_same_words(tmp_path, capsys):
    words = "estimate.delta of a per_link estimate must be in [0, 1) (a link scale 1 - delta must stay > 0); got 5.0"
    refused(capsys, ["run", "--scenario", "paper", "--out", tmp_path / "r", "--set", "estimate.model=per_link",
                     "--set", "estimate.delta=5", "--quiet"], words)
    refused(capsys, ["tune", "--out", tmp_path / "t", *QUICK, "--delta", "5", "--quiet"], words)
    assert not (tmp_path / "t" / "study.db").exists() and not (tmp_path / "t" / "gains.toml").exists()
