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
    ShapeOption,
    StructureOption,
    UsageError,
    check_range,
    check_shape,
    check_state,
    check_structure,
    dump_json,
    print_table,
    user_errors,
)
from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    REFERENCE_INTRUDER_RADIUS,
    REFERENCE_PHI,
)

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
    intruder_radius: RadiusOption = REFERENCE_INTRUDER_RADIUS,
    shape: ShapeOption = "disk",
    a: Annotated[
        float | None, typer.Option("--a", help="Ellipse semi-major axis [R] (default 10).")
    ] = None,
    b: Annotated[
        float | None, typer.Option("--b", help="Ellipse semi-minor axis [R] (default 5).")
    ] = None,
    theta_a: Annotated[
        float, typer.Option(help="Orientation of A's major axis from x [degrees].")
    ] = 0.0,
    theta_b: Annotated[
        float, typer.Option(help="Orientation of B's major axis from x [degrees].")
    ] = 0.0,
    structure: StructureOption = "nonequilibrium",
    noise: Annotated[
        float | None,
        typer.Option(
            help="Noise strength Gamma [m^(1/2) E^(3/2)/R] in your energy unit E; "
            "sets t_mf. Default: the Gamma for which T_MF = 1."
        ),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Force on intruder B of the pair A-B (positive = repulsive), in T_MF/R."""
    with user_errors():
        check_state(phi, alpha)
        check_structure(structure)
        if not (math.isfinite(box) and box > 0):
            raise UsageError(f"--box = {box:g} must be a positive length (in R)")
        check_shape(shape)
        if shape == "disk" and (a is not None or b is not None):
            raise UsageError("--a and --b apply to --shape ellipse only")
        if shape == "ellipse":
            a = 10.0 if a is None else a
            b = 5.0 if b is None else b
            if not b > 0:
                raise UsageError(f"--b = {b:g} must be > 0 (in R)")
            if not a >= b:
                raise UsageError(f"--a = {a:g} must be >= --b = {b:g} (a is the semi-major axis)")
        elif not intruder_radius > 0:
            raise UsageError(f"--intruder-radius = {intruder_radius:g} must be > 0 (in R)")
        if not distance > 0:
            raise UsageError(f"--distance = {distance:g} must be > 0 (in R)")
        if noise is not None and not noise > 0:
            raise UsageError(f"--noise = {noise:g} must be > 0")
        result = _force_result(
            phi, alpha, box, distance, intruder_radius, shape, a, b, theta_a, theta_b,
            structure, noise, collisional_noise,
        )  # fmt: skip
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
    if as_json:
        typer.echo(dump_json(result))
        return
    print_table(
        "drivengas theory force",
        [
            ("area fraction phi (input: the theory's gas)", result["phi"], ""),
            (
                "phi_gas of a run at system.phi = phi",
                result["phi_gas"],
                f"N = {result['n_particles_equivalent']:.6g} disks outside the intruders",
            ),
            ("restitution alpha", result["alpha"], ""),
            ("box L", result["box"], "R"),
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
            ("force on A, x", result["force_a_x"], "T_MF/R"),
            ("torque on A (+: counter-clockwise)", result["torque_a"], "T_MF"),
            ("torque on B", result["torque_b"], "T_MF"),
        ],
    )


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
    if result["shape"] == "disk":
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
    from drivengas.theory.transition import PHI_SCAN

    return (
        f"Area fraction phi_c in [{PHI_SCAN[0]:g}, {MAX_PHI:g}] where the force between "
        f"two disks changes sign. A phi_c above {MAX_GAS_PHI:.2f}, beyond the hard-disk fluid, "
        "is flagged (beyond_fluid_range) with a warning."
    )


@theory_app.command("transition", help=_transition_help())
def theory_transition(
    alpha: AlphaOption = REFERENCE_ALPHA,
    distance: DistanceOption = REFERENCE_DISTANCE,
    structure: StructureOption = "nonequilibrium",
    box: BoxOption = REFERENCE_BOX,
    intruder_radius: RadiusOption = REFERENCE_INTRUDER_RADIUS,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Area fraction phi_c where the force between two disks changes sign."""
    from drivengas.geometry import MAX_GAS_PHI, Box
    from drivengas.theory.enskog import MAX_PHI
    from drivengas.theory.force import pair_layout
    from drivengas.theory.transition import PHI_SCAN, beyond_fluid_range, transition_densities

    with user_errors():
        check_range("--alpha", alpha, 0.0, 1.0, False, True)
        check_structure(structure)
        if not (math.isfinite(box) and box > 0):
            raise UsageError(f"--box = {box:g} must be a positive length (in R)")
        if not distance > 0:
            raise UsageError(f"--distance = {distance:g} must be > 0 (in R)")
        if not intruder_radius > 0:
            raise UsageError(f"--intruder-radius = {intruder_radius:g} must be > 0 (in R)")
        the_box = Box.square(box)
        layout = pair_layout(distance, the_box, radius=intruder_radius)
        _check_pair_geometry(layout, distance, the_box)
        start = time.perf_counter()
        roots = transition_densities(
            alpha, distance, structure, the_box, layout,  # type: ignore[arg-type]
            collisional_noise=collisional_noise,
        )  # fmt: skip
        seconds = time.perf_counter() - start
    beyond = [beyond_fluid_range(r) for r in roots]
    result = {
        "phi_c": roots[0] if roots else None,
        "all_phi_c": roots,
        # false without a phi_c: no root is reported, none beyond the fluid
        "beyond_fluid_range": bool(beyond and beyond[0]),
        "all_beyond_fluid_range": beyond,
        "fluid_limit_phi": MAX_GAS_PHI,
        "alpha": alpha,
        "distance": distance,
        "structure": structure,
        "box": box,
        "intruder_radius": intruder_radius,
        "collisional_noise": collisional_noise,
        "seconds": seconds,
    }
    flagged = [r for r, out in zip(roots, beyond, strict=True) if out]
    warning = (
        f"phi_c = {', '.join(f'{r:.4f}' for r in flagged)} lies beyond the hard-disk fluid "
        f"(phi > {MAX_GAS_PHI:.2f}; liquid-hexatic transition at 0.700-0.716, Bernard & Krauth "
        "2011): hard disks are no longer the homogeneous Enskog fluid the theory describes"
        if flagged
        else ""
    )
    if warning:
        typer.echo(f"Warning: {warning}", err=True)
    if as_json:
        typer.echo(dump_json(result))
        return
    scanned = f"[{PHI_SCAN[0]:g}, {MAX_PHI:g}]"
    print_table(
        "drivengas theory transition",
        [
            ("restitution alpha", alpha, ""),
            ("distance D_AB", distance, "R"),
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
                        f"beyond the fluid range (phi > {MAX_GAS_PHI:.2f})",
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
}


@theory_app.command("figures")
def theory_figures(
    out: Annotated[Path, typer.Option(help="Directory for the netCDF and PNG files.")] = Path(
        "drivengas-figures"
    ),
    only: Annotated[
        list[str] | None,
        typer.Option(help=f"Only these figures (repeatable): {', '.join(FIGURES)}."),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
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
        names = list(FIGURES) if not only else only
        unknown = [n for n in names if n not in FIGURES]
        if unknown:
            raise UsageError(f"--only = {unknown[0]!r} is not one of {', '.join(FIGURES)}")
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out = {str(out)!r} exists and is not a directory")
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
    written = []
    with _progress(len(names)) as advance:
        for name in names:
            data_fn, figure_fn = FIGURES[name]
            start = time.perf_counter()
            ds = getattr(figures, data_fn)(collisional_noise=collisional_noise)
            config = {"figure": name, "function": data_fn, "collisional_noise": collisional_noise}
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
