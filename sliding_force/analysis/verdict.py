"""The verdict of a run: one rule for ``run``, ``paper``, ``compare``, sweeps and the tuner.

A run that reached its end **converged** when its tangential error RMS and its
force error RMS over the metrics window (from 1 s) are below the bounds
(:data:`POSITION_BOUND`, :data:`FORCE_BOUND`), else it **chatters** (it stayed
on the surface but did not settle: sign switching sampled at 1 ms gives
1.5-5.6 N of force error).  A run that stopped early **lost contact** when its
cause is a negative contact force, else it **diverged** (NaN, blow-up,
constraint failure, a numerical failure); **interrupted** is a run stopped by
Ctrl-C or SIGTERM, **error** a sweep row whose run raised before or while
simulating (a comparison row says it with its status, ``error: <cause>``).

The input is a run's metrics (:func:`sliding_force.analysis.metrics.summary`,
``metrics.json``) or a sweep row: the keys ``status``, ``tangential_rms_m``,
``force_rms_N`` and, for the explanation, ``simulated_s`` and ``cause``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["VERDICTS", "POSITION_BOUND", "FORCE_BOUND", "verdict", "explain"]

#: Every verdict, best first.
VERDICTS = ("converged", "chatters", "lost contact", "diverged", "interrupted", "error")
#: Tangential error RMS below which a finished run converged [m].
POSITION_BOUND = 1e-4
#: Force error RMS below which a finished run converged [N].
FORCE_BOUND = 1.0


def _number(summary: Mapping, key: str) -> float:
    value = summary.get(key)
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def verdict(summary: Mapping, *, position_bound: float = POSITION_BOUND, force_bound: float = FORCE_BOUND) -> str:
    """One of :data:`VERDICTS` for a run's metrics or a sweep row (see the module docstring).

    A finished run whose window metrics are not numbers (a window after the end) chatters: it is not
    shown to have converged.

    Args:
        summary: The run's metrics (``status``, ``tangential_rms_m``, ``force_rms_N``).
        position_bound: Tangential error RMS bound [m].
        force_bound: Force error RMS bound [N].
    """
    status = str(summary.get("status", ""))
    if status == "error" or status.startswith("error: "):
        return "error"
    if status == "interrupted":
        return "interrupted"
    if status != "ok":
        return "lost contact" if status.startswith("contact lost") else "diverged"
    e, f = _number(summary, "tangential_rms_m"), _number(summary, "force_rms_N")
    return "converged" if (e < position_bound and f < force_bound) else "chatters"


def explain(summary: Mapping, *, position_bound: float = POSITION_BOUND, force_bound: float = FORCE_BOUND) -> str:
    """The verdict with its reason, on one line (``"chatters: force error RMS 5.67 N >= 1 N"``)."""
    kind = verdict(summary, position_bound=position_bound, force_bound=force_bound)
    e, f = _number(summary, "tangential_rms_m"), _number(summary, "force_rms_N")
    if kind == "converged":
        return f"converged (tangential RMS {e:.3g} m < {position_bound:g} m, force RMS {f:.3g} N < {force_bound:g} N)"
    if kind == "chatters":
        why = []
        if not e < position_bound:
            why.append(f"tangential RMS {e:.3g} m >= {position_bound:g} m")
        if not f < force_bound:
            why.append(f"force error RMS {f:.3g} N >= {force_bound:g} N")
        return "chatters: " + ", ".join(why) + " (finished on the surface, not settled)"
    cause = str(summary.get("cause") or summary.get("status") or "")
    if kind == "error":
        return f"error: {cause}"
    t = _number(summary, "simulated_s")
    at = f" at t = {t:.4g} s" if math.isfinite(t) else ""
    return f"{kind}{at}: {summary.get('status') if kind != 'error' else cause}"
