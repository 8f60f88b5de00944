"""What `drivengas simulate` reports: summary and JSON keys, result.nc, the table, result.png."""

import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from drivengas import io, plot  # noqa: E402
from drivengas.analysis.statistics import (  # noqa: E402
    MIN_INTERVALS_FOR_ERRORS,
    MIN_INTERVALS_FOR_FIT,
    few_intervals_note,
)
from drivengas.cli import app  # noqa: E402
from drivengas.config import load_config  # noqa: E402
from drivengas.md.memory import estimate_memory_bytes  # noqa: E402
from drivengas.md.runner import run_simulation  # noqa: E402

BASE = [
    "system.n_particles=300",
    "system.box=40.0",
    "run.equilibration=10",
    "run.sample_every=2",
    "run.interval=2",
    "run.structure_every=2",
    "run.structure_k_max=1.0",
]
# B is reached from A across the periodic boundary: A -> B is (-12, -12), not (28, 28)
ACROSS = (
    'intruders=[{shape="disk", x=6.0, y=6.0, radius=3.0},'
    ' {shape="disk", x=34.0, y=34.0, radius=3.0}]'
)
ONE = 'intruders=[{shape="disk", x=20.0, y=20.0, radius=3.0}]'
THREE = (
    'intruders=[{shape="disk", x=8.0, y=20.0, radius=3.0},'
    ' {shape="ellipse", x=24.0, y=20.0, a=5.0, b=2.0, theta=30.0},'
    ' {shape="disk", x=20.0, y=35.0, radius=2.0}]'
)
LONG = "run.collisions_per_particle=40"  # 20 intervals of 2, 20 measured steps
SHORT = "run.collisions_per_particle=12"  # 6 intervals, 6 measured steps
runner = CliRunner()


def _run(tmp_path_factory, *settings):
    out = tmp_path_factory.mktemp("run")
    config = load_config(assignments=[*BASE, *settings])
    return config, run_simulation(config, out), io.read_dataset(out / "result.nc")


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return _run(tmp_path_factory, ACROSS, LONG, "system.alpha_wall=0.9")


@pytest.fixture(scope="module")
def one(tmp_path_factory):
    return _run(tmp_path_factory, ONE, LONG)


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    return _run(tmp_path_factory, THREE, SHORT)


def _cli(tmp_path, *settings, as_json=False, out="o"):
    args = ["simulate", "--out", str(tmp_path / out)]
    for item in [*BASE, *settings]:
        args += ["--set", item]
    if as_json:
        args.append("--json")
    # wide enough that no table row wraps
    result = runner.invoke(app, args, env={"COLUMNS": "300"})
    assert result.exit_code == 0, result.output
    return result.stdout


def _row(table, name):
    """The table line that holds ``name``."""
    lines = [line for line in table.splitlines() if name in line]
    assert len(lines) == 1, (name, table)
    return lines[0]


def test_pair_forces_along_the_minimum_image_axis(pair):
    config, output, ds = pair
    s = output.summary
    assert s["intervals"] == 20
    force = ds["force"].values  # box frame
    along = np.array([-1.0, -1.0]) / np.sqrt(2.0)  # the minimum image of B seen from A
    np.testing.assert_allclose(s["pair_axis"], along, atol=1e-15)
    np.testing.assert_allclose(ds.attrs["pair_axis"], along, atol=1e-15)
    across = np.array([-along[1], along[0]])
    assert s["force_x"] == pytest.approx(np.mean(force[:, 1] @ along), rel=1e-12)
    assert s["force_y"] == pytest.approx(np.mean(force[:, 1] @ across), rel=1e-12)
    anti = np.mean(0.5 * (force[:, 1] - force[:, 0]) @ along)
    assert s["force_antisymmetric"] == pytest.approx(anti, rel=1e-12)
    for key in ("force_x", "force_y", "force_antisymmetric"):
        assert s[f"{key}_err"] > 0


