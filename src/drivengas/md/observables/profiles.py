"""The gas at the intruders: n and T against the distance from each surface and on a pair's axis.

Contract: :class:`IntruderProfiles` bins the gas disks' centres, every
``run.structure_every`` measured steps, by their distance from each
intruder's surface (``density_profile``, ``temperature_profile`` over
``(intruder, surface_distance)``) and, with exactly two intruders, by their
position along the line through the two centres (``axis_density``,
``axis_temperature`` over ``axis_position``); each with its ``_err`` twin.

Conventions (lengths in R, the gas-disk radius):

- ``surface_distance`` is the distance of a disk's centre from the
  intruder's surface (for a disk |r - c| - R_I, for an ellipse the distance
  to its boundary, :func:`ellipse_distance`), minimum image; contact is at
  1 R, where the first bin starts.  Bins are R/2 wide up to 11 R (10 R from
  contact), then 2 R wide up to ``min(Lx, Ly)/2 - r_I`` (r_I the largest
  centre-to-boundary distance of any intruder, the semi-major axis of an
  ellipse), the farthest distance at which the shell around an intruder
  does not reach round the periodic box to itself.
- n(d) = counts / (area x samples), with the area of each bin the part of
  the shell outside every intruder and its periodic images (the free
  area, the same in which phi_gas is defined), computed once per run by a
  quadrature in the shell's own coordinates (:func:`shell_areas`).  Near
  another intruder the density therefore falls to zero within R of its
  surface, where no centre can be.
- ``axis_position`` is the coordinate along A -> B (minimum image) of the
  disks whose centres lie within :data:`AXIS_HALF_WIDTH` = 1 R of the axis,
  origin at the midpoint of A and B, in bins of R/2 over the whole periodic
  length of the box along the axis when it is a box axis, else over
  ``+-min(Lx, Ly)/2``; the bin areas are the strip's area outside the
  intruders (NaN density where a bin lies wholly inside one).
- Temperatures are kinetic temperatures of the peculiar velocities (about
  the gas's mean velocity in each sample, as :class:`PeculiarTemperature`),
  in T_MF: T(bin) = sum of m |c|^2 / 2 over the samples / the disks counted.
- Errors: block averages over the samples
  (:func:`~drivengas.analysis.statistics.block_average`), of the
  per-sample densities, and of the linearised ratio
  (e_s - T c_s) / <c> for the temperatures.

Three dimensions (sphere intruders, hard-sphere gas): the same variables and
bins, with volumes for areas.  ``surface_distance`` is |r - c| - R_I; the
bins' free volumes (in ``surface_bin_area``, the 2D name, in R^3) come from
a quadrature in the shell's own spherical coordinates
(:func:`shell_volumes`): Gauss-Legendre in the radius and in cos(theta),
the midpoint rule in the azimuth, exact for a lone sphere; the axis strip
is a cylinder of radius :data:`AXIS_HALF_WIDTH` about the axis (free
volumes in ``axis_bin_area``, :func:`axis_volumes`), and a temperature is
m |c|^2 / 3 per sphere.  Densities are then per R^3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import column_means, column_ratios
from drivengas.analysis.structure import transverse_basis
from drivengas.geometry import AnyIntruder, Box, Disk, Ellipse, Intruder, Sphere
from drivengas.md.observables.base import (
    Observable,
    RunContext,
    Step,
    as_array,
    intruder_coordinate,
)

CONTACT = 1.0
"""Closest distance [R] of a gas disk's centre from an intruder's surface."""
FINE_BIN = 0.5
"""Width [R] of the surface-distance bins near contact."""
FINE_RANGE = 10.0
"""Distance [R] from contact over which the bins are FINE_BIN wide."""
WIDE_BIN = 2.0
"""Width [R] of the surface-distance bins beyond FINE_RANGE."""
AXIS_HALF_WIDTH = 1.0
"""Half-width [R] of the strip around the axis of a pair whose disks the axis profiles count."""
AXIS_AREA_BLOCK = 16
"""Axis bins whose free areas are computed at once (bounds the grid's memory)."""
AXIS_BIN = 0.5
"""Width [R] of the axis-position bins."""

_ANGLES = 4096  # points along the boundary in the shell-area quadrature
_SUBSHELLS = 8  # points across each bin in the shell-area quadrature
_BISECTIONS = 64  # halvings of Eberly's bracket: double precision is reached before
_POLAR = 256  # Gauss-Legendre nodes in cos(theta) of the shell-volume quadrature
_AZIMUTH = 512  # azimuths of the shell-volume quadrature
_RADIAL = 4  # Gauss-Legendre nodes across each bin of the shell-volume quadrature


# -- geometry


def ellipse_distance(u: np.ndarray, v: np.ndarray, a: float, b: float) -> np.ndarray:
    """Signed distance [R] of points from an axis-aligned ellipse's boundary (negative inside).

    The closest boundary point of (u, v) (in the ellipse's own frame, centre
    at the origin, semi-axes a >= b along u and v) is x_k = e_k^2 y_k /
    (t + e_k^2), with t the one root of the strictly decreasing
    F(t) = (a |u| / (t + a^2))^2 + (b |v| / (t + b^2))^2 - 1 on t > -b^2
    (Eberly, *Distance from a point to an ellipse*, 2013); the root is found by
    bisection in the bracket [-b^2 + b |v|, -b^2 + sqrt(a^2 u^2 + b^2 v^2)],
    vectorised over the points and exact to round-off.

    Parameters
    ----------
    u, v : numpy.ndarray
        Coordinates along the major and the minor axis [R].
    a, b : float
        Semi-major and semi-minor axes [R], a >= b > 0.

    Returns
    -------
    numpy.ndarray
        The distance, of the broadcast shape of u and v [R].
    """
    y0 = np.abs(np.asarray(u, dtype=float))
    # on the major axis the formula's limit holds; a tiny |v| keeps F finite at the bracket
    y1 = np.maximum(np.abs(np.asarray(v, dtype=float)), 1e-300)
    y0, y1 = np.broadcast_arrays(y0, y1)
    a2, b2 = a * a, b * b
    lo = -b2 + b * y1
    hi = -b2 + np.sqrt(a2 * y0 * y0 + b2 * y1 * y1)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        f = (a * y0 / (mid + a2)) ** 2 + (b * y1 / (mid + b2)) ** 2 - 1.0
        lo = np.where(f > 0, mid, lo)
        hi = np.where(f > 0, hi, mid)
    t = 0.5 * (lo + hi)
    x0, x1 = a2 * y0 / (t + a2), b2 * y1 / (t + b2)
    distance = np.hypot(y0 - x0, y1 - x1)
    inside = (y0 / a) ** 2 + (y1 / b) ** 2 < 1.0
    return np.where(inside, -distance, distance)


def _semi_axes(shape: AnyIntruder) -> tuple[float, float, float]:
    """(a, b, theta) of a shape: a disk (or a sphere) is an ellipse with a = b = its radius."""
    if isinstance(shape, Disk | Sphere):
        return shape.radius, shape.radius, 0.0
    assert isinstance(shape, Ellipse)
    return shape.a, shape.b, shape.theta


def _minimum_image(offsets: np.ndarray, box: Box) -> np.ndarray:
    sides = np.array(box.sides)
    return offsets - np.round(offsets / sides) * sides


def surface_distance(points: np.ndarray, shape: AnyIntruder, box: Box) -> np.ndarray:
    """Distance [R] of points from a shape's surface, minimum image (negative inside).

    Parameters
    ----------
    points : numpy.ndarray
        (n, 2) positions [R] ((n, 3) for a sphere).
    shape : Disk, Ellipse or Sphere
        The intruder.
    box : Box
        The periodic box.

    Returns
    -------
    numpy.ndarray
        (n,) distances [R]: |r - c| - R_I for a disk or a sphere,
        :func:`ellipse_distance` for an ellipse.
    """
    d = _minimum_image(np.asarray(points, dtype=float) - np.array(shape.center), box)
    if isinstance(shape, Sphere):
        return np.sqrt(np.sum(d * d, axis=1)) - shape.radius
    if isinstance(shape, Disk):
        return np.hypot(d[:, 0], d[:, 1]) - shape.radius
    a, b, theta = _semi_axes(shape)
    c, s = math.cos(theta), math.sin(theta)
    return ellipse_distance(c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], a, b)


