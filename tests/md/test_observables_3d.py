"""The space-resolved observables of a 3D run: S(k), profiles around spheres, g(r)."""

import math

import numpy as np
import pytest
from scipy import integrate

from drivengas.analysis.structure import StructureFactorAccumulator
from drivengas.analysis.velocity import local_sonine_moments
from drivengas.config import load_config
from drivengas.geometry import Box, Sphere
from drivengas.md import Simulation, memory
from drivengas.md.observables import IntruderProfiles, PairCorrelation
from drivengas.md.observables.pair_correlation import excluded_sphere_integral
from drivengas.md.observables.profiles import (
    AXIS_HALF_WIDTH,
    axis_frame,
    axis_volumes,
    inside_any,
    shell_volumes,
    sphere_directions,
    surface_distance,
    surface_edges,
)
from drivengas.md.observables.surface import band_areas, polar_bin_edges
from drivengas.md.runner import run_context, run_simulation
from drivengas.theory import hard_spheres

PAIR = (
    'intruders=[{shape="sphere", x=6.0, y=9.0, z=9.0, radius=2.5},'
    ' {shape="sphere", x=13.0, y=9.0, z=9.0, radius=2.0}]'
)
SMALL_3D = [
    "system.dimensions=3",
    "system.n_particles=300",
    "system.box=18.0",
    PAIR,
    "run.equilibration=10",
    "run.collisions_per_particle=40",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
]


