"""The sliding PD law with a null-space posture for redundant arms (``n > m``).

:class:`~sliding_force.controllers.CartesianSlidingPD` damps the null space of
a redundant arm (``K_d`` and ``−K_null (I − Ĵ⁺Ĵ) q̇``) but holds no posture.
Damping alone leaves the self-motion free: gravity, which the model-free law
does not compensate, and the null-space part of ``Ĵ⁺ v_p`` when ``Ĵ ≠ J`` push
the arm along its self-motion manifold, and it drifts
(``sims/null_space_20s.py``: about 0.2 rad in 20 s for the 3-DOF planar arm).

This subclass adds the classical null-space posture term to the nominal
reference (eq. 15)::

    q̇_r ← q̇_r − k_n N̂ (q ⊖ q_ref),     N̂ = I − Ĵ†Ĵ

so that ``−K_d Ŝ`` carries a null-space spring ``K_d k_n`` towards ``q_ref``
(by default the configuration at ``reset``).  It uses ``Ĵ`` and ``q`` only, so
the law stays model-free.  ``N̂`` is the null space of ``Ĵ``, not of ``J``: the
part of the posture velocity that leaks into the task is a smooth, bounded
disturbance that the task channel's integral rejects.  For ``n = m`` the
controller is exactly :class:`CartesianSlidingPD`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .sliding_pd import CartesianSlidingPD

__all__ = ["RedundantSlidingPD"]


class RedundantSlidingPD(CartesianSlidingPD):
    """:class:`CartesianSlidingPD` plus a null-space posture (redundant arms).

    Args:
        *args: As :class:`CartesianSlidingPD`.
        posture_gain: ``k_n`` [1/s]; 0 gives :class:`CartesianSlidingPD`.
        posture: ``q_ref``, shape ``(nq,)``; default: ``q`` at :meth:`reset`.
        **kwargs: As :class:`CartesianSlidingPD`.

    Raises:
        ValueError: For a negative gain or a posture of the wrong shape.
    """

    name = "sliding_pd_posture"

    def __init__(self, *args, posture_gain: float = 5.0, posture=None, **kwargs):
        super().__init__(*args, **kwargs)
        if not posture_gain >= 0:
            raise ValueError(f"posture_gain must be >= 0 [1/s]; got {posture_gain}")
        self.posture_gain = float(posture_gain)
        self._fixed_posture = posture is not None
        if posture is not None:
            posture = np.asarray(posture, dtype=float)
            if posture.shape != (self.model.nq,):
                raise ValueError(f"posture has shape {posture.shape}; the arm has nq = {self.model.nq}")
        self.posture = posture

    def reset(self, t0, y0):
        if not self._fixed_posture:
            self.posture = np.array(y0.q, dtype=float)
        return super().reset(t0, y0)

    def posture_velocity(self, q: np.ndarray, Jh: np.ndarray) -> np.ndarray:
        """``−k_n N̂ (q ⊖ q_ref)`` [rad/s], shape ``(n,)``."""
        dq = pin.difference(self.model.model, self.posture, q)
        return -self.posture_gain * (dq - np.linalg.pinv(Jh) @ (Jh @ dq))

    def nominal_reference(self, t, z, y):
        """Eq. 15 of :class:`CartesianSlidingPD` plus :meth:`posture_velocity` (redundant arms)."""
        qdot_r, Jh, Jphi, S_qf = super().nominal_reference(t, z, y)
        if self.redundant and self.posture_gain > 0:
            qdot_r = qdot_r + self.posture_velocity(y.q, Jh)
        return qdot_r, Jh, Jphi, S_qf

    def parameters(self) -> dict:
        return {**super().parameters(), "posture_gain": self.posture_gain}
