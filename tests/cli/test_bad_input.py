"""Bad input on every command: exit code 2, one line naming the key, the value and the rule.

Each case also checks that nothing was written where the command would
write, and that no traceback reaches the user.
"""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.config import ConfigError, load_config
from drivengas.md.memory import check_memory

runner = CliRunner()
TINY = [  # a run of a few seconds (tests add run.snapshot_every for a trajectory)
    "system.n_particles=100",
    "system.box=30.0",
    "intruders=[]",
    "run.equilibration=0",
    "run.collisions_per_particle=20",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=0",
]


def _refused(result, *words):
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.stderr, result.stderr


def _sets(items):
    return [arg for item in items for arg in ("--set", item)]


# --------------------------------------------------------------------------- config files


def test_a_directory_given_as_the_config_file(tmp_path):
    (tmp_path / "d").mkdir()
    for command in ("simulate", "sweep"):
        result = runner.invoke(app, [command, str(tmp_path / "d"), "--out", str(tmp_path / "o")])
        _refused(result, "is a directory, not a TOML file")
    assert not (tmp_path / "o").exists()


def test_a_binary_file_given_as_the_config_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_bytes(b"\xff\xfe\x00binary")
    result = runner.invoke(app, ["simulate", str(path), "--out", str(tmp_path / "o")])
    _refused(result, str(path), "not UTF-8")
    assert not (tmp_path / "o").exists()


def test_a_sweep_base_that_is_not_toml(tmp_path):
    (tmp_path / "base.toml").write_bytes(b"\x80\x81")
    (tmp_path / "s.toml").write_text('replicas = 1\nbase = "base.toml"\n')
    result = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")])
    _refused(result, "base = 'base.toml'", "not UTF-8")


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("5", ("intruders = 5", "array of tables")),
        ("true", ("intruders = True", "array of tables")),
        ('"abc"', ("intruders = 'abc'", "array of tables")),
        ("{x=1.0}", ("is one table", "[[intruders]]")),
    ],
)
def test_intruders_that_are_not_an_array_of_tables(value, words):
    with pytest.raises(ConfigError) as err:
        load_config(assignments=[f"intruders={value}"])
    for word in words:
        assert word in str(err.value)


def test_a_single_intruder_table_in_a_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[intruders]\nshape = "disk"\nx = 50.0\ny = 100.0\nradius = 10.0\n')
    result = runner.invoke(app, ["simulate", str(path), "--out", str(tmp_path / "o")])
    _refused(result, "is one table", "[[intruders]]")


def test_box_side_is_named_by_its_index():
    with pytest.raises(ConfigError, match=r"system\.box\[0\] = -200"):
        load_config(assignments=["system.box=[-200.0, 200.0]"])


def test_an_unbounded_coordinate_states_its_rule():
    with pytest.raises(ConfigError) as err:
        load_config(assignments=['intruders=[{shape="disk", x=nan, y=100.0, radius=10.0}]'])
    assert "intruders[0].x = nan" in str(err.value) and "a finite number" in str(err.value)
    with pytest.raises(ConfigError, match=r"must be a number \(R\)"):
        load_config(assignments=['intruders=[{shape="disk", x="a", y=100.0, radius=10.0}]'])


def test_memory_refusal_names_what_makes_the_checkpoint_large():
    config = load_config(assignments=["run.sample_every=1e-9"])
    with pytest.raises(ValueError) as err:
        check_memory(config, available=10**9)
    assert "run.sample_every" in str(err.value)


# --------------------------------------------------------------------------- --out


def test_out_below_a_file_is_refused_before_the_run(tmp_path):
    (tmp_path / "a").write_text("x")
    out = tmp_path / "a" / "out"
    result = runner.invoke(app, ["simulate", "--out", str(out), *_sets(TINY)])
    _refused(result, "--out", "is a file, not a directory")
    assert "compiles" not in result.stderr  # refused before the run started
    for command in ("sweep", "reproduce"):
        args = [command] if command == "reproduce" else [command, str(tmp_path / "s.toml")]
        (tmp_path / "s.toml").write_text("replicas = 1\n")
        result = runner.invoke(app, [*args, "--out", str(out)])
        _refused(result, "--out", "is a file, not a directory")


def test_a_lone_trajectory_in_out_is_not_replaced_without_asking(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "trajectory.gsd").write_bytes(b"frames of another run")
    result = runner.invoke(app, ["simulate", "--out", str(out), *_sets(TINY)])
    _refused(result, "trajectory.gsd", "--overwrite")
    assert (out / "trajectory.gsd").read_bytes() == b"frames of another run"


def test_overwrite_leaves_none_of_the_old_runs_files(tmp_path):
    out = tmp_path / "o"
    first = runner.invoke(
        app, ["simulate", "--out", str(out), *_sets([*TINY, "run.snapshot_every=10"])]
    )
    assert first.exit_code == 0, first.output
    assert (out / "trajectory.gsd").exists()
    second = runner.invoke(app, ["simulate", "--out", str(out), "--overwrite", *_sets(TINY)])
    assert second.exit_code == 0, second.output
    # the new run writes no trajectory: the old one, of another run, must not stay
    assert not (out / "trajectory.gsd").exists()
    assert (out / "result.nc").exists() and (out / "result.png").exists()


