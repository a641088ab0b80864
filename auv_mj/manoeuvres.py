"""Standard manoeuvres of the 6-DOF vehicle: turning circle, zigzag and depth step, run and
measured.

A manoeuvre is a registered :class:`Manoeuvre`: a parameter dataclass (every field has a
default; ``--set key=value`` overrides them, :func:`resolve`), a :class:`Steering` law that
gives the inputs (rpm, rudder and stern-plane commands) from the time and the state, and a
function turning the recorded time series into its metrics. :func:`run` flies one on a
vehicle and returns a :class:`Result` (the series, a dict of numpy arrays, and the metrics).
Another manoeuvre plugs in with :func:`register` (the depth step is one).

Every run has two phases, with ``t = 0`` at the *execute* (the rudder order of ITTC):

- the approach, ``-approach <= t < 0``: straight and level at ``rpm``, the heading held by a
  PD law on the rudder (the straight-running REMUS 100 of Prestero's coefficients is
  directionally unstable, so an open-loop approach would already be turning, see
  docs/6dof.md) and the depth by :func:`depth_autopilot`;
- the manoeuvre, ``t >= 0``: the manoeuvre's rudder law, open loop in heading; the depth is
  held throughout by :func:`depth_autopilot` on the stern planes (``depth_hold = false``: the
  stern planes stay at ``stern_deg`` and the depth change is reported instead).

The metrics follow the ITTC definitions (ITTC Recommended Procedures 7.5-04-02-01, *Full
Scale Manoeuvring Trials*, and IMO MSC.137(76)'s explanatory notes), the vehicle's reference
point being the body origin (the centre of buoyancy), the original course its heading at the
execute:

- turning circle (:func:`turning_metrics`): advance and transfer at 90 deg of heading change,
  tactical diameter (the transfer at 180 deg), the times to 90 and 180 deg, the steady turning
  diameter by a least-squares circle fit of the path once the heading has changed by
  ``steady_from_deg``, the steady speed and turn rate over that part;
- zigzag (:func:`zigzag_metrics`): the initial turning time (execute to the first check
  heading), the first and second overshoot angles (the heading's excursion beyond the check
  heading after the first and second rudder reversals), the time to check yaw and the period
  (first to third reversal: one full cycle).

The metric functions are pure (arrays in, a dict out), so they are tested on synthetic paths:
a perfect circle gives its own diameter, a sinusoidal heading its own overshoot and period.

Sign conventions (:mod:`auv_mj.hydro6`): NED world, body x forward, y starboard, z down; a
positive rudder angle gives a starboard side force at the tail, hence a negative (port) yaw
moment: it turns the vehicle to port, heading decreasing. A positive stern-plane angle pitches
the nose down. :attr:`Vehicle.turn_sign` is the sign of the yaw rate a positive rudder gives
(-1 here), so the laws below hold for either convention.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from auv_mj.controllers.depth import DepthAutopilot, DepthParams
from auv_mj.integrators import ENGINES, INTEGRATOR_NAMES
from auv_mj.scenario import MAX_STEPS
from auv_mj.signals import unwrap_to
from auv_mj.textio import split_assignment, suggest

COLUMNS = (
    "t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
    "delta_r", "delta_s", "rpm", "delta_r_cmd", "delta_s_cmd",
)  # fmt: skip
"""The recorded time series, in CSV order: time (s, 0 at the execute), NED position (m),
Euler angles (rad, psi wrapped to (-pi, pi]), body velocity (m/s, rad/s), the fins' actual
angles (rad), the propeller speed (rpm) and the fins' commanded angles (rad)."""

STATE = COLUMNS[1:16]  # the SixDofState fields, in order


class ManoeuvreError(ValueError):
    """Bad manoeuvre input (an unknown name, key or value); the message names the field and
    what it allows."""


# --- parameters ---------------------------------------------------------------------------


_PILOT = DepthParams()


def _p(default: Any, help: str, unit: str = "") -> Any:
    return field(default=default, metadata={"help": help, "unit": unit})


MAX_SAMPLES = 2_000_000
"""Most samples a manoeuvre records (each a row of :data:`COLUMNS`, 144 bytes: 288 MB; the
shipped manoeuvres record up to 3,000)."""


