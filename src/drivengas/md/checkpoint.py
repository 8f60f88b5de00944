"""Checkpoints: a versioned archive of plain arrays, which loading never executes.

Contract: :func:`write_checkpoint` writes a :class:`Checkpoint` atomically;
:func:`read_checkpoint` reads it back with ``numpy.load(...,
allow_pickle=False)``, so that no file, however crafted, can run code, and
checks it whole: anything but a complete checkpoint of a format version this
drivengas reads raises :class:`CheckpointError` (a ValueError: the CLI's exit
code 2) and leaves the file as it is.

Format version 1, ``checkpoint.npz``: an uncompressed NumPy ``.npz`` archive
(a zip of ``.npy`` arrays) with the members

``meta``
    a 0-d unicode array holding JSON: ``format`` ("drivengas-checkpoint"),
    ``format_version`` (1), ``drivengas_version``, ``config_toml`` (the run's
    configuration), ``engine_values`` (the entries of
    :meth:`State.to_arrays <drivengas.md.state.State.to_arrays>` that are not
    arrays: the bath's generator state, its 128-bit integers exact),
    ``observables`` (the observables' names, in order), ``dimensions`` (2
    or 3: the run's; absent in the files of earlier versions, which are of
    two-dimensional runs) and ``members``: for every other member its kind
    ("array", "int", "float", "bool" or "str"), shape and dtype;
``engine/<name>``
    every array of ``State.to_arrays()``, whatever arrays the state has;
``run/<name>``
    the run loop's counters: ``step``, ``collisions``, ``cpu_seconds``,
    ``wall_seconds``, ``compile_seconds``;
``observables/<observable>/<name>``
    each observable's :meth:`~drivengas.md.observables.Observable.state`.

Plain numbers are stored as 0-d arrays and come back as the Python type they
were; floats keep every bit.  A reader of format version n reads every
version up to n; a newer version is refused with the version it needs.

The pickles of earlier drivengas versions (``checkpoint.pkl``) are read only
when asked to (:func:`read_legacy_checkpoint`, ``--trust-legacy-checkpoint``),
since unpickling a file can execute code, and are converted to this format
(:func:`convert_legacy`).
"""

from __future__ import annotations

import json
import pickle
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivengas import io

CHECKPOINT_NAME = "checkpoint.npz"
"""File name of a run's checkpoint in its output directory."""
LEGACY_CHECKPOINT_NAME = "checkpoint.pkl"
"""File name of the pickled checkpoints of earlier drivengas versions."""
FORMAT = "drivengas-checkpoint"
FORMAT_VERSION = 1
"""The version this drivengas writes, and the newest it reads."""
RUN_COUNTERS = ("step", "collisions", "cpu_seconds", "wall_seconds", "compile_seconds")
"""The run loop's counters a checkpoint holds (``run/<name>``)."""