def _lens(r1, r2, d):
    """Volume of the intersection of two balls of radii r1, r2 whose centres are d apart."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return 4.0 / 3.0 * math.pi * min(r1, r2) ** 3
    return (
        math.pi * (r1 + r2 - d) ** 2 * (d * d + 2 * d * (r1 + r2) - 3 * (r1 - r2) ** 2) / (12 * d)
    )


def _uniform_free(rng, n, shapes, box):
    """n points uniform in the box outside every sphere (rejection)."""
    points = np.empty((0, 3))
    while len(points) < n:
        trial = rng.random((2 * n, 3)) * np.array(box.sides)
        points = np.vstack([points, trial[~inside_any(trial, shapes, box)]])
    return points[:n]


# -- geometry and quadratures


def test_sphere_directions_integrate_the_sphere():
    directions, solid = sphere_directions(16, 32)
    assert solid.sum() == pytest.approx(4 * math.pi, rel=1e-14)
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0, rtol=1e-14)
    # <z^2> = <x y>^2 ... : the second and fourth moments of the unit sphere
    for k in range(3):
        assert np.sum(solid * directions[:, k] ** 2) == pytest.approx(4 * math.pi / 3)
        assert np.sum(solid * directions[:, k] ** 4) == pytest.approx(4 * math.pi / 5)
    assert abs(np.sum(solid * directions[:, 0] * directions[:, 2])) < 1e-14


def test_surface_distance_and_inside_of_spheres_use_the_minimum_image():
    box = Box(10.0, 12.0, 14.0)
    sphere = Sphere(1.0, 6.0, 13.0, 2.0)
    points = np.array([[9.5, 6.0, 13.0], [1.0, 6.0, 0.5], [4.0, 6.0, 13.0], [1.0, 0.5, 13.0]])
    # plain: the nearest of the 27 images
    shifts = np.array(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij")).reshape(3, -1).T
    offsets = points[:, None, :] - (np.array(sphere.center) + shifts * np.array(box.sides))
    nearest = np.linalg.norm(offsets, axis=2).min(axis=1) - 2.0
    np.testing.assert_allclose(surface_distance(points, sphere, box), nearest, rtol=1e-14)
    np.testing.assert_array_equal(inside_any(points, [sphere], box), nearest < 0)


def test_shell_volumes_of_a_lone_sphere_are_exact():
    box = Box.cube(30.0)
    sphere = Sphere(10.0, 15.0, 15.0, 3.0)
    edges = surface_edges([sphere], box)
    assert edges[0] == 1.0 and edges[-1] <= 15.0 - 3.0
    exact = 4 * math.pi / 3 * ((3.0 + edges[1:]) ** 3 - (3.0 + edges[:-1]) ** 3)
    np.testing.assert_allclose(shell_volumes([sphere], box, 0, edges), exact, rtol=1e-13)


@pytest.mark.parametrize("across_the_boundary", [False, True])
def test_shell_volumes_cut_by_another_sphere_against_the_lens(across_the_boundary):
    box = Box.cube(30.0)
    a, b = Sphere(10.0, 15.0, 15.0, 3.0), Sphere(18.0, 15.0, 15.0, 2.5)
    if across_the_boundary:  # the same pair, B's nearest image across x = 0
        a, b = Sphere(3.0, 15.0, 15.0, 3.0), Sphere(25.0, 15.0, 15.0, 2.5)
    edges = surface_edges([a, b], box)
    volumes = shell_volumes([a, b], box, 0, edges)
    rho = 3.0 + edges
    shell = 4 * math.pi / 3 * np.diff(rho**3)
    pairs = zip(rho[:-1], rho[1:], strict=True)
    cut = np.array([_lens(hi, 2.5, 8.0) - _lens(lo, 2.5, 8.0) for lo, hi in pairs])
    assert cut.max() > 9.0  # B takes a real bite of some bins
    np.testing.assert_allclose(volumes, shell - cut, atol=0.01 * cut.max())
    np.testing.assert_allclose(volumes, shell - cut, rtol=3e-4)


def test_axis_volumes_are_the_cylinder_outside_the_spheres():
    box = Box(30.0, 20.0, 20.0)
    a, b = Sphere(10.0, 10.0, 10.0, 3.0), Sphere(18.0, 10.0, 10.0, 2.0)
    origin, e, half = axis_frame([a, b], box)
    np.testing.assert_allclose(origin, [14.0, 10.0, 10.0])
    assert half == 15.0 and e @ np.array([1.0, 0, 0]) == pytest.approx(1.0)
    edges = -15.0 + 0.5 * np.arange(61)
    volumes = axis_volumes([a, b], box, origin, e, edges)
    w = AXIS_HALF_WIDTH
    clear = np.pi * w * w * 0.5
    far = (np.abs(edges[:-1] + 4.0) > 3.5) & (np.abs(edges[:-1] - 4.0) > 3.0)
    np.testing.assert_allclose(volumes[far], clear, rtol=1e-13)

    def inside(radius):  # the part of the cylinder inside a ball centred on its axis
        return 4 * math.pi / 3 * (radius**3 - (radius**2 - w * w) ** 1.5)

    total = np.pi * w * w * 30.0 - inside(3.0) - inside(2.0)
    assert volumes.sum() == pytest.approx(total, rel=2e-3)
    # a diagonal pair: half the shortest side, and a full cylinder in every bin far away
    c = Sphere(14.0, 10.0, 10.0, 1.0)
    d = Sphere(16.0, 12.0, 11.0, 1.0)
    assert axis_frame([c, d], box)[2] == 10.0


def test_the_free_volume_loss_of_g_against_the_closed_form_for_a_sphere():
    box = Box.cube(30.0)
    a = 2.0
    sphere = Sphere(15.0, 15.0, 15.0, a)
    radii = np.array([0.5, 2.0, 3.9, 4.5, 5.0])  # past 2 a the probe sphere can enclose it
    loss = excluded_sphere_integral([sphere], box, radii)

    def fraction(D, r):  # the share of the sphere of radius r about D inside the ball
        return integrate.quad(lambda u: float(D * D + r * r + 2 * D * r * u < a * a), -1, 1,
                              points=[(a * a - D * D - r * r) / (2 * D * r)])[0] / 2  # fmt: skip

    for r, value in zip(radii, loss, strict=True):
        expected = integrate.quad(lambda D, r=r: 4 * math.pi * D * D * fraction(D, r), a, a + r,
                                  limit=200, points=[max(a, r - a)])[0]  # fmt: skip
        assert value == pytest.approx(expected, rel=1e-6), r


# -- the observables fed uniform points


@pytest.fixture(scope="module")
def uniform():
    """Profiles and g(r) fed 60 samples of 600 uniform points with Maxwellian velocities."""
    config = load_config(assignments=[*SMALL_3D, "system.n_particles=600"])
    context = run_context(config)
    box, shapes = config.geometry()
    profiles, pairs = IntruderProfiles(), PairCorrelation()
    profiles.prepare(context)
    pairs.prepare(context)
    rng = np.random.default_rng(4)
    n = config.n_particles
    for _ in range(60):
        points = _uniform_free(rng, n, shapes, box)
        velocities = rng.normal(0.0, math.sqrt(context.t_mf), (n, 3)) + 0.3  # a drift
        profiles.add(points, velocities)
        pairs.add(points)
    density = n / (box.volume - sum(shape.volume for shape in shapes))
    return context, profiles, pairs, density


def _pulls(value, error, expected):
    ok = np.isfinite(value) & (error > 0)
    return (value[ok] - expected) / error[ok]


def test_uniform_points_give_a_flat_density_and_temperature_around_spheres(uniform):
    _, profiles, _, density = uniform
    ds = profiles.to_dataset()
    assert ds["density_profile"].dims == ("intruder", "surface_distance")
    assert ds["density_profile"].attrs["units"] == "1/R^3"
    assert ds["surface_bin_area"].attrs["units"] == "R^3"
    z = _pulls(ds["density_profile"].values, ds["density_profile_err"].values, density)
    assert z.size == ds["density_profile"].size
    assert np.abs(z).max() < 5 and np.mean(z**2) < 1.7
    # pooled over all bins: the free volumes' normalisation to a percent
    counts = np.array(profiles.counts).sum(axis=0)
    pooled = counts.sum() / (ds["surface_bin_area"].values.sum() * profiles.n_samples)
    assert pooled == pytest.approx(density, rel=3 / math.sqrt(counts.sum()))
    t = _pulls(ds["temperature_profile"].values, ds["temperature_profile_err"].values, 1.0)
    assert np.abs(t).max() < 5.5 and np.mean(t**2) < 1.7  # m |c|^2 / 3, the drift removed
    assert ds["axis_density"].attrs["units"] == "1/R^3"
    clear = np.isclose(ds["axis_bin_area"].values, math.pi * 0.5)
    assert clear.sum() > 10
    axis = np.array(profiles.axis_counts).sum(axis=0)[clear].sum()
    measured = axis / (clear.sum() * math.pi * 0.5 * profiles.n_samples)
    assert measured == pytest.approx(density, abs=4 * math.sqrt(axis) / axis * density)
    inside = np.abs(ds["axis_position"].values - (-3.5)) < 2.0  # within A's centre +- 2 R
    assert np.all(np.isnan(ds["axis_density"].values[inside]))


def test_uniform_points_give_g_equal_to_one_in_3d(uniform):
    context, _, pairs, _ = uniform
    ds = pairs.to_dataset()
    # beyond 1 R, where every bin holds tens of pairs (4 pi r^2 dr: few at small r)
    far = ds["r"].values > 1.0
    value, error = ds["pair_correlation"].values[far], ds["pair_correlation_err"].values[far]
    z = _pulls(value, error, 1.0)
    assert z.size == far.sum() and np.abs(z).max() < 5 and np.mean(z**2) < 1.5
    # pooled over the outer half (most pairs): the normalisation, intruder term included
    outer = ds["r"].values > 2.5
    counts = np.array(pairs.counts).sum(axis=0)[outer].sum()
    mean = counts / (pairs.expected[outer].sum() * pairs.n_samples)
    assert mean == pytest.approx(1.0, abs=4 / math.sqrt(counts))
    summary = pairs.summary()
    eta = context.phi_gas
    assert summary["contact_value_enskog"] == pytest.approx(hard_spheres.contact_value(eta))
    assert summary["contact_value"] == pytest.approx(1.0, abs=4 * summary["contact_value_err"])


# -- the local a2 of spheres


@pytest.mark.parametrize(("kind", "a2"), [("gauss", 0.0), ("shell", -0.4)])
def test_the_3d_local_a2_is_unbiased_in_small_cells(kind, a2):
    # cells of 4 R in a 40 R cube at 4000 spheres: about 4 per cell, where the
    # coefficients of the dimension matter (the 2D ones give -0.26 and -0.64 here)
    rng = np.random.default_rng(9 if kind == "gauss" else 10)
    box = (40.0, 40.0, 40.0)
    m4 = m2sq = 0.0
    for _ in range(20):
        r = rng.random((4000, 3)) * 40.0
        v = rng.standard_normal((4000, 3))
        if kind == "shell":  # |c| = 1: <c^4> / <c^2>^2 = 1, a2 = 3 / 5 - 1
            v /= np.linalg.norm(v, axis=1)[:, None]
        a, b, used = local_sonine_moments(r, v, box, 4.0)
        m4, m2sq = m4 + a, m2sq + b
        assert used > 0.7 * 4000
    assert 3 * m4 / (5 * m2sq) - 1 == pytest.approx(a2, abs=0.02)


def test_the_3d_local_a2_ignores_each_cells_flow():
    rng = np.random.default_rng(12)
    box = (20.0, 22.0, 24.0)  # 4 x 4 x 4 cells of about 5.5 R
    r = rng.random((3000, 3)) * np.array(box)
    v = rng.standard_normal((3000, 3))
    cell = (np.floor(r / np.array([5.0, 5.5, 6.0]))).astype(int) @ np.array([16, 4, 1])
    flow = rng.standard_normal((64, 3))[cell]  # one velocity per cell of the 4 x 4 x 4
    still = local_sonine_moments(r, v, box, 5.5)
    moving = local_sonine_moments(r, v + flow, box, 5.5)
    assert moving[2] == still[2]
    np.testing.assert_allclose(moving[:2], still[:2], rtol=1e-10)


# -- the pressure on a sphere's surface


def test_the_polar_bands_cover_the_sphere():
    edges = polar_bin_edges()
    assert edges.size == 37 and edges[0] == 0.0 and edges[-1] == math.pi
    areas = band_areas(2.5)
    assert areas.sum() == pytest.approx(4 * math.pi * 2.5**2, rel=1e-14)
    for m in (0, 7, 18, 35):  # the band's area as the integral of R^2 sin(theta) dtheta dphi
        band = integrate.quad(math.sin, edges[m], edges[m + 1])[0] * 2 * math.pi * 2.5**2
        assert areas[m] == pytest.approx(band, rel=1e-12)


def test_the_polar_binned_normal_impulse_rebuilds_the_impulse_along_x():
    """A gas streaming along +x onto a sphere: sum |J| cos(theta) is minus the x impulse."""
    box = Box.cube(16.0)
    body = Sphere(8.0, 8.0, 8.0, 3.0)
    rng = np.random.default_rng(3)
    base = Simulation(box, 200, intruders=[body], seed=5)
    velocities = np.array([2.0, 0.3, -0.2]) + 0.3 * rng.standard_normal((200, 3))
    sim = Simulation(
        box, 200, positions=base.positions(), velocities=velocities, intruders=[body], seed=5
    )
    result = sim.run(time=6.0)
    normal = result.surface_impulse[0]
    assert normal.shape == (36,) and result.wall_collisions > 25
    edges = polar_bin_edges()
    centres = 0.5 * (edges[1:] + edges[:-1])
    rebuilt = -(normal * np.cos(centres)).sum()
    assert abs(result.impulse[0, 0]) > 0.3 * normal.sum()  # far from a cancellation
    # each |J| is along its contact point's normal: |cos(theta) - cos(centre)| within its band
    spread = np.maximum(np.abs(np.cos(edges[1:]) - np.cos(centres)),
                        np.abs(np.cos(edges[:-1]) - np.cos(centres)))  # fmt: skip
    assert abs(rebuilt - result.impulse[0, 0]) <= normal @ spread + 1e-9
    # the normal parts add up to at least the impulse's length
    assert normal.sum() >= np.linalg.norm(result.impulse[0]) - 1e-9


def test_an_isolated_sphere_in_a_dilute_gas_feels_a_flat_pressure():
    """Elastic, dilute, at T = 1: p(theta) flat within errors, n T (1 + R / R_I)^2 to O(eta)."""
    radius, n, side = 4.0, 300, 50.0
    sim = Simulation(Box.cube(side), n, intruders=[Sphere(25.0, 25.0, 25.0, radius)], seed=8)
    areas = band_areas(radius)
    # six groups of six bands: the bands at the poles are small (sin theta), and a few
    # hits per interval are far from Gaussian
    group_area = areas.reshape(6, 6).sum(axis=1)
    series = []
    for _ in range(16):
        result = sim.run(collisions=10_000)
        hits = result.surface_impulse[0].reshape(6, 6).sum(axis=1)
        series.append(hits / (result.duration * group_area))
    series = np.array(series)
    mean = series.mean(axis=0)
    err = series.std(axis=0, ddof=1) / math.sqrt(len(series))
    chi2 = np.sum(((mean - mean.mean()) / err) ** 2)
    assert chi2 < 6 + 5 * math.sqrt(2 * 6)  # flat, not a trend
    temperature = sim.peculiar_temperature()  # elastic: constant
    density = n / (side**3 - 4 / 3 * math.pi * radius**3)
    # contact theorem on the sphere of the gas spheres' centres, radius R_I + R, mapped
    # to the surface: its area is (1 + R / R_I)^2 times the intruder's
    dilute = density * temperature * (1 + 1.0 / radius) ** 2
    pooled = float(np.sum(mean * group_area) / group_area.sum())
    assert 0.97 < pooled / dilute < 1.1


# -- runs


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("small3d")
    return out, run_simulation(load_config(assignments=SMALL_3D), out)


def test_a_3d_run_measures_s_k_profiles_and_g_but_no_maps(small_run):
    _, output = small_run
    ds, s = output.dataset, output.summary
    for name in ("S_nn", "S_nT", "S_TT", "S_ll", "S_tt"):
        for twin in ("", "_err", "_static"):
            assert f"{name}{twin}" in ds.data_vars
    assert ds["S_nn"].attrs["units"] == "1/R^3" and ds["S_ll"].attrs["units"] == "E R^3/m"
    assert s["structure_samples"] == 10
    for name in ("density_profile", "temperature_profile", "axis_density", "axis_temperature"):
        assert name in ds.data_vars and f"{name}_err" in ds.data_vars
    assert "pair_correlation" in ds.data_vars and math.isfinite(s["contact_value"])
    assert "density_map" not in ds.data_vars
    assert ds["surface_pressure"].shape == (2, 36) and ds["surface_band_area"].shape == (2, 36)
    assert ds["surface_pressure"].attrs["units"] == "T_MF/R^3"
    np.testing.assert_allclose(ds["surface_angle"].values, 2.5 + 5.0 * np.arange(36))
    assert math.isnan(s["a2_local"])  # no cell of 10 R fits twice in 18 R
    assert s["contact_value_enskog"] == pytest.approx(hard_spheres.contact_value(s["phi_gas"]))


def test_a_3d_run_resumed_gives_the_space_resolved_results_bit_for_bit(small_run, tmp_path):
    _, whole = small_run
    config = load_config(assignments=SMALL_3D)
    run_simulation(config, tmp_path, until_step=9)
    resumed = run_simulation(config, tmp_path, resume=True)
    for name in ("S_nn", "S_tt", "density_profile", "axis_temperature", "pair_correlation"):
        np.testing.assert_array_equal(resumed.dataset[name].values, whole.dataset[name].values)


def test_the_memory_estimate_of_3d_s_k_is_its_accumulator():
    config = load_config(assignments=[*SMALL_3D, "system.box=30.0", "system.n_particles=2000"])
    part = memory.memory_breakdown(config)
    assert part["maps"] == 0
    acc = StructureFactorAccumulator(30.0, 30.0, config.structure_k_max, lz=30.0)
    rng = np.random.default_rng(2)
    n_samples = 20  # steps 5 ... 24 of 5 + 20, every 2: 12 - 2 = 10 samples, twice over
    for _ in range(n_samples // 2):
        acc.add(rng.random((2000, 3)) * 30.0, rng.standard_normal((2000, 3)))
    held = [acc.i, acc.j, acc.l, acc.k_vectors, acc.k, acc.shell, acc._shell_index, acc._count]
    held += [*acc._mode_sums.values(), *acc._samples]
    assert part["structure"] == pytest.approx(sum(a.nbytes for a in held), rel=0.3)


@pytest.mark.slow
def test_elastic_contact_value_of_spheres_matches_carnahan_starling(tmp_path):
    # a small intruder makes g(r) run; the normalisation takes out its volume
    side = (500 * 4 / 3 * math.pi / 0.25) ** (1 / 3)
    config = load_config(
        assignments=[
            "system.dimensions=3",
            "system.n_particles=500",
            f"system.box={side}",
            "system.alpha=1.0",
            f'intruders=[{{shape="sphere", x={side / 2}, y={side / 2}, z={side / 2}, radius=1.0}}]',
            "run.equilibration=30",
            "run.collisions_per_particle=300",
            "run.interval=100",
            "run.sample_every=1",
            "run.structure_every=1",
        ]
    )
    summary = run_simulation(config, tmp_path).summary
    chi = float(hard_spheres.contact_value(summary["phi_gas"]))
    assert summary["contact_value"] == pytest.approx(chi, rel=0.03)
    assert summary["contact_value_err"] < 0.015 * chi
    # an elastic gas is Maxwellian in every cell: a2 about the cells' flow is zero
    assert summary["a2_local_cell"] == 10.0
    assert abs(summary["a2_local"]) < 4 * summary["a2_local_err"] + 0.005


def test_simulate_draws_the_3d_profiles(tmp_path):
    from typer.testing import CliRunner

    from drivengas.cli import app

    args = ["simulate", "--out", str(tmp_path / "o"), "--json"]
    for item in SMALL_3D:
        args += ["--set", item]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "o" / "profiles.png").stat().st_size > 10_000
    assert (tmp_path / "o" / "result.png").exists()
