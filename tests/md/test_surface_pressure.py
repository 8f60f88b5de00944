"""The pressure on the intruders' surfaces (``surface_pressure``) and the torques in the output."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import ellipe
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.geometry import Disk, Ellipse
from drivengas.md._kernels.layout import N_SURFACE_BINS
from drivengas.md.observables.surface import bin_arc_lengths, bin_edges
from drivengas.md.simulation import Simulation

BOX = 40.0
CENTRES = np.radians(np.arange(N_SURFACE_BINS) * 360.0 / N_SURFACE_BINS + 2.5)


def test_bin_arc_lengths_add_up_to_the_perimeter():
    assert bin_arc_lengths(3.0, 3.0).sum() == pytest.approx(2 * math.pi * 3.0, rel=1e-14)
    a, b = 6.0, 2.0
    arcs = bin_arc_lengths(a, b)
    assert arcs.sum() == pytest.approx(4 * a * ellipe(1 - (b / a) ** 2), rel=1e-12)
    # the ellipse's mirror symmetries: theta -> -theta and theta -> pi - theta
    np.testing.assert_allclose(arcs, arcs[::-1], rtol=1e-12)
    np.testing.assert_allclose(arcs[: N_SURFACE_BINS // 2], arcs[N_SURFACE_BINS // 2 :], rtol=1e-12)

    # another route: ds = sqrt(r^2 + r'^2) dtheta with the polar form r(theta)
    def speed(t):
        q = (b * math.cos(t)) ** 2 + (a * math.sin(t)) ** 2
        r = a * b / math.sqrt(q)
        dr = -0.5 * a * b * (a * a - b * b) * math.sin(2 * t) / q**1.5
        return math.hypot(r, dr)

    edges = bin_edges()
    for m in (0, 5, 17, 18, 40):
        assert arcs[m] == pytest.approx(quad(speed, edges[m], edges[m + 1])[0], rel=1e-10)
    assert bin_edges()[0] == 0.0 and bin_edges()[-1] == 2 * math.pi


def _outward_normals(a, b, theta):
    """Unit outward normals [box frame] at the bins' centre angles of an ellipse (a = b: disk)."""
    t = np.arctan2(a * np.sin(CENTRES), b * np.cos(CENTRES))  # the parameter of the point
    nu, nw = b * np.cos(t), a * np.sin(t)
    norm = np.hypot(nu, nw)
    nu, nw = nu / norm, nw / norm
    c, s = math.cos(theta), math.sin(theta)
    return np.stack([c * nu - s * nw, s * nu + c * nw], axis=1)


def _normal_spread(a, b, samples=201):
    """Per bin, the largest |n(theta) - n(bin centre)| over the bin (theta sampled finely)."""
    edges = bin_edges()
    spread = np.empty(N_SURFACE_BINS)
    for m in range(N_SURFACE_BINS):
        theta = np.linspace(edges[m], edges[m + 1], samples)
        t = np.arctan2(a * np.sin(theta), b * np.cos(theta))
        n = np.stack([b * np.cos(t), a * np.sin(t)], axis=1)
        n /= np.linalg.norm(n, axis=1)[:, None]
        spread[m] = np.linalg.norm(n - _outward_normals(a, b, 0.0)[m], axis=1).max()
    return spread


@pytest.mark.parametrize(
    ("body", "theta"), [(Disk(20.0, 20.0, 4.0), 0.0), (Ellipse(20.0, 20.0, 6.0, 2.0, 0.6), 0.6)]
)
def test_the_binned_normal_impulse_sums_to_minus_the_impulse(body, theta):
    """A gas streaming along +x: a net impulse near the normal ones' sum, rebuilt from the bins."""
    rng = np.random.default_rng(2)
    base = Simulation(BOX, 200, intruders=[body], seed=4)
    velocities = np.array([2.0, 0.3]) + 0.3 * rng.standard_normal((200, 2))
    sim = Simulation(
        BOX, 200, positions=base.positions(), velocities=velocities, intruders=[body], seed=4
    )
    result = sim.run(time=15.0)
    normal = result.surface_impulse[0]
    assert result.wall_collisions > 25
    a, b = (body.radius, body.radius) if isinstance(body, Disk) else (body.a, body.b)
    rebuilt = -(normal[:, None] * _outward_normals(a, b, theta)).sum(axis=0)
    assert np.linalg.norm(result.impulse[0]) > 0.3 * normal.sum()  # far from a cancellation
    # each impulse is along the normal at its contact point: |n - n(centre)| within its bin
    assert np.linalg.norm(rebuilt - result.impulse[0]) <= normal @ _normal_spread(a, b) + 1e-9


