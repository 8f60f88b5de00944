"""Why the driven gas runs hotter than T_MF: its collision frequency and its colliding pairs.

    python validation/temperature_balance.py [--phi 0.02 0.1 0.2356 0.457]
        [--box 200] [--cpp 20000] [--dt 0.1] [--out DIR] [--plot FILE.png]

Runs the driven gas without intruders (alpha = 0.8) at each area fraction
and box side given (every pair), and splits its steady temperature T_s
against the mean-field T_MF into the two assumptions of T_MF.  In the steady
state the kicks' 2 Gamma / m per particle per time leave through the
collisions, (omega / 2) (1 - alpha^2) T_coll, with omega the collision
frequency per particle and T_coll the colliding pairs' mean m v_n^2 / 4 (the
run's ``collision_temperature``; v_n the normal approach speed).  T_MF
takes both from molecular chaos at the Enskog level: omega = omega_E(T) (Enskog's,
with Henderson's chi at phi_gas) and T_coll = T.  With the measured ratios
r_omega = omega / omega_E(T_s) and r_T = T_coll / T_s, and omega_E ~ T^{1/2},

    T_s / T_MF = (r_omega r_T)^{-2/3}

holds as the energy balance does (the column ``balance`` checks it; the
run's Sonine a2 changes T_coll of uncorrelated pairs by 3 a2 / 16 < 0.2 %,
left out).  Which of the two ratios departs from 1, and whether it grows with
the box (long-wavelength density-temperature fluctuations: dense regions are
cold and collide more) or not (velocity correlations of the colliding pairs
at contact), is what this prints, one JSON line per run and a table.

A candidate for the part that grows with the box: T_s is taken about the
whole gas's mean velocity, so it holds the kinetic energy m <u^2> / 2 of the
long-wavelength flow u(r) that the kicks stir up (they do not conserve
momentum: S_perp = T / rho + n Gamma / (rho^2 nu k^2), and S_par alike),
while neighbours that collide share that flow.  In the linear theory that
energy is (1 / 2 L^2) sum over the box's modes of S_par + S_perp - 2 T / rho,
which grows as ln L; for each pair of consecutive boxes at one phi the
script prints the measured change of T_s - T_coll next to the theory's
change of that sum (:func:`flow_energy`, modes up to 1 / R; the
difference does not depend on that cut once both boxes resolve it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from drivengas.analysis.structure import box_wave_vectors
from drivengas.md.runner import run_simulation
from drivengas.theory import hydro
from drivengas.theory.force import REFERENCE_PHI

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling script, run as a file
from homogeneous import driven_gas_config  # noqa: E402

ALPHA = 0.8


def balance_row(summary: dict) -> dict[str, float]:
    """r_omega, r_T with errors, (r_omega r_T)^{-2/3} / (T_s / T_MF), from a run's summary.

    Also (Z - 1) / (Z_E - 1), the virial pressure against Enskog's at
    phi_gas, and r_omega sqrt(r_T), what that ratio is for pairs that
    collide at the rate measured with the approach speeds of T_coll (the
    virial per collision goes as |v_n|).
    """
    t_s, t_s_err = summary["temperature"], summary["temperature_err"]
    r_omega = summary["collision_frequency"] / summary["collision_frequency_enskog"]
    r_omega_err = summary["collision_frequency_err"] / summary["collision_frequency_enskog"]
    t_coll, t_coll_err = summary["collision_temperature"], summary["collision_temperature_err"]
    r_t = t_coll / t_s
    r_t_err = r_t * math.hypot(t_coll_err / t_coll, t_s_err / t_s)
    return {
        "temperature": t_s,
        "temperature_err": t_s_err,
        "r_omega": r_omega,
        "r_omega_err": r_omega_err,
        "r_t": r_t,
        "r_t_err": r_t_err,
        "balance": (r_omega * r_t) ** (-2.0 / 3.0) / t_s,
        "z_ratio": (summary["z"] - 1.0) / (summary["z_enskog"] - 1.0),
        "z_ratio_err": summary["z_err"] / (summary["z_enskog"] - 1.0),
        "z_ratio_at_t_coll": r_omega * math.sqrt(r_t),
    }


def flow_energy(phi: float, alpha: float, box: float, k_max: float = 1.0) -> float:
    """The linear theory's m <u^2> / 2 of the flow, box modes 0 < |k| < k_max [T_MF].

    (1 / 2 L^2) sum_k [S_ll(k) + S_tt(k) - 2 T / rho] over the modes
    k = 2 pi (i, j) / L of a square box of side ``box`` [R], with the paper's
    theory (:func:`drivengas.theory.hydro.structure_factors`) at T_MF; the
    subtracted T / rho per component is the thermal part, which the
    colliding pairs do see.  Diverges as ln(k_max L): compare differences.
    """
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha)
    i, j = box_wave_vectors(box, box, k_max)  # one of each +-k: the sum counts both
    k = 2 * math.pi * np.hypot(i, j) / box
    s = hydro.structure_factors(k[k < k_max], coeffs).real
    thermal = coeffs.temperature / coeffs.rho
    return float(2 * np.sum(s[:, 2, 2] + s[:, 3, 3] - 2 * thermal) / (2 * box**2))


def figure(rows: list[dict]):
    """T_s, T_coll [T_MF] and omega / omega_E against L, and T_s - T_coll with the flow energy.

    One line per phi.  The right panel draws the theory's
    :func:`flow_energy` shifted by the weighted mean of (measured - theory):
    its ln L slope is the prediction, its offset depends on the cut.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 3.8), layout="constrained")
    left, right = fig.subplots(1, 2)
    for n, phi in enumerate(sorted({r["phi"] for r in rows})):
        at = sorted((r for r in rows if r["phi"] == phi), key=lambda r: r["box"])
        box = np.array([r["box"] for r in at])
        t_s = np.array([r["temperature"] for r in at])
        r_t = np.array([r["r_t"] for r in at])
        label = f"phi = {phi:.4g}"
        names = ("T_s", "T_coll", "omega / omega_E(T_s)") if n == 0 else (None,) * 3
        (line,) = left.plot(box, t_s, "o-", label=names[0])
        left.plot(box, t_s * r_t, "s--", color=line.get_color(), label=names[1])
        left.plot(box, [r["r_omega"] for r in at], "^:", color=line.get_color(), label=names[2])
        excess = t_s * (1.0 - r_t)
        err = t_s * np.array([r["r_t_err"] for r in at])
        right.errorbar(box, excess, err, fmt="o", color=line.get_color(), label=label)
        if box.size >= 2:
            fine = np.geomspace(box[0], box[-1], 12)
            theory = np.array([flow_energy(phi, ALPHA, b) for b in fine])
            at_runs = np.array([flow_energy(phi, ALPHA, b) for b in box])
            w = 1.0 / err**2
            shift = float(np.sum(w * (excess - at_runs)) / np.sum(w))
            right.plot(fine, theory + shift, "-", color=line.get_color(),
                       label="flow energy, linear theory (offset fitted)")  # fmt: skip
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlabel("box side L [R]")
    left.axhline(1.0, color="0.5", lw=0.8)
    left.set_ylabel("[T_MF]; ratio")
    left.set_title("steady, collision and mean-field temperatures")
    right.set_ylabel("T_s - T_coll [T_MF]")
    right.set_title("the gas's excess over what its collisions see")
    left.legend(fontsize=7, title="colours: phi, right", title_fontsize=7)
    right.legend(fontsize=7)
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phi", type=float, nargs="+", default=[REFERENCE_PHI])
    parser.add_argument("--box", type=float, nargs="+", default=[200.0], help="[R]")
    parser.add_argument("--cpp", type=float, default=20000.0, help="collisions per particle")
    parser.add_argument("--dt", type=float, default=0.1, help="bath step [mean free times]")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("validation-output/temperature-balance"))
    parser.add_argument("--plot", type=Path, help="save the figure (PNG, PDF, ...)")
    args = parser.parse_args()
    rows = []
    for phi in args.phi:
        for box in args.box:
            config, n_particles = driven_gas_config(
                box,
                phi,
                args.dt,
                args.seed,
                f"system.alpha={ALPHA}",
                f"run.collisions_per_particle={args.cpp}",
                "run.equilibration=1000",
                "run.structure_every=0",
            )
            summary = run_simulation(config, args.out / f"phi{phi:.4f}-L{box:g}").summary
            row = {"phi": phi, "box": box, "n_particles": n_particles, **balance_row(summary)}
            row["a2"] = summary["a2"]
            print(json.dumps(row), flush=True)
            rows.append(row)
    print(
        "\n| phi | L [R] | N | T_s / T_MF | omega / omega_E(T_s) | T_coll / T_s | balance "
        "| (Z - 1) / (Z_E - 1) | r_omega sqrt(r_T) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['phi']:.4g} | {r['box']:g} | {r['n_particles']} | "
            f"{r['temperature']:.4f} +- {r['temperature_err']:.4f} | "
            f"{r['r_omega']:.4f} +- {r['r_omega_err']:.4f} | "
            f"{r['r_t']:.4f} +- {r['r_t_err']:.4f} | {r['balance']:.4f} | "
            f"{r['z_ratio']:.4f} +- {r['z_ratio_err']:.4f} | {r['z_ratio_at_t_coll']:.4f} |"
        )
    pairs = [(a, b) for a, b in zip(rows, rows[1:], strict=False) if a["phi"] == b["phi"]]
    if pairs:
        print("\n| phi | L -> L' [R] | change of T_s - T_coll [T_MF] | theory's flow energy |")
        print("|---|---|---|---|")
    for a, b in pairs:
        excess = [r["temperature"] * (1.0 - r["r_t"]) for r in (a, b)]
        err = math.hypot(*(r["temperature"] * r["r_t_err"] for r in (a, b)))
        theory = flow_energy(b["phi"], ALPHA, b["box"]) - flow_energy(a["phi"], ALPHA, a["box"])
        print(
            f"| {a['phi']:.4g} | {a['box']:g} -> {b['box']:g} | "
            f"{excess[1] - excess[0]:+.4f} +- {err:.4f} | {theory:+.4f} |"
        )
    if args.plot:
        figure(rows).savefig(args.plot, dpi=150)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