@dataclass(frozen=True)
class ManoeuvreParams:
    """What every manoeuvre shares: the vehicle, the cruise, the approach, the integration
    and the autopilots that hold the depth (always) and the heading (during the approach)."""

    vehicle: str = _p("remus100_6dof", "a registered 6-DOF vehicle")
    rpm: float = _p(1500.0, "propeller speed, held throughout", "rpm")
    depth: float = _p(10.0, "initial depth, then held", "m")
    speed0: float = _p(1.5, "initial surge speed (the approach lets it settle)", "m/s")
    approach: float = _p(30.0, "straight run, heading and depth held, before the execute", "s")
    duration: float = _p(60.0, "simulated time after the execute", "s")
    timestep: float = _p(0.01, "physics step", "s")
    integrator: str = _p("rk4", "MuJoCo integrator: rk4 or euler")
    control_period: float = _p(0.05, "period of the inputs and of the recorded samples", "s")
    depth_hold: bool = _p(True, "hold the depth with the stern planes (false: fixed stern)")
    stern_deg: float = _p(0.0, "stern-plane angle when depth_hold is false", "deg")
    # the depth hold's defaults are the closed loop's autopilot's (controllers/depth.py)
    depth_kp: float = _p(_PILOT.k_z, "depth hold: pitch command per depth error", "rad/m")
    depth_ki: float = _p(_PILOT.k_iz, "depth hold: pitch command per integrated depth error",
                         "rad/(m s)")  # fmt: skip
    pitch_max_deg: float = _p(round(math.degrees(_PILOT.theta_max), 9),
                              "depth hold: pitch command limit", "deg")  # fmt: skip
    pitch_kp: float = _p(_PILOT.k_theta, "depth hold: stern plane per pitch error", "rad/rad")
    pitch_kd: float = _p(_PILOT.k_q, "depth hold: stern plane per pitch rate", "rad/(rad/s)")
    heading_kp: float = _p(1.0, "approach heading hold: rudder per heading error", "rad/rad")
    heading_kd: float = _p(1.0, "approach heading hold: rudder per yaw rate", "rad/(rad/s)")

    _FINS: ClassVar[tuple[str, ...]] = ("stern_deg",)  # fin angles: within the fin limit
    _POSITIVE: ClassVar[tuple[str, ...]] = (
        "rpm", "duration", "timestep", "control_period", "pitch_max_deg", "depth_kp", "pitch_kp",
    )  # fmt: skip
    _NONNEGATIVE: ClassVar[tuple[str, ...]] = (
        "depth", "speed0", "approach", "depth_ki", "pitch_kd", "heading_kp", "heading_kd",
    )  # fmt: skip
    _CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"integrator": INTEGRATOR_NAMES}
    manoeuvre: ClassVar[str] = ""

    def __post_init__(self) -> None:
        name = self.manoeuvre or "manoeuvre"
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kind = type(f.default)
            if kind is float:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ManoeuvreError(
                        f"{name}.{f.name} must be a number{_unit(f)}, got {value!r}"
                    )
                if not math.isfinite(value):
                    raise ManoeuvreError(f"{name}.{f.name} must be finite, got {value!r}")
                object.__setattr__(self, f.name, float(value))
            elif kind is bool and not isinstance(value, bool):
                raise ManoeuvreError(f"{name}.{f.name} must be true or false, got {value!r}")
            elif kind is str and not isinstance(value, str):
                raise ManoeuvreError(f"{name}.{f.name} must be a string, got {value!r}")
        for key in self._POSITIVE:
            if getattr(self, key) <= 0:
                raise ManoeuvreError(f"{name}.{key} must be > 0, got {getattr(self, key)!r}")
        for key in self._NONNEGATIVE:
            if getattr(self, key) < 0:
                raise ManoeuvreError(f"{name}.{key} must be >= 0, got {getattr(self, key)!r}")
        for key, allowed in self._CHOICES.items():
            if getattr(self, key) not in allowed:
                raise ManoeuvreError(
                    f"{name}.{key} must be one of {', '.join(allowed)}, got {getattr(self, key)!r}"
                )
        steps = (self.approach + self.duration) / self.timestep
        if not steps <= MAX_STEPS:  # the same cap as a scenario's
            raise ManoeuvreError(
                f"{name}: (approach + duration) / timestep = {steps:.3g} physics steps; at most "
                f"{MAX_STEPS:.0e} are allowed"
            )
        samples = (self.approach + self.duration) / self.control_period
        if not samples <= MAX_SAMPLES:
            raise ManoeuvreError(
                f"{name}: (approach + duration) / control_period = {samples:.3g} recorded "
                f"samples; at most {MAX_SAMPLES:.0e} are allowed (raise control_period)"
            )
        ratio = self.control_period / self.timestep
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ManoeuvreError(
                f"{name}.control_period ({self.control_period:g} s) must be a whole number of "
                f"timesteps ({self.timestep:g} s)"
            )
        for key in ("approach", "duration"):
            steps = getattr(self, key) / self.control_period
            if abs(steps - round(steps)) > 1e-6:
                raise ManoeuvreError(
                    f"{name}.{key} ({getattr(self, key):g} s) must be a whole number of "
                    f"control periods ({self.control_period:g} s)"
                )

    @property
    def steps_per_control(self) -> int:
        return round(self.control_period / self.timestep)

    def table(self) -> dict[str, Any]:
        """The resolved parameters, by key (for metrics.json)."""
        return dataclasses.asdict(self)

    def label(self) -> str:
        """What the manoeuvre is, in a few words (titles and the summary)."""
        return f"{self.rpm:g} rpm"


def _unit(f: dataclasses.Field) -> str:
    unit = f.metadata.get("unit", "")
    return f" ({unit})" if unit else ""