def test_an_isolated_disk_in_a_dilute_gas_feels_a_flat_pressure():
    """Elastic, dilute, at T = 1: p(theta) flat within errors, n T (1 + R / R_I) to O(phi)."""
    radius, n = 5.0, 250
    box = 120.0
    sim = Simulation(box, n, temperature=1.0, intruders=[Disk(60.0, 60.0, radius)], seed=7)
    arcs = bin_arc_lengths(radius, radius)
    series = []
    for _ in range(16):
        result = sim.run(collisions=4000)
        series.append(result.surface_impulse[0] / (result.duration * arcs))
    series = np.array(series)
    mean = series.mean(axis=0)
    err = series.std(axis=0, ddof=1) / math.sqrt(len(series))
    assert np.all(mean > 0)
    chi2 = np.sum(((mean - mean.mean()) / err) ** 2)
    assert chi2 < N_SURFACE_BINS + 5 * math.sqrt(2 * N_SURFACE_BINS)  # flat, not a trend
    temperature = sim.peculiar_temperature()  # elastic: constant
    density = n / (box * box - math.pi * radius**2)
    # contact theorem on the circle of the disks' centres, radius R_I + R, mapped to the surface
    dilute = density * temperature * (1 + 1.0 / radius)
    assert 1.0 < mean.mean() / dilute < 1.15


def test_the_run_writes_surface_pressure_and_torques(tmp_path):
    out = tmp_path / "o"
    settings = [
        "system.n_particles=300", "system.box=40.0",
        'intruders=[{shape="ellipse", x=12.0, y=20.0, a=4.0, b=2.0, theta=30.0},'
        ' {shape="disk", x=26.0, y=20.0, radius=3.0}]',
        "run.equilibration=10", "run.collisions_per_particle=60", "run.interval=6",
        "run.structure_every=0",
    ]  # fmt: skip
    args = ["simulate", "--out", str(out), "--json"]
    for item in settings:
        args += ["--set", item]
    cli = CliRunner().invoke(app, args)
    assert cli.exit_code == 0, cli.output
    summary = json.loads(cli.stdout)
    ellipse, disk = summary["intruder_forces"]
    assert summary["torque_units"] == "T_MF"
    assert ellipse["torque"] != 0 and ellipse["torque_err"] > 0
    assert abs(disk["torque"]) < 1e-12 * abs(disk["fx"]) + 1e-12
    ds = io.read_dataset(out / "result.nc")
    assert ds["torque"].dims == ("interval", "intruder") and ds["torque"].attrs["units"] == "T_MF"
    assert "counter-clockwise" in ds["torque"].attrs["long_name"]
    np.testing.assert_allclose(ds["torque"].values.mean(axis=0)[0], ellipse["torque"])
    p = ds["surface_pressure"]
    assert p.dims == ("intruder", "surface_angle") and p.shape == (2, N_SURFACE_BINS)
    assert (
        p.attrs["units"] == "T_MF/R^2" and ds["surface_pressure_err"].attrs["units"] == "T_MF/R^2"
    )
    assert np.all(p.values >= 0) and p.values.mean() > 0
    assert np.all(ds["surface_pressure_err"].values >= 0)
    # minus the integral of p n ds is the mean force, up to the bins' width
    for i, (a, b, theta) in enumerate([(4.0, 2.0, math.radians(30.0)), (3.0, 3.0, 0.0)]):
        ds_arc = ds["surface_arc_length"].values[i]
        rebuilt = -(p.values[i, :, None] * ds_arc[:, None] * _outward_normals(a, b, theta)).sum(0)
        total = (p.values[i] * ds_arc).sum()  # the mean total normal force
        force = ds["force"].values[:, i, :].mean(axis=0)
        assert np.linalg.norm(rebuilt - force) <= (p.values[i] * ds_arc) @ _normal_spread(a, b)
        assert np.linalg.norm(rebuilt - force) < 0.05 * total
