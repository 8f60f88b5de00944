"""The kernels' interface: one declaration of the arrays, consistent indices, a safe cache."""

import dataclasses
import inspect
import json
import os
import re
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

from drivengas.md import Simulation, State
from drivengas.md._kernels import _jit, engine, layout
from drivengas.md.state import ARRAY_FIELDS, LEGACY_PARAMS

# module constants of layout that are neither an index nor a size nor a named value
OTHER_CONSTANTS = {
    "PF_OWN", "N_PINT_OWN", "REBUILD_BLOCK", "OWNERS", "N_HEADS", "N_RNG_WORDS", "N_SURFACE_BINS",
    "PAIR_BLOCK",
}  # fmt: skip


def _constants():
    return {
        name: value
        for name, value in vars(layout).items()
        if name.isupper() and isinstance(value, (int, float)) and not isinstance(value, bool)
    }


def test_no_two_indices_of_one_array_collide_and_each_is_within_its_size():
    for array, (names, size_name) in layout.INDEX_GROUPS.items():
        values = [getattr(layout, name) for name in names]
        size = getattr(layout, size_name)
        assert len(set(values)) == len(values), array
        assert all(isinstance(v, int) and 0 <= v < size for v in values), array
        # every entry of the array has a name (pf, pint: every column)
        assert sorted(values) == list(range(size)), array


def test_named_values_are_distinct_within_their_group():
    for group, names in layout.VALUE_GROUPS.items():
        values = [getattr(layout, name) for name in names]
        assert len(set(values)) == len(values), group


def test_every_constant_of_the_layout_is_in_one_group():
    # so that the groups the tests above check cannot drift from the constants
    grouped = [n for names, _ in layout.INDEX_GROUPS.values() for n in names]
    grouped += [size for _, size in layout.INDEX_GROUPS.values()]
    grouped += [n for names in layout.VALUE_GROUPS.values() for n in names]
    grouped += sorted(OTHER_CONSTANTS)
    assert len(grouped) == len(set(grouped))
    assert set(grouped) == set(_constants())


def test_the_declared_fields_are_the_kernels_argument_and_the_states_arrays():
    names = tuple(f.name for f in layout.FIELDS)
    assert layout.EngineArrays._fields == names
    assert ARRAY_FIELDS == layout.SAVED == tuple(f.name for f in layout.FIELDS if f.saved)
    init = [f.name for f in dataclasses.fields(State) if f.init and f.name != "rng"]
    work = [f.name for f in dataclasses.fields(State) if not f.init]
    assert tuple(init) == layout.SAVED and tuple(work) == layout.WORK
    sim = Simulation(30.0, phi=0.3, alpha=0.8, noise=0.5, seed=1, sort_particles=True)
    arrays = sim.state.engine_arrays()
    assert layout.shape_errors(sim.state) == []
    for f, a in zip(layout.FIELDS, arrays, strict=True):
        assert a is getattr(sim.state, f.name)  # views: the kernels write the state
        assert a.dtype == f.dtype and a.ndim == len(f.shape), f.name
    saved = sim.state.to_arrays()
    assert list(saved) == [*layout.SAVED, "rng_state"]
    # the event loop's arguments: the arrays, then the call's own
    params = list(inspect.signature(engine.run_events.py_func).parameters)
    assert params == ["arrays", "rng_words", "target_pp", "t_end"]
    call = sim._kernel_args(np.zeros(layout.N_RNG_WORDS, dtype=np.uint64), 10, np.inf)
    assert len(call) == len(params) and isinstance(call[0], layout.EngineArrays)
    assert isinstance(numba.typeof(call[0]), numba.types.NamedTuple)


def test_the_kernels_read_exactly_the_declared_arrays():
    # a name misspelt or left undeclared fails here, not only at typing
    read = set()
    for path in sorted(_jit.KERNEL_SOURCES.glob("*.py")):
        read |= set(re.findall(r"\barrays\.(\w+)", path.read_text()))
    assert read == {f.name for f in layout.FIELDS}


def test_shape_errors_name_the_array_the_size_and_the_dtype():
    saved = Simulation(30.0, phi=0.3, seed=2).state.to_arrays()
    n = saved["pf"].shape[0]
    cells = saved["cell_head"].shape[0]
    cases = [
        ("counters", saved["counters"].astype(float), "counters must be a C-contiguous int64"),
        (
            "cstart",
            saved["cstart"][:-1],
            f"cstart must be a C-contiguous int32 array of shape ({cells + 1},)",
        ),
        (
            "heap",
            np.zeros(n + 1, dtype=np.int32),
            f"heap must be a C-contiguous int32 array of shape ({n},)",
        ),
        ("params", np.zeros(layout.N_PARAMS + 1), "params must"),
        (
            "qhead",
            np.full(24, -1, dtype=np.int32),
            "qhead must hold a power-of-two number of buckets, got 24",
        ),
    ]
    for name, bad, message in cases:
        with pytest.raises(ValueError, match=re.escape(message)):
            State.from_arrays({**saved, name: bad})
    without = {key: value for key, value in saved.items() if key != "iparams"}
    with pytest.raises(ValueError, match="no iparams"):
        State.from_arrays(without)


