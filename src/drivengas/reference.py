"""The paper's reference state, declared once.

Contract: the constants below are the state of Shaebani, Sarabadani & Wolf's
simulations (Sec. IV), in drivengas's units (lengths in the gas-disk radius
R): every default that means "the paper's state" (the theory commands'
options, the configuration's defaults, the reproduction's set-up) reads them
from here.

The paper's own numbers that a reproduction compares with are here too:
its mean force F_0, the standard deviation of the force per interval and
its phi_c at alpha = 0.8.
"""

from __future__ import annotations

import math
from typing import Any

N_PARTICLES = 3000
"""Gas disks N."""
BOX = 200.0
"""Side L of the square periodic box [R]."""
PHI_BOX = N_PARTICLES * math.pi / BOX**2
"""Area fraction N pi R^2 / L^2 of the box, intruders included (0.2356)."""
ALPHA = 0.8
"""Normal restitution coefficient of gas-gas collisions."""
INTRUDER_RADIUS = 10.0
"""Radius R_I of the two disk intruders [R]."""
DISTANCE = 30.0
"""Centre-to-centre distance D_AB of the intruders [R], along x."""

PAPER_F0 = 0.015
"""The paper's F_0 [T_MF/R] (Sec. IV B, Fig. 2c)."""
PAPER_SD = 0.612
"""The paper's standard deviation of the per-interval force [T_MF/R] (Sec. IV B)."""
PAPER_PHI_C = 0.57
"""The paper's phi_c for alpha = 0.8 (Sec. III and IV B, "phi_c ~ 0.57")."""


def intruders(distance: float = DISTANCE, radius: float = INTRUDER_RADIUS) -> tuple[dict, ...]:
    """The two disk intruders A and B as configuration entries, centred in the box.

    Parameters
    ----------
    distance : float
        D_AB [R]; A at (L/2 - D/2, L/2), B at (L/2 + D/2, L/2).
    radius : float
        R_I [R].

    Returns
    -------
    tuple of dict
        ``{"shape": "disk", "x", "y", "radius"}`` for A, then B.
    """
    centre = 0.5 * BOX
    entries: list[dict[str, Any]] = [
        {"shape": "disk", "x": centre + sign * 0.5 * distance, "y": centre, "radius": radius}
        for sign in (-1.0, 1.0)
    ]
    return tuple(entries)


# --- three dimensions: the reproduction's reference state ---------------------------
# Chosen (docs/validation/three-dimensions.md, "The 3D reproduction") among states of
# two sphere intruders in a periodic cube for the largest theory force per unit of
# force noise and CPU time: the candidates' theory forces (leading, nonequilibrium;
# T_MF/R) and, from runs of 400-12000 collisions per particle (cpp), the standard
# deviation of (F_B - F_A)/2 per interval and the engine's rate on a shared 2-core
# machine (2026-12-23):
#   eta 0.2, alpha 0.5, L 30, R_I 3, D 9:  0.030, 0.066; SD 0.71 per 20 cpp, 4.7e5 /s
#   eta 0.3, alpha 0.5, L 30, R_I 3, D 7:  0.050, 0.164; SD 2.17 per 20 cpp, 4.5e5 /s
#   eta 0.2, alpha 0.8, L 30, R_I 3, D 9:  0.008, 0.032; SD 0.92 per 20 cpp, 5.2e5 /s
#   eta 0.3, alpha 0.5, L 40, R_I 5, D 13: 0.085, 0.278; SD 4.06 per 20 cpp, 4.1e5 /s
# The standard error after one hour on 2 workers, all of it at one state point, is
# 0.0016, 0.0062, 0.0020 and 0.0185: the leading force in 19, 8, 4 and 5 of them.

BOX_3D = 30.0
"""Side L of the periodic cube of the 3D reproduction [R] (L = 3.3 D_AB: the pair is
far from the midway point L = 2 D_AB where the force vanishes by symmetry)."""
ETA_3D = 0.2
"""Volume fraction of the gas outside the intruders, N 4/3 pi R^3 / (L^3 - 2 x 4/3 pi R_I^3)
(N = 1278 spheres)."""
ALPHA_3D = 0.5
"""Restitution of the 3D reference state: the force grows as the driving is more
inelastic (3.6 x the leading force of alpha = 0.8 at the same geometry) while its
noise per interval falls (0.71 against 0.92)."""
INTRUDER_RADIUS_3D = 3.0
"""Radius R_I of the two sphere intruders [R]."""
DISTANCE_3D = 9.0
"""Centre-to-centre distance D_AB of the spheres [R], along x (a gap of 3 R)."""
FORCE_3D_THEORY = {"leading": 0.0300, "full": -5.86, "nonequilibrium": 0.0660}
"""The theory's force on B at the 3D reference state [T_MF/R] (drivengas 0.1.0)."""
FORCE_3D_SD = 0.52
"""Standard deviation of (F_B - F_A)/2 per interval of 50 cpp at the 3D reference state
[T_MF/R] (240 intervals; its block error equals SD / sqrt(intervals) within 4 %)."""
RATE_3D = 3.7e5
"""Engine rate at the 3D reference state, collisions per second of one process, two
running on a shared 2-core machine (4.7e5 alone)."""
FORCE_3D_ERROR_1H = 0.0043
"""Expected standard error of (F_B - F_A)/2 at the reference state after a 60-min
``drivengas reproduce --study three_dimensions`` on 2 workers [T_MF/R]: the plan at
RATE_3D gives each of its 26 replicas (14 driven, N = 645-1934, and 12 equilibrium
partners) 1.79e5 cpp, the reference's 4 replicas 1.43e4 intervals, so
0.52 / sqrt(1.43e4): the leading force in 7, the nonequilibrium force in 15 standard
errors."""
