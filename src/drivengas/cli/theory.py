"""``drivengas theory``: the force, the transition density and the paper's figures."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from drivengas.cli.common import (
    AlphaOption,
    BoxOption,
    CollisionalNoiseOption,
    DistanceOption,
    JsonOption,
    PhiOption,
    RadiusOption,
    StructureOption,
    UsageError,
    check_length,
    check_out_dir,
    check_range,
    check_shape,
    check_state,
    check_structure,
    dump_json,
    parse_integer,
    parse_number,
    print_table,
    user_errors,
)
from drivengas.geometry import SHAPES, SHAPES_3D
from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    REFERENCE_INTRUDER_RADIUS,
    REFERENCE_PHI,
)


def _dimensions(then: str) -> Any:
    """The ``--dimensions`` option, its help ending in what 3 means for the command."""
    return typer.Option(
        "--dimensions",
        parser=parse_integer,
        help=f"Spatial dimension: 2 (disks and ellipses, the paper's) or 3 ({then}).",
    )


DimensionsOption = Annotated[
    int, _dimensions("spheres in a cube; --phi is then the volume fraction")
]
TransitionDimensionsOption = Annotated[
    int, _dimensions("hard spheres in a cube; phi_c is then a volume fraction")
]
FiguresDimensionsOption = Annotated[int, _dimensions("spheres in a cube")]
SHAPE_CHOICES = f"[{'|'.join((*SHAPES, *SHAPES_3D))}]"
TheoryShapeOption = Annotated[
    str | None,
    typer.Option(
        "--shape",
        metavar=SHAPE_CHOICES,
        help=f"Intruder shape: one of {', '.join(SHAPES)} in 2D (default disk); sphere, the "
        "default and only shape, with --dimensions 3.",
        show_default=False,
    ),
]


def check_dimensions(dimensions: int) -> None:
    """Raise UsageError unless ``dimensions`` is 2 or 3."""
    if dimensions not in (2, 3):
        raise UsageError(f"--dimensions = {dimensions} must be 2 or 3")


theory_app = typer.Typer(
    help="Mode-coupling theory: forces, transition density, the paper's figures.",
    no_args_is_help=True,
    rich_markup_mode=None,
)


@theory_app.command("force")
def theory_force(
    phi: PhiOption = REFERENCE_PHI,
    alpha: AlphaOption = REFERENCE_ALPHA,
    box: BoxOption = REFERENCE_BOX,
    distance: DistanceOption = REFERENCE_DISTANCE,
    intruder_radius: Annotated[
        float | None,
        typer.Option(
            "--intruder-radius",
            parser=parse_number,
            help=f"Radius R_I of disk (or sphere) intruders [R] (default "
            f"{REFERENCE_INTRUDER_RADIUS:g}).",
        ),
    ] = None,
    shape: TheoryShapeOption = None,
    a: Annotated[
        float | None,
        typer.Option("--a", parser=parse_number, help="Ellipse semi-major axis [R] (default 10)."),
    ] = None,
    b: Annotated[
        float | None,
        typer.Option("--b", parser=parse_number, help="Ellipse semi-minor axis [R] (default 5)."),
    ] = None,
    theta_a: Annotated[
        float | None,
        typer.Option(
            parser=parse_number, help="Orientation of A's major axis from x [degrees] (default 0)."
        ),
    ] = None,
    theta_b: Annotated[
        float | None,
        typer.Option(
            parser=parse_number, help="Orientation of B's major axis from x [degrees] (default 0)."
        ),
    ] = None,
    structure: StructureOption = "nonequilibrium",
    noise: Annotated[
        float | None,
        typer.Option(
            parser=parse_number,
            help="Noise strength Gamma [m^(1/2) E^(3/2)/R] in your energy unit E; "
            "sets t_mf. Default: the Gamma for which T_MF = 1.",
        ),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
    dimensions: DimensionsOption = 2,
    as_json: JsonOption = False,
) -> None:
    """Force on intruder B of the pair A-B (positive = repulsive), in T_MF/R."""
    with user_errors():
        check_dimensions(dimensions)
        shape, a, b, theta_a, theta_b = _checked_shape(shape, dimensions, a, b, theta_a, theta_b)
        if shape == "ellipse" and intruder_radius is not None:
            raise UsageError(
                "--intruder-radius applies to disks and spheres only: an ellipse's size is "
                "--a and --b"
            )
        if intruder_radius is None:
            intruder_radius = REFERENCE_INTRUDER_RADIUS
        if dimensions == 2:
            check_state(phi, alpha)
        else:
            _check_phi_3d(phi)
            check_range("--alpha", alpha, 0.0, 1.0, False, True)
        check_structure(structure)
        check_length("--box", box)
        if shape == "ellipse":
            assert a is not None and b is not None  # defaults set by _checked_shape
            check_length("--b", b)
            check_length("--a", a)
            if not a >= b:
                raise UsageError(f"--a = {a:g} must be >= --b = {b:g} (a is the semi-major axis)")
        else:
            check_length("--intruder-radius", intruder_radius)
        check_length("--distance", distance)
        if noise is not None:
            check_length("--noise", noise, "strength (in m^(1/2) E^(3/2)/R)")
        note_first_compilation(dimensions)
        if dimensions == 2:
            result = _force_result(
                phi, alpha, box, distance, intruder_radius, shape, a, b, theta_a, theta_b,
                structure, noise, collisional_noise,
            )  # fmt: skip
        else:
            _check_sphere_pair(distance, intruder_radius, box)
            result = _force_result_3d(
                phi, alpha, box, distance, intruder_radius, structure, noise, collisional_noise
            )
    if dimensions == 2:
        from drivengas.geometry import MAX_GAS_PHI
        from drivengas.theory.transition import beyond_fluid_range

        result["beyond_fluid_range"] = beyond_fluid_range(phi)
        if result["beyond_fluid_range"]:
            typer.echo(
                f"Warning: --phi = {phi:g} lies beyond the hard-disk fluid (phi > "
                f"{MAX_GAS_PHI:.2f}): the force is the formulas' value, not a prediction for a "
                "granular fluid",
                err=True,
            )
        result["dimensions"] = 2
    if as_json:
        typer.echo(dump_json(result))
        return
    title = "drivengas theory force" + ("" if dimensions == 2 else " --dimensions 3")
    print_table(title, _force_rows(result, noise))


def note_first_compilation(dimensions: int) -> None:
    """Say on stderr that the theory's kernels compile now, if this machine has not compiled them.

    The first force after an installation compiles them (about half a minute
    for disks, 20 s more for spheres); later calls load them from numba's
    cache in a fraction of a second.
    """
    from drivengas.theory._kernels._jit import compiled_before

    surface = "surface" if dimensions == 2 else "surface_3d"
    if not compiled_before("numeric", "pressure", "structure", surface):
        typer.echo(
            "drivengas theory: compiling the theory's kernels for this machine, once "
            "(about half a minute)",
            err=True,
        )


def _checked_shape(
    shape: str | None,
    dimensions: int,
    a: float | None,
    b: float | None,
    theta_a: float | None,
    theta_b: float | None,
) -> tuple[str, float | None, float | None, float, float]:
    """The intruder shape of ``theory force`` (its default in ``dimensions``), a, b and the angles.

    An ellipse's a and b default to 10 R and 5 R, its angles to 0 degrees;
    a disk or a sphere has none of them, and they must not be given.
    """
    if dimensions == 2:
        if shape == "sphere":
            raise UsageError(
                "--shape = 'sphere' needs --dimensions 3: spheres are the intruders of a "
                "three-dimensional box"
            )
        shape = "disk" if shape is None else shape
        check_shape(shape)
    else:
        shape = "sphere" if shape is None else shape
        if shape != "sphere":
            raise UsageError(
                f"--shape = {shape!r} is not a shape of --dimensions 3: a 3D box holds spheres "
                "only (spheroids, the 3D ellipses, are not supported)"
            )
    if shape != "ellipse":
        if a is not None or b is not None:
            raise UsageError("--a and --b apply to --shape ellipse only")
        if theta_a is not None or theta_b is not None:
            raise UsageError("--theta-a and --theta-b apply to --shape ellipse only")
        return shape, None, None, 0.0, 0.0
    angles = []
    for option, theta in (("--theta-a", theta_a), ("--theta-b", theta_b)):
        if theta is not None and not math.isfinite(theta):
            raise UsageError(f"{option} = {theta:g} must be a finite angle (in degrees)")
        angles.append(0.0 if theta is None else theta)
    return shape, 10.0 if a is None else a, 5.0 if b is None else b, angles[0], angles[1]


def _force_rows(result: dict[str, Any], noise: float | None) -> list[tuple[str, Any, str]]:
    """The table of ``theory force``: the state, the pair, the forces (and 2D torques)."""
    three = result["dimensions"] == 3
    gas = "spheres" if three else "disks"
    rows: list[tuple[str, Any, str]] = [
        (f"{'volume' if three else 'area'} fraction phi (input: the theory's gas)",
         result["phi"], ""),
        (
            "phi_gas of a run at system.phi = phi",
            result["phi_gas"],
            f"N = {result['n_particles_equivalent']:.6g} {gas} outside the intruders",
        ),
        ("restitution alpha", result["alpha"], ""),
        ("box L (cube)" if three else "box L", result["box"], "R"),
        ("distance D_AB", result["distance"], "R"),
        ("intruders", result["shape"], _shape_unit(result)),
        ("structure reading", result["structure"], ""),
        ("collisional-loss noise", "on" if result["collisional_noise"] else "off", ""),
        ("k_max", result["k_max"], "1/R"),
        (
            "T_MF",
            result["t_mf"],
            "E (the energy unit of --noise)" if noise is not None else "T_MF",
        ),
        ("force on B, x (+: repulsive)", result["force_x"], "T_MF/R"),
        ("force on B, y", result["force_y"], "T_MF/R"),
    ]  # fmt: skip
    if three:
        rows += [
            ("force on B, z", result["force_z"], "T_MF/R"),
            ("force on A, x", result["force_a_x"], "T_MF/R"),
        ]
    else:
        rows += [
            ("force on A, x", result["force_a_x"], "T_MF/R"),
            ("torque on A (+: counter-clockwise)", result["torque_a"], "T_MF"),
            ("torque on B", result["torque_b"], "T_MF"),
        ]
    return rows


def _check_phi_3d(phi: float) -> None:
    from drivengas.theory.hard_spheres import MAX_PHI

    if not (math.isfinite(phi) and 0.0 < phi <= MAX_PHI):
        raise UsageError(
            f"--phi = {phi:g} is outside the allowed range (0, {MAX_PHI:g}] of --dimensions 3: "
            f"phi is the volume fraction, and the hard-sphere fluid freezes at {MAX_PHI:g}"
        )


def _check_sphere_pair(distance: float, radius: float, box_side: float) -> None:
    """Name the option and its smallest admissible value when spheres A and B touch or overlap."""
    contact = 2.0 * radius * (1.0 + CONTACT_MARGIN)
    if not distance > contact:
        raise UsageError(
            f"--distance = {distance:g} puts spheres A and B in contact or overlap: it must be "
            f"> {2.0 * radius:.6g} R, twice --intruder-radius"
        )
    need = distance + contact
    if not box_side > need:
        raise UsageError(
            f"--box = {box_side:g} is too small for this pair: it must be > {need:.6g} R "
            "(A and B must not touch across the periodic boundary, L > D_AB + 2 R_I)"
        )


def _force_result_3d(
    phi: float,
    alpha: float,
    box_side: float,
    distance: float,
    intruder_radius: float,
    structure: str,
    noise: float | None,
    collisional_noise: bool,
) -> dict[str, Any]:
    from drivengas.geometry import Box, validate_intruders
    from drivengas.geometry import phi_gas as gas_volume_fraction
    from drivengas.theory import hard_spheres, hydro, spheres
    from drivengas.theory.transition import beyond_fluid_range

    box = Box.cube(box_side)
    pair = spheres.sphere_pair(distance, box, intruder_radius)
    validate_intruders(list(pair), box)
    coeffs = hydro.HydroCoefficients.from_state(
        phi, alpha, collisional_noise=collisional_noise, dimensions=3
    )
    forces = spheres.sphere_forces(pair, box, coeffs, structure, validate=False)  # type: ignore[arg-type]
    # phi_gas: N = phi L^3 / (4/3 pi R^3) spheres spread over the volume outside the
    # intruders, the volume fraction a simulation of this box with system.phi = phi has.
    n_equivalent = phi * box.volume / (4.0 / 3.0 * math.pi)
    t_mf = 1.0 if noise is None else float(hard_spheres.t_mf(phi, alpha, noise))
    return {
        "force_x": float(forces[1, 0]),
        "force_y": float(forces[1, 1]),
        "force_z": float(forces[1, 2]),
        "force_a_x": float(forces[0, 0]),
        "force_a_y": float(forces[0, 1]),
        "force_a_z": float(forces[0, 2]),
        "force_units": "T_MF/R",
        # the normal stress on a sphere points through its centre: no torque
        "torque_a": 0.0,
        "torque_b": 0.0,
        "torque_units": "T_MF",
        "phi": phi,
        "phi_gas": gas_volume_fraction(n_equivalent, box, pair),
        "alpha": alpha,
        "structure": structure,
        "collisional_noise": collisional_noise,
        "t_mf": t_mf,
        "noise": float(coeffs.noise) if noise is None else noise,
        "box": box_side,
        "distance": distance,
        "shape": "sphere",
        "k_max": hydro.hydrodynamic_cutoff(coeffs),
        "k_perp": 2 * math.pi / box_side,
        "mean_free_path": float(hard_spheres.mean_free_path(phi)),
        "n_particles_equivalent": n_equivalent,
        "intruder_radius": intruder_radius,
        "beyond_fluid_range": beyond_fluid_range(phi, 3),
        "dimensions": 3,
    }


CONTACT_MARGIN = 1e-9
"""Relative margin [1] by which D_AB must exceed the contact distance.

