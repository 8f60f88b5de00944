"""The life of a run: extending, shortening and resuming it, finished runs, checkpoint times."""

import math
import shutil

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.config import load_config, template_toml
from drivengas.md import runner as md_runner
from drivengas.md.checkpoint import read_checkpoint, write_checkpoint
from drivengas.md.runner import Unfinished, run_simulation

BASE = [
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
]
SHORT = [*BASE, "run.collisions_per_particle=60"]  # 10 + 30 steps, 6 intervals
LONG = [*BASE, "run.collisions_per_particle=100"]  # 10 + 50 steps, 10 intervals
EQUILIBRATION_STEPS = 10
runner = CliRunner()


def _timing(key):
    """Keys that time the invocation (wall clock, CPU, compilation), not the physics."""
    return key.endswith("_seconds") or key.endswith("per_second")


def _same(a, b):
    """Equal values, NaN equal to NaN, recursively through lists and dicts."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b


def assert_same_run(a, b):
    """Bit for bit the same results: data, coordinates, attributes and summary, timing aside."""
    xr.testing.assert_identical(a.dataset.drop_attrs(), b.dataset.drop_attrs())
    pairs = zip(a.dataset.variables.values(), b.dataset.variables.values(), strict=True)
    for one, other in ((a.dataset, b.dataset), *pairs):
        keep = [k for k in one.attrs if not _timing(k)]
        assert keep == [k for k in other.attrs if not _timing(k)]
        for key in keep:
            assert _same(one.attrs[key], other.attrs[key]), key
    keys = [k for k in a.summary if not _timing(k)]
    assert keys == [k for k in b.summary if not _timing(k)]
    for key in keys:
        assert _same(a.summary[key], b.summary[key]), key


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    """The run made 100 collisions per particle long from the start."""
    out = tmp_path_factory.mktemp("long")
    return out, run_simulation(load_config(assignments=LONG), out)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("short")
    return out, run_simulation(load_config(assignments=SHORT), out)


def test_extending_a_finished_run_gives_the_bits_of_a_long_run(long_run, short_run, tmp_path):
    long_dir, long = long_run
    shutil.copytree(short_run[0], tmp_path, dirs_exist_ok=True)
    assert short_run[1].summary["intervals"] == 6
    extended = run_simulation(load_config(assignments=LONG), tmp_path, resume=True)
    assert extended.summary["intervals"] == 10 and not extended.unchanged
    assert_same_run(extended, long)
    # the files too, apart from when they were made
    on_disk = io.read_dataset(tmp_path / "result.nc")
    reference = io.read_dataset(long_dir / "result.nc")
    xr.testing.assert_identical(on_disk.drop_attrs(), reference.drop_attrs())
    assert on_disk.attrs["config_toml"] == reference.attrs["config_toml"]


def test_an_extension_stopped_before_its_results_is_finished_by_the_next_resume(
    long_run, short_run, tmp_path
):
    """The checkpoint at the new end, the shorter run's results: the results are written."""
    long_dir, long = long_run
    shutil.copytree(long_dir, tmp_path, dirs_exist_ok=True)
    shutil.copy(short_run[0] / "result.nc", tmp_path / "result.nc")  # stopped in between
    resumed = run_simulation(load_config(assignments=LONG), tmp_path, resume=True)
    assert not resumed.unchanged and resumed.summary["intervals"] == 10
    assert_same_run(resumed, long)
    assert md_runner.result_length(tmp_path / "result.nc") == 100.0


def test_extending_an_interrupted_run(long_run, tmp_path):
    stopped = run_simulation(load_config(assignments=SHORT), tmp_path, until_step=15)
    assert isinstance(stopped, Unfinished) and stopped.total_steps == 40
    extended = run_simulation(load_config(assignments=LONG), tmp_path, resume=True)
    assert_same_run(extended, long_run[1])


def test_shortening_is_allowed_while_the_checkpoint_is_ahead(short_run, tmp_path):
    run_simulation(load_config(assignments=LONG), tmp_path, until_step=25)
    shortened = run_simulation(load_config(assignments=SHORT), tmp_path, resume=True)
    assert_same_run(shortened, short_run[1])


def test_shortening_past_the_checkpoint_is_refused(long_run, tmp_path):
    shutil.copytree(long_run[0], tmp_path, dirs_exist_ok=True)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(ValueError, match="cannot be shortened past its checkpoint") as err:
        run_simulation(load_config(assignments=SHORT), tmp_path, resume=True)
    assert "step 60" in str(err.value) and "ends the run at step 40" in str(err.value)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_other_changes_are_refused_naming_the_keys(tmp_path):
    run_simulation(load_config(assignments=SHORT), tmp_path, until_step=5)
    changed = load_config(assignments=[*LONG, "run.seed=3", "system.alpha=0.9"])
    with pytest.raises(ValueError, match="different configuration") as err:
        run_simulation(changed, tmp_path, resume=True)
    text = str(err.value)
    assert "run.seed (0 in the checkpoint, 3 now)" in text
    assert "system.alpha (0.8 in the checkpoint, 0.9 now)" in text
    assert "system.alpha_wall" in text  # it follows system.alpha
    assert "run.collisions_per_particle (" not in text
    assert "run.equilibration" not in text and "intruders;" not in text
    moved = load_config(
        assignments=[*SHORT, 'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0}]']
    )
    with pytest.raises(ValueError, match="intruders differs"):
        run_simulation(moved, tmp_path, resume=True)