def inside_any(points: np.ndarray, shapes: Sequence[AnyIntruder], box: Box) -> np.ndarray:
    """Whether points (n, 2) [R] ((n, 3) among spheres) lie inside any shape or a periodic image."""
    inside = np.zeros(len(points), dtype=bool)
    for shape in shapes:
        d = _minimum_image(points - np.array(shape.center), box)
        if isinstance(shape, Sphere):
            inside |= np.sum(d * d, axis=1) < shape.radius**2
            continue
        c1, c2, c3 = shape.quadratic_form
        inside |= c1 * d[:, 0] ** 2 + 2 * c3 * d[:, 0] * d[:, 1] + c2 * d[:, 1] ** 2 < 1.0
    return inside


def shell_points(
    shape: Intruder, s: np.ndarray, angles: int = _ANGLES
) -> tuple[np.ndarray, np.ndarray]:
    """Points at distances ``s`` [R] outside a shape's surface and their area weights [R^2 / R].

    The region outside a convex boundary B(t) = c + (a cos t, b sin t)
    (rotated by theta) is parametrised without overlap by x = B(t) + s n(t),
    s >= 0, n the outward normal, with dA = |B'(t)| (1 + kappa(t) s) dt ds
    and curvature kappa = a b / |B'|^3.  Returns the points on a
    uniform grid of ``angles`` values of t (the periodic trapezoidal rule)
    at each ``s``, shape (len(s), angles, 2), and |B'| (1 + kappa s) dt per
    point, to be multiplied by the step in s.
    """
    a, b, theta = _semi_axes(shape)
    t = (np.arange(angles) + 0.5) * (2.0 * math.pi / angles)
    ct, st = np.cos(t), np.sin(t)
    speed = np.sqrt(a * a * st * st + b * b * ct * ct)  # |B'(t)|
    kappa = a * b / speed**3
    normal = np.stack([b * ct, a * st], axis=-1) / speed[:, None]
    boundary = np.stack([a * ct, b * st], axis=-1)
    local = boundary[None, :, :] + np.asarray(s, dtype=float)[:, None, None] * normal[None]
    c, sn = math.cos(theta), math.sin(theta)
    rotation = np.array([[c, -sn], [sn, c]])
    points = local @ rotation.T + np.array(shape.center)
    weight = speed[None, :] * (1.0 + kappa[None, :] * np.asarray(s, dtype=float)[:, None])
    return points, weight * (2.0 * math.pi / angles)


