"""Validated, frozen configuration of a simulation: TOML in, TOML out.

Contract: :data:`KEYS` is the one place where every configuration key is
declared, with its type, default, unit, allowed range and meaning;
:func:`load_config` / :func:`config_from_mapping` turn TOML into a frozen
:class:`Config` or raise :class:`ConfigError` naming the key, the value and
the allowed range; :meth:`Config.to_toml` writes it back so that a result
file can carry the exact input that produced it.

Units are drivengas's reduced units (:mod:`drivengas.units`): lengths in the
gas-disk radius R, masses in m, energies in the unit of
``system.temperature``; intruder angles in degrees.  The area fraction is
phi = N pi R^2 / (Lx Ly), the box area including the intruders (the paper's
convention: 3000 pi / 200^2 = 0.2356).

Three dimensions: ``system.dimensions = 3`` makes a gas of hard spheres of
radius R in a periodic box ``system.box`` (a cube's side, or [Lx, Ly, Lz]),
with intruders of shape ``sphere`` (x, y, z, radius); phi is then the
volume fraction N 4/3 pi R^3 / (Lx Ly Lz), at most
:data:`~drivengas.geometry.MAX_GAS_ETA`.  Keys whose default differs in
three dimensions declare it (:attr:`Key.default_3d`): the box, a cube of
40 R (eta = 0.196 with the default 3000 spheres), no intruders, and
``run.structure_every`` = 0 (a 3D run measures S(k) and the local a2, and
with intruders the profiles and g(r), when it is set; the density and
temperature maps are two-dimensional only).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import tomli_w

from drivengas import reference
from drivengas.geometry import (
    MAX_GAS_ETA,
    MAX_GAS_PHI,
    Box,
    Disk,
    Ellipse,
    Sphere,
    max_gas_fraction,
    max_gas_particles,
    shapes_for,
    validate_intruders,
)
from drivengas.geometry import phi_gas as gas_area_fraction


class ConfigError(ValueError):
    """A configuration key with a bad value; the message names key, value and allowed range."""


@dataclass(frozen=True)
class Key:
    """Declaration of one configuration key."""

    path: str
    kind: str  # "int", "float", "bool", "str", "box", "intruders"
    default: Any
    unit: str
    doc: str
    low: float | None = None
    high: float | None = None
    closed_low: bool = True
    closed_high: bool = True
    choices: tuple[str, ...] = ()
    follows: str = ""
    """The key whose value this key's default is derived from ("" for a fixed default)."""
    follow_rule: str = ""
    """How the default follows it, as the TOML template's placeholder (default: its name)."""
    default_3d: Any = None
    """The default when ``system.dimensions`` = 3, if it differs (None: the same)."""

    def placeholder(self) -> str:
        """``<alpha>``: the value a following key takes by default, in the TOML template."""
        return f"<{self.follow_rule or self.follows.rsplit('.', 1)[-1]}>"

    def default_text(self) -> str:
        """The default as ``drivengas config`` and the reference table show it, 3D's beside it."""
        text = _value_text(self, self.default)
        if self.default_3d is not None:
            text += f" (3D: {_value_text(self, self.default_3d)})"
        return text

    def allowed_text(self) -> str:
        """The allowed values as ``drivengas config`` and the reference table show them."""
        if self.kind == "bool":
            return "true, false"
        if self.kind == "intruders":
            return "an array of tables (see the meaning)"
        if self.kind == "str" and not self.choices:
            return "any text"
        return self.range_text()

    def range_text(self) -> str:
        """The allowed range, as it appears in error messages."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is None and self.high is None:
            return "(-inf, inf): a finite number"
        lo = "-inf" if self.low is None else _bound_text(self.low)
        hi = "inf" if self.high is None else _bound_text(self.high)
        right = "]" if self.closed_high and self.high is not None else ")"
        return f"{'[' if self.closed_low and self.low is not None else '('}{lo}, {hi}{right}"


def _bound_text(value: float) -> str:
    # the seed's bound exactly, not rounded to 9.22337e+18
    return "2^63 - 1" if value == 2**63 - 1 else f"{value:g}"


def _number_text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.1f}" if value.is_integer() else f"{value:g}"
    return str(value)


def _intruder_text(table: dict[str, Any]) -> str:
    shape = table.get("shape", "?")
    where = ", ".join(_number_text(table[axis]) for axis in ("x", "y", "z") if axis in table)
    if shape == "ellipse":
        return (
            f"ellipse a = {_number_text(table.get('a'))}, b = {_number_text(table.get('b'))}, "
            f"theta = {_number_text(table.get('theta', 0.0))} at ({where})"
        )
    return f"{shape} of radius {_number_text(table.get('radius'))} at ({where})"


def _value_text(key: Key, value: Any) -> str:
    """One default value of ``key`` as the tables show it."""
    if key.follows:
        return f"follows {key.follows}"
    if value is None:
        return "unset"
    if key.kind == "intruders":
        return "; ".join(_intruder_text(t) for t in value) if value else "none"
    if key.kind == "bool":
        return "true" if value else "false"
    if key.kind == "str":
        return f'"{value}"'
    return _number_text(value)


REFERENCE_INTRUDERS: tuple[dict[str, Any], ...] = reference.intruders()
"""The paper's two disk intruders (:mod:`drivengas.reference`), the default ``intruders``."""

