"""Intruders and the periodic box: the one description used by theory and simulation.

Contract: a shape is a frozen dataclass with a centre (x, y) [R] and a
quadratic form; :meth:`chord` gives where a line parallel to an axis enters
and leaves it, :func:`overlap` says whether two shapes intersect and
:func:`contact_distance` at which centre-to-centre distance along a
direction they touch.

Conventions: lengths in units of the gas-particle radius R; a :class:`Box` spans
[0, lx) x [0, ly) (x [0, lz) in three dimensions) with periodic boundaries; a
:class:`Sphere` is the one intruder shape of a three-dimensional box, disks
and ellipses those of a two-dimensional one; an :class:`Ellipse` has semi-axes
a >= b and its major axis at angle ``theta`` [radians] from the x axis
(the configuration file and the command line take degrees).  Both shapes are
the set (r - c)^T Q (r - c) <= 1 with

    Q = [[c1, c3], [c3, c2]],
    c1 = (b^2 cos^2 theta + a^2 sin^2 theta) / (a^2 b^2),
    c2 = (b^2 sin^2 theta + a^2 cos^2 theta) / (a^2 b^2),
    c3 = (b^2 - a^2) sin theta cos theta / (a^2 b^2),

the c1, c2, c3 of the paper's Eq. (28), in its section V (there for
intruders A and B; c4, c5, c6 are those of B).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

Axis = Literal["x", "y"]
Axis3 = Literal["x", "y", "z"]

MAX_GAS_PHI = 0.70
"""Densest gas (area fraction outside the intruders) a simulation starts from.

The hard-disk fluid ends near 0.70 (Bernard & Krauth 2011); the
configuration, :class:`~drivengas.md.simulation.Simulation` and the
initial-state builder all check against this one value.
"""


def max_gas_disks(free_area: float, radius: float = 1.0) -> int:
    """Most disks of ``radius`` [R] whose area fraction of ``free_area`` [R^2] is <= MAX_GAS_PHI.

    Where N is rounded from a requested area fraction, the rounding alone
    can put the gas a fraction of a disk over :data:`MAX_GAS_PHI` (phi =
    0.70 in an empty box of 200 R: 8913 disks, 0.700025); callers cap N here.
    """
    return int(MAX_GAS_PHI * free_area / (math.pi * radius * radius))


MAX_GAS_ETA = 0.49
"""Densest gas (volume fraction outside the intruders) a three-dimensional simulation starts from.

The hard-sphere fluid freezes at 0.494 (Hoover & Ree, J. Chem. Phys. 49,
3609, 1968; fluid and crystal coexist up to 0.545): beyond it the stable
state is no longer the homogeneous fluid the theory and the validations
describe.  0.49 stays below the freezing point and its later estimates
(0.4917, Fernandez et al. 2012).
"""


def max_gas_fraction(dimensions: int) -> float:
    """:data:`MAX_GAS_PHI` (2D, an area fraction) or :data:`MAX_GAS_ETA` (3D, a volume fraction)."""
    return MAX_GAS_PHI if dimensions == 2 else MAX_GAS_ETA


def max_gas_particles(free_measure: float, dimensions: int, radius: float = 1.0) -> int:
    """Most particles of ``radius`` [R] within :func:`max_gas_fraction` of ``free_measure``.

    ``free_measure``: the free area [R^2] (2D, then :func:`max_gas_disks`)
    or volume [R^3] (3D, spheres of volume 4/3 pi R^3).
    """
    if dimensions == 2:
        return max_gas_disks(free_measure, radius)
    return int(MAX_GAS_ETA * free_measure / (4.0 / 3.0 * math.pi * radius**3))


@dataclass(frozen=True)
class Box:
    """Periodic rectangular box [0, lx) x [0, ly), or [0, lx) x [0, ly) x [0, lz), sides in R.

    ``lz`` is None for the two-dimensional box of disks and ellipses and a
    length for the three-dimensional box of spheres.
    """

    lx: float
    ly: float
    lz: float | None = None

    def __post_init__(self) -> None:
        for name in ("lx", "ly") if self.lz is None else ("lx", "ly", "lz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"box {name} = {value} must be a positive length (in R)")

    @classmethod
    def square(cls, side: float) -> Box:
        """Square box of side ``side`` [R]."""
        return cls(float(side), float(side))

    @classmethod
    def cube(cls, side: float) -> Box:
        """Cubic box of side ``side`` [R]."""
        return cls(float(side), float(side), float(side))

    @property
    def dimensions(self) -> int:
        """2 or 3."""
        return 2 if self.lz is None else 3

    @property
    def sides(self) -> tuple[float, ...]:
        """(lx, ly) or (lx, ly, lz) [R]."""
        return (self.lx, self.ly) if self.lz is None else (self.lx, self.ly, self.lz)

    @property
    def area(self) -> float:
        """Area of the two-dimensional box, lx ly [R^2] (of a 3D box: its x-y face)."""
        return self.lx * self.ly

    @property
    def volume(self) -> float:
        """Volume of a three-dimensional box [R^3]; ValueError for a 2D box."""
        if self.lz is None:
            raise ValueError("a two-dimensional box has an area, not a volume")
        return self.lx * self.ly * self.lz

    @property
    def measure(self) -> float:
        """The box's area (2D) [R^2] or volume (3D) [R^3]."""
        return self.area if self.lz is None else self.volume

    def length(self, axis: Axis3) -> float:
        """Side along ``axis`` [R]."""
        if axis == "z":
            if self.lz is None:
                raise ValueError("a two-dimensional box has no z side")
            return self.lz
        return self.lx if axis == "x" else self.ly


