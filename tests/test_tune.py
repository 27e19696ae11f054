"""The tuner: its score on hand-made rows, a tiny study that beats bad gains, resume, the period bounds."""

import dataclasses
import math
import time

import numpy as np
import pytest

pytest.importorskip("optuna")

from sliding_force.experiments import tune as tn  # noqa: E402
from sliding_force.experiments.tune import Gain, TuneSpec  # noqa: E402
from sliding_force.experiments.tune_score import ScoreWeights, failure_penalty, score_rows  # noqa: E402


def row(status="ok", e=1e-6, f=0.01, tv=50.0, t=1.0):
    return {"status": status, "tangential_rms_m": e, "force_rms_N": f, "torque_tv_per_s": tv, "simulated_s": t}


LOST = "contact lost: lambda = -3 N < 0"


# -- the score -----------------------------------------------------------------------------------


def test_score_all_converged_is_minus_the_worst_case_cost():
    w = ScoreWeights()
    rows = [row(e=1e-6, f=0.005, tv=100.0), row(e=2e-6, f=0.05, tv=10.0)]
    s = score_rows(rows, 1.0, w)
    # worst cases: 2e-6 m (10x below 20 µm: counts 0.1 x -1), 0.05 N (= ref), 100 N·m/s (= ref)
    expected = (1.0 * -0.1 + 1.0 * 0.0 + 0.25 * 0.0) / (3 * 2.25)
    assert s.failures == 0 and s.all_converged
    assert s.value == pytest.approx(-expected)
    assert s.worst_tangential_rms_m == 2e-6 and s.worst_force_rms_N == 0.05 and s.worst_torque_tv_per_s == 100.0


def test_a_lost_run_scores_as_a_failure_never_nan():
    rows = [row(), row(status=LOST, e=math.nan, f=math.nan, tv=math.nan, t=0.25)]
    s = score_rows(rows, 1.0)
    assert math.isfinite(s.value)
    assert s.failures == pytest.approx(1.75)  # 1 + (1 - 0.25/1)
    assert s.n_lost == 1 and s.n_converged == 1
    # a run that raised (no metrics at all) is the worst failure: 2
    err = {"status": "error", "cause": "ValueError: x"}
    assert failure_penalty(err, 1.0) == 2.0
    s_err = score_rows([err], 1.0)
    assert math.isfinite(s_err.value) and s_err.value == pytest.approx(-(2 * 2.0 + 1.0))
    # an excess above a reference costs ten times a margin of the same ratio below another
    over = score_rows([row(e=200e-6, f=0.005)], 1.0, ScoreWeights(torque_tv=0.0))
    assert over.cost > 0
    # a run that finished but chatters
    assert failure_penalty(row(f=3.0), 1.0) == 1.0
    # later loss is less bad than earlier loss
    assert failure_penalty(row(status=LOST, t=0.9), 1.0) < failure_penalty(row(status=LOST, t=0.1), 1.0)


def test_no_accuracy_buys_a_failure_back():
    poor_but_all_converged = score_rows([row(e=9e-5, f=0.9, tv=1e5)] * 4, 1.0)
    perfect_but_one_chatters = score_rows([row(e=1e-12, f=1e-12, tv=1e-3)] * 3 + [row(f=1.5)], 1.0)
    assert poor_but_all_converged.value > perfect_but_one_chatters.value


def test_weights_change_the_ranking_and_bad_weights_raise():
    a = [row(e=1e-7, f=0.5)]  # precise position, poor force
    b = [row(e=5e-5, f=1e-4)]  # the other way round
    pos = ScoreWeights(tangential=1.0, force=0.0, torque_tv=0.0)
    frc = ScoreWeights(tangential=0.0, force=1.0, torque_tv=0.0)
    assert score_rows(a, 1.0, pos).value > score_rows(b, 1.0, pos).value
    assert score_rows(a, 1.0, frc).value < score_rows(b, 1.0, frc).value
    with pytest.raises(ValueError, match="not all zero"):
        ScoreWeights(tangential=0.0, force=0.0, torque_tv=0.0)
    with pytest.raises(ValueError, match="force_ref must be positive"):
        ScoreWeights(force_ref=0.0)
    with pytest.raises(ValueError, match="at least one run"):
        score_rows([], 1.0)


def test_spec_validation():
    with pytest.raises(ValueError, match="uncertainty must be"):
        TuneSpec(uncertainty="wobbly")
    with pytest.raises(ValueError, match="test_duration must exceed 1 s"):
        TuneSpec(test_duration=0.5)
    with pytest.raises(ValueError, match="low < high"):
        Gain("controller.alpha", 5.0, 1.0)
    with pytest.raises(ValueError, match="kd must be"):
        TuneSpec(kd="matrix")
    spec = TuneSpec(kd="scalar")
    assert "controller.Kd" in [g.key for g in spec.space]
    assert TuneSpec.from_dict(spec.to_dict()) == spec
    # an empty space (the default) is kd's default space, never a study that searches nothing
    assert TuneSpec(space=()).space == TuneSpec().space == tn.DEFAULT_SPACE
    assert TuneSpec(kd="scalar", space=()).space == spec.space
    assert TuneSpec(space=list(SPACE)).space == SPACE