BOX_3D = 40.0
"""The default side of the periodic cube of a three-dimensional run [R] (eta = 0.196 for 3000)."""

KEYS: tuple[Key, ...] = (
    Key(
        "system.dimensions",
        "int",
        2,
        "1",
        "2: disks (area fractions, disk and ellipse intruders); 3: hard spheres in a periodic "
        "box (volume fractions, sphere intruders)",
        2,
        3,
    ),
    Key(
        "system.n_particles",
        "int",
        reference.N_PARTICLES,
        "1",
        "number of gas disks (spheres) N",
        1,
        10**8,
    ),
    Key(
        "system.phi",
        "float",
        None,
        "1",
        "area fraction N pi R^2 / (Lx Ly), instead of n_particles (N rounded; a file gives "
        "one of the two, and with --set the later one wins); in 3D the volume fraction "
        f"N 4/3 pi R^3 / (Lx Ly Lz), at most {MAX_GAS_ETA:g}",
        0.0,
        MAX_GAS_PHI,
        closed_low=False,
    ),
    Key(
        "system.box",
        "box",
        reference.BOX,
        "R",
        "periodic box side L, or [Lx, Ly]; in 3D a cube's side L, or [Lx, Ly, Lz]",
        0.0,
        None,
        closed_low=False,
        default_3d=BOX_3D,
    ),
    Key(
        "system.alpha",
        "float",
        reference.ALPHA,
        "1",
        "normal restitution coefficient between gas disks",
        0.0,
        1.0,
        closed_low=False,
    ),
    Key(
        "system.alpha_wall",
        "float",
        None,
        "1",
        "restitution coefficient of gas-intruder collisions (default: system.alpha)",
        0.0,
        1.0,
        closed_low=False,
        follows="system.alpha",
    ),
    Key(
        "system.temperature",
        "float",
        1.0,
        "E",
        "initial temperature T0 (sets the energy unit E)",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "bath.noise",
        "float",
        None,
        "m^(1/2) E^(3/2) / R",
        "noise strength Gamma, <xi xi> = 2 Gamma delta(t); 0 = undriven; "
        "default: the Gamma whose mean-field temperature T_MF is system.temperature",
        0.0,
        None,
        follows="system.temperature",
        follow_rule="the Gamma whose T_MF is temperature",
    ),
    Key(
        "bath.dt",
        "float",
        0.2,
        "mean free times",
        "bath step: every particle is kicked once per dt (variance 2 Gamma dt / m^2 per component);"
        " the default is the white-noise limit to the errors of validation/dt_force.py"
        " (T, a2, Z, S(k) and the force do not move from dt = 0.05 to 0.4)",
        0.0,
        10.0,
        closed_low=False,
    ),
    Key(
        "bath.remove_mean_kick",
        "bool",
        False,
        "",
        "subtract the mean kick so that total momentum is conserved",
    ),
    Key(
        "intruders",
        "intruders",
        REFERENCE_INTRUDERS,
        "R, degrees",
        "fixed intruders: array of tables with shape = 'disk' (x, y, radius) or "
        "'ellipse' (x, y, a, b, theta); in 3D shape = 'sphere' (x, y, z, radius)",
        default_3d=(),
    ),
    Key(
        "run.collisions_per_particle",
        "float",
        3000.0,
        "collisions per particle",
        "length of the measured run, after equilibration (collisions per particle = 2 x "
        "gas-gas collisions / N: one per particle is N/2 collisions); whole intervals are run; "
        "--resume with a larger value extends a run",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "run.equilibration",
        "float",
        500.0,
        "collisions per particle",
        "run discarded before measuring",
        0.0,
        None,
    ),
    Key(
        "run.interval",
        "float",
        250.0,
        "collisions per particle",
        "interval tau over which one intruder-force sample is averaged (paper: 250)",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "run.sample_every",
        "float",
        5.0,
        "collisions per particle",
        "step between samples of T, a2 and the velocity distribution; intervals and "
        "equilibration are rounded to whole steps",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "run.structure_every",
        "int",
        10,
        "steps",
        "sample S(k), the maps, the local a2, the profiles and g(r) every this many steps "
        "(0: never); 0 by default in 3D, where the maps are not measured",
        0,
        10**9,
        default_3d=0,
    ),
    Key(
        "run.structure_k_max",
        "float",
        1.0,
        "1/R",
        "largest |k| at which S(k) is measured",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "run.snapshot_every",
        "float",
        0.0,
        "collisions per particle",
        "write a frame of the gas and the intruders to trajectory.gsd (GSD, HOOMD schema) "
        "every this many, rounded to whole steps of run.sample_every, in the measured run "
        "(0: no trajectory); at least run.sample_every, at most "
        "run.collisions_per_particle",
        0.0,
        None,
    ),
    Key(
        "run.checkpoint_minutes",
        "float",
        5.0,
        "minutes",
        "wall time between checkpoints after the first, which comes 30 s into the run or at "
        "the end of equilibration (also written on Ctrl-C and at the end); --resume may change it",
        0.0,
        None,
        closed_low=False,
    ),
    Key(
        "run.seed",
        "int",
        0,
        "",
        "random seed: same config and seed give the same bits",
        0,
        2**63 - 1,
    ),
)
KEY_BY_PATH = {key.path: key for key in KEYS}
SECTIONS = ("system", "bath", "run")


