"""Metric helpers the manoeuvres share (pure: arrays in, numbers out): crossings of a level,
interpolation at a fractional index, and the out-of-plane motion of a horizontal manoeuvre."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_mj.manoeuvres.params import ManoeuvreParams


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
