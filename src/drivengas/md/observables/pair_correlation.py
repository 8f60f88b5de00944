"""The gas's pair correlation g(r) and its contact value, against the Enskog chi of the theory.

Contract: :class:`PairCorrelation` counts the gas-gas pairs at each distance
every ``run.structure_every`` measured steps (in runs with intruders, as the
profiles), and gives ``pair_correlation`` (with ``_err``) over ``r`` and the
summary's ``contact_value``, ``contact_value_err`` and ``contact_value_enskog``.

How (and why not freud): pairs within :data:`R_MAX` come from
``scipy.spatial.cKDTree(boxsize=...)``'s ``query_pairs``, their minimum-image
distances binned in :data:`BIN` = 0.02 R.  Measured on this machine's kind
(2 cores, one thread): 5 ms per sample at N = 3000 and 0.16 s at N = 10^5,
where freud 3.4's ``RDF`` (not a dependency) takes 4 ms and 0.24-0.31 s;
between two samples at the default ``run.structure_every`` the engine takes
about 30 ms at N = 3000 (and 1 s at N = 10^5), so scipy is fast enough and
adds nothing to install.

Normalisation: g(r) = <pairs in the bin> / (N (N - 1) / 2 P_bin), with P_bin
the probability that two points placed independently and uniformly in the
free area A_F (outside the intruders) lie at a distance in the bin,
P_bin = pi (r_2^2 - r_1^2) / A_F (1 - L(r) / A_F).  L(r) is the free area's
loss at the intruders: the integral over the free points near them of the
fraction of the circle of radius r about the point that falls inside an
intruder (about P r / pi for a perimeter P), computed once per run by
quadrature (:func:`excluded_circle_integral`).  Uniform random points in the
free area therefore give g = 1 at every r, also at r < 2R.

Contact value: g(2R) by a linear least-squares fit to the bins between 2R
and 2R + :data:`CONTACT_FIT` (0.2 R, 10 bins) extrapolated to r = 2R; a
linear functional of g, so the per-sample values give its block error.
The theory's value is the Henderson chi(phi_gas) = (1 - 7 phi/16) / (1 - phi)^2
(:func:`drivengas.theory.enskog.contact_value`), the chi of the Enskog
collision frequency, pressure and transport coefficients the theory uses.

Three dimensions (hard spheres, sphere intruders): the same bins, with
P_bin = 4 pi (r_2^3 - r_1^3) / (3 V_F) (1 - L(r) / V_F), V_F the free
volume and L(r) [R^3] the integral over the free points near the
intruders of the fraction of the sphere of radius r about the point inside
one, which for a sphere of radius a at distance D from its centre is the
cap (a^2 - (D - r)^2) / (4 D r) (clipped to [0, 1]):
:func:`excluded_sphere_integral`, exact for a lone intruder.  The theory's
contact value is then Carnahan-Starling's chi(eta_gas) = (1 - eta/2) /
(1 - eta)^3 (:func:`drivengas.theory.hard_spheres.contact_value`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from drivengas.analysis.statistics import block_average, column_means
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_array
from drivengas.md.observables.profiles import inside_any, shell_points, sphere_directions
from drivengas.theory import enskog

BIN = 0.02
"""Width [R] of the g(r) bins."""
R_MAX = 5.0
"""Largest pair distance [R] of g(r) (capped below half the shorter box side)."""
CONTACT = 2.0
"""Contact distance of two gas disks [R]."""
CONTACT_FIT = 0.2
"""Width [R] above contact of the bins the contact value is extrapolated from."""


def excluded_circle_integral(
    shapes: Any, box: Any, radii: np.ndarray, angles: int = 128, circle: int = 32, steps: int = 8
) -> np.ndarray:
    """L(r) [R^2]: the free area's loss at the intruders at pair distance r (module docstring).

    The integral over the free points x within r of an intruder j of the
    fraction of the circle of radius r about x inside j, summed over the
    intruders (their insides are disjoint, so the fractions add).  The
    points x are those of :func:`~drivengas.md.observables.profiles.shell_points`
    (``angles`` along each boundary) at distances s = r (1 - u^2) from it,
    with ``steps`` Gauss-Legendre nodes u in (0, 1): the substitution takes
    the square-root edge of the fraction at s = r into a smooth integrand.
    Each circle is sampled at ``circle`` angles.  Against the closed form
    for a disk of radius 10 R the defaults are within 0.05 % of L up to 5 R.
    """
    radii = np.asarray(radii, dtype=float)
    loss = np.zeros(radii.size)
    if not shapes:
        return loss
    nodes, node_weights = np.polynomial.legendre.leggauss(steps)
    u, u_weight = 0.5 * (nodes + 1.0), 0.5 * node_weights
    for k, r in enumerate(radii):
        if r <= 0:
            continue
        s = r * (1.0 - u * u)
        ds = 2.0 * r * u * u_weight  # |ds/du| du
        for shape in shapes:
            points, weight = shell_points(shape, s, angles)
            flat = points.reshape(-1, 2)
            free = ~inside_any(flat, shapes, box)
            # each point's circle turned by its own fraction of a step (a golden-ratio
            # sequence), so that the steps' round-off averages out over the points
            shift = np.mod(np.arange(flat.shape[0]) * 0.6180339887498949, 1.0)
            phase = (np.arange(circle)[None, :] + shift[:, None]) * (2.0 * math.pi / circle)
            probe = flat[:, None, :] + r * np.stack([np.cos(phase), np.sin(phase)], axis=-1)
            hit = inside_any(probe.reshape(-1, 2), [shape], box).reshape(-1, circle).mean(axis=1)
            loss[k] += float(np.sum((weight * ds[:, None]).reshape(-1) * free * hit))
    return loss


def excluded_sphere_integral(
    shapes: Any, box: Any, radii: np.ndarray, polar: int = 32, azimuth: int = 64, steps: int = 8
) -> np.ndarray:
    """L(r) [R^3] of sphere intruders: the free volume's loss at pair distance r (module docstring).

    For each intruder j (radius a) the points at distance D from its centre
    with max(a, r - a) < D < a + r (``steps`` Gauss-Legendre nodes; beyond
    that range the sphere of radius r about the point misses j or encloses
    it), in the directions of
    :func:`~drivengas.md.observables.profiles.sphere_directions` (``polar``
    x ``azimuth``), weighted by D^2, the cap fraction (a^2 - (D - r)^2) /
    (4 D r) and whether the point is free (outside every intruder and
    image).  For a lone sphere the integrand D (a^2 - (D - r)^2) / (4 r) is a
    cubic in D and the quadrature is exact.
    """
    radii = np.asarray(radii, dtype=float)
    loss = np.zeros(radii.size)
    if not shapes:
        return loss
    nodes, node_weights = np.polynomial.legendre.leggauss(steps)
    directions, solid = sphere_directions(polar, azimuth)
    for k, r in enumerate(radii):
        if r <= 0:
            continue
        for shape in shapes:
            a = shape.radius
            lo, hi = max(a, r - a), a + r
            distance = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
            weight = 0.5 * (hi - lo) * node_weights * distance**2
            fraction = np.clip((a * a - (distance - r) ** 2) / (4.0 * distance * r), 0.0, 1.0)
            centre = np.array(shape.center)
            for d, w, f in zip(distance, weight, fraction, strict=True):
                free = ~inside_any(centre + d * directions, shapes, box)
                loss[k] += w * f * float(np.sum(solid * free))
    return loss


def contact_weights(centres: np.ndarray) -> np.ndarray:
    """Weights w with g(2R) = sum_k w_k g_k: the intercept at 2R of a line through the fit bins."""
    fit = (centres > CONTACT) & (centres < CONTACT + CONTACT_FIT)
    weights = np.zeros(centres.size)
    if fit.sum() < 2:
        return weights
    design = np.stack([np.ones(int(fit.sum())), centres[fit] - CONTACT], axis=1)
    weights[fit] = np.linalg.pinv(design)[0]
    return weights


class PairCorrelation(Observable):
    """g(r) of the gas disks (or spheres) and its contact value (module docstring), with errors."""

    name: ClassVar[str] = "pair_correlation"
    history_optional: ClassVar[bool] = True  # checkpoints written before it lack its state
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity(
            "contact_value",
            "1",
            "measured g(2R) of the gas, extrapolated from 2R..2.2R",
            error=True,
        ),
        Quantity(
            "contact_value_enskog",
            "1",
            "the theory's g(2R): Henderson chi(phi_gas) = (1 - 7 phi/16) / (1 - phi)^2 "
            "(disks), Carnahan-Starling (1 - eta/2) / (1 - eta)^3 (spheres)",
        ),
    )

    def prepare(self, context: RunContext) -> None:
        """Bins and their normalisation (nothing without intruders or run.structure_every = 0)."""
        self.context = context
        config = context.config
        self.box, self.shapes = config.geometry()
        self.every = config.structure_every if self.shapes else 0
        self.active = self.every > 0
        self.three = config.dimensions == 3
        r_max = min(R_MAX, 0.5 * min(self.box.sides) - BIN)
        n_bins = max(int(math.floor(r_max / BIN + 1e-9)), 0)
        self.edges = BIN * np.arange(n_bins + 1)
        self.centres = 0.5 * (self.edges[:-1] + self.edges[1:])
        self.counts: list[np.ndarray] = []
        if not self.active:
            return
        coarse = np.linspace(0.0, self.edges[-1], 11)  # L(r) is smooth: about P r / pi
        n = config.n_particles
        if self.three:
            free = self.box.volume - sum(shape.volume for shape in self.shapes)
            loss = np.interp(self.centres, coarse, excluded_sphere_integral(self.shapes, self.box,
                                                                           coarse))  # fmt: skip
            shell = 4.0 * math.pi / 3.0 * np.diff(self.edges**3)
        else:
            free = self.box.area - sum(shape.area for shape in self.shapes)
            loss = np.interp(self.centres, coarse, excluded_circle_integral(self.shapes, self.box,
                                                                           coarse))  # fmt: skip
            shell = math.pi * np.diff(self.edges**2)
        probability = shell / free * (1.0 - loss / free)
        self.expected = 0.5 * n * (n - 1) * probability  # pairs per bin of the uniform gas
        self.weights = contact_weights(self.centres)

    def sample(self, sim: Any, step: Step) -> None:
        """Count the step's pairs."""
        self.add(step.positions)

    def add(self, positions: np.ndarray) -> None:
        """Add one configuration of positions [R] (any image: they are wrapped here)."""
        sides = np.array(self.box.sides)
        r = np.mod(np.asarray(positions, dtype=float), sides)
        r[r >= sides] = 0.0  # mod can round up to the side itself
        pairs = cKDTree(r, boxsize=sides).query_pairs(self.edges[-1], output_type="ndarray")
        d = r[pairs[:, 0]] - r[pairs[:, 1]]
        d -= np.round(d / sides) * sides
        distance = np.hypot(d[:, 0], d[:, 1]) if sides.size == 2 else np.linalg.norm(d, axis=1)
        index = np.minimum((distance / BIN).astype(np.int64), self.centres.size)
        self.counts.append(np.bincount(index, minlength=self.centres.size + 1)[:-1].astype(float))

    @property
    def n_samples(self) -> int:
        """Configurations added."""
        return len(self.counts)

    def state(self) -> dict[str, Any]:
        """(samples, bins) pair counts."""
        if not self.active:
            return {}
        shape = (self.n_samples, self.centres.size)
        return {"counts": np.array(self.counts, dtype=float).reshape(shape)}

    def from_state(self, state: Mapping[str, Any]) -> PairCorrelation:
        """Continue from :meth:`state`."""
        if self.active:
            counts = as_array(state["counts"], "counts", self.name, (None, self.centres.size))
            self.counts = list(counts)
        return self

    def per_sample(self) -> np.ndarray:
        """(samples, bins) g(r) of each sample."""
        return np.array(self.counts, dtype=float).reshape(-1, self.centres.size) / self.expected

    def to_dataset(self) -> xr.Dataset:
        """``pair_correlation`` and its error over ``r``; empty before the first sample."""
        if not self.active or not self.n_samples:
            return xr.Dataset()
        g, g_err = column_means(self.per_sample())
        note = f"; {self.n_samples} samples"
        gas, measure = ("spheres", "volume") if self.three else ("disks", "area")
        return xr.Dataset(
            {
                "pair_correlation": ("r", g, {"units": "1", "long_name":
                    f"pair correlation g(r) of the gas {gas}' centres, normalised by the "
                    f"uniform gas in the free {measure}" + note}),
                "pair_correlation_err": ("r", g_err, {"units": "1", "long_name":
                    "standard error of pair_correlation (block averages over the samples)"}),
            },
            coords={"r": ("r", self.centres, {"units": "R", "long_name":
                f"distance between two gas {gas}' centres (bin centre; contact at 2 R)"})},
        )  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """``contact_value`` with its error, and ``contact_value_enskog`` beside it."""
        if not self.shapes:
            return {}
        theory = enskog.for_dimensions(self.context.config.dimensions)
        enskog_chi = float(theory.contact_value(self.context.phi_gas))
        values = self.per_sample() @ self.weights if self.active else np.empty(0)
        if values.size == 0 or not self.weights.any():
            value, error = math.nan, math.nan
        else:
            value = float(values.mean())
            error = block_average(values).error if values.size >= 2 else math.nan
        return {
            "contact_value": value,
            "contact_value_err": error,
            "contact_value_enskog": enskog_chi,
        }