@dataclass(frozen=True)
class IntruderSpec:
    """One fixed intruder: a disk, an ellipse or, in three dimensions, a sphere.

    A disk has a ``radius``, an ellipse ``a``, ``b`` and ``theta`` [degrees],
    a sphere ``z`` and ``radius``.
    """

    shape: str
    x: float
    y: float
    radius: float | None = None
    a: float | None = None
    b: float | None = None
    theta: float = 0.0
    z: float | None = None

    def to_geometry(self) -> Any:
        """The :mod:`drivengas.geometry` shape (theta converted to radians)."""
        if self.shape == "disk":
            return Disk(self.x, self.y, float(self.radius))  # type: ignore[arg-type]
        if self.shape == "sphere":
            return Sphere(self.x, self.y, float(self.z), float(self.radius))  # type: ignore[arg-type]
        return Ellipse(self.x, self.y, float(self.a), float(self.b), math.radians(self.theta))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """The TOML table of this intruder."""
        out: dict[str, Any] = {"shape": self.shape, "x": self.x, "y": self.y}
        if self.shape == "disk":
            out["radius"] = self.radius
        elif self.shape == "sphere":
            out.update(z=self.z, radius=self.radius)
        else:
            out.update(a=self.a, b=self.b, theta=self.theta)
        return out