@pytest.mark.parametrize("name", ["pair", "one", "three"])
def test_intruder_forces_in_the_box_frame(name, request):
    config, output, ds = request.getfixturevalue(name)
    entries = output.summary["intruder_forces"]
    assert [e["index"] for e in entries] == list(range(len(config.intruders)))
    for entry, spec in zip(entries, config.intruders, strict=True):
        assert set(entry) == {
            "index", "shape", "x", "y", "fx", "fx_err", "fy", "fy_err",
            "torque", "torque_err", "torque_intervals",
        }  # fmt: skip
        assert (entry["shape"], entry["x"], entry["y"]) == (spec.shape, spec.x, spec.y)
        series = ds["force"].isel(intruder=entry["index"])
        assert entry["fx"] == pytest.approx(float(series.sel(component="x").mean()), rel=1e-12)
        assert entry["fy"] == pytest.approx(float(series.sel(component="y").mean()), rel=1e-12)
        assert entry["fx_err"] > 0 and entry["fy_err"] > 0
    assert list(ds["intruder_shape"].values) == [spec.shape for spec in config.intruders]
    np.testing.assert_array_equal(ds["intruder_x"].values, [spec.x for spec in config.intruders])


@pytest.mark.parametrize("name", ["one", "three"])
def test_pair_keys_are_null_without_exactly_two_intruders(name, request):
    _, output, ds = request.getfixturevalue(name)
    s = output.summary
    for key in ("force_x", "force_x_err", "force_y", "force_y_err", "force_antisymmetric",
                "force_antisymmetric_err", "pair_axis"):  # fmt: skip
        assert s[key] is None, key
        assert key not in ds.attrs
    convention = ds.attrs["force_convention"]
    assert "box" in convention and "on B along" not in convention


def test_force_convention_follows_the_intruders(pair):
    convention = pair[2].attrs["force_convention"]
    assert "force on B along A->B" in convention and "box" in convention
    assert "force_z" not in convention and "x and y axes" in convention


def test_force_convention_names_the_third_component_in_3d():
    from drivengas.md.observables.forces import force_convention

    pair = force_convention(2, dimensions=3)
    assert "force_y, force_z: across it" in pair and "x, y and z axes" in pair
    assert "force_z" in force_convention(3, dimensions=3)


def test_dataset_frames_times_and_energy_unit(pair):
    config, output, ds = pair
    assert ds["force"].attrs["frame"] == "box" and "box" in ds["force"].attrs["long_name"]
    assert "box" in ds["component"].attrs["long_name"]
    # the dimensions are indexed by their times, under the old names too
    assert "sample" in ds.indexes and "interval" in ds.indexes
    np.testing.assert_array_equal(ds["sample"].values, ds["sample_time"].values)
    np.testing.assert_array_equal(ds["interval"].values, ds["interval_end"].values)
    assert np.all(np.diff(ds["sample"].values) > 0)
    # every interval ends with a step; the last one with the run
    assert set(ds["interval"].values) <= set(ds["sample"].values)
    assert ds["interval"].values[-1] == ds["sample"].values[-1]
    for name in ("sample", "interval", "S_nT", "S_tt"):
        assert "E" in ds[name].attrs["units"]
        assert "system.temperature" in ds[name].attrs["long_name"], name
    assert "system.temperature" in ds.attrs["energy_unit"]
    assert ds.attrs["alpha_wall"] == 0.9 and output.summary["alpha_wall"] == 0.9
    assert output.summary["memory_bytes"] == estimate_memory_bytes(config)
    assert ds.attrs["memory_bytes"] == output.summary["memory_bytes"]


def test_table_of_a_pair(tmp_path):
    table = _cli(tmp_path, ACROSS, LONG, "system.alpha_wall=0.9")
    s = json.loads(_cli(tmp_path, ACROSS, LONG, "system.alpha_wall=0.9", as_json=True, out="j"))
    from drivengas.cli.common import pm_text

    anti = _row(table, "(F_B - F_A)/2")
    assert pm_text(s, "force_antisymmetric") in anti and "+-" in anti
    assert "x-axis of the pair" in _row(table, "force on B along A->B")
    assert "y-axis of the pair" in _row(table, "force on B across A->B")
    assert "0.8 / 0.9" in _row(table, "alpha_wall")
    memory = _row(table, "memory (estimated)")
    assert f"{s['memory_bytes'] / 1e6:.3g}" in memory and "MB" in memory
    assert " 40 " in _row(table, "collisions per particle, measured")
    assert " 50 " in _row(table, "collisions per particle, total (incl. equilibration)")
    assert "system.temperature" in _row(table, "mean-field temperature T_MF")
    assert "system.temperature" in _row(table, "energy balance")
    # 20 intervals and 20 steps: no force or per-step error is flagged; a2 local rests
    # on the 10 structure samples (run.structure_every = 2) and is
    flagged = [line for line in table.splitlines() if "unreliable" in line]
    assert len(flagged) == 1 and "(only 10 samples" in _row(flagged[0], "a2 local")


