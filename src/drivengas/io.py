"""Results on disk: xarray Datasets in netCDF with units and provenance.

Contract: :func:`write_dataset` stores a Dataset atomically (a temporary file
in the target directory, then a rename), stamped with the drivengas version,
the time and any configuration; :func:`read_dataset` loads it back in memory.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Final

import xarray as xr

ENGINE: Final = "h5netcdf"
_UMASK = os.umask(0)
os.umask(_UMASK)


def provenance(config: Mapping[str, Any] | None = None) -> dict[str, str]:
    """Attributes that say what made a result: version, UTC time, configuration (JSON)."""
    from drivengas import __version__

    attrs = {
        "drivengas_version": __version__,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    if config is not None:
        attrs["config_json"] = json.dumps(config, sort_keys=True, default=str)
    return attrs


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds.

    Whatever is written to the temporary path appears at ``path`` complete
    or not at all; on an error the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are for sharing
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_dataset(
    dataset: xr.Dataset,
    path: str | os.PathLike[str],
    config: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``dataset`` to netCDF at ``path`` atomically, with :func:`provenance` attributes."""
    ds = dataset.copy()
    ds.attrs = {**dataset.attrs, **provenance(config)}
    with atomic_path(path) as tmp:
        ds.to_netcdf(str(tmp), engine=ENGINE)
    return Path(path)


def read_dataset(path: str | os.PathLike[str]) -> xr.Dataset:
    """Load a Dataset written by :func:`write_dataset` fully into memory (the file is closed)."""
    with xr.open_dataset(path, engine=ENGINE) as ds:
        return ds.load()
