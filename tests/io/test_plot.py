"""Plot functions return Axes / Figures with labelled, unit-carrying axes."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from drivengas import plot  # noqa: E402
from drivengas.geometry import Box  # noqa: E402
from drivengas.theory import figures  # noqa: E402
from drivengas.theory.force import pair_layout  # noqa: E402


@pytest.fixture(scope="module")
def datasets():
    return {
        "distance": figures.force_vs_distance(distances=np.linspace(22, 100, 6)),
        "phi": figures.force_vs_phi(phis=np.linspace(0.1, 0.7, 5)),
        "ecc": figures.force_vs_eccentricity(b_values=[3.0, 6.0, 10.0]),
        "orient": figures.force_vs_orientation(thetas=np.linspace(0, np.pi, 5)),
        "map": figures.orientation_map(n_angles=5),
        "diagram": figures.transition_diagram(alphas=[0.7, 0.9], distances=[30.0, 60.0]),
    }


def test_plot_functions_return_labelled_axes(datasets):
    axes = [
        plot.plot_force_vs_distance(datasets["distance"]),
        plot.plot_force_vs_phi(datasets["phi"]),
        plot.plot_force_vs_eccentricity(datasets["ecc"]),
        plot.plot_force_vs_orientation(datasets["orient"]),
        plot.plot_orientation_map(datasets["map"]),
        plot.plot_transition_diagram(datasets["diagram"]),
        plot.plot_layout(pair_layout(30, Box.square(200), "ellipse"), Box.square(200)),
    ]
    for ax in axes:
        assert isinstance(ax, Axes)
        assert ax.get_xlabel() and ax.get_ylabel()
    assert "R" in axes[0].get_xlabel()


def test_plot_draws_on_given_axes(datasets):
    fig = Figure()
    ax = fig.add_subplot()
    assert plot.plot_force_vs_distance(datasets["distance"], ax=ax) is ax
    assert len(ax.lines) >= 3  # one per structure reading, plus the zero line


def test_figures_return_figures(datasets, tmp_path):
    figs = [
        plot.figure_force_vs_distance(datasets["distance"]),
        plot.figure_force_vs_phi(datasets["phi"]),
        plot.figure_force_vs_eccentricity(datasets["ecc"]),
        plot.figure_force_vs_orientation(datasets["orient"]),
        plot.figure_orientation_map(datasets["map"]),
        plot.figure_transition_diagram(datasets["diagram"]),
    ]
    for i, fig in enumerate(figs):
        assert isinstance(fig, Figure)
        fig.savefig(tmp_path / f"{i}.png")


def test_finite_size_figure_has_the_2d_slope_and_the_3d_limit():
    ds = figures.finite_size(ratios=[3.0, 6.0, 12.0], structures=("leading",))
    fig = plot.figure_finite_size(ds)
    two, three = fig.axes
    assert (two.get_title(), three.get_title()) == ("2D", "3D")
    ratio = ds["ratio"].values
    # 2D: the guide through the last point has the slope -A R_I / pi per ln L
    curve, guide = two.lines
    np.testing.assert_array_equal(curve.get_ydata(), ds["force"].sel(dimensions=2)[0].values)
    slope = np.diff(guide.get_ydata()) / np.diff(np.log(ratio))
    np.testing.assert_allclose(slope, float(ds["log_slope_2d"]), rtol=1e-12)
    assert guide.get_ydata()[-1] == curve.get_ydata()[-1]
    # 3D: the curve and a level line at the extrapolated limit
    curve3, limit = three.lines
    np.testing.assert_array_equal(curve3.get_ydata(), ds["force"].sel(dimensions=3)[0].values)
    assert np.all(np.asarray(limit.get_ydata()) == float(ds["limit_3d"][0]))
    for ax in (two, three):
        assert ax.get_xlabel() == r"$L / D_{AB}$" and ax.get_ylabel()


def test_transition_diagram_of_spheres_says_there_is_no_sign_change(tmp_path):
    ds = figures.transition_diagram_3d(alphas=[0.7, 0.9], distances=[30.0, 60.0])
    assert np.all(np.isnan(ds["phi_c"].values))  # neither reading changes sign below freezing
    fig = plot.figure_transition_diagram(ds)
    (ax,) = fig.axes
    assert all(np.isnan(np.asarray(line.get_ydata())).all() for line in ax.lines)  # nothing drawn
    assert ax.get_legend() is None  # and no key to it
    (text,) = ax.texts
    assert text.get_text().startswith("no sign change in the fluid")
    assert "$D_{AB}$ = 30-60 $R$" in text.get_text()
    assert ax.get_xlim() == (0.7, 0.9) and ax.get_ylim() == (
        0.0,
        0.5,
    )  # the hard-sphere fluid, not the disks' 0.75
    fig.savefig(tmp_path / "phi_c_3d.png")


def test_transition_diagram_of_spheres_at_one_alpha_draws_without_a_warning(tmp_path):
    """One alpha: no x range to set (matplotlib warns of identical limits, an error here)."""
    ds = figures.transition_diagram_3d(alphas=[0.8], distances=[30.0])
    fig = plot.figure_transition_diagram(ds)
    (ax,) = fig.axes
    low, high = ax.get_xlim()
    assert low < 0.8 < high
    fig.savefig(tmp_path / "phi_c_3d_one_alpha.png")
