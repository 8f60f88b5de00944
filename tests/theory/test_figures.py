"""The theory figures as xarray Datasets: structure, units and physics sanity (small grids)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from drivengas.geometry import Box
from drivengas.theory import figures, force, hydro, transition

# Same integrals through the figure function and directly: round-off only.
SAME = 1e-12
# The orientation map's symmetries relate layouts whose angles differ by
# round-off (pi - theta on a linspace grid): 1e-9 relative.
SYMMETRY = 1e-9

ALL = force.STRUCTURES


def check_dataset(ds: xr.Dataset, dims: dict[str, tuple[str, ...]]):
    assert isinstance(ds, xr.Dataset)
    for name, want in dims.items():
        assert ds[name].dims == want
    for name, var in ds.data_vars.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    for name, coord in ds.coords.items():
        assert "long_name" in coord.attrs, name
        if coord.dtype.kind == "f":  # string coordinates (structure, mode) have no unit
            assert "units" in coord.attrs, name
    for key in ("box_lx", "box_ly", "length_unit", "force_unit", "k_space"):
        assert key in ds.attrs


def test_force_vs_distance():
    d = np.array([21.0, 30.0, 60.0, 100.0])
    ds = figures.force_vs_distance(d, structures=ALL)
    check_dataset(ds, {"force": ("structure", "distance")})
    assert list(ds.structure.values) == list(ALL)
    assert np.all(np.isfinite(ds.force))
    assert ds.force.attrs["units"] == "T_MF/R" and ds.distance.attrs["units"] == "R"
    # vanishes at D = L/2 by symmetry
    at_half = ds.force.sel(distance=100.0)
    assert np.all(np.abs(at_half) <= SYMMETRY * np.abs(ds.force.sel(distance=30.0)))
    # the paper's reading at the paper's state: repulsive and decreasing with distance (Fig. 3a)
    neq = ds.force.sel(structure="nonequilibrium").values
    assert np.all(neq[:-1] > 0) and np.all(np.diff(neq) < 0)
    # same number as the direct call
    c = hydro.HydroCoefficients.from_state(force.REFERENCE_PHI, force.REFERENCE_ALPHA)
    box = Box.square(force.REFERENCE_BOX)
    direct = force.intruder_forces(force.pair_layout(30.0, box), box, c, "full")[1, 0]
    assert ds.force.sel(structure="full", distance=30.0) == pytest.approx(direct, rel=SAME)


def test_force_vs_distance_default_grid():
    ds = figures.force_vs_distance(structures=("leading",))
    assert ds.distance.size == 80
    assert ds.distance[0] == pytest.approx(20.5) and ds.distance[-1] == pytest.approx(100.0)


def test_force_vs_phi():
    phis = np.array([0.1, 0.3, 0.5, 0.65])
    ds = figures.force_vs_phi(phis, structures=("leading", "nonequilibrium"))
    check_dataset(ds, {"force": ("structure", "phi"), "phi_c": ("structure",)})
    assert np.all(np.isfinite(ds.force)) and np.all(np.isfinite(ds.phi_c))
    assert float(ds.phi_c.sel(structure="leading")) == pytest.approx(
        transition.leading_transition_density(), abs=1e-6
    )
    # the sign follows phi_c: repulsive below, attractive above
    for s in ("leading", "nonequilibrium"):
        f, pc = ds.force.sel(structure=s).values, float(ds.phi_c.sel(structure=s))
        assert np.all((f > 0) == (phis < pc))


def test_force_vs_eccentricity():
    b = np.array([3.0, 5.0, 7.0, 10.0])
    ds = figures.force_vs_eccentricity(b, structures=ALL)
    check_dataset(
        ds,
        {
            "force": ("structure", "b"),
            "force_ratio": ("structure", "b"),
            "circle_force": ("structure",),
        },
    )
    assert np.all(np.isfinite(ds.force_ratio))
    np.testing.assert_allclose(ds.a * ds.b, 100.0, rtol=SAME)  # constant area pi a b = pi R_I^2
    np.testing.assert_allclose(ds.eccentricity, np.sqrt(1 - (b / ds.a) ** 2), rtol=SAME)
    # b = R_I is the circle
    np.testing.assert_allclose(ds.force_ratio.sel(b=10.0), 1.0, rtol=SYMMETRY)
    # paper Fig. 5: the force grows monotonically with eccentricity (theta = pi/2).
    # Holds for the leading and nonequilibrium readings; the full reading is
    # not monotone (measured ratio 0.977 at b = 7 R).
    for s in ("leading", "nonequilibrium"):
        assert np.all(np.diff(ds.force_ratio.sel(structure=s).values) < 0)


def test_force_vs_orientation():
    thetas = np.array([0.0, math.pi / 8, math.pi / 4, 3 * math.pi / 8, math.pi / 2])
    ds = figures.force_vs_orientation(thetas, structures=ALL)
    check_dataset(
        ds,
        {
            "force": ("structure", "mode", "theta_a"),
            "force_ratio": ("structure", "mode", "theta_a"),
        },
    )
    assert list(ds["mode"].values) == ["parallel", "mirror"]
    np.testing.assert_allclose(ds.force_ratio.sel(theta_a=0.0), 1.0, rtol=SAME)
    # parallel and mirror are the same layout at theta = 0 and pi/2
    for t in (0.0, math.pi / 2):
        sel = ds.force.sel(theta_a=t)
        np.testing.assert_allclose(sel.sel(mode="parallel"), sel.sel(mode="mirror"), rtol=SYMMETRY)
    # paper Fig. 6: stronger at pi/2 than at 0
    assert np.all(ds.force_ratio.sel(theta_a=math.pi / 2) > 1)
    # paper Fig. 6: theta_B = pi - theta_A "slightly stronger" than theta_B = theta_A
    # in between.  True for the leading and full readings; the nonequilibrium
    # reading gives the opposite ordering (measured 1.1711 against 1.1768 at pi/8).
    inner = ds.force_ratio.isel(theta_a=slice(1, -1))
    for s in ("leading", "full"):
        r = inner.sel(structure=s)
        assert np.all(r.sel(mode="mirror") > r.sel(mode="parallel"))


def test_orientation_map_symmetries():
    n = 7
    ds = figures.orientation_map(n)
    check_dataset(ds, {"force": ("theta_a", "theta_b")})
    F = ds.force.values
    assert np.all(np.isfinite(F))
    scale = np.max(np.abs(F))
    # mirror y -> -y maps theta to pi - theta for both: F(pi - a, pi - b) = F(a, b)
    np.testing.assert_allclose(F[::-1, ::-1], F, rtol=0, atol=SYMMETRY * scale)
    # mirror x -> -x swaps A and B and maps theta to pi - theta: F(pi - b, pi - a) = F(a, b)
    np.testing.assert_allclose(F[::-1, ::-1].T, F, rtol=0, atol=SYMMETRY * scale)
    # hence symmetric: F(b, a) = F(a, b)
    np.testing.assert_allclose(F.T, F, rtol=0, atol=SYMMETRY * scale)
    # paper Fig. 7: strongest at theta_A = theta_B = pi/2; weakest for |theta_A - theta_B| = pi/2
    # with one of them at pi/2
    mid = n // 2
    assert np.unravel_index(np.argmax(F), F.shape) == (mid, mid)
    assert F.min() == pytest.approx(F[0, mid], rel=SYMMETRY)
    assert ds.attrs["structure"] == "nonequilibrium"


def test_transition_diagram():
    alphas, distances = np.array([0.7, 0.9]), np.array([25.0, 50.0])
    ds = figures.transition_diagram(alphas, distances)
    check_dataset(ds, {"phi_c": ("structure", "alpha", "distance")})
    assert list(ds.structure.values) == ["leading", "nonequilibrium"]
    np.testing.assert_allclose(
        ds.phi_c.sel(structure="leading"), transition.leading_transition_density(), atol=1e-6
    )
    neq = ds.phi_c.sel(structure="nonequilibrium").values
    assert np.all((neq > 0) & (neq < 0.75))
    full = figures.transition_diagram(alphas[:1], distances[:1], structures=("full",))
    assert np.isnan(full.phi_c.values).all()  # the full reading never changes sign


def test_collisional_noise_reaches_every_figure_and_its_attributes():
    # the temperature noise raises S_TT at finite k and leaves the k -> 0
    # leading forms alone; the transition follows transition_densities
    k = np.array([0.05, 0.2, 1.0])
    plain = figures.structure_factor_curves(k)
    noisy = figures.structure_factor_curves(k, collisional_noise=True)
    assert (plain.attrs["collisional_noise"], noisy.attrs["collisional_noise"]) == (0, 1)
    assert np.all(noisy.S_TT.sel(model="full") > plain.S_TT.sel(model="full"))
    np.testing.assert_array_equal(noisy.S_nn.sel(model="leading"), plain.S_nn.sel(model="leading"))
    ds = figures.transition_diagram([0.8], [30.0], collisional_noise=True)
    assert ds.attrs["collisional_noise"] == 1
    assert float(ds.phi_c.sel(structure="nonequilibrium").squeeze()) == pytest.approx(
        transition.transition_density(0.8, 30.0, "nonequilibrium", collisional_noise=True),
        abs=1e-12,
    )
    fig3a = figures.force_vs_distance(
        [30.0], structures=("nonequilibrium",), collisional_noise=True
    )
    coeffs = hydro.HydroCoefficients.from_state(force.REFERENCE_PHI, 0.8, collisional_noise=True)
    box = Box.square(force.REFERENCE_BOX)
    direct = force.intruder_forces(force.pair_layout(30.0, box), box, coeffs, "nonequilibrium")
    assert float(fig3a.force[0, 0]) == pytest.approx(direct[1, 0], rel=SAME)
    # the others: the flag changes the nonequilibrium force (by ~2 % here)
    one = ("nonequilibrium",)
    for make in (
        lambda noise: figures.force_vs_phi([0.3], structures=one, collisional_noise=noise),
        lambda noise: figures.force_vs_eccentricity([5.0], structures=one, collisional_noise=noise),
        lambda noise: figures.force_vs_orientation([0.5], structures=one, collisional_noise=noise),
        lambda noise: figures.orientation_map(2, collisional_noise=noise),
    ):
        plain, noisy = make(False), make(True)
        assert noisy.attrs["collisional_noise"] == 1
        assert not np.allclose(noisy.force.values, plain.force.values, rtol=1e-3, atol=0)
