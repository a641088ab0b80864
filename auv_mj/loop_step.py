"""The checks and the bookkeeping of one closed-loop step, written once.

:func:`auv_mj.simulation.run` (the Python loop), the compiled loop
(:mod:`auv_mj.native.loop`, which compiles these very functions) and the Gymnasium env call
them at every physics step: the divergence check on the measured state, the actuators' clamp
and the runaway check on the command, the per-step metrics (steps above the actuator caps,
total variation of the inputs) and the loop's own columns of a logged row
(:data:`auv_mj.signals.LOOP_SIGNALS`). Plain floats and tuples.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from auv_mj.limits import INPUT_LIMIT, SPEED_LIMIT
from auv_mj.signals import wrap_angle
from auv_mj.trajectories import desired_heading

# what the compiled drivers return (auv_mj.native.loop), for auv_mj.simulation.run to act on
CONTINUE, FULL, DONE, DIVERGED, RESET, RUNAWAY, BAD_INPUT, BAD_LOG = 0, 1, 2, 3, 4, 5, 6, 7


def state_ok(u: float, v: float, r: float) -> bool:
    """False when the body velocity has run away (|u| + |v| + |r| >= the speed limit) or is
    not finite."""
    return abs(u) + abs(v) + abs(r) < SPEED_LIMIT


def clamp(tau_u: float, tau_r: float, limits) -> tuple[float, float]:
    """The command clamped to the actuators' ``limits`` (tau_u N, tau_r N m), or as it is
    when ``limits`` is None."""
    if limits is None:
        return tau_u, tau_r
    return min(max(tau_u, -limits[0]), limits[0]), min(max(tau_r, -limits[1]), limits[1])


def command_ok(tau_u: float, tau_r: float) -> bool:
    """False when the command has run away (beyond the input limit) or is not finite."""
    return abs(tau_u) < INPUT_LIMIT and abs(tau_r) < INPUT_LIMIT


class StepMetrics(NamedTuple):
    """What the loop accumulates over every step: steps with |tau| above the scenario's
    caps, the total variation sum |delta tau| (N, N m), and the previous command."""

    over_u: int = 0
    over_r: int = 0
    tv_u: float = 0.0
    tv_r: float = 0.0
    prev_u: float = 0.0
    prev_r: float = 0.0
    started: bool = False


def accumulate(acc: StepMetrics, tau_u: float, tau_r: float, caps) -> StepMetrics:
    """``acc`` after a step that applied (tau_u, tau_r); ``caps`` = (tau_u,max, tau_r,max)."""
    over_u, over_r, tv_u, tv_r, prev_u, prev_r, started = acc
    if abs(tau_u) > caps[0]:
        over_u += 1
    if abs(tau_r) > caps[1]:
        over_r += 1
    if started:
        tv_u += abs(tau_u - prev_u)
        tv_r += abs(tau_r - prev_r)
    return StepMetrics(over_u, over_r, tv_u, tv_r, tau_u, tau_r, True)


def loop_row(t: float, meas, ref, ell: float, tau_u: float, tau_r: float, tau_d):
    """The loop's 20 columns of a logged row (:data:`auv_mj.signals.LOOP_SIGNALS`): time,
    the measured state, the desired point and heading, the reference point of eq. (6) at
    ``ell`` ahead, the applied command, both tracking errors, the heading error and the true
    disturbance ``tau_d``."""
    x, y, psi, u, v, r = meas
    c, s = math.cos(psi), math.sin(psi)
    x_r, y_r = x + ell * c, y + ell * s
    psi_d = desired_heading(ref)
    d1, d2, d3 = tau_d
    return (
        t, x, y, psi, u, v, r, ref.x, ref.y, psi_d, x_r, y_r, tau_u, tau_r,
        math.hypot(x - ref.x, y - ref.y),
        math.hypot(x_r - ref.x, y_r - ref.y),
        wrap_angle(psi - psi_d), d1, d2, d3,
    )  # fmt: skip