def shell_areas(shapes: Sequence[Intruder], box: Box, index: int, edges: np.ndarray) -> np.ndarray:
    """Free area [R^2] of each surface-distance bin around ``shapes[index]``.

    The area of {x : edges[k] <= d(x) < edges[k+1]} (d the distance from the
    surface of ``shapes[index]``) outside every other shape and its periodic
    images, by the quadrature of :func:`shell_points`: exact (to round-off)
    for the shape alone, since the integrand is linear in s and periodic
    and smooth in t; where another shape cuts the shell, to the grid's
    resolution (4096 points along the boundary, 8 across each bin).
    The edges must stay below ``min(Lx, Ly)/2 - r_I`` (module docstring),
    where the shell does not meet its own periodic images.
    """
    others = [shape for j, shape in enumerate(shapes) if j != index]
    areas = np.zeros(len(edges) - 1)
    for k in range(len(edges) - 1):
        ds = (edges[k + 1] - edges[k]) / _SUBSHELLS
        s = edges[k] + (np.arange(_SUBSHELLS) + 0.5) * ds
        points, weight = shell_points(shapes[index], s)
        free = ~inside_any(points.reshape(-1, 2), others, box).reshape(weight.shape)
        areas[k] = float(np.sum(weight * free)) * ds
    return areas


