"""Checkpoints: the format's round trip, resume across formats, refusals that execute nothing."""

import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.config import load_config
from drivengas.md import checkpoint as ckpt
from drivengas.md.checkpoint import CheckpointError, read_checkpoint, write_checkpoint
from drivengas.md.runner import run_simulation

SMALL = [  # the configuration of tests/md/data/legacy-checkpoint.pkl (and of test_simulate.py)
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.collisions_per_particle=100",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
    "run.structure_k_max=1.0",
]
LEGACY = Path(__file__).parent / "data" / "legacy-checkpoint.pkl"  # step 40 of SMALL's 60
runner = CliRunner()


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("uninterrupted")
    return run_simulation(load_config(assignments=SMALL), out)


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A run of SMALL stopped at step 40: its directory holds checkpoint.npz only."""
    out = tmp_path_factory.mktemp("stopped")
    run_simulation(load_config(assignments=SMALL), out, until_step=40)
    return out


def _copy(src, dst):
    shutil.copytree(src, dst, dirs_exist_ok=True)
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in dst.iterdir()}


def _cli(out, *extra):
    args = ["simulate", "--out", str(out), "--resume", *extra]
    for item in SMALL:
        args += ["--set", item]
    return runner.invoke(app, args)


def _assert_clean_refusal(result, out, before, *words):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), result.stderr
    assert "Traceback" not in result.output
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()} == before


# -- the format


def test_round_trip_keeps_every_bit_and_type(tmp_path):
    rng = np.random.default_rng(7)
    generator = np.random.Generator(np.random.PCG64(2**100 + 5))
    generator.standard_normal(3)  # a state with all 128 bits in use
    engine = {
        "pf": rng.standard_normal((5, 8)),
        "pint": rng.integers(-9, 9, (5, 12)).astype(np.int32),
        "empty": np.zeros((0, 7)),
        "rng_state": generator.bit_generator.state,
    }
    observables = {
        "a": {"series": rng.standard_normal(4), "count": 3, "sum": 0.1 + 0.2, "flag": True},
        "b": {"modes": rng.standard_normal(3) + 1j * rng.standard_normal(3), "label": "x"},
        "c": {},  # an observable with nothing to save is still listed
    }
    run = {"step": 4, "collisions": 10**12 + 1, "cpu_seconds": 1.5, "wall_seconds": 2.5,
           "compile_seconds": 0.25}  # fmt: skip
    saved = ckpt.Checkpoint("x = 1\n", engine, run, observables)
    path = write_checkpoint(tmp_path / "c.npz", saved)
    back = read_checkpoint(path)
    assert back.config_toml == "x = 1\n" and back.format_version == ckpt.FORMAT_VERSION
    assert back.engine["rng_state"] == engine["rng_state"]  # 128-bit integers exact
    for name in ("pf", "pint", "empty"):
        assert back.engine[name].dtype == engine[name].dtype
        np.testing.assert_array_equal(back.engine[name], engine[name])
    assert back.run == run and type(back.run["step"]) is int
    assert back.observables.keys() == observables.keys() and back.observables["c"] == {}
    a = back.observables["a"]
    assert a["sum"] == 0.1 + 0.2 and type(a["sum"]) is float
    assert a["count"] == 3 and type(a["count"]) is int and a["flag"] is True
    np.testing.assert_array_equal(a["series"], observables["a"]["series"])
    np.testing.assert_array_equal(back.observables["b"]["modes"], observables["b"]["modes"])
    assert back.observables["b"]["label"] == "x"
    # the archive is a plain .npz: numpy reads it without pickles
    with np.load(path, allow_pickle=False) as archive:
        meta = json.loads(str(archive["meta"]))
    assert meta["format"] == "drivengas-checkpoint" and meta["format_version"] == 1
    assert "drivengas_version" in meta and meta["config_toml"] == "x = 1\n"


def test_a_checkpoint_holds_the_engine_every_observable_and_the_config(stopped):
    saved = read_checkpoint(stopped / "checkpoint.npz")
    assert saved.config_toml == load_config(assignments=SMALL).to_toml()
    assert saved.run["step"] == 40
    from drivengas.md.observables import BUILTIN

    assert set(saved.observables) == {cls.name for cls in BUILTIN}
    assert {"temperature", "forces", "structure", "collisions"} <= set(saved.observables)
    assert saved.observables["temperature"]["sample_temperature"].shape == (40,)
    assert saved.observables["collisions"]["step_virial"].shape == (30,)  # 40 - 10 equilibration
    assert saved.engine["pf"].shape[0] == 300 and "rng_state" in saved.engine
    assert not (stopped / "checkpoint.pkl").exists()


def test_resume_across_the_format_is_bit_for_bit(uninterrupted, stopped, tmp_path):
    from_npz = tmp_path / "npz"
    _copy(stopped, from_npz)
    resumed = run_simulation(load_config(assignments=SMALL), from_npz, resume=True)
    xr.testing.assert_identical(uninterrupted.dataset.drop_attrs(), resumed.dataset.drop_attrs())
    # the pickle an older drivengas wrote at the same step: converted on load
    from_pickle = tmp_path / "pickle"
    from_pickle.mkdir()
    shutil.copy(LEGACY, from_pickle / "checkpoint.pkl")
    config = load_config(assignments=SMALL)
    converted = run_simulation(config, from_pickle, resume=True, trust_legacy_checkpoint=True)
    # the observables the pickle's drivengas did not have cover the resumed part only
    later = {"surface_distance", "axis_position", "r", "surface_angle"}
    expected, got = (
        ds.drop_vars([v for v in ds.variables if later & set(ds[v].dims)] + ["torque"]).drop_attrs()
        for ds in (uninterrupted.dataset, converted.dataset)
    )
    xr.testing.assert_identical(expected, got)
    # the torque of the intervals the pickle's run closed is NaN, the later ones the same
    torque, full = converted.dataset["torque"].values, uninterrupted.dataset["torque"].values
    measured = np.isfinite(torque)
    assert 0 < measured.sum() < torque.size
    np.testing.assert_array_equal(torque[measured], full[measured])
    assert converted.dataset["pair_correlation"].attrs["units"] == "1"
    assert sorted(p.name for p in from_pickle.iterdir()) == ["checkpoint.npz", "result.nc"]
    for key in ("temperature", "z", "force_antisymmetric", "a2_local", "collision_temperature"):
        assert converted.summary[key] == uninterrupted.summary[key], key


def test_a_legacy_pickle_is_converted_on_load(tmp_path):
    shutil.copy(LEGACY, tmp_path / "checkpoint.pkl")
    config = load_config(assignments=SMALL)
    run_simulation(config, tmp_path, resume=True, until_step=41, trust_legacy_checkpoint=True)
    assert not (tmp_path / "checkpoint.pkl").exists()
    assert read_checkpoint(tmp_path / "checkpoint.npz").run["step"] == 41


def test_a_legacy_pickle_without_the_flag_is_refused(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    shutil.copy(LEGACY, out / "checkpoint.pkl")
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError, match="--trust-legacy-checkpoint"):
        run_simulation(load_config(assignments=SMALL), out, resume=True)
    result = _cli(out)
    _assert_clean_refusal(result, out, before, "checkpoint.pkl", "--trust-legacy-checkpoint")
    converted = _cli(out, "--trust-legacy-checkpoint", "--json")
    assert converted.exit_code == 0, converted.output
    assert json.loads(converted.stdout)["intervals"] == 10
    assert (out / "checkpoint.npz").exists() and not (out / "checkpoint.pkl").exists()


def test_the_trust_flag_needs_resume(tmp_path):
    args = ["simulate", "--out", str(tmp_path / "o"), "--trust-legacy-checkpoint"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "--resume" in result.stderr
    assert not (tmp_path / "o").exists()


# -- files that are not checkpoints: refused, nothing executed, nothing touched


class _Creates:
    """Unpickling this creates the file ``path`` (what a malicious pickle could do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


@pytest.mark.parametrize("name", ["checkpoint.npz", "checkpoint.pkl"])
def test_a_crafted_pickle_is_never_executed(stopped, tmp_path, name):
    out = tmp_path / "o"
    _copy(stopped, out)
    marker = tmp_path / "executed"
    if name == "checkpoint.pkl":
        (out / "checkpoint.npz").unlink()
    (out / name).write_bytes(pickle.dumps({"version": 1, "payload": _Creates(marker)}))
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError):
        run_simulation(load_config(assignments=SMALL), out, resume=True)
    assert not marker.exists()
    result = _cli(out)
    _assert_clean_refusal(result, out, before, name)
    assert not marker.exists()