_ZIP_MAGIC = b"PK\x03\x04"
_PICKLE_PROTOCOL_2_PLUS = b"\x80"
_KINDS: dict[str, type] = {"int": int, "float": float, "bool": bool, "str": str}


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and what is wrong."""


@dataclass
class Checkpoint:
    """Everything a run needs to continue bit for bit.

    Attributes
    ----------
    config_toml : str
        The run's configuration (:meth:`Config.to_toml`).
    engine : dict
        :meth:`State.to_arrays() <drivengas.md.state.State.to_arrays>`.
    run : dict
        The run loop's counters (:data:`RUN_COUNTERS`).
    observables : dict of str to dict
        Each observable's state, by observable name.
    drivengas_version : str
        The version that wrote it.
    format_version : int
        Its format version.
    dimensions : int
        2 or 3: the dimension of the run (its engine's arrays are of that
        dimension's layout).
    """

    config_toml: str
    engine: dict[str, Any]
    run: dict[str, Any]
    observables: dict[str, dict[str, Any]] = field(default_factory=dict)
    drivengas_version: str = ""
    format_version: int = FORMAT_VERSION
    dimensions: int = 2


def _member(value: Any, where: str) -> tuple[np.ndarray, str]:
    """The array stored for ``value`` and its kind."""
    for kind, python_type in (("bool", bool), ("int", int), ("float", float), ("str", str)):
        if isinstance(value, python_type) and not isinstance(value, np.generic):
            return np.array(value), kind
    if isinstance(value, np.generic):
        value = np.asarray(value)
    if not isinstance(value, np.ndarray) or value.dtype.hasobject:
        raise TypeError(f"{where}: a checkpoint stores arrays and plain numbers, not {type(value)}")
    return value, "array"


def write_checkpoint(path: str | Path, checkpoint: Checkpoint) -> Path:
    """Write ``checkpoint`` to ``path`` atomically (complete, or not at all).

    Parameters
    ----------
    path : str or Path
        Where (``.../checkpoint.npz``).
    checkpoint : Checkpoint
        What.

    Returns
    -------
    Path
        ``path``.
    """
    from drivengas import __version__

    members: dict[str, np.ndarray] = {}
    index: dict[str, dict[str, Any]] = {}
    engine_values: dict[str, Any] = {}

    def add(name: str, value: Any) -> None:
        array, kind = _member(value, name)
        members[name] = array
        index[name] = {"kind": kind, "shape": list(array.shape), "dtype": array.dtype.str}

    for name, value in checkpoint.engine.items():
        if isinstance(value, np.ndarray):
            add(f"engine/{name}", value)
        else:
            engine_values[name] = value  # the generator's state: JSON, integers exact
    for name, value in checkpoint.run.items():
        add(f"run/{name}", value)
    for owner, state in checkpoint.observables.items():
        for name, value in state.items():
            add(f"observables/{owner}/{name}", value)
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "drivengas_version": __version__,
        "config_toml": checkpoint.config_toml,
        "engine_values": engine_values,
        "observables": list(checkpoint.observables),
        "dimensions": int(checkpoint.dimensions),
        "members": index,
    }
    with io.atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, allow_pickle=False, meta=np.array(json.dumps(meta)), **members)
    return Path(path)


def _corrupt(path: Path, what: str) -> CheckpointError:
    return CheckpointError(
        f"{path} is not a usable drivengas checkpoint: {what}; it is left as it is (start "
        "afresh with --overwrite, or put a good copy of the checkpoint in its place)"
    )


def read_checkpoint(path: str | Path) -> Checkpoint:
    """The checkpoint at ``path``, read without executing anything and checked whole.

    Raises
    ------
    CheckpointError
        If the file is missing, is not an ``.npz`` archive (a pickle, say:
        it is not unpickled), is truncated or corrupt (a member missing, a
        CRC mismatch, a member whose shape or dtype differs from the
        index), or is of a newer format version.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            head = handle.read(len(_ZIP_MAGIC))
    except OSError as err:
        raise CheckpointError(f"{path}: cannot be read ({err.strerror or err})") from None
    if head != _ZIP_MAGIC:
        what = (
            "it is a pickle, which drivengas does not load from this name"
            if head.startswith(_PICKLE_PROTOCOL_2_PLUS)
            else "not an .npz archive"
        )
        raise _corrupt(path, what)
    try:
        # numpy does not close a file it opened when the archive is not a zip
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as archive:
            members = {name: archive[name] for name in archive.files}
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise _corrupt(path, f"truncated or damaged ({type(err).__name__}: {err})") from None
    meta_array = members.pop("meta", None)
    try:
        assert meta_array is not None and meta_array.shape == () and meta_array.dtype.kind == "U"
        meta = json.loads(str(meta_array))
        assert isinstance(meta, dict)
    except (AssertionError, json.JSONDecodeError):
        raise _corrupt(path, "its meta member is missing or not JSON") from None
    if meta.get("format") != FORMAT:
        raise _corrupt(path, f"its format is {meta.get('format')!r}, not {FORMAT!r}")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise _corrupt(path, f"format_version = {version!r} is not an integer")
    if version > FORMAT_VERSION:
        raise CheckpointError(
            f"{path} has checkpoint format version {version}, written by drivengas "
            f"{meta.get('drivengas_version', '?')}; this drivengas reads versions up to "
            f"{FORMAT_VERSION}: continue the run with a drivengas at least as new"
        )
    index = meta.get("members")
    if not isinstance(index, dict) or not isinstance(meta.get("config_toml"), str):
        raise _corrupt(path, "its meta member lacks the member index or the configuration")
    missing = sorted(set(index) - set(members))
    if missing:
        raise _corrupt(path, f"member {missing[0]} is missing")
    extra = sorted(set(members) - set(index))
    if extra:
        raise _corrupt(path, f"member {extra[0]} is not in its index")
    engine: dict[str, Any] = dict(meta.get("engine_values", {}))
    run: dict[str, Any] = {}
    names = meta.get("observables", [])
    if not isinstance(names, list) or not all(isinstance(name, str) for name in names):
        raise _corrupt(path, "its list of observables is malformed")
    observables: dict[str, dict[str, Any]] = {name: {} for name in names}  # some save nothing
    for name, spec in index.items():
        array = members[name]
        try:
            shape, dtype, kind = tuple(spec["shape"]), np.dtype(spec["dtype"]), spec["kind"]
        except (KeyError, TypeError):
            raise _corrupt(path, f"the index entry of {name} is malformed") from None
        if array.shape != shape or array.dtype != dtype:
            raise _corrupt(
                path,
                f"member {name} has shape {array.shape} and dtype {array.dtype}, its index "
                f"says {shape} and {dtype}",
            )
        value: Any = array if kind == "array" else _KINDS[kind](array[()])
        section, _, rest = name.partition("/")
        if section == "engine":
            engine[rest] = value
        elif section == "run":
            run[rest] = value
        elif section == "observables" and rest.partition("/")[0] in observables:
            owner, _, key = rest.partition("/")
            observables[owner][key] = value
        else:
            raise _corrupt(path, f"member {name} belongs to no section")
    absent = [name for name in RUN_COUNTERS if name not in run]
    if absent:
        raise _corrupt(path, f"the run counter {absent[0]} is missing")
    dimensions = meta.get("dimensions", 2)  # the files of earlier versions: 2D runs
    if dimensions not in (2, 3) or isinstance(dimensions, bool):
        raise _corrupt(path, f"dimensions = {dimensions!r} is not 2 or 3")
    from drivengas.md.state import layout_of

    pf = engine.get("pf")
    columns = pf.shape[1] if isinstance(pf, np.ndarray) and pf.ndim == 2 else None
    if columns is not None and columns != layout_of(dimensions).PF_COLS:
        raise _corrupt(
            path,
            f"its particle rows have {columns} columns, not the {layout_of(dimensions).PF_COLS} "
            f"of a run of dimensions = {dimensions}",
        )
    return Checkpoint(
        meta["config_toml"],
        engine,
        run,
        observables,
        str(meta.get("drivengas_version", "")),
        version,
        int(dimensions),
    )


def check_engine_shapes(path: str | Path, engine: Mapping[str, Any], config: Any) -> None:
    """Raise :class:`CheckpointError` if the engine's arrays do not fit ``config``'s run.

    The per-particle arrays must have N rows, the per-intruder ones K; the
    state checks the widths of its rows itself.
    """
    n, k = config.n_particles, len(config.intruders)
    what = "disks" if config.dimensions == 2 else "spheres"
    rows = {name: (n, f"N = {n} {what}") for name in ("pf", "pint", "heap", "hkey", "hpos", "pid")}
    rows.update({name: (k, f"{k} intruders") for name in ("impulse", "intr")})
    for name, (length, what) in rows.items():
        if name not in engine:
            continue
        array = engine[name]
        if not isinstance(array, np.ndarray) or array.ndim == 0 or array.shape[0] != length:
            raise CheckpointError(
                f"{path}: engine array {name} has shape {getattr(array, 'shape', None)}, but "
                f"the run has {what}: the checkpoint does not fit this configuration"
            )


# --------------------------------------------------------------------------- legacy pickles


class LegacyAccumulators:
    """The measurements of a version-1 pickle (``runner._Accumulators``), attributes as saved."""


class _LegacyUnpickler(pickle.Unpickler):
    """A pickle reader that maps the old accumulator class to :class:`LegacyAccumulators`."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("drivengas.md.runner", "_Accumulators"):
            return LegacyAccumulators
        return super().find_class(module, name)


def read_legacy_checkpoint(path: str | Path) -> dict[str, Any]:
    """The payload of a pickled checkpoint of an earlier drivengas (``checkpoint.pkl``).

    This unpickles the file, which can execute code: call it only for a
    file you trust (``--trust-legacy-checkpoint``).

    Raises
    ------
    CheckpointError
        If the file cannot be unpickled or is not such a checkpoint.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            payload = _LegacyUnpickler(handle).load()
    except Exception as err:  # noqa: BLE001 - whatever unpickling raises, the file is unusable
        raise CheckpointError(
            f"{path} cannot be read as a checkpoint of an earlier drivengas "
            f"({type(err).__name__}: {err}); it is left as it is"
        ) from None
    if (
        not isinstance(payload, dict)
        or payload.get("version") != 1
        or not isinstance(payload.get("accumulators"), LegacyAccumulators)
    ):
        raise CheckpointError(f"{path} is not a pickled drivengas checkpoint of version 1")
    return payload


def _legacy_series(acc: LegacyAccumulators, name: str, dtype: type = float) -> np.ndarray:
    return np.array(getattr(acc, name, []), dtype=dtype)


def convert_legacy(payload: Mapping[str, Any], config: Any) -> Checkpoint:
    """The :class:`Checkpoint` of a legacy payload (:func:`read_legacy_checkpoint`).

    Measurements that the pickles of older versions lack (the local a2, the
    collisions' approach energies) start empty, so that they cover the
    resumed part only; everything else continues bit for bit.

    Parameters
    ----------
    payload : mapping
        The unpickled checkpoint.
    config : Config
        The configuration it is resumed with (the layout of the local a2).
    """
    from drivengas.md.observables.local_a2 import local_cell_sizes

    acc = vars(payload["accumulators"])
    a = payload["accumulators"]
    sizes = len(local_cell_sizes(config))
    n_intruders = len(config.intruders)
    m4 = acc.get("local_m4", [])
    m2sq = acc.get("local_m2sq", [])
    structure = acc.get("structure")
    maps = acc.get("maps")
    impulse = acc.get("interval_impulse")
    if impulse is None:
        impulse = np.zeros((n_intruders, 2))
    states: dict[str, dict[str, Any]] = {
        "temperature": {
            "sample_time": _legacy_series(a, "sample_time"),
            "sample_temperature": _legacy_series(a, "sample_temperature"),
            "time_integral": float(acc.get("temperature_time_integral", 0.0)),
            "measured_duration": float(acc.get("measured_duration", 0.0)),
        },
        "forces": {
            "interval_impulse": np.asarray(impulse, dtype=float),
            "interval_duration": float(acc.get("interval_duration", 0.0)),
            "interval_steps": int(acc.get("interval_steps", 0)),
            "forces": np.array(acc.get("forces", []), dtype=float).reshape(-1, n_intruders, 2),
            "interval_end_time": _legacy_series(a, "interval_end_time"),
        },
        "velocity": {
            "velocity_counts": np.asarray(acc.get("velocity_counts"), dtype=float),
            "sample_a2": _legacy_series(a, "sample_a2"),
        },
        "local_a2": {
            "local_m4": np.array(m4, dtype=float).reshape(len(m4), sizes),
            "local_m2sq": np.array(m2sq, dtype=float).reshape(len(m2sq), sizes),
        },
        "structure": structure.state() if structure is not None else {},
        "maps": {}
        if maps is None
        else {"counts": maps.counts, "energy": maps.energy, "n_samples": int(maps.n_samples)},
        "collisions": {
            "measured_collisions": int(acc.get("measured_collisions", 0)),
            "measured_wall_collisions": int(acc.get("measured_wall_collisions", 0)),
            "measured_duration": float(acc.get("measured_duration", 0.0)),
            "virial": float(acc.get("virial", 0.0)),
            "energy_injected": float(acc.get("energy_injected", 0.0)),
            "energy_lost": float(acc.get("energy_lost", 0.0)),
            "energy_change": float(acc.get("energy_change", 0.0)),
            "step_virial": _legacy_series(a, "step_virial"),
            "step_duration": _legacy_series(a, "step_duration"),
            "step_approach": _legacy_series(a, "step_approach"),
            "step_approach_collisions": _legacy_series(a, "step_approach_collisions", np.int64),
        },
    }
    run = {
        "step": int(acc.get("step", 0)),
        "collisions": int(acc.get("total_collisions", 0)),
        "cpu_seconds": float(acc.get("cpu_seconds", 0.0)),
        "wall_seconds": float(acc.get("wall_seconds", 0.0)),
        "compile_seconds": float(acc.get("compile_seconds", 0.0)),
    }
    return Checkpoint(str(payload["config_toml"]), dict(payload["state"]), run, states, "", 0)
