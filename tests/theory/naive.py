"""Slow, obviously-correct references for the theory tests.

Everything here is written from the paper (equations by their ``\\label``,
numbered in ``docs/physics/equations.md``) and from the corrections of
``docs/physics/corrections.md``, not from ``src/``: plain loops, SciPy's
general-purpose solvers and quadratures, no tables, no vectorisation tricks.
The only things taken from the package are the Enskog coefficients of a state
(:class:`HydroCoefficients`, itself tested against the formulas in
``test_enskog.py``) and, where a test says so, the integrand G(k) of
``force.pressure_integrand`` (itself tested against
:func:`pressure_integrand_lyapunov` below).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, linalg

D = 2  # spatial dimension

# --- fluctuating hydrodynamics -------------------------------------------------


def hydro_matrices(k: float, c, m22: str = "corrected") -> tuple[np.ndarray, np.ndarray]:
    """M(k) and C(k) of ``Eq:Mmatrix`` and ``Eq:C22C33C44``, built element by element.

    ``c`` is a HydroCoefficients.  Corrections of docs/physics/corrections.md (1, 3): viscosities
    are kinematic (nu, nu_l), "c" is kappa, and M22 carries (1 - alpha^2)
    unless ``m22="misprint"``, which uses the paper's printed (1 - alpha)^2.
    Fields ordered (n, T, v_l, v_t).
    """
    T, n, rho, p = c.temperature, c.n, c.rho, c.pressure
    if m22 == "corrected":
        inel22 = 1.0 - c.alpha**2
    elif m22 == "misprint":
        inel22 = (1.0 - c.alpha) ** 2
    else:
        raise ValueError(m22)
    M = np.zeros((4, 4), dtype=complex)
    M[0, 2] = 1j * k * n
    M[1, 0] = (1.0 - c.alpha**2) * c.omega * T / D * c.dlnf_dn
    M[1, 1] = 2.0 * c.kappa * k**2 / (D * n) + 3.0 * c.omega * inel22 / (2.0 * D)
    M[1, 2] = 2j * k * p / (D * n)
    M[2, 0] = 1j * k / n * c.dp_drho
    M[2, 1] = 1j * k * p / (rho * T)
    M[2, 2] = c.nu_l * k**2
    M[3, 3] = c.nu * k**2
    C = np.zeros((4, 4))
    C[1, 1] = 8.0 * T * c.noise / (D * rho) + 8.0 * c.kappa * T**2 / (D**2 * n**2) * k**2
    C[2, 2] = 2.0 * n * c.noise / rho**2 + 2.0 * c.nu_l * T / rho * k**2
    C[3, 3] = 2.0 * n * c.noise / rho**2 + 2.0 * c.nu * T / rho * k**2
    return M, C


def lyapunov_structure_factors(k, c, m22: str = "corrected") -> np.ndarray:
    """S(k) solving M S + S M^H = C (``Eq:Sevolution`` at steady state), one k at a time.

    M^T(-k) = M^H(k) because every odd power of k in M carries a factor i.
    """
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    out = np.empty(ks.shape + (4, 4), dtype=complex)
    for i, kk in enumerate(ks):
        M, C = hydro_matrices(float(kk), c, m22)
        out[i] = linalg.solve_continuous_lyapunov(M, C.astype(complex))
    return out


def pressure_integrand_lyapunov(k, c, gp: float, gpp: float) -> np.ndarray:
    """G(k) = g'(n) S_nT + T g''(n) S_nn / 2 (``Eq:PressureExp3``) from the Lyapunov S."""
    S = lyapunov_structure_factors(k, c)
    return gp * S[:, 0, 1].real + 0.5 * c.temperature * gpp * S[:, 0, 0].real


# --- fluctuation pressure and force (paper, section III and VI) ------------------

EPSREL = 1e-10  # requested relative accuracy of every SciPy quadrature here


def pressure_dblquad(
    length: float, G, k_perp: float, k_max: float, epsrel: float = EPSREL
) -> float:
    """p(l) = (1/pi^2) Int_{2pi/l}^{k_max} dk_x Int_{k_perp}^{k_max} dk_y G(|k|).

    The d^2k / (2 pi)^2 measure over both signs of k_x and k_y
    (docs/physics/corrections.md, section 5).  A free length shorter than
    2 pi / k_max holds no mode: p = 0.  ``G`` takes a scalar |k|.
    """
    q = 2.0 * math.pi / length
    if q >= k_max:
        return 0.0
    val, _ = integrate.dblquad(
        lambda ky, kx: float(G(math.hypot(kx, ky))),
        q,
        k_max,
        k_perp,
        k_max,
        epsabs=0.0,
        epsrel=epsrel,
    )
    return val / math.pi**2