def test_table_flags_short_runs_and_lists_every_intruder(tmp_path):
    table = _cli(tmp_path, THREE, SHORT)
    note = few_intervals_note(6)
    assert note and 6 < MIN_INTERVALS_FOR_ERRORS
    for label in "ABC":
        row = _row(table, f"force on {label} (")
        assert "box frame" in row and "F_x =" in row and "F_y =" in row
        assert note in row
    assert "along A->B" not in table and "(F_B - F_A)/2" not in table
    # the per-step series have 6 samples here: their errors say so too
    for name in ("steady temperature", "Z = p", "collision temperature"):
        assert "(only 6 samples" in _row(table, name), name


def test_json_of_one_intruder_is_strict(tmp_path):
    def refuse(constant):
        raise ValueError(f"{constant} in the JSON")

    s = json.loads(_cli(tmp_path, ONE, "run.collisions_per_particle=2", as_json=True),
                   parse_constant=refuse)  # fmt: skip
    assert s["intervals"] == 1 and s["force_x"] is None
    (entry,) = s["intruder_forces"]
    assert isinstance(entry["fx"], float) and entry["fx_err"] is None  # one interval: no error


def _texts(ax):
    return " ".join(t.get_text() for t in ax.texts)


def test_figure_of_a_short_run_has_no_fit_and_says_so(three):
    _, _, ds = three
    assert ds.sizes["interval"] < MIN_INTERVALS_FOR_FIT
    fig = plot.figure_simulation(ds)
    ax_t, ax_series, ax_hist = fig.axes[:3]
    assert "too short for statistics" in _texts(ax_hist)
    assert "too short for statistics" in _texts(ax_series)
    assert not any("Gaussian" in str(line.get_label()) for line in ax_hist.lines)
    assert "box frame" in ax_series.get_ylabel()


def test_figure_of_a_pair(pair):
    config, output, ds = pair
    fig = plot.figure_simulation(ds)
    title = fig.get_suptitle()
    for text in ("$N$ = 300", f"{output.summary['phi_gas']:.4f}", r"$\alpha_{\rm wall}$ = 0.9",
                 r"$\Delta t$ = 0.2", "10 + 40 collisions", "seed 0"):  # fmt: skip
        assert text in title, text
    ax_t, ax_series, ax_hist, ax_sk, ax_n, ax_T = fig.axes[:6]
    assert "T_{\\rm MF}" in ax_t.get_xlabel() and "A$\\to$B" in ax_series.get_ylabel()
    # the series drawn is F_B along A -> B, as force_x
    along = np.array(output.summary["pair_axis"])
    np.testing.assert_allclose(ax_series.lines[0].get_ydata(), ds["force"].values[:, 1] @ along)
    assert any("Gaussian" in str(line.get_label()) for line in ax_hist.lines)
    labels = [t.get_text() for t in ax_sk.get_legend().get_texts()]
    assert any("S_nT" in label for label in labels)
    # the same intruder shapes (3 x 3 periodic images each) on both maps
    patches = [[(p.center, p.width, p.height, p.get_facecolor()) for p in ax.patches]
               for ax in (ax_n, ax_T)]  # fmt: skip
    assert len(patches[0]) == 9 * len(config.intruders) and patches[0] == patches[1]