@dataclass(frozen=True)
class TurningCircleParams(ManoeuvreParams):
    """A fixed rudder from the execute on: the vehicle circles (ITTC turning circle)."""

    manoeuvre: ClassVar[str] = "turning_circle"
    rudder_deg: float = _p(20.0, "rudder angle from the execute on (+: turn to port)", "deg")
    duration: float = _p(90.0, "simulated time after the execute", "s")
    steady_from_deg: float = _p(
        360.0, "heading change after which the turn counts as steady (circle fit)", "deg"
    )
    _FINS: ClassVar[tuple[str, ...]] = (*ManoeuvreParams._FINS, "rudder_deg")

    def label(self) -> str:
        return f"{self.rpm:g} rpm, rudder {self.rudder_deg:g} deg"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rudder_deg == 0:
            raise ManoeuvreError("turning_circle.rudder_deg must not be 0")
        if self.steady_from_deg < 180:
            raise ManoeuvreError(
                f"turning_circle.steady_from_deg must be >= 180 (the tactical diameter is "
                f"measured before the steady part), got {self.steady_from_deg!r}"
            )


@dataclass(frozen=True)
class DepthStepParams(ManoeuvreParams):
    """The depth autopilot's target stepped by ``step`` at the execute, heading held."""

    manoeuvre: ClassVar[str] = "depth_step"
    step: float = _p(5.0, "depth change at the execute (+: deeper)", "m")
    duration: float = _p(120.0, "simulated time after the execute", "s")
    settle_band: float = _p(0.1, "settled once within this of the new depth for good", "m")

    def label(self) -> str:
        return f"{self.rpm:g} rpm, depth {self.depth:g} -> {self.depth + self.step:g} m"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.step == 0:
            raise ManoeuvreError("depth_step.step must not be 0")
        if not self.depth_hold:
            raise ManoeuvreError("depth_step.depth_hold must be true (the step is its target)")
        if self.depth + self.step < 0:
            raise ManoeuvreError(
                f"depth_step.step: the new depth {self.depth + self.step:g} m is above the "
                "surface (depth + step must be >= 0)"
            )
        if self.settle_band <= 0:
            raise ManoeuvreError(f"depth_step.settle_band must be > 0, got {self.settle_band!r}")


@dataclass(frozen=True)
class ZigzagParams(ManoeuvreParams):
    """Rudder to +rudder_deg at the execute, reversed each time the heading has changed by
    heading_deg in the direction of the turn (ITTC zigzag, e.g. 20/20)."""

    manoeuvre: ClassVar[str] = "zigzag"
    rudder_deg: float = _p(20.0, "rudder angle of the first deflection (+: port first)", "deg")
    heading_deg: float = _p(20.0, "check heading change at which the rudder reverses", "deg")
    duration: float = _p(60.0, "simulated time after the execute", "s")
    _FINS: ClassVar[tuple[str, ...]] = (*ManoeuvreParams._FINS, "rudder_deg")

    def label(self) -> str:
        return f"{self.rpm:g} rpm, rudder {self.rudder_deg:g} deg, check {self.heading_deg:g} deg"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rudder_deg == 0:
            raise ManoeuvreError("zigzag.rudder_deg must not be 0")
        if not 0 < self.heading_deg < 180:
            raise ManoeuvreError(
                f"zigzag.heading_deg must be in (0, 180) deg, got {self.heading_deg!r}"
            )


# --- autopilots ---------------------------------------------------------------------------


def depth_autopilot(p: ManoeuvreParams, depth: float) -> DepthAutopilot:
    """The project's depth and pitch autopilot (:class:`auv_mj.controllers.depth.DepthAutopilot`,
    the one the horizontal closed loop flies with) with the manoeuvre's gains, holding
    ``depth``."""
    return DepthAutopilot(DepthParams(
        depth=depth, k_z=p.depth_kp, k_iz=p.depth_ki, theta_max=math.radians(p.pitch_max_deg),
        k_theta=p.pitch_kp, k_q=p.pitch_kd,
    ))  # fmt: skip


def _clip(x: float, limit: float) -> float:
    return min(max(x, -limit), limit)


class Steering:
    """The inputs of a manoeuvre, from the time (0 at the execute) and the state: the
    approach (heading held at its initial value, :func:`depth_autopilot`), then :meth:`rudder`.
    Subclasses give :meth:`rudder`; a manoeuvre of the vertical plane overrides
    :meth:`stern`. ``heading`` is the unwrapped heading change since the execute (rad)."""

    def __init__(self, p: ManoeuvreParams, vehicle: Vehicle):
        self.p = p
        self.turn_sign = vehicle.turn_sign
        self.fin_max = vehicle.rudder_max
        self.depth_hold = depth_autopilot(p, p.depth)
        self._psi: float | None = None  # unwrapped heading
        self._psi0 = 0.0  # the unwrapped heading at the start, then at the execute
        self._executed = False

    def _unwrap(self, psi: float) -> float:
        if self._psi is None:
            self._psi = self._psi0 = psi
        else:
            self._psi = unwrap_to(self._psi, psi)
        return self._psi

    def __call__(self, t: float, s) -> tuple[float, float, float]:
        psi = self._unwrap(s.psi)
        if t >= 0 and not self._executed:
            self._executed, self._psi0 = True, psi
        if t < 0:
            rudder = self.hold_heading(psi - self._psi0, s.r)
        else:
            rudder = self.rudder(t, s, psi - self._psi0)
        return self.p.rpm, _clip(rudder, self.fin_max), _clip(self.stern(t, s), self.fin_max)

    def hold_heading(self, error: float, r: float) -> float:
        """The PD heading hold: the rudder that turns the heading error and yaw rate away."""
        p = self.p
        return -self.turn_sign * (p.heading_kp * error + p.heading_kd * r)

    def stern(self, t: float, s) -> float:
        if self.p.depth_hold:
            return self.depth_hold.step(s.z, s.theta, s.q, self.p.control_period)
        return math.radians(self.p.stern_deg)

    def rudder(self, t: float, s, heading: float) -> float:
        raise NotImplementedError


