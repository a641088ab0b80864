"""The zigzag (ITTC, e.g. 20/20): the rudder reversed at each check heading; overshoot
angles, initial turning time, period (:func:`zigzag_metrics`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from auv_mj.manoeuvres.metrics import _at, _crossing, _speed, _vertical_metrics
from auv_mj.manoeuvres.params import ManoeuvreError, ManoeuvreParams, _p
from auv_mj.manoeuvres.registry import Manoeuvre
from auv_mj.manoeuvres.steering import Steering
from auv_mj.manoeuvres.vehicle import Vehicle


@dataclass(frozen=True)
class ZigzagParams(ManoeuvreParams):
    """Rudder to +rudder_deg at the execute, reversed each time the heading has changed by
    heading_deg in the direction of the turn (ITTC zigzag, e.g. 20/20)."""

    manoeuvre: ClassVar[str] = "zigzag"
    rudder_deg: float = _p(20.0, "rudder angle of the first deflection (+: port first)", "deg")
    heading_deg: float = _p(20.0, "check heading change at which the rudder reverses", "deg")
    duration: float = _p(60.0, "simulated time after the execute", "s")
    _FINS: ClassVar[tuple[str, ...]] = (*ManoeuvreParams._FINS, "rudder_deg")
    _NONZERO: ClassVar[tuple[str, ...]] = ("rudder_deg",)

    def label(self) -> str:
        return f"{self.rpm:g} rpm, rudder {self.rudder_deg:g} deg, check {self.heading_deg:g} deg"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0 < self.heading_deg < 180:
            raise ManoeuvreError(
                f"zigzag.heading_deg must be in (0, 180) deg, got {self.heading_deg!r}"
            )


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


ZIGZAG = Manoeuvre(
    "zigzag",
    "rudder reversed at each check heading (20/20): overshoot angles, initial turning time",
    ZigzagParams, ZigzagSteering, zigzag_run_metrics,
)  # fmt: skip
"""The zigzag, as :mod:`auv_mj.manoeuvres` registers it."""
