"""Event-driven simulation of randomly driven inelastic disks (or spheres) around fixed intruders.

Contract: :class:`Simulation` sets up a state from physical parameters (or
takes a :class:`~drivengas.md.state.State`), and :meth:`Simulation.run`
advances it by a number of collisions or a span of time in one compiled call,
returning the :class:`RunResult` of that call.  A run is a pure function of
(parameters, seed): the same inputs give the same bits, however the run is cut
into calls.

Reduced units: disk radius R = 1, mass m = 1, k_B = 1; temperatures [energy]
and times [R sqrt(m / energy)] in whatever energy unit ``temperature`` and
``noise`` share (drivengas.units proposes T_MF).

Two and three dimensions: the box decides (:attr:`drivengas.geometry.Box.dimensions`).
A three-dimensional box holds hard spheres of radius R, sphere intruders, and
is run by the same loop compiled for three dimensions
(:mod:`drivengas.md._kernels_3d`); ``phi_gas`` is then the volume fraction,
at most :data:`~drivengas.geometry.MAX_GAS_ETA`, and the Enskog quantities
(mean free time, T_MF) are the hard spheres' (:mod:`drivengas.theory.hard_spheres`).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numba
import numpy as np

from drivengas.geometry import (
    Box,
    Disk,
    Ellipse,
    Sphere,
    max_gas_fraction,
    max_gas_particles,
    validate_intruders,
)
from drivengas.geometry import phi_gas as gas_area_fraction
from drivengas.md._kernels import for_dimensions, pcg64
from drivengas.md._kernels import layout as k
from drivengas.md.initial import MELT_COLLISIONS, initial_positions
from drivengas.md.state import State
from drivengas.theory import enskog

R = 1.0
"""Disk radius [R] (reduced units)."""

SIGMA = 2.0 * R
"""Disk diameter [R]."""

GIVEN_POSITIONS_TOLERANCE = 1e-10
"""Overlap [R] that given positions may have: a pair that has just collided sits
at 2R less round-off (a few 1e-14 R at box sides of hundreds of R), and
positions taken from a running simulation must be accepted back; the engine
treats such a pair as touching."""

DEFAULT_ELASTIC_THRESHOLD = 1e-3
"""Elastic threshold in units of the thermal speed sqrt(T_ref / m): collisions
approaching slower than this are elastic.  A fraction ~ threshold^2 / 4 = 2.5e-7
of collisions is affected, whose energy share is ~ threshold^4: invisible in
any measurement, but it rules out inelastic collapse (McNamara & Young's
infinite sequence of ever weaker collisions)."""

DEFAULT_COLLAPSE_FACTOR = 100.0
"""The run stops with :class:`InelasticCollapseError` when the collision rate per
particle exceeds this multiple of Enskog's at the current kinetic temperature."""

DEFAULT_SYNC_INTERVAL = 100.0
"""Undriven runs: all particles are brought to a common time and the queue
rebuilt every this many mean free times (keeps the local clock small, so
event times keep their digits)."""


DEFAULT_CALENDAR_WIDTH = 4.0
"""Calendar-queue bin width in units of t_mf / N (measured fastest near 1-4)."""


SORT_MIN_PARTICLES = 20_000
"""From this N on, disks are renumbered in cell order (cache locality)."""

SORT_MIN_SPHERES = 3_000
"""From this N on, spheres are renumbered in cell order: a rebuild's pair search
meets 5-6 spheres per sphere at eta = 0.2, whose rows are then near in memory
(driven spheres at N = 4000: 1.05-1.08 times as fast; ``docs/developer/engine.md``)."""


def sorts_by_default(n_particles: int, dimensions: int) -> bool:
    """Whether a run of ``n_particles`` renumbers them in cell order unless told.

    From :data:`SORT_MIN_PARTICLES` disks or :data:`SORT_MIN_SPHERES` spheres on.
    """
    return n_particles >= (SORT_MIN_PARTICLES if dimensions == 2 else SORT_MIN_SPHERES)


SORT_INTERVAL = 20.0
"""Spatial re-sort interval [mean free times] (rounded to resynchronisations)."""


class InelasticCollapseError(RuntimeError):
    """The collision rate per particle blew up (inelastic collapse)."""