class TurningCircleSteering(Steering):
    def rudder(self, t, s, heading):
        return math.radians(self.p.rudder_deg)


class ZigzagSteering(Steering):
    """Rudder at +-rudder_deg, reversed when the heading change reaches +-heading_deg in the
    direction the current rudder turns the vehicle."""

    def __init__(self, p: ZigzagParams, vehicle: Vehicle):
        super().__init__(p, vehicle)
        self.delta = math.radians(p.rudder_deg)
        self.check = math.radians(p.heading_deg)
        self.reversals: list[float] = []

    def rudder(self, t, s, heading):
        turning = self.turn_sign * math.copysign(1.0, self.delta)  # the heading's direction
        if heading * turning >= self.check:
            self.delta = -self.delta
            self.reversals.append(t)
        return self.delta


class DepthStepSteering(Steering):
    """The heading held throughout (the straight course is unstable), the autopilot's depth
    switched from ``depth`` to ``depth + step`` at the execute."""

    def rudder(self, t, s, heading):
        return self.hold_heading(heading, s.r)

    def stern(self, t, s):
        pilot = self.depth_hold
        target = self.p.depth + self.p.step
        if t >= 0 and pilot.params.depth != target:
            pilot.params = dataclasses.replace(pilot.params, depth=target)  # keeps the integral
        return super().stern(t, s)


# --- vehicles -----------------------------------------------------------------------------


class Vehicle(Protocol):
    """What a manoeuvre flies: this project's plant (:class:`PlantVehicle`) or another
    simulator behind the same few methods (bench/pvs_manoeuvres.py: Fossen's remus100)."""

    name: str
    engine: str  # what steps it (recorded in the metrics)
    turn_sign: float  # sign of the yaw rate a positive rudder gives
    rudder_max: float  # rad: the fins' limit

    def reset(self, depth: float, speed: float) -> None: ...
    def advance(self, rpm: float, delta_r: float, delta_s: float, duration: float) -> None: ...
    def state(self) -> Sequence[float]: ...  # the 15 fields of STATE, in order
    def __enter__(self) -> Vehicle: ...
    def __exit__(self, *exc) -> None: ...


class PlantVehicle:
    """A :class:`~auv_mj.plant.SixDofPlant` as a :class:`Vehicle` (``hydrodynamics``: other
    coefficients than the vehicle's own, e.g. ``six.replace(k_torque=0.0)``)."""

    def __init__(self, p: ManoeuvreParams, engine: str = "python", hydrodynamics=None):
        from auv_mj import native
        from auv_mj.plant import Plant  # MuJoCo is loaded only to fly

        if engine == "native" and native.problem() is not None:
            engine = "python"  # no compiled code here (the engine in the metrics says so)
        self.name = p.vehicle
        self.plant = Plant.load(
            vehicle=p.vehicle,
            timestep=p.timestep,
            integrator=p.integrator,
            engine=engine,
            hydrodynamics=hydrodynamics,
        )
        six = self.plant.hydrodynamics
        if six is None:
            raise ManoeuvreError(f"vehicle {p.vehicle!r} is not a 6-DOF vehicle")
        # yaw moment of a positive rudder: x_fin * rudder_lift * u^2 * delta (hydro6.fin_wrench)
        self.turn_sign = math.copysign(1.0, six.x_fin * six.rudder_lift)
        self.rudder_max = six.fin_max
        self.timestep = p.timestep

    @property
    def engine(self) -> str:
        return self.plant.hydro_engine

    def reset(self, depth: float, speed: float) -> None:
        self.plant.reset6(position=(0.0, 0.0, depth), velocity=(speed, 0, 0, 0, 0, 0))

    def advance(self, rpm: float, delta_r: float, delta_s: float, duration: float) -> None:
        self.plant.set_input(rpm, delta_r, delta_s)
        self.plant.step(round(duration / self.timestep))

    def state(self) -> Sequence[float]:
        return self.plant.state6

    def __enter__(self) -> PlantVehicle:
        self.plant.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.plant.__exit__(*exc)


def vehicle_limits(name: str) -> tuple[float, float]:
    """(fin_max rad, rpm_max) of a registered 6-DOF vehicle, without loading MuJoCo."""
    from auv_mj import vehicles

    try:
        six = vehicles.get(name).hydrodynamics
    except ValueError as exc:
        raise ManoeuvreError(f"vehicle: {exc}") from None
    if six is None:
        raise ManoeuvreError(
            f"vehicle {name!r} is not a 6-DOF vehicle; the 6-DOF ones: "
            + ", ".join(n for n in vehicles.names() if vehicles.get(n).six_dof)
        )
    return six.fin_max, six.rpm_max