class _Conic:
    """Shared geometry of a centred quadratic form (disk or ellipse)."""

    x: float
    y: float

    @property
    def quadratic_form(self) -> tuple[float, float, float]:
        """The (c1, c2, c3) of the shape; see the module docstring."""
        raise NotImplementedError

    @property
    def center(self) -> tuple[float, float]:
        """Centre (x, y) [R]."""
        return (self.x, self.y)

    @property
    def area(self) -> float:
        """Area [R^2]."""
        c1, c2, c3 = self.quadratic_form
        return math.pi / math.sqrt(c1 * c2 - c3 * c3)

    @property
    def measure(self) -> float:
        """The area [R^2] (a sphere's measure is its volume)."""
        return self.area

    def half_extent(self, axis: Axis) -> float:
        """Half the width of the shape's projection on ``axis`` [R].

        For the y axis this is the paper's y_max = sqrt(c1 / (c1 c2 - c3^2))
        = c1 / sqrt(c1^2 c2 - c3^2 c1).
        """
        c1, c2, c3 = self.quadratic_form
        det = c1 * c2 - c3 * c3
        return math.sqrt((c2 if axis == "x" else c1) / det)

    def chord(self, coordinate: ArrayLike, axis: Axis) -> tuple[np.ndarray, np.ndarray]:
        """Where lines parallel to ``axis`` cross the shape [R].

        Parameters
        ----------
        coordinate : array_like
            The perpendicular coordinate of each line (y for ``axis="x"``),
            absolute, not wrapped [R].
        axis : {"x", "y"}
            Direction of the lines.

        Returns
        -------
        lo, hi : numpy.ndarray
            Entry and exit coordinates along ``axis`` (absolute), NaN where
            the line misses the shape.  For ``axis="x"`` these are the
            paper's x1, x2 (intruder A) and x3, x4 (intruder B):
            x = -(c3/c1) Y -+ sqrt((c1 + (c3^2 - c1 c2) Y^2) / c1^2).
        """
        c1, c2, c3 = self.quadratic_form
        if axis == "y":  # the same formula with x and y exchanged
            c1, c2 = c2, c1
            offset = np.asarray(coordinate, dtype=float) - self.x
            centre = self.y
        else:
            offset = np.asarray(coordinate, dtype=float) - self.y
            centre = self.x
        disc = c1 + (c3 * c3 - c1 * c2) * offset**2
        # A line at the very end of the range (to round-off) touches the shape.
        disc = np.where((disc < 0) & (disc > -1e-12 * c1), 0.0, disc)
        root = np.sqrt(np.where(disc >= 0, disc, np.nan)) / c1
        mid = centre - (c3 / c1) * offset
        return mid - root, mid + root

    def inverse_form(self) -> np.ndarray:
        """Q^{-1} [R^2], the matrix of the Perram-Wertheim contact function."""
        c1, c2, c3 = self.quadratic_form
        return np.linalg.inv(np.array([[c1, c3], [c3, c2]]))

    def contains(self, points: ArrayLike) -> np.ndarray:
        """Whether points (shape (..., 2), absolute, not wrapped) lie inside."""
        p = np.asarray(points, dtype=float)
        dx, dy = p[..., 0] - self.x, p[..., 1] - self.y
        c1, c2, c3 = self.quadratic_form
        return c1 * dx * dx + 2 * c3 * dx * dy + c2 * dy * dy < 1.0

    def moved(self, x: float, y: float) -> _Conic:
        """The same shape centred at (x, y)."""
        from dataclasses import replace

        return replace(self, x=float(x), y=float(y))  # type: ignore[type-var]


