"""Depth and pitch autopilot on the stern planes, and the allocation of a horizontal command
to propeller and rudder: what flies the paper's horizontal controllers on the 6-DOF vehicle.

Not the paper (its model is planar): both are labelled beyond it in docs/6dof.md.

Depth (successive loops, Fossen 2021, Sec. 16.3 style): the outer loop turns the depth error
e_z = z - z_d (NED: positive when too deep) into a pitch command, PI with a clamp,
theta_d = sat(k_z e_z + k_iz integral(e_z), theta_max) (nose up to rise); the inner loop
pitches with the stern planes, delta_s = k_theta (theta - theta_d) + k_q q (a positive stern
plane pitches nose down). The integral is frozen while theta_d is clamped (anti-windup).

Allocation: the propeller gives the surge force, n = sign(tau_u) sqrt(|tau_u| / k_thrust) rpm;
the rudder gives the yaw moment, whose gain x_fin rudder_lift u_r |u_r| vanishes with speed,
so delta_r = tau_r / (x_fin rudder_lift u_r |u_r|), |u_r| floored at u_min, clipped to
+-fin_max. The largest yaw moment is therefore speed dependent
(:func:`auv_mj.hydro6.yaw_authority`), far below the CT law's fixed tau_r_max at the REMUS's
speeds: the allocation's clip is a second saturation the CT design does not know about
(docs/6dof.md). Pure: no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from auv_mj.controllers.base import NONNEGATIVE, check_params, param

from auv_mj.params6 import SixDofParams


@dataclass(frozen=True)
class DepthParams:
    """The ``[six_dof]`` scenario keys: the depth to hold and the autopilot's gains."""

    depth: float = param(10.0, unit="m", doc="depth held (NED z of the body origin)",
                         range=NONNEGATIVE)  # fmt: skip
    k_z: float = param(0.3, unit="rad/m", doc="depth-error gain of the pitch command")
    k_iz: float = param(0.02, unit="rad/(m s)", doc="depth-error integral gain",
                        range=NONNEGATIVE)  # fmt: skip
    theta_max: float = param(0.3490658503988659, unit="rad",
                             doc="clamp of the pitch command (20 deg)")  # fmt: skip
    k_theta: float = param(2.0, unit="rad/rad", doc="stern-plane angle per rad of pitch error")
    k_q: float = param(1.0, unit="rad s/rad", doc="stern-plane angle per rad/s of pitch rate",
                       range=NONNEGATIVE)  # fmt: skip
    u_min: float = param(0.3, unit="m/s", doc="speed floor of the rudder allocation")

    def __post_init__(self) -> None:
        check_params(self, "six_dof")


class AutopilotState(NamedTuple):
    """The autopilot's own state: the depth-error integral (m s) and the last pitch command
    theta_d (rad)."""

    integral: float = 0.0
    theta_d: float = 0.0


def autopilot_step(
    z: float, theta: float, q: float, dt: float, p: DepthParams, state: AutopilotState
) -> tuple[float, AutopilotState]:
    """(the stern-plane command rad, the new state) at depth ``z`` (m), pitch ``theta``
    (rad), pitch rate ``q`` (rad/s); the integral advances by ``dt`` (s) unless the pitch
    command is clamped (anti-windup)."""
    error = z - p.depth
    integral = state.integral
    raw = p.k_z * error + p.k_iz * integral
    theta_d = min(max(raw, -p.theta_max), p.theta_max)
    if raw == theta_d:  # not clamped: integrate (anti-windup)
        integral += error * dt
    return p.k_theta * (theta - theta_d) + p.k_q * q, AutopilotState(integral, theta_d)


class DepthAutopilot:
    """:func:`autopilot_step` with its state kept: :meth:`step` once per control step."""

    def __init__(self, params: DepthParams):
        self.params = params
        self.integral = 0.0
        self.theta_d = 0.0

    def reset(self) -> None:
        self.integral = 0.0
        self.theta_d = 0.0

    def step(self, z: float, theta: float, q: float, dt: float) -> float:
        """The stern-plane command (rad); advances the integral by ``dt`` (s)."""
        state = AutopilotState(self.integral, self.theta_d)
        command, (self.integral, self.theta_d) = autopilot_step(
            z, theta, q, dt, self.params, state
        )
        return command


class FinAllocation:
    """tau_u to the propeller's rpm, tau_r to the rudder (speed dependent, clipped)."""

    name = "fins"

    def apply(self, tau_u: float, tau_r: float, u_r: float, c: SixDofParams, u_min: float):
        """(rpm, rudder command rad, ideal body wrench or None) for (tau_u N, tau_r N m) at
        surge speed ``u_r`` (m/s)."""
        return propeller_rpm(tau_u, c), rudder_angle(tau_r, u_r, c, u_min), None


class DirectAllocation:
    """tau_u, tau_r applied as an ideal body-frame force and moment (propeller off, rudder
    centred): the paper's actuators on the 6-DOF hull."""

    name = "direct"

    def apply(self, tau_u: float, tau_r: float, u_r: float, c: SixDofParams, u_min: float):
        return 0.0, 0.0, (tau_u, 0.0, 0.0, 0.0, 0.0, tau_r)


ALLOCATIONS = {cls.name: cls for cls in (FinAllocation, DirectAllocation)}

NO_WRENCH = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def ideal_wrench(ideal) -> tuple[float, float, float, float, float, float]:
    """An allocation's ideal body wrench, the zero wrench for None."""
    if ideal is None:
        return NO_WRENCH
    return ideal
"""``six_dof.allocation`` -> how the horizontal command reaches the 6-DOF vehicle."""


def propeller_rpm(thrust: float, c: SixDofParams) -> float:
    """The rpm giving ``thrust`` (N) through the map k_thrust n|n|, clipped to +-rpm_max."""
    n = math.copysign(math.sqrt(abs(thrust) / c.k_thrust), thrust)
    return min(max(n, -c.rpm_max), c.rpm_max)


def rudder_angle(tau_r: float, u_r: float, c: SixDofParams, u_min: float) -> float:
    """The rudder angle (rad) giving yaw moment ``tau_r`` (N m) at surge speed ``u_r``
    through N = x_fin rudder_lift u|u| delta_r (:func:`auv_mj.hydro6.fin_wrench`), with |u|
    floored at ``u_min`` (keeping the sign; u = 0 counts as ahead); clipped to +-fin_max."""
    u = math.copysign(max(abs(u_r), u_min), u_r)
    delta = tau_r / (c.x_fin * c.rudder_lift * u * abs(u))
    return min(max(delta, -c.fin_max), c.fin_max)
