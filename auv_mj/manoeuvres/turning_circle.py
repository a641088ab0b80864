"""The turning circle (ITTC): a fixed rudder from the execute on; advance, transfer,
tactical and steady diameter (:func:`turning_metrics`)."""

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
    _NONZERO: ClassVar[tuple[str, ...]] = ("rudder_deg",)

    def label(self) -> str:
        return f"{self.rpm:g} rpm, rudder {self.rudder_deg:g} deg"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.steady_from_deg < 180:
            raise ManoeuvreError(
                f"turning_circle.steady_from_deg must be >= 180 (the tactical diameter is "
                f"measured before the steady part), got {self.steady_from_deg!r}"
            )


class TurningCircleSteering(Steering):
    def rudder(self, t, s, heading):
        return math.radians(self.p.rudder_deg)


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


TURNING_CIRCLE = Manoeuvre(
    "turning_circle",
    "fixed rudder from a straight approach: advance, transfer, tactical and steady diameter",
    TurningCircleParams, TurningCircleSteering, turning_circle_metrics,
)  # fmt: skip
"""The turning circle, as :mod:`auv_mj.manoeuvres` registers it."""
