"""Vehicles as data: model folders found by name.

A vehicle is a folder, Menagerie-style, holding its MJCF, its assets and a ``vehicle.toml``
that declares what the code needs to know about it: name and one-line description, the MJCF
file, the hull mesh, the body the hydrodynamics act on, its joints and actuators (each input
with its meaning and unit), and every coefficient of :class:`auv_mj.params.VehicleParams`
with its value and its source. ``models/remus100/vehicle.toml`` is the reference layout::

    name = "remus100"
    description = "..."
    mjcf = "remus100.xml"                   # paths relative to the folder
    hull_mesh = "assets/remus100_hull.obj"  # optional
    body = "hull"
    joints = ["x", "y", "yaw"]              # the MJCF's joints, in order

    [[actuators]]                           # the MJCF's actuators, in order (= ctrl)
    name = "surge"
    meaning = "surge force tau_u along body x (eq. (2))"
    unit = "N"

    [coefficients]                          # every field of VehicleParams, nothing else
    m = { value = 30.58, source = "seed paper Sec. 6; ..." }

A *variant* is a folder whose ``vehicle.toml`` names another vehicle folder in ``variant_of``
and gives only ``name``, ``description`` and, in ``[hydrodynamics]``, the coefficients it
changes (each with its value and source): it flies the other's MJCF, mesh, joints, actuators
and nominal model, with the other's coefficients where it gives none (e.g.
``models/remus100_6dof_crossflow/``)::

    name = "remus100_6dof_crossflow"
    description = "..."
    variant_of = "../remus100_6dof"
    [hydrodynamics]
    Y_vv = { value = -132.14, source = "..." }

Every ``models/*/vehicle.toml`` (under :func:`auv_mj.paths.models_dir`) is registered on
first use; :func:`register` adds a user's own folder from the Python API. :func:`get` finds
one by name, :func:`names` lists them. Pure: reading a vehicle never imports MuJoCo; that
its MJCF compiles and matches the declaration is checked by :meth:`auv_mj.plant.Plant.load`
and, for every registered vehicle, by ``tests/test_vehicles.py``.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from auv_mj.params import VehicleParams, coefficients_from_table, read_toml
from auv_mj.params6 import SixDofParams
from auv_mj.paths import models_dir
from auv_mj.textio import suggest

FILENAME = "vehicle.toml"
"""The declaration file every vehicle folder holds."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*\Z")

# key: (type, required, what it must be), for the messages
_KEYS: dict[str, tuple[type, bool, str]] = {
    "name": (str, True, "a string (letters, digits, '_', '.', '-')"),
    "description": (str, True, "a one-line string"),
    "mjcf": (str, True, "a path to the MJCF file, relative to the folder"),
    "hull_mesh": (str, False, "a path to the hull mesh, relative to the folder"),
    "body": (str, True, "the name of the MJCF body the hydrodynamics act on"),
    "joints": (list, True, "a list of the MJCF's joint names, in order"),
    "actuators": (list, True, "an array of tables [[actuators]] with name, meaning, unit"),
    "coefficients": (dict, False, "a table of every VehicleParams coefficient"),
    "nominal": (str, False, "the folder (relative) of a vehicle whose [coefficients] to use"),
    "hydrodynamics": (dict, False, "a table of every 6-DOF coefficient (auv_mj.params6)"),
    "variant_of": (str, False, "the folder (relative) of a 6-DOF vehicle this one varies"),
}
_VARIANT_KEYS = ("name", "description", "variant_of", "hydrodynamics")
"""The keys a variant may give: the rest is its ``variant_of`` vehicle's."""
_ACTUATOR_KEYS = {
    "name": "the MJCF actuator's name",
    "meaning": "what the input is physically (e.g. 'surge force along body x')",
    "unit": "the input's unit (e.g. 'N', 'N m')",
}


@dataclass(frozen=True)
class Actuator:
    """One input of a vehicle: the MJCF actuator ``name``, what it is, and its unit."""

    name: str
    meaning: str
    unit: str