@dataclass(frozen=True)
class Disk(_Conic):
    """Circular intruder of radius ``radius`` [R] centred at (x, y) [R]."""

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"intruder radius = {self.radius} must be > 0 (in R)")

    @property
    def quadratic_form(self) -> tuple[float, float, float]:
        """(1/r^2, 1/r^2, 0)."""
        inv = 1.0 / self.radius**2
        return (inv, inv, 0.0)

    @property
    def shape(self) -> str:
        """``"disk"``."""
        return "disk"


@dataclass(frozen=True)
class Ellipse(_Conic):
    """Elliptical intruder centred at (x, y) [R].

    Parameters
    ----------
    x, y : float
        Centre [R].
    a, b : float
        Semi-major and semi-minor axes [R], a >= b > 0.
    theta : float
        Angle of the major axis from the x axis [radians].
    """

    x: float
    y: float
    a: float
    b: float
    theta: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.b) and self.b > 0):
            raise ValueError(f"ellipse b = {self.b} must be > 0 (in R)")
        if not (math.isfinite(self.a) and self.a >= self.b):
            raise ValueError(
                f"ellipse a = {self.a} must be >= b = {self.b} (a is the semi-major axis)"
            )

    @property
    def quadratic_form(self) -> tuple[float, float, float]:
        """(c1, c2, c3) of the paper's section V (Eq. (28))."""
        a2, b2 = self.a**2, self.b**2
        s, c = math.sin(self.theta), math.cos(self.theta)
        ab2 = a2 * b2
        return (
            (b2 * c * c + a2 * s * s) / ab2,
            (b2 * s * s + a2 * c * c) / ab2,
            (b2 - a2) * s * c / ab2,
        )

    @property
    def eccentricity(self) -> float:
        """epsilon = sqrt(1 - b^2 / a^2) (``Eq:eccentricity``)."""
        return math.sqrt(1.0 - (self.b / self.a) ** 2)

    @property
    def shape(self) -> str:
        """``"ellipse"``."""
        return "ellipse"


@dataclass(frozen=True)
class Sphere:
    """Spherical intruder of radius ``radius`` [R] centred at (x, y, z) [R], in a 3D box."""

    x: float
    y: float
    z: float
    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"intruder radius = {self.radius} must be > 0 (in R)")

    @property
    def center(self) -> tuple[float, float, float]:
        """Centre (x, y, z) [R]."""
        return (self.x, self.y, self.z)

    @property
    def volume(self) -> float:
        """Volume 4/3 pi r^3 [R^3]."""
        return 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def measure(self) -> float:
        """The volume [R^3] (a disk's or an ellipse's measure is its area)."""
        return self.volume

    def half_extent(self, axis: Axis3) -> float:
        """Half the width of the projection on ``axis``: the radius [R]."""
        return self.radius

    def moved(self, x: float, y: float, z: float) -> Sphere:
        """The same sphere centred at (x, y, z)."""
        return Sphere(float(x), float(y), float(z), self.radius)

    @property
    def shape(self) -> str:
        """``"sphere"``."""
        return "sphere"


Intruder = Disk | Ellipse
Intruder3 = Sphere
AnyIntruder = Disk | Ellipse | Sphere

SHAPES: tuple[str, ...] = ("disk", "ellipse")
"""The intruder shapes of a 2D box, as the configuration and the command line name them."""

SHAPES_3D: tuple[str, ...] = ("sphere",)
"""The intruder shapes of a three-dimensional box."""


def shapes_for(dimensions: int) -> tuple[str, ...]:
    """The intruder shapes of a box of ``dimensions`` (2 or 3)."""
    if dimensions == 2:
        return SHAPES
    if dimensions == 3:
        return SHAPES_3D
    raise ValueError(f"dimensions = {dimensions!r} must be 2 or 3")