# -- tiny studies on the paper arm (0.3 s runs, sampled at 1 ms) -------------------------------

#: Deliberately bad gains: K_d = 3000 makes the sampled joint-damping loop unstable at 1 ms (T_s ρ ≫ 2).
BAD = {"switching": "tanh", "controller.Kd": 3000.0, "scenario.start.initial_error": [0.0, 0.002]}
SPACE = (Gain("controller.Kd", 1.0, 3000.0), Gain("controller.eps_p", 1e-3, 0.1), Gain("controller.eps_f", 1e-3, 0.1))


def tiny(**kw):
    opts = dict(scenario="paper_wall", base=BAD, delta=0.1, train_seeds=2, train_duration=0.3, metrics_from=0.15,
                test_seeds=2, test_levels=(0.1,), test_duration=1.1, space=SPACE, n_trials=6, startup_trials=6,
                corners=0, force_limit=math.inf, damping_limit=math.inf, name="tiny")
    opts.update(kw)
    return TuneSpec(**opts)


@pytest.mark.slow
def test_a_tiny_study_improves_on_bad_gains(tmp_path):
    spec = tiny()
    result = tn.tune(spec, tmp_path, workers=1, run_check=False)
    study, _ = tn.open_study(tn.storage_url(tmp_path))
    first = study.trials[0]
    assert first.params == {"controller.Kd": 3000.0, "controller.eps_p": 1e-3, "controller.eps_f": 1e-3}
    assert first.user_attrs["score"]["n_lost"] == 2  # the bad gains lose contact on every seed
    assert result.n_trials == 6
    assert result.score > first.value + 1.0  # at least one failure less
    assert result.gains["controller.Kd"] < 3000.0
    text = (tmp_path / "gains.toml").read_text()
    assert "[controller]" in text and "Kd = " in text
    assert (tmp_path / "history.png").is_file() and (tmp_path / "report.md").is_file()
    # the folder now holds this study: another spec is refused
    with pytest.raises(ValueError, match="another spec"):
        tn.tune(tiny(delta=0.2), tmp_path, workers=1, run_check=False)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Heartbeat of storage")  # the test's own ask() stands for a killed worker
def test_resume_after_an_interrupt_gives_the_same_study(tmp_path):
    spec = tiny(n_trials=4, startup_trials=2)
    tn.tune(spec, tmp_path / "straight", workers=1, run_check=False)
    # interrupted: two trials done, a third one killed in flight (RUNNING, its heartbeat stops) ...
    tn.tune(tiny(n_trials=2, startup_trials=2), tmp_path / "cut", workers=1, run_check=False, grace=1)
    cut_url = tn.storage_url(tmp_path / "cut")
    study, _ = tn.open_study(cut_url, grace=1)
    study.sampler = tn._sampler(spec, 2)
    killed = study.ask()
    study._storage.record_heartbeat(killed._trial_id)
    time.sleep(2.5)  # > grace, with the storage's one-second timestamps
    # ... then resumed by rerunning with the full budget (same spec but for n_trials: its stored copy is used)
    tn.work(cut_url, n_trials=4, grace=1)
    a, _ = tn.open_study(tn.storage_url(tmp_path / "straight"))
    b, _ = tn.open_study(cut_url)
    done_a = [t for t in a.trials if t.state.name == "COMPLETE"]
    done_b = [t for t in b.trials if t.state.name == "COMPLETE"]
    assert [t.state.name for t in b.trials].count("FAIL") == 1
    assert len(done_a) == len(done_b) == 4
    for ta, tb in zip(done_a, done_b):
        assert ta.params == tb.params
        assert ta.value == tb.value


@pytest.mark.slow
def test_check_writes_replayable_sweeps_and_a_report(tmp_path):
    spec = tiny(n_trials=2, startup_trials=2)
    result = tn.tune(spec, tmp_path, workers=1, run_check=True)
    assert len(result.before) == len(result.after) == 2
    text = (tmp_path / "report.md").read_text()
    assert "| 0.1 | before |" in text and "| 0.1 | after |" in text
    assert f"sliding-force sweep {tmp_path}/check_after.toml --out {tmp_path}/check_after" in text
    from sliding_force.experiments.sweep import load_spec, run_id

    after = load_spec(tmp_path / "check_after.toml")
    runs = after.runs()
    assert [r["seed"] for r in runs] == [0, 1]  # held-out seeds, never training ones
    assert all(r["seed"] < tn.TRAIN_SEED_OFFSET for r in runs)
    assert {run_id(r) for r in runs} == {r["run_id"] for r in result.after}
    assert (tmp_path / "boxplots.png").is_file()


