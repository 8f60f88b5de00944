"""The memory estimate of a run against the arrays real runs allocate, and its refusals."""

import tracemalloc

import numpy as np
import pytest
from typer.testing import CliRunner

from drivengas.analysis.maps import FieldMaps
from drivengas.analysis.structure import MODE_BLOCK, StructureFactorAccumulator
from drivengas.cli import app
from drivengas.config import load_config
from drivengas.md import memory
from drivengas.md.runner import build_simulation, run_simulation

runner = CliRunner()


def _config(n, box, *extra):
    """N disks in a square box around two small intruders, a run of a few steps."""
    c = box / 2
    return load_config(
        assignments=[
            f"system.n_particles={n}",
            f"system.box={box}",
            f'intruders=[{{shape="disk", x={c - 6}, y={c}, radius=3.0}},'
            f' {{shape="disk", x={c + 6}, y={c}, radius=3.0}}]',
            "run.equilibration=4",
            "run.collisions_per_particle=8",
            "run.interval=2",
            "run.sample_every=1",
            "run.structure_every=2",
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """Compile the engine and import the netCDF writer, so that a traced run traces the run."""
    run_simulation(_config(300, 40.0), tmp_path_factory.mktemp("warm"))


def _traced_peak(function, *args):
    tracemalloc.start()
    try:
        function(*args)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# 25000 disks switch the spatial sort (and its work space) on
@pytest.mark.parametrize(("n", "box"), [(300, 40.0), (3000, 200.0), (25000, 580.0)])
def test_state_estimate_matches_the_state_arrays(warm, n, box):
    config = _config(n, box)
    state = build_simulation(config).state
    actual = sum(a.nbytes for a in vars(state).values() if isinstance(a, np.ndarray))
    part = memory.memory_breakdown(config)
    estimate = part["particles"] + part["queue"] + part["cells"]
    assert estimate == pytest.approx(actual, rel=0.05)


@pytest.mark.parametrize(("n", "box"), [(300, 40.0), (3000, 200.0)])
def test_observable_estimates_match_the_accumulators(n, box):
    config = _config(n, box)
    part = memory.memory_breakdown(config)
    rng = np.random.default_rng(1)
    positions, velocities = rng.random((n, 2)) * box, rng.standard_normal((n, 2))
    structure = StructureFactorAccumulator(box, box, config.structure_k_max)
    maps = FieldMaps(box, box)
    # the run's structure samples: steps 6 and 8 of the 4 + 8 (structure_every = 2 of 12 steps)
    for _ in range(4):
        structure.add(positions, velocities)
    held = [structure.i, structure.j, structure.k_vectors, structure.k, structure.shell]
    held += [structure._shell_index, structure._count, *structure._mode_sums.values()]
    held += structure._samples
    assert part["structure"] == pytest.approx(sum(a.nbytes for a in held), rel=0.3)
    assert part["maps"] == maps.counts.nbytes + maps.energy.nbytes
    # one sample: what S(k) and the maps allocate while they add a configuration
    peak = _traced_peak(
        lambda: (structure.add(positions, velocities), maps.add(positions, velocities))
    )
    assert part["sample"] == pytest.approx(peak, rel=0.3)


@pytest.mark.parametrize(
    ("n", "box", "extra"),
    [
        (3000, 200.0, ()),  # the S(k) sample's phase tables dominate
        (20_000, 516.4, ()),  # the same, built for MODE_BLOCK particles at a time
        (100_000, 1155.0, ("run.structure_every=0",)),  # the state and its checkpoint do
    ],
)
def test_estimate_matches_the_peak_of_a_run(warm, tmp_path, n, box, extra):
    config = _config(n, box, *extra)
    peak = _traced_peak(run_simulation, config, tmp_path)
    assert memory.estimate_memory_bytes(config) == pytest.approx(peak, rel=0.3)


def test_estimate_scales_with_the_box_and_the_particles():
    small, large = _config(2000, 163.3), _config(8000, 326.6)
    assert large.n_particles <= MODE_BLOCK
    ratio = memory.estimate_memory_bytes(large) / memory.estimate_memory_bytes(small)
    # the S(k) sample grows as N L: 4 x 2 = 8
    assert 6 < ratio < 10


def test_blocked_structure_sample_grows_with_the_box_not_n_times_the_box():
    # beyond MODE_BLOCK particles the phase tables stop growing with N
    small, large = _config(4 * MODE_BLOCK, 586.0), _config(16 * MODE_BLOCK, 1172.0)
    ratio = memory.memory_breakdown(large)["sample"] / memory.memory_breakdown(small)["sample"]
    assert ratio < 5  # N L would give 8


def test_available_memory_reads_meminfo_and_the_cgroup(tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:  16000000 kB\nMemFree: 1000 kB\nMemAvailable:   8000000 kB\n")
    assert memory._meminfo_available(meminfo) == 8_000_000 * 1024
    assert memory._meminfo_available(tmp_path / "missing") is None
    cgroup = tmp_path / "cgroup"
    cgroup.mkdir()
    assert memory._cgroup_available(cgroup) is None
    (cgroup / "memory.max").write_text("max\n")
    assert memory._cgroup_available(cgroup) is None
    (cgroup / "memory.max").write_text("2000000000\n")
    (cgroup / "memory.current").write_text("500000000\n")
    assert memory._cgroup_available(cgroup) == 1_500_000_000
    available = memory.available_memory_bytes()
    assert available is None or available > 0


def test_check_memory_names_the_estimate_and_the_limit():
    config = _config(3000, 200.0)
    estimate = memory.estimate_memory_bytes(config)
    assert memory.check_memory(config, available=estimate + 1) == estimate
    with pytest.raises(memory.MemoryLimitError) as err:
        memory.check_memory(config, available=10**6)
    text = str(err.value)
    assert f"{estimate / 1e9:.3g} GB" in text and "0.001 GB available" in text
    assert "S(k)" in text  # the largest part, and how to avoid it


@pytest.mark.skipif(
    memory.available_memory_bytes() is None, reason="no /proc/meminfo or cgroup limit to read"
)
def test_cli_refuses_a_run_larger_than_the_machine(tmp_path):
    out = tmp_path / "o"
    args = ["simulate", "--out", str(out), "--set", "system.n_particles=100000000"]
    args += ["--set", "system.box=40000", "--set", "intruders=[]"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and "GB" in lines[0]
    assert "available" in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_cli_refuses_against_a_small_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: 10**6)
    out = tmp_path / "o"
    result = runner.invoke(app, ["simulate", "--out", str(out)])
    assert result.exit_code == 2
    assert "0.001 GB available" in result.stderr and not out.exists()


@pytest.mark.parametrize("where", ["build_simulation", "_measure_step"])
def test_cli_allocation_failure_is_one_line(tmp_path, monkeypatch, where):
    """A MemoryError in the set-up or in the run: one line, exit 1, no traceback."""
    from drivengas.md import runner as md_runner

    def fail(*args, **kwargs):
        return np.empty((2**23, 2**23))  # 563 TB: numpy's MemoryError

    monkeypatch.setattr(md_runner, where, fail)
    args = ["simulate", "--out", str(tmp_path / "o")]
    for item in ("system.n_particles=300", "system.box=40.0", "intruders=[]"):
        args += ["--set", item]
    args += ["--set", "run.collisions_per_particle=10", "--set", "run.interval=5"]
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and "out of memory" in errors[0] and "GB" in errors[0]
    assert "Traceback" not in result.output
