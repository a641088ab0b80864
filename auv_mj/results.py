"""What a closed-loop run produced (:class:`RunResult`): the loop makes it
(:func:`auv_mj.simulation.run`), the outputs read it (:mod:`auv_mj.outputs`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auv_mj.scenario import Scenario


@dataclass
class RunResult:
    """What a run produced: per-step accumulators, status, timings, and the logged samples
    reduced for the metrics (:attr:`summary`) or, if kept, whole (:attr:`columns`)."""

    scenario: Scenario
    columns: dict[str, np.ndarray] | None  # every logged sample, or None when streamed
    steps: int
    status: str  # "ok" | "diverged" | "interrupted" | "error"
    message: str = ""
    wall_time: float = 0.0
    limit_time: tuple[float, float] = (0.0, 0.0)  # s above |tau_u|max, |tau_r|max
    total_variation: tuple[float, float] = (0.0, 0.0)  # sum |delta tau| over all steps
    summary: Any = None  # the outputs' MetricsAccumulator of the streamed blocks
    extra: dict = field(default_factory=dict)
    engine: tuple[str, str] = ("python", "python")
    """(loop, hydrodynamics): which of them ran compiled (``native``) or in Python."""
    engine_reason: str = ""
    """Why a run that asked for the native engine took the Python loop (one line), or ""."""

    @property
    def sim_time(self) -> float:
        return self.steps * self.scenario.timestep