def test_a_new_checkpoint_interval_resumes(short_run, tmp_path):
    run_simulation(load_config(assignments=SHORT), tmp_path, until_step=12)
    config = load_config(assignments=[*SHORT, "run.checkpoint_minutes=0.5"])
    resumed = run_simulation(config, tmp_path, resume=True)
    xr.testing.assert_identical(resumed.dataset.drop_attrs(), short_run[1].dataset.drop_attrs())


def test_a_checkpoint_whose_toml_is_written_differently_resumes(short_run, tmp_path):
    """The config is compared by value: an older drivengas may write the same TOML otherwise."""
    config = load_config(assignments=SHORT)
    run_simulation(config, tmp_path, until_step=12)
    path = tmp_path / "checkpoint.npz"
    payload = read_checkpoint(path)
    payload.config_toml = template_toml(config)  # comments, tables, alpha_wall left out
    assert payload.config_toml != config.to_toml()
    write_checkpoint(path, payload)
    resumed = run_simulation(config, tmp_path, resume=True)
    assert_same_run(resumed, short_run[1])


def test_a_finished_run_with_nothing_to_add_writes_nothing(short_run, tmp_path):
    shutil.copytree(short_run[0], tmp_path, dirs_exist_ok=True)
    stats = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in tmp_path.iterdir()}
    # 65 collisions per particle: still 6 whole intervals of 10
    for assignments in (SHORT, [*BASE, "run.collisions_per_particle=65"]):
        again = run_simulation(load_config(assignments=assignments), tmp_path, resume=True)
        assert again.unchanged
        xr.testing.assert_identical(again.dataset, short_run[1].dataset)
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in tmp_path.iterdir()} == stats


def test_compile_seconds_is_this_invocations(tmp_path, monkeypatch):
    from drivengas.md.simulation import Simulation

    monkeypatch.setattr(Simulation, "compile", lambda self: 5.0)
    config = load_config(assignments=SHORT)
    run_simulation(config, tmp_path, until_step=10)
    run_simulation(config, tmp_path, resume=True, until_step=20)
    finished = run_simulation(config, tmp_path, resume=True)
    assert finished.summary["compile_seconds"] == 5.0  # not 15: the last invocation's


def _cli_args(out, assignments):
    args = ["simulate", "--out", str(out)]
    for item in assignments:
        args += ["--set", item]
    return args


def test_cli_resume_and_overwrite_together_is_an_error(tmp_path):
    out = tmp_path / "o"
    result = runner.invoke(app, [*_cli_args(out, SHORT), "--resume", "--overwrite"])
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert line.startswith("Error: ") and "\n" not in line
    assert "--resume" in line and "--overwrite" in line and "Traceback" not in result.output
    assert not out.exists()


def test_cli_finished_run_extends_or_says_nothing_to_add(tmp_path):
    out = tmp_path / "o"
    first = runner.invoke(app, [*_cli_args(out, SHORT), "--json"])
    assert first.exit_code == 0, first.output
    files = ("result.nc", "result.png", "checkpoint.npz")
    stats = {name: ((out / name).stat().st_mtime_ns, (out / name).read_bytes()) for name in files}
    again = runner.invoke(app, [*_cli_args(out, SHORT), "--resume", "--json"])
    assert again.exit_code == 0, again.output
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Nothing to add") and "6 intervals" in lines[0]
    assert again.stdout == ""
    assert {n: ((out / n).stat().st_mtime_ns, (out / n).read_bytes()) for n in files} == stats
    # a different configuration is refused before anything starts, naming the key
    other = runner.invoke(app, [*_cli_args(out, [*SHORT, "run.seed=4"]), "--resume"])
    assert other.exit_code == 2 and "run.seed (0 in the checkpoint, 4 now)" in other.stderr
    longer = runner.invoke(app, [*_cli_args(out, LONG), "--resume", "--json"])
    assert longer.exit_code == 0, longer.output
    import json

    assert json.loads(longer.stdout)["intervals"] == 10
    assert (out / "result.nc").read_bytes() != stats["result.nc"][1]
    # the start line says where the run goes on from: the end of the short run
    start = longer.stderr.splitlines()[0]
    assert "resuming at step 40 of 60 (67 % done) from checkpoint.npz" in start, start