@dataclass(frozen=True)
class Config:
    """A complete, validated simulation configuration (see :data:`KEYS`)."""

    n_particles: int
    box: tuple[float, ...]
    alpha: float
    alpha_wall: float
    temperature: float
    noise: float | None
    dt: float
    remove_mean_kick: bool
    intruders: tuple[IntruderSpec, ...]
    collisions_per_particle: float
    equilibration: float
    interval: float
    seed: int
    sample_every: float
    structure_every: int
    structure_k_max: float
    checkpoint_minutes: float
    phi_requested: float | None = field(default=None)
    snapshot_every: float = 0.0
    dimensions: int = 2

    @property
    def phi_box(self) -> float:
        """Area fraction of the box, N pi R^2 / (Lx Ly), the intruders' area included.

        ``system.phi``; the gas's own, outside the intruders, is
        :func:`drivengas.md.runner.phi_gas` (:func:`drivengas.geometry.phi_gas`).
        In three dimensions the volume fraction N 4/3 pi R^3 / (Lx Ly Lz).
        """
        if self.dimensions == 3:
            return self.n_particles * 4.0 / 3.0 * math.pi / math.prod(self.box)
        return self.n_particles * math.pi / (self.box[0] * self.box[1])

    @property
    def phi(self) -> float:
        """The same as :attr:`phi_box` (the name of the configuration key ``system.phi``)."""
        return self.phi_box

    @property
    def intervals(self) -> int:
        """Whole intervals of ``run.interval`` in ``run.collisions_per_particle`` (measured)."""
        return int(self.collisions_per_particle // self.interval)

    def geometry(self) -> tuple[Any, Any]:
        """(Box, tuple of intruder shapes) of :mod:`drivengas.geometry`."""
        return Box(*self.box), tuple(spec.to_geometry() for spec in self.intruders)

    def to_dict(self) -> dict[str, Any]:
        """Nested mapping with the sections of the TOML file (None values left out)."""
        system: dict[str, Any] = {
            # only in 3D: a 2D configuration keeps the TOML (and so the sweep
            # hashes and seeds derived from it) of one without the key
            **({"dimensions": self.dimensions} if self.dimensions != 2 else {}),
            "n_particles": self.n_particles,
            "box": list(self.box) if len(set(self.box)) > 1 else self.box[0],
            "alpha": self.alpha,
            "alpha_wall": self.alpha_wall,
            "temperature": self.temperature,
        }
        bath: dict[str, Any] = {"dt": self.dt, "remove_mean_kick": self.remove_mean_kick}
        if self.noise is not None:
            bath["noise"] = self.noise
        return {
            "system": system,
            "bath": bath,
            "run": {
                "collisions_per_particle": self.collisions_per_particle,
                "equilibration": self.equilibration,
                "interval": self.interval,
                "seed": self.seed,
                "sample_every": self.sample_every,
                "structure_every": self.structure_every,
                "structure_k_max": self.structure_k_max,
                "checkpoint_minutes": self.checkpoint_minutes,
                # only when set: a run without frames keeps the TOML (and so the sweep
                # hashes and seeds derived from it) of a configuration without the key
                **({"snapshot_every": self.snapshot_every} if self.snapshot_every else {}),
            },
            "intruders": [spec.to_dict() for spec in self.intruders],
        }

    def to_toml(self) -> str:
        """TOML text that :func:`load_config` reads back to an equal Config.

        Complete: every key is written with its value (result files and
        checkpoints store this), ``run.snapshot_every`` only when it is not 0;
        :func:`template_toml` writes the keys that follow another one as
        comments instead.
        """
        return tomli_w.dumps(self.to_dict())


def _lookup(data: Mapping[str, Any], path: str) -> tuple[bool, Any]:
    node: Any = data
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _check_number(key: Key, value: Any, label: str | None = None) -> float:
    name = label or key.path
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{name} = {value!r} must be a number ({key.unit})")
    # an int is compared as it is: as a float, one above 2^53 is rounded (2^63 - 1 to 2^63)
    ok = isinstance(value, int) or math.isfinite(value)
    if ok and key.low is not None:
        ok = value >= key.low if key.closed_low else value > key.low
    if ok and key.high is not None:
        ok = value <= key.high if key.closed_high else value < key.high
    if not ok:
        raise ConfigError(
            f"{name} = {value if isinstance(value, int) else f'{value:g}'} is outside the "
            f"allowed range {key.range_text()}"
        )
    return float(value)


def _parse_value(key: Key, value: Any) -> Any:
    if key.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key.path} = {value!r} must be an integer")
        _check_number(key, value)
        return value  # not the float: an integer above 2^53 (a sweep's seed) would be rounded
    if key.kind == "float":
        return _check_number(key, value)
    if key.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{key.path} = {value!r} must be true or false")
        return value
    if key.kind == "box":
        return _parse_box(key, value, 2)
    if key.kind == "intruders":
        return _parse_intruders(value)
    raise AssertionError(key.kind)


