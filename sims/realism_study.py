"""The realism study of docs/realism.md: the paper's task under friction, torque limits, a compliant
wall, a noisy filtered force sensor, encoders and delays, alone and together.

Public API only.  Writes the figures to ``--out`` (docs/realism/) and prints the Markdown tables.

    python sims/realism_study.py                               # effects, sign vs tanh, compliance
    python sims/realism_study.py --sweep out/realism_sweep     # also the noise x delay map of
                                                               # sims/sweeps/realism.toml (run it first)

Every run: the paper's task (urdf/paper.toml), J-hat link lengths x1.25, sampled at 1 ms with
RK4 at 0.1 ms, 5 s, metrics over [1 s, 5 s]; the base recipes are sims/realism/paper_gains.toml
(paper gains, tanh with eps 0.01, or sign), sims/realism/tuned_gains.toml (docs/tuning.md) and
sims/realism/real_arm_gains.toml (tuned with the effects on, docs/realism.md).
"""

from __future__ import annotations

import argparse
import math
import warnings
from pathlib import Path

import numpy as np

from sliding_force.analysis import metrics
from sliding_force.recipe import Recipe
from sliding_force.sim.realism import PlantOptions

HERE = Path(__file__).resolve().parent
GAINS = {
    "paper gains, sign": (HERE / "realism" / "paper_gains.toml", {"controller.switching": "sign"}),
    "paper gains, tanh": (HERE / "realism" / "paper_gains.toml", {}),
    "tuned gains, tanh": (HERE / "realism" / "tuned_gains.toml", {}),
    "real-arm gains, tanh": (HERE / "realism" / "real_arm_gains.toml", {}),
}
#: The paper arm's effective mass along the wall normal at the start [kg] is about 4.76; a critically
#: damped wall of k = 1e8 N/m has d = 2 sqrt(k m) = 4.4e4 N·s/m (omega dt = 0.46 at dt = 0.1 ms).
EFFECTS = {
    "none": {},
    "joint friction": {"plant.friction": "given", "plant.viscous": (1.0, 0.5), "plant.coulomb": (2.0, 1.0)},
    "torque limits": {"plant.torque_limit": "given", "plant.effort": (50.0, 15.0)},
    "compliant wall": {"plant.contact": "compliant", "plant.stiffness": 1e8, "plant.damping": 4.4e4},
    "force sensor": {"sensor.force_noise": 0.2, "sensor.force_bias": 0.2, "sensor.force_filter": 2,
                     "sensor.force_cutoff": 200.0},
    "encoders": {"sensor.encoder_resolution": 2 * math.pi / 2**18, "sensor.velocity": "difference",
                 "sensor.velocity_cutoff": 250.0},
    "delay 1+1 samples": {"sensor.measurement_delay": 1, "sensor.actuation_delay": 1},
}
EFFECTS["all together"] = {k: v for e in list(EFFECTS.values()) for k, v in e.items()}
#: Not in "all together": the same encoders with 4x the counts, and the force filter alone.
EFFECTS["encoders, 20 bit"] = {**EFFECTS["encoders"], "sensor.encoder_resolution": 2 * math.pi / 2**20}
EFFECTS["force filter alone"] = {"sensor.force_filter": 2, "sensor.force_cutoff": 200.0}


def recipe(gains: str, effect: str, **extra) -> Recipe:
    path, over = GAINS[gains]
    return Recipe.from_file(path).with_overrides({**over, **EFFECTS[effect], **extra})


def fmt(x, spec=".3g"):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def verdict(m: dict) -> str:
    if m["status"] != "ok":
        return "stops: " + m["status"].split(" (")[0]
    return "force RMS > 1 N" if m["force_rms_N"] > 1.0 else "converges"