def test_an_archive_with_a_pickled_member_is_never_executed(stopped, tmp_path):
    out = tmp_path / "o"
    _copy(stopped, out)
    marker = tmp_path / "executed"
    path = out / "checkpoint.npz"
    with np.load(path, allow_pickle=False) as archive:
        members = {name: archive[name] for name in archive.files}
    members["engine/pf"] = np.array([_Creates(marker)], dtype=object)
    with open(path, "wb") as handle:
        np.savez(handle, allow_pickle=True, **members)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError, match="truncated or damaged"):
        read_checkpoint(path)
    _assert_clean_refusal(_cli(out), out, before, "checkpoint.npz")
    assert not marker.exists()


def _rewrite(path, change):
    """Rewrite the archive at ``path`` with ``change(members, meta)`` applied."""
    with np.load(path, allow_pickle=False) as archive:
        members = {name: archive[name] for name in archive.files}
    meta = json.loads(str(members.pop("meta")))
    change(members, meta)
    with open(path, "wb") as handle:
        np.savez(handle, allow_pickle=False, meta=np.array(json.dumps(meta)), **members)


def _newer(members, meta):
    meta["format_version"] = ckpt.FORMAT_VERSION + 1


def _fewer_rows(members, meta):
    # 299 disks, its index consistent: a state of another run
    members["engine/pf"] = members["engine/pf"][:-1]
    meta["members"]["engine/pf"]["shape"][0] -= 1