def check_limits(p: ManoeuvreParams, fin_max: float, rpm_max: float) -> None:
    """The parameters against the vehicle's limits (a command beyond them would be clipped,
    silently changing the manoeuvre)."""
    name = p.manoeuvre
    limit = math.degrees(fin_max)
    for key in p._FINS:
        if abs(getattr(p, key)) > limit + 1e-9:
            raise ManoeuvreError(
                f"{name}.{key} must be within +-{limit:g} deg (vehicle {p.vehicle}'s fin "
                f"limit), got {getattr(p, key)!r}"
            )
    if p.rpm > rpm_max:
        raise ManoeuvreError(
            f"{name}.rpm must be <= {rpm_max:g} (vehicle {p.vehicle}'s rpm_max), got {p.rpm!r}"
        )


# --- the registry -------------------------------------------------------------------------


@dataclass(frozen=True)
class Manoeuvre:
    """A registered manoeuvre: its parameters, its steering law and its metrics."""

    name: str
    description: str
    params: type[ManoeuvreParams]
    steering: Callable[[Any, Vehicle], Steering]
    metrics: Callable[[Mapping[str, np.ndarray], Any], dict]


_REGISTRY: dict[str, Manoeuvre] = {}


def register(m: Manoeuvre) -> Manoeuvre:
    """Add a manoeuvre (its ``params.manoeuvre`` must be its name)."""
    if m.params.manoeuvre != m.name:
        raise ValueError(f"{m.params.__name__}.manoeuvre must be {m.name!r}")
    _REGISTRY[m.name] = m
    return m


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (a no-op if it is not there)."""
    _REGISTRY.pop(name, None)


def names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get(name: str) -> Manoeuvre:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ManoeuvreError(
            f"unknown manoeuvre {name!r}{suggest(name, _REGISTRY)}; the manoeuvres: "
            + ", ".join(_REGISTRY)
        ) from None


def keys(name: str) -> list[tuple[str, Any, str, str]]:
    """(key, default, unit, help) of every parameter of a manoeuvre."""
    return [
        (f.name, f.default, f.metadata.get("unit", ""), f.metadata.get("help", ""))
        for f in dataclasses.fields(get(name).params)
    ]


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"rudder_deg=25"`` -> ``("rudder_deg", 25)``: the value read as TOML (numbers,
    true/false, "strings"), a bare word as a string (as ``auv-mj run --set``)."""
    try:
        parsed = split_assignment(text)
    except ValueError as exc:  # too deep, too long, too many digits
        raise ManoeuvreError(str(exc)) from None
    if parsed is None:
        raise ManoeuvreError(f"--set takes KEY=VALUE (e.g. rudder_deg=25), got {text!r:.80}")
    return parsed


def resolve(
    name: str, overrides: Mapping[str, Any] | Iterable[str | tuple[str, Any]] = ()
) -> ManoeuvreParams:
    """The parameters of manoeuvre ``name``: its defaults with ``overrides`` (a mapping, or
    ``"key=value"`` strings / (key, value) pairs), validated (:class:`ManoeuvreError`)."""
    m = get(name)
    items = overrides.items() if isinstance(overrides, Mapping) else overrides
    values: dict[str, Any] = {}
    allowed = [f.name for f in dataclasses.fields(m.params)]
    for item in items:
        key, value = parse_assignment(item) if isinstance(item, str) else item
        if key not in allowed:
            raise ManoeuvreError(
                f"{name}: unknown key {key!r}{suggest(key, allowed)}; its keys: "
                + ", ".join(allowed)
            )
        values[key] = value
    return m.params(**values)


# --- running ------------------------------------------------------------------------------


@dataclass
class Result:
    """A flown manoeuvre: its parameters, the recorded series (:data:`COLUMNS`), its metrics
    and how it ran (``status``: ok, diverged or interrupted; the vehicle, the engine, the
    wall time)."""

    name: str
    params: ManoeuvreParams
    series: dict[str, np.ndarray]
    metrics: dict[str, Any]
    info: dict[str, Any]


