"""The memory a simulation run needs, counted before anything is allocated.

Contract: :func:`estimate_memory_bytes` returns the peak number of bytes of
the arrays a run of a :class:`~drivengas.config.Config` allocates (the
engine's state, its event queue and cell lists, the observables and the
largest temporary arrays of one step, one S(k) sample or one checkpoint),
from the configuration alone; :func:`available_memory_bytes` reads what the
machine (or its cgroup) allows; :func:`check_memory` raises
:class:`MemoryLimitError` when the first exceeds the second.

What scales, with N gas disks in a box Lx x Ly [R] (cells of side ~2R, so
C ~ Lx Ly / 4 cells) and n_k ~ k_max^2 Lx Ly / (8 pi) wave vectors of S(k):

- particle rows and queue: ~160 bytes per disk, ~230 from
  :data:`~drivengas.md.simulation.SORT_MIN_PARTICLES` disks on (the
  spatial sort's work space; spheres from
  :data:`~drivengas.md.simulation.SORT_MIN_SPHERES` on);
- cell lists (heads and intruder lists): 8 C bytes, and 12 C more while
  they are built;
- one S(k) sample: the phase tables exp(-i k_x x_j) and their products with
  four weights, 16 N (5 (2 i_max + 1) + j_max + 1) bytes, i_max ~ k_max Lx /
  (2 pi), j_max ~ k_max Ly / (2 pi): at the reference state (N = 3000, L =
  200 R, k_max = 1 / R) this is 16 MB, thirty times the engine's state, and
  it grows as N L;
- the density and temperature maps: two float64 arrays of bins 2R x 2R,
  4 Lx Ly bytes;
- a checkpoint: a copy of the state's arrays, the observables' states as
  arrays, and numpy's buffers while it writes them into the archive (up to
  two copies of the largest array, at most 32 MiB).

In three dimensions (N spheres in Lx x Ly x Lz, C ~ Lx Ly Lz / 8 cells) the
particle rows are 80 + 64 bytes (``drivengas.md._kernels_3d.layout``), the
particles and queue ~210 bytes per sphere, and S(k) and the maps are not
measured.

The counts follow :class:`~drivengas.md.state.State`,
:class:`~drivengas.md.simulation.Simulation`,
:class:`~drivengas.analysis.structure.StructureFactorAccumulator`,
:class:`~drivengas.analysis.maps.FieldMaps`, the built-in observables of
:mod:`drivengas.md.observables` (observables of the user's own are not
counted), the checkpoint writer of :mod:`drivengas.md.checkpoint` and the
run loop of :mod:`drivengas.md.runner`; ``tests/md/test_memory.py`` compares them with the
arrays of real runs (the traced peak of a run, within a few per cent from
N = 3000 on).  The interpreter and its libraries (about 240 MB of resident
memory after a small run) are not counted.
"""

from __future__ import annotations

import math
from pathlib import Path

from drivengas.analysis.structure import MODE_BLOCK
from drivengas.config import Config
from drivengas.md.observables import BUILTIN
from drivengas.md.simulation import SIGMA, sorts_by_default
from drivengas.md.state import layout_of

GB = 1e9
"""Bytes per gigabyte, as the messages quote them."""

_FLOAT, _INT32, _INT64, _COMPLEX = 8, 4, 8, 16
_LIST_ENTRY = 8 + 24  # a pointer and a float object per entry of a Python list
_ARRAY_HEADER = 112  # an ndarray object without its data
_UFUNC_BUFFERS = 2 * 8192 * 16  # numpy's buffers of a strided complex accumulate (8192 items)
_NPZ_BUFFER = 16 * 2**20  # numpy.lib.format's write buffer into a zip member


class MemoryLimitError(ValueError):
    """The run would need more memory than the machine (or its cgroup) makes available."""


def _cells(config: Config) -> tuple[int, ...]:
    """Cells along each side of the box, as the :class:`~drivengas.md.simulation.Simulation`."""
    return tuple(int(side / (SIGMA * (1 + 1e-9))) for side in config.box)


def _wave_vector_counts(config: Config) -> tuple[int, int, int, int]:
    """(i_max, j_max, wave vectors, shells) of the S(k) accumulator of ``config``."""
    lx, ly = config.box
    k_max = config.structure_k_max
    i_max, j_max = int(k_max * lx / (2 * math.pi)), int(k_max * ly / (2 * math.pi))
    # half the disk |k| <= k_max, one mode per (2 pi)^2 / (Lx Ly)
    n_k = max(1, round(0.5 * math.pi * k_max**2 * lx * ly / (4 * math.pi**2)))
    n_shells = int(k_max / (0.25 * 2 * math.pi / max(lx, ly))) + 1
    return i_max, j_max, n_k, n_shells


