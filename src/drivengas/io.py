"""Results on disk: xarray Datasets in netCDF with units and provenance.

Contract: :func:`write_dataset` stores a Dataset atomically (a temporary file
in the target directory, then a rename), stamped with the drivengas version,
the time and any configuration; :func:`read_dataset` loads it back in memory.
Numbers for people and scripts (``--json``, ``report.json``) go out as
strict JSON through :func:`dump_json`.  Trajectories are GSD files
(:mod:`drivengas.trajectory`); :func:`read_trajectory` reads one.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np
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


def json_ready(value: Any) -> Any:
    """Plain Python for JSON: numpy scalars unwrapped, NaN and infinities as null."""
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dump_json(value: Any, indent: int | None = None) -> str:
    """Strict JSON (``jq`` and every other parser read it): see :func:`json_ready`.

    Python's ``json`` writes NaN as a bare ``NaN`` by default, which is not
    JSON; here a missing number is ``null``.
    """
    return json.dumps(json_ready(value), indent=indent, allow_nan=False)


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


def read_attributes(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The global attributes of a file written by :func:`write_dataset`, its variables unread.

    Read with h5py directly: ``xarray.open_dataset`` decodes every variable
    and index first, about 0.35 s for a run's ``result.nc`` against under a
    millisecond, which a sweep of hundreds of replicas pays on every rerun.
    Numbers come back as Python ints and floats, text as str; the
    attributes of the file format itself (``_NCProperties``) are left out.
    """
    import h5py

    def plain(value: Any) -> Any:
        if isinstance(value, bytes):
            return value.decode()
        if isinstance(value, np.ndarray) and value.size == 1:
            value = value.reshape(())[()]
        return value.item() if isinstance(value, np.generic) else value

    with h5py.File(path, "r") as handle:
        return {k: plain(v) for k, v in handle.attrs.items() if not k.startswith("_")}


def read_dataset(path: str | os.PathLike[str]) -> xr.Dataset:
    """Load a Dataset written by :func:`write_dataset` fully into memory (the file is closed)."""
    with xr.open_dataset(path, engine=ENGINE) as ds:
        return ds.load()


def read_trajectory(
    path: str | os.PathLike[str], frames: int | slice | list[int] | None = None
) -> xr.Dataset:
    """The complete frames of a GSD trajectory as a Dataset.

    See :func:`drivengas.trajectory.read_trajectory`: ``path`` is
    ``DIR/trajectory.gsd`` or ``DIR``; ``frames`` selects frames (an int, a
    slice or a list; default all).  Positions and velocities are (frame,
    particle, 3) in either dimension (z = 0 in 2D); the attribute
    ``dimensions`` is 2 or 3 and ``box`` holds that many sides [R].
    """
    from drivengas.trajectory import read_trajectory as read

    return read(path, frames)