def run(
    name: str,
    params: ManoeuvreParams | None = None,
    *,
    engine: str = "native",
    vehicle: Vehicle | None = None,
    stop: Callable[[], bool] | None = None,
) -> Result:
    """Fly manoeuvre ``name`` (default parameters unless given) on ``vehicle`` (default: the
    plant of ``params.vehicle`` with ``engine``, ``"python"`` or ``"native"``). ``stop``: polled
    each control period; when it returns True the run ends early (status "interrupted")."""
    m = get(name)
    p = m.params() if params is None else params
    if not isinstance(p, m.params):
        raise ManoeuvreError(f"{name}: params must be {m.params.__name__}, got {type(p).__name__}")
    if engine not in ENGINES:
        raise ManoeuvreError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if vehicle is None:
        check_limits(p, *vehicle_limits(p.vehicle))
        vehicle = PlantVehicle(p, engine)
    steering = m.steering(p, vehicle)
    n_approach = round(p.approach / p.control_period)
    n_total = n_approach + round(p.duration / p.control_period)
    table = np.full((n_total + 1, len(COLUMNS)), np.nan)
    status, rows = "ok", 0
    wall = time.perf_counter()
    vehicle.reset(p.depth, p.speed0)
    with vehicle:
        for k in range(n_total + 1):
            t = round((k - n_approach) * p.control_period, 9)
            s = vehicle.state()
            if not all(math.isfinite(x) for x in s):
                status = "diverged"
                break
            rpm, delta_r, delta_s = steering(t, _Named(s))
            table[k, 0], table[k, 1:16], table[k, 16:] = t, s, (delta_r, delta_s)
            rows = k + 1
            if k == n_total:
                break
            if stop is not None and stop():
                status = "interrupted"
                break
            vehicle.advance(rpm, delta_r, delta_s, p.control_period)
    wall = time.perf_counter() - wall
    series = {c: table[:rows, i].copy() for i, c in enumerate(COLUMNS)}
    executed = rows > 1 and series["t"][-1] > 0  # metrics need samples after the execute
    metrics = m.metrics(series, p) if executed else {}
    info = {
        "manoeuvre": name,
        "status": status,
        "vehicle": vehicle.name,
        "engine": vehicle.engine,
        "engine_requested": engine,
        "sim_time": float(series["t"][-1] - series["t"][0]) if rows else 0.0,
        "wall_time": wall,
    }
    return Result(name, p, series, metrics, info)


class _Named:
    """A state row read by field name (x, ..., rpm), whatever sequence the vehicle gives."""

    __slots__ = ("_s",)

    def __init__(self, s: Sequence[float]):
        self._s = s

    def __getattr__(self, key: str) -> float:
        return self._s[_INDEX[key]]


_INDEX = {k: i for i, k in enumerate(STATE)}


# --- metrics (pure) -----------------------------------------------------------------------


def _crossing(t: np.ndarray, values: np.ndarray, level: float, start: int = 0) -> float | None:
    """The first (fractional) index from ``start`` at which ``values`` reaches ``level`` from
    below, linearly interpolated; None if it never does."""
    above = np.nonzero(values[start:] >= level)[0]
    if len(above) == 0:
        return None
    i = start + int(above[0])
    if i == 0 or values[i] == level:
        return float(i)
    lo, hi = values[i - 1], values[i]
    return i - 1 + (level - lo) / (hi - lo)


