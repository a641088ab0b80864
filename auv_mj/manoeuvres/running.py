"""Flying a registered manoeuvre (:func:`run`): the approach and the manoeuvre, recorded
at every control period, then measured."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_mj.integrators import ENGINES
from auv_mj.manoeuvres.params import COLUMNS, STATE, ManoeuvreError, ManoeuvreParams
from auv_mj.manoeuvres.registry import get
from auv_mj.manoeuvres.vehicle import PlantVehicle, Vehicle, check_limits, vehicle_limits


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
