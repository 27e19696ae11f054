import closed_form as cf
import numpy as np
import pytest

from sliding_force.model.uncertainty import exact, scaled_link_lengths


@pytest.mark.parametrize("scale", [1.25, 0.75])
def test_scaled_links_give_the_scaled_closed_form_jacobian(paper, scale):
    est = scaled_link_lengths(paper.robot, scale)
    q = np.array([0.4, -1.2])
    np.testing.assert_allclose(est.jacobian(q), cf.jac(q, cf.L1 * scale, cf.L2 * scale), atol=1e-12)
    # The true model is untouched.
    np.testing.assert_allclose(paper.robot.jacobian(q), cf.jac(q), atol=1e-12)


def test_per_link_scales(paper):
    est = scaled_link_lengths(paper.robot, [1.1, 0.8])
    q = np.array([0.4, -1.2])
    np.testing.assert_allclose(est.jacobian(q), cf.jac(q, cf.L1 * 1.1, cf.L2 * 0.8), atol=1e-12)


def test_exact_is_an_independent_copy(paper):
    est = exact(paper.robot)
    assert est.data is not paper.robot.data
    q = np.array([0.3, 0.3])
    np.testing.assert_allclose(est.jacobian(q), paper.robot.jacobian(q), atol=0)


@pytest.mark.parametrize("scale, message", [([1.0, 1.0, 1.0], "one per joint"), (-0.5, "positive"), (0.0, "positive")])
def test_bad_scales(paper, scale, message):
    with pytest.raises(ValueError, match=message):
        scaled_link_lengths(paper.robot, scale)
