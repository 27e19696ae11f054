import numpy as np
import pytest

import sliding_force as sf
from sliding_force.model.uncertainty import make_estimate
from sliding_force.sim.batch import batchable, simulate_batch


def controllers(paper, seeds, **kw):
    kw = {"switching": "tanh", "eps_p": 0.01, "eps_f": 0.01, **kw}
    return [sf.CartesianSlidingPD(make_estimate(paper.robot, "per_link", delta=0.25, seed=s), paper.surface,
                                  paper.reference, **kw) for s in seeds]


@pytest.mark.parametrize("integrator", ["rk4", "midpoint"])
@pytest.mark.parametrize("kw, period", [({}, 1e-3), ({"reading": "task"}, 1e-4), ({"switching": "sign"}, 1e-3)])
def test_batch_equals_the_plain_simulator(paper, integrator, kw, period):
    batch = simulate_batch(paper, controllers(paper, [0, 1, 2], **kw), period=period, duration=0.3,
                           integrator=integrator)
    for b, ctrl in enumerate(controllers(paper, [0, 1, 2], **kw)):
        single = sf.simulate(paper, ctrl, control="sampled", period=period, dt=period, duration=0.3,
                             integrator=integrator)
        res = batch[b]
        assert res.status == single.status == "ok"
        np.testing.assert_array_equal(res.t, single.t)
        np.testing.assert_allclose(res.q, single.q, atol=1e-12)
        np.testing.assert_allclose(res.lam, single.lam, atol=1e-9)
        np.testing.assert_allclose(res.tau, single.tau, atol=1e-9)
        np.testing.assert_allclose(res.z, single.z, atol=1e-12)
        np.testing.assert_allclose(res.X_d, single.X_d, atol=0)
        assert sf.metrics.summary(res)["max_abs_phi_m"] == pytest.approx(sf.metrics.summary(single)["max_abs_phi_m"],
                                                                          abs=1e-12)


def test_a_run_does_not_depend_on_its_batch(paper):
    alone = simulate_batch(paper, controllers(paper, [4], switching="sign"), period=1e-3, duration=0.5)[0]
    among = simulate_batch(paper, controllers(paper, [1, 2, 3, 4, 5], switching="sign"), period=1e-3, duration=0.5)[3]
    for key in ("q", "v", "lam", "tau", "z"):
        np.testing.assert_array_equal(getattr(alone, key), getattr(among, key))


def test_a_diverging_run_stops_alone(paper):
    good = controllers(paper, [0])[0]
    bad = controllers(paper, [1], beta=20.0)[0]  # force-loop gain ~3000 1/s: unstable at 1 ms
    res = simulate_batch(paper, [good, bad], period=1e-3, duration=0.2)
    single = sf.simulate(paper, controllers(paper, [1], beta=20.0)[0], control="sampled", period=1e-3, dt=1e-3,
                         duration=0.2, on_failure="return")
    assert res[0].ok and res[0].t[-1] == pytest.approx(0.2)
    assert not res[1].ok and res[1].status == single.status
    assert res[1].t[-1] == pytest.approx(single.t[-1])


def test_unbatchable_sets_are_refused(paper):
    mixed = controllers(paper, [0]) + controllers(paper, [1], switching="sign")
    assert not batchable(paper, mixed)
    with pytest.raises(ValueError, match="cannot run as one batch"):
        simulate_batch(paper, mixed)
    with pytest.raises(ValueError, match="unknown batch integrator"):
        simulate_batch(paper, controllers(paper, [0]), integrator="euler")


def test_multiplicative_jacobian_error_is_honoured_in_a_batch(paper):
    est = make_estimate(paper.robot, "multiplicative", delta=0.3, seed=2)
    kw = dict(switching="tanh", eps_p=0.01, eps_f=0.01)
    batch = simulate_batch(paper, [sf.CartesianSlidingPD(est, paper.surface, paper.reference, **kw)], duration=0.2)[0]
    single = sf.simulate(paper, sf.CartesianSlidingPD(make_estimate(paper.robot, "multiplicative", delta=0.3, seed=2),
                                                      paper.surface, paper.reference, **kw),
                         control="sampled", period=1e-3, dt=1e-3, duration=0.2)
    np.testing.assert_allclose(batch.tau, single.tau, atol=1e-9)