def _structure_3d(config: Config, n_samples: int) -> tuple[int, int]:
    """(held, one sample) bytes of the S(k) accumulator of a 3D ``config``.

    Per wave vector the five mode sums and i, j, l, k_vectors (3), k, shell and
    its inverse; per sample the five fields' shell means.  One sample builds the
    tables ex, ey, ez of MODE_BLOCK particles, the weighted ex (5 n_ix per
    particle) and its product with one column of ez, and the (5, n_ix, n_jy,
    n_lz) grids.
    """
    n = config.n_particles
    lx, ly, lz = config.box
    k_max = config.structure_k_max
    n_ix, n_jy, n_lz = (
        2 * int(k_max * lx / (2 * math.pi)) + 1,
        2 * int(k_max * ly / (2 * math.pi)) + 1,
        int(k_max * lz / (2 * math.pi)) + 1,
    )
    # half the ball |k| <= k_max, one mode per (2 pi)^3 / (Lx Ly Lz)
    n_k = max(1, round(0.5 * 4.0 / 3.0 * math.pi * k_max**3 * lx * ly * lz / (2 * math.pi) ** 3))
    n_shells = int(k_max / (0.25 * 2 * math.pi / max(lx, ly, lz))) + 1
    held = n_k * (5 * _COMPLEX + 9 * _FLOAT) + n_shells * _FLOAT
    held += n_samples * (_ARRAY_HEADER + 5 * n_shells * _FLOAT + 7 * _LIST_ENTRY)
    block = min(n, MODE_BLOCK)
    fourier = (
        block * _COMPLEX * (n_ix + n_jy + n_lz + 2 * 5 * n_ix)
        + n * (5 * _FLOAT + 3 * _COMPLEX)
        + 5 * n_ix * n_jy * n_lz * _COMPLEX
        + 4 * 5 * n_k * _COMPLEX
        + _UFUNC_BUFFERS
    )
    return held, 6 * n * 3 * _FLOAT + fourier


def _steps(config: Config) -> tuple[int, int, int]:
    """(equilibration steps, measured steps, measured intervals) as the run loop counts them."""
    equilibration = round(config.equilibration / config.sample_every)
    per_interval = max(1, round(config.interval / config.sample_every))
    return equilibration, config.intervals * per_interval, config.intervals


HELD = ("particles", "queue", "cells", "series", "structure", "maps")
"""The parts of :func:`memory_breakdown` held through the run."""
TEMPORARY = ("setup", "step", "sample", "checkpoint", "results")
"""The parts of :func:`memory_breakdown` that exist one at a time, on top of the held ones."""