@dataclass(frozen=True)
class Vehicle:
    """A vehicle's declaration (its ``vehicle.toml``), with absolute paths.

    Attributes:
        name: registry name.
        description: one line.
        folder: the model folder.
        mjcf: the MJCF file.
        hull_mesh: the hull mesh file (for the recording), or None.
        body: the MJCF body the hydrodynamics act on.
        joints: the MJCF's joint names, in order.
        actuators: the inputs, in the MJCF's order (= ``ctrl``, = ``Plant.set_input``).
        params: the coefficients (:class:`auv_mj.params.VehicleParams`): the plant's for a
            planar vehicle; for a 6-DOF one, the horizontal-plane model a planar controller
            is designed on (its ``nominal`` vehicle's).
        sources: coefficient name -> where its number comes from.
        hydrodynamics: the 6-DOF coefficients (:class:`auv_mj.params6.SixDofParams`) of a
            vehicle whose plant is the 6-DOF model (:mod:`auv_mj.hydro6`), else None.
        hydro_sources: their sources.
    """

    name: str
    description: str
    folder: Path
    mjcf: Path
    hull_mesh: Path | None
    body: str
    joints: tuple[str, ...]
    actuators: tuple[Actuator, ...]
    params: VehicleParams
    sources: Mapping[str, str] = field(default_factory=dict, hash=False, repr=False)
    hydrodynamics: SixDofParams | None = None
    hydro_sources: Mapping[str, str] = field(default_factory=dict, hash=False, repr=False)

    @property
    def six_dof(self) -> bool:
        """True for a vehicle whose plant is the 6-DOF model (it has ``[hydrodynamics]``)."""
        return self.hydrodynamics is not None

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actuators)

    @property
    def toml(self) -> Path:
        """The ``vehicle.toml`` this was read from."""
        return self.folder / FILENAME


# --- reading and validating a vehicle.toml ------------------------------------------------------


def _names_list(value: list, where: Path, key: str) -> tuple[str, ...]:
    if not value:
        raise ValueError(f"{where}: {key} must not be empty")
    for i, item in enumerate(value):
        if not isinstance(item, str) or not item:
            raise ValueError(f"{where}: {key}[{i}] must be a non-empty string, got {item!r}")
    if len(set(value)) != len(value):
        dup = next(n for n in value if value.count(n) > 1)
        raise ValueError(f"{where}: {key} names '{dup}' twice")
    return tuple(value)


def _actuators(value: list, where: Path) -> tuple[Actuator, ...]:
    if not value:
        raise ValueError(f"{where}: actuators must not be empty (declare each with [[actuators]])")
    out = []
    for i, entry in enumerate(value):
        at = f"actuators[{i}]"
        if not isinstance(entry, Mapping):
            raise ValueError(
                f"{where}: {at} must be a table with {', '.join(_ACTUATOR_KEYS)} "
                f"(write it as [[actuators]]), got {entry!r}"
            )
        for key in entry:
            if key not in _ACTUATOR_KEYS:
                raise ValueError(
                    f"{where}: {at} has unknown key '{key}'{suggest(key, _ACTUATOR_KEYS)}; "
                    f"allowed: {', '.join(_ACTUATOR_KEYS)}"
                )
        for key, what in _ACTUATOR_KEYS.items():
            if key not in entry:
                raise ValueError(f"{where}: {at} is missing '{key}' ({what})")
            if not isinstance(entry[key], str) or not entry[key].strip():
                raise ValueError(
                    f"{where}: {at}.{key} must be a non-empty string ({what}), got {entry[key]!r}"
                )
        out.append(Actuator(entry["name"], entry["meaning"], entry["unit"]))
    _names_list([a.name for a in out], where, "actuators' name")
    return tuple(out)


def _file(folder: Path, value: str, where: Path, key: str) -> Path:
    path = (folder / value).resolve()
    if not path.is_file():
        raise ValueError(f"{where}: {key} = {value!r}: no such file {path}")
    return path


MAX_NOMINAL_CHAIN = 8
"""Longest chain of ``nominal`` folders (a 6-DOF vehicle names one planar one: 1)."""