def disk_pair_force(G, distance: float, radius: float, L: float, k_max: float) -> float:
    """x force on B of two disks of radius R_I on the x axis (Eq:Din-Dout to Eq:EffectiveForce).

    D_in(y) = D_AB - 2 sqrt(R_I^2 - y^2), D_out(y) = L - D_AB - 2 sqrt(R_I^2 - y^2),
    F = Int_{-R_I}^{R_I} dy Delta p(y) with Delta p(y) = p(D_in) - p(D_out)
    (the paper's Delta p over pi^2, the k-space measure of docs/physics/corrections.md, 5).
    The integrand is even in y; y = R_I sin(t) removes the square root at the
    rim, and the kink where D_in(y) = 2 pi / k_max is passed to quad.
    """
    k_perp = 2.0 * math.pi / L

    def integrand(t: float) -> float:
        y = radius * math.sin(t)
        chord = 2.0 * math.sqrt(max(radius**2 - y**2, 0.0))
        d_in, d_out = distance - chord, L - distance - chord
        dp = pressure_dblquad(d_in, G, k_perp, k_max) - pressure_dblquad(d_out, G, k_perp, k_max)
        return dp * radius * math.cos(t)

    points = []
    cutoff = 2.0 * math.pi / k_max
    for gap in (distance, L - distance):
        half_chord = 0.5 * (gap - cutoff)
        if 0.0 < half_chord < radius:
            points.append(math.asin(math.sqrt(radius**2 - half_chord**2) / radius))
    val, _ = integrate.quad(
        integrand, 0.0, 0.5 * math.pi, epsabs=0.0, epsrel=1e-9, points=points or None, limit=200
    )
    return 2.0 * val


def ellipse_constants(a: float, b: float, theta: float) -> tuple[float, float, float]:
    """(c1, c2, c3) of the paper's section VI for an ellipse at angle theta."""
    s, co = math.sin(theta), math.cos(theta)
    ab2 = a * a * b * b
    return (
        (b * b * co * co + a * a * s * s) / ab2,
        (b * b * s * s + a * a * co * co) / ab2,
        (b * b - a * a) * s * co / ab2,
    )


def ellipse_pair_geometry(
    a: float, b: float, theta_a: float, theta_b: float, distance: float, L: float
):
    """x1..x4(y), D_in(y), D_out(y) and y_max of the paper's section VI (A at the origin)."""
    c1, c2, c3 = ellipse_constants(a, b, theta_a)
    c4, c5, c6 = ellipse_constants(a, b, theta_b)

    def xs(y: float) -> tuple[float, float, float, float]:
        ra = math.sqrt(max((c1 + (c3**2 - c1 * c2) * y**2) / c1**2, 0.0))
        rb = math.sqrt(max((c4 + (c6**2 - c4 * c5) * y**2) / c4**2, 0.0))
        x1 = -c3 / c1 * y - ra
        x2 = -c3 / c1 * y + ra
        x3 = distance - c6 / c4 * y - rb
        x4 = distance - c6 / c4 * y + rb
        return x1, x2, x3, x4

    def d_in(y: float) -> float:
        x1, x2, x3, x4 = xs(y)
        return x3 - x2

    def d_out(y: float) -> float:
        x1, x2, x3, x4 = xs(y)
        return L - x4 + x1

    y_max = min(c1 / math.sqrt(c1**2 * c2 - c3**2 * c1), c4 / math.sqrt(c4**2 * c5 - c6**2 * c4))
    return xs, d_in, d_out, y_max


def ellipse_pair_force(
    G, a: float, b: float, theta_a: float, theta_b: float, distance: float, L: float, k_max: float
) -> float:
    """x force on B of two ellipses, ``Eq:PressureDiffEllipses`` and ``Eq:ForceEllipse``.

    Delta p(y) = Int_{2pi/D_in}^{2pi/D_out} dk_x Int dk_y G / pi^2
    = p(D_in) - p(D_out), integrated over [-y_max, y_max] (y = y_max sin t).
    Where a free length crosses 2 pi / k_max (p = 0 below it) the kink is
    located by bracketing on a fine grid and passed to quad.
    """
    from scipy.optimize import brentq

    k_perp = 2.0 * math.pi / L
    _, d_in, d_out, y_max = ellipse_pair_geometry(a, b, theta_a, theta_b, distance, L)
    cutoff = 2.0 * math.pi / k_max

    def integrand(t: float) -> float:
        y = y_max * math.sin(t)
        dp = pressure_dblquad(d_in(y), G, k_perp, k_max) - pressure_dblquad(
            d_out(y), G, k_perp, k_max
        )
        return dp * y_max * math.cos(t)

    ts = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 4001)
    points = []
    for gap in (d_in, d_out):
        vals = np.array([gap(y_max * math.sin(t)) - cutoff for t in ts])
        for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
            points.append(
                brentq(
                    lambda t, g=gap: g(y_max * math.sin(t)) - cutoff, ts[i], ts[i + 1], xtol=1e-14
                )
            )
    val, _ = integrate.quad(
        integrand,
        -0.5 * math.pi,
        0.5 * math.pi,
        epsabs=0.0,
        epsrel=1e-9,
        limit=200,
        points=points or None,
    )
    return val


