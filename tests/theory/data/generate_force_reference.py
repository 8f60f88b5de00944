"""Regenerate force_reference.json: naive (SciPy dblquad/quad) forces from the paper's formulas.

Run from the repository root:

    PYTHONPATH=src:. .venv/bin/python tests/theory/data/generate_force_reference.py [part]

(part = 0 or 1 computes half the cases, to run on two cores; without it, all;
the halves are merged into force_reference.json).  Each case takes 20-100 s.
The reference uses tests/naive.py: Eq:Din-Dout, Eq:PressureDiff,
Eq:EffectiveForce for disks, section VI (c1..c6, x1..x4, y_max) for ellipses,
with p(l) = (1/pi^2) dblquad of G = force.pressure_integrand (itself checked
against a SciPy Lyapunov G in test_force.py), epsrel 1e-10 (inner) and 1e-9 (y).
"""

from __future__ import annotations

import datetime
import json
import pathlib
import sys

import numpy as np
import scipy
from tests.theory import naive

from drivengas.theory import force, hydro

L = 200.0
CASES = [
    {"shape": "disk", "phi": 0.236, "alpha": 0.8, "distance": 30.0, "structure": "full"},
    {"shape": "disk", "phi": 0.236, "alpha": 0.8, "distance": 30.0, "structure": "nonequilibrium"},
    {"shape": "disk", "phi": 0.05, "alpha": 0.8, "distance": 30.0, "structure": "nonequilibrium"},
    {"shape": "disk", "phi": 0.6, "alpha": 0.6, "distance": 45.0, "structure": "full"},
    {"shape": "disk", "phi": 0.6, "alpha": 0.6, "distance": 45.0, "structure": "nonequilibrium"},
    {"shape": "disk", "phi": 0.3, "alpha": 0.8, "distance": 21.0, "structure": "nonequilibrium"},
    {
        "shape": "ellipse",
        "phi": 0.236,
        "alpha": 0.8,
        "distance": 30.0,
        "a": 10.0,
        "b": 5.0,
        "theta_a": 0.7,
        "theta_b": 2.0,
        "structure": "full",
    },
    {
        "shape": "ellipse",
        "phi": 0.236,
        "alpha": 0.8,
        "distance": 30.0,
        "a": 10.0,
        "b": 5.0,
        "theta_a": 0.3,
        "theta_b": 1.2,
        "structure": "nonequilibrium",
    },
    {
        "shape": "ellipse",
        "phi": 0.236,
        "alpha": 0.8,
        "distance": 30.0,
        "a": 10.0,
        "b": 5.0,
        "theta_a": 1.5707963267948966,
        "theta_b": 1.5707963267948966,
        "structure": "nonequilibrium",
    },
    {
        "shape": "ellipse",
        "phi": 0.4,
        "alpha": 0.9,
        "distance": 26.0,
        "a": 8.0,
        "b": 3.0,
        "theta_a": 0.4,
        "theta_b": 2.5,
        "structure": "nonequilibrium",
    },
]


def reference_force(case: dict) -> float:
    c = hydro.HydroCoefficients.from_state(case["phi"], case["alpha"])
    st = case["structure"]
    kmax = force.k_max(case["phi"])

    def G(k: float) -> float:
        return float(force.pressure_integrand(np.array([k]), c, st)[0])

    if case["shape"] == "disk":
        return naive.disk_pair_force(G, case["distance"], 10.0, L, kmax)
    return naive.ellipse_pair_force(
        G, case["a"], case["b"], case["theta_a"], case["theta_b"], case["distance"], L, kmax
    )


def main() -> None:
    here = pathlib.Path(__file__).parent
    part = int(sys.argv[1]) if len(sys.argv) > 1 else None
    todo = [c for i, c in enumerate(CASES) if part is None or i % 2 == part]
    out = []
    for case in todo:
        row = dict(case, box=L, intruder_radius=10.0 if case["shape"] == "disk" else None)
        row["force_on_B_x"] = reference_force(case)
        print(row, flush=True)
        out.append(row)
    name = "force_reference.json" if part is None else f"force_reference.part{part}.json"
    parts = [here / f"force_reference.part{p}.json" for p in (0, 1)]
    (here / name).write_text(json.dumps(out, indent=1))
    if part is not None and all(p.exists() for p in parts):
        rows = sum((json.loads(p.read_text()) for p in parts), [])
        out, name = rows, "force_reference.json"
    if name == "force_reference.json":
        doc = {
            "provenance": {
                "generator": "tests/theory/data/generate_force_reference.py (see its docstring)",
                "method": "tests/naive.py: paper Eq:Din-Dout/Eq:PressureDiff/Eq:EffectiveForce "
                "(disks, R_I = 10 R) and section VI (ellipses), SciPy dblquad epsrel 1e-10 for "
                "p(l), quad epsrel 1e-9 over y; box L = 200 R; T = T_MF = 1, R = m = 1",
                "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                "scipy": scipy.__version__,
                "numpy": np.__version__,
                "tolerance": "1e-6 relative (test_force.py NAIVE)",
            },
            "cases": out,
        }
        (here / "force_reference.json").write_text(json.dumps(doc, indent=1))
        for p in parts:
            p.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
