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
