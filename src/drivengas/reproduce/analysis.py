"""Simulation against theory, state point by state point: the numbers of the report.

Contract: :func:`study_table` turns a merged sweep (one study) into a Dataset
over its state points with replica-combined means and errors and the theory's
force in every reading at the same state; :func:`sign_change`,
:func:`reading_support`, :func:`reading_separation`, :func:`decide_reading`
and :func:`orientation_ratios` derive the report's comparisons from such
tables; :func:`measured_structure_force` puts the simulation's own structure
factors through the theory's force recipe; :func:`pool_profiles`,
:func:`add_contact_profiles` and :func:`boundary_dependence` give the gas at
the intruders and the force's dependence on the gas-intruder restitution.

Combining replicas.  Each replica's mean has a block-averaged standard error
sigma_r (correlation in time, :func:`drivengas.analysis.statistics.block_average`).
Replicas are independent and, within a state point, equally long, so the
point's value is the plain mean of the R replica means and its error
sqrt(sum sigma_r^2) / R (the ``"propagated"`` rule of
:func:`drivengas.analysis.statistics.combine_replicas`, which says when
each rule applies).  The replicas' scatter about that mean, chi^2 =
sum ((x_r - mean) / sigma_r)^2 with R - 1 degrees of freedom, is kept as a
check of the block errors (``*_chi2``); with two replicas it alone would be
too noisy an error estimate, which is why it is not used as the error.

When the data decide.  An error bar of a replica with fewer than
:data:`~drivengas.analysis.statistics.MIN_INTERVALS_FOR_ERRORS` intervals is
itself unreliable (no plateau of the blocking analysis can be seen), so such
points never decide anything below.  Two theory readings are told apart
(:func:`reading_separation`) when at some state point, with reliable errors,
their predictions of the same simulated quantity differ by more than
:data:`VERDICT_SIGMAS` = 3 standard errors of it: were either reading
exact, a Gaussian error would put the simulation that far towards the other
one with probability 0.13 %, and that one point alone gives their chi^2 a
difference of about 9 or more.  A reading is named the one the simulation
supports (:func:`decide_reading`) only when it has the least chi^2, is told
apart from every other reading, and its chi^2 is smaller than each other's by
:data:`CHI2_PREFERENCE` = 4 or more (a likelihood ratio of e^2 ~ 7).  Otherwise
the statistics needed are estimated from the present errors, which shrink
as 1 / sqrt(intervals).  A sign change of the force along the phi study
gives phi_c only when it is significant (:func:`sign_change`).

The intruders' boundary.  The theory has no gas-intruder restitution
alpha_wall; the simulated force at each alpha_wall is compared with the one
at the elastic wall, alpha_wall = 1 (:func:`boundary_dependence`).  The
points are independent simulations, so the difference F - F_1 has the error
sqrt(e^2 + e_1^2), and the force depends on alpha_wall only where that
difference exceeds :data:`VERDICT_SIGMAS` = 3 of its standard errors with
reliable errors, the rule that tells two theory readings apart.

Theory at a simulated state.  The theory is evaluated at the gas's own area
fraction phi_gas = N pi R^2 / (box area - intruder area) (the one T_MF is
computed from), for the simulated intruder layout, at T = T_MF: forces in
T_MF / R on B along A -> B, positive = repulsive, the simulation's convention.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from drivengas.analysis import statistics
from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS
from drivengas.config import Config, config_of_result
from drivengas.geometry import Box
from drivengas.sweep import OBSERVABLES, Sweep
from drivengas.theory import force, hydro
from drivengas.theory.force import STRUCTURES, ForceCalculator
from drivengas.theory.spheres import SphereForceCalculator

READINGS: tuple[str, ...] = tuple(STRUCTURES)
VERDICT_SIGMAS = 3.0
"""Standard errors by which two readings' predictions must differ at one state point
for the simulation to tell them apart (module docstring, :func:`reading_separation`)."""
CHI2_PREFERENCE = 4.0
"""Least chi^2 difference by which the supported reading beats every other one."""
PHI_C_SIGMAS = 2.0
"""Standard errors from zero of the points on each side of a significant sign change."""


def gas_phi(config: Config) -> float:
    """phi_gas = N pi R^2 / (box area - intruder area) of a configuration."""
    from drivengas.md.runner import phi_gas

    return float(phi_gas(config))


def combine_replicas(
    values: np.ndarray, errors: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(mean, error, chi^2, finished replicas) along the last axis (module docstring).

    The ``"propagated"`` rule of :func:`drivengas.analysis.statistics.combine_replicas`.
    NaN entries (replicas not finished, or without that observable) are left out.
    """
    combined = statistics.combine_replicas(values, errors, error="propagated")
    return combined.mean, combined.error, combined.chi2, combined.n_replicas


