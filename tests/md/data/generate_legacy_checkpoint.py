"""Writes legacy-checkpoint.pkl: a pickled checkpoint, as drivengas 0.1.0 wrote them.

Run with the last drivengas that wrote pickles (commit 5208bea), not this one::

    git worktree add /tmp/drivengas-pickles 5208bea
    PYTHONPATH=/tmp/drivengas-pickles/src python tests/md/data/generate_legacy_checkpoint.py

It is the run of ``tests/test_simulate.py``'s ``SMALL`` configuration stopped at
step 40 of 60 (20 of them equilibration); ``tests/test_checkpoint.py`` resumes it
and compares with the uninterrupted run, bit for bit.
"""

import shutil
import tempfile
from pathlib import Path

from drivengas.config import load_config
from drivengas.md.runner import run_simulation

SMALL = [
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

if __name__ == "__main__":
    out = Path(tempfile.mkdtemp())
    run_simulation(load_config(assignments=SMALL), out, until_step=40)
    shutil.copy(out / "checkpoint.pkl", Path(__file__).with_name("legacy-checkpoint.pkl"))