def test_a_state_with_flags_in_the_float_params_is_read_and_continues_bit_for_bit():
    # the older layout: one float params array of 12 entries, flags and counts
    # included, in this order (no iparams)
    sim = Simulation(
        30.0, phi=0.3, alpha=0.8, noise=0.5, seed=7, remove_mean_kick=True, sort_particles=True
    )
    sim.run(collisions=3_000)
    saved = sim.state.to_arrays()
    p, i = saved["params"], saved["iparams"]
    old = [
        p[layout.ALPHA], p[layout.ALPHA_W], p[layout.V_THR], p[layout.DT], p[layout.KICK_SIGMA],
        float(i[layout.REMOVE_MEAN]), p[layout.COLLAPSE_FACTOR], p[layout.OMEGA_COEF],
        float(i[layout.CHECK_EVERY]), float(i[layout.QUEUE]), p[layout.Q_INV_W],
        float(i[layout.SORT_EVERY]),
    ]  # fmt: skip
    assert len(old) == len(LEGACY_PARAMS)
    assert i[layout.REMOVE_MEAN] == 1 and i[layout.SORT_EVERY] > 0 and i[layout.QUEUE] == 1
    legacy = {key: value for key, value in saved.items() if key != "iparams"}
    legacy["params"] = np.array(old)
    state = State.from_arrays(legacy)
    np.testing.assert_array_equal(state.params, p)
    assert state.iparams.dtype == np.int64
    np.testing.assert_array_equal(state.iparams, i)
    resumed = Simulation.from_state(state)
    sim.run(collisions=3_000)
    resumed.run(collisions=3_000)
    for name in ("pf", "pint", "accum", "counters", "pid"):
        np.testing.assert_array_equal(getattr(resumed.state, name), getattr(sim.state, name))


def test_every_kernel_is_cached_with_the_digest_of_the_kernel_sources():
    from drivengas.md._kernels import (
        bath,
        calendar,
        cells,
        collision,
        heap,
        hints,
        initial,
        links,
        pcg64,
        predict,
    )

    modules = (bath, calendar, cells, collision, engine, heap, hints, initial, links, pcg64)
    kernels = [
        f
        for module in (*modules, predict)
        for f in vars(module).values()
        if isinstance(f, numba.core.registry.CPUDispatcher) and f.__module__ == module.__name__
    ]
    assert len(kernels) > 40
    digest = _jit.sources_digest()
    for f in kernels:
        assert isinstance(f._cache, _jit.KernelCache), f.__name__
        assert f._cache._cache_file._source_stamp[1] == digest, f.__name__


_KERNEL_JIT = """
from pathlib import Path
import numba
from drivengas.md._kernels._jit import KernelCache, cached

class Cache(KernelCache):
    sources = Path(__file__).parent

def guarded(f):
    return cached(numba.njit(forceinline=True)(f), Cache)

plain = numba.njit(cache=True, forceinline=True)
"""

_HELPER = """
from kern._jit import guarded, plain

@guarded
def step_guarded():
    return {value}

@plain
def step_plain():
    return {value}
"""

_CALLER = """
from kern._jit import guarded, plain
from kern.helper import step_guarded, step_plain

@guarded
def total_guarded(n):
    s = 0
    for _ in range(n):
        s += step_guarded()
    return s

@plain
def total_plain(n):
    s = 0
    for _ in range(n):
        s += step_plain()
    return s
"""


def test_a_change_to_a_helper_in_another_module_recompiles_its_caller(tmp_path):
    # numba's own cache keys a kernel on its own file: the plain kernel keeps
    # the helper's old code; the guarded one, keyed on every source of its
    # package, sees the change (numba issue #1833)
    kern = tmp_path / "kern"
    kern.mkdir()
    (kern / "__init__.py").write_text("")
    (kern / "_jit.py").write_text(_KERNEL_JIT)
    (kern / "caller.py").write_text(_CALLER)
    script = "import json; from kern.caller import total_guarded as g, total_plain as p\n"
    script += "values = [g(3), p(3)]\n"
    script += "print(json.dumps(values + [f.stats.cache_hits.total() for f in (g, p)]))"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(tmp_path))

    def run():
        proc = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, cwd=tmp_path
        )
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    (kern / "helper.py").write_text(textwrap.dedent(_HELPER.format(value=1)))
    assert run() == [3, 3, 0, 0]  # compiled and saved
    assert run() == [3, 3, 1, 1]  # loaded from the cache
    (kern / "helper.py").write_text(textwrap.dedent(_HELPER.format(value=2)))
    guarded, plain, guarded_hits, plain_hits = run()
    assert (guarded, guarded_hits) == (6, 0)  # recompiled with the new helper
    assert (plain, plain_hits) == (3, 1)  # stale: what the guard is for
