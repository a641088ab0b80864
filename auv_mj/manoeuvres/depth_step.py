"""The depth step: the autopilot's depth target stepped at the execute, heading held; rise
and settling time, overshoot (:func:`depth_step_metrics`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from auv_mj.manoeuvres.metrics import _at, _crossing, _speed
from auv_mj.manoeuvres.params import ManoeuvreError, ManoeuvreParams, _p
from auv_mj.manoeuvres.registry import Manoeuvre
from auv_mj.manoeuvres.steering import Steering


@dataclass(frozen=True)
class DepthStepParams(ManoeuvreParams):
    """The depth autopilot's target stepped by ``step`` at the execute, heading held."""

    manoeuvre: ClassVar[str] = "depth_step"
    step: float = _p(5.0, "depth change at the execute (+: deeper)", "m")
    duration: float = _p(120.0, "simulated time after the execute", "s")
    settle_band: float = _p(0.1, "settled once within this of the new depth for good", "m")
    _NONZERO: ClassVar[tuple[str, ...]] = ("step",)

    def label(self) -> str:
        return f"{self.rpm:g} rpm, depth {self.depth:g} -> {self.depth + self.step:g} m"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.depth_hold:
            raise ManoeuvreError("depth_step.depth_hold must be true (the step is its target)")
        if self.depth + self.step < 0:
            raise ManoeuvreError(
                f"depth_step.step: the new depth {self.depth + self.step:g} m is above the "
                "surface (depth + step must be >= 0)"
            )
        if self.settle_band <= 0:
            raise ManoeuvreError(f"depth_step.settle_band must be > 0, got {self.settle_band!r}")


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


DEPTH_STEP = Manoeuvre(
    "depth_step",
    "the autopilot's depth stepped, heading held: rise and settling time, overshoot, pitch",
    DepthStepParams, DepthStepSteering, depth_step_run_metrics,
)  # fmt: skip
"""The depth step, as :mod:`auv_mj.manoeuvres` registers it."""
