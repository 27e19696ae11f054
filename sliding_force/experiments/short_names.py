"""The short names of recipe keys: the columns of a sweep's ``rows.csv`` and the command line's options.

One table states both names of each key: a column is a sweep row's format (and, in a spec, an older name
of its key, :mod:`sliding_force.experiments.sweep_params`); an option is the flag of ``paper``, ``run``
and ``play`` that sets that key (:mod:`sliding_force.cli.common`).  It imports nothing, so that the
command line's help reads it without loading the package's libraries.
"""

from __future__ import annotations

__all__ = ["SHORT_NAMES"]

#: ``(recipe key, rows.csv column, command-line option's dest or None)``, in the columns' order.  The two
#: names of a key differ where the command line's option is not the plain value: ``--uncertainty U`` sets
#: ``estimate.scale = 1 + U`` (the column ``uncertainty`` holds ``estimate.model``), and
#: ``--no-tangent-projection`` sets ``controller.tangent_projection = false``.
SHORT_NAMES: tuple[tuple[str, str, str | None], ...] = (
    ("controller.name", "controller", "controller"),
    ("estimate.model", "uncertainty", None),
    ("estimate.scale", "scale", "uncertainty"),
    ("estimate.delta", "delta", None),
    ("estimate.seed", "seed", None),
    ("estimate.urdf", "estimate_urdf", "estimate_urdf"),
    ("sim.control", "control", "control"),
    ("sim.period", "period", "period"),
    ("sim.dt", "dt", "dt"),
    ("sim.duration", "duration", "duration"),
    ("sim.integrator", "integrator", "integrator"),
    ("controller.switching", "switching", "switching"),
    ("controller.reading", "reading", "reading"),
    ("controller.tangent_projection", "tangent_projection", "no_tangent_projection"),
    ("controller.alpha", "gain_alpha", None),
    ("controller.Kd", "gain_Kd", "Kd"),
    ("controller.eta", "gain_eta", None),
    ("controller.gamma_p", "gain_gamma_p", None),
    ("controller.gamma_F", "gain_gamma_F", None),
    ("controller.beta", "gain_beta", None),
    ("controller.kappa_p", "gain_kappa_p", None),
    ("controller.kappa_f", "gain_kappa_f", None),
    ("controller.mu", "gain_mu", None),
    ("controller.eps_p", "gain_eps_p", "eps_p"),
    ("controller.eps_f", "gain_eps_f", "eps_f"),
    ("controller.Kd_inertia_rate", "Kd_inertia_rate", "Kd_inertia_rate"),
    ("controller.posture_gain", "posture_gain", "posture_gain"),
    ("controller.null_damping", "null_damping", "null_damping"),
)
