"""The paper's reference state, declared once.

Contract: the constants below are the state of Shaebani, Sarabadani & Wolf's
simulations (Sec. V), in drivengas's units (lengths in the gas-disk radius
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
"""The paper's F_0 [T_MF/R] (Sec. V B, Fig. 2c)."""
PAPER_SD = 0.612
"""The paper's standard deviation of the per-interval force [T_MF/R] (Sec. V B)."""
PAPER_PHI_C = 0.57
"""The paper's phi_c for alpha = 0.8 (Sec. IV and V B, "phi_c ~ 0.57")."""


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