@dataclass(frozen=True)
class RunResult:
    """What one :meth:`Simulation.run` call did (differences over the call).

    Attributes
    ----------
    collisions, wall_collisions : int
        Particle-particle and particle-intruder collisions.
    crossings : int
        Cell crossings.
    bath_steps : int
        Bath steps with kicks; ``kicks`` = bath_steps x N velocity kicks.
    kicks : int
        Individual particle kicks.
    invalid_events : int
        Stale collision candidates popped and re-predicted.
    duration : float
        Simulated time covered [time].
    virial : float
        Sum over collisions of m Delta v_i . r_ij [m R^2 / time].
    energy_injected, energy_lost_pp, energy_lost_wall : float
        Kinetic energy put in by kicks, lost in particle and intruder collisions
        [energy].
    approach_energy : float
        Sum over disk-disk collisions of m v_n^2 / 4, v_n the normal approach
        speed [energy]; see :attr:`collision_temperature`.
    energy_start, energy_end : float
        Total kinetic energy at the start and end of the call [energy].
    impulse : numpy.ndarray
        (K, D) impulse received by each intruder [m R / time].
    angular_impulse : numpy.ndarray
        (K,) its moment about each intruder's centre, sum of (r - c) x J
        (z component, positive counter-clockwise) [m R^2 / time]; in three
        dimensions (K, 3), the moment's vector.
    surface_impulse : numpy.ndarray
        (K, N_SURFACE_BINS) its normal part, sum of |J| binned by the polar
        angle of the contact point (``_kernels.layout``) [m R / time]; in
        three dimensions by the polar angle from the box's x-axis.
    cpu_seconds : float
        Process CPU time of the call (time.process_time) [s].
    n_particles : int
        N.
    box_area : float
        Lx Ly [R^2] (of a three-dimensional box: its x-y face; see ``box_measure``).
    dimensions : int
        2 or 3.
    box_measure : float
        The box's area (2D) [R^2] or volume (3D) [R^3].
    """

    collisions: int
    wall_collisions: int
    crossings: int
    bath_steps: int
    kicks: int
    invalid_events: int
    duration: float
    virial: float
    energy_injected: float
    energy_lost_pp: float
    energy_lost_wall: float
    approach_energy: float
    energy_start: float
    energy_end: float
    impulse: np.ndarray
    angular_impulse: np.ndarray
    surface_impulse: np.ndarray
    cpu_seconds: float
    n_particles: int
    box_area: float
    dimensions: int = 2
    box_measure: float = math.nan

    @property
    def energy_balance(self) -> float:
        """(E_end - E_start) - (injected - lost): zero up to round-off [energy]."""
        return (self.energy_end - self.energy_start) - (
            self.energy_injected - self.energy_lost_pp - self.energy_lost_wall
        )

    @property
    def collision_frequency(self) -> float:
        """Collisions per particle per time, omega = 2 N_coll / (N t) [1 / time]."""
        if self.duration == 0:
            return math.nan
        return 2.0 * self.collisions / (self.n_particles * self.duration)

    @property
    def collision_temperature(self) -> float:
        """Mean m v_n^2 / 4 over disk-disk collisions, T_coll [energy].

        Each collision loses (1 - alpha^2) m v_n^2 / 4 (above the elastic
        threshold), and if the colliding pairs are Maxwellian at T (molecular
        chaos), v_n over collisions is distributed as |v_n| exp(-m v_n^2 / 4T),
        so T_coll = T: the mean loss per collision (1 - alpha^2) T of
        ``docs/physics/hydrodynamics.md``, section 3.  T_coll / T below 1 means the pairs that
        collide approach more slowly than uncorrelated ones at the mean
        temperature would.
        """
        if self.collisions == 0:
            return math.nan
        return self.approach_energy / self.collisions

    def compressibility_factor(self, temperature: float) -> float:
        """Z = p / (n T) from the collision virial at temperature T [energy].

        p V = N T + W / (D t), W = sum over collisions of m Delta v_i . r_ij
        (the virial theorem for impulsive forces in D dimensions: p A = N T +
        W / (2 t) for disks, p V = N T + W / (3 t) for spheres), so Z = 1 + W /
        (D N T t).  Exact for elastic particles (T constant); for a driven gas
        pass the time-averaged temperature.  With intruders, the
        gas-intruder virial is not included.
        """
        if self.duration == 0:
            return math.nan
        d = self.dimensions
        return 1.0 + self.virial / (d * self.n_particles * temperature * self.duration)

    @property
    def force(self) -> np.ndarray:
        """(K, D) mean force on each intruder, impulse / duration [m R / time^2]."""
        return self.impulse / self.duration


def contact_surface(body: Disk | Ellipse | Sphere) -> float:
    """The surface a gas particle's centre touches body on: its R-offset shape's [R or R^2].

    The perimeter 2 pi (r + R) of a disk, 4 pi (r + R)^2 of a sphere, and
    for an ellipse its own perimeter (Ramanujan's second approximation,
    1.2e-5 below the exact one at b/a = 0.1) plus 2 pi R, exactly that of
    the offset curve.  The rate of gas-intruder collisions per particle of an
    ideal gas at T = 1 is n S sqrt(1/(2 pi)) / N = S / (V_free sqrt(2 pi))
    (m = 1): the collapse check's share of the intruders.
    """
    if isinstance(body, Sphere):
        return 4.0 * math.pi * (body.radius + R) ** 2
    if isinstance(body, Disk):
        return 2.0 * math.pi * (body.radius + R)
    h = ((body.a - body.b) / (body.a + body.b)) ** 2
    ramanujan = math.pi * (body.a + body.b) * (1.0 + 3.0 * h / (10.0 + math.sqrt(4.0 - 3.0 * h)))
    return ramanujan + 2.0 * math.pi * R


