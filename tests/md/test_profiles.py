"""The gas at the intruders: surface and axis profiles, g(r) and its contact value."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.config import load_config
from drivengas.geometry import Box, Disk, Ellipse
from drivengas.md.checkpoint import read_checkpoint
from drivengas.md.observables import IntruderProfiles, PairCorrelation
from drivengas.md.observables.pair_correlation import contact_weights, excluded_circle_integral
from drivengas.md.observables.profiles import (
    ellipse_distance,
    inside_any,
    shell_areas,
    surface_distance,
    surface_edges,
)
from drivengas.md.runner import run_context, run_simulation
from drivengas.theory import enskog

SMALL = [
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.collisions_per_particle=60",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=3",
]
PROFILE_VARIABLES = (
    "density_profile",
    "temperature_profile",
    "axis_density",
    "axis_temperature",
    "pair_correlation",
)


def _lens(rho, radius, distance):
    """Area of the intersection of the disk of radius rho with one of ``radius`` at ``distance``."""
    if rho + radius <= distance:
        return 0.0
    if distance + min(rho, radius) <= max(rho, radius):
        return math.pi * min(rho, radius) ** 2
    a = rho * rho * math.acos((distance**2 + rho**2 - radius**2) / (2 * distance * rho))
    b = radius**2 * math.acos((distance**2 + radius**2 - rho**2) / (2 * distance * radius))
    k = (-distance + rho + radius) * (distance + rho - radius)
    k *= (distance - rho + radius) * (distance + rho + radius)
    return a + b - 0.5 * math.sqrt(k)


def _uniform_free(rng, n, shapes, box):
    """n points uniform in the box outside the shapes (rejection)."""
    points = np.empty((0, 2))
    while len(points) < n:
        p = rng.uniform((0, 0), (box.lx, box.ly), (2 * n, 2))
        points = np.concatenate([points, p[~inside_any(p, shapes, box)]])
    return points[:n]


# -- geometry against independent references


def test_ellipse_distance_against_a_sampled_boundary():
    rng = np.random.default_rng(4)
    a, b = 3.0, 1.0
    p = rng.uniform(-7, 7, (3000, 2))
    t = np.linspace(0, 2 * np.pi, 400_001)
    boundary = np.stack([a * np.cos(t), b * np.sin(t)], axis=1)
    brute = cKDTree(boundary).query(p)[0]
    d = ellipse_distance(p[:, 0], p[:, 1], a, b)
    np.testing.assert_allclose(np.abs(d), brute, atol=1e-5)
    inside = (p[:, 0] / a) ** 2 + (p[:, 1] / b) ** 2 < 1
    assert np.all(d[inside] < 0) and np.all(d[~inside] > 0)
    # a rotated, moved ellipse through surface_distance, minimum image across the box
    box = Box(30.0, 20.0)
    shape = Ellipse(28.0, 2.0, 4.0, 1.5, theta=0.7)
    q = rng.uniform((0, 0), (30, 20), (2000, 2))
    c, s = math.cos(0.7), math.sin(0.7)
    local = np.stack([4.0 * np.cos(t), 1.5 * np.sin(t)], axis=1)
    rotated = local @ np.array([[c, -s], [s, c]]).T
    offsets = q - np.array(shape.center)
    offsets -= np.round(offsets / (30.0, 20.0)) * (30.0, 20.0)
    np.testing.assert_allclose(
        np.abs(surface_distance(q, shape, box)), cKDTree(rotated).query(offsets)[0], atol=1e-5
    )


def test_shell_areas_are_exact_near_the_other_intruder():
    box = Box(200.0, 200.0)
    a, b = Disk(85.0, 100.0, 10.0), Disk(115.0, 100.0, 10.0)
    edges = surface_edges([a, b], box)
    assert edges[0] == 1.0 and np.allclose(np.diff(edges)[:20], 0.5) and edges[-1] <= 90.0
    areas = shell_areas([a, b], box, 0, edges)
    rho = 10.0 + edges
    lens = np.array([_lens(r, 10.0, 30.0) for r in rho])
    exact = np.pi * np.diff(rho**2) - np.diff(lens)  # the annulus less its part inside B
    assert np.diff(lens)[20] > 0.05 * exact[20]  # the shells do cut B
    np.testing.assert_allclose(areas, exact, rtol=5e-4)
    # an ellipse alone: its parallel shells have area P ds + pi (s2^2 - s1^2) (Steiner)
    ellipse = Ellipse(100.0, 100.0, 6.0, 2.0, theta=0.3)
    e_edges = surface_edges([ellipse], box)
    t = np.linspace(0, 2 * np.pi, 200_001)
    perimeter = np.trapezoid(np.hypot(6.0 * np.sin(t), 2.0 * np.cos(t)), t)
    steiner = np.diff(perimeter * e_edges + np.pi * e_edges**2)
    np.testing.assert_allclose(shell_areas([ellipse], box, 0, e_edges), steiner, rtol=1e-9)


def test_the_free_area_loss_of_g_against_the_closed_form_for_a_disk():
    box = Box(200.0, 200.0)
    r = np.array([0.5, 2.0, 5.0])
    rho = np.linspace(10.0, 15.0, 400_001)
    expected = []
    for radius in r:
        x = rho[rho < 10.0 + radius][1:]
        frac = np.arccos(np.clip((x * x + radius**2 - 100.0) / (2 * x * radius), -1, 1)) / np.pi
        expected.append(np.trapezoid(2 * np.pi * x * frac, x))
    loss = excluded_circle_integral([Disk(100.0, 100.0, 10.0)], box, r)
    np.testing.assert_allclose(loss, expected, rtol=2e-3)


def test_the_contact_weights_extrapolate_a_line_exactly():
    centres = 0.01 + 0.02 * np.arange(250)
    g = 1.7 - 1.3 * (centres - 2.0)
    assert contact_weights(centres) @ g == pytest.approx(1.7, abs=1e-12)


# -- an ideal gas: flat profiles, g = 1


@pytest.fixture(scope="module")
def uniform():
    """Both observables fed 100 samples of 3000 uniform points with Maxwellian velocities."""
    config = load_config(assignments=["run.structure_every=1"])
    context = run_context(config)
    box, shapes = config.geometry()
    profiles, pairs = IntruderProfiles(), PairCorrelation()
    profiles.prepare(context)
    pairs.prepare(context)
    rng = np.random.default_rng(11)
    n = config.n_particles
    for _ in range(100):
        points = _uniform_free(rng, n, shapes, box)
        velocities = rng.normal(0.0, math.sqrt(context.t_mf), (n, 2)) + 0.3  # a drift
        profiles.add(points, velocities)
        pairs.add(points)
    density = n / (box.area - sum(shape.area for shape in shapes))
    return context, profiles, pairs, density


def _pulls(value, error, expected):
    ok = np.isfinite(value) & (error > 0)
    return ((value - expected) / error)[ok]


def test_uniform_points_give_a_flat_density_and_temperature(uniform):
    context, profiles, _, density = uniform
    ds = profiles.to_dataset()
    z = _pulls(ds["density_profile"].values, ds["density_profile_err"].values, density)
    assert z.size == ds["density_profile"].size  # every bin has an area and counts
    # ~120 pulls: their mean square is 1 +- 0.13
    assert np.abs(z).max() < 5 and np.mean(z**2) < 1.6
    # the bins next to B (the gap) carry the exact areas of the lens cut
    gap = (ds["surface_distance"].values > 8) & (ds["surface_distance"].values < 12)
    np.testing.assert_allclose(ds["density_profile"].values[:, gap], density, rtol=0.12)
    t = _pulls(ds["temperature_profile"].values, ds["temperature_profile_err"].values, 1.0)
    assert np.abs(t).max() < 5.5 and np.mean(t**2) < 1.6  # in T_MF, the drift removed
    free = np.isclose(ds["axis_bin_area"].values, 1.0)  # strips clear of A and B
    assert free.sum() > 300
    # ~8 disks per bin in all: pooled over the free bins, and the errors against Poisson's
    counted = ds["axis_density"].values[free].sum() * 100  # bins of 1 R^2, 100 samples
    assert ds["axis_density"].values[free].mean() == pytest.approx(
        density, abs=4 * math.sqrt(counted) / (100 * free.sum())
    )
    poisson = np.sqrt(density / 100)
    assert np.mean(ds["axis_density_err"].values[free]) == pytest.approx(poisson, rel=0.15)
    # bins inside A and B hold nothing and have no area: NaN, not zero
    position = ds["axis_position"].values
    inside = np.abs(np.abs(position) - 15.0) < 9.5
    assert np.all(np.isnan(ds["axis_density"].values[inside]))
    for name in ("density_profile", "temperature_profile", "axis_density", "axis_temperature"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
        assert ds[f"{name}_err"].attrs["units"] == ds[name].attrs["units"]


def test_uniform_points_give_g_equal_to_one(uniform):
    _, _, pairs, _ = uniform
    ds = pairs.to_dataset()
    z = _pulls(ds["pair_correlation"].values, ds["pair_correlation_err"].values, 1.0)
    assert z.size == ds["r"].size and np.abs(z).max() < 4.5 and np.mean(z**2) < 1.3
    # the normalisation's intruder term matters at this precision: pooled over r < 5 R
    mean = float(np.mean(ds["pair_correlation"].values))
    assert mean == pytest.approx(1.0, abs=1e-3)
    summary = pairs.summary()
    assert summary["contact_value"] == pytest.approx(1.0, abs=4 * summary["contact_value_err"])


# -- runs: what they write, resuming, and no intruders


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    return out, run_simulation(load_config(assignments=SMALL), out)


def test_a_run_with_intruders_writes_the_profiles(small_run):
    out, output = small_run
    ds = io.read_dataset(out / "result.nc")
    for name in PROFILE_VARIABLES:
        assert name in ds and f"{name}_err" in ds, name
    assert ds["density_profile"].dims == ("intruder", "surface_distance")
    assert ds["axis_density"].dims == ("axis_position",)
    # 10 measured structure samples (steps 12, 15, ..., 39)
    assert "10 samples" in ds["density_profile"].attrs["long_name"]
    assert ds["axis_position"].values.min() > -20.0 and ds["axis_position"].values.max() < 20.0
    summary = output.summary
    assert summary["contact_value_enskog"] == pytest.approx(
        float(enskog.contact_value(summary["phi_gas"]))
    )
    assert math.isfinite(summary["contact_value"]) and summary["contact_value_err"] > 0


@pytest.mark.parametrize("name", ["axis_density", "axis_temperature"])
def test_the_axis_plot_leaves_out_the_band_within_r_of_a_surface(small_run, name):
    """No centre lies within 1 R of an intruder: bins there would draw a false depletion."""
    from matplotlib.figure import Figure

    from drivengas.plot import plot_axis_profile

    ds = io.read_dataset(small_run[0] / "result.nc")
    ax = Figure().subplots()
    plot_axis_profile(ds, name, ax=ax, merge=1)
    (line,) = ax.get_lines()[:1]
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    drawn = x[np.isfinite(y)]
    # A at -6, B at +6 on the axis (radius 3): centres from |x -+ 6| >= 4, bins of R/2
    for centre in (-6.0, 6.0):
        assert np.all(np.abs(drawn - centre) - 0.25 >= 4.0 - 1e-9)
    assert np.any(np.abs(np.abs(drawn) - 10.25) < 0.3)  # the gas beyond the band is drawn
    assert np.any(np.abs(drawn) < 1.0)  # and between the two


def test_resume_gives_the_profiles_bit_for_bit(small_run, tmp_path):
    _, output = small_run
    config = load_config(assignments=SMALL)
    run_simulation(config, tmp_path, until_step=23)
    saved = read_checkpoint(tmp_path / "checkpoint.npz").observables
    assert saved["profiles"]["counts"].shape[0] == 4  # steps 12, 15, 18, 21
    assert saved["pair_correlation"]["counts"].shape[0] == 4
    resumed = run_simulation(config, tmp_path, resume=True)
    xr.testing.assert_identical(output.dataset.drop_attrs(), resumed.dataset.drop_attrs())


def test_state_round_trips_and_refuses_a_bad_shape(small_run):
    out, _ = small_run
    config = load_config(assignments=SMALL)
    saved = read_checkpoint(out / "checkpoint.npz").observables
    for cls in (IntruderProfiles, PairCorrelation):
        fresh = cls()
        fresh.prepare(run_context(config))
        fresh.from_state(saved[cls.name])
        state = fresh.state()
        assert state.keys() == saved[cls.name].keys()
        for key, value in state.items():
            np.testing.assert_array_equal(value, saved[cls.name][key])
        with pytest.raises(ValueError):
            fresh.from_state({**saved[cls.name], "counts": np.zeros((2, 3))})


def test_a_run_without_intruders_has_no_profiles(tmp_path):
    config = load_config(assignments=[*SMALL, "intruders=[]"])
    output = run_simulation(config, tmp_path)
    ds = io.read_dataset(tmp_path / "result.nc")
    for name in (*PROFILE_VARIABLES, "surface_distance", "axis_position", "r"):
        assert name not in ds
    assert "contact_value" not in output.summary
    assert read_checkpoint(tmp_path / "checkpoint.npz").observables["profiles"] == {}


def test_one_intruder_has_surface_profiles_but_no_axis(tmp_path):
    ellipse = 'intruders=[{shape="ellipse", x=20.0, y=20.0, a=4.0, b=2.0, theta=30}]'
    config = load_config(assignments=[*SMALL, ellipse])
    ds = run_simulation(config, tmp_path).dataset
    assert ds["density_profile"].sizes["intruder"] == 1
    assert "axis_density" not in ds and "axis_position" not in ds


def test_contact_value_is_in_simulate_json(tmp_path):
    args = ["simulate", "--out", str(tmp_path / "run"), "--json"]
    for item in SMALL:
        args += ["--set", item]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout[result.stdout.index("{") :])
    assert {"contact_value", "contact_value_err", "contact_value_enskog"} <= summary.keys()


# -- the contact value of an equilibrium hard-disk fluid


@pytest.mark.slow
@pytest.mark.parametrize("phi", [0.25, 0.35])
def test_elastic_contact_value_matches_henderson(phi, tmp_path):
    # a tiny intruder makes the observables run; the normalisation takes out its area
    side = math.sqrt(1000 * math.pi / phi)
    config = load_config(
        assignments=[
            "system.n_particles=1000",
            f"system.box={side}",
            "system.alpha=1.0",
            f'intruders=[{{shape="disk", x={side / 2}, y={side / 2}, radius=1.0}}]',
            "run.equilibration=50",
            "run.collisions_per_particle=1000",
            "run.interval=100",
            "run.sample_every=1",
            "run.structure_every=1",
        ]
    )
    summary = run_simulation(config, tmp_path).summary
    chi = float(enskog.contact_value(summary["phi_gas"]))
    assert summary["contact_value_enskog"] == pytest.approx(chi)
    assert summary["contact_value"] == pytest.approx(chi, rel=0.03)
    assert summary["contact_value_err"] < 0.015 * chi


def test_temperature_error_needs_two_occupied_samples():
    from drivengas.analysis.statistics import column_ratios

    counts = np.array([[3.0, 0.0], [0.0, 2.0], [0.0, 1.0]])
    energy = np.array([[4.5, 0.0], [0.0, 2.0], [0.0, 1.5]])
    ratio, error = column_ratios(energy, counts)
    np.testing.assert_allclose(ratio, [1.5, 3.5 / 3.0])
    assert np.isnan(error[0])  # one sample only
    assert np.isfinite(error[1])