def _parse_box(key: Key, value: Any, dimensions: int) -> tuple[float, ...]:
    """The sides of ``system.box`` in ``dimensions`` (a number: a square or a cube)."""
    sides = value if isinstance(value, list | tuple) else [value] * dimensions
    if len(sides) != dimensions:
        if dimensions == 2:
            extra = "; three sides need system.dimensions = 3" if len(sides) == 3 else ""
            raise ConfigError(f"{key.path} = {value!r} must be L or [Lx, Ly] (in R){extra}")
        raise ConfigError(
            f"{key.path} = {value!r} must be L or [Lx, Ly, Lz] (in R) for system.dimensions = 3"
        )
    indexed = isinstance(value, list | tuple)  # a side of a list is named by its index
    return tuple(
        _check_number(key, s, f"{key.path}[{i}]" if indexed else None) for i, s in enumerate(sides)
    )


_INTRUDER_FIELDS = {
    "disk": {"shape", "x", "y", "radius"},
    "ellipse": {"shape", "x", "y", "a", "b", "theta"},
    "sphere": {"shape", "x", "y", "z", "radius"},
}
_POSITIVE = Key("", "float", None, "R", "", 0.0, None, closed_low=False)
_ANY = Key("", "float", None, "R", "")
_ANGLE = Key("", "float", None, "degrees", "")
_INTRUDERS_FORM = "one per intruder ([[intruders]] in a file, intruders=[{...}] with --set)"


def _parse_intruders(value: Any, dimensions: int = 2) -> tuple[IntruderSpec, ...]:
    if isinstance(value, Mapping):
        raise ConfigError(
            f"intruders = {value!r} is one table: intruders are an array of tables, "
            + _INTRUDERS_FORM
        )
    if not isinstance(value, list | tuple):
        raise ConfigError(f"intruders = {value!r} must be an array of tables, {_INTRUDERS_FORM}")
    allowed = shapes_for(dimensions)
    specs = []
    for i, table in enumerate(value):
        where = f"intruders[{i}]"
        if not isinstance(table, Mapping):
            raise ConfigError(f"{where} = {table!r} must be a table")
        shape = table.get("shape", "disk" if dimensions == 2 else "sphere")
        if shape not in _INTRUDER_FIELDS:
            raise ConfigError(f"{where}.shape = {shape!r} is not one of disk, ellipse, sphere")
        if shape not in allowed:
            raise ConfigError(
                f"{where}.shape = {shape!r}: a box of system.dimensions = {dimensions} holds "
                f"intruders of shape {', '.join(allowed)}"
            )
        unknown = sorted(set(table) - _INTRUDER_FIELDS[shape])
        if unknown:
            allowed_keys = ", ".join(sorted(_INTRUDER_FIELDS[shape]))
            need = (
                ": a z coordinate needs system.dimensions = 3"
                if unknown[0] == "z" and dimensions == 2
                else ""
            )
            raise ConfigError(
                f"{where}.{unknown[0]} is not a key of a {shape} ({allowed_keys}){need}"
            )
        needed = {"disk": ("radius",), "ellipse": ("a", "b"), "sphere": ("z", "radius")}[shape]
        for name in ("x", "y", *needed):
            if name not in table:
                raise ConfigError(f"{where}.{name} is missing ({shape} intruders need it)")
        x = _check_number(_ANY, table["x"], f"{where}.x")
        y = _check_number(_ANY, table["y"], f"{where}.y")
        if shape in ("disk", "sphere"):
            radius = _check_number(_POSITIVE, table["radius"], f"{where}.radius")
            if shape == "disk":
                specs.append(IntruderSpec("disk", x, y, radius=radius))
            else:
                z = _check_number(_ANY, table["z"], f"{where}.z")
                specs.append(IntruderSpec("sphere", x, y, radius=radius, z=z))
        else:
            a = _check_number(_POSITIVE, table["a"], f"{where}.a")
            b = _check_number(_POSITIVE, table["b"], f"{where}.b")
            if b > a:
                raise ConfigError(
                    f"{where}.b = {b:g} must be <= a = {a:g} (a is the semi-major axis)"
                )
            theta = _check_number(_ANGLE, table.get("theta", 0.0), f"{where}.theta")
            specs.append(IntruderSpec("ellipse", x, y, a=a, b=b, theta=theta))
    return tuple(specs)


