"""The driven gas without intruders against the theory: T_s, a2, Z and S(k).

    python validation/homogeneous.py [--box 200] [--phi 0.2356] [--cpp 20000] [--dt 0.1] [--out DIR]

Runs the reference density (phi = 3000 pi / 200^2, alpha = 0.8; or --phi) with no
intruders and prints one JSON object: T_s / T_MF, a2 (van Noije & Ernst) globally
and about each cell's own mean velocity and temperature (cells of 10, 20, 40 R),
Z (Enskog), and for the smallest wave numbers the measured S_nn, S_perp,
S_par with errors next to the theory's full S(k) at T = T_MF (S_perp also
at the measured T_s).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from drivengas.config import Config, load_config
from drivengas.md.runner import run_simulation
from drivengas.theory import enskog, hydro
from drivengas.theory.force import REFERENCE_PHI


def driven_gas_config(
    box: float, phi: float, dt: float, seed: int, *assignments: str
) -> tuple[Config, int]:
    """The driven gas without intruders in a square box of side ``box`` [R], and its N.

    N = round(phi box^2 / pi) disks, bath step ``dt`` [mean free times],
    run seed ``seed``; ``assignments`` (``--set`` strings) set the rest.
    Shared by the scripts that study the homogeneous gas.
    """
    n_particles = round(phi * box**2 / math.pi)
    config = load_config(
        assignments=[
            f"system.box={box}",
            f"system.n_particles={n_particles}",
            "intruders=[]",
            f"bath.dt={dt}",
            f"run.seed={seed}",
            *assignments,
        ]
    )
    return config, n_particles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--box", type=float, default=200.0)
    parser.add_argument("--phi", type=float, default=REFERENCE_PHI)
    parser.add_argument("--cpp", type=float, default=20000.0)
    parser.add_argument("--dt", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--shells", type=int, default=8)
    parser.add_argument("--out", type=Path, default=Path("validation-output/homogeneous"))
    args = parser.parse_args()
    config, n_particles = driven_gas_config(
        args.box,
        args.phi,
        args.dt,
        args.seed,
        f"run.collisions_per_particle={args.cpp}",
        "run.equilibration=1000",
        "run.structure_every=4",
    )
    out = run_simulation(config, args.out)
    s, ds = out.summary, out.dataset
    phi = s["phi_gas"]
    k = ds["k"].values[: args.shells]
    theory = hydro.structure_factors(k, hydro.HydroCoefficients.from_state(phi, 0.8)).real
    T_s = s["temperature"]
    noise = float(enskog.noise_for_temperature(phi, 0.8, 1.0))
    at_ts = hydro.HydroCoefficients.from_state(phi, 0.8, temperature=T_s, noise=noise)
    report = {
        "box": args.box,
        "n_particles": n_particles,
        "dt": args.dt,
        "collisions_per_particle": s["measured_collisions_per_particle"],
        "temperature": T_s,
        "temperature_err": s["temperature_err"],
        "a2": s["a2"],
        "a2_err": s["a2_err"],
        "a2_van_noije_ernst": s["a2_theory"],
        "a2_local_cell_size": ds["cell_size"].values.tolist(),
        "a2_local": ds["a2_local"].values.tolist(),
        "a2_local_err": ds["a2_local_err"].values.tolist(),
        "z": s["z"],
        "z_err": s["z_err"],
        "z_enskog": s["z_enskog"],
        "energy_balance": s["energy_balance"],
        "k": k.tolist(),
        "S_nn": ds["S_nn"].values[: args.shells].tolist(),
        "S_nn_err": ds["S_nn_err"].values[: args.shells].tolist(),
        "S_nn_theory": theory[:, 0, 0].tolist(),
        "S_perp": ds["S_tt"].values[: args.shells].tolist(),
        "S_perp_err": ds["S_tt_err"].values[: args.shells].tolist(),
        "S_perp_theory": theory[:, 3, 3].tolist(),
        "S_perp_theory_at_Ts": hydro.transverse_velocity_structure_factor(k, at_ts).tolist(),
        "S_par": ds["S_ll"].values[: args.shells].tolist(),
        "S_par_err": ds["S_ll_err"].values[: args.shells].tolist(),
        "S_par_theory": theory[:, 2, 2].tolist(),
        "collisions_per_second": s["collisions_per_second"],
    }
    print(json.dumps(report))
    print("\n| k [1/R] | S_nn meas | S_nn theory | S_perp meas | S_perp theory (T_MF; T_s) |")
    print("|---|---|---|---|---|")
    for i in range(k.size):
        print(
            f"| {k[i]:.4f} | {report['S_nn'][i]:.4f} +- {report['S_nn_err'][i]:.4f} | "
            f"{report['S_nn_theory'][i]:.4f} | {report['S_perp'][i]:.1f} +- "
            f"{report['S_perp_err'][i]:.1f} | {report['S_perp_theory'][i]:.1f}; "
            f"{report['S_perp_theory_at_Ts'][i]:.1f} |"
        )


if __name__ == "__main__":
    main()
