"""Frames written by the run loop (run.snapshot_every): once each, across resumes and extensions."""

import gsd.hoomd
import numpy as np
import pytest

from drivengas.config import load_config
from drivengas.md.runner import CHECKPOINT_NAME, Unfinished, run_simulation
from drivengas.trajectory import TRAJECTORY_NAME

BASE = [
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
    "run.snapshot_every=10",
]
SHORT = [*BASE, "run.collisions_per_particle=60"]  # 6 frames after equilibration
LONG = [*BASE, "run.collisions_per_particle=100"]  # 10 frames


def _frames(directory):
    with gsd.hoomd.open(directory / TRAJECTORY_NAME) as trajectory:
        return [
            (
                int(frame.configuration.step),
                frame.particles.position.copy(),
                frame.particles.velocity.copy(),
            )
            for frame in trajectory
        ]


def _assert_same_frames(one, other):
    assert [step for step, _, _ in one] == [step for step, _, _ in other]
    for (_, r1, v1), (_, r2, v2) in zip(one, other, strict=True):
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(v1, v2)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    directory = tmp_path_factory.mktemp("straight")
    run_simulation(load_config(None, LONG), directory)
    return _frames(directory)


def test_a_run_writes_one_frame_per_snapshot_period(straight):
    assert len(straight) == 10
    steps = [step for step, _, _ in straight]
    assert steps == sorted(set(steps))  # each frame once, in order


def test_an_extended_run_appends_its_frames(tmp_path, straight):
    run_simulation(load_config(None, SHORT), tmp_path)
    assert len(_frames(tmp_path)) == 6
    run_simulation(load_config(None, LONG), tmp_path, resume=True)
    _assert_same_frames(_frames(tmp_path), straight)


def test_an_interrupted_run_has_each_frame_once(tmp_path, straight):
    config = load_config(None, LONG)
    assert isinstance(run_simulation(config, tmp_path, until_step=17), Unfinished)
    checkpoint = tmp_path / CHECKPOINT_NAME
    saved = checkpoint.read_bytes()
    # run on and write frames past that checkpoint, then "kill" the run: the
    # checkpoint on disk is the one of step 17 and the file holds later frames
    assert isinstance(run_simulation(config, tmp_path, resume=True, until_step=33), Unfinished)
    assert len(_frames(tmp_path)) > 1
    checkpoint.write_bytes(saved)
    run_simulation(config, tmp_path, resume=True)
    _assert_same_frames(_frames(tmp_path), straight)


def test_snapshots_need_an_output_directory():
    with pytest.raises(ValueError, match="snapshot_every"):
        run_simulation(load_config(None, LONG))
