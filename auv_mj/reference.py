"""Reference solutions of the analytic model (eqs. (1)-(3)) with SciPy, for cross-checks.

The MuJoCo plant holds its inputs constant over each step, so open-loop references here take
piecewise-constant input schedules and integrate each piece separately at tight tolerance;
with switch times on step boundaries the comparison is like for like.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from auv_mj.disturbances import Disturbance
from auv_mj.dynamics import derivative
from auv_mj.params import VehicleParams
from auv_mj.trajectories import get_trajectory

Schedule = Sequence[tuple[float, float, float]]
"""Piecewise-constant inputs: (t_start s, tau_u N, tau_r N m), t_start ascending from 0."""


def open_loop(
    params: VehicleParams,
    state0: Sequence[float],
    schedule: Schedule,
    t_end: float,
    disturbance: Callable[[float, tuple[float, float, float]], tuple[float, float, float]]
    | None = None,
    t_eval: np.ndarray | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    current=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate eqs. (1)-(3) under ``schedule``; returns (t, states) with states (n, 6).

    ``disturbance(t, nu)``, nu = (u, v, r), is the body-frame tau_d, as the plant takes it.
    ``current``: an ocean current field (:mod:`auv_mj.currents`, not the paper), or None;
    the integration restarts at its knots (where its rate jumps), as at input switches.
    """
    dist = disturbance or (lambda t, nu: (0.0, 0.0, 0.0))
    if current is not None and current.knots:
        starts = [s[0] for s in schedule]
        extra = []
        for knot in current.knots:
            if knot >= t_end:
                break
            if knot not in starts:
                k = bisect.bisect_right(starts, knot) - 1
                extra.append((knot, schedule[k][1], schedule[k][2]))
        schedule = sorted([*schedule, *extra], key=lambda e: e[0])
    bounds = [s[0] for s in schedule[1:]] + [t_end]
    state = np.asarray(state0, dtype=float)
    ts, ys = [np.array([0.0])], [state[None, :]]
    for (t0, tau_u, tau_r), t1 in zip(schedule, bounds, strict=True):
        if t1 <= t0:
            continue

        def rhs(t, s, tau_u=tau_u, tau_r=tau_r):
            return derivative(s, tau_u, tau_r, dist(t, (s[3], s[4], s[5])), params, current, t)

        inside = None
        if t_eval is not None:
            inside = t_eval[(t_eval > t0) & (t_eval <= t1)]
            if inside.size == 0 or inside[-1] != t1:
                inside = np.append(inside, t1)
        if current is not None:
            current.hold(t0)  # the piece of a field whose rate jumps at its knots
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


def closed_loop(scenario, t_eval: np.ndarray, rtol: float = 1e-10, atol: float = 1e-10):
    """The scenario's closed loop as one continuous-time ODE, integrated by SciPy.

    Plant eqs. (1)-(3) plus the controller's own states (CT: xi, tau_c) with the controller
    evaluated continuously (no sample-and-hold): the limit the stepped MuJoCo loop converges
    to as its timestep shrinks. Needs a controller with a continuous-time form
    (:attr:`auv_mj.controllers.Controller.continuous`: CT has one, SMC does not). The
    disturbance's noise is piecewise constant over its sample time, so the integration
    restarts at every noise sample. Returns states (len(t_eval), 6 + own states): (x, y, psi,
    u, v, r, then CT's xi_x, xi_y, tau_cu, tau_cr).
    """

    ctl = scenario.controller()
    if not ctl.continuous:
        raise ValueError(f"controller {ctl.kind!r} has no continuous-time form")
    params = scenario.controller_params()
    vehicle = scenario.vehicle
    dist = Disturbance(scenario.disturbance, vehicle, scenario.t_end)
    traj = get_trajectory(scenario.table["trajectory"])
    limits = scenario.input_limits

    def rhs(t, s):
        meas, cstate = s[:6], ctl.state_from(s[6:])
        tau_u, tau_r = ctl.output(cstate, params)
        if limits is not None:
            tau_u = min(max(tau_u, -limits[0]), limits[0])
            tau_r = min(max(tau_r, -limits[1]), limits[1])
        rate = ctl.derivative(meas, traj.sample(t), cstate, params)
        plant = derivative(meas, tau_u, tau_r, dist(t, (s[3], s[4], s[5])), vehicle)
        return np.concatenate((plant, rate))

    init = scenario.table["initial"]
    state = np.array([*init["pose"], *init["velocity"], *ctl.initial_state(params)], float)
    ts = scenario.disturbance.noise_sample_time if scenario.disturbance.noise else scenario.t_end
    edges = np.append(np.arange(0.0, scenario.t_end, ts), scenario.t_end)
    out = np.empty((len(t_eval), state.size))
    if t_eval[0] == 0.0:
        out[0] = state
    for t0, t1 in itertools.pairwise(edges):
        dist.hold(t0)
        inside = t_eval[(t_eval > t0) & (t_eval <= t1)]
        sol = solve_ivp(
            rhs, (t0, t1), state, method="DOP853", rtol=rtol, atol=atol,
            t_eval=np.append(inside, t1) if inside.size == 0 or inside[-1] != t1 else inside,
        )  # fmt: skip
        if not sol.success:
            raise RuntimeError(f"reference integration failed: {sol.message}")
        idx = np.searchsorted(t_eval, sol.t)
        keep = (idx < len(t_eval)) & (t_eval[np.minimum(idx, len(t_eval) - 1)] == sol.t)
        out[idx[keep]] = sol.y.T[keep]
        state = sol.y[:, -1]
    return out


closed_loop_ct = closed_loop
"""The former name (the reference loop was CT's only)."""