def _short_histogram(members, meta):
    members["observables/velocity/velocity_counts"] = np.zeros(99)
    meta["members"]["observables/velocity/velocity_counts"]["shape"] = [99]


def _index_mismatch(members, meta):
    members["observables/forces/forces"] = members["observables/forces/forces"][:1]


def _member_missing(members, meta):
    del members["observables/collisions/step_virial"]


def _foreign_format(members, meta):
    meta["format"] = "someone-elses-checkpoint"


def _version_as_text(members, meta):
    meta["format_version"] = "1"


def _no_index(members, meta):
    del meta["members"]


def _unindexed_member(members, meta):
    members["engine/stray"] = np.zeros(3)


def _observables_not_a_list(members, meta):
    meta["observables"] = "forces"


def _malformed_index_entry(members, meta):
    meta["members"]["run/step"] = {"kind": "int"}


def _member_of_no_section(members, meta):
    members["elsewhere/x"] = np.zeros(2)
    meta["members"]["elsewhere/x"] = {"kind": "array", "shape": [2], "dtype": "<f8"}


def _run_counter_missing(members, meta):
    del members["run/step"], meta["members"]["run/step"]


def _dimensions_four(members, meta):
    meta["dimensions"] = 4


def _dimensions_three_of_a_2d_state(members, meta):
    meta["dimensions"] = 3  # the particle rows stay those of disks


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (_newer, ("format version 2", "reads versions up to 1")),
        (_fewer_rows, ("engine array pf", "N = 300")),
        (_short_histogram, ("'velocity'", "velocity_counts", "(100,)")),
        (_index_mismatch, ("observables/forces/forces", "its index says")),
        (_member_missing, ("observables/collisions/step_virial is missing",)),
        (_foreign_format, ("its format is 'someone-elses-checkpoint'", "drivengas-checkpoint")),
        (_version_as_text, ("format_version = '1' is not an integer",)),
        (_no_index, ("lacks the member index",)),
        (_unindexed_member, ("member engine/stray is not in its index",)),
        (_observables_not_a_list, ("list of observables is malformed",)),
        (_malformed_index_entry, ("the index entry of run/step is malformed",)),
        (_member_of_no_section, ("member elsewhere/x belongs to no section",)),
        (_run_counter_missing, ("the run counter step is missing",)),
        (_dimensions_four, ("dimensions = 4 is not 2 or 3",)),
        (_dimensions_three_of_a_2d_state, ("particle rows have", "dimensions = 3")),
    ],
)
def test_a_bad_checkpoint_is_refused_naming_what_is_wrong(stopped, tmp_path, change, words):
    out = tmp_path / "o"
    _copy(stopped, out)
    _rewrite(out / "checkpoint.npz", change)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError) as err:
        run_simulation(load_config(assignments=SMALL), out, resume=True)
    for word in words:
        assert word in str(err.value), (word, str(err.value))
    _assert_clean_refusal(_cli(out), out, before, *words)


