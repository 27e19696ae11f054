"""Small dense linear algebra on the hot path.

``numpy.linalg.solve`` spends most of its time on argument checks for the
2x2 to 7x7 systems a controller solves at every call; LAPACK's ``dgesv``
called through scipy costs a fraction of that.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack as _lapack

__all__ = ["solve"]

_dgesv = _lapack.dgesv


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A⁻¹ b`` for a small square ``A`` (``b`` a vector or a matrix).

    Raises:
        numpy.linalg.LinAlgError: If ``A`` is exactly singular.
    """
    _, _, x, info = _dgesv(A, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular matrix in solve (LAPACK dgesv info={info})")
    return x