def _at(values: np.ndarray, index: float) -> float:
    """``values`` at a fractional index, linearly interpolated."""
    i = min(math.floor(index), len(values) - 2)
    if i < 0:
        return float(values[0])
    frac = index - i
    return float(values[i] * (1 - frac) + values[i + 1] * frac)


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """(x_c, y_c, radius, rms radial residual) of the least-squares circle through the points
    (Kasa's algebraic fit on centred coordinates, exact for points on a circle)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3:
        raise ValueError("a circle fit needs at least 3 points")
    mx, my = x.mean(), y.mean()
    dx, dy = x - mx, y - my
    a = np.column_stack((2 * dx, 2 * dy, np.ones_like(dx)))
    (cx, cy, c), *_ = np.linalg.lstsq(a, dx * dx + dy * dy, rcond=None)
    radius = math.sqrt(c + cx * cx + cy * cy)
    residual = np.hypot(dx - cx, dy - cy) - radius
    return float(cx + mx), float(cy + my), radius, float(np.sqrt(np.mean(residual**2)))


def turning_metrics(
    t: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    psi: np.ndarray,
    *,
    speed: np.ndarray | None = None,
    t_execute: float = 0.0,
    steady_from_deg: float = 360.0,
) -> dict[str, Any]:
    """The ITTC turning-circle metrics of a path (NED x, y in m; heading psi in rad, wrapped or
    not) from the execute at ``t_execute``: advance and transfer at 90 deg of heading change,
    tactical diameter (transfer at 180 deg), times to 90 and 180 deg, the steady turning
    diameter (circle fit to the path after ``steady_from_deg`` of heading change), the steady
    speed (``speed``, or the path's own if None) and turn rate. Distances are along and
    across the heading at the execute, the transfer counted positive toward the turn.
    Metrics the path does not reach (too short a run) are None."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    k0 = int(np.searchsorted(t, t_execute - 1e-9))
    t, x, y = t[k0:], x[k0:], y[k0:]
    heading = np.unwrap(np.asarray(psi, float)[k0:])
    psi0, heading = heading[0], heading - heading[0]
    direction = 1.0 if heading[-1] >= 0 else -1.0  # + starboard (heading increasing)
    turned = heading * direction
    c, s = math.cos(psi0), math.sin(psi0)
    along = (x - x[0]) * c + (y - y[0]) * s
    across = (-(x - x[0]) * s + (y - y[0]) * c) * direction  # toward the turn
    if speed is None:
        speed = np.hypot(np.gradient(x, t), np.gradient(y, t))
    else:
        speed = np.asarray(speed, float)[k0:]
    out: dict[str, Any] = {
        "direction": "starboard" if direction > 0 else "port",
        "heading_change_deg": float(math.degrees(turned[-1])),
        "approach_speed": float(speed[0]),
    }
    for deg in (90, 180):
        i = _crossing(t, turned, math.radians(deg))
        out[f"time_to_{deg}"] = None if i is None else _at(t, i) - float(t[0])
        if deg == 90:
            out["advance"] = None if i is None else _at(along, i)
            out["transfer"] = None if i is None else _at(across, i)
        else:
            out["tactical_diameter"] = None if i is None else _at(across, i)
    start = _crossing(t, turned, math.radians(steady_from_deg))
    steady = None if start is None else np.arange(math.ceil(start), len(t))
    if steady is None or len(steady) < 10:
        out.update(steady_diameter=None, steady_centre=None, circle_fit_rms=None,
                   steady_speed=None, steady_turn_rate_deg_s=None, steady_window=None)  # fmt: skip
        return out
    xc, yc, radius, rms = fit_circle(x[steady], y[steady])
    rate = np.polyfit(t[steady], heading[steady], 1)[0]
    out.update(
        steady_diameter=2 * radius,
        steady_centre=[xc, yc],
        circle_fit_rms=rms,
        steady_speed=float(np.mean(speed[steady])),
        steady_turn_rate_deg_s=float(math.degrees(rate)),
        steady_window=[float(t[steady[0]]), float(t[steady[-1]])],
    )
    return out


def _peak(t: np.ndarray, values: np.ndarray, lo: int, hi: int) -> tuple[float, float]:
    """(time, value) of the maximum of ``values[lo:hi]``, refined by a parabola through the
    largest sample and its neighbours."""
    i = lo + int(np.argmax(values[lo:hi]))
    if 0 < i < len(values) - 1:
        a, b, c = values[i - 1], values[i], values[i + 1]
        denom = a - 2 * b + c
        if denom < 0:
            d = 0.5 * (a - c) / denom  # in samples, within (-0.5, 0.5) at a strict maximum
            return _at(t, i + d), float(b - 0.25 * (a - c) * d)
    return float(t[i]), float(values[i])


def zigzag_metrics(
    t: np.ndarray, psi: np.ndarray, *, check_deg: float, t_execute: float = 0.0
) -> dict[str, Any]:
    """The ITTC zigzag metrics of a heading record (rad, wrapped or not) from the execute at
    ``t_execute``, with check angle ``check_deg``: the rudder reverses when the heading change
    reaches +-check_deg, alternately. Initial turning time: execute to the first check; the
    n-th overshoot angle: the heading's largest excursion beyond the check heading between
    the n-th and the next reversal; time to check yaw: first reversal to that first extreme;
    period: first to third reversal. The reversals are taken at the check crossings (linear
    interpolation); metrics the record does not reach are None. Angles in deg, times in s."""
    t = np.asarray(t, float)
    k0 = int(np.searchsorted(t, t_execute - 1e-9))
    t = t[k0:]
    heading = np.unwrap(np.asarray(psi, float)[k0:])
    heading = np.degrees(heading - heading[0])
    check = float(check_deg)
    crossings: list[float] = []  # fractional indices of the successive checks
    first = None
    side = 0.0
    start = 0
    while True:
        if first is None:
            up, down = _crossing(t, heading, check), _crossing(t, -heading, check)
            options = [(i, d) for i, d in ((up, 1.0), (down, -1.0)) if i is not None]
            if not options:
                break
            index, side = min(options)
            first = side
        else:
            side = -side
            index = _crossing(t, side * heading, check, start)
            if index is None:
                break
        crossings.append(index)
        start = math.ceil(index)
    times = [_at(t, i) - float(t[0]) for i in crossings]
    out: dict[str, Any] = {
        "first_direction": None if first is None else ("starboard" if first > 0 else "port"),
        "reversals": len(crossings),
        "reversal_times": times,
        "initial_turning_time": times[0] if times else None,
    }
    overshoots: list[float | None] = []
    peak_times: list[float | None] = []
    for n in range(2):
        if len(crossings) <= n + 1:  # the excursion must be complete: the next reversal came
            overshoots.append(None)
            peak_times.append(None)
            continue
        sign = first if n % 2 == 0 else -first
        lo, hi = math.floor(crossings[n]), math.ceil(crossings[n + 1]) + 1
        tp, value = _peak(t, sign * heading, lo, hi)
        overshoots.append(value - check)
        peak_times.append(tp - float(t[0]))
    out["first_overshoot_deg"], out["second_overshoot_deg"] = overshoots
    out["time_to_check_yaw"] = None if peak_times[0] is None else peak_times[0] - times[0]
    out["period"] = times[2] - times[0] if len(times) >= 3 else None
    return out


def _vertical_metrics(series: Mapping[str, np.ndarray], p: ManoeuvreParams) -> dict[str, Any]:
    """Depth, pitch and roll after the execute: the out-of-plane motion of a horizontal
    manoeuvre."""
    after = series["t"] >= 0
    z, theta, phi = series["z"][after], series["theta"][after], series["phi"][after]
    return {
        "depth_at_execute": float(z[0]),
        "max_depth_error": float(np.max(np.abs(z - p.depth))),
        "depth_change": float(z[-1] - z[0]),
        "mean_roll_deg": float(np.degrees(np.mean(phi))),
        "max_abs_roll_deg": float(np.degrees(np.max(np.abs(phi)))),
        "mean_pitch_deg": float(np.degrees(np.mean(theta))),
        "max_abs_stern_deg": float(np.degrees(np.max(np.abs(series["delta_s"][after])))),
    }


def _speed(series: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.sqrt(series["u"] ** 2 + series["v"] ** 2 + series["w"] ** 2)


def turning_circle_metrics(series: Mapping[str, np.ndarray], p: TurningCircleParams) -> dict:
    out = turning_metrics(
        series["t"], series["x"], series["y"], series["psi"], speed=_speed(series),
        steady_from_deg=p.steady_from_deg,
    )  # fmt: skip
    steady = out.get("steady_window")
    if steady is not None:
        window = (series["t"] >= steady[0]) & (series["t"] <= steady[1])
        drift = np.arctan2(series["v"][window], series["u"][window])
        out["steady_drift_angle_deg"] = float(np.degrees(np.mean(drift)))
        out["steady_roll_deg"] = float(np.degrees(np.mean(series["phi"][window])))
    else:
        out["steady_drift_angle_deg"] = out["steady_roll_deg"] = None
    out["rudder_deg"] = p.rudder_deg
    out.update(_vertical_metrics(series, p))
    return out


def zigzag_run_metrics(series: Mapping[str, np.ndarray], p: ZigzagParams) -> dict:
    out = zigzag_metrics(series["t"], series["psi"], check_deg=p.heading_deg)
    after = series["t"] >= 0
    out["max_abs_yaw_rate_deg_s"] = float(np.degrees(np.max(np.abs(series["r"][after]))))
    speed = _speed(series)[after]
    out["approach_speed"] = float(speed[0])
    out["min_speed"] = float(np.min(speed))
    out["rudder_deg"], out["heading_deg"] = p.rudder_deg, p.heading_deg
    out.update(_vertical_metrics(series, p))
    return out


def depth_step_metrics(
    t: np.ndarray, z: np.ndarray, z0: float, step: float, band: float
) -> dict[str, Any]:
    """Step-response metrics of the depth ``z`` (m) at times ``t`` (s, 0 at the execute) for a
    step from ``z0`` by ``step``: the 10-90 % rise time, the overshoot (m, % of the step), the
    settling time (last entry into +-``band`` of the new depth, None if it never settles) and
    the mean error over the last 10 s. Pure."""
    after = t >= 0
    t, z = t[after], z[after]
    target = z0 + step
    frac = (z - z0) / step  # 0 -> 1
    i10, i90 = _crossing(t, frac, 0.1), _crossing(t, frac, 0.9)
    t10 = None if i10 is None else _at(t, i10)
    t90 = None if i90 is None else _at(t, i90)
    over = float(np.max(frac) - 1.0) * abs(step)
    outside = np.nonzero(np.abs(z - target) > band)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == z.size - 1:
        settling = None
    else:
        settling = float(t[outside[-1] + 1] - t[0])
    tail = t >= t[-1] - 10.0
    return {
        "rise_time": None if t10 is None or t90 is None else t90 - t10,
        "overshoot": max(over, 0.0),
        "overshoot_percent": max(over, 0.0) / abs(step) * 100.0,
        "settling_time": settling,
        "steady_error": float(np.mean(z[tail] - target)),
    }


def depth_step_run_metrics(series: Mapping[str, np.ndarray], p: DepthStepParams) -> dict:
    out = depth_step_metrics(series["t"], series["z"], p.depth, p.step, p.settle_band)
    after = series["t"] >= 0
    out["max_abs_pitch_deg"] = float(np.degrees(np.max(np.abs(series["theta"][after]))))
    out["max_abs_stern_deg"] = float(np.degrees(np.max(np.abs(series["delta_s"][after]))))
    out["max_abs_roll_deg"] = float(np.degrees(np.max(np.abs(series["phi"][after]))))
    out["max_heading_error_deg"] = float(
        np.degrees(np.max(np.abs(np.unwrap(series["psi"][after]) - series["psi"][after][0])))
    )
    out["approach_speed"] = float(_speed(series)[after][0])
    out["step"], out["depth"] = p.step, p.depth
    return out


register(Manoeuvre(
    "turning_circle",
    "fixed rudder from a straight approach: advance, transfer, tactical and steady diameter",
    TurningCircleParams, TurningCircleSteering, turning_circle_metrics,
))  # fmt: skip
register(Manoeuvre(
    "zigzag",
    "rudder reversed at each check heading (20/20): overshoot angles, initial turning time",
    ZigzagParams, ZigzagSteering, zigzag_run_metrics,
))  # fmt: skip
register(Manoeuvre(
    "depth_step",
    "the autopilot's depth stepped, heading held: rise and settling time, overshoot, pitch",
    DepthStepParams, DepthStepSteering, depth_step_run_metrics,
))  # fmt: skip