def effects_table(out: Path):
    import matplotlib.pyplot as plt

    results = {}
    print("| effect | gains | force RMS [N] | tangential RMS [m] | peak abs tau [N·m] | saturated | in contact "
          "| min lambda [N] | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for effect in EFFECTS:
        for gains in GAINS:
            res = recipe(gains, effect).run()
            m = metrics.summary(res)
            results[effect, gains] = res
            print(f"| {effect} | {gains} | {fmt(m['force_rms_N'])} | {fmt(m['tangential_rms_m'])} | "
                  f"{fmt(m['peak_abs_tau_Nm'])} | {fmt(m['saturated_fraction'], '.2f')} | "
                  f"{fmt(m['contact_fraction'], '.3f')} | {fmt(m['min_lambda_N'], '.3g')} | {verdict(m)} |")
    for gains in ("paper gains, tanh", "tuned gains, tanh", "real-arm gains, tanh"):
        fig, axes = plt.subplots(len(EFFECTS), 2, figsize=(11, 2.0 * len(EFFECTS)), sharex=True)
        for i, effect in enumerate(EFFECTS):
            res = results[effect, gains]
            axes[i, 0].plot(res.t, res.lam[:, 0] - res.lam_d[:, 0], lw=0.6)
            axes[i, 0].set_ylabel("λ − λ_d [N]")
            axes[i, 0].set_title(f"{effect}: {res.status}", fontsize=9, loc="left")
            axes[i, 1].semilogy(res.t, np.maximum(metrics.tangential_error_norm(res), 1e-9), lw=0.6)
            axes[i, 1].set_ylabel("‖Q_X ΔX‖ [m]")
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        fig.suptitle(f"Paper task, Ĵ links ×1.25, sampled 1 ms, {gains}", fontsize=10)
        fig.tight_layout()
        name = "effects_" + gains.split(" gains")[0].replace("-", "_") + "_gains.png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 3.6))
    width = 0.8 / len(GAINS)
    for j, gains in enumerate(GAINS):
        vals = [metrics.summary(results[e, gains])["force_rms_N"] if results[e, gains].ok else 20.0 for e in EFFECTS]
        ax.bar(np.arange(len(EFFECTS)) + (j - (len(GAINS) - 1) / 2) * width, vals, width, label=gains)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(EFFECTS)), list(EFFECTS), rotation=20, fontsize=8)
    ax.set_ylabel("force RMS [N] (20: run stopped)")
    ax.axhline(1.0, color="k", lw=0.5, ls="--")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "effects_force_rms.png", dpi=110)
    plt.close(fig)