def _intruder_table(intruders, k=k) -> np.ndarray:
    """The intruder rows of the layout ``k`` (2D: disks and ellipses; 3D: spheres)."""
    table = np.zeros((max(len(intruders), 0), k.N_INTR))
    for n, body in enumerate(intruders):
        if isinstance(body, Disk):
            table[n] = (body.x, body.y, k.DISK, body.radius, body.radius, 1.0, 0.0)
        elif isinstance(body, Ellipse):
            table[n] = (
                body.x,
                body.y,
                k.ELLIPSE,
                body.a,
                body.b,
                math.cos(body.theta),
                math.sin(body.theta),
            )
        elif isinstance(body, Sphere) and k.DIMENSIONS == 3:
            table[n] = (body.x, body.y, k.DISK, body.radius, body.radius, 1.0, 0.0, body.z)
        else:
            raise TypeError(
                f"intruder {n} is a {type(body).__name__}, not a "
                + ("Disk or Ellipse" if k.DIMENSIONS == 2 else "Sphere")
            )
    return table


def _intruder_cells(intruders, table, lx, ly, ncx, ncy, lz=0.0, ncz=1):
    """CSR lists of the intruders whose R-offset shape overlaps each cell.

    Disks: exact circle-rectangle test with radius R_I + R (nearest image).
    Ellipses: every cell in the bounding box of the offset shape
    (conservative; cells inside the ellipse never hold a particle).
    Spheres (three dimensions, ``lz`` and ``ncz`` given): the exact
    sphere-cuboid test with radius R_I + R.
    """
    wx, wy = lx / ncx, ly / ncy
    three = lz > 0.0
    wz = lz / ncz if three else 1.0
    pairs = []
    for n, body in enumerate(intruders):
        hx, hy = body.half_extent("x") + R, body.half_extent("y") + R
        x0, y0 = table[n, 0], table[n, 1]
        z_range = [0]
        z0 = 0.0
        if three:
            z0, hz = table[n, 7], body.radius + R
            z_range = list(range(math.floor((z0 - hz) / wz), math.floor((z0 + hz) / wz) + 1))
        for cz in z_range:
            for cy in range(math.floor((y0 - hy) / wy), math.floor((y0 + hy) / wy) + 1):
                for cx in range(math.floor((x0 - hx) / wx), math.floor((x0 + hx) / wx) + 1):
                    if table[n, k.IKIND] == k.DISK:
                        # nearest point of the (unwrapped) cell to the centre
                        px = min(max(x0, cx * wx), (cx + 1) * wx)
                        py = min(max(y0, cy * wy), (cy + 1) * wy)
                        d2 = (px - x0) ** 2 + (py - y0) ** 2
                        if three:
                            pz = min(max(z0, cz * wz), (cz + 1) * wz)
                            d2 += (pz - z0) ** 2
                        if d2 > (body.radius + R) ** 2:
                            continue
                    layer = (cz % ncz) * ncx * ncy if three else 0
                    pairs.append((layer + (cy % ncy) * ncx + (cx % ncx), n))
    pairs = sorted(set(pairs))
    cstart = np.zeros(ncx * ncy * (ncz if three else 1) + 1, dtype=np.int32)
    clist = np.array([p[1] for p in pairs], dtype=np.int32)
    for c, _ in pairs:
        cstart[c + 1] += 1
    cstart = np.cumsum(cstart).astype(np.int32)
    return cstart, clist


