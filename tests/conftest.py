import numpy as np
import pytest

import sliding_force as sf


@pytest.fixture(scope="session")
def paper():
    """The paper's scenario (built once; tests must not mutate it)."""
    return sf.paper_wall()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
