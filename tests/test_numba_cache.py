"""Every compiled kernel's disk cache is keyed on all the sources of its package."""

import numba

from drivengas import _numba_cache
from drivengas.theory._kernels import _jit as theory_jit
from drivengas.theory._kernels import pressure, structure, surface


def test_theory_kernels_are_keyed_on_every_theory_kernel_source():
    kernels = [
        f
        for module in (pressure, structure, surface)
        for f in vars(module).values()
        if isinstance(f, numba.core.registry.CPUDispatcher) and f.__module__ == module.__name__
    ]
    assert len(kernels) >= 5
    digest = _numba_cache.sources_digest(theory_jit.TheoryKernelCache.sources)
    for f in kernels:
        assert isinstance(f._cache, theory_jit.TheoryKernelCache), f.__name__
        assert f._cache._cache_file._source_stamp[1] == digest, f.__name__


def test_the_digest_changes_with_any_source(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    before = _numba_cache.sources_digest(tmp_path)
    _numba_cache.sources_digest.cache_clear()
    (tmp_path / "b.py").write_text("y = 3\n")
    assert _numba_cache.sources_digest(tmp_path) != before


def test_compiled_before_reads_the_cache_index(tmp_path, monkeypatch):
    """The commands' first-compilation note: an index file of each module means compiled."""
    from drivengas.theory._kernels import _jit

    monkeypatch.setattr(_jit, "_cache_dirs", {str(tmp_path)})
    assert not _jit.compiled_before("pressure", "surface_3d")
    (tmp_path / "pressure.pressure_integrand-40.py311.nbi").write_bytes(b"")
    assert _jit.compiled_before("pressure")
    assert not _jit.compiled_before("pressure", "surface_3d")
    (tmp_path / "surface_3d.sphere_forces-12.py311.nbi").write_bytes(b"")
    assert _jit.compiled_before("pressure", "surface_3d")
