"""What every manoeuvre shares: the recorded columns, the error type and the parameters
(:class:`ManoeuvreParams`, with the approach, the integration and the autopilots' gains)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from auv_mj.controllers.depth import DepthParams
from auv_mj.integrators import INTEGRATOR_NAMES
from auv_mj.scenario import MAX_STEPS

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


_PILOT = DepthParams()


def _p(default: Any, help: str, unit: str = "") -> Any:
    return field(default=default, metadata={"help": help, "unit": unit})


MAX_SAMPLES = 2_000_000
"""Most samples a manoeuvre records (each a row of the manoeuvre's columns, 144 bytes: 288 MB;
the shipped manoeuvres record up to 3,000)."""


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
    _NONZERO: ClassVar[tuple[str, ...]] = ()  # a manoeuvre's own: its rudder or its step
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
        for key in self._NONZERO:
            if getattr(self, key) == 0:
                raise ManoeuvreError(f"{name}.{key} must not be 0")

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
