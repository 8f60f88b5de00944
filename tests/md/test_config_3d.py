"""Three-dimensional runs from a configuration: keys, bad input, measured runs, checkpoints."""

import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from drivengas import config as C
from drivengas.cli import app
from drivengas.md.checkpoint import CHECKPOINT_NAME, read_checkpoint
from drivengas.md.runner import Unfinished, run_simulation

runner = CliRunner()

SMALL_3D = [
    "system.dimensions=3",
    "system.n_particles=300",
    "system.box=16.0",
    'intruders=[{shape="sphere", x=4.0, y=8.0, z=8.0, radius=2.0},'
    ' {shape="sphere", x=11.0, y=8.0, z=8.0, radius=2.0}]',
    "run.equilibration=10",
    "run.collisions_per_particle=40",
    "run.interval=10",
    "run.sample_every=2",
]
SMALL_2D = [
    "system.n_particles=300",
    "system.box=40.0",
    "intruders=[]",
    "run.equilibration=10",
    "run.collisions_per_particle=40",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=0",
]


def test_a_3d_configuration_and_its_defaults():
    cfg = C.load_config(assignments=["system.dimensions=3"])
    assert cfg.dimensions == 3 and cfg.box == (C.BOX_3D,) * 3 and cfg.intruders == ()
    assert cfg.structure_every == 0 and cfg.snapshot_every == 0
    assert cfg.phi == pytest.approx(3000 * 4 / 3 * math.pi / C.BOX_3D**3)
    box, shapes = cfg.geometry()
    assert box.dimensions == 3 and shapes == ()
    # a 2D configuration's TOML has no dimensions key (its sweep hashes stay)
    assert "dimensions" not in C.load_config().to_toml()
    assert "dimensions = 3" in cfg.to_toml()


def test_a_3d_configuration_round_trips_through_toml(tmp_path):
    by_phi = C.load_config(
        assignments=[*SMALL_3D, "system.box=[16.0, 17.0, 18.0]", "system.phi=0.2"]
    )
    assert by_phi.n_particles == round(0.2 * 16 * 17 * 18 / (4 / 3 * math.pi))
    cfg = C.load_config(assignments=[*SMALL_3D, "system.box=[16.0, 17.0, 18.0]"])
    assert cfg.box == (16.0, 17.0, 18.0)
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert C.load_config(path) == cfg
    assert C.config_from_mapping(tomllib.loads(C.template_toml(cfg))) == cfg
    sphere = cfg.geometry()[1][1]
    assert (sphere.x, sphere.y, sphere.z, sphere.radius) == (11.0, 8.0, 8.0, 2.0)


@pytest.mark.parametrize(
    ("assignments", "words"),
    [
        (
            ['intruders=[{shape="disk", x=5, y=5, radius=2}]'],
            ["intruders[0].shape", "disk", "sphere"],
        ),
        (['intruders=[{shape="ellipse", x=5, y=5, a=3, b=2}]'], ["intruders[0].shape", "ellipse"]),
        (["system.box=[30, 40]"], ["system.box", "[Lx, Ly, Lz]", "system.dimensions = 3"]),
        (["system.phi=0.495"], ["system.phi = 0.495", "0.49", "freeze", "Hoover"]),
        (["system.n_particles=20000"], ["system.n_particles = 20000", "0.49", "at most"]),
        (['intruders=[{shape="sphere", x=5, y=5, z=45, radius=2}]'], ["intruders[0].z = 45"]),
        (['intruders=[{shape="sphere", x=5, y=5, radius=2}]'], ["intruders[0].z is missing"]),
    ],
)
def test_bad_3d_values(assignments, words):
    with pytest.raises(C.ConfigError) as info:
        C.load_config(assignments=["system.dimensions=3", *assignments])
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(
    ("assignments", "words"),
    [
        (['intruders=[{shape="sphere", x=5, y=5, z=5, radius=2}]'], ["sphere", "disk, ellipse"]),
        (
            ['intruders=[{shape="disk", x=5, y=5, z=5, radius=2}]'],
            ["intruders[0].z", "dimensions = 3"],
        ),
        (["system.box=[30, 40, 50]"], ["system.box", "[Lx, Ly]", "system.dimensions = 3"]),
        (["system.dimensions=4"], ["system.dimensions = 4", "[2, 3]"]),
        (["system.dimensions=1"], ["system.dimensions = 1", "[2, 3]"]),
        (["system.dimensions=2.5"], ["system.dimensions", "integer"]),
    ],
)
def test_bad_2d_values_and_dimensions(assignments, words):
    with pytest.raises(C.ConfigError) as info:
        C.load_config(assignments=assignments)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(
    "setting",
    [
        "system.dimensions=5",
        "system.box=[20, 20]",
        'intruders=[{shape="disk", x=5, y=5, radius=2}]',
    ],
)
def test_the_cli_refuses_bad_3d_input_and_writes_nothing(tmp_path, setting):
    out = tmp_path / "o"
    args = ["simulate", "--out", str(out), "--set", "system.dimensions=3", "--set", setting]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert result.stderr.startswith("Error: ") and len(result.stderr.strip().splitlines()) == 1
    assert setting.split("=")[0] in result.stderr and "Traceback" not in result.output
    assert not out.exists()


