"""Regenerate sphere_force_reference.json: naive (SciPy quad) forces on spheres.

Run from the repository root:

    PYTHONPATH=src:. .venv/bin/python tests/theory/data/generate_sphere_force_reference.py

Each component takes 10-15 s.  The reference is tests/theory/naive_spheres.py's
``axis_force``: nested quad over the sphere's projected disk in Cartesian
coordinates (epsrel 1e-9), free lengths by brute force over the periodic
images, with p(l) from the package's table (``spheres.SpherePressure``),
itself checked against SciPy's tplquad in test_spheres.py.
"""

from __future__ import annotations

import datetime
import json
import pathlib
import warnings

import numpy as np
import scipy
from tests.theory import naive_spheres

from drivengas.geometry import Box, Sphere
from drivengas.theory import hydro, spheres

# A pair off every axis, 0.22 R apart: lines where a free length crosses
# 2 pi / k_max = 2 R (kinks) on every axis, and all three components nonzero.
DIAGONAL = [[20.0, 20.0, 20.0, 5.0], [25.9, 26.0, 25.8, 5.0]]
CASES = [
    {"phi": 0.2, "alpha": 0.8, "structure": "leading", "box": [60.0] * 3, "spheres": DIAGONAL},
    {"phi": 0.2, "alpha": 0.8, "structure": "nonequilibrium", "box": [60.0] * 3,
     "spheres": DIAGONAL},
    {"phi": 0.05, "alpha": 0.8, "structure": "full", "box": [60.0] * 3, "spheres": DIAGONAL},
    {"phi": 0.3, "alpha": 0.6, "structure": "nonequilibrium", "box": [60.0, 50.0, 55.0],
     "spheres": [[3.0, 4.0, 52.0, 5.0], [57.0, 48.5, 3.0, 4.0], [7.0, 30.0, 50.0, 6.0]]},
]  # fmt: skip
PATH = pathlib.Path(__file__).parent / "sphere_force_reference.json"


def layout(case):
    return [Sphere(*row) for row in case["spheres"]], Box(*case["box"])


def reference_forces(case):
    """(F_x, F_y, F_z) on the first sphere of ``case`` by naive_spheres.axis_force."""
    bodies, box = layout(case)
    c = hydro.HydroCoefficients.from_state(case["phi"], case["alpha"], dimensions=3)
    calc = spheres.SphereForceCalculator(c, box, case["structure"])
    out = []
    for axis in "xyz":
        P = calc.pressure(axis)
        # an absolute floor far below any component: a line of equal free lengths gives
        # p - p = round-off, which a relative tolerance alone would chase
        floor = 1e-13 * abs(float(P(np.array([0.5 * box.sides[0]]))[0])) * bodies[0].radius ** 2
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", scipy.integrate.IntegrationWarning)
            out.append(naive_spheres.axis_force(bodies, 0, axis, box.sides, P, 1e-9, floor))
    return out


def main():
    cases = []
    for case in CASES:
        cases.append({**case, "force_on_first": reference_forces(case)})
        print(cases[-1], flush=True)
    data = {
        "provenance": {
            "generator": "tests/theory/data/generate_sphere_force_reference.py (its docstring)",
            "method": "naive_spheres.axis_force: nested quad over the projected disk, "
            "epsrel 1e-9, brute-force free lengths, p(l) from spheres.SpherePressure; "
            "T = T_MF = 1, R = m = 1",
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "scipy": scipy.__version__,
            "numpy": np.__version__,
            "tolerance": "1e-6 relative (test_spheres.py NAIVE)",
        },
        "cases": cases,
    }
    PATH.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
