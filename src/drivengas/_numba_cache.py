"""numba's on-disk cache, kept fresh for kernels that call helpers in other modules.

Contract: :func:`cached` gives a numba dispatcher a cache class made by
subclassing :class:`SourcesCache` with a ``sources`` folder; its entries are
valid only while every ``*.py`` file of that folder is unchanged
(:func:`sources_digest`).

Why: numba keys a kernel's cache on its own source file alone (its
modification time and size, and the function's bytecode), so a change to a
helper it calls or inlines from another module, or to a constant it reads
from one, goes unseen and stale machine code runs (numba's documentation,
"Cache invalidation"; numba issue #1833).  The engine's kernels
(``drivengas.md._kernels``) and the theory's (``drivengas.theory._kernels``)
each use this guard over their own package: an edit to any of its sources
recompiles its kernels once.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any, ClassVar

import numba
from numba.core.caching import FunctionCache, IndexDataCacheFile


@functools.cache
def sources_digest(folder: Path) -> str:
    """SHA-256 of the names and contents of the ``*.py`` files in ``folder`` (hex).

    Read once per process and folder (a few ms).
    """
    h = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


class SourcesCache(FunctionCache):
    """numba's cache of one kernel, fresh only while the files of :attr:`sources` are unchanged.

    The index's stamp, (mtime, size) of the kernel's own file, becomes that
    and :func:`sources_digest` of :attr:`sources`: when any source changes,
    the index is discarded on load and the kernel compiled afresh, and its
    data files are overwritten in turn (as numba does for an edit of the
    kernel's own file), so stale entries do not pile up.  Subclass it with
    ``sources`` set to the kernels' folder.
    """

    sources: ClassVar[Path]
    tag: ClassVar[str] = ""
    """Added to the cache files' names: kernels compiled from the same source file
    into two modules (the engine's 2D and 3D packages) need files of their own,
    since numba names them by the source file and the function alone."""

    def __init__(self, py_func: Any) -> None:
        super().__init__(py_func)
        stamp = (self._impl.locator.get_source_stamp(), sources_digest(self.sources))
        base = self._impl.filename_base
        self._cache_file = IndexDataCacheFile(
            cache_path=self._cache_path,
            filename_base=f"{base}.{self.tag}" if self.tag else base,
            source_stamp=stamp,
        )


def cached(dispatcher: Any, cache_class: type[FunctionCache]) -> Any:
    """Give a numba dispatcher ``cache_class`` as its on-disk cache; returns it.

    What ``cache=True`` does (``Dispatcher.enable_caching``), with another
    class.  A plain function (``NUMBA_DISABLE_JIT=1``) is returned as it is.
    """
    if isinstance(dispatcher, numba.core.dispatcher.Dispatcher):
        dispatcher._cache = cache_class(dispatcher.py_func)  # type: ignore[attr-defined]
    return dispatcher