def _reject_unknown(data: Mapping[str, Any]) -> None:
    for section, content in data.items():
        if section == "intruders":
            continue
        if section not in SECTIONS:
            raise ConfigError(
                f"[{section}] is not a configuration section "
                f"(sections: {', '.join(SECTIONS)}, intruders)"
            )
        if not isinstance(content, Mapping):
            raise ConfigError(f"{section} = {content!r} must be a table")
        for name in content:
            if f"{section}.{name}" not in KEY_BY_PATH:
                known = ", ".join(k.path for k in KEYS if k.path.startswith(section + "."))
                raise ConfigError(f"{section}.{name} is not a configuration key (known: {known})")


def config_from_mapping(data: Mapping[str, Any]) -> Config:
    """Validate a nested mapping (parsed TOML) into a :class:`Config`; defaults fill the rest."""
    _reject_unknown(data)
    present, raw = _lookup(data, "system.dimensions")
    dimensions = _parse_value(KEY_BY_PATH["system.dimensions"], raw if present else 2)
    values: dict[str, Any] = {"system.dimensions": dimensions}
    given: dict[str, bool] = {}
    for key in KEYS:
        if key.path == "system.dimensions":
            continue
        present, raw = _lookup(data, key.path)
        given[key.path] = present
        if not present:
            raw = key.default_3d if dimensions == 3 and key.default_3d is not None else key.default
        if raw is None:
            values[key.path] = None
        elif key.kind == "box":
            values[key.path] = _parse_box(key, raw, dimensions)
        elif key.kind == "intruders":
            values[key.path] = _parse_intruders(raw, dimensions)
        else:
            values[key.path] = _parse_value(key, raw)
    box = values["system.box"]
    phi = values["system.phi"]
    n_given, _ = _lookup(data, "system.n_particles")
    if phi is not None and n_given:
        raise ConfigError("give system.n_particles or system.phi, not both")
    n = values["system.n_particles"]
    if phi is not None:
        if dimensions == 3:
            if phi > MAX_GAS_ETA:
                raise ConfigError(
                    f"system.phi = {phi:g} is above {MAX_GAS_ETA:g}, the densest hard-sphere "
                    "fluid a simulation starts from (spheres freeze at 0.494, Hoover & Ree 1968)"
                )
            n = max(1, round(phi * math.prod(box) / (4.0 / 3.0 * math.pi)))
        else:
            n = max(1, round(phi * box[0] * box[1] / math.pi))
    intruders = values["intruders"]
    alpha = values["system.alpha"]
    config = Config(
        n_particles=int(n),
        box=box,
        alpha=alpha,
        alpha_wall=alpha if values["system.alpha_wall"] is None else values["system.alpha_wall"],
        temperature=values["system.temperature"],
        noise=values["bath.noise"],
        dt=values["bath.dt"],
        remove_mean_kick=values["bath.remove_mean_kick"],
        intruders=intruders,
        collisions_per_particle=values["run.collisions_per_particle"],
        equilibration=values["run.equilibration"],
        interval=values["run.interval"],
        seed=values["run.seed"],
        sample_every=values["run.sample_every"],
        structure_every=values["run.structure_every"],
        structure_k_max=values["run.structure_k_max"],
        checkpoint_minutes=values["run.checkpoint_minutes"],
        phi_requested=phi,
        snapshot_every=values["run.snapshot_every"],
        dimensions=dimensions,
    )
    return _check_geometry(config)


