"""Many sampled runs of the paper's law in lockstep (the sweep's fast path).

:func:`simulate_batch` runs ``B`` copies of one scenario, each with its own
:class:`~sliding_force.controllers.CartesianSlidingPD` (its own ``Ĵ`` model and
gains), under sampled control with one plant step per control period.  It does
what :class:`~sliding_force.sim.simulator.Simulator` does in ``"sampled"`` mode with
``dt = period`` — same force-sensor timing, same divergence checks, same
:class:`~sliding_force.sim.simulator.SimulationResult` — but the controller law and
the integrator's arithmetic act on arrays of shape ``(B, ...)`` at once, and only
Pinocchio is called run by run.  With ``integrator="rk4"`` it agrees with the
plain simulator to rounding (``tests/test_batch.py``); ``"midpoint"`` (explicit
second-order Runge-Kutta, two plant evaluations per sample instead of four) is
the cheaper option, validated against RK4 on the sweep's metrics.

Every array operation here is elementwise, ``np.einsum`` or a per-matrix
``np.linalg.solve`` (no BLAS matrix products, whose rounding can depend on the
batch size), so a run's result does not depend on which runs share its batch.

Supported: square arms (``n = m``), a :class:`~sliding_force.task.surfaces.Plane`,
one switching kind, reading and projection per batch.  :func:`batchable` says
whether a set of controllers qualifies; the sweep falls back to single runs
otherwise.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..controllers.sliding_pd import CartesianSlidingPD
from ..model.robot import RobotModel
from ..task.surfaces import Plane
from .simulator import SimulationResult, Simulator, divergence_cause

__all__ = ["simulate_batch", "batchable", "BATCH_INTEGRATORS"]

BATCH_INTEGRATORS = ("rk4", "midpoint")


def batchable(scenario, controllers) -> bool:
    """True if :func:`simulate_batch` can run these controllers on this scenario together."""
    if not controllers or not isinstance(scenario.surface, Plane) or scenario.robot.nv != scenario.robot.m:
        return False
    first = controllers[0]
    return all(
        type(c) is CartesianSlidingPD and not c.redundant and c.damping == 0.0
        and (c.switching, c.reading, c.tangent_projection) == (first.switching, first.reading, first.tangent_projection)
        for c in controllers
    )


def _switch(kind: str, x: np.ndarray, width: np.ndarray) -> np.ndarray:
    if kind == "sign":
        return np.sign(x)
    if kind == "tanh":
        return np.tanh(x / width)
    return np.clip(x / width, -1.0, 1.0)


def simulate_batch(
    scenario,
    controllers: list,
    *,
    period: float = 1e-3,
    duration: float | None = None,
    integrator: str = "rk4",
    output_period: float = 1e-3,
    baumgarte: float = 50.0,
    max_velocity: float = 1e3,
    max_constraint_error: float = 1e-3,
    contact_tolerance: float = 0.0,
) -> list[SimulationResult]:
    """Run every controller on ``scenario``, sampled every ``period`` seconds.

    Args:
        scenario: The scenario (its robot is the plant of every run).
        controllers: ``B`` controllers, :func:`batchable` together.
        period: Control period ``T_s`` = plant step [s].
        duration: Simulated time [s] (default: the scenario's).
        integrator: ``"rk4"`` (as :class:`Simulator`) or ``"midpoint"``.
        output_period: Logging period [s], a whole multiple of ``period``.
        baumgarte: Drift-correction frequency ``ω`` [rad/s].
        max_velocity, max_constraint_error, contact_tolerance: Divergence
            thresholds, as :class:`Simulator`.

    Returns:
        One :class:`SimulationResult` per controller, in order; a run that
        diverged stops (its ``status`` says why) while the others go on.

    Raises:
        ValueError: If the controllers are not batchable, or for bad settings.
    """
    if integrator not in BATCH_INTEGRATORS:
        raise ValueError(f"unknown batch integrator {integrator!r}; choose 'rk4' or 'midpoint'")
    if not batchable(scenario, controllers):
        raise ValueError("these controllers cannot run as one batch (need CartesianSlidingPD on a square arm and a "
                         "plane, with one switching, reading and projection); run them one by one with simulate()")
    wall0 = _time.perf_counter()
    duration = scenario.duration if duration is None else duration
    # A Simulator per run does the validation and the consistent start exactly as a single run would.
    sims = [Simulator(scenario.robot, scenario.surface, c, scenario.reference, control="sampled", period=period,
                      dt=period, output_period=output_period, baumgarte=baumgarte, max_velocity=max_velocity,
                      max_constraint_error=max_constraint_error, contact_tolerance=contact_tolerance)
            for c in controllers]
    from .simulator import _whole_multiple

    n_steps = _whole_multiple(duration, period, "duration")
    per_out = sims[0].steps_per_output
    B = len(controllers)
    robots = [s.robot for s in sims]
    est = [c.model for c in controllers]
    surface, ref = scenario.surface, scenario.reference
    N = surface.normal_jacobian(None)  # (r, m), r = 1
    Nv = N[0]
    Q_X = surface.tangent_projector(None)
    offset = float(surface._offset[0])
    c0 = controllers[0]
    m, n = c0.m, c0.n
    kind, reading, proj = c0.switching, c0.reading, c0.tangent_projection

    def col(attr):
        return np.array([getattr(c, attr) for c in controllers], dtype=float)[:, None]

    alpha, eta, gamma_p, gamma_F, beta = col("alpha"), col("eta"), col("gamma_p"), col("gamma_F"), col("beta")
    kappa_p, mu, eps_p, eps_f = col("kappa_p"), col("mu"), col("eps_p"), col("eps_f")
    Kd = np.stack([c.Kd for c in controllers])  # (B, n, n)
    w = float(baumgarte)

    # -- start: consistent states, the force under τ = 0, controller resets (as Simulator.run) -------
    q = np.empty((B, robots[0].nq))
    v = np.empty((B, n))
    for b, s in enumerate(sims):
        q[b], v[b] = s.consistent_state(scenario.q0, scenario.v0)

    plant = robots[0]
    datas = [r.data for r in robots]  # every run's plant works in its own pin.Data

    def terms(idx, qq, vv):
        X, J, Jdq = plant.batch_task_terms([datas[b] for b in idx], qq, vv)
        Jphi = np.einsum("m,bmn->bn", Nv, J)  # (b, n): r = 1
        Xdot = np.einsum("bmn,bn->bm", J, vv)
        dist = np.einsum("bm,m->b", X, Nv) - offset
        gamma = np.einsum("bm,m->b", Jdq, Nv) + 2.0 * w * np.einsum("bn,bn->b", Jphi, vv) + w * w * dist
        return X, Xdot, Jphi, gamma, dist

    def solve_kkt(idx, tau, Jphi, gamma):
        a, lam = plant.batch_constrained_acceleration([datas[b] for b in idx], tau, Jphi[:, None, :], gamma[:, None])
        return a, lam[:, 0]

    all_idx = np.arange(B)
    X, Xdot, Jphi, gamma, dist = terms(all_idx, q, v)
    _, force = solve_kkt(all_idx, np.zeros((B, n)), Jphi, gamma)
    from ..controllers.base import Measurement

    for b, c in enumerate(controllers):
        c.reset(0.0, Measurement(0.0, q[b], v[b], X[b], Xdot[b], force[b : b + 1]))
    S_p0 = np.stack([c.S_p0 for c in controllers])  # (B, m)
    z = np.zeros((B, m + 2))  # (∫sw S_qp, ΔF, ∫sw S_qf)
    zdot = None
    tau = None

    n_out = n_steps // per_out + 1
    logs = {k: np.full((n_out, B) + shape, np.nan) for k, shape in (
        ("q", (q.shape[1],)), ("v", (n,)), ("X", (m,)), ("Xdot", (m,)), ("lam", (1,)), ("tau", (n,)),
        ("phi", (1,)), ("z", (m + 2,)))}
    t_log = np.arange(n_out) * per_out * period
    desired = [ref.sample(t) for t in t_log]
    n_logged = np.zeros(B, dtype=int)
    status = ["ok"] * B
    active = np.ones(B, dtype=bool)

    def law(idx, t, qq, vv, XX, XXd, zz):
        """Eq. 15 and 19 for the runs idx (the same arithmetic as CartesianSlidingPD)."""
        d = ref.sample(t)
        I_p, dF, I_f = zz[:, :m], zz[:, m : m + 1], zz[:, m + 1 :]
        dX = XX - d.X
        ep = np.exp(-kappa_p[idx] * t)
        S_dp = S_p0[idx] * ep
        v_p = d.Xdot - alpha[idx] * dX + S_dp - gamma_p[idx] * I_p
        if proj:
            v_p = np.einsum("ij,bj->bi", Q_X, v_p)
        S_qf = dF  # ΔF(t₀) = 0
        S_vf = S_qf + gamma_F[idx] * I_f
        Jh = RobotModel.batch_jacobians([est[b] for b in idx], qq)
        Jphi_h = np.einsum("m,bmn->bn", Nv, Jh)
        if reading == "task":
            rhs = v_p + beta[idx] * S_vf * Nv
            qdot_r = np.linalg.solve(Jh, rhs[..., None])[..., 0]
        else:
            u = np.linalg.solve(Jh, v_p[..., None])[..., 0]
            s = np.einsum("bn,bn->b", Jphi_h, u) / np.einsum("bn,bn->b", Jphi_h, Jphi_h)
            qdot_r = u - Jphi_h * s[:, None] + beta[idx] * S_vf * Jphi_h
        lam_d = d.force[0]
        f = eta[idx] * dF - lam_d + gamma_F[idx] * (np.tanh(mu[idx] * S_qf) + eta[idx] * I_f)
        tq = np.einsum("bij,bj->bi", Kd[idx], qdot_r - vv) + Jphi_h * f
        # ż (state_derivative), with the measured force filled in by the caller.
        S_p = (XXd - d.Xdot) + alpha[idx] * dX
        if proj:
            S_p = np.einsum("ij,bj->bi", Q_X, S_p)
        S_qp = S_p - S_dp
        zd = np.empty_like(zz)
        zd[:, :m] = _switch(kind, S_qp, eps_p[idx])
        zd[:, m] = -lam_d  # + λ, added by the caller
        zd[:, m + 1 :] = _switch(kind, S_qf, eps_f[idx])
        return tq, zd

    try:
        for k in range(n_steps + 1):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            t = k * period
            qa, va = q[idx], v[idx]
            if zdot is not None:
                z[idx] = z[idx] + period * zdot[idx]
            X, Xdot, Jphi, gamma, dist = terms(idx, qa, va)
            if tau is not None:
                _, force[idx] = solve_kkt(idx, tau[idx], Jphi, gamma)
            tq, zd = law(idx, t, qa, va, X, Xdot, z[idx])
            zd[:, m] += force[idx]
            if tau is None:
                tau, zdot = np.zeros((B, n)), np.zeros_like(z)
            tau[idx], zdot[idx] = tq, zd
            a1, lam1 = solve_kkt(idx, tq, Jphi, gamma)
            if k % per_out == 0:
                i_out = k // per_out
                for key, val in (("q", qa), ("v", va), ("X", X), ("Xdot", Xdot), ("lam", lam1[:, None]),
                                 ("tau", tq), ("phi", dist[:, None]), ("z", z[idx])):
                    logs[key][i_out, idx] = val
                n_logged[idx] = i_out + 1
            # Divergence checks, run by run (as Simulator._check).
            bad = ~np.isfinite(qa.sum(1) + va.sum(1) + z[idx].sum(1) + tq.sum(1) + a1.sum(1))
            vmax = np.abs(va).max(1)
            dmax = np.abs(dist)
            flagged = bad | (vmax > max_velocity) | (dmax > max_constraint_error) | (lam1 < -contact_tolerance)
            for i in np.flatnonzero(flagged):
                b = idx[i]
                status[b] = divergence_cause(
                    not bad[i], float(vmax[i]), float(dmax[i]), float(lam1[i]), max_velocity=max_velocity,
                    max_constraint_error=max_constraint_error, contact_tolerance=contact_tolerance)
                active[b] = False
            if k == n_steps:
                break
            keep = active[idx]
            if not keep.all():
                idx, qa, va, a1, tq = idx[keep], qa[keep], va[keep], a1[keep], tq[keep]
                if idx.size == 0:
                    break
            h = period
            if integrator == "rk4":
                h2 = 0.5 * h
                q2, v2 = _integrate(robots, idx, qa, h2 * va), va + h2 * a1
                a2 = solve_kkt(idx, tq, *terms(idx, q2, v2)[2:4])[0]
                q3, v3 = _integrate(robots, idx, qa, h2 * v2), va + h2 * a2
                a3 = solve_kkt(idx, tq, *terms(idx, q3, v3)[2:4])[0]
                q4, v4 = _integrate(robots, idx, qa, h * v3), va + h * a3
                a4 = solve_kkt(idx, tq, *terms(idx, q4, v4)[2:4])[0]
                s6 = h / 6.0
                q[idx] = _integrate(robots, idx, qa, s6 * (va + 2.0 * v2 + 2.0 * v3 + v4))
                v[idx] = va + s6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            else:  # explicit midpoint
                h2 = 0.5 * h
                q2, v2 = _integrate(robots, idx, qa, h2 * va), va + h2 * a1
                a2 = solve_kkt(idx, tq, *terms(idx, q2, v2)[2:4])[0]
                q[idx] = _integrate(robots, idx, qa, h * v2)
                v[idx] = va + h * a2
    except (np.linalg.LinAlgError, FloatingPointError, RuntimeError) as exc:
        for b in np.flatnonzero(active):
            status[b] = f"numerical failure ({type(exc).__name__}: {exc})"

    wall = (_time.perf_counter() - wall0) / B
    results = []
    normal = np.broadcast_to(N, (n_out, 1, m))
    for b, (c, s) in enumerate(zip(controllers, sims)):
        nb = n_logged[b]
        arrays = {key: logs[key][:nb, b].copy() for key in logs}
        arrays["t"] = t_log[:nb].copy()
        arrays["X_d"] = np.array([d.X for d in desired[:nb]]).reshape(nb, m)
        arrays["Xdot_d"] = np.array([d.Xdot for d in desired[:nb]]).reshape(nb, m)
        arrays["lam_d"] = np.array([d.force for d in desired[:nb]]).reshape(nb, 1)
        arrays["normal"] = normal[:nb].copy()
        for a in arrays.values():
            a.setflags(write=False)
        info = s._info(c, duration, 0.0)
        info["integrator"] = integrator
        info["batch_size"] = B
        results.append(SimulationResult(**arrays, axes=robots[b].axes_names, joint_names=tuple(robots[b].joint_names),
                                        status=status[b], wall_time_s=wall, info=info))
    return results


def _integrate(robots, idx, q, dq):
    if robots[0].nq == robots[0].nv and _is_vector_space(robots[0]):
        return q + dq
    out = np.empty_like(q)
    for i, b in enumerate(idx):
        out[i] = robots[b].integrate(q[i], dq[i])
    return out


def _is_vector_space(robot) -> bool:
    flag = getattr(robot, "_vector_space", None)
    if flag is None:
        import pinocchio as pin

        q = robot.neutral()
        dq = np.linspace(0.1, 0.7, robot.nv)
        flag = bool(np.allclose(pin.integrate(robot.model, q, dq), q + dq, atol=0, rtol=0))
        robot._vector_space = flag
    return flag