def test_gains_beyond_the_predicted_bounds_are_refused_unsimulated(tmp_path):
    spec = tn._with_recipe_file(tiny(force_limit=0.5, damping_limit=1.5), tmp_path)
    g, d, excess = tn.bound_check(spec, {"controller.Kd": 3000.0})
    assert g > 1.0 and excess > 0  # K_d = 3000, β = 2: T_s·G ≈ 6
    assert tn.bound_check(spec, {"controller.Kd": 30.0})[2] < 0
    result = tn.tune(dataclasses.replace(spec, n_trials=2, startup_trials=2), tmp_path, workers=1, run_check=False)
    study, _ = tn.open_study(tn.storage_url(tmp_path))
    first = study.trials[0]
    assert "refused" in first.user_attrs and "score" not in first.user_attrs
    assert first.value < -(2 * 2 * 2 + 1)  # below any simulated trial of 2 runs
    assert result.n_trials == 2


def test_training_adds_the_corners_of_the_per_link_box(tmp_path):
    spec = tn._with_recipe_file(tiny(corners=16, delta=0.4), tmp_path)
    assert sorted(spec.corner_scales) == [(0.6, 0.6), (0.6, 1.4), (1.4, 0.6), (1.4, 1.4)]
    runs = spec.training_runs({})
    assert len(runs) == 2 + 4
    assert [r["uncertainty"] for r in runs] == ["per_link"] * 2 + ["scale"] * 4
    assert list(runs[-1]["scale"]) == [1.4, 1.4]
    assert tn._with_recipe_file(tiny(corners=2, delta=0.4), tmp_path / "b").corner_scales == ()  # 4 > 2: none


# -- the period bounds ---------------------------------------------------------------------------


def test_damping_loop_radius_is_kd_over_inertia_on_a_diagonal_case():
    from sliding_force.recipe import Recipe

    recipe = Recipe.from_file("paper_wall").with_overrides({"estimate.model": "exact", "controller.Kd_inertia_rate": 50.0})
    built = recipe.build()
    rho, rho_c, diag = tn.damping_loop_radius(built.scenario, built.estimate_model, built.controller)
    assert diag == pytest.approx(50.0)
    # K_d = c diag(H): H^-1 K_d has eigenvalues around c; the constraint removes one direction
    assert rho >= 50.0 * 0.5 and rho_c <= rho + 1e-9
    H = built.estimate_model.mass_matrix(built.scenario.q0)
    assert rho == pytest.approx(float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(H, built.controller.Kd))))))


def test_the_one_period_map_has_the_force_loop_roots():
    """Paper arm, K_d = 1000: the sampled loop's dominant pair is a root of z² − z + T_s G (docs/tuning.md)."""
    from sliding_force.analysis.force_loop import force_loop_gain
    from sliding_force.analysis.sampled_loop import sampled_loop_eigenvalues
    from sliding_force.recipe import Recipe

    recipe = Recipe.from_file("paper_wall").with_overrides(
        {"estimate.model": "exact", "controller.Kd": 1000.0, "controller.switching": "tanh",
         "controller.eps_p": 0.05, "controller.eps_f": 0.05})
    b = recipe.build()
    Ts = 1e-3
    ev = sampled_loop_eigenvalues(b.scenario, b.controller, period=Ts)
    a = Ts * force_loop_gain(b.scenario, b.controller)
    assert a > 1.0  # beyond the bound: unstable
    z = ev[0]
    assert abs(z) > 1.0
    assert abs(z * z - z + a) < 0.1 * a  # the root of the force-loop model


def test_kd_inertia_full_is_the_whole_estimate_inertia(tmp_path):
    from sliding_force.recipe import Recipe

    r = Recipe.from_file("paper_wall").with_overrides({"controller.Kd_inertia_rate": 40.0, "controller.Kd_inertia": "full"})
    b = r.build()
    H = b.estimate_model.mass_matrix(b.scenario.q0)
    assert np.allclose(b.controller.Kd, 40.0 * H)
    r.to_toml(tmp_path / "r.toml")
    back = Recipe.from_toml(tmp_path / "r.toml")
    assert back.controller.Kd_inertia == "full" and back.to_dict()["controller"] == r.to_dict()["controller"]
    diag = r.with_overrides({"controller.Kd_inertia": "diag"}).build()
    assert np.allclose(diag.controller.Kd, 40.0 * np.diag(np.diag(H)))
    with pytest.raises(ValueError, match="Kd_inertia must be 'diag' or 'full'"):
        r.with_overrides({"controller.Kd_inertia": "half"})


def test_the_period_study_runs_periods_that_do_not_divide_the_log(tmp_path):
    spec = tn._with_recipe_file(tiny(), tmp_path)
    found = tn.period_study(spec, {"controller.Kd": 30.0}, [1e-3, 1.5e-3], tmp_path, "periods", seeds=1, workers=1)
    assert sorted(found) == [1e-3, 1.5e-3]
    for p, rows in found.items():
        assert len(rows) == 1 and rows[0]["status"] != "error", rows[0]["cause"]
        assert rows[0]["simulated_s"] == pytest.approx(math.ceil(1.1 / p - 1e-9) * p)