class _FakeClock:
    """A wall clock at 10 s per step done (the progress callback moves it)."""

    def __init__(self):
        self.now = 0.0
        self.saved = []

    def progress(self, p):
        self.now = 10.0 * p.step

    def __call__(self):
        return self.now


def _expected_saves(total, first, every, equilibration, per_step=10.0):
    """The checkpoint rule, written out: first at `first` s or equilibration's end, then `every`."""
    saves, due, written = [], min(first, every), False
    for step in range(1, total + 1):
        now = per_step * step
        if now >= due or (not written and step == equilibration):
            saves.append(step)
            written = True
            due = now + every
    return [*saves, total]  # and the one at the end


@pytest.mark.parametrize(
    ("kwargs", "first", "every", "first_save"),
    [
        ({}, 30.0, 300.0, 3),  # the defaults: 30 s, then run.checkpoint_minutes = 5
        ({"checkpoint_seconds": 60.0}, 30.0, 60.0, 3),
        ({"checkpoint_seconds": 20.0}, 30.0, 20.0, 2),  # a shorter interval comes first
        # equilibration ends (step 10, 100 s) before the first is due
        ({"first_checkpoint_seconds": 1e9, "checkpoint_seconds": 1e9}, 1e9, 1e9, 10),
        ({"first_checkpoint_seconds": 200.0, "checkpoint_seconds": 150.0}, 200.0, 150.0, 10),
    ],
)
def test_checkpoint_times(tmp_path, monkeypatch, kwargs, first, every, first_save):
    clock = _FakeClock()
    saves = []
    original = md_runner._save_checkpoint

    def record(path, config, sim, acc):
        if path.name == "checkpoint.npz":
            saves.append(acc.step)
        original(path, config, sim, acc)

    monkeypatch.setattr(md_runner, "_clock", clock)
    monkeypatch.setattr(md_runner, "_save_checkpoint", record)
    run_simulation(load_config(assignments=SHORT), tmp_path, progress=clock.progress, **kwargs)
    assert saves[0] == first_save
    assert saves == _expected_saves(40, first, every, EQUILIBRATION_STEPS)


def test_first_checkpoint_default_is_30_seconds():
    import inspect

    assert md_runner.FIRST_CHECKPOINT_SECONDS == 30.0
    default = inspect.signature(run_simulation).parameters["first_checkpoint_seconds"].default
    assert default == md_runner.FIRST_CHECKPOINT_SECONDS


# -- the configuration a run starts from: `drivengas config --toml`


def test_config_toml_leaves_following_keys_commented():
    from drivengas.config import KEYS

    result = runner.invoke(app, ["config", "--toml"])
    assert result.exit_code == 0
    text = result.stdout
    assert "# alpha_wall = <alpha>" in text
    assert "\nalpha_wall" not in text and "\nnoise" not in text
    following = {key.path for key in KEYS if key.follows}
    assert following == {"system.alpha_wall", "bath.noise"}
    for path in following:
        assert f"# {path.split('.')[1]} = <" in text
    import tomllib

    from drivengas.config import config_from_mapping

    assert config_from_mapping(tomllib.loads(text)) == load_config()
    # a user who edits alpha alone moves the intruders' restitution with it
    edited = config_from_mapping(tomllib.loads(text.replace("alpha = 0.8", "alpha = 0.9")))
    assert edited.alpha == 0.9 and edited.alpha_wall == 0.9
    hotter = config_from_mapping(
        tomllib.loads(text.replace("temperature = 1.0", "temperature = 2.0"))
    )
    assert hotter.noise is None and hotter.temperature == 2.0
    # result files and checkpoints keep the complete form
    assert "alpha_wall = 0.8" in load_config().to_toml()


@pytest.mark.parametrize(
    "assignments",
    [
        [],
        ["intruders=[]"],
        ["system.alpha_wall=0.5", "bath.noise=1.0"],
        ["system.alpha=0.9", "system.alpha_wall=0.9"],
        ["system.box=[150.0, 120.0]", 'intruders=[{shape="ellipse", x=50, y=60, a=10, b=5}]'],
    ],
)
def test_template_reads_back_to_the_same_config(assignments):
    import tomllib

    from drivengas.config import config_from_mapping

    config = load_config(assignments=assignments)
    text = template_toml(config)
    assert config_from_mapping(tomllib.loads(text)) == config
    if "system.alpha_wall=0.5" in assignments:  # set apart from alpha: written, not a comment
        assert "\nalpha_wall = 0.5" in text and "\nnoise = 1.0" in text


def test_describe_keys_says_what_a_default_follows():
    from drivengas.config import describe_keys

    text = describe_keys()
    assert "system.alpha_wall  [1]  default follows system.alpha" in text
    assert "bath.noise" in text and "default follows system.temperature" in text