@pytest.mark.parametrize("cut", [0.3, 0.7, 0.99])
def test_a_truncated_checkpoint_is_refused(stopped, tmp_path, cut):
    out = tmp_path / "o"
    _copy(stopped, out)
    path = out / "checkpoint.npz"
    data = path.read_bytes()
    path.write_bytes(data[: int(cut * len(data))])
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError, match="truncated or damaged"):
        read_checkpoint(path)
    _assert_clean_refusal(_cli(out), out, before, "checkpoint.npz")


def test_a_damaged_member_is_refused(stopped, tmp_path):
    out = tmp_path / "o"
    _copy(stopped, out)
    path = out / "checkpoint.npz"
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("engine/pf.npy")
    data = bytearray(path.read_bytes())
    data[info.header_offset + 200] ^= 0xFF  # a flipped byte inside pf's data: CRC mismatch
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="truncated or damaged"):
        run_simulation(load_config(assignments=SMALL), out, resume=True)


def test_a_checkpoint_whose_meta_is_not_json_is_refused(stopped, tmp_path):
    out = tmp_path / "o"
    _copy(stopped, out)
    path = out / "checkpoint.npz"
    with np.load(path, allow_pickle=False) as archive:
        members = {name: archive[name] for name in archive.files}
    members["meta"] = np.array("{not json")
    with open(path, "wb") as handle:
        np.savez(handle, allow_pickle=False, **members)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError, match="meta member is missing or not JSON"):
        read_checkpoint(path)
    _assert_clean_refusal(_cli(out), out, before, "meta member is missing or not JSON")


def test_a_checkpoint_that_cannot_be_opened_is_refused(tmp_path):
    (tmp_path / "checkpoint.npz").mkdir()  # a directory where the file should be
    with pytest.raises(CheckpointError, match="cannot be read"):
        read_checkpoint(tmp_path / "checkpoint.npz")


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"\x80\x04garbage", ("cannot be read as a checkpoint of an earlier drivengas",)),
        (pickle.dumps({"version": 2, "accumulators": None}), ("not a pickled drivengas",)),
        (pickle.dumps([1, 2, 3]), ("not a pickled drivengas checkpoint of version 1",)),
    ],
)
def test_a_trusted_legacy_pickle_that_is_not_a_checkpoint_is_refused(tmp_path, data, words):
    out = tmp_path / "o"
    out.mkdir()
    (out / "checkpoint.pkl").write_bytes(data)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    with pytest.raises(CheckpointError) as err:
        ckpt.read_legacy_checkpoint(out / "checkpoint.pkl")
    for word in words:
        assert word in str(err.value)
    result = _cli(out, "--trust-legacy-checkpoint")
    _assert_clean_refusal(result, out, before, "checkpoint.pkl", *words)
