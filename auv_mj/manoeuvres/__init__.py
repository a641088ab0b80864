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
(-1 here), so the laws hold for either convention.

The package: :mod:`~auv_mj.manoeuvres.params` (the shared parameters and columns),
:mod:`~auv_mj.manoeuvres.steering` (the approach and the depth hold),
:mod:`~auv_mj.manoeuvres.vehicle` (what flies), :mod:`~auv_mj.manoeuvres.registry`,
:mod:`~auv_mj.manoeuvres.running` (:func:`run`), :mod:`~auv_mj.manoeuvres.metrics` (shared
helpers) and one module per manoeuvre: :mod:`~auv_mj.manoeuvres.turning_circle`,
:mod:`~auv_mj.manoeuvres.zigzag`, :mod:`~auv_mj.manoeuvres.depth_step`, registered here in
this order.
"""

from __future__ import annotations

from auv_mj.manoeuvres.depth_step import (
    DEPTH_STEP,
    DepthStepParams,
    DepthStepSteering,
    depth_step_metrics,
    depth_step_run_metrics,
)
from auv_mj.manoeuvres.params import COLUMNS, STATE, ManoeuvreError, ManoeuvreParams
from auv_mj.manoeuvres.registry import (
    Manoeuvre,
    get,
    keys,
    names,
    parse_assignment,
    register,
    resolve,
    unregister,
)
from auv_mj.manoeuvres.running import Result, run
from auv_mj.manoeuvres.steering import Steering, depth_autopilot
from auv_mj.manoeuvres.turning_circle import (
    TURNING_CIRCLE,
    TurningCircleParams,
    TurningCircleSteering,
    fit_circle,
    turning_circle_metrics,
    turning_metrics,
)
from auv_mj.manoeuvres.vehicle import PlantVehicle, Vehicle, check_limits, vehicle_limits
from auv_mj.manoeuvres.zigzag import (
    ZIGZAG,
    ZigzagParams,
    ZigzagSteering,
    zigzag_metrics,
    zigzag_run_metrics,
)

for _builtin in (TURNING_CIRCLE, ZIGZAG, DEPTH_STEP):  # in this order (names(), --list)
    register(_builtin)

__all__ = [
    "COLUMNS",
    "STATE",
    "DepthStepParams",
    "DepthStepSteering",
    "Manoeuvre",
    "ManoeuvreError",
    "ManoeuvreParams",
    "PlantVehicle",
    "Result",
    "Steering",
    "TurningCircleParams",
    "TurningCircleSteering",
    "Vehicle",
    "ZigzagParams",
    "ZigzagSteering",
    "check_limits",
    "depth_autopilot",
    "depth_step_metrics",
    "depth_step_run_metrics",
    "fit_circle",
    "get",
    "keys",
    "names",
    "parse_assignment",
    "register",
    "resolve",
    "run",
    "turning_circle_metrics",
    "turning_metrics",
    "unregister",
    "vehicle_limits",
    "zigzag_metrics",
    "zigzag_run_metrics",
]