def compliance_study(out: Path):
    """λ of the compliant wall against the rigid λ as k grows, and the law on softer walls (continuous, then sampled)."""
    import matplotlib.pyplot as plt

    base = Recipe.from_file(HERE / "realism" / "paper_gains.toml").with_overrides(
        {"sim.control": "continuous", "sim.duration": 0.3})
    sc = base.build_scenario()
    m_eff = PlantOptions(contact="compliant").effective_mass(sc.robot, sc.surface, sc.q0)
    print(f"\nm_eff = {m_eff:.4g} kg along the wall normal at the start")
    print("\n| k [N/m] | d [N·s/m] | dt [s] | ω dt | RMS(λ − λ_rigid) over [0.15, 0.3] s [N] | the same at dt / 2 [N] |")
    print("|---|---|---|---|---|---|")
    # The step resolves the wall's mode (ω dt <= 0.025); the dt / 2 column shows that the error is
    # the model's, not the integrator's (a coarser step, ω dt ~ 0.1, adds the integrator's error).
    ks, errs = [1e7, 1e8, 1e9, 1e10], []
    for k in ks:
        omega = math.sqrt(k / m_eff)
        dt = 1e-4 / 2 ** math.ceil(math.log2(1e-4 * omega / 0.025))
        d = 2 * math.sqrt(k * m_eff)
        pair = []
        for step in (dt, dt / 2):
            rigid = base.with_overrides({"sim.dt": step}).run()
            soft = base.with_overrides({"sim.dt": step, "plant.contact": "compliant", "plant.stiffness": k,
                                        "plant.damping": d}).run()
            w = rigid.t >= 0.15
            pair.append(float(np.sqrt(np.mean((soft.lam[w] - rigid.lam[w]) ** 2))))
        errs.append(pair[0])
        print(f"| {k:.0e} | {d:.3g} | {dt:.3g} | {omega * dt:.3f} | {pair[0]:.3g} | {pair[1]:.3g} |", flush=True)
    order = -np.polyfit(np.log(ks[:3]), np.log(errs[:3]), 1)[0]
    local = -np.diff(np.log(errs)) / np.diff(np.log(ks))
    print(f"\nfitted order over 1e7-1e9 N/m {order:.2f}; between neighbours: {', '.join(f'{x:.2f}' for x in local)}")
    X0 = sc.robot.kinematics(sc.q0, sc.v0).X
    print(f"rounding of the penetration amplified by k at 1e10 N/m: k·eps·|X| = "
          f"{1e10 * np.finfo(float).eps * np.linalg.norm(X0):.2g} N")
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.loglog(ks, errs, "o-", label="RMS(λ − λ_rigid)")
    ax.loglog(ks, errs[0] * (np.array(ks) / ks[0]) ** -1.0, "k--", lw=0.7, label="k^(−1)")
    ax.set_xlabel("k [N/m] (critical damping)")
    ax.set_ylabel("[N]")
    ax.legend(fontsize=8)
    ax.set_title(f"compliant → rigid, fitted order {order:.2f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "compliant_convergence.png", dpi=110)
    plt.close(fig)
    # Continuous control on softer walls: the paper's gains ring; at which frequency.
    print("\n| k [N/m] | ε_p = ε_f | force RMS over [0.5, 1] s [N] | strongest frequency of λ − λ_d [Hz] |")
    print("|---|---|---|---|")
    for eps in (0.01, 0.001):
        cont = base.with_overrides({"sim.duration": 1.0, "controller.eps_p": eps, "controller.eps_f": eps})
        for k in (1e6, 1e7, 1e8, None):
            wall = {} if k is None else {"plant.contact": "compliant", "plant.stiffness": k,
                                         "plant.damping": 2 * math.sqrt(k * m_eff)}
            res = cont.with_overrides(wall).run()
            w = res.t >= 0.5
            e = res.lam[w, 0] - res.lam_d[w, 0]
            spectrum = np.abs(np.fft.rfft(e - e.mean()))
            f = np.fft.rfftfreq(e.size, float(res.t[1] - res.t[0]))
            print(f"| {'rigid' if k is None else f'{k:.0e}'} | {eps:g} | {np.sqrt(np.mean(e**2)):.3g} | "
                  f"{f[np.argmax(spectrum)]:.0f} |")
    # Softer walls with the paper's task (sampled 1 ms, dt 0.1 ms): where the law's force loop rings.
    print("\n| k [N/m] | gains | force RMS [N] | peak-to-peak λ over [4, 5] s [N] | in contact | verdict |")
    print("|---|---|---|---|---|---|")
    sc = Recipe.from_file(HERE / "realism" / "paper_gains.toml").build_scenario()
    m_eff = PlantOptions(contact="compliant").effective_mass(sc.robot, sc.surface, sc.q0)
    for k in (1e5, 1e6, 1e7, 3e7, 1e8):
        for gains in ("paper gains, tanh", "tuned gains, tanh", "real-arm gains, tanh"):
            d = 2 * math.sqrt(k * m_eff)
            res = recipe(gains, "none", **{"plant.contact": "compliant", "plant.stiffness": k,
                                           "plant.damping": d}).run()
            m = metrics.summary(res)
            w = res.t >= 4.0
            p2p = float(np.ptp(res.lam[w, 0])) if res.ok else math.nan
            print(f"| {k:.0e} | {gains} | {fmt(m['force_rms_N'])} | {fmt(p2p)} | "
                  f"{fmt(m['contact_fraction'], '.3f')} | {verdict(m)} |")


def held_out(seeds: int = 20):
    """Per-link Ĵ errors δ = 0.25, seeds 0..N-1 (the tuner trained on 100000+), every effect on, each gain set."""
    print(f"\n| gains | effects | per-link δ = 0.25, seeds 0..{seeds - 1}: force RMS ≤ 1 N and in contact | "
          "lost contact | worst force RMS [N] | median force RMS [N] | worst tangential RMS [m] |")
    print("|---|---|---|---|---|---|---|")
    for gains in ("paper gains, tanh", "tuned gains, tanh", "real-arm gains, tanh"):
        for effect in ("none", "all together"):
            ms = [metrics.summary(recipe(gains, effect, **{"estimate.model": "per_link", "estimate.delta": 0.25,
                                                          "estimate.seed": seed}).run()) for seed in range(seeds)]
            ok = [m for m in ms if m["status"] == "ok"]
            good = [m for m in ok if m["force_rms_N"] <= 1.0]
            f = [m["force_rms_N"] for m in ok]
            print(f"| {gains} | {effect} | {len(good)}/{seeds} | {seeds - len(ok)} | {fmt(max(f) if f else None)} | "
                  f"{fmt(float(np.median(f)) if f else None)} | "
                  f"{fmt(max(m['tangential_rms_m'] for m in ok) if ok else None)} |")


def sweep_map(folder: Path, out: Path):
    import matplotlib.pyplot as plt

    from sliding_force.experiments.sweep import read_rows

    rows = read_rows(folder)
    sets = sorted({r["scenario"] for r in rows})
    noises = sorted({float(r["sensor.force_noise"]) for r in rows})
    delays = sorted({int(float(r["sensor.measurement_delay"])) for r in rows})
    fig, axes = plt.subplots(1, len(sets), figsize=(5.2 * len(sets), 3.4), squeeze=False)
    for ax, s in zip(axes[0], sets):
        grid = np.full((len(delays), len(noises)), np.nan)
        lost = np.zeros_like(grid, dtype=bool)
        for r in rows:
            if r["scenario"] != s:
                continue
            i, j = delays.index(int(float(r["sensor.measurement_delay"]))), noises.index(float(r["sensor.force_noise"]))
            if r["status"] == "ok":
                grid[i, j] = float(r["force_rms_N"])
            else:
                lost[i, j] = True
        im = ax.imshow(np.log10(grid), origin="lower", aspect="auto", cmap="viridis", vmin=-2, vmax=1)
        for i, j in zip(*np.nonzero(lost)):
            ax.text(j, i, "×", ha="center", va="center", color="r", fontsize=12)
        for i, j in zip(*np.nonzero(~lost)):
            ax.text(j, i, f"{grid[i, j]:.2g}", ha="center", va="center", color="w", fontsize=6)
        ax.set_xticks(range(len(noises)), [f"{x:g}" for x in noises], fontsize=7)
        ax.set_yticks(range(len(delays)), [str(d) for d in delays])
        ax.set_xlabel("force noise σ [N] (raw, one draw per 1 ms sample)")
        ax.set_ylabel("measurement delay [samples]")
        ax.set_title(Path(s).stem.replace("_", " ") + " (× = contact lost)", fontsize=9)
        fig.colorbar(im, ax=ax, label="log10 force RMS [N]")
    fig.tight_layout()
    fig.savefig(out / "noise_delay_map.png", dpi=110)
    plt.close(fig)
    print("\n| gains | delay [samples] | largest σ that keeps contact [N] | largest σ with force RMS ≤ 1 N [N] | "
          "tangential RMS [m] |")
    print("|---|---|---|---|---|")
    for s in sets:
        for d in delays:
            mine = [r for r in rows if r["scenario"] == s and int(float(r["sensor.measurement_delay"])) == d]
            ok = [float(r["sensor.force_noise"]) for r in mine if r["status"] == "ok"]
            good = [float(r["sensor.force_noise"]) for r in mine if r["status"] == "ok" and float(r["force_rms_N"]) <= 1]
            tan = [float(r["tangential_rms_m"]) for r in mine if r["status"] == "ok"]
            print(f"| {Path(s).stem} | {d} | {fmt(max(ok) if ok else None, 'g')} | "
                  f"{fmt(max(good) if good else None, 'g')} | {fmt(tan[0] if tan else None)} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(HERE.parent / "docs" / "realism"), help="folder of the figures")
    parser.add_argument("--sweep", help="a finished sweep of sims/sweeps/realism.toml: also draw its map")
    parser.add_argument("--only", choices=("effects", "compliance", "held-out", "sweep"), help="one part only")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", UserWarning)
    if args.only in (None, "effects"):
        effects_table(out)
    if args.only in (None, "compliance"):
        compliance_study(out)
    if args.only in (None, "held-out"):
        held_out()
    if args.sweep and args.only in (None, "sweep"):
        sweep_map(Path(args.sweep), out)
    print(f"\nwrote {out}/")


if __name__ == "__main__":
    main()