def test_structure_panel_in_t_mf_units(tmp_path_factory):
    """A run whose T_MF is not 1 E: the measured S is drawn in T_MF units, as the theory."""
    config, output, ds = _run(tmp_path_factory, ONE, SHORT, "bath.noise=2.0")
    t_mf = output.summary["t_mf"]
    assert abs(t_mf - 1.0) > 0.1
    ax = plot.plot_structure_comparison(ds, components=("nn", "nT", "TT"))
    drawn = [c.lines[0].get_ydata() for c in ax.containers]
    np.testing.assert_allclose(drawn[0], np.abs(ds["S_nn"].values))
    np.testing.assert_allclose(drawn[1], np.abs(ds["S_nT"].values) / t_mf)
    np.testing.assert_allclose(drawn[2], np.abs(ds["S_TT"].values) / t_mf**2)


def test_sonine_component_has_the_moments_of_a2():
    """G (1 + a2 S2) keeps its norm and variance and has the kurtosis 3 (1 + a2)."""
    u = np.linspace(-12.0, 12.0, 24001)
    gauss = np.exp(-0.5 * u**2) / np.sqrt(2.0 * np.pi)
    du = u[1] - u[0]
    s2 = plot.sonine_component(u)
    for power, moment in ((0, 0.0), (2, 0.0), (4, 3.0)):
        assert np.sum(u**power * gauss * s2) * du == pytest.approx(moment, abs=1e-9)


def test_figure_without_intruders_or_structure_is_one_row_with_the_velocities(tmp_path_factory):
    from drivengas.md.runner import run_steps

    config, output, ds = _run(tmp_path_factory, "intruders=[]", LONG, "run.structure_every=0")
    # every component of every disk at every measured step, but the few beyond 5 sqrt(T/m)
    components = config.n_particles * 2 * run_steps(config)[3]
    assert 0.9999 * components <= ds["velocity_counts"].sum() <= components
    fig = plot.figure_simulation(ds)
    assert len(fig.axes) == 3 and fig.get_size_inches()[1] < 5.0
    ax_t, ax_pdf, ax_dev = fig.axes
    assert ax_pdf.get_yscale() == "log"
    labels = [t.get_text() for t in ax_dev.get_legend().get_texts()]
    assert any(f"{output.summary['a2']:.4f}" in label for label in labels)
    assert any("van Noije" in label for label in labels)
    # the deviation plotted is the histogram's, bin by bin
    counts = ds["velocity_counts"].values
    u = ds["velocity"].values[counts >= 400]
    gauss = np.exp(-0.5 * u**2) / np.sqrt(2.0 * np.pi)
    pdf = ds["velocity_pdf"].values[counts >= 400]
    points = ax_dev.containers[0].lines[0]
    np.testing.assert_allclose(points.get_ydata(), pdf / gauss - 1.0)


@pytest.mark.parametrize(
    ("low", "high", "ticks"),
    [(0.209, 0.982, [0.3, 0.5]), (1.0, 12.0, [1, 2, 3, 5, 10]), (20.5, 89.9, [30, 50])],
)
def test_log_axes_under_a_decade_get_plain_labels(low, high, ticks):
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    ax.set_xscale("log")
    ax.set_xlim(low, high)
    plot.plain_log_ticks(ax.xaxis, np.array([low, high]))
    np.testing.assert_allclose(ax.get_xticks(), ticks)
    labels = [ax.xaxis.get_major_formatter()(t) for t in ticks]
    assert labels == [f"{t:g}" for t in ticks]


def test_table_of_one_sphere_lists_its_three_components(tmp_path):
    from drivengas.cli.common import pm_text

    sphere = ["system.dimensions=3", 'intruders=[{shape="sphere", x=20, y=20, z=20, radius=3}]']
    table = _cli(tmp_path, *sphere, SHORT)
    s = json.loads(_cli(tmp_path, *sphere, SHORT, as_json=True, out="j"))
    (entry,) = s["intruder_forces"]
    row = _row(table, "force on A (sphere at (20, 20, 20)), box frame")
    for component in ("fx", "fy", "fz"):
        assert f"F_{component[1]} = {pm_text(entry, component)}" in row, component
    # F_z is the z column of the stored series, the same run's (same seed, same bits)
    ds = io.read_dataset(tmp_path / "o" / "result.nc")
    assert ds["force"].shape[1:] == (1, 3)
    assert entry["fz"] == pytest.approx(float(ds["force"].values[:, 0, 2].mean()), rel=1e-12)