def contact_function(first: Intruder, second: Intruder, separation: ArrayLike) -> float:
    """Perram-Wertheim contact function of two ellipses.

    F = max over lambda in [0, 1] of lambda (1 - lambda) r^T G(lambda)^{-1} r,
    G = (1 - lambda) Q_1^{-1} + lambda Q_2^{-1}, with r the centre-to-centre
    vector.  F < 1: the shapes overlap; F = 1: they touch; F > 1: apart
    (Perram & Wertheim, J. Comput. Phys. 58, 409, 1985).  For two disks
    F = |r|^2 / (r_1 + r_2)^2.
    """
    from scipy.optimize import minimize_scalar

    r = np.asarray(separation, dtype=float)
    a_inv, b_inv = first.inverse_form(), second.inverse_form()

    def negative(lam: float) -> float:
        G = (1.0 - lam) * a_inv + lam * b_inv
        return -lam * (1.0 - lam) * float(r @ np.linalg.solve(G, r))

    res = minimize_scalar(negative, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-12})
    return -float(res.fun)


def contact_distance(first: AnyIntruder, second: AnyIntruder, direction: ArrayLike) -> float:
    """Centre-to-centre distance [R] at which two shapes touch along ``direction``.

    With both orientations fixed and the centre of ``second`` at
    ``first.center + s u`` (u the unit vector along ``direction``), the
    shapes overlap for 0 <= s < s_c, touch at s = s_c and are apart beyond
    (the set of separations at which two convex shapes overlap is convex
    and contains 0).  The Perram-Wertheim function (:func:`contact_function`)
    is quadratic in the separation, F(s u) = s^2 F(u), since G(lambda) does
    not depend on it; hence s_c = 1 / sqrt(F(u)) in closed form, with no root
    to bracket.  For two disks s_c = r_1 + r_2 in every direction.

    Parameters
    ----------
    first, second : Disk, Ellipse or Sphere
        The two shapes (two spheres, or two of disks and ellipses); only
        their sizes and orientations enter, not their centres.
    direction : array_like, shape (2,) or, for spheres, (3,)
        Direction from the centre of ``first`` to that of ``second``; any
        nonzero length.

    Returns
    -------
    float
        s_c [R].  The same for ``-direction`` and for the shapes exchanged
        (both are centrally symmetric).

    Raises
    ------
    ValueError
        If ``direction`` is zero or not finite.
    """
    if isinstance(first, Sphere) and isinstance(second, Sphere):
        w = np.asarray(direction, dtype=float).reshape(3)
        if not (np.all(np.isfinite(w)) and np.any(w != 0)):
            raise ValueError(f"direction = {tuple(w.tolist())} must be a finite nonzero vector")
        return first.radius + second.radius
    if isinstance(first, Sphere) or isinstance(second, Sphere):
        raise ValueError("a sphere cannot meet a disk or an ellipse: they need different boxes")
    u = np.asarray(direction, dtype=float).reshape(2)
    norm = float(np.hypot(u[0], u[1]))
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f"direction = {tuple(u.tolist())} must be a finite nonzero vector")
    if isinstance(first, Disk) and isinstance(second, Disk):
        return first.radius + second.radius
    return 1.0 / math.sqrt(contact_function(first, second, u / norm))


def phi_gas(n_particles: float, box: Box, intruders: Iterable[AnyIntruder] = ()) -> float:
    """Packing fraction of the gas outside the intruders, N v_1 / (box measure - intruders').

    The one definition of phi_gas: the density the gas of a run actually
    has, which the theory's homogeneous gas must be given to compare with it
    (the configuration's ``system.phi`` is N v_1 / box measure, the
    intruders' share included).  In two dimensions the measure is the area
    and v_1 = pi R^2 (an area fraction); in three it is the volume and
    v_1 = 4/3 pi R^3 (a volume fraction, often called eta).

    Parameters
    ----------
    n_particles : float
        Gas particles N (any real number: the theory's equivalent N = phi L^2 / pi too).
    box : Box
        The periodic box [R].
    intruders : iterable of Disk, Ellipse or Sphere
        The intruders, assumed not to overlap each other [R].

    Returns
    -------
    float
        phi_gas [1], with R = 1.
    """
    free = box.measure - sum(body.measure for body in intruders)
    if not free > 0:
        what = "area" if box.dimensions == 2 else "volume"
        unit = "R^2" if box.dimensions == 2 else "R^3"
        raise ValueError(f"the intruders cover the box (free {what} {free:g} {unit})")
    particle = math.pi if box.dimensions == 2 else 4.0 / 3.0 * math.pi
    return float(n_particles) * particle / free


def periodic_separation(first: Intruder, second: Intruder, box: Box) -> np.ndarray:
    """Separations from ``first`` to all nine nearest images of ``second``, shape (9, 2) [R]."""
    return np.array(_image_separations(first, second, box))