def _check_geometry(config: Config) -> Config:
    """Check the intruders against the box and the gas's density; return the config.

    ``system.phi`` sets N = round(phi Lx Ly / (pi R^2)), and the rounding
    alone may put the gas a fraction of a disk over
    :data:`~drivengas.geometry.MAX_GAS_PHI` (phi = 0.70 without intruders
    gives 8913 disks in a box of 200 R, gas fraction 0.700025).  A
    requested phi whose gas fraction is within the limit is then given the
    largest N that is (:func:`~drivengas.geometry.max_gas_disks`), as
    :class:`~drivengas.md.simulation.Simulation` does for its own ``phi``.
    """
    d = config.dimensions
    for i, spec in enumerate(config.intruders):
        for coord, side in zip(("x", "y", "z"), config.box, strict=False):
            value = getattr(spec, coord)
            if not 0.0 <= value < side:
                raise ConfigError(
                    f"intruders[{i}].{coord} = {value:g} is outside the box [0, {side:g}) "
                    "(changing system.box? set the intruders too)"
                )
    box, shapes = config.geometry()
    try:
        validate_intruders(list(shapes), box)
    except ValueError as err:
        raise ConfigError(f"intruders: {err}") from None
    free = box.measure - sum(shape.measure for shape in shapes)
    n_max = max_gas_particles(free, d)
    limit = max_gas_fraction(d)
    requested = config.phi_requested
    if (
        requested is not None
        and config.n_particles > n_max
        and requested * box.measure / free <= limit
    ):
        config = replace(config, n_particles=max(1, n_max))
    phi_gas = gas_area_fraction(config.n_particles, box, shapes)
    if phi_gas > limit:
        given = (
            f"system.phi = {config.phi_requested:g}"
            if config.phi_requested is not None
            else f"system.n_particles = {config.n_particles}"
        )
        if d == 2:
            raise ConfigError(
                f"{given} puts the gas at area fraction {phi_gas:.4f} outside the intruders, "
                f"above {MAX_GAS_PHI:g}, the densest fluid a simulation can start from "
                f"(at most {n_max} disks in this box)"
            )
        raise ConfigError(
            f"{given} puts the gas at volume fraction {phi_gas:.4f} outside the intruders, "
            f"above {MAX_GAS_ETA:g}, the densest hard-sphere fluid a simulation can start "
            f"from (spheres freeze at 0.494, Hoover & Ree 1968; at most {n_max} spheres in "
            "this box)"
        )
    if config.interval < config.sample_every:
        raise ConfigError(
            f"run.interval = {config.interval:g} is shorter than run.sample_every = "
            f"{config.sample_every:g}: an interval is a whole number of steps"
        )
    if config.interval > config.collisions_per_particle:
        raise ConfigError(
            f"run.interval = {config.interval:g} is longer than run.collisions_per_particle = "
            f"{config.collisions_per_particle:g}: no force sample would be complete"
        )
    if config.snapshot_every > config.collisions_per_particle:
        raise ConfigError(
            f"run.snapshot_every = {config.snapshot_every:g} is longer than "
            f"run.collisions_per_particle = {config.collisions_per_particle:g}: the run "
            "would write no frame (0 writes none)"
        )
    if 0 < config.snapshot_every < config.sample_every:
        raise ConfigError(
            f"run.snapshot_every = {config.snapshot_every:g} is shorter than run.sample_every = "
            f"{config.sample_every:g}: frames are written at the end of a step (0 writes none)"
        )
    return config


def parse_assignment(text: str) -> tuple[str, Any]:
    """``section.key=value`` with the value read as TOML (``--set intruders=[]``)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} must look like section.key=value")
    path, raw = (part.strip() for part in text.split("=", 1))
    if path not in KEY_BY_PATH:
        raise ConfigError(
            f"--set {path} is not a configuration key (known: {', '.join(KEY_BY_PATH)})"
        )
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        raise ConfigError(f"--set {path}={raw}: {raw!r} is not a TOML value") from None
    return path, value


def set_key(data: dict[str, Any], path: str, value: Any) -> None:
    """Set configuration key ``path`` (``section.key`` or ``intruders``) in a nested mapping.

    Setting ``system.phi`` drops ``system.n_particles`` and the other way
    round: the later setting wins, as on the command line.
    """
    parts = path.split(".")
    if len(parts) == 1:
        data[parts[0]] = value
        return
    section = dict(data.get(parts[0], {}))
    section[parts[1]] = value
    if parts[1] == "phi":
        section.pop("n_particles", None)
    if parts[1] == "n_particles":
        section.pop("phi", None)
    data[parts[0]] = section


def apply_assignments(data: Mapping[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``section.key=value`` of ``assignments`` set."""
    out: dict[str, Any] = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for text in assignments:
        set_key(out, *parse_assignment(text))
    return out