class Simulation:
    """Driven (or free) inelastic hard disks (or spheres) in a periodic box around fixed intruders.

    Parameters
    ----------
    box : Box or float
        The periodic box, or the side of a square one [R].  A box with three
        sides (``Box.cube(L)``, ``Box(Lx, Ly, Lz)``) makes a gas of hard
        spheres with sphere intruders.
    n_particles : int, optional
        Number of gas disks (spheres) N (give this or ``phi_gas``).
    phi_gas : float, optional
        Area fraction of the gas outside the intruders, N pi R^2 / (box area
        - intruder area), <= 0.70 (:func:`drivengas.geometry.phi_gas`; not the
        configuration's ``system.phi``, which counts the intruders' area too).
        In three dimensions the volume fraction N 4/3 pi R^3 / (free
        volume), <= 0.49 (:data:`~drivengas.geometry.MAX_GAS_ETA`).
    phi : float, optional
        The same as ``phi_gas`` (its earlier name).
    alpha : float
        Normal restitution between disks, 0 < alpha <= 1.
    alpha_wall : float, optional
        Normal restitution with intruders (default ``alpha``).
    temperature : float
        Initial temperature T_0 [energy]: velocities are Gaussian, with zero
        total momentum, rescaled to kinetic energy exactly N T_0 (3D: 3/2 N T_0).
    noise : float
        White-noise strength Gamma [m^2 R^2 / time^3]; 0: undriven.  Kicks of
        variance 2 Gamma dt / m^2 per component every bath step dt.
    dt : float
        Bath step in mean free times t_mf = 1 / omega_Enskog(phi, T_ref), with
        T_ref = T_MF(phi, alpha, Gamma) when driven inelastically, else T_0.
        The default 0.2 is in the white-noise limit at the reference state:
        from dt = 0.05 to 0.4, T, a2, Z, S(k) and the intruder force stay
        the same within 2e-4, 1e-4, 2e-4, 1 % and 0.003 T_MF/R
        (``validation/dt_force.py``; a fit linear in dt bounds the force's
        bias at dt = 0.2 to +0.001 +- 0.002 T_MF/R).
    intruders : sequence of Disk or Ellipse, or of Sphere
        Fixed intruders of infinite mass (from :mod:`drivengas.geometry`):
        disks and ellipses in a 2D box, spheres in a 3D one.
    seed : int
        Seed of a numpy SeedSequence; spawns the initial-state and the
        bath-kick streams.
    remove_mean_kick : bool
        Subtract the mean kick at every bath step (total momentum conserved).
    elastic_threshold : float
        Elastic threshold in units of sqrt(T_ref / m) (see
        :data:`DEFAULT_ELASTIC_THRESHOLD`); 0 switches the guard off.
    collapse_factor : float
        See :data:`DEFAULT_COLLAPSE_FACTOR`.
    sync_interval : float
        Undriven runs only: resynchronisation interval in mean free times.
    positions, velocities : array_like, optional
        (N, D) initial state instead of a random one [R], [R / time].
    queue : {"calendar", "heap"}
        Event queue: calendar queue (O(1), default, faster) or binary heap.
        Both give exact event order; ties break differently, so the two
        give different (equally valid) trajectories.
    sort_particles : bool, optional
        Renumber particles in cell order now and then (default: from
        :data:`SORT_MIN_PARTICLES` disks or :data:`SORT_MIN_SPHERES` spheres on,
        :func:`sorts_by_default`); speed only, readers keep the original order.
    calendar_width : float
        Calendar bin width in units of t_mf / N (about the mean time between
        events of the whole system); affects speed only.

    Notes
    -----
    Order of operations of :meth:`run` (one compiled call, no Python per event)::

        rebuild the queue if the state is new or was edited
        while collisions < target:
            e = earliest pending event (calendar queue or heap top)
            if the bath step ends at or before e:      # kicks come first
                if the step end is after t_end: clock = t_end; stop
                every SORT_EVERY steps renumber particles by cell
                one pass: advance each particle to the step end, clock = 0,
                    kick it (x, then y, then z in 3D; particle order)
                rebuild all predictions up to the next step end (O(N))
                continue
            if e is after t_end: clock = t_end; stop
            clock = time of e
            collision with a stale partner -> re-predict that particle
            disk-disk collision -> advance both, apply the rule, count, virial,
                                   re-predict both (3 x 3 cells; 3 x 3 x 3 in 3D)
            disk-intruder       -> advance, reflect, add the impulse, re-predict
            cell crossing       -> advance, move cell, scan the 3 (3D: 9) new cells
            every CHECK_EVERY collisions: collapse check (stop with a status)

    Undriven runs use the same loop with no kicks and a step of
    ``sync_interval`` mean free times (resynchronisation only).

    A measurement made between calls (positions(), velocities()) sees the
    state after the last processed event, or at t_end exactly; the kicks
    of a bath step that ends exactly at t_end have already been applied
    (so ``run(time=k * sim.dt)`` makes exactly k bath steps).

    Why this order: kicks at a step end come before any event at that
    instant, so that all predictions of the new step use kicked velocities;
    collision targets are checked after each collision, so a run cut into
    calls processes exactly the same events as one call (bit for bit).
    """

    def __init__(
        self,
        box: Box | float,
        n_particles: int | None = None,
        *,
        phi_gas: float | None = None,
        phi: float | None = None,
        alpha: float = 1.0,
        alpha_wall: float | None = None,
        temperature: float = 1.0,
        noise: float = 0.0,
        dt: float = 0.2,
        intruders=(),
        seed: int = 0,
        remove_mean_kick: bool = False,
        elastic_threshold: float = DEFAULT_ELASTIC_THRESHOLD,
        collapse_factor: float = DEFAULT_COLLAPSE_FACTOR,
        sync_interval: float = DEFAULT_SYNC_INTERVAL,
        positions=None,
        velocities=None,
        queue: str = "calendar",
        sort_particles: bool | None = None,
        calendar_width: float = DEFAULT_CALENDAR_WIDTH,
    ) -> None:
        if not isinstance(box, Box):
            box = Box.square(float(box))
        d = box.dimensions
        kernels = for_dimensions(d)
        lay = kernels.layout
        theory = enskog.for_dimensions(d)
        intruders = tuple(intruders)
        validate_intruders(intruders, box)
        axes = ("x", "y") if d == 2 else ("x", "y", "z")
        for n, body in enumerate(intruders):
            for axis, side in zip(axes, box.sides, strict=True):
                if not body.half_extent(axis) + 2 * R < 0.5 * side:
                    raise ValueError(
                        f"intruder {n} reaches {body.half_extent(axis):g} R along "
                        f"{axis}: "
                        f"must be < {0.5 * side - 2 * R:g} R (half the box side - 2R)"
                    )
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha = {alpha} must be in (0, 1]")
        alpha_wall = alpha if alpha_wall is None else float(alpha_wall)
        if not 0.0 < alpha_wall <= 1.0:
            raise ValueError(f"alpha_wall = {alpha_wall} must be in (0, 1]")
        if not (temperature > 0 and math.isfinite(temperature)):
            raise ValueError(f"temperature = {temperature} must be > 0")
        if not (noise >= 0 and math.isfinite(noise)):
            raise ValueError(f"noise = {noise} must be >= 0")
        if not dt > 0:
            raise ValueError(f"dt = {dt} must be > 0 (in mean free times)")
        lx, ly = box.lx, box.ly
        cells_per_side = [int(side / (SIGMA * (1 + 1e-9))) for side in box.sides]
        ncx, ncy = cells_per_side[0], cells_per_side[1]
        ncz = cells_per_side[2] if d == 3 else 1
        if min(cells_per_side) < 3:
            sides = " x ".join(f"{side:g}" for side in box.sides)
            raise ValueError(
                f"box {sides} R is too small: each side must be >= {3 * SIGMA * (1 + 1e-9):.6g} R"
            )
        free = box.measure - sum(b.measure for b in intruders)
        volume_1 = math.pi * R * R if d == 2 else 4.0 / 3.0 * math.pi * R**3
        if phi is not None and phi_gas is not None:
            raise ValueError("give phi_gas or its alias phi, not both")
        phi_gas = phi if phi_gas is None else phi_gas
        if (n_particles is None) == (phi_gas is None):
            raise ValueError("give exactly one of n_particles and phi_gas")
        if n_particles is None:
            assert phi_gas is not None
            n_particles = int(round(phi_gas * free / volume_1))
            if phi_gas <= max_gas_fraction(d):  # rounding N must not push phi over the limit
                n_particles = min(n_particles, max_gas_particles(free, d, R))
        n_particles = int(n_particles)
        if n_particles < 2:
            raise ValueError(f"n_particles = {n_particles} must be >= 2")
        self.box = box
        self.dimensions = d
        """2 or 3 (the box's)."""
        self.intruders = intruders
        self.phi_gas = gas_area_fraction(n_particles * R * R, box, intruders)
        self.alpha, self.alpha_wall = float(alpha), alpha_wall
        self.noise = float(noise)
        self.seed = seed
        driven = noise > 0
        if driven and alpha < 1:
            self.t_ref = float(theory.t_mf(self.phi_gas, alpha, noise))
        else:
            self.t_ref = float(temperature)
        self.mean_free_time = float(theory.mean_free_time(self.phi_gas, self.t_ref))
        self.dt = (dt if driven else sync_interval) * self.mean_free_time
        """Bath step (driven) or resynchronisation interval (undriven) [time]."""

        table = _intruder_table(intruders, lay)
        if len(table):
            table[:, 0] %= lx
            table[:, 1] %= ly
            if d == 3:
                table[:, lay.IZ] %= box.lz
        if d == 2:
            cstart, clist = _intruder_cells(intruders, table, lx, ly, ncx, ncy)
        else:
            cstart, clist = _intruder_cells(intruders, table, lx, ly, ncx, ncy, box.lz, ncz)
        init_seq, dyn_seq = np.random.SeedSequence(seed).spawn(2)
        rng_init = np.random.default_rng(init_seq)

        params = np.zeros(k.N_PARAMS)
        iparams = np.zeros(k.N_IPARAMS, dtype=np.int64)
        params[k.ALPHA] = alpha
        params[k.ALPHA_W] = alpha_wall
        params[k.V_THR] = elastic_threshold * math.sqrt(self.t_ref)
        params[k.DT] = self.dt
        params[k.KICK_SIGMA] = math.sqrt(2.0 * noise * self.dt) if driven else 0.0
        iparams[k.REMOVE_MEAN] = int(bool(remove_mean_kick))
        params[k.COLLAPSE_FACTOR] = collapse_factor
        # collisions per particle per unit time at T = 1, as the collapse check
        # counts them (a gas-gas one for both particles)
        params[k.OMEGA_COEF] = float(theory.collision_frequency(self.phi_gas, 1.0)) + sum(
            contact_surface(body) for body in intruders
        ) / (free * math.sqrt(2.0 * math.pi))
        iparams[k.CHECK_EVERY] = max(4 * n_particles, 1000)
        if queue not in ("calendar", "heap"):
            raise ValueError(f"queue = {queue!r} must be 'calendar' or 'heap'")
        iparams[k.QUEUE] = k.QUEUE_CALENDAR if queue == "calendar" else k.QUEUE_HEAP
        params[k.Q_INV_W] = n_particles / (calendar_width * self.mean_free_time)
        n_buckets = 1 << max(int(n_particles - 1).bit_length(), 4)
        if sort_particles is None:
            sort_particles = sorts_by_default(n_particles, d)
        if sort_particles:
            # every ~SORT_INTERVAL mean free times, at a resynchronisation
            iparams[k.SORT_EVERY] = max(1, round(SORT_INTERVAL * self.mean_free_time / self.dt))

        melt = False
        user_positions = positions is not None
        if positions is None:
            positions, method = initial_positions(
                box.sides, n_particles, table, rng_init, self.phi_gas, R
            )
            melt = method in ("lattice", "compressed")
        positions = np.asarray(positions, dtype=float)
        if positions.shape != (n_particles, d):
            raise ValueError(
                f"positions must have shape ({n_particles}, {d}), got {positions.shape}"
            )
        positions = np.mod(positions, box.sides)

        n = n_particles
        geo = np.zeros(lay.N_GEO)
        geo[[lay.LX, lay.LY, lay.WX, lay.WY, lay.RAD, lay.SIG2]] = (
            lx, ly, lx / ncx, ly / ncy, R, SIGMA * SIGMA
        )  # fmt: skip
        if d == 3:
            lz = box.sides[2]
            geo[lay.LZ], geo[lay.WZ] = lz, lz / ncz
        # the state's arrays as layout.FIELDS declares them: zeros, then the given ones
        n_cells = ncx * ncy * ncz
        sizes = dict(n=n, buckets=n_buckets, cells=n_cells, k=len(table), listed=len(clist))
        arrays = lay.zeros(lay.SAVED, sizes)
        arrays.update(
            geo=geo,
            gi=np.array(cells_per_side, dtype=np.int64),
            params=params,
            iparams=iparams,
            intr=table,
            cstart=cstart,
            clist=clist,
            pid=np.arange(n, dtype=np.int64),
        )
        arrays["qhead"][:] = -1  # empty buckets
        self._state = State(**arrays, rng=np.random.default_rng(dyn_seq))
        self._state.pf[:, lay.X : lay.X + d] = positions
        kernels.cells.build_cells(self._state.engine_arrays())
        self._sort()
        if user_positions and self.overlaps(tol=GIVEN_POSITIONS_TOLERANCE):
            raise ValueError(
                f"the given positions overlap "
                f"({self.overlaps(tol=GIVEN_POSITIONS_TOLERANCE)} pairs closer than 2R, or "
                f"particles within R of an intruder, by more than {GIVEN_POSITIONS_TOLERANCE:g} R)"
            )
        if melt:
            self._melt(rng_init)
        if velocities is None:
            velocities = self._thermal_velocities(rng_init, n, temperature, d)
        self.set_velocities(velocities)

    # -- state --------------------------------------------------------------
    @classmethod
    def from_state(cls, state: State) -> Simulation:
        """Continue from a :class:`State` (checkpoint); only ``run`` and readers."""
        sim = cls.__new__(cls)
        sim._state = state
        sim.dimensions = state.dimensions
        return sim

    @property
    def phi(self) -> float:
        """The same as :attr:`phi_gas`, the gas's area fraction outside the intruders."""
        return self.phi_gas

    @property
    def state(self) -> State:
        """The engine state (plain arrays + Generator)."""
        return self._state

    @property
    def n_particles(self) -> int:
        """N."""
        return self._state.n_particles

    @property
    def time(self) -> float:
        """Simulated time [time]."""
        return self._state.time

    def positions(self) -> np.ndarray:
        """Positions at the current time, (N, D) [R]."""
        return self._state.positions()

    def velocities(self) -> np.ndarray:
        """Velocities, (N, D) [R / time]."""
        return self._state.velocities()

    def temperature_with_drift(self) -> float:
        """Kinetic energy per particle over D / 2 [energy], the gas's mean velocity included.

        Equal to the temperature of a gas at rest; the temperature a run
        reports is :meth:`peculiar_temperature`, about the mean velocity.
        """
        return self._state.temperature_with_drift()

    def peculiar_temperature(self) -> float:
        """Kinetic temperature about the gas's mean velocity [energy] (m = 1, any D).

        :func:`drivengas.analysis.velocity.peculiar_temperature` of the
        current velocities: what ``temperature`` in a run's results means.
        """
        from drivengas.analysis.velocity import peculiar_temperature

        return peculiar_temperature(self.velocities())

    def temperature(self) -> float:
        """Deprecated name of :meth:`temperature_with_drift`."""
        import warnings

        warnings.warn(
            "Simulation.temperature() includes the gas's drift; call "
            "temperature_with_drift() for that, or peculiar_temperature() for the "
            "temperature a run reports",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.temperature_with_drift()

    def set_velocities(self, velocities) -> None:
        """Replace all velocities [R / time]; predictions are redone at the next run."""
        s = self._state
        v = np.asarray(velocities, dtype=float)
        d = s.dimensions
        if v.shape != (s.n_particles, d):
            raise ValueError(f"velocities must have shape ({s.n_particles}, {d}), got {v.shape}")
        self._synchronise()
        s.pf[:, s.layout.VX : s.layout.VX + d] = v[s.pid]  # rows may be re-sorted
        s.counters[k.C_READY] = 0

    def _sort(self) -> None:
        # renumber rows in cell order when the spatial sort is on (large N)
        s = self._state
        if s.iparams[k.SORT_EVERY] > 0:
            s.kernels.cells.sort_by_cell(s.engine_arrays())

    def _synchronise(self) -> None:
        # bring every particle to the current time (only when the state is edited)
        s = self._state
        s.pf[:, s.layout.X : s.layout.X + s.dimensions] = s.row_positions(wrap=False)
        s.pf[:, s.layout.T] = s.local_time

    @staticmethod
    def _thermal_velocities(rng, n, temperature, dimensions=2) -> np.ndarray:
        # Gaussian, zero momentum, kinetic energy exactly D N T / 2
        v = rng.standard_normal((n, dimensions))
        v -= v.mean(axis=0)
        energy = n * temperature if dimensions == 2 else 0.5 * dimensions * n * temperature
        return v * math.sqrt(energy / (0.5 * np.sum(v * v)))

    def _melt(self, rng) -> None:
        """Forget a lattice start: elastic run, MELT_COLLISIONS[D] per particle."""
        s = self._state
        saved = s.params.copy()
        s.params[k.ALPHA] = s.params[k.ALPHA_W] = 1.0
        s.params[k.KICK_SIGMA] = 0.0
        s.params[k.DT] = math.inf
        s.params[k.COLLAPSE_FACTOR] = math.inf
        d = s.dimensions
        self.set_velocities(self._thermal_velocities(rng, s.n_particles, 1.0, d))
        self.run(collisions=MELT_COLLISIONS[d] * s.n_particles // 2)
        self._synchronise()
        s.pf[:, s.layout.X : s.layout.X + d] = s.row_positions()  # wrapped
        s.kernels.cells.build_cells(s.engine_arrays())
        self._sort()
        s.pf[:, s.layout.T] = 0.0
        s.params[:] = saved
        s.counters[:] = 0
        s.accum[:] = 0.0
        s.clock[:] = 0.0
        s.impulse[:] = 0.0
        s.angular_impulse[:] = 0.0
        s.surface_impulse[:] = 0.0

    # -- running ------------------------------------------------------------
    def _kernel_args(self, rng_words: np.ndarray, target: int, t_end: float) -> tuple:
        # the arguments of the event loop (engine.run_events): the state's
        # arrays as layout.FIELDS declares them, then the call's own
        return (self._state.engine_arrays(), rng_words, np.int64(target), float(t_end))

    def compile(self) -> float:
        """Compile the event loop for this state's arrays, or load it from numba's cache.

        :meth:`run` does this on its first call anyway; calling it first keeps
        the one-time cost out of a run's timing (``drivengas simulate`` does).
        On a first run of a fresh install numba compiles the engine (about
        20-25 s on one core, ``docs/performance/engine.md``); afterwards it loads the cached
        machine code (well under a second).  Changes nothing in the state.

        Returns
        -------
        float
            Wall-clock time it took [s].
        """
        wall0 = _time.perf_counter()
        words = pcg64.words_of(self._state.rng.bit_generator)  # a copy: the state is untouched
        args = self._kernel_args(words, 0, math.inf)
        self._state.kernels.engine.run_events.compile(tuple(numba.typeof(a) for a in args))
        return _time.perf_counter() - wall0

    def run(self, collisions: int | None = None, time: float | None = None) -> RunResult:
        """Advance by ``collisions`` disk-disk collisions and/or by ``time`` [time].

        Stops at whichever comes first.  Raises :class:`InelasticCollapseError`
        if the collision rate explodes, RuntimeError if nothing can ever happen.
        """
        if collisions is None and time is None:
            raise ValueError("give collisions and/or time")
        s = self._state
        c0 = s.counters.copy()
        a0 = s.accum.copy()
        imp0 = s.impulse.copy()
        ang0 = s.angular_impulse.copy()
        surf0 = s.surface_impulse.copy()
        t0 = s.time
        e0 = s.kinetic_energy()
        target = int(c0[k.C_PP] + collisions) if collisions is not None else np.iinfo(np.int64).max
        t_end = t0 + time if time is not None else math.inf
        cpu0 = _time.process_time()
        # the kernel draws from the generator's state as four words (no
        # numba Generator calls in its loop) and the words go back after
        rng_words = pcg64.words_of(s.rng.bit_generator)
        try:
            status = s.kernels.engine.run_events(*self._kernel_args(rng_words, target, t_end))
        finally:
            pcg64.set_words(s.rng.bit_generator, rng_words)
        cpu = _time.process_time() - cpu0
        dc = s.counters - c0
        da = s.accum - a0
        result = RunResult(
            collisions=int(dc[k.C_PP]),
            wall_collisions=int(dc[k.C_WALL]),
            crossings=int(dc[k.C_CROSS]),
            bath_steps=int(dc[k.C_STEPS]),
            kicks=int(dc[k.C_STEPS]) * s.n_particles,
            invalid_events=int(dc[k.C_INVALID]),
            duration=s.time - t0,
            virial=float(da[k.A_VIRIAL]),
            energy_injected=float(da[k.A_INJECTED]),
            energy_lost_pp=float(da[k.A_LOST_PP]),
            energy_lost_wall=float(da[k.A_LOST_WALL]),
            approach_energy=float(da[k.A_APPROACH]),
            energy_start=e0,
            energy_end=s.kinetic_energy(),
            impulse=s.impulse - imp0,
            angular_impulse=s.angular_impulse - ang0,
            surface_impulse=s.surface_impulse - surf0,
            cpu_seconds=cpu,
            n_particles=s.n_particles,
            box_area=float(s.geo[k.LX] * s.geo[k.LY]),
            dimensions=s.dimensions,
            box_measure=float(np.prod(s.box)),
        )
        if status == k.COLLAPSE:
            raise InelasticCollapseError(
                f"inelastic collapse at t = {s.time:.6g}: the collision rate per "
                f"particle exceeded {s.params[k.COLLAPSE_FACTOR]:g} x the expected one "
                "(Enskog's, and an ideal gas's on the intruders); raise the elastic "
                "threshold, alpha, or the noise, or move intruders whose surfaces are "
                "about one gas diameter (2R) apart, where a particle caught between "
                "them collides without end (the state is kept for inspection)"
            )
        if status == k.NO_EVENTS:
            raise RuntimeError("no event will ever happen (all particles at rest?)")
        if status == k.ELLIPSE_FAILURE:
            raise RuntimeError("the disk-ellipse contact solver did not converge")
        return result

    # -- checks -------------------------------------------------------------
    def overlaps(self, tol: float = 1e-9) -> int:
        """Count pairs closer than 2R - tol, particles within R - tol of intruders."""
        from scipy.spatial import cKDTree

        s = self._state
        clear_of_intruders = s.kernels.initial.clear_of_intruders
        r = s.positions()
        sides = s.box
        r = np.mod(r, sides)
        r[r >= sides] = 0.0  # mod can round up to the side itself
        tree = cKDTree(r, boxsize=sides)
        count = len(tree.query_pairs(SIGMA - tol))
        if len(s.intr):
            if s.dimensions == 2:
                count += int(np.sum(~clear_of_intruders(r, s.intr, sides[0], sides[1], R - tol)))
            else:
                clear = clear_of_intruders(r, s.intr, sides[0], sides[1], R - tol, sides[2])
                count += int(np.sum(~clear))
        return count

    def check_no_overlap(self, tol: float = 1e-9) -> None:
        """Raise AssertionError if any two bodies overlap by more than ``tol`` [R]."""
        n = self.overlaps(tol)
        if n:
            raise AssertionError(f"{n} overlapping pairs at t = {self.time:.6g}")