def from_folder(folder: str | Path, _chain: tuple[Path, ...] = ()) -> Vehicle:
    """Read and validate ``<folder>/vehicle.toml`` (or the file itself, if given).

    Raises ValueError naming the file and the key: a missing or unknown key, a value of the
    wrong type, a file that is not there, coefficients that are missing, unknown or
    non-physical. Registers nothing.
    """
    path = Path(folder).resolve()
    if path.is_dir():
        path = path / FILENAME
    folder = path.parent
    if not path.is_file():
        raise ValueError(f"{path}: no such file (a vehicle folder holds a {FILENAME})")
    table = read_toml(path)
    for key in table:
        if key not in _KEYS:
            raise ValueError(
                f"{path}: unknown key '{key}'{suggest(key, _KEYS)}; allowed: {', '.join(_KEYS)}"
            )
    if "variant_of" in table:
        return _variant(table, path)
    for key, (kind, required, what) in _KEYS.items():
        if key not in table:
            if required:
                raise ValueError(f"{path}: missing key '{key}' ({what})")
            continue
        if not isinstance(table[key], kind):
            raise ValueError(f"{path}: {key} must be {what}, got {table[key]!r}")
    _check_name_and_description(table, path)
    if not table["body"].strip():
        raise ValueError(f"{path}: body must not be empty")
    if ("coefficients" in table) == ("nominal" in table):
        raise ValueError(
            f"{path}: give exactly one of 'coefficients' ({_KEYS['coefficients'][2]}) and "
            f"'nominal' ({_KEYS['nominal'][2]})"
        )
    if "coefficients" in table:
        params, sources = coefficients_from_table(table["coefficients"], path)
    else:
        nominal = (folder / table["nominal"]).resolve()
        if nominal == folder:
            raise ValueError(f"{path}: nominal must name another vehicle folder")
        chain = (*_chain, folder)
        if nominal in chain or len(chain) > MAX_NOMINAL_CHAIN:
            raise ValueError(
                f"{path}: nominal = {table['nominal']!r}: the nominal folders form a loop or a "
                f"chain longer than {MAX_NOMINAL_CHAIN} ({' -> '.join(str(c) for c in chain)} "
                f"-> {nominal}); a nominal folder must give its own [coefficients]"
            )
        try:
            other = from_folder(nominal, chain)
        except ValueError as exc:
            raise ValueError(f"{path}: nominal = {table['nominal']!r}: {exc}") from None
        params, sources = other.params, dict(other.sources)
    hydro, hydro_sources = None, {}
    if "hydrodynamics" in table:
        hydro, hydro_sources = coefficients_from_table(
            table["hydrodynamics"], path, SixDofParams, "hydrodynamics"
        )
    return Vehicle(
        name=table["name"],
        description=table["description"],
        folder=folder,
        mjcf=_file(folder, table["mjcf"], path, "mjcf"),
        hull_mesh=(
            _file(folder, table["hull_mesh"], path, "hull_mesh") if "hull_mesh" in table else None
        ),
        body=table["body"],
        joints=_names_list(table["joints"], path, "joints"),
        actuators=_actuators(table["actuators"], path),
        params=params,
        sources=MappingProxyType(dict(sources)),
        hydrodynamics=hydro,
        hydro_sources=MappingProxyType(dict(hydro_sources)),
    )


def _check_name_and_description(table: Mapping, path: Path) -> None:
    name = table["name"]
    if not _NAME.match(name):
        raise ValueError(f"{path}: name must be {_KEYS['name'][2]}, got {name!r}")
    if not table["description"].strip():
        raise ValueError(f"{path}: description must not be empty")


