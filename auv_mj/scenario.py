"""Scenarios: TOML files describing one run, validated, overridable by dotted keys.

A scenario is a nested table whose every key has a default here (:data:`DEFAULTS`). A file
gives what differs; ``--set section.key=value`` overrides any field; :func:`resolve` checks
every key (unknown keys get the nearest valid name as a suggestion), every type and every
range, and returns a :class:`Scenario` whose :meth:`Scenario.to_toml` writes the fully
resolved table, which reproduces the run exactly. The keys are documented in
``docs/scenarios.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from auv_mj import controllers, currents, inputs, vehicles
from auv_mj.controllers.base import ControlContext, Controller, ParamError
from auv_mj.controllers.depth import ALLOCATIONS, DepthParams
from auv_mj.disturbances import DisturbanceParams
from auv_mj.integrators import ENGINES, INTEGRATOR_NAMES
from auv_mj.params import REMUS100, VehicleParams
from auv_mj.params6 import SixDofParams
from auv_mj.textio import NAME, dumps_toml, split_assignment, suggest
from auv_mj.trajectories import TRAJECTORIES


class ScenarioError(ValueError):
    """A scenario field is missing, unknown, of the wrong type or out of range."""


MAX_STEPS = 10**8
"""Most physics steps one run may take (t_end / timestep): 10^8 steps are about 1.5 h of wall
time; a larger count is a typo (e.g. a timestep of 1e-9 s), refused before anything starts."""

MAX_NOISE_SAMPLES = 2 * 10**6
"""Most white-noise samples (t_end / disturbance.noise_sample_time) one run may draw: the
noise of eq. (40) is drawn up front (:class:`auv_mj.disturbances.Disturbance`), about 150 bytes
a sample, so this caps it near 300 MB (t_end <= 2e5 s at the default Ts = 0.1 s)."""

MAX_COORDINATE = 1e9
"""Largest |x|, |y| (m) or |psi| (rad) of an initial pose: MuJoCo treats 1e10 as unstable."""


DEFAULT_KIND = "ct"
DEFAULT_VEHICLE = "remus100"
DEFAULT_CURRENT = "none"

DEFAULTS: dict[str, Any] = {
    "name": "scenario",
    "description": "",
    "trajectory": "trajectory1",
    "t_end": 200.0 * math.pi,
    "initial": {"pose": [0.0, -2.0, 0.0], "velocity": [0.2, 0.0, 0.0]},
    "controller": {"kind": DEFAULT_KIND, **controllers.get(DEFAULT_KIND).keys()},
    "actuators": {"tau_u_max": 30.0, "tau_r_max": 30.0, "clamp": False},
    "disturbance": {
        f.name: list(f.default) if isinstance(f.default, tuple) else f.default
        for f in fields(DisturbanceParams)
    },
    "simulation": {
        "timestep": 0.005,
        "integrator": "euler",
        "log_interval": 0.05,
        "engine": "native",
    },
    "vehicle": {
        "model": DEFAULT_VEHICLE,
        **dataclasses.asdict(vehicles.get(DEFAULT_VEHICLE).params),
    },
    "current": {"kind": DEFAULT_CURRENT},
}
"""Every key a scenario may hold, with its default (the paper's Case 1 where it has one).
``[controller]`` holds ``kind`` and the keys the chosen controller declares
(:meth:`auv_mj.controllers.Controller.keys`); shown here for the default kind. ``[current]``
holds ``kind`` (default ``none``: still water, the paper's model) and the keys that kind
declares (:mod:`auv_mj.currents`, ``docs/currents.md``)."""


def defaults_for(
    kind: str,
    base_dir: str | Path | None = None,
    model: str = DEFAULT_VEHICLE,
    current: str = DEFAULT_CURRENT,
) -> dict[str, Any]:
    """:data:`DEFAULTS` with the ``[controller]`` table of ``kind``, the ``[vehicle]``
    coefficients of vehicle ``model`` (:mod:`auv_mj.vehicles`) and the ``[current]`` keys of
    current kind ``current`` (:mod:`auv_mj.currents`)."""
    canonical, cls = controllers.resolve(kind, base_dir)
    table = _copied(DEFAULTS)
    table["controller"] = {"kind": canonical, **cls.keys()}
    table["vehicle"] = {"model": model, **dataclasses.asdict(vehicles.get(model).params)}
    table["current"] = {"kind": current, **_copied(dict(currents.get(current).keys))}
    six = vehicles.get(model).hydrodynamics
    if six is not None:  # a 6-DOF vehicle: its autopilot and allocation, its plant's numbers
        table["six_dof"] = {"allocation": "fins", **dataclasses.asdict(DepthParams())}
        table["hydrodynamics"] = dataclasses.asdict(six)
    return table


def _copied(value: Any) -> Any:
    """A copy of a TOML value: its tables and arrays new, its scalars (immutable) shared;
    what ``copy.deepcopy`` gives for these types, several times faster (a sweep resolves
    every run)."""
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copied(v) for v in value]
    return value


def builtin_names() -> list[str]:
    return sorted(
        p.name.removesuffix(".toml")
        for p in resources.files("auv_mj.scenarios").iterdir()
        if p.name.endswith(".toml")
    )


def builtin_path(name: str) -> Path:
    return Path(str(resources.files("auv_mj.scenarios").joinpath(f"{name}.toml")))


def _merge(base: dict, update: dict, prefix: str = "") -> None:
    for key, value in update.items():
        dotted = f"{prefix}{key}"
        if key not in base:
            shown = f"'{dotted}'" if dotted.isprintable() else repr(dotted)
            raise ScenarioError(
                f"unknown scenario key {shown}{suggest(key, base)}; "
                f"allowed here: {', '.join(sorted(base))}"
            )
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ScenarioError(f"'{dotted}' must be a table of keys, got {_short(value)}")
            _merge(base[key], value, dotted + ".")
        else:
            base[key] = _check_type(dotted, base[key], value)


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (an error line stays one short line)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 12]}... ({len(text)} chars)"


def _check_text(dotted: str, value: str) -> None:
    """A string value is valid UTF-8 text without NUL bytes (it may become a path, a module
    name, a folder name: the OS refuses a NUL)."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:  # e.g. undecodable bytes of a --set argument
        raise ScenarioError(f"'{dotted}' must be valid text, got {_short(value)}") from None
    if "\0" in value:
        raise ScenarioError(f"'{dotted}' must not hold a NUL byte, got {_short(value)}")


def _check_type(dotted: str, default: Any, value: Any) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"'{dotted}' must be true or false, got {_short(value)}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"'{dotted}' must be an integer, got {_short(value)}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"'{dotted}' must be a number, got {_short(value)}")
        try:
            number = float(value)
        except OverflowError:  # an integer too large for a double
            number = math.inf
        if not math.isfinite(number):
            raise ScenarioError(f"'{dotted}' must be a finite number, got {_short(value)}")
        return number
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ScenarioError(f"'{dotted}' must be a string, got {_short(value)}")
        _check_text(dotted, value)
        return value
    if isinstance(default, list):
        if not isinstance(value, list) or len(value) != len(default):
            raise ScenarioError(
                f"'{dotted}' must be a list of {len(default)} numbers, got {_short(value)}"
            )
        return [
            _check_type(f"{dotted}[{i}]", d, v)
            for i, (d, v) in enumerate(zip(default, value, strict=True))
        ]
    raise AssertionError(f"no type rule for {dotted}")  # pragma: no cover


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"controller.mu=0.02"`` -> ``("controller.mu", 0.02)``: the value read as TOML
    (numbers, true/false, [lists], "strings"), a bare word as a string."""
    try:
        parsed = split_assignment(text)
    except ValueError as exc:  # too deep, too long, too many digits
        raise ScenarioError(str(exc)) from None
    if parsed is None:
        raise ScenarioError(f"--set takes KEY=VALUE (e.g. controller.mu=0.02), got {text!r:.80}")
    return parsed


def _nest(key: str, value: Any) -> dict:
    out: dict = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def load_table(source: str | Path) -> tuple[dict, str]:
    """Read a built-in name (``case1``) or a TOML path; returns (table, scenario name)."""
    text_path = Path(source)
    if isinstance(source, str) and source in builtin_names() and not text_path.exists():
        text_path = builtin_path(source)
    elif not text_path.exists():
        raise ScenarioError(
            f"scenario '{source}' is neither a built-in ({', '.join(builtin_names())}) "
            "nor an existing TOML file"
        )
    if text_path.is_dir():
        hint = (
            f"; to rerun a run folder, pass {text_path / 'scenario.toml'}"
            if (text_path / "scenario.toml").is_file()
            else ""
        )
        raise ScenarioError(f"{text_path}: is a folder, not a TOML file{hint}")
    try:
        table = inputs.parse_toml(inputs.read_text(text_path), str(text_path))
    except inputs.InputFileError as exc:
        raise ScenarioError(str(exc)) from None
    return table, str(table.get("name", text_path.stem))


def source_dir(source: str | Path) -> Path | None:
    """The folder of a scenario file (where a controller named by import path is looked for
    first), None for a built-in."""
    path = Path(source)
    if isinstance(source, str) and source in builtin_names() and not path.exists():
        return None
    return path.resolve().parent


def load(source: str | Path, overrides: list[tuple[str, Any]] = ()) -> Scenario:
    """:func:`load_table` then :func:`resolve`, controllers looked up beside the file."""
    table, _ = load_table(source)
    return resolve(table, overrides, base_dir=source_dir(source))


@dataclass(frozen=True)
class Scenario:
    """A fully resolved, validated scenario: :attr:`table` holds every key."""

    table: dict

    @property
    def name(self) -> str:
        return self.table["name"]

    @property
    def kind(self) -> str:
        return self.table["controller"]["kind"]

    @property
    def t_end(self) -> float:
        return self.table["t_end"]

    @property
    def timestep(self) -> float:
        return self.table["simulation"]["timestep"]

    @property
    def integrator(self) -> str:
        return self.table["simulation"]["integrator"]

    @property
    def engine(self) -> str:
        """``"native"`` (the run's functions compiled; a controller outside the compilable
        subset runs the Python loop with the compiled hydrodynamics) or ``"python"`` (the
        reference)."""
        return self.table["simulation"]["engine"]

    @property
    def log_every(self) -> int:
        """Steps between logged samples (log_interval / timestep, an integer >= 1)."""
        return round(self.table["simulation"]["log_interval"] / self.timestep)

    @property
    def vehicle(self) -> VehicleParams:
        """The plant's coefficients: the model's, with the scenario's overrides."""
        return VehicleParams(**{k: v for k, v in self.table["vehicle"].items() if k != "model"})

    @property
    def vehicle_model(self) -> vehicles.Vehicle:
        """The vehicle ``vehicle.model`` names (its MJCF, joints, actuators, hull mesh)."""
        return vehicles.get(self.table["vehicle"]["model"])

    @property
    def six_dof(self) -> tuple[DepthParams, str] | None:
        """A 6-DOF vehicle's ``[six_dof]`` keys: (the depth autopilot's and allocation's
        parameters, the allocation's name); None for a planar vehicle."""
        table = self.table.get("six_dof")
        if table is None:
            return None
        return DepthParams(**{k: v for k, v in table.items() if k != "allocation"}), table[
            "allocation"
        ]

    @property
    def hydrodynamics(self) -> SixDofParams | None:
        """A 6-DOF vehicle's plant coefficients: its folder's ``[hydrodynamics]`` with the
        scenario's ``hydrodynamics.*`` overrides; None for a planar vehicle."""
        table = self.table.get("hydrodynamics")
        return None if table is None else SixDofParams(**table)

    @property
    def tau_max(self) -> tuple[float, float]:
        a = self.table["actuators"]
        return a["tau_u_max"], a["tau_r_max"]

    @property
    def input_limits(self) -> tuple[float, float] | None:
        """The plant's hard actuator clamp, or None (unlimited) when actuators.clamp = false."""
        return self.tau_max if self.table["actuators"]["clamp"] else None

    @property
    def controller_class(self) -> type[Controller]:
        """The registered controller class of ``controller.kind``."""
        return controllers.get(self.kind)

    def controller(self) -> Controller:
        """A fresh instance of the run's controller."""
        return self.controller_class()

    @property
    def controller_name(self) -> str:
        """The controller's own name (``ct``, ``smc``, a user controller's ``kind``), for
        labels and ``metrics.json``; ``controller.kind`` may be an import path."""
        return self.controller_class.kind

    def controller_params(self):
        """The controller's ``Params``: the declared keys of ``[controller]``, the actuator
        limits, and the nominal model: the coefficients of ``vehicle.model`` as its folder
        gives them (the paper's REMUS 100 by default); ``vehicle.*`` overrides change the
        plant only, so the plant may differ from what the controller assumes."""
        cls = self.controller_class
        c = self.table["controller"]
        u_max, r_max = self.tau_max
        return cls.make_params(
            {k: c[k] for k in cls.keys()}, ControlContext(u_max, r_max, REMUS100)
        )

    @property
    def has_current(self) -> bool:
        """True when the scenario has an ocean current (``current.kind`` is not ``none``)."""
        return self.table["current"]["kind"] != DEFAULT_CURRENT

    def current_field(self) -> currents.CurrentField | None:
        """The run's current field (:mod:`auv_mj.currents`), None for still water."""
        return currents.build(self.table["current"], self.t_end)

    @property
    def disturbance(self) -> DisturbanceParams:
        d = dict(self.table["disturbance"])
        for k, v in d.items():
            if isinstance(v, list):
                d[k] = tuple(v)
        return DisturbanceParams(**d)

    def to_toml(self) -> str:
        return dumps_toml(self.table)


def resolve(
    table: dict, overrides: list[tuple[str, Any]] = (), base_dir: str | Path | None = None
) -> Scenario:
    """Defaults <- ``table`` <- ``overrides``, then validated. Raises :class:`ScenarioError`.

    The ``[controller]`` defaults are those of the kind the table or an override names
    (``controller.kind``, default ``ct``), looked up in the controller registry; a
    controller named by import path is looked for beside ``base_dir`` first. A key another
    controller declares but this one does not is an error naming the kind it belongs to.
    """
    kind = _chosen(table, overrides, "controller", "kind", DEFAULT_KIND)
    model = _chosen(table, overrides, "vehicle", "model", DEFAULT_VEHICLE)
    current = _chosen(table, overrides, "current", "kind", DEFAULT_CURRENT)
    for dotted, value in (("controller.kind", kind), ("vehicle.model", model),
                          ("current.kind", current)):  # fmt: skip
        if isinstance(value, str):  # before the registries see it (a NUL would blame another)
            _check_text(dotted, value)
    try:
        merged = defaults_for(kind, base_dir, model, current)
    except controllers.ControllerError as exc:
        raise ScenarioError(str(exc)) from None
    except currents.CurrentError as exc:  # an unknown current kind
        raise ScenarioError(str(exc)) from None
    except ValueError as exc:  # an unknown vehicle model
        raise ScenarioError(f"'vehicle.model': {exc}") from None
    canonical = merged["controller"]["kind"]
    try:
        _merge(merged, table)
        for key, value in overrides:
            _merge(merged, _nest(key, value))
    except ScenarioError as exc:
        raise ScenarioError(_other_kind_hint(str(exc), canonical)) from None
    merged["controller"]["kind"] = canonical
    _validate(merged)
    try:
        merged["current"] = currents.check(merged["current"], base_dir)
    except currents.CurrentError as exc:
        raise ScenarioError(str(exc)) from None
    c = merged["current"]
    if c["kind"] == "gauss_markov" and merged["t_end"] / c["sample_time"] > currents.MAX_GM_SAMPLES:
        raise ScenarioError(
            f"'t_end' / 'current.sample_time' = {merged['t_end'] / c['sample_time']:.3g} "
            f"samples; at most {currents.MAX_GM_SAMPLES:.0e} are allowed (drawn up front): "
            "raise current.sample_time or shorten t_end"
        )
    return Scenario(merged)


def _chosen(table: dict, overrides, section: str, key: str, default: str) -> str:
    """The value of ``section.key`` (a string that picks the section's other keys: the
    controller kind, the vehicle model) from the table or, last wins, the overrides."""
    part = table.get(section)
    value = part.get(key, default) if isinstance(part, dict) else default
    for dotted, v in overrides:
        if dotted == f"{section}.{key}":
            value = v
    if not isinstance(value, str):
        raise ScenarioError(f"'{section}.{key}' must be a string, got {_short(value)}")
    return value


def _other_kind_hint(message: str, kind: str) -> str:
    """Say so when an unknown ``controller.`` (or ``current.``) key is one another registered
    kind declares."""
    current = re.match(r"unknown scenario key 'current\.(\w+)'", message)
    if current is not None:
        owners = [n for n, k in currents.KINDS.items() if current.group(1) in k.keys]
        if owners:
            return (
                f"'current.{current.group(1)}' is a key of current kind {' and '.join(owners)}; "
                "set current.kind to one of them"
            )
        return message
    match = re.match(r"unknown scenario key 'controller\.(\w+)'", message)
    if match is None:
        return message
    owners = [
        k for k, cls in controllers.registry.registered().items() if match.group(1) in cls.keys()
    ]
    if not owners:
        return message
    return (
        f"'controller.{match.group(1)}' is a key of controller kind {' and '.join(owners)}, "
        f"not of this scenario's kind '{kind}'; allowed here: "
        f"kind, {', '.join(controllers.get(kind).keys())}"
    )


def _validate(t: dict) -> None:
    if not NAME.fullmatch(t["name"]) or len(t["name"]) > 100:
        raise ScenarioError(
            "'name' names the output folder (runs/<name>): 1 to 100 letters, digits, '_', "
            f"'-', '+' or '.', not starting with '.', '-' or '+'; got {t['name']!r}"
        )
    if t["trajectory"] not in TRAJECTORIES:
        raise ScenarioError(
            f"'trajectory' must be one of {sorted(TRAJECTORIES)}, got {t['trajectory']!r}"
        )
    if not t["t_end"] > 0:
        raise ScenarioError(f"'t_end' must be > 0 s (the run starts at 0), got {t['t_end']!r}")
    sim = t["simulation"]
    if sim["integrator"] not in INTEGRATOR_NAMES:
        raise ScenarioError(
            f"'simulation.integrator' must be one of {sorted(INTEGRATOR_NAMES)}, "
            f"got {sim['integrator']!r}"
        )
    if sim["engine"] not in ENGINES:
        raise ScenarioError(
            f"'simulation.engine' must be one of {list(ENGINES)}, got {sim['engine']!r}"
        )
    dt = sim["timestep"]
    if not dt > 0:
        raise ScenarioError(f"'simulation.timestep' must be > 0 s, got {dt!r}")
    if dt > t["t_end"]:
        raise ScenarioError(f"'simulation.timestep' ({dt}) must not exceed 't_end' ({t['t_end']})")
    if t["t_end"] / dt > MAX_STEPS:
        raise ScenarioError(
            f"'t_end' / 'simulation.timestep' = {t['t_end'] / dt:.3g} steps; at most "
            f"{MAX_STEPS:.0e} are allowed (a longer run: raise the timestep or split it)"
        )
    ratio = sim["log_interval"] / dt  # inf for a huge interval over a tiny step
    if not (1 - 1e-9 <= ratio <= MAX_STEPS and abs(ratio - round(ratio)) < 1e-6):
        raise ScenarioError(
            "'simulation.log_interval' must be a whole multiple (>= 1, at most "
            f"{MAX_STEPS:.0e}) of 'simulation.timestep' ({dt} s), got {sim['log_interval']!r}"
        )
    pose = t["initial"]["pose"]
    if not all(abs(q) < MAX_COORDINATE for q in pose):
        raise ScenarioError(
            f"'initial.pose' must lie within +-{MAX_COORDINATE:.0e} (m, m, rad; MuJoCo resets "
            f"larger positions as unstable), got {pose!r}"
        )
    if "six_dof" in t and t["six_dof"]["allocation"] not in ALLOCATIONS:
        raise ScenarioError(
            f"'six_dof.allocation' must be one of {sorted(ALLOCATIONS)}, "
            f"got {t['six_dof']['allocation']!r}"
        )
    noise = t["disturbance"]
    if noise["seed"] < 0:
        raise ScenarioError(f"'disturbance.seed' must be an integer >= 0, got {noise['seed']!r}")
    ts = noise["noise_sample_time"]
    if ts > 0 and t["t_end"] / ts > MAX_NOISE_SAMPLES:
        raise ScenarioError(
            f"'t_end' / 'disturbance.noise_sample_time' = {t['t_end'] / ts:.3g} noise samples; "
            f"at most {MAX_NOISE_SAMPLES:.0e} are allowed (they are drawn up front): "
            "raise noise_sample_time or shorten t_end"
        )
    for section, builder in (
        ("actuators", lambda: _positive(t["actuators"], ("tau_u_max", "tau_r_max"))),
        ("vehicle", lambda: Scenario(t).vehicle),
        ("disturbance", lambda: Scenario(t).disturbance),
        ("controller", lambda: Scenario(t).controller_params()),
        ("six_dof", lambda: Scenario(t).six_dof),
        ("hydrodynamics", lambda: Scenario(t).hydrodynamics),
    ):
        try:
            builder()
        except ScenarioError:
            raise
        except ParamError as exc:
            raise ScenarioError(f"'{section}.{exc.field}' {exc.message}") from exc
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"[{section}] {exc}") from exc


def _positive(section: dict, keys) -> None:
    for key in keys:
        if not section[key] > 0:
            raise ScenarioError(f"'actuators.{key}' must be > 0, got {section[key]!r}")
