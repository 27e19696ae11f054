"""The paper's closed loop converges as the README reports (2 s runs; the 5 s and
20 s figures come from ``sims/paper_table.py``)."""

import numpy as np
import pytest

import sliding_force as sf
from sliding_force import metrics
from sliding_force.recipe import paper_controller


@pytest.fixture(scope="module", params=[0.25, -0.25], ids=["links x1.25", "links x0.75"])
def runs(request):
    scn = sf.paper_wall()
    out = {}
    for switching in ("sign", "tanh"):
        ctrl = paper_controller(scn, uncertainty=request.param, switching=switching)
        out[switching] = sf.simulate(scn, ctrl, duration=2.0, dt=1e-4)
    return out


@pytest.mark.parametrize("switching", ["sign", "tanh"])
def test_position_converges(runs, switching):
    res = runs[switching]
    m = metrics.summary(res)
    assert m["status"] == "ok"
    assert m["time_to_1mm_s"] < 0.2
    assert m["tangential_rms_m"] < 10e-6
    etan = metrics.tangential_error_norm(res)
    assert etan[0] == pytest.approx(0.010, rel=1e-6)  # the paper's 10 mm start


@pytest.mark.parametrize("switching, bound", [("sign", 0.5), ("tanh", 0.05)])
def test_force_converges(runs, switching, bound):
    m = metrics.summary(runs[switching])
    assert m["force_rms_N"] < bound


@pytest.mark.parametrize("switching", ["sign", "tanh"])
def test_constraint_holds_and_contact_is_kept(runs, switching):
    m = metrics.summary(runs[switching])
    assert m["max_abs_phi_m"] < 1e-8
    assert m["min_lambda_N"] > 0


def test_smoothing_removes_chatter(runs):
    tv_sign = metrics.torque_total_variation_per_s(runs["sign"], t_from=1.0)
    tv_smooth = metrics.torque_total_variation_per_s(runs["tanh"], t_from=1.0)
    assert tv_smooth < 0.5 * tv_sign


def test_metrics_time_to_stay_below():
    t = np.arange(6.0)
    assert metrics.time_to_stay_below(t, np.array([5, 3, 0.5, 2, 0.5, 0.1]), 1.0) == 4.0
    assert metrics.time_to_stay_below(t, np.full(6, 0.1), 1.0) == 0.0
    assert np.isnan(metrics.time_to_stay_below(t, np.array([0, 0, 0, 0, 0, 2.0]), 1.0))