def memory_breakdown(config: Config) -> dict[str, int]:
    """Bytes of each part of a run of ``config``, the parts :func:`estimate_memory_bytes` adds.

    Parameters
    ----------
    config : Config
        The validated configuration.

    Returns
    -------
    dict of str to int
        Bytes [B] of the parts held through the run (:data:`HELD`):
        ``particles`` (the particle rows, identities, the kicks' and the
        spatial sort's work space), ``queue`` (heap and calendar), ``cells``
        (cell-list heads, intruder lists, the small tables), ``series`` (the
        per-step and per-interval lists of the accumulators), ``structure``
        (the S(k) accumulator: wave vectors, mode sums, per-sample shell
        means) and ``maps`` (density and temperature maps); and of the
        temporary arrays (:data:`TEMPORARY`) of ``setup`` (building the
        initial state), ``step`` (the samples of one step), ``sample`` (one
        S(k), map and local a2 sample), ``checkpoint`` (writing one) and
        ``results`` (the final dataset).
    """
    n = config.n_particles
    n_intruders = len(config.intruders)
    d = config.dimensions
    k = layout_of(d)
    counts = _cells(config)
    ncx = counts[0]
    n_cells = math.prod(counts)
    n_buckets = 1 << max((n - 1).bit_length(), 4)
    rows = n * (k.PF_COLS * _FLOAT + k.PINT_COLS * _INT32 + _INT64)  # pf, pint, pid
    scratch = n * d * _FLOAT  # the kicks
    sorting = sorts_by_default(n, d)
    sort = n * (k.PF_OWN * _FLOAT + k.N_PINT_OWN * _INT32 + _INT64) if sorting else 0
    queue = n * (_INT32 + _FLOAT + _INT32) + n_buckets * _INT32  # heap, hkey, hpos; qhead
    # intruder lists: the cells of each intruder's bounding box, offset by R
    width = config.box[0] / max(ncx, 1)
    listed = 0
    for spec in config.intruders:
        reach = (spec.radius if spec.shape in ("disk", "sphere") else spec.a) or 0.0
        listed += (int(2 * (reach + 1.0) / width) + 2) ** d
    cells = (2 * n_cells + 1 + listed) * _INT32  # heads, cstart, clist
    # tables, counters, heads, the spheres' pair rows; per intruder its row,
    # impulse, moment and surface bins
    per_intruder = k.N_INTR + 2 * d - (1 if d == 2 else 0) + k.N_SURFACE_BINS
    cells += 1024 + n_intruders * per_intruder * _FLOAT + k.N_HEADS * _INT32
    cells += k.N_PAIR_COLS * k.PAIR_BLOCK * _FLOAT

    n_equil, n_measure, n_intervals = _steps(config)
    total_steps = n_equil + n_measure
    # the observables' per-step lists (their values_per_step, over the steps of
    # their phase), a force array per interval
    series_entries = sum(
        cls.values_per_step * (total_steps if cls.phase == "all" else n_measure) for cls in BUILTIN
    )
    series = _LIST_ENTRY * series_entries
    series += n_intervals * (_ARRAY_HEADER + n_intruders * d * _FLOAT + _LIST_ENTRY)
    # per interval the torques and, with intruders, the surface pressures
    per_interval = n_intruders * ((1 if d == 2 else 3) + k.N_SURFACE_BINS) * _FLOAT
    series += n_intervals * (2 * (_ARRAY_HEADER + _LIST_ENTRY) + per_interval)
    structure = maps = sample = 0
    if config.structure_every > 0 and d == 3:  # S(k) without maps
        n_samples = total_steps // config.structure_every - n_equil // config.structure_every
        structure, sample = _structure_3d(config, n_samples)
    elif config.structure_every > 0:
        n_samples = total_steps // config.structure_every - n_equil // config.structure_every
        i_max, j_max, n_k, n_shells = _wave_vector_counts(config)
        n_ix, n_jy = 2 * i_max + 1, j_max + 1
        # mode sums (4 complex), i, j, k_vectors, k, shell and its inverse (56 B per
        # mode); per sample, the shell means of the five fields and the local a2 sums
        structure = n_k * (4 * _COMPLEX + 7 * _FLOAT) + n_shells * _FLOAT
        structure += n_samples * (_ARRAY_HEADER + 5 * n_shells * _FLOAT + 7 * _LIST_ENTRY)
        nx_map, ny_map = max(1, round(config.box[0] / 2.0)), max(1, round(config.box[1] / 2.0))
        maps = 2 * nx_map * ny_map * _FLOAT
        # one sample: positions and velocities (with their temporaries), then the
        # phase tables ex (N x n_ix) and ey (N x n_jy), the weighted product
        # (N x 4 n_ix), its matrix product with ey, and the modes at the wave vectors
        # the tables are built for MODE_BLOCK particles at a time, summed into the grids
        block = min(n, MODE_BLOCK)
        fourier = (
            block * _COMPLEX * (n_ix + n_jy + 4 * n_ix)
            + n * (4 * _FLOAT + 2 * _COMPLEX)
            + (2 if n > block else 1) * 4 * n_ix * n_jy * _COMPLEX
            + 3 * 4 * n_k * _COMPLEX
            + _UFUNC_BUFFERS  # the phase tables' running products
        )
        binned = n * 5 * _INT64 + 3 * nx_map * ny_map * _FLOAT  # the maps' indices and bincounts
        sample = 6 * n * 2 * _FLOAT + max(fourier, binned)
    step = 8 * n * d * _FLOAT  # velocities, peculiar velocities, |c|^2, the histogram's input
    # a checkpoint copies the state's arrays (State.to_arrays) and the observables'
    # states (series as arrays, S(k)'s samples stacked, the maps), then writes each
    # through numpy's buffered iterator (a buffer and its bytes, 16 MiB at most each)
    state_arrays = rows + queue + cells
    series_arrays = _FLOAT * series_entries
    series_arrays += n_intervals * (n_intruders * d * _FLOAT + per_interval)
    largest = n * max(k.PF_COLS * _FLOAT, k.PINT_COLS * _INT32)
    checkpoint = state_arrays + series_arrays + structure + maps + 2 * min(largest, _NPZ_BUFFER)
    # building: the initial positions and their wrapped copy, the aligned copy of
    # the rows, the intruder lists' cumulative sum
    setup = n * (2 * d + k.PF_COLS) * _FLOAT + n_cells * (_INT64 + _INT32)
    # the results: arrays of the series and, of S(k) and the maps, the datasets
    results = 8 * total_steps * _FLOAT + structure + maps
    return {
        "particles": rows + scratch + sort,
        "queue": queue,
        "cells": cells,
        "series": series,
        "structure": structure,
        "maps": maps,
        "setup": setup,
        "step": step,
        "sample": sample,
        "checkpoint": checkpoint,
        "results": results,
    }