@pytest.mark.parametrize(
    ("held", "owner"),
    [(("result.nc",), "simulate"), (("plan.json",), "reproduce"), (("sweep.nc",), None)],
)
def test_sweep_out_holding_other_output_is_refused(tmp_path, held, owner):
    out = tmp_path / "o"
    out.mkdir()
    for name in held:
        (out / name).write_bytes(b"not ours")
    (tmp_path / "s.toml").write_text("replicas = 1\n")
    result = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", str(out)])
    _refused(result, "--out", *((f"drivengas {owner}",) if owner else ("no points/",)))
    assert sorted(p.name for p in out.iterdir()) == sorted(held)
    assert all((out / name).read_bytes() == b"not ours" for name in held)


def test_reproduce_out_holding_a_sweep_store_is_refused(tmp_path):
    out = tmp_path / "o"
    (out / "points").mkdir(parents=True)
    result = runner.invoke(app, ["reproduce", "--out", str(out)])
    _refused(result, "--out", "drivengas sweep")


# --------------------------------------------------------------------------- cluster


def test_a_scheduler_address_without_a_port(tmp_path):
    (tmp_path / "s.toml").write_text("replicas = 1\n")
    out = tmp_path / "o"
    result = runner.invoke(
        app, ["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--scheduler", "nohost"]
    )
    _refused(result, "--scheduler = 'nohost'", "tcp://")
    assert not out.exists()


# --------------------------------------------------------------------------- theory


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--shape", "ellipse", "--theta-a", "inf"], ("--theta-a = inf", "finite angle")),
        (["--shape", "ellipse", "--theta-b", "nan"], ("--theta-b = nan", "finite angle")),
        (["--distance", "inf"], ("--distance = inf", "positive, finite length")),
        (["--noise", "inf"], ("--noise = inf", "positive, finite")),
        (["--box", "nan"], ("--box = nan", "positive, finite length")),
        (["--shape", "ellipse", "--a", "inf"], ("--a = inf",)),
        (["--theta-a", "45"], ("--theta-a", "--shape ellipse only")),
        (["--dimensions", "3", "--theta-b", "10"], ("--shape ellipse only",)),
        (
            ["--shape", "ellipse", "--intruder-radius", "5"],
            ("--intruder-radius", "disks and spheres only", "--a and --b"),
        ),
    ],
)
def test_theory_force_refuses_infinite_values_and_stray_angles(args, words):
    _refused(runner.invoke(app, ["theory", "force", *args]), *words)


def test_theory_transition_refuses_an_infinite_distance():
    result = runner.invoke(app, ["theory", "transition", "--distance", "inf"])
    _refused(result, "--distance = inf", "positive, finite length")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["theory", "force", "--phi", "abc"], ("'--phi'", "'abc' is not a number")),
        (["theory", "force", "--dimensions", "2.5"], ("'--dimensions'", "'2.5' is not an integer")),
        (["theory", "transition", "--distance", "x"], ("'--distance'", "'x' is not a number")),
        (["reproduce", "--budget", "ten"], ("'--budget'", "'ten' is not a number")),
        (["render", ".", "--fps", "fast"], ("'--fps'", "'fast' is not a number")),
    ],
)
def test_an_option_that_is_not_a_number_is_named_with_its_text(args, words):
    _refused(runner.invoke(app, args), *words)


# --------------------------------------------------------------------------- config values


@pytest.mark.parametrize(
    ("assignment", "words"),
    [
        ("bath.remove_mean_kick=1", ("bath.remove_mean_kick = 1", "must be true or false")),
        ('bath.remove_mean_kick="yes"', ("bath.remove_mean_kick = 'yes'", "true or false")),
        ("intruders=[5]", ("intruders[0] = 5", "must be a table")),
        ("run.interval=1", ("run.interval = 1", "shorter than run.sample_every = 2")),
    ],
)
def test_a_value_of_the_wrong_kind_is_refused_by_simulate(tmp_path, assignment, words):
    out = tmp_path / "o"
    result = runner.invoke(app, ["simulate", "--out", str(out), *_sets([*TINY, assignment])])
    _refused(result, *words)
    assert not out.exists()


def test_a_section_that_is_not_a_table(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("system = 5\n")
    out = tmp_path / "o"
    result = runner.invoke(app, ["simulate", str(path), "--out", str(out)])
    _refused(result, "system = 5", "must be a table")
    assert not out.exists()


# --------------------------------------------------------------------------- --out, checked


def test_out_several_levels_below_a_file_is_refused(tmp_path):
    from drivengas.cli.common import UsageError, check_out_dir

    (tmp_path / "a").write_text("x")
    with pytest.raises(UsageError, match=r"is a file, not a directory") as err:
        check_out_dir(tmp_path / "a" / "b" / "c" / "out")
    assert repr(str(tmp_path / "a")) in str(err.value)
    check_out_dir(tmp_path / "new" / "deep" / "out")  # nothing there yet: it can be made
    assert not (tmp_path / "new").exists()  # checked, not made


def test_out_that_this_user_cannot_write_is_refused(tmp_path, monkeypatch):
    import os

    from drivengas.cli import common

    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path, mode, **kwargs):  # readable, not writable (root may write anywhere)
        if Path(path) == locked and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(common.os, "access", access)
    result = runner.invoke(app, ["simulate", "--out", str(locked), *_sets(TINY)])
    _refused(result, f"--out = {str(locked)!r} is a directory this user cannot write to")
    below = locked / "run"
    result = runner.invoke(app, ["simulate", "--out", str(below), *_sets(TINY)])
    _refused(result, "cannot be made: this user cannot write to", repr(str(locked)))
    assert list(locked.iterdir()) == []