# --- geometry --------------------------------------------------------------------


def ellipse_boundary(
    x: float, y: float, a: float, b: float, theta: float, n: int = 2000
) -> np.ndarray:
    """n points on the boundary of an ellipse, shape (n, 2)."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    u, v = a * np.cos(t), b * np.sin(t)
    co, s = math.cos(theta), math.sin(theta)
    return np.column_stack((x + co * u - s * v, y + s * u + co * v))


def quadratic_value(
    points: np.ndarray, x: float, y: float, a: float, b: float, theta: float
) -> np.ndarray:
    """(r - c)^T Q (r - c) of an ellipse at the points, Q from the rotation directly."""
    co, s = math.cos(theta), math.sin(theta)
    dx, dy = points[..., 0] - x, points[..., 1] - y
    u = co * dx + s * dy  # along the major axis
    v = -s * dx + co * dy
    return (u / a) ** 2 + (v / b) ** 2


def free_lengths_brute(
    shapes, index: int, coordinate: float, axis: str, lx: float, ly: float
) -> tuple[float, float]:
    """Free lengths before/after intruder ``index`` on one line, by listing every chord.

    All chords of all intruders and of their periodic images (shifts -2..2 box
    sides in both directions) on the line are laid out on the real axis; the
    free length before the intruder's own chord [lo, hi] is lo minus the largest
    end <= lo, after it the smallest start >= hi minus hi (its own images at
    +-L included).  ``shapes`` are (x, y, a, b, theta) tuples.
    """
    intervals = []
    own = None
    for j, (x, y, a, b, theta) in enumerate(shapes):
        for i in range(-2, 3):
            for k in range(-2, 3):
                cx, cy = x + i * lx, y + k * ly
                c1, c2, c3 = ellipse_constants(a, b, theta)
                if axis == "x":
                    off, centre = coordinate - cy, cx
                    p1, p2 = c1, c2
                else:
                    off, centre = coordinate - cx, cy
                    p1, p2 = c2, c1
                disc = p1 + (c3 * c3 - p1 * p2) * off * off
                if disc < 0:
                    continue
                mid = centre - c3 / p1 * off
                lo, hi = mid - math.sqrt(disc) / p1, mid + math.sqrt(disc) / p1
                intervals.append((lo, hi))
                if j == index and i == 0 and k == 0:
                    own = (lo, hi)
    lo, hi = own
    before = lo - max(h for (l_, h) in intervals if h <= lo + 1e-12 and (l_, h) != own)
    after = min(l_ for (l_, h) in intervals if l_ >= hi - 1e-12 and (l_, h) != own) - hi
    return before, after


def local_sonine_loop(positions, velocities, box, cells_x, cells_y):
    """Cell by cell: (sum n mu4_hat, sum n mu2sq_hat) by solving each cell's 2 x 2 system.

    E S4 and E S2^2 of n draws about their own mean, from <|c|^4> = mu4 and
    <|c|^2> = mu2 of an isotropic 2D distribution (written out by expanding
    w_i = v_i - sum_j v_j / n and keeping the pairings that survive):
    E S4 = (n-1)/n^2 [(n^2-3n+3) mu4 + 2(2n-3) mu2^2],
    E S2^2 = (n-1)^2/n mu4 + (n-1)(n^2-2n+2)/n mu2^2.
    """
    lx, ly = box
    m4 = m2sq = 0.0
    for i in range(cells_x):
        for j in range(cells_y):
            inside = [
                k
                for k, (x, y) in enumerate(positions)
                if int(x % lx * cells_x / lx) == i and int(y % ly * cells_y / ly) == j
            ]
            n = len(inside)
            if n < 3:
                continue
            v = np.array([velocities[k] for k in inside])
            w = v - v.mean(axis=0)
            s2 = sum(float(a @ a) for a in w)
            s4 = sum(float(a @ a) ** 2 for a in w)
            system = np.array(
                [
                    [(n - 1) * (n * n - 3 * n + 3) / n**2, 2 * (n - 1) * (2 * n - 3) / n**2],
                    [(n - 1) ** 2 / n, (n - 1) * (n * n - 2 * n + 2) / n],
                ]
            )
            mu4, mu2sq = np.linalg.solve(system, [s4, s2 * s2])
            m4 += n * mu4
            m2sq += n * mu2sq
    return m4, m2sq
