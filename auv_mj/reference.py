"""Reference solutions of the analytic model (eqs. (1)-(3)) with SciPy, for cross-checks.

The MuJoCo plant holds its inputs constant over each step, so open-loop references here take
piecewise-constant input schedules and integrate each piece separately at tight tolerance;
with switch times on step boundaries the comparison is like for like.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from auv_mj.dynamics import derivative
from auv_mj.params import VehicleParams

Schedule = Sequence[tuple[float, float, float]]
"""Piecewise-constant inputs: (t_start s, tau_u N, tau_r N m), t_start ascending from 0."""


def open_loop(
    params: VehicleParams,
    state0: Sequence[float],
    schedule: Schedule,
    t_end: float,
    disturbance: Callable[[float, float, float, float], tuple[float, float, float]] | None = None,
    t_eval: np.ndarray | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate eqs. (1)-(3) under ``schedule``; returns (t, states) with states (n, 6).

    ``disturbance(t, u, v, r)`` is the body-frame tau_d, as the plant takes it.
    """
    dist = disturbance or (lambda t, u, v, r: (0.0, 0.0, 0.0))
    bounds = [s[0] for s in schedule[1:]] + [t_end]
    state = np.asarray(state0, dtype=float)
    ts, ys = [np.array([0.0])], [state[None, :]]
    for (t0, tau_u, tau_r), t1 in zip(schedule, bounds, strict=True):
        if t1 <= t0:
            continue

        def rhs(t, s, tau_u=tau_u, tau_r=tau_r):
            return derivative(s, tau_u, tau_r, dist(t, s[3], s[4], s[5]), params)

        inside = None
        if t_eval is not None:
            inside = t_eval[(t_eval > t0) & (t_eval <= t1)]
            if inside.size == 0 or inside[-1] != t1:
                inside = np.append(inside, t1)
        sol = solve_ivp(rhs, (t0, t1), state, method="DOP853", rtol=rtol, atol=atol, t_eval=inside)
        if not sol.success:
            raise RuntimeError(f"reference integration failed: {sol.message}")
        state = sol.y[:, -1]
        ts.append(sol.t)
        ys.append(sol.y.T)
    t = np.concatenate(ts)
    y = np.concatenate(ys)
    if t_eval is not None:
        keep = np.isin(t, t_eval)
        t, y = t[keep], y[keep]
        _, first = np.unique(t, return_index=True)
        t, y = t[first], y[first]
    return t, y