def _config(items):
    return C.load_config(assignments=items)


def test_a_3d_run_measures_the_homogeneous_observables_and_the_forces():
    cfg = _config(SMALL_3D)
    out = run_simulation(cfg)
    s = out.summary
    assert s["dimensions"] == 3 and s["n_particles"] == 300
    assert math.isnan(s["box_area"]) and s["box_volume"] == 16.0**3
    assert s["free_volume"] == pytest.approx(16.0**3 - 2 * 4 / 3 * math.pi * 8)
    assert s["phi_gas"] == pytest.approx(300 * 4 / 3 * math.pi / s["free_volume"])
    assert abs(s["energy_balance"]) < 1e-9
    assert 0.8 < s["temperature"] < 1.3 and abs(s["a2"]) < 0.1
    assert s["z"] == pytest.approx(s["z_enskog"], rel=0.1) and s["intervals"] == 4
    ds = out.dataset
    assert list(ds["component"].values) == ["x", "y", "z"]
    assert ds["force"].shape == (4, 2, 3) and "intruder_z" in ds.coords
    assert ds["torque"].shape == (4, 2, 3)
    assert np.nanmax(np.abs(ds["torque"].values)) < 1e-9  # smooth spheres: no moment
    assert s["force_z"] is not None and s["intruder_forces"][1]["fz"] is not None
    assert s["intruder_forces"][0]["torque"] is None
    # run.structure_every = 0, the 3D default: no S(k), profiles, g(r), and no maps, which
    # are two-dimensional only
    for name in ("S_nn", "density_map", "density_profile", "pair_correlation"):
        assert not any(name in str(v) for v in ds.data_vars), name


def test_a_3d_run_resumed_from_its_checkpoint_gives_the_same_bits(tmp_path):
    cfg = _config(SMALL_3D)
    whole = run_simulation(cfg, tmp_path / "whole")
    part = run_simulation(cfg, tmp_path / "cut", until_step=9)
    assert isinstance(part, Unfinished)
    saved = read_checkpoint(tmp_path / "cut" / CHECKPOINT_NAME)
    assert saved.dimensions == 3 and saved.engine["pf"].shape[1] == 10
    resumed = run_simulation(cfg, tmp_path / "cut", resume=True)
    for key in ("temperature", "z", "a2", "force_x", "force_z", "collisions", "energy_balance"):
        assert resumed.summary[key] == whole.summary[key], key
    np.testing.assert_array_equal(resumed.dataset["force"].values, whole.dataset["force"].values)


@pytest.mark.parametrize(("first", "then"), [(SMALL_2D, SMALL_3D), (SMALL_3D, SMALL_2D)])
def test_a_checkpoint_is_not_resumed_in_the_other_dimension(tmp_path, first, then):
    out = tmp_path / "o"
    run_simulation(_config(first), out, until_step=3)
    before = (out / CHECKPOINT_NAME).read_bytes()
    with pytest.raises(ValueError, match="system.dimensions") as info:
        run_simulation(_config(then), out, resume=True)
    assert "keeps its dimension" in str(info.value)
    args = ["simulate", "--out", str(out), "--resume"]
    for item in then:
        args += ["--set", item]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "system.dimensions" in result.stderr
    assert "Traceback" not in result.output
    assert (out / CHECKPOINT_NAME).read_bytes() == before  # nothing written


@pytest.mark.parametrize(("n", "side"), [(300, 16.0), (25_000, 75.0)])  # 25000: the sort on
def test_the_memory_estimate_of_a_3d_state_is_its_arrays(n, side):
    from drivengas.md import memory
    from drivengas.md.runner import build_simulation

    c = side / 2
    config = _config(
        [
            "system.dimensions=3",
            f"system.n_particles={n}",
            f"system.box={side}",
            f'intruders=[{{shape="sphere", x={c - 4}, y={c}, z={c}, radius=2.0}}]',
        ]
    )
    state = build_simulation(config).state
    actual = sum(a.nbytes for a in vars(state).values() if isinstance(a, np.ndarray))
    part = memory.memory_breakdown(config)
    assert part["particles"] + part["queue"] + part["cells"] == pytest.approx(actual, rel=0.05)