def combine_runs(runs: Sequence[xr.Dataset], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(mean, error) of :func:`combine_replicas` over result Datasets.

    Of the variables ``name`` and ``name_err`` (runs along the last axis), or
    of those scalar attributes where the runs hold no such variable.
    """
    if name in runs[0]:
        values = np.stack([run[name].values for run in runs], axis=-1)
        errors = np.stack([run[f"{name}_err"].values for run in runs], axis=-1)
    else:
        values = np.array([float(run.attrs[name]) for run in runs])
        errors = np.array([float(run.attrs[f"{name}_err"]) for run in runs])
    mean, err, _, _ = combine_replicas(values, errors)
    return mean, err


def _flat(sweep: Sweep, merged: xr.Dataset) -> xr.Dataset:
    """The merged study with its one grid axis (or none) as dimension ``point``."""
    if not sweep.axes:
        return merged.expand_dims("point")
    if len(sweep.axes) > 1:
        raise ValueError("a study has at most one grid axis")
    return merged.rename({sweep.axes[0].dim: "point"})


def _layout_coords(config: Config) -> dict[str, float]:
    a, b = config.intruders[0], config.intruders[1]
    dz = (b.z or 0.0) - (a.z or 0.0) if config.dimensions == 3 else 0.0
    return {
        "distance": math.hypot(b.x - a.x, b.y - a.y, dz),
        "theta_a": a.theta if a.shape == "ellipse" else math.nan,
        "theta_b": b.theta if b.shape == "ellipse" else math.nan,
    }


@functools.lru_cache(maxsize=64)
def _calculator(
    phi: float, alpha: float, lx: float, ly: float, structure: str, collisional_noise: bool
) -> ForceCalculator:
    """One calculator per state point: its pressure tables serve every layout there."""
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha, collisional_noise=collisional_noise)
    return ForceCalculator(coeffs, Box(lx, ly), structure)  # type: ignore[arg-type]


@functools.lru_cache(maxsize=64)
def _sphere_calculator(
    phi: float, alpha: float, sides: tuple[float, ...], structure: str, collisional_noise: bool
) -> SphereForceCalculator:
    """The 3D calculator of a state point (spheres in a periodic box of ``sides``)."""
    coeffs = hydro.HydroCoefficients.from_state(
        phi, alpha, collisional_noise=collisional_noise, dimensions=3
    )
    return SphereForceCalculator(coeffs, Box(*sides), structure)  # type: ignore[arg-type]


def theory_force(config: Config, structure: str, collisional_noise: bool = False) -> float:
    """The theory's force on B along A -> B [T_MF / R] at the state of ``config``.

    Disks or ellipses in 2D, spheres in 3D (:mod:`drivengas.theory.spheres`;
    phi_gas is then the gas's volume fraction).

    ``collisional_noise``: with :func:`drivengas.theory.hydro.collisional_loss_noise`
    in C22 (not in the paper).
    """
    from drivengas.md.observables import pair_axes

    box, shapes = config.geometry()
    if config.dimensions == 3:
        sphere_calc = _sphere_calculator(
            gas_phi(config), config.alpha, box.sides, structure, bool(collisional_noise)
        )
        forces = sphere_calc.forces(shapes, indices=[1], axes=["x", "y", "z"])
    else:
        calc = _calculator(
            gas_phi(config), config.alpha, box.lx, box.ly, structure, bool(collisional_noise)
        )
        forces = calc.forces(shapes, indices=[1], axes=["x", "y"])
    axes = pair_axes(config)
    assert axes is not None  # two intruders
    return float(forces[1] @ axes[0])


MEASURED_K_CUT = 0.3
"""[1/R] The measured G(k) enters the force up to here (k l_mf < 1 at the reference
state); above ~0.4 / R the measured S_nn rises to the fluid's local structure (the
first peak of S(k) at k ~ pi / R), which the hydrodynamic G does not describe."""


def measured_pressure_integrand(
    k: np.ndarray,
    snn: tuple[np.ndarray, np.ndarray],
    snt: tuple[np.ndarray, np.ndarray],
    coeffs: hydro.HydroCoefficients,
) -> dict[str, np.ndarray]:
    """G(k) = g' S_nT + T g'' S_nn / 2 - G_inf [T_MF] from measured S, and the theory's.

    ``snn``, ``snt`` are (mean, error) on the wave numbers ``k`` [1/R], in
    the units of the simulation's result (1/R^2 and T_MF).  g', g'' and
    G_inf (:func:`drivengas.theory.force.large_k_integrand`) are Enskog's at
    the state of ``coeffs``, in both; the theory's G is the
    ``nonequilibrium`` reading's.  The error takes the two structure
    factors' errors as independent.

    Returns
    -------
    dict
        ``measured``, ``measured_err`` and ``theory``, arrays over k.
    """
    gp, half_t_gpp = force.integrand_weights(coeffs)
    g_inf = force.large_k_integrand(coeffs)
    return {
        "measured": gp * snt[0] + half_t_gpp * snn[0] - g_inf,
        "measured_err": np.hypot(gp * snt[1], half_t_gpp * snn[1]),
        "theory": force.pressure_integrand(k, coeffs, "nonequilibrium"),
    }


def log_hat(k_nodes: np.ndarray, i: int) -> force.Integrand:
    """Basis function i of linear interpolation in ln k through ``k_nodes`` (ascending).

    The last one ends at its node (a step): above the nodes the basis is zero.
    """
    u = np.log(np.asarray(k_nodes, dtype=float))

    def basis(k: np.ndarray) -> np.ndarray:
        x = np.log(k)
        left = (x - u[i - 1]) / (u[i] - u[i - 1]) if i > 0 else np.ones_like(x)
        right = (u[i + 1] - x) / (u[i + 1] - u[i]) if i + 1 < u.size else np.ones_like(x)
        inside = (x >= (u[i - 1] if i > 0 else -np.inf)) & (x <= u[min(i + 1, u.size - 1)])
        return np.where(inside, np.clip(np.minimum(left, right), 0.0, 1.0), 0.0)

    return basis


def measured_structure_force(
    runs: Sequence[xr.Dataset],
    k_cut: float = MEASURED_K_CUT,
    config: Config | None = None,
    collisional_noise: bool = False,
) -> dict[str, Any]:
    """The force recipe fed the simulation's S_nn, S_nT: the force on B along A -> B [T_MF/R].

    The force is linear in G(k), so with G interpolated linearly in ln k
    between the measured shells k_i <= ``k_cut`` (the box's smallest mode is
    the first shell, so nothing is extrapolated below it) and the theory's
    ``nonequilibrium`` G above,

        F = sum_i G_i w_i + F_above,

    with w_i the force of basis function i (:func:`log_hat`, through
    :class:`drivengas.theory.force.ForceCalculator`'s ``integrand=``), and
    the error sqrt(sum (w_i sigma_i)^2) from the shells' errors.  The
    replicas' S are combined first (:func:`combine_runs`).

    Parameters
    ----------
    runs : sequence of xarray.Dataset
        Results (``result.nc``) with ``S_nn``, ``S_nT`` and their errors on
        one k grid, at one state: driven, two intruders.
    k_cut : float
        [1/R] measured G up to here.
    config : Config, optional
        The runs' state; default: the configuration stored in the first run.
    collisional_noise : bool, default False
        The theory's G (above ``k_cut``, and ``theory``, ``theory_g``) with
        :func:`drivengas.theory.hydro.collisional_loss_noise` in C22.

    Returns
    -------
    dict
        ``force``, ``force_err``; ``theory`` (the recipe with the theory's G),
        ``theory_interpolated`` (the theory's G through the same
        interpolant: a check of the quadrature), ``theory_above_cut``
        (F_above); ``k`` (every shell) with ``measured``, ``measured_err``
        and ``theory_g``, G there [T_MF]; ``k_cut`` and ``nodes``, the shells
        that enter the force.
    """
    from drivengas.md.observables import pair_axes

    if not runs or any("S_nn" not in run for run in runs):
        raise ValueError("every run needs structure factors (run.structure_every > 0)")
    if config is None:
        config = config_of_result(runs[0].attrs)
    k = runs[0]["k"].values
    coeffs = hydro.HydroCoefficients.from_state(
        gas_phi(config), config.alpha, collisional_noise=collisional_noise
    )
    g = measured_pressure_integrand(
        k, combine_runs(runs, "S_nn"), combine_runs(runs, "S_nT"), coeffs
    )
    cut = (k <= k_cut) & np.isfinite(g["measured"])
    nodes = k[cut]
    box, shapes = config.geometry()
    axis = pair_axes(config)
    if axis is None:
        raise ValueError("the force recipe needs two intruders")
    # the basis's kinks and the step at the last node need more inner nodes than the
    # smooth theory: the interpolated theory then reproduces the theory to ~3e-3
    fine = force.QuadratureOptions(ky_nodes=400, chebyshev_degree=64)

    def along(integrand: force.Integrand, options: force.QuadratureOptions) -> float:
        f = ForceCalculator(coeffs, box, "nonequilibrium", options, integrand)
        return float(f.forces(shapes, indices=[1])[1] @ axis[0])

    def above(q: np.ndarray) -> np.ndarray:
        return np.where(q > nodes[-1], force.pressure_integrand(q, coeffs, "nonequilibrium"), 0.0)

    weights = np.array([along(log_hat(nodes, i), fine) for i in range(nodes.size)])
    f_above = along(above, fine)
    return {
        "force": float(weights @ g["measured"][cut]) + f_above,
        "force_err": float(np.sqrt(np.sum((weights * g["measured_err"][cut]) ** 2))),
        "theory": theory_force(config, "nonequilibrium", collisional_noise),
        "theory_interpolated": float(weights @ g["theory"][cut]) + f_above,
        "theory_above_cut": f_above,
        "k": k,
        "measured": g["measured"],
        "measured_err": g["measured_err"],
        "theory_g": g["theory"],
        "k_cut": k_cut,
        "nodes": int(nodes.size),
    }


def study_table(
    sweep: Sweep,
    merged: xr.Dataset,
    readings: Sequence[str] = READINGS,
    collisional_noise: bool = False,
) -> xr.Dataset:
    """One study over dimension ``point``: combined observables, state, theory forces.

    The theory's forces (:func:`theory_force`) with ``collisional_noise``
    if asked for.

    Variables: for each observable of :data:`drivengas.sweep.OBSERVABLES`
    the combined mean (``name``), its error (``name_err``), the replicas'
    chi^2 (``name_chi2``) and the finished replicas (``n_replicas``);
    ``theory_force`` (reading, point).  Coordinates: the grid's, plus
    ``phi_gas``, ``n_particles``, ``dt``, ``alpha_wall``, ``distance`` and the orientations
    ``theta_a``, ``theta_b`` [degrees; NaN for disks].
    """
    flat = _flat(sweep, merged)
    configs = [point.config for point in sweep.points]
    data: dict[str, Any] = {}
    n_done = None
    for name, (units, long_name) in OBSERVABLES.items():
        mean, err, chi2, n = combine_replicas(
            flat[f"{name}_replica"].values, flat[f"{name}_replica_err"].values
        )
        data[name] = ("point", mean, {"units": units, "long_name": long_name})
        data[f"{name}_err"] = (
            "point",
            err,
            {"units": units, "long_name": f"standard error of {name}: sqrt(sum sigma_r^2) / R"},
        )
        data[f"{name}_chi2"] = (
            "point",
            chi2,
            {"units": "1", "long_name": f"chi^2 of the replicas of {name} (R - 1 dof)"},
        )
        if name == "force_x":
            n_done = n
    data["n_replicas"] = ("point", n_done, {"long_name": "replicas with a force measurement"})
    data["measured_collisions_per_particle"] = (
        "point",
        np.nansum(flat["measured_collisions_per_particle"].values, axis=-1),
        {"units": "1", "long_name": "measured collisions per particle, all replicas"},
    )
    data["intervals"] = (
        "point",
        np.nansum(flat["intervals"].values, axis=-1).astype(np.int64),
        {"long_name": "force intervals, all replicas"},
    )
    theory = np.full((len(readings), len(configs)), np.nan)
    for j, config in enumerate(configs):
        if len(config.intruders) >= 2:
            for i, reading in enumerate(readings):
                theory[i, j] = theory_force(config, reading, collisional_noise)
    data["point_digest"] = (
        "point",
        np.array([point.digest[:16] for point in sweep.points], dtype=object),
        {"long_name": "state point directory under the store's points/"},
    )
    data["theory_force"] = (
        ("reading", "point"),
        theory,
        {"units": "T_MF/R", "long_name": "theory: force on B along A->B at phi_gas, T = T_MF"},
    )
    layout = [_layout_coords(c) if len(c.intruders) >= 2 else {} for c in configs]
    coords: dict[str, Any] = {
        "reading": ("reading", list(readings)),
        "phi_gas": ("point", [gas_phi(c) for c in configs], {"units": "1"}),
        "n_particles": ("point", [c.n_particles for c in configs]),
        "dt": ("point", [c.dt for c in configs], {"units": "mean free times"}),
        "alpha_wall": ("point", [c.alpha_wall for c in configs], {"units": "1"}),
    }
    for coord_name, units in (("distance", "R"), ("theta_a", "degree"), ("theta_b", "degree")):
        coords[coord_name] = (
            "point",
            [lay.get(coord_name, math.nan) for lay in layout],
            {"units": units},
        )
    table = xr.Dataset(data, coords=coords)
    for grid_name, coord in flat.coords.items():
        if "point" in coord.dims and grid_name not in table.coords:
            table = table.assign_coords({grid_name: ("point", coord.values, dict(coord.attrs))})
    return table


def share_reference(table: xr.Dataset, reference: xr.Dataset) -> xr.Dataset:
    """``table`` with its row of the reference state taken from ``reference``.

    The reference state is a point of several studies, each of which runs
    only its own replicas of it; the reference study runs them all, so its
    combined values (more replicas, smaller errors) replace the study's own.
    """
    digest = str(reference["point_digest"].values[0])
    rows = np.flatnonzero(table["point_digest"].values.astype(str) == digest)
    if not rows.size:
        return table
    out = table.copy(deep=True)
    for name, var in reference.data_vars.items():
        if name in out and var.dims == ("point",) and name != "point_digest":
            out[name].values[rows[0]] = var.values[0]
    return out


def subtract_equilibrium(driven: xr.Dataset, equilibrium: xr.Dataset, key: str) -> xr.Dataset:
    """``driven`` with the equilibrium force of the same state removed: F_noneq.

    The partner point is the one of ``equilibrium`` with the same ``key``
    coordinate (``distance`` or ``n_particles``).  Its force is in units of
    its temperature (T = 1, elastic, undriven); a structural force scales
    with T, so at the driven gas's temperature it is (T_s / T_MF) F_eq in
    T_MF / R, and

        F_noneq = F - (T_s / T_MF) F_eq,   error^2 = e^2 + (T_s / T_MF)^2 e_eq^2

    for (F_B - F_A)/2 (``force_nonequilibrium``).  Adds ``force_equilibrium``
    (F_eq at T_s, with its error) too; NaN where no partner exists.
    """
    lookup = {float(v): j for j, v in enumerate(equilibrium[key].values)}
    n = driven.sizes["point"]
    eq, eq_err = np.full(n, np.nan), np.full(n, np.nan)
    for j, v in enumerate(driven[key].values):
        i = lookup.get(float(v))
        if i is not None:
            t_s = float(driven["temperature"].values[j])
            eq[j] = t_s * float(equilibrium["force_antisymmetric"].values[i])
            eq_err[j] = t_s * float(equilibrium["force_antisymmetric_err"].values[i])
    f = driven["force_antisymmetric"].values
    e = driven["force_antisymmetric_err"].values
    units = {"units": "T_MF/R"}
    return driven.assign(
        force_equilibrium=("point", eq, {**units, "long_name": "(F_B - F_A)/2 of the "
                           "elastic, undriven gas at the same density, times T_s / T_MF"}),
        force_equilibrium_err=("point", eq_err, units),
        force_nonequilibrium=("point", f - eq, {**units, "long_name": "(F_B - F_A)/2 "
                              "minus the equilibrium force at the same state"}),
        force_nonequilibrium_err=("point", np.hypot(e, eq_err), units),
    )  # fmt: skip


def sign_change(
    x: np.ndarray,
    y: np.ndarray,
    err: np.ndarray,
    error_scale: float = 1.0,
    intervals_per_replica: np.ndarray | None = None,
    sigmas: float = PHI_C_SIGMAS,
) -> dict[str, Any] | None:
    """The sign change of y(x) along a scan, and whether it is significant; None if none.

    A point is clearly of one sign when |y| exceeds ``sigmas`` standard
    errors (``err`` times ``error_scale``, see :func:`replica_scatter`) and
    its replicas have at least
    :data:`~drivengas.analysis.statistics.MIN_INTERVALS_FOR_ERRORS`
    intervals each (``intervals_per_replica``; not checked when None).  The
    sign change is significant when two such points, with no other such
    point between them, have opposite signs: then the force changes sign
    between them, and noise alone would have put one of them that far on
    the wrong side of zero with probability 2.3 % (one-sided, Gaussian).
    ``phi_c`` is then the first zero of the linear interpolation through
    the points from one to the other, ``between`` those two points' x.
    Otherwise the first change of sign between neighbours is returned with
    ``phi_c`` None (no value is claimed) and ``between`` the neighbours' x.

    Parameters
    ----------
    x, y, err : numpy.ndarray
        The scan (any order; NaN entries are left out), the values and their
        standard errors, in the units of y.
    error_scale : float, default 1
        Factor on ``err``.
    intervals_per_replica : numpy.ndarray, optional
        Force intervals of each point's replicas.
    sigmas : float, default :data:`PHI_C_SIGMAS`
        Standard errors from zero a point needs to count as clearly signed.

    Returns
    -------
    dict or None
        ``phi_c`` (float or None), ``between`` [x_lo, x_hi], ``significant``,
        ``sigmas`` (the two points' |y| / error) and
        ``intervals_per_replica`` (the fewer of the two points', or None).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    e = np.asarray(err, dtype=float) * error_scale
    n = (
        np.full(x.shape, np.inf)
        if intervals_per_replica is None
        else np.asarray(intervals_per_replica, dtype=float)
    )
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(e) & (e > 0)
    order = np.argsort(x[ok])
    x, y, e, n = x[ok][order], y[ok][order], e[ok][order], n[ok][order]

    def found(lo: int, hi: int, root: float | None) -> dict[str, Any]:
        fewest = min(n[lo], n[hi])
        return {
            "phi_c": None if root is None else float(root),
            "between": [float(x[lo]), float(x[hi])],
            "significant": root is not None,
            "sigmas": [float(abs(y[lo]) / e[lo]), float(abs(y[hi]) / e[hi])],
            "intervals_per_replica": int(fewest) if math.isfinite(fewest) else None,
        }

    clear = [
        int(i) for i in np.flatnonzero((np.abs(y) > sigmas * e) & (n >= MIN_INTERVALS_FOR_ERRORS))
    ]
    for lo, hi in itertools.pairwise(clear):
        if y[lo] * y[hi] < 0:
            for i in range(lo, hi):
                if y[i + 1] == 0.0:
                    return found(lo, hi, x[i + 1])
                if y[i] * y[i + 1] < 0:
                    return found(lo, hi, x[i] - y[i] * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))
    for i in range(len(x) - 1):
        if y[i] * y[i + 1] < 0:
            return found(i, i + 1, None)
    return None


def _force_points(
    tables: Mapping[str, xr.Dataset], observable: str
) -> dict[str, tuple[float, float, float, int, np.ndarray]]:
    """digest -> (mean, error, replica chi^2, replicas, theory) of every force point, once.

    A point shared by studies is taken from the first table that has it (the
    reference study first: it holds all the reference replicas).
    """
    seen: dict[str, tuple[float, float, float, int, np.ndarray]] = {}
    for table in tables.values():
        for j in range(table.sizes["point"]):
            key = str(table["point_digest"].values[j])
            mean = float(table[observable].values[j])
            err = float(table[f"{observable}_err"].values[j])
            theory = table["theory_force"].values[:, j]
            if np.isfinite(mean) and np.isfinite(err) and err > 0 and np.all(np.isfinite(theory)):
                chi2_name = f"{observable}_chi2"  # derived forces have no replica chi^2
                chi2 = float(table[chi2_name].values[j]) if chi2_name in table else math.nan
                seen.setdefault(key, (mean, err, chi2, int(table["n_replicas"].values[j]), theory))
    return seen


def replica_scatter(
    tables: Mapping[str, xr.Dataset], observable: str = "force_antisymmetric"
) -> dict[str, float]:
    """The replicas' scatter against their block errors, over all force points.

    chi^2 = sum over points of the replicas' chi^2 about their mean, with
    sum (R - 1) degrees of freedom: near one per degree of freedom when the
    block-averaged errors are right.  ``scale`` = max(1, sqrt(chi^2 / dof)),
    the Birge ratio (the Particle Data Group's scale factor): by how much the
    errors would have to grow to explain the scatter.  Short replicas (a few
    tens of intervals) give block errors that tend to be low, and this says
    by how much.
    """
    points = _force_points(tables, observable).values()
    chi2 = sum(c for _, _, c, n, _ in points if n >= 2 and math.isfinite(c))
    dof = sum(n - 1 for _, _, c, n, _ in points if n >= 2 and math.isfinite(c))
    ratio = chi2 / dof if dof else math.nan
    return {
        "chi2": float(chi2),
        "dof": int(dof),
        "chi2_per_dof": float(ratio),
        "scale": float(math.sqrt(ratio)) if dof and ratio > 1 else 1.0,
    }


def reading_support(
    tables: Mapping[str, xr.Dataset],
    observables: Mapping[str, str] | str = "force_antisymmetric",
    error_scale: float = 1.0,
) -> dict[str, dict[str, Any]]:
    """chi^2 of the simulated forces against each theory reading, over all force points.

    ``observables``: the simulated force each reading is compared with, one
    name for all or {reading: name} (a table without that variable, or a
    point where it is NaN, does not count).  Every state point counts once
    (a point shared by studies is identified by ``point_digest``), with its
    error multiplied by ``error_scale`` (see :func:`replica_scatter`).
    Returns {reading: {observable, chi2, points, chi2_per_point, p_value}};
    p_value is the chance of a larger chi^2 were the reading exact
    (scipy.stats.chi2 with ``points`` degrees of freedom).
    """
    from scipy.stats import chi2 as chi2_dist

    readings = [str(r) for r in next(iter(tables.values()))["reading"].values]
    out = {}
    for i, reading in enumerate(readings):
        name = observables if isinstance(observables, str) else observables[reading]
        seen = _force_points({k: t for k, t in tables.items() if name in t}, name)
        n = len(seen)
        chi2 = float(
            sum(((m - th[i]) / (e * error_scale)) ** 2 for m, e, _, _, th in seen.values())
        )
        out[reading] = {
            "observable": name,
            "chi2": chi2,
            "points": n,
            "chi2_per_point": chi2 / n if n else math.nan,
            "p_value": float(chi2_dist.sf(chi2, n)) if n else math.nan,
            "error_scale": float(error_scale),
        }
    return out


def point_label(table: xr.Dataset, j: int) -> str:
    """A state point of a study table in words: D_AB, phi_gas and the ellipses' angles."""
    parts = []
    distance = float(table["distance"].values[j]) if "distance" in table.coords else math.nan
    if math.isfinite(distance):
        parts.append(f"D_AB = {distance:g} R")
    if "phi_gas" in table.coords:
        parts.append(f"phi_gas = {float(table['phi_gas'].values[j]):.4f}")
    if "theta_a" in table.coords and math.isfinite(float(table["theta_a"].values[j])):
        parts.append(
            f"theta_A, theta_B = {float(table['theta_a'].values[j]):g}, "
            f"{float(table['theta_b'].values[j]):g} degree"
        )
    return ", ".join(parts) or f"point {j}"


def _rows_with(
    tables: Mapping[str, xr.Dataset], names: Sequence[str]
) -> dict[str, tuple[xr.Dataset, int]]:
    """digest -> (table, row) of every point where all ``names`` have a value and an error.

    A point shared by studies is taken from the first table that has it (as
    in :func:`_force_points`).
    """
    seen: dict[str, tuple[xr.Dataset, int]] = {}
    for table in tables.values():
        if not all(name in table for name in names):
            continue
        for j in range(table.sizes["point"]):
            values = [float(table[name].values[j]) for name in names]
            errors = [float(table[f"{name}_err"].values[j]) for name in names]
            if all(math.isfinite(v) for v in values) and all(
                math.isfinite(err) and err > 0 for err in errors
            ):
                seen.setdefault(str(table["point_digest"].values[j]), (table, j))
    return seen


def reading_separation(
    tables: Mapping[str, xr.Dataset],
    observables: Mapping[str, str] | str = "force_antisymmetric",
    error_scale: float = 1.0,
    sigmas: float = VERDICT_SIGMAS,
) -> list[dict[str, Any]]:
    """Whether the simulation can tell each pair of readings apart (module docstring).

    Reading r is compared with the simulated observable o_r (``observables``,
    as for :func:`reading_support`).  At a state point where both of a pair's
    observables have a value, the two predictions of the same quantity
    differ by |(theory_a - o_a) - (theory_b - o_b)| (|theory_a - theory_b|
    when o_a = o_b; a reading compared with the force minus the equilibrium
    force predicts the force as its theory plus that measured force), in
    units of sigma, the larger of the two observables' errors times
    ``error_scale``: the separation s.  The pair is ``resolved`` when some
    point has s > ``sigmas`` and replicas of at least
    :data:`~drivengas.analysis.statistics.MIN_INTERVALS_FOR_ERRORS`
    intervals each.  Every replica of a reproduction runs the same number
    of intervals n, and errors shrink as 1 / sqrt(n), so a point needs
    ``factor`` = max((sigmas / s)^2, MIN_INTERVALS_FOR_ERRORS / n) times its
    intervals to resolve the pair; the point reported is the one that needs
    the least.

    Returns
    -------
    list of dict
        One per pair: ``readings`` [a, b], ``points`` compared,
        ``max_separation`` (the largest s at any point), and at the point
        reported: ``point`` (:func:`point_label`), ``separation`` (s),
        ``intervals_per_replica`` (n), ``factor`` (None when the predictions
        coincide), ``intervals_per_replica_needed`` (ceil(n factor), None
        likewise); ``resolved``.  Without a common point all but
        ``readings``, ``points`` and ``resolved`` are None.
    """
    readings = [str(r) for r in next(iter(tables.values()))["reading"].values]
    names = {r: observables if isinstance(observables, str) else observables[r] for r in readings}
    out = []
    for a, b in itertools.combinations(readings, 2):
        ia, ib = readings.index(a), readings.index(b)
        pair = [names[a], names[b]]
        best: tuple[tuple[bool, float, float], dict[str, Any]] | None = None
        points, widest = 0, 0.0
        for table, j in _rows_with(tables, sorted(set(pair))).values():
            theory = table["theory_force"].values[:, j]
            if not (np.isfinite(theory[ia]) and np.isfinite(theory[ib])):
                continue
            points += 1
            values = [float(table[name].values[j]) for name in pair]
            sigma = error_scale * max(float(table[f"{name}_err"].values[j]) for name in pair)
            gap = abs((theory[ia] - values[0]) - (theory[ib] - values[1]))
            separation = float(gap / sigma)
            n = float(table["intervals"].values[j]) / float(table["n_replicas"].values[j])
            resolved = separation > sigmas and n >= MIN_INTERVALS_FOR_ERRORS
            factor = (
                max((sigmas / separation) ** 2, MIN_INTERVALS_FOR_ERRORS / n)
                if separation > 0
                else math.inf
            )
            row = {
                "point": point_label(table, j),
                "separation": separation,
                "intervals_per_replica": int(round(n)),
                "factor": factor if math.isfinite(factor) else None,
                "intervals_per_replica_needed": (
                    math.ceil(round(n * factor, 6)) if math.isfinite(factor) else None
                ),
                "resolved": resolved,
            }
            key = (not resolved, factor, -separation)
            if best is None or key < best[0]:
                best = (key, row)
            widest = max(widest, separation)
        empty = dict.fromkeys(("point", "separation", "intervals_per_replica", "factor",
                               "intervals_per_replica_needed"))  # fmt: skip
        row = best[1] if best is not None else {**empty, "resolved": False}
        out.append({"readings": [a, b], "points": points,
                    "max_separation": widest if points else None, **row})  # fmt: skip
    return out


def decide_reading(
    support: Mapping[str, Mapping[str, Any]], separation: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """Which reading the simulation supports, if the data can tell (module docstring).

    ``support`` as :func:`reading_support` returns it, ``separation`` as
    :func:`reading_separation` (the same comparison).  The reading with the
    least chi^2 (``best``) is ``reading`` when it is told apart from every
    other reading and beats each one's chi^2 by :data:`CHI2_PREFERENCE`.

    Returns
    -------
    dict
        ``decided``; ``reading`` (None unless decided); ``best``;
        ``unresolved`` (the readings not told apart from ``best``),
        ``unfavoured`` (told apart, but within :data:`CHI2_PREFERENCE` of
        its chi^2); ``factor`` and ``intervals_per_replica_needed``: the
        most any unresolved pair needs (None when no run length resolves
        one, or all are resolved); ``intervals_per_replica``; ``criterion``
        in words.
    """
    criterion = (
        f"a reading is named when it has the least chi^2, beats every other one's by "
        f"{CHI2_PREFERENCE:g} or more, and at some state point whose replicas have at least "
        f"{MIN_INTERVALS_FOR_ERRORS} intervals each the two readings' predictions differ by "
        f"more than {VERDICT_SIGMAS:g} standard errors of the simulated value"
    )
    ranked = sorted((r for r in support if support[r]["points"]), key=lambda r: support[r]["chi2"])
    out: dict[str, Any] = {
        "decided": False, "reading": None, "best": ranked[0] if ranked else None,
        "unresolved": [], "unfavoured": [], "factor": None, "intervals_per_replica": None,
        "intervals_per_replica_needed": None, "criterion": criterion,
    }  # fmt: skip
    if not ranked:
        return out
    best = ranked[0]
    pairs = {
        (p["readings"][1] if p["readings"][0] == best else p["readings"][0]): p
        for p in separation
        if best in p["readings"]
    }
    others = [r for r in ranked[1:] if r in pairs]
    unresolved = [r for r in others if not pairs[r]["resolved"]]
    unfavoured = [
        r for r in others
        if pairs[r]["resolved"] and support[r]["chi2"] - support[best]["chi2"] < CHI2_PREFERENCE
    ]  # fmt: skip
    factors = [pairs[r]["factor"] for r in unresolved]
    counts = [pairs[r]["intervals_per_replica"] for r in others]
    out.update(
        decided=not unresolved and not unfavoured,
        reading=best if not unresolved and not unfavoured else None,
        unresolved=unresolved,
        unfavoured=unfavoured,
        intervals_per_replica=next((c for c in counts if c is not None), None),
    )
    if unresolved and all(f is not None for f in factors):
        worst = max(unresolved, key=lambda r: pairs[r]["factor"])
        out.update(
            factor=pairs[worst]["factor"],
            intervals_per_replica_needed=pairs[worst]["intervals_per_replica_needed"],
        )
    return out


def orientation_ratios(
    table: xr.Dataset, observable: str = "force_antisymmetric"
) -> list[dict[str, Any]]:
    """Force at each ellipse orientation over that at theta_A = theta_B = 0, simulated and theory.

    The simulated ratio's error is propagated to first order from the two
    (independent) errors.  Without a (0, 0) point the ratios are NaN.
    """
    ta, tb = table["theta_a"].values, table["theta_b"].values
    zero = np.flatnonzero((ta == 0.0) & (tb == 0.0))
    rows = []
    for j in range(table.sizes["point"]):
        f, e = float(table[observable].values[j]), float(table[f"{observable}_err"].values[j])
        row: dict[str, Any] = {
            "theta_a": float(ta[j]),
            "theta_b": float(tb[j]),
            "force": f,
            "force_err": e,
            "theory_force": {
                str(r): float(table["theory_force"].values[i, j])
                for i, r in enumerate(table["reading"].values)
            },
        }
        if zero.size:
            f0 = float(table[observable].values[zero[0]])
            e0 = float(table[f"{observable}_err"].values[zero[0]])
            ratio = f / f0
            row["ratio"] = ratio
            row["ratio_err"] = abs(ratio) * math.hypot(e / f, e0 / f0) if f and f0 else math.nan
            row["theory_ratio"] = {
                str(r): float(table["theory_force"][i, j] / table["theory_force"][i, zero[0]])
                for i, r in enumerate(table["reading"].values)
            }
        else:
            row["ratio"] = row["ratio_err"] = math.nan
            row["theory_ratio"] = {}
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- the intruders' gas

PROFILE_VARIABLES = ("density_profile", "temperature_profile", "axis_density",
                     "axis_temperature", "pair_correlation")  # fmt: skip
"""Result variables (each with its ``_err`` twin) that :func:`pool_profiles` combines."""
PROFILE_ATTRS = ("temperature", "contact_value")
"""Summary attributes (each with its ``_err`` twin) that :func:`pool_profiles` combines."""


def pool_profiles(runs: Sequence[xr.Dataset]) -> xr.Dataset | None:
    """The gas at the intruders of one state point, its replicas combined.

    Every variable of :data:`PROFILE_VARIABLES` that all ``runs`` (replica
    results of one state point, ``result.nc``) hold, combined bin by bin
    (:func:`combine_replicas`: the plain mean, error sqrt(sum sigma_r^2) / R),
    with the bin areas and coordinates of the first run; the attributes
    ``phi_gas``, ``config_toml``, ``t_mf`` of the first run and the combined
    :data:`PROFILE_ATTRS` (T_s [T_MF], the contact value g(2R)), with
    ``contact_value_enskog`` and ``n_replicas``.  The result reads as a
    single run's to :func:`drivengas.plot.figure_profiles`.  None when no
    run has ``density_profile``.
    """
    runs = [run for run in runs if "density_profile" in run]
    if not runs:
        return None
    first = runs[0]
    data: dict[str, Any] = {}
    for name in PROFILE_VARIABLES:
        if not all(name in run and f"{name}_err" in run for run in runs):
            continue
        mean, err = combine_runs(runs, name)
        var = first[name]
        data[name] = (var.dims, mean, dict(var.attrs))
        data[f"{name}_err"] = (var.dims, err, dict(first[f"{name}_err"].attrs))
    for name in ("surface_bin_area", "axis_bin_area"):
        if name in first:
            data[name] = first[name].variable.copy()
    pooled = xr.Dataset(data)
    dims = set(pooled.dims)
    pooled = pooled.assign_coords(
        {k: c.variable for k, c in first.coords.items() if set(c.dims) <= dims}
    )
    attrs: dict[str, Any] = {
        k: first.attrs[k]
        for k in ("phi_gas", "config_toml", "t_mf", "contact_value_enskog")
        if k in first.attrs
    }
    for name in PROFILE_ATTRS:  # summary attributes (a run may hold a series of that name)
        if all(name in run.attrs and f"{name}_err" in run.attrs for run in runs):
            mean, err, _, _ = combine_replicas(
                np.array([float(run.attrs[name]) for run in runs]),
                np.array([float(run.attrs[f"{name}_err"]) for run in runs]),
            )
            attrs[name], attrs[f"{name}_err"] = float(mean), float(err)
    attrs["n_replicas"] = len(runs)
    return pooled.assign_attrs(attrs)


def contact_profiles(runs: Sequence[xr.Dataset]) -> dict[str, np.ndarray] | None:
    """Density [1/R^2] and temperature [T_MF] of the gas at each intruder's surface.

    The first surface-distance bin of ``density_profile`` and
    ``temperature_profile`` (centres from 1 R, contact, to 1.5 R from the
    surface), replicas combined (:func:`pool_profiles`).  Returns
    ``density``, ``density_err``, ``temperature``, ``temperature_err`` over
    the intruders, and ``range`` [lower, upper] of the bin [R]; None
    without profiles.
    """
    pooled = pool_profiles(runs)
    if pooled is None or "temperature_profile" not in pooled:
        return None
    first = pooled.isel(surface_distance=0)
    lower, upper = (
        float(first[f"surface_distance_{edge}"]) if f"surface_distance_{edge}" in first.coords
        else math.nan
        for edge in ("lower", "upper")
    )  # fmt: skip
    return {
        "density": first["density_profile"].values,
        "density_err": first["density_profile_err"].values,
        "temperature": first["temperature_profile"].values,
        "temperature_err": first["temperature_profile_err"].values,
        "range": np.array([lower, upper]),
    }


def add_contact_profiles(
    table: xr.Dataset, runs_by_point: Sequence[Sequence[xr.Dataset]], intruders: int = 2
) -> xr.Dataset:
    """A study table with the gas at each intruder's surface at every point.

    The first bin of each point's profiles (:func:`contact_profiles`).

    ``runs_by_point[j]``: the replica results of point j.  Adds
    ``contact_density`` [1/R^2] and ``contact_temperature`` [T_MF] with
    ``_err`` over (point, intruder), NaN where a point has no profiles, and
    ``contact_density_gas`` = phi_gas / pi, the gas's mean density N / free
    area [1/R^2], to compare them with.
    """
    n = table.sizes["point"]
    values = {k: np.full((n, intruders), np.nan) for k in
              ("density", "density_err", "temperature", "temperature_err")}  # fmt: skip
    ranges = np.full(2, np.nan)
    for j, runs in enumerate(runs_by_point):
        contact = contact_profiles(runs)
        if contact is None:
            continue
        for key, array in values.items():
            array[j, : contact[key].size] = contact[key][:intruders]
        ranges = contact["range"]
    dims = ("point", "intruder")
    bin_note = f" (centres {ranges[0]:g} to {ranges[1]:g} R from the surface)"
    n_units, t_units = {"units": "1/R^2"}, {"units": "T_MF"}
    return table.assign(
        contact_density=(dims, values["density"], {**n_units, "long_name":
                         "gas density at each intruder's surface" + bin_note}),
        contact_density_err=(dims, values["density_err"], n_units),
        contact_temperature=(dims, values["temperature"], {**t_units, "long_name":
                             "gas temperature at each intruder's surface" + bin_note}),
        contact_temperature_err=(dims, values["temperature_err"], t_units),
        contact_density_gas=("point", table["phi_gas"].values / math.pi, {**n_units,
                             "long_name": "the gas's mean density N / free area"}),
    ).assign_coords(intruder=("intruder", ["A", "B"][:intruders]))  # fmt: skip


ELASTIC_WALL = 1.0
"""alpha_wall of the elastic wall, the point the boundary study compares with."""


def boundary_dependence(
    table: xr.Dataset,
    observable: str = "force_antisymmetric",
    error_scale: float = 1.0,
    sigmas: float = VERDICT_SIGMAS,
) -> dict[str, Any]:
    """The force at each alpha_wall against that at the elastic wall (module docstring).

    ``table``: the boundary study (coordinate ``alpha_wall`` over ``point``,
    :func:`study_table`).  The comparisons (``difference_err``, ``sigmas``,
    ``ratio_err``, ``elastic_sigmas``) take the errors multiplied by
    ``error_scale`` (:func:`replica_scatter`); ``force_err`` is the plain one.
    The ratio F / F_1 has the first-order error |F / F_1| sqrt((e / F)^2 +
    (e_1 / F_1)^2), meaningful when F_1 is itself clear of zero
    (``elastic_sigmas`` > ``sigmas``).

    Returns
    -------
    dict
        ``rows`` (ascending alpha_wall): ``alpha_wall``, ``force``,
        ``force_err``, ``intervals_per_replica``, ``difference`` F - F_1 and
        ``difference_err``, ``sigmas`` |F - F_1| / its error, ``differs``
        (beyond ``sigmas`` with at least
        :data:`~drivengas.analysis.statistics.MIN_INTERVALS_FOR_ERRORS`
        intervals per replica at both points), ``ratio``, ``ratio_err``;
        ``elastic`` (the row of alpha_wall = 1, or None), ``elastic_sigmas``
        (|F_1| / e_1), ``depends`` (some row differs), ``reliable`` (every
        row has reliable errors), ``sigmas``, ``error_scale`` and
        ``criterion`` in words.
    """
    aw = np.asarray(table["alpha_wall"].values, dtype=float)
    force = np.asarray(table[observable].values, dtype=float)
    plain = np.asarray(table[f"{observable}_err"].values, dtype=float)
    err = plain * error_scale
    with np.errstate(invalid="ignore", divide="ignore"):
        per_replica = table["intervals"].values / table["n_replicas"].values
    elastic = np.flatnonzero(np.isclose(aw, ELASTIC_WALL))
    i1 = int(elastic[0]) if elastic.size else None
    rows = []
    for j in np.argsort(aw):
        f, e = float(force[j]), float(err[j])
        n = float(per_replica[j])
        row: dict[str, Any] = {
            "alpha_wall": float(aw[j]),
            "force": f,
            "force_err": float(plain[j]),
            "intervals_per_replica": int(n) if math.isfinite(n) else None,
            "difference": math.nan,
            "difference_err": math.nan,
            "sigmas": math.nan,
            "differs": False,
            "ratio": math.nan,
            "ratio_err": math.nan,
        }
        if i1 is not None and j != i1:
            f1, e1, n1 = float(force[i1]), float(err[i1]), float(per_replica[i1])
            diff, diff_err = f - f1, math.hypot(e, e1)
            row.update(difference=diff, difference_err=diff_err)
            if diff_err > 0:
                row["sigmas"] = abs(diff) / diff_err
                row["differs"] = bool(
                    row["sigmas"] > sigmas and min(n, n1) >= MIN_INTERVALS_FOR_ERRORS
                )
            if f1 != 0.0:
                ratio = f / f1
                row["ratio"] = ratio
                row["ratio_err"] = (
                    abs(ratio) * math.hypot(e / f, e1 / f1) if f != 0.0 else abs(e / f1)
                )
        elif i1 is not None:
            row.update(difference=0.0, difference_err=0.0, ratio=1.0, ratio_err=0.0)
        rows.append(row)
    elastic_row = next((r for r in rows if math.isclose(r["alpha_wall"], ELASTIC_WALL)), None)
    elastic_sigmas = (
        abs(float(force[i1])) / float(err[i1]) if i1 is not None and err[i1] > 0 else math.nan
    )
    reliable = all(
        r["intervals_per_replica"] is not None
        and r["intervals_per_replica"] >= MIN_INTERVALS_FOR_ERRORS
        for r in rows
    )
    return {
        "observable": observable,
        "rows": rows,
        "elastic": elastic_row,
        "elastic_sigmas": float(elastic_sigmas),
        "depends": any(r["differs"] for r in rows),
        "reliable": reliable,
        "sigmas": float(sigmas),
        "error_scale": float(error_scale),
        "criterion": (
            f"the force depends on alpha_wall where it differs from the elastic wall's "
            f"(alpha_wall = {ELASTIC_WALL:g}) by more than {sigmas:g} standard errors of the "
            f"difference, with at least {MIN_INTERVALS_FOR_ERRORS} intervals per replica"
        ),
    }