def read_toml(path: str | Path, what: str = "configuration file") -> dict[str, Any]:
    """The tables of the TOML file ``path``.

    Raises :class:`ConfigError` naming ``what``, the path and the reason
    when the file is missing, a directory, unreadable, not UTF-8 text
    (TOML's encoding) or not valid TOML.
    """
    name = f"{what} {str(path)!r}"
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{name} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{name} is a directory, not a TOML file") from None
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{name} is not a TOML file: byte {err.start} is not UTF-8 text"
        ) from None
    except OSError as err:
        raise ConfigError(f"{name} cannot be read ({err.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{name} is not valid TOML: {err}") from None


def load_config(path: str | Path | None = None, assignments: Sequence[str] = ()) -> Config:
    """Read a TOML file (or the defaults, the paper's reference state), apply ``--set`` items."""
    data = {} if path is None else read_toml(path)
    return config_from_mapping(apply_assignments(data, assignments))


def config_of_result(attrs: Mapping[str, Any]) -> Config:
    """The configuration a result was run with, from its attributes (``result.nc``'s ``attrs``).

    Every result file stores its full configuration as TOML (``config_toml``).
    """
    if "config_toml" not in attrs:
        raise ConfigError("the result holds no config_toml attribute: not a drivengas result")
    return config_from_mapping(tomllib.loads(str(attrs["config_toml"])))


TEMPLATE_HEADER = (
    "# drivengas simulate configuration (`drivengas config` explains every key).\n"
    "# A key written as a comment keeps its default, or follows the key in its placeholder:\n"
    "# set it to fix it.\n"
)


def _follows_default(config: Config, key: Key) -> bool:
    """Whether ``config``'s value of ``key`` is the one its default derives from another key."""
    data = config.to_dict()
    section, name = key.path.split(".")
    if name not in data[section]:
        return True
    del data[section][name]
    try:
        rebuilt = config_from_mapping(data)
    except ConfigError:
        return False
    return replace(rebuilt, phi_requested=None) == replace(config, phi_requested=None)


def template_toml(config: Config | None = None) -> str:
    """TOML of ``config`` (default: the defaults) for a user to edit (``drivengas config --toml``).

    As :meth:`Config.to_toml`, except that a key declared to follow another
    (:attr:`Key.follows`) and at the value it follows is written as a
    comment, ``# alpha_wall = <alpha>``: read back, it still follows, so
    that editing ``alpha`` alone moves ``alpha_wall`` too.  A key that
    :meth:`Config.to_toml` leaves out at its default (``dimensions``,
    ``snapshot_every``) is written as a comment with that default, so that
    the template names every key.  Reads back to an equal Config.
    """
    config = load_config() if config is None else config
    data = config.to_dict()
    parts = [TEMPLATE_HEADER]
    if not data["intruders"]:  # a top-level key goes before the first table
        parts.append("intruders = []\n")
    for section in SECTIONS:
        lines = [f"[{section}]"]
        for key in KEYS:
            owner, _, name = key.path.partition(".")
            if owner != section:
                continue
            if key.follows and _follows_default(config, key):
                lines.append(f"# {name} = {key.placeholder()}  (follows {key.follows} unless set)")
            elif name in data[section]:
                lines.append(tomli_w.dumps({name: data[section][name]}).strip())
            elif key.default is not None:  # left out of to_toml at its default: shown, as a comment
                lines.append(f"# {tomli_w.dumps({name: key.default}).strip()}  (the default)")
        parts.append("\n".join(lines) + "\n")
    for table in data["intruders"]:
        parts.append("[[intruders]]\n" + tomli_w.dumps(table))
    return "\n".join(parts)


def describe_keys(wrap: Callable[[str], str] = str) -> str:
    """A plain-text table of every key with its unit, default, range and meaning."""
    lines = []
    for key in KEYS:
        lines.append(
            f"{key.path}  [{key.unit or '-'}]  default {key.default_text()}  "
            f"allowed {key.allowed_text()}\n    {wrap(key.doc)}"
        )
    return "\n".join(lines)