def _variant(table: Mapping, path: Path) -> Vehicle:
    """The vehicle of a variant's ``vehicle.toml``: its ``variant_of`` vehicle with the
    name, description and the ``[hydrodynamics]`` coefficients it gives."""
    for key in table:
        if key not in _VARIANT_KEYS:
            raise ValueError(
                f"{path}: '{key}' is not allowed in a variant (it is the variant_of vehicle's); "
                f"a variant gives: {', '.join(_VARIANT_KEYS)}"
            )
    for key in _VARIANT_KEYS:
        kind, _, what = _KEYS[key]
        if key not in table:
            if key != "hydrodynamics":
                raise ValueError(f"{path}: missing key '{key}' ({what})")
            continue
        if not isinstance(table[key], kind):
            raise ValueError(f"{path}: {key} must be {what}, got {table[key]!r}")
    _check_name_and_description(table, path)
    base_folder = (path.parent / table["variant_of"]).resolve()
    if base_folder == path.parent:
        raise ValueError(f"{path}: variant_of must name another vehicle folder")
    try:
        base = from_folder(base_folder)
    except ValueError as exc:
        raise ValueError(f"{path}: variant_of = {table['variant_of']!r}: {exc}") from None
    if base.hydrodynamics is None:
        raise ValueError(
            f"{path}: variant_of = {table['variant_of']!r} is not a 6-DOF vehicle (it has no "
            "[hydrodynamics] to vary)"
        )
    own = table.get("hydrodynamics", {})
    merged = {
        n: own.get(n, {"value": getattr(base.hydrodynamics, n), "source": s})
        for n, s in base.hydro_sources.items()
    }
    merged.update((n, e) for n, e in own.items() if n not in merged)  # unknown: reported below
    hydro, hydro_sources = coefficients_from_table(merged, path, SixDofParams, "hydrodynamics")
    return dataclasses.replace(
        base,
        name=table["name"],
        description=table["description"],
        folder=path.parent,
        hydrodynamics=hydro,
        hydro_sources=MappingProxyType(dict(hydro_sources)),
    )


# --- the registry -------------------------------------------------------------------------------

_registry: dict[str, Vehicle] = {}
_broken: dict[str, str] = {}  # folder name -> why its vehicle.toml was not registered
_discovered = False


def _discover() -> None:
    """Register every ``models/*/vehicle.toml`` once (the built-in vehicles)."""
    global _discovered
    if _discovered:
        return
    found: dict[str, Vehicle] = {}
    for toml in sorted(models_dir().glob(f"*/{FILENAME}")):
        try:
            vehicle = from_folder(toml)
        except ValueError as exc:  # one broken folder: named when a vehicle is not found
            _broken[toml.parent.name] = " ".join(str(exc).split())
            continue
        if vehicle.name in found:
            raise ValueError(
                f"{toml}: vehicle name '{vehicle.name}' is already taken by "
                f"{found[vehicle.name].toml}"
            )
        found[vehicle.name] = vehicle
    for name, vehicle in found.items():
        _registry.setdefault(name, vehicle)
    _discovered = True


def register(vehicle: Vehicle | str | Path, *, replace: bool = False) -> Vehicle:
    """Add a vehicle to the registry: a :class:`Vehicle`, or a model folder (or its
    ``vehicle.toml``) to read with :func:`from_folder`. Returns the registered vehicle.

    A name already taken by a different vehicle raises ValueError unless ``replace=True``;
    registering an equal vehicle again is a no-op.
    """
    _discover()
    if not isinstance(vehicle, Vehicle):
        vehicle = from_folder(vehicle)
    old = _registry.get(vehicle.name)
    if old is not None and old != vehicle and not replace:
        raise ValueError(
            f"vehicle name '{vehicle.name}' is already registered (from {old.toml}); "
            "pass replace=True to replace it"
        )
    _registry[vehicle.name] = vehicle
    return vehicle


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (a no-op if it is not there)."""
    _discover()
    _registry.pop(name, None)


def names() -> tuple[str, ...]:
    """The registered vehicles' names, sorted."""
    _discover()
    return tuple(sorted(_registry))


def get(name: str) -> Vehicle:
    """The registered vehicle called ``name``; ValueError naming the allowed names if none."""
    _discover()
    vehicle = _registry.get(name) if isinstance(name, str) else None
    if vehicle is None:
        known = names()
        hint = suggest(name, known) if isinstance(name, str) else ""
        broken = _broken.get(name) if isinstance(name, str) else None
        if broken is not None:
            raise ValueError(f"vehicle folder {name!r} is not usable: {broken}")
        skipped = f"; not usable: {', '.join(sorted(_broken))}" if _broken else ""
        raise ValueError(
            f"unknown vehicle {name!r}{hint}; registered vehicles: {', '.join(known)}{skipped} "
            "(add your own with auv_mj.vehicles.register(<model folder>))"
        )
    return vehicle


def resolve(vehicle: Vehicle | str) -> Vehicle:
    """``vehicle`` itself if it is a :class:`Vehicle`, else :func:`get` of the name."""
    return vehicle if isinstance(vehicle, Vehicle) else get(vehicle)