def sphere_directions(
    polar: int = _POLAR, azimuth: int = _AZIMUTH
) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (polar x azimuth, 3) and their solid angles [sr] on a product grid.

    Gauss-Legendre nodes in cos(theta) and the midpoint rule in phi: the
    weights sum to 4 pi to round-off, and a polynomial of degree up to
    2 polar - 1 in cos(theta) (times any trigonometric polynomial in phi of
    degree below ``azimuth``) is integrated exactly.
    """
    u, weight = np.polynomial.legendre.leggauss(polar)
    phi = (np.arange(azimuth) + 0.5) * (2.0 * math.pi / azimuth)
    sine = np.sqrt(1.0 - u * u)
    directions = np.stack(
        [
            sine[:, None] * np.cos(phi)[None, :],
            sine[:, None] * np.sin(phi)[None, :],
            np.broadcast_to(u[:, None], (polar, azimuth)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    solid = np.repeat(weight * (2.0 * math.pi / azimuth), azimuth)
    return directions, solid


def shell_volumes(
    shapes: Sequence[Sphere],
    box: Box,
    index: int,
    edges: np.ndarray,
    polar: int = _POLAR,
    azimuth: int = _AZIMUTH,
) -> np.ndarray:
    """Free volume [R^3] of each surface-distance bin around the sphere ``shapes[index]``.

    The volume of {x : edges[k] <= |x - c| - R_I < edges[k+1]} outside every
    other sphere and its periodic images, as the integral over the shell's
    own spherical coordinates: :data:`_RADIAL` Gauss-Legendre nodes in the
    radius rho per bin (weight rho^2 drho), :func:`sphere_directions` in
    the angles, and the indicator of the free points.  The point c + rho u
    lies inside a sphere of radius R_j centred at c + d (an image of
    another intruder) when u . d / |d| > (rho^2 + |d|^2 - R_j^2) / (2 rho |d|),
    tested for every image of the 27 nearest that a sphere of radius rho
    reaches.  Exact (to round-off) for the sphere alone, since the integrand
    is then rho^2; where another sphere cuts the shell, to the angular
    grid's resolution (the cut cap's rim is resolved by 256 x 512
    directions: about 1e-3 of the cut volume).  The edges must stay below
    ``min(Lx, Ly, Lz)/2 - R_I``, where the shell does not meet its own
    periodic images.
    """
    shape = shapes[index]
    centre = np.array(shape.center)
    directions, solid = sphere_directions(polar, azimuth)
    nodes, node_weights = np.polynomial.legendre.leggauss(_RADIAL)
    sides = np.array(box.sides)
    shifts = np.array(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij")).reshape(3, -1).T * sides
    images = []  # (offset from the centre, its length, the radius) of each other image
    for j, other in enumerate(shapes):
        if j != index:
            for offset in _minimum_image(np.array(other.center) - centre, box) + shifts:
                images.append((offset, float(np.linalg.norm(offset)), other.radius))
    volumes = np.zeros(len(edges) - 1)
    for k in range(len(edges) - 1):
        lo, hi = shape.radius + edges[k], shape.radius + edges[k + 1]
        rho = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
        rho_weight = 0.5 * (hi - lo) * node_weights * rho * rho
        for radius, weight in zip(rho, rho_weight, strict=True):
            inside = np.zeros(solid.size, dtype=bool)
            for offset, distance, r_j in images:
                if abs(radius - distance) < r_j:
                    bound = (radius**2 + distance**2 - r_j**2) / (2.0 * radius * distance)
                    inside |= directions @ (offset / distance) > bound
            volumes[k] += weight * float(np.sum(solid[~inside]))
    return volumes


def surface_edges(shapes: Sequence[AnyIntruder], box: Box) -> np.ndarray:
    """Bin edges of ``surface_distance`` [R] (module docstring); empty when none fit."""
    reach = max(_semi_axes(shape)[0] for shape in shapes)
    far = 0.5 * min(box.sides) - reach
    fine_end = min(CONTACT + FINE_RANGE, far)
    n_fine = int(math.floor((fine_end - CONTACT) / FINE_BIN + 1e-9))
    edges = list(CONTACT + FINE_BIN * np.arange(n_fine + 1))
    if n_fine == round(FINE_RANGE / FINE_BIN):
        n_wide = int(math.floor((far - edges[-1]) / WIDE_BIN + 1e-9))
        edges += list(edges[-1] + WIDE_BIN * np.arange(1, n_wide + 1))
    return np.array(edges if len(edges) >= 2 else [], dtype=float)


def axis_frame(shapes: Sequence[AnyIntruder], box: Box) -> tuple[np.ndarray, np.ndarray, float]:
    """(origin, unit vector A -> B, half-length [R]) of the axis profiles of a pair."""
    a, b = shapes[0], shapes[1]
    d = _minimum_image(np.array(b.center) - np.array(a.center), box)
    e = d / np.linalg.norm(d)
    origin = np.array(a.center) + 0.5 * d
    if e.size == 3:
        along = [k for k in range(3) if abs(e[k]) > 1.0 - 1e-12]
        half = 0.5 * (box.sides[along[0]] if along else min(box.sides))
    elif abs(e[1]) < 1e-12:
        half = 0.5 * box.lx
    elif abs(e[0]) < 1e-12:
        half = 0.5 * box.ly
    else:
        half = 0.5 * min(box.lx, box.ly)
    return origin, e, half


def axis_coordinates(
    points: np.ndarray, origin: np.ndarray, e: np.ndarray, box: Box
) -> tuple[np.ndarray, np.ndarray]:
    """Position along the axis and distance across it [R] of points, minimum image from origin.

    In 2D the distance across is signed (positive to the left of A -> B),
    in 3D it is the distance from the axis.
    """
    d = _minimum_image(np.asarray(points, dtype=float) - origin, box)
    along = d @ e
    if e.size == 3:
        return along, np.sqrt(np.maximum(np.sum(d * d, axis=1) - along * along, 0.0))
    return along, d @ np.array([-e[1], e[0]])


def axis_areas(
    shapes: Sequence[Intruder], box: Box, origin: np.ndarray, e: np.ndarray, edges: np.ndarray
) -> np.ndarray:
    """Free area [R^2] of each axis bin: the strip's part outside the intruders, on a fine grid.

    The grid (40 points along each bin, 40 across the strip) is mapped back
    through the same minimum image as the disks, so that a bin counts only
    the points that a disk there would be counted in.
    """
    n_along, n_across = 40, 40
    width = np.diff(edges)
    across = -AXIS_HALF_WIDTH + (np.arange(n_across) + 0.5) * (2 * AXIS_HALF_WIDTH / n_across)
    perp = np.array([-e[1], e[0]])
    counts = np.zeros(len(width))
    # AXIS_AREA_BLOCK bins at a time, so that the grid's temporaries stay small
    for start in range(0, len(width), AXIS_AREA_BLOCK):
        part = slice(start, min(len(width), start + AXIS_AREA_BLOCK))
        step = width[part, None] / n_along
        along = edges[:-1][part, None] + (np.arange(n_along) + 0.5)[None, :] * step
        x = along[:, :, None, None] * e + across[None, None, :, None] * perp  # (bins, n, m, 2)
        points = (x + origin).reshape(-1, 2)
        px, py = axis_coordinates(points, origin, e, box)
        same = np.isclose(px, x[..., 0].ravel() * e[0] + x[..., 1].ravel() * e[1], atol=1e-9)
        same &= np.abs(py) <= AXIS_HALF_WIDTH
        free = same & ~inside_any(points, shapes, box)
        counts[part] = free.reshape(step.shape[0], -1).sum(axis=1)
    return counts * (width / n_along * (2 * AXIS_HALF_WIDTH / n_across))


def axis_volumes(
    shapes: Sequence[Sphere], box: Box, origin: np.ndarray, e: np.ndarray, edges: np.ndarray
) -> np.ndarray:
    """Free volume [R^3] of each axis bin: its part of the cylinder outside the intruders.

    The cylinder of radius :data:`AXIS_HALF_WIDTH` about the axis, in its own
    cylindrical coordinates: 40 midpoints along each bin, 16 Gauss-Legendre
    nodes in the distance rho from the axis (weight rho drho) and 64
    azimuths; mapped back through the same minimum image as the spheres, as
    :func:`axis_areas`.  Exact for a bin clear of the intruders.
    """
    n_along, n_azimuth = 40, 64
    nodes, node_weights = np.polynomial.legendre.leggauss(16)
    rho = 0.5 * AXIS_HALF_WIDTH * (nodes + 1.0)
    rho_weight = 0.5 * AXIS_HALF_WIDTH * node_weights * rho
    psi = (np.arange(n_azimuth) + 0.5) * (2.0 * math.pi / n_azimuth)
    e1, e2 = (v[0] for v in transverse_basis(e[None, :]))
    # offsets across the axis, (rho x psi, 3), and their area weights [R^2]
    across = (rho[:, None, None] * (np.cos(psi)[None, :, None] * e1
                                    + np.sin(psi)[None, :, None] * e2)).reshape(-1, 3)  # fmt: skip
    area = np.repeat(rho_weight * (2.0 * math.pi / n_azimuth), n_azimuth)
    width = np.diff(edges)
    volumes = np.zeros(len(width))
    for k in range(len(width)):
        along = edges[k] + (np.arange(n_along) + 0.5) * (width[k] / n_along)
        x = along[:, None, None] * e + across[None, :, :]  # (n_along, across, 3)
        points = (x + origin).reshape(-1, 3)
        px, pr = axis_coordinates(points, origin, e, box)
        same = np.isclose(px, np.repeat(along, across.shape[0]), atol=1e-9)
        same &= pr <= AXIS_HALF_WIDTH
        free = (same & ~inside_any(points, shapes, box)).reshape(n_along, -1)
        volumes[k] = float(np.sum(free * area[None, :])) * (width[k] / n_along)
    return volumes


# -- the observable


class IntruderProfiles(Observable):
    """n and T against the distance from each intruder's surface, and along a pair's axis.

    Samples every ``run.structure_every`` measured steps, in runs with
    intruders only (a run without any measures and writes nothing of it),
    in two dimensions and, around spheres, in three (module docstring).
    Per sample it keeps the counts and the peculiar kinetic energies per
    bin, from which ``density_profile`` [1/R^2], ``temperature_profile``
    [T_MF] and, for two intruders, ``axis_density`` and
    ``axis_temperature`` follow, with block errors (module docstring for
    the bins, areas and conventions).  The distances cost about 1 ms per
    sample per disk intruder at N = 3000 (an ellipse's bisection about 10
    times that), against about 30 ms of the engine's time between two
    samples at the default run.structure_every.
    """

    name: ClassVar[str] = "profiles"
    history_optional: ClassVar[bool] = True  # checkpoints written before it lack its state

    def prepare(self, context: RunContext) -> None:
        """Bins and their free areas (nothing without intruders or run.structure_every = 0)."""
        self.context = context
        config = context.config
        self.box, self.shapes = config.geometry()
        self.every = config.structure_every if self.shapes else 0
        self.edges = surface_edges(self.shapes, self.box) if self.every else np.empty(0)
        if self.every and self.edges.size < 2:
            self.every = 0  # no bin fits between the intruders and the box's half-side
        self.active = self.every > 0
        n_shapes = len(self.shapes)
        self.n_bins = max(self.edges.size - 1, 0)
        self.areas = np.zeros((n_shapes, self.n_bins))
        self.counts: list[np.ndarray] = []  # per sample (intruders, bins)
        self.energy: list[np.ndarray] = []
        self.has_axis = self.active and n_shapes == 2
        self.axis_edges = np.empty(0)
        self.axis_counts: list[np.ndarray] = []
        self.axis_energy: list[np.ndarray] = []
        self.three = config.dimensions == 3
        if not self.active:
            return
        for i in range(n_shapes):
            if self.three:  # free volumes [R^3], kept under the same attribute
                self.areas[i] = shell_volumes(self.shapes, self.box, i, self.edges)
            else:
                self.areas[i] = shell_areas(self.shapes, self.box, i, self.edges)
        if self.has_axis:
            self.origin, self.axis, half = axis_frame(self.shapes, self.box)
            n_axis = int(math.floor(2 * half / AXIS_BIN + 1e-9))
            self.axis_edges = -0.5 * n_axis * AXIS_BIN + AXIS_BIN * np.arange(n_axis + 1)
            measure = axis_volumes if self.three else axis_areas
            self.axis_area = measure(self.shapes, self.box, self.origin, self.axis,
                                     self.axis_edges)  # fmt: skip

    def sample(self, sim: Any, step: Step) -> None:
        """Bin the step's disks by surface distance (and axis position)."""
        self.add(step.positions, step.velocities)

    def add(self, positions: np.ndarray, velocities: np.ndarray, m: float = 1.0) -> None:
        """Add one configuration: positions [R], velocities [sqrt(E/m)], mass [m]."""
        r = np.asarray(positions, dtype=float)
        v = np.asarray(velocities, dtype=float)
        c = v - v.mean(axis=0)
        # the kinetic temperature of each particle, m |c|^2 / D
        e = 0.5 * m * np.sum(c * c, axis=1) if c.shape[1] == 2 else m * np.sum(c * c, axis=1) / 3
        counts = np.zeros((len(self.shapes), self.n_bins))
        energy = np.zeros_like(counts)
        for i, shape in enumerate(self.shapes):
            index = np.searchsorted(self.edges, surface_distance(r, shape, self.box), "right") - 1
            keep = (index >= 0) & (index < self.n_bins)
            counts[i] = np.bincount(index[keep], minlength=self.n_bins)
            energy[i] = np.bincount(index[keep], weights=e[keep], minlength=self.n_bins)
        self.counts.append(counts)
        self.energy.append(energy)
        if self.has_axis:
            along, across = axis_coordinates(r, self.origin, self.axis, self.box)
            n_axis = self.axis_edges.size - 1
            index = np.searchsorted(self.axis_edges, along, "right") - 1
            keep = (np.abs(across) <= AXIS_HALF_WIDTH) & (index >= 0) & (index < n_axis)
            self.axis_counts.append(np.bincount(index[keep], minlength=n_axis).astype(float))
            self.axis_energy.append(np.bincount(index[keep], weights=e[keep], minlength=n_axis))

    @property
    def n_samples(self) -> int:
        """Configurations added."""
        return len(self.counts)

    def state(self) -> dict[str, Any]:
        """(samples, intruders, bins) counts and energies [E]; (samples, bins) on the axis."""
        if not self.active:
            return {}
        shape = (self.n_samples, len(self.shapes), self.n_bins)
        state: dict[str, Any] = {
            "counts": np.array(self.counts, dtype=float).reshape(shape),
            "energy": np.array(self.energy, dtype=float).reshape(shape),
        }
        if self.has_axis:
            axis_shape = (len(self.axis_counts), self.axis_edges.size - 1)
            state["axis_counts"] = np.array(self.axis_counts, dtype=float).reshape(axis_shape)
            state["axis_energy"] = np.array(self.axis_energy, dtype=float).reshape(axis_shape)
        return state

    def from_state(self, state: Mapping[str, Any]) -> IntruderProfiles:
        """Continue from :meth:`state`."""
        if not self.active:
            return self
        shape = (None, len(self.shapes), self.n_bins)
        counts = as_array(state["counts"], "counts", self.name, shape)
        energy = as_array(state["energy"], "energy", self.name, shape)
        if counts.shape != energy.shape:
            raise ValueError(f"{self.name}: counts {counts.shape} and energy {energy.shape}")
        self.counts, self.energy = list(counts), list(energy)
        if self.has_axis:
            axis_shape = (counts.shape[0], self.axis_edges.size - 1)
            self.axis_counts = list(
                as_array(state["axis_counts"], "axis_counts", self.name, axis_shape)
            )
            self.axis_energy = list(
                as_array(state["axis_energy"], "axis_energy", self.name, axis_shape)
            )
        return self

    def to_dataset(self) -> xr.Dataset:
        """The profiles with errors (module docstring); empty before the first sample."""
        if not self.active or not self.n_samples:
            return xr.Dataset()
        t_mf = self.context.t_mf
        counts, energy = np.array(self.counts), np.array(self.energy)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_area = np.where(self.areas > 0, counts / self.areas, math.nan)
        density, density_err = column_means(per_area)
        temperature, temperature_err = column_ratios(energy, counts)
        dims = ("intruder", "surface_distance")
        centre = 0.5 * (self.edges[:-1] + self.edges[1:])
        note = f"; {self.n_samples} samples"
        per, gas, measure = (
            ("1/R^3", "sphere", "volume") if self.three else ("1/R^2", "disk", "area")
        )
        data: dict[str, Any] = {
            "density_profile": (dims, density, {"units": per, "long_name":
                f"number density of gas-{gas} centres against the distance from each "
                f"intruder's surface (counts / free bin {measure} / samples)" + note}),
            "density_profile_err": (dims, density_err, {"units": per, "long_name":
                "standard error of density_profile (block averages over the samples)"}),
            "temperature_profile": (dims, temperature / t_mf, {"units": "T_MF", "long_name":
                f"kinetic temperature of the peculiar velocities of the {gas}s at each "
                "distance from each intruder's surface" + note}),
            "temperature_profile_err": (dims, temperature_err / t_mf, {"units": "T_MF",
                "long_name": "standard error of temperature_profile (block averages)"}),
            # the 2D name, the same for every consumer; units and long_name say volume in 3D
            "surface_bin_area": (dims, self.areas, {"units": per.replace("1/", ""),
                "long_name": f"free {measure} of each surface-distance bin: its shell outside "
                "every intruder and periodic image"}),
        }  # fmt: skip
        coords: dict[str, Any] = {
            "intruder": intruder_coordinate(len(self.shapes)),
            "surface_distance": ("surface_distance", centre, {"units": "R", "long_name":
                f"distance of a gas {gas}'s centre from the intruder's surface (bin centre; "
                "contact at 1 R)"}),
            "surface_distance_lower": ("surface_distance", self.edges[:-1], {"units": "R",
                "long_name": "lower edge of the surface-distance bin"}),
            "surface_distance_upper": ("surface_distance", self.edges[1:], {"units": "R",
                "long_name": "upper edge of the surface-distance bin"}),
        }  # fmt: skip
        if self.has_axis:
            data.update(self._axis_variables(t_mf, note))
            axis_centre = 0.5 * (self.axis_edges[:-1] + self.axis_edges[1:])
            coords["axis_position"] = ("axis_position", axis_centre, {"units": "R",
                "long_name": "position along the axis A -> B (minimum image) from the "
                f"midpoint of A and B, of {gas}s within {AXIS_HALF_WIDTH:g} R of the axis "
                "(bin centre)"})  # fmt: skip
        return xr.Dataset(data, coords=coords)

    def _axis_variables(self, t_mf: float, note: str) -> dict[str, Any]:
        counts, energy = np.array(self.axis_counts), np.array(self.axis_energy)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_area = np.where(self.axis_area > 0, counts / self.axis_area, math.nan)
        density, density_err = column_means(per_area)
        temperature, temperature_err = column_ratios(energy, counts)
        dims = ("axis_position",)
        strip = f"within {AXIS_HALF_WIDTH:g} R of the axis through the centres of A and B"
        per, gas, measure = (
            ("1/R^3", "sphere", "volume") if self.three else ("1/R^2", "disk", "area")
        )
        region = "cylinder" if self.three else "strip"
        return {
            "axis_density": (dims, density, {"units": per, "long_name":
                f"number density of gas-{gas} centres {strip}" + note}),
            "axis_density_err": (dims, density_err, {"units": per, "long_name":
                "standard error of axis_density (block averages over the samples)"}),
            "axis_temperature": (dims, temperature / t_mf, {"units": "T_MF", "long_name":
                f"kinetic temperature of the peculiar velocities of the {gas}s {strip}" + note}),
            "axis_temperature_err": (dims, temperature_err / t_mf, {"units": "T_MF",
                "long_name": "standard error of axis_temperature (block averages)"}),
            "axis_bin_area": (dims, self.axis_area, {"units": per.replace("1/", ""),
                "long_name": f"free {measure} of each axis bin: its part of the {region} "
                "outside the intruders"}),
        }  # fmt: skip
