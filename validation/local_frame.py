"""Is the driven gas's excess of S_nT, S_TT over the linear theory its temperature, or its flow?

    python validation/local_frame.py [--cpp 20000] [--cell 20 10] [--dt 0.2] [--seed 2]
        [--box 200] [--phi 0.2356] [--k-max 0.3] [--recipe]

The package's delta T(k) (:mod:`drivengas.analysis.structure`) is the kinetic
energy density about the whole gas's mean velocity, so at second order it
also holds m |u|^2 / 2 of the long-wavelength flow u
(``validation/pressure_integrand.py --flow-term``).  This runs the driven gas
without intruders (the reference density, or --phi) and feeds every sample to one
accumulator with the velocities as the package takes them and to one per
cell size with each disk's velocity taken about its cell's mean velocity
(the local frame), scaled by sqrt(N_c / (N_c - 1)) so that a cell of N_c
disks has an unbiased mean energy T (a cell with one disk gives it zero
energy; at 20 R cells hold ~30 disks).  The cells remove the flow on scales
above their size, so at k well below 2 pi / cell the local-frame S_nT and
S_TT are those of the temperature itself.  Prints S_nT and S_TT in each
frame over the linear theory at T_s with the collisional-loss noise
(``pressure_integrand.py --at-ts --collisional-noise``), by k band, and S_nn
(the same in every frame), one JSON object first.  With ``--recipe``, each
frame's S_nn, S_nT also go through the theory's force recipe at the
paper's reference layout (:func:`drivengas.reproduce.analysis.measured_structure_force`:
two disks R_I = 10 R at D_AB = 30 R, measured G up to 0.3 / R): run it at
``--phi 0.23938``, the reference's gas area fraction, for the same state.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from drivengas.analysis.structure import StructureFactorAccumulator
from drivengas.config import load_config
from drivengas.md.runner import build_simulation, peculiar_temperature, t_mf_of
from drivengas.reproduce.analysis import measured_structure_force
from drivengas.theory import hydro
from drivengas.theory.force import REFERENCE_PHI

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling script, run as a file
from homogeneous import driven_gas_config  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests/
from tests.validation_analysis import FIELDS, band_fits, local_frame_velocities  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpp", type=float, default=20000.0, help="collisions per particle")
    parser.add_argument("--cell", type=float, nargs="+", default=[20.0, 10.0], help="[R]")
    parser.add_argument("--dt", type=float, default=0.2, help="bath step [mean free times]")
    parser.add_argument("--box", type=float, default=200.0, help="[R]")
    parser.add_argument("--phi", type=float, default=REFERENCE_PHI, help="area fraction")
    parser.add_argument("--k-max", type=float, default=0.3, help="[1/R]")
    parser.add_argument("--sample-every", type=float, default=10.0, help="collisions per particle")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--recipe", action="store_true", help="the force recipe per frame")
    args = parser.parse_args()
    config, n_particles = driven_gas_config(args.box, args.phi, args.dt, args.seed)
    sim = build_simulation(config)
    per_sample = round(args.sample_every * n_particles / 2)
    sim.run(collisions=1000 * n_particles // 2)  # equilibration: 1000 per particle
    frames = {"global": StructureFactorAccumulator(args.box, args.box, args.k_max)}
    for cell in args.cell:
        frames[f"cell {cell:g} R"] = StructureFactorAccumulator(args.box, args.box, args.k_max)
    temperatures = []
    for _ in range(round(args.cpp / args.sample_every)):
        sim.run(collisions=per_sample)
        r, v = sim.positions(), sim.velocities()
        temperatures.append(peculiar_temperature(v))
        frames["global"].add(r, v)
        for cell in args.cell:
            frames[f"cell {cell:g} R"].add(r, local_frame_velocities(r, v, args.box, cell))
    t_mf = t_mf_of(config)
    t_s = float(np.mean(temperatures)) / t_mf
    phi_gas = n_particles * math.pi / args.box**2
    coeffs = hydro.HydroCoefficients.from_state(
        phi_gas, config.alpha, t_s * t_mf, collisional_noise=True
    )
    report: dict = {"n_particles": n_particles, "cpp": args.cpp, "t_s": t_s, "frames": {}}
    recipe = {}
    for name, acc in frames.items():
        ds = acc.to_dataset()
        if args.recipe:
            force = measured_structure_force([ds], config=load_config())
            recipe[name] = {key: force[key] for key in ("force", "force_err", "theory")}
        k = ds["k"].values
        theory = hydro.structure_factors(k, coeffs).real
        # the k bands and ratio fits of pressure_integrand.py (bands below
        # the box's smallest mode are skipped)
        fits = {
            field: band_fits(k, ds[f"S_{field}"].values, ds[f"S_{field}_err"].values,
                             theory[:, a, b])
            for field, (a, b) in FIELDS.items()
            if field in ("nn", "nT", "TT")
        }  # fmt: skip
        report["frames"][name] = [
            {
                "k_lo": band["k_lo"],
                "k_hi": band["k_hi"],
                **{f: fits[f][n]["r"] for f in fits},
                **{f"{f}_err": fits[f][n]["r_err"] for f in fits},
            }
            for n, band in enumerate(fits["nn"])
        ]
    report["recipe"] = recipe
    print(json.dumps(report), flush=True)
    print(f"\nT_s / T_MF = {t_s:.4f}; measured / theory (T_s, collisional noise)")
    print("| k [1/R] | frame | S_nn | S_nT | S_TT |")
    print("|---|---|---|---|---|")
    for b in range(len(report["frames"]["global"])):
        for name, rows in report["frames"].items():
            r = rows[b]
            cells = " | ".join(f"{r[f]:.3f} +- {r[f + '_err']:.3f}" for f in ("nn", "nT", "TT"))
            print(f"| {r['k_lo']:g}-{r['k_hi']:g} | {name} | {cells} |")
    for name, force in recipe.items():
        print(
            f"recipe, {name}: (F_B - F_A)/2 = {force['force']:+.4f} +- {force['force_err']:.4f}"
            f" T_MF/R (theory's G: {force['theory']:+.4f})"
        )


if __name__ == "__main__":
    main()