Touching counts as overlap; the margin keeps a pair that touches to
round-off (the contact distance comes from a one-dimensional maximisation)
from passing as apart.
"""


def _check_pair_geometry(layout: tuple[Any, Any], distance: float, box: Any) -> None:
    """Name the option and its smallest admissible value when the pair A-B touches or overlaps.

    The pair lies along x at centre-to-centre distance ``distance`` [R]; it
    fits in the square periodic box when A and B keep a gap on both sides
    (L - D_AB exceeds the contact distance too) and each intruder is
    narrower than the box in x and y (then no image across the y boundary
    can reach either).
    """
    from drivengas.geometry import contact_distance, validate_intruders

    first, second = layout
    contact = contact_distance(first, second, (1.0, 0.0)) * (1.0 + CONTACT_MARGIN)
    if not distance > contact:
        raise UsageError(
            f"--distance = {distance:g} puts intruders A and B in contact or overlap: "
            f"it must be > {contact:.6g} R, their contact distance along A->B for these "
            "shapes and orientations"
        )
    widths = [2.0 * body.half_extent(axis) for body in layout for axis in ("x", "y")]
    need = max(distance + contact, *widths)
    if not box.lx > need:
        raise UsageError(
            f"--box = {box.lx:g} is too small for this pair: it must be > {need:.6g} R "
            "(A and B must not touch across the periodic boundary, L > D_AB + their contact "
            "distance, and each must be narrower than the box)"
        )
    validate_intruders(list(layout), box)


def _shape_unit(result: dict[str, Any]) -> str:
    if result["shape"] in ("disk", "sphere"):
        return f"R_I = {result['intruder_radius']:g} R"
    return (
        f"a = {result['a']:g} R, b = {result['b']:g} R, "
        f"theta_A = {result['theta_a']:g} deg, theta_B = {result['theta_b']:g} deg"
    )


def _force_result(
    phi: float,
    alpha: float,
    box_side: float,
    distance: float,
    intruder_radius: float,
    shape: str,
    a: float | None,
    b: float | None,
    theta_a: float,
    theta_b: float,
    structure: str,
    noise: float | None,
    collisional_noise: bool = False,
) -> dict[str, Any]:
    from drivengas.geometry import Box
    from drivengas.geometry import phi_gas as gas_area_fraction
    from drivengas.theory import enskog, hydro
    from drivengas.theory.force import ForceCalculator, k_max, pair_layout

    box = Box.square(box_side)
    layout = pair_layout(
        distance,
        box,
        shape,  # type: ignore[arg-type]
        radius=intruder_radius,
        a=a,
        b=b,
        theta_a=math.radians(theta_a),
        theta_b=math.radians(theta_b),
    )
    _check_pair_geometry(layout, distance, box)
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha, collisional_noise=collisional_noise)
    calculator = ForceCalculator(coeffs, box, structure)  # type: ignore[arg-type]
    forces = calculator.forces(layout, validate=False)
    torques = calculator.torques(layout, validate=False)
    # phi_gas: N = phi L^2 / (pi R^2) disks spread over the area outside the intruders,
    # the area fraction a simulation of this box with system.phi = phi has.
    n_equivalent = phi * box.area / math.pi
    phi_gas = gas_area_fraction(n_equivalent, box, layout)
    t_mf = 1.0 if noise is None else float(enskog.t_mf(phi, alpha, noise))
    result: dict[str, Any] = {
        "force_x": float(forces[1, 0]),
        "force_y": float(forces[1, 1]),
        "force_a_x": float(forces[0, 0]),
        "force_a_y": float(forces[0, 1]),
        "force_units": "T_MF/R",
        "torque_a": float(torques[0]),
        "torque_b": float(torques[1]),
        "torque_units": "T_MF",
        "phi": phi,
        "phi_gas": phi_gas,
        "alpha": alpha,
        "structure": structure,
        "collisional_noise": collisional_noise,
        "t_mf": t_mf,
        "noise": float(coeffs.noise) if noise is None else noise,
        "box": box_side,
        "distance": distance,
        "shape": shape,
        "k_max": k_max(phi),
        "k_perp": 2 * math.pi / box_side,
        "mean_free_path": float(enskog.mean_free_path(phi)),
        "n_particles_equivalent": n_equivalent,
    }
    if shape == "disk":
        result["intruder_radius"] = intruder_radius
    else:
        result.update(a=a, b=b, theta_a=theta_a, theta_b=theta_b)
    return result


def _transition_help() -> str:
    from drivengas.geometry import MAX_GAS_PHI
    from drivengas.theory.enskog import MAX_PHI
    from drivengas.theory.hard_spheres import MAX_PHI as MAX_PHI_3D
    from drivengas.theory.transition import PHI_SCAN

    return (
        f"Area fraction phi_c in [{PHI_SCAN[0]:g}, {MAX_PHI:g}] where the force between "
        f"two disks changes sign. A phi_c above {MAX_GAS_PHI:.2f}, beyond the hard-disk fluid, "
        "is flagged (beyond_fluid_range) with a warning. With --dimensions 3: the volume "
        f"fraction in [{PHI_SCAN[0]:g}, {MAX_PHI_3D:g}] where the force between two spheres "
        "changes sign."
    )


@theory_app.command("transition", help=_transition_help())
def theory_transition(
    alpha: AlphaOption = REFERENCE_ALPHA,
    distance: DistanceOption = REFERENCE_DISTANCE,
    structure: StructureOption = "nonequilibrium",
    box: BoxOption = REFERENCE_BOX,
    intruder_radius: RadiusOption = REFERENCE_INTRUDER_RADIUS,
    collisional_noise: CollisionalNoiseOption = False,
    dimensions: TransitionDimensionsOption = 2,
    as_json: JsonOption = False,
) -> None:
    """Area fraction phi_c where the force between two disks changes sign."""
    from drivengas.geometry import MAX_GAS_PHI, Box
    from drivengas.theory import hard_spheres
    from drivengas.theory.force import pair_layout
    from drivengas.theory.spheres import sphere_pair
    from drivengas.theory.transition import beyond_fluid_range, phi_scan, transition_densities

    with user_errors():
        check_dimensions(dimensions)
        check_range("--alpha", alpha, 0.0, 1.0, False, True)
        check_structure(structure)
        check_length("--box", box)
        check_length("--distance", distance)
        check_length("--intruder-radius", intruder_radius)
        if dimensions == 2:
            the_box = Box.square(box)
            layout: Any = pair_layout(distance, the_box, radius=intruder_radius)
            _check_pair_geometry(layout, distance, the_box)
        else:
            _check_sphere_pair(distance, intruder_radius, box)
            the_box = Box.cube(box)
            layout = sphere_pair(distance, the_box, intruder_radius)
        note_first_compilation(dimensions)
        start = time.perf_counter()
        roots = transition_densities(
            alpha, distance, structure, the_box, layout,  # type: ignore[arg-type]
            collisional_noise=collisional_noise, dimensions=dimensions,
        )  # fmt: skip
        seconds = time.perf_counter() - start
    beyond = [beyond_fluid_range(r, dimensions) for r in roots]
    fluid_limit = MAX_GAS_PHI if dimensions == 2 else hard_spheres.MAX_PHI
    result = {
        "phi_c": roots[0] if roots else None,
        "all_phi_c": roots,
        # false without a phi_c: no root is reported, none beyond the fluid
        "beyond_fluid_range": bool(beyond and beyond[0]),
        "all_beyond_fluid_range": beyond,
        "fluid_limit_phi": fluid_limit,
        "alpha": alpha,
        "distance": distance,
        "structure": structure,
        "box": box,
        "intruder_radius": intruder_radius,
        "collisional_noise": collisional_noise,
        "seconds": seconds,
        "dimensions": dimensions,
    }
    flagged = [r for r, out in zip(roots, beyond, strict=True) if out]
    warning = (
        f"phi_c = {', '.join(f'{r:.4f}' for r in flagged)} lies beyond the hard-disk fluid "
        f"(phi > {MAX_GAS_PHI:.2f}; liquid-hexatic transition at 0.700-0.716, Bernard & Krauth "
        "2011): hard disks are no longer the homogeneous Enskog fluid the theory describes"
        if flagged and dimensions == 2
        else f"phi_c = {', '.join(f'{r:.4f}' for r in flagged)} lies beyond the hard-sphere "
        f"fluid (freezing at {fluid_limit:g})"
        if flagged
        else ""
    )
    if warning:
        typer.echo(f"Warning: {warning}", err=True)
    if as_json:
        typer.echo(dump_json(result))
        return
    scan = phi_scan(dimensions)
    scanned = f"[{scan[0]:g}, {scan[-1]:g}]"
    print_table(
        "drivengas theory transition",
        [
            ("restitution alpha", alpha, ""),
            ("distance D_AB", distance, "R"),
            ("intruders", "disks" if dimensions == 2 else "spheres (phi: volume fraction)", ""),
            ("structure reading", structure, ""),
            ("collisional-loss noise", "on" if collisional_noise else "off", ""),
            (
                "phi_c",
                f"none in {scanned}" if not roots else ", ".join(f"{r:.6f}" for r in roots),
                "(repulsive below, attractive above)" if roots else "",
            ),
            *(
                [
                    (
                        f"beyond the fluid range (phi > {fluid_limit:.3g})",
                        ", ".join("yes" if out else "no" for out in beyond),
                        "WARNING: past the hard-disk fluid (see stderr)" if flagged else "",
                    )
                ]
                if roots
                else []
            ),
        ],
    )


FIGURES: dict[str, tuple[str, str]] = {
    "structure_factors": ("structure_factor_curves", "figure_structure_factors"),
    "fig3a_force_vs_distance": ("force_vs_distance", "figure_force_vs_distance"),
    "fig3b_force_vs_phi": ("force_vs_phi", "figure_force_vs_phi"),
    "fig5_force_vs_eccentricity": ("force_vs_eccentricity", "figure_force_vs_eccentricity"),
    "fig6_force_vs_orientation": ("force_vs_orientation", "figure_force_vs_orientation"),
    "fig7_orientation_map": ("orientation_map", "figure_orientation_map"),
    "phase_diagram_phi_c": ("transition_diagram", "figure_transition_diagram"),
    "finite_size": ("finite_size", "figure_finite_size"),
}
FIGURES_3D: dict[str, tuple[str, str]] = {
    "force_vs_distance_3d": ("force_vs_distance_3d", "figure_force_vs_distance"),
    "force_vs_phi_3d": ("force_vs_phi_3d", "figure_force_vs_phi"),
    "phase_diagram_phi_c_3d": ("transition_diagram_3d", "figure_transition_diagram"),
    "finite_size": ("finite_size", "figure_finite_size"),
}
"""The figures of ``theory figures --dimensions 3``: two spheres in a cube; F(L) in 2D and 3D."""


@theory_app.command("figures")
def theory_figures(
    out: Annotated[Path, typer.Option(help="Directory for the netCDF and PNG files.")] = Path(
        "drivengas-figures"
    ),
    only: Annotated[
        list[str] | None,
        typer.Option(
            help=f"Only these figures (repeatable): {', '.join(FIGURES)}; with --dimensions 3: "
            f"{', '.join(FIGURES_3D)}."
        ),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
    dimensions: FiguresDimensionsOption = 2,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace figure files that --out already holds.")
    ] = False,
) -> None:
    """Compute every theory figure of the paper; write NAME.nc and NAME.png into --out."""
    import matplotlib

    matplotlib.use("Agg")
    from drivengas import io, plot
    from drivengas.theory import figures

    with user_errors():
        check_dimensions(dimensions)
        table = FIGURES if dimensions == 2 else FIGURES_3D
        names = list(table) if not only else only
        unknown = [n for n in names if n not in table]
        if unknown:
            raise UsageError(
                f"--only = {unknown[0]!r} is not one of {', '.join(table)}"
                + ("" if dimensions == 2 else " (the figures of --dimensions 3)")
            )
        check_out_dir(out)
        existing = [
            f"{name}.{ext}"
            for name in names
            for ext in ("nc", "png")
            if (out / f"{name}.{ext}").exists()
        ]
        if existing and not overwrite:
            raise UsageError(
                f"--out = {str(out)!r} already holds {', '.join(existing)}: "
                "pass --overwrite to replace them, or choose another --out"
            )
    note_first_compilation(dimensions)
    written = []
    with _progress(len(names)) as advance:
        for name in names:
            data_fn, figure_fn = table[name]
            start = time.perf_counter()
            ds = getattr(figures, data_fn)(collisional_noise=collisional_noise)
            config = {
                "figure": name,
                "function": data_fn,
                "collisional_noise": collisional_noise,
                "dimensions": dimensions,
            }
            io.write_dataset(ds, out / f"{name}.nc", config=config)
            fig = getattr(plot, figure_fn)(ds)
            with io.atomic_path(out / f"{name}.png") as tmp:
                fig.savefig(tmp, dpi=150, format="png")
            written.append((name, time.perf_counter() - start))
            advance(name)
    for name, seconds in written:
        typer.echo(f"{out / name}.nc, .png  ({seconds:.1f} s)")


@contextmanager
def _progress(total: int) -> Iterator[Callable[[str], None]]:
    """A rich progress bar on a terminal; silent otherwise."""
    if not sys.stderr.isatty():
        yield lambda name: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeRemainingColumn(),
        transient=True,
    ) as progress:
        task = progress.add_task("figures", total=total)
        yield lambda name: progress.update(task, advance=1, description=name)