def estimate_memory_bytes(config: Config) -> int:
    """Peak bytes of the arrays a run of ``config`` allocates.

    The engine's state and the observables held through the run
    (:data:`HELD`), plus the largest of the temporary arrays
    (:data:`TEMPORARY`: building the state, one step, one S(k) sample, one
    checkpoint, the results); the interpreter and its libraries are not
    counted (see the module docstring).

    Parameters
    ----------
    config : Config
        The validated configuration.

    Returns
    -------
    int
        Estimated peak memory [B].
    """
    part = memory_breakdown(config)
    return int(sum(part[name] for name in HELD) + max(part[name] for name in TEMPORARY))


def _meminfo_available(path: Path = Path("/proc/meminfo")) -> int | None:
    try:
        for line in path.read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_available(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """The cgroup's limit less its current use (v2 ``memory.max``, v1 ``limit_in_bytes``)."""
    for limit_name, usage_name in (
        ("memory.max", "memory.current"),
        ("memory/memory.limit_in_bytes", "memory/memory.usage_in_bytes"),
    ):
        try:
            text = (root / limit_name).read_text().strip()
        except OSError:
            continue
        if text == "max":
            return None
        try:
            limit = int(text)
        except ValueError:
            return None
        if limit >= 1 << 60:  # cgroup v1's "no limit"
            return None
        try:
            used = int((root / usage_name).read_text().strip())
        except (OSError, ValueError):
            used = 0
        return max(0, limit - used)
    return None


def available_memory_bytes() -> int | None:
    """Memory a new allocation can get [B]: MemAvailable, or the cgroup's room if smaller.

    Returns
    -------
    int or None
        ``MemAvailable`` of ``/proc/meminfo``, or the cgroup limit
        (``/sys/fs/cgroup/memory.max``) less its current use when that is
        smaller; None where neither can be read (then nothing is checked).
    """
    candidates = [v for v in (_meminfo_available(), _cgroup_available()) if v is not None]
    return min(candidates) if candidates else None


def check_memory(config: Config, available: int | None = None) -> int:
    """Raise :class:`MemoryLimitError` if a run of ``config`` needs more memory than is available.

    Parameters
    ----------
    config : Config
        The validated configuration.
    available : int, optional
        Memory available [B] (default: :func:`available_memory_bytes`).

    Returns
    -------
    int
        The estimate [B] (:func:`estimate_memory_bytes`).
    """
    estimate = estimate_memory_bytes(config)
    if available is None:
        available = available_memory_bytes()
    if available is not None and estimate > available:
        part = memory_breakdown(config)
        hints = {
            "sample": "one S(k) sample (run.structure_every = 0 or a smaller "
            "run.structure_k_max avoids it)",
            "particles": "the particles (system.n_particles)",
            "cells": "the cell lists (system.box)",
            "structure": "the S(k) modes and samples (run.structure_k_max, system.box, "
            "run.structure_every, run.sample_every)",
            "maps": "the density and temperature maps (system.box)",
            "series": "the per-step series (run.sample_every)",
            "checkpoint": "writing a checkpoint (a copy of the state and the observables)",
        }
        largest = max(hints, key=part.__getitem__)
        hint = hints[largest]
        if largest == "checkpoint":  # a copy of the rest: name what makes it large
            others = [key for key in hints if key not in ("checkpoint", "sample")]
            hint += f", most of it {hints[max(others, key=part.__getitem__)]}"
        raise MemoryLimitError(
            f"the run needs about {estimate / GB:.3g} GB of memory, more than the "
            f"{available / GB:.3g} GB available; the largest part is {hint}"
        )
    return estimate
