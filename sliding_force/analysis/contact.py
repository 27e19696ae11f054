"""Metrics of making and leaving contact: touch, impact, bounces, settling, lift-off (``docs/contact.md``).

For a run with phases (:mod:`sliding_force.task.phases`), from its logged arrays and
``result.info`` (``"phases"``: the supervisor's switches; ``"contact_events"``: a unilateral
contact's openings and impacts, at step resolution).  The plant is in contact where ``λ > 0``
(a unilateral contact's ``λ`` is exactly 0 while open, a compliant one's too).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["contact_metrics", "phase_array", "CONTACT_METRIC_KEYS", "IMPULSE_WINDOW_S", "PEAK_WINDOW_S",
           "SETTLE_BAND"]

#: The window after the first contact over which the impulse is summed [s].
IMPULSE_WINDOW_S: float = 0.02
#: The window after the first contact over which the peak force is taken [s].
PEAK_WINDOW_S: float = 0.3
#: Settled: ``|λ − λ_d| < SETTLE_BAND · λ_d`` from then on (to the retreat or the end).
SETTLE_BAND: float = 0.05

CONTACT_METRIC_KEYS = ("touch_time_s", "contact_time_s", "peak_impact_force_N", "peak_force_ratio", "impulse_Ns",
                       "bounces", "settle_time_s", "liftoff_time_s", "clean_liftoff")


def _switch_time(result, phase: str) -> float:
    for s in result.info.get("phases", ()):
        if s["phase"] == phase:
            return float(s["t"])
    return math.nan


def phase_array(result) -> np.ndarray:
    """The supervisor's phase at each logged instant (``"approach"``, ``"slide"``, ...), shape ``(N,)``.

    A switch at a control sample acts on that sample's row.
    """
    switches = result.info.get("phases", ())
    out = np.full(len(result.t), "", dtype=object)
    for s in switches:
        out[result.t >= s["t"] - 1e-12] = s["phase"]
    return out


def contact_metrics(result) -> dict:
    """Touch, impact, bounces, settling and lift-off of one run with phases.

    Keys (``CONTACT_METRIC_KEYS``):

    * ``touch_time_s``: when the supervisor saw the touch (the measured force reached
      ``phases.touch_force``);
    * ``contact_time_s``: the plant's first contact (a unilateral contact's first touchdown, at
      step resolution; otherwise the first logged ``λ > 0``);
    * ``peak_impact_force_N``: the largest ``λ`` within :data:`PEAK_WINDOW_S` of the first
      contact; ``peak_force_ratio``: that over ``λ_d`` at the touch;
    * ``impulse_Ns``: the momentum the surface gave the arm in the first :data:`IMPULSE_WINDOW_S`
      of contact: the impact law's impulses plus ``∫ λ dt`` [N·s];
    * ``bounces``: how often the contact opened after the first contact, before any retreat;
    * ``settle_time_s``: from the touch until ``|λ − λ_d|`` stays under :data:`SETTLE_BAND`
      ``· λ_d`` (up to the retreat, or the end; ``nan`` if it never does);
    * ``liftoff_time_s``: from the retreat's start to the contact's opening; ``clean_liftoff``:
      1.0 if the contact opened after the retreat started and never closed again, else 0.0
      (``nan`` without a retreat).
    """
    t = np.asarray(result.t)
    lam = np.asarray(result.lam)[:, 0]
    lam_d = np.asarray(result.lam_d)[:, 0]
    events = result.info.get("contact_events")
    touch = _switch_time(result, "slide")
    retreat = _switch_time(result, "retreat")
    end = retreat if math.isfinite(retreat) else math.inf
    in_contact = lam > 0
    if events is not None:
        downs = [e["t"] for e in events if e["kind"] in ("touchdown", "bounce")]
        first = downs[0] if downs else (float(t[in_contact][0]) if in_contact.any() else math.nan)
    else:
        first = float(t[in_contact][0]) if in_contact.any() else math.nan
    out = dict.fromkeys(CONTACT_METRIC_KEYS, math.nan)
    out["touch_time_s"] = touch
    out["contact_time_s"] = first
    if math.isfinite(first):
        w = (t >= first) & (t <= first + PEAK_WINDOW_S)
        out["peak_impact_force_N"] = float(np.max(lam[w])) if w.any() else math.nan
        if math.isfinite(touch):
            out["peak_force_ratio"] = out["peak_impact_force_N"] / float(np.interp(touch, t, lam_d))
        wi = (t >= first) & (t <= first + IMPULSE_WINDOW_S)
        impulse = float(np.trapezoid(lam[wi], t[wi])) if wi.sum() > 1 else 0.0
        if events is not None:
            impulse += sum(e["impulse_Ns"] for e in events if e["kind"] != "open"
                           and first <= e["t"] <= first + IMPULSE_WINDOW_S)
        out["impulse_Ns"] = impulse
        if events is not None:
            out["bounces"] = float(sum(1 for e in events if e["kind"] in ("open", "bounce") and first <= e["t"] < end))
        else:
            after = in_contact[(t >= first) & (t < end)]
            out["bounces"] = float(np.count_nonzero(after[:-1] & ~after[1:]))
    if math.isfinite(touch):
        w = (t >= touch) & (t < end)
        ok = np.abs(lam - lam_d) < SETTLE_BAND * np.abs(lam_d)
        tw, okw = t[w], ok[w]
        if okw.size and okw[-1]:
            bad = np.nonzero(~okw)[0]
            out["settle_time_s"] = 0.0 if bad.size == 0 else float(tw[min(bad[-1] + 1, tw.size - 1)] - touch)
    if math.isfinite(retreat):
        after = t >= retreat
        open_after = ~in_contact[after]
        if open_after.any():
            i = int(np.argmax(open_after))
            out["liftoff_time_s"] = float(t[after][i] - retreat)
            closes = bool(in_contact[after][i:].any())
            if events is not None:
                t_open = t[after][i]
                closes = closes or any(e["kind"] != "open" and e["t"] > t_open for e in events)
            out["clean_liftoff"] = 0.0 if closes else 1.0
        else:
            out["clean_liftoff"] = 0.0
    return out