def _image_separations(first: Intruder, second: Intruder, box: Box) -> list[tuple[float, float]]:
    # the rows of periodic_separation as floats: a few intruders are checked
    # in microseconds, without arrays
    dx = (second.x - first.x) % box.lx
    dy = (second.y - first.y) % box.ly
    return [(dx + i * box.lx, dy + j * box.ly) for i in (-1, 0, 1) for j in (-1, 0, 1)]


def _spheres_overlap(first: Sphere, second: Sphere, box: Box | None) -> bool:
    d = [second.x - first.x, second.y - first.y, second.z - first.z]
    if box is not None:
        d = [di - side * round(di / side) for di, side in zip(d, box.sides, strict=True)]
    return math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2) <= (first.radius + second.radius) * (
        1.0 + 1e-12
    )


def _disks_overlap(first: Disk, second: Disk, box: Box | None) -> bool:
    # the contact function of two disks is |r|^2 / (r_1 + r_2)^2: the nearest
    # image, component by component, decides
    dx, dy = second.x - first.x, second.y - first.y
    if box is not None:
        dx, dy = dx % box.lx, dy % box.ly
        dx, dy = min(dx, box.lx - dx), min(dy, box.ly - dy)
    reach = first.radius + second.radius
    return dx * dx + dy * dy <= reach * reach * (1.0 + 1e-12)


def overlap(first: AnyIntruder, second: AnyIntruder, box: Box | None = None) -> bool:
    """Whether two intruders overlap or touch (periodic images too when ``box`` is given)."""
    if isinstance(first, Sphere) or isinstance(second, Sphere):
        if not (isinstance(first, Sphere) and isinstance(second, Sphere)):
            raise ValueError("a sphere cannot meet a disk or an ellipse: they need different boxes")
        return _spheres_overlap(first, second, box)
    if isinstance(first, Disk) and isinstance(second, Disk):
        return _disks_overlap(first, second, box)
    if box is None:
        seps = [(second.x - first.x, second.y - first.y)]
    else:
        seps = _image_separations(first, second, box)
    reach = (
        first.half_extent("x") + second.half_extent("x"),
        first.half_extent("y") + second.half_extent("y"),
    )
    for r in seps:
        if abs(r[0]) > reach[0] or abs(r[1]) > reach[1]:
            continue  # bounding boxes apart (touching ones are checked: touching counts)
        if contact_function(first, second, r) <= 1.0 + 1e-12:
            return True
    return False


def validate_intruders(intruders: tuple[AnyIntruder, ...] | list[AnyIntruder], box: Box) -> None:
    """Raise ValueError unless every intruder fits in ``box`` and none overlap.

    An intruder fits when its projections are shorter than the box sides
    (otherwise it would touch its own periodic image).  Messages name the
    intruder (by index and label A, B, C, ...), the value and the limit; a
    sphere in a two-dimensional box, or a disk or an ellipse in a
    three-dimensional one, is refused the same way.
    """
    allowed = shapes_for(box.dimensions)
    for i, body in enumerate(intruders):
        if body.shape not in allowed:
            raise ValueError(
                f"intruder {label(i)} is a {body.shape}: a {box.dimensions}D box holds intruders "
                f"of shape {', '.join(allowed)}"
            )
        for axis in ("x", "y") if box.dimensions == 2 else ("x", "y", "z"):
            width = 2.0 * (
                body.radius if isinstance(body, Disk) else body.half_extent(axis)  # type: ignore[arg-type]
            )
            side = box.length(axis)  # type: ignore[arg-type]
            if not width < side:
                raise ValueError(
                    f"intruder {label(i)} is {width:g} R wide along {axis}, "
                    f"which does not fit in the box side {side:g} R (must be < {side:g} R)"
                )
    for i, first in enumerate(intruders):
        for j in range(i + 1, len(intruders)):
            if overlap(first, intruders[j], box):
                at_i = ", ".join(f"{c:g}" for c in first.center)
                at_j = ", ".join(f"{c:g}" for c in intruders[j].center)
                raise ValueError(
                    f"intruders {label(i)} at ({at_i}) and {label(j)} at ({at_j}) overlap or "
                    "touch (in the periodic box): move them apart so that a gap is left between "
                    "them"
                )


def label(index: int) -> str:
    """Intruder label: A, B, C, ... for indices 0, 1, 2, ... (then I26, I27, ...)."""
    return chr(ord("A") + index) if index < 26 else f"I{index}"
