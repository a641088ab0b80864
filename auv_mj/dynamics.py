"""The analytic 3-DOF model of the seed paper, eqs. (1)-(3): one pure function of state.

State order everywhere: ``(x, y, psi, u, v, r)``: earth-frame position (m) and heading (rad),
body-frame surge and sway velocity (m/s) and yaw rate (rad/s). Inputs: surge force tau_u (N)
and yaw moment tau_r (N m). Disturbance: the body-frame total disturbance
``(tau_d1, tau_d2, tau_d3)`` of eq. (2).

The controllers use :func:`f_uvr` (f_u, f_v, f_r of eq. (3)); the tests integrate
:func:`derivative` with SciPy as the reference for the MuJoCo plant.

Ocean currents (not the paper; ``docs/plant.md``): with a current field
(:mod:`auv_mj.currents`) the added-mass, Munk and damping terms act on nu_r = nu - nu_c and the
added mass feels the current's rate, ``M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r)
nu_r + D(nu_r) nu_r = tau + tau_d``: the same as eq. (3) with the extra body-frame force
:func:`current_force`, ``tau_c = h(nu_r) + M_A nu_c_dot - h(nu)``.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.hydro import planar_force
from auv_mj.params import VehicleParams


def f_uvr(u: float, v: float, r: float, p: VehicleParams) -> tuple[float, float, float]:
    """f_u, f_v, f_r of eq. (3), in m/s^2 and rad/s^2.

    m11 f_u = m22 v r + X_u u + X_|u|u |u| u, and likewise for sway and yaw: the rigid-body
    Coriolis terms (m v r, -m u r, 0) plus the hydrodynamic force of :mod:`auv_mj.hydro`.
    """
    hx, hy, hn = planar_force(u, v, r, p)
    m = p.m
    return (m * v * r + hx) / p.m11, (-m * u * r + hy) / p.m22, hn / p.m33


def f_uvr_current(
    u: float, v: float, r: float, uc: float, vc: float, ucd: float, vcd: float, p: VehicleParams
) -> tuple[float, float, float]:
    """f of eq. (3) in a current: rigid-body Coriolis terms on nu, the hydrodynamic force on
    nu_r = (u - u_c, v - v_c, r), plus M_A nu_c_dot (the added mass of the water the current
    accelerates past the hull); (u_c, v_c) and their rate from :func:`auv_mj.currents.body_current`.
    """
    hx, hy, hn = planar_force(u - uc, v - vc, r, p)
    a1, a2, _, _, _, _ = p.added_mass
    m = p.m
    return (
        (m * v * r + hx + a1 * ucd) / p.m11,
        (-m * u * r + hy + a2 * vcd) / p.m22,
        hn / p.m33,
    )


def current_force(
    u: float, v: float, r: float, uc: float, vc: float, ucd: float, vcd: float, p: VehicleParams
) -> tuple[float, float, float]:
    """tau_c = h(nu_r) + M_A nu_c_dot - h(nu) (N, N, N m): what the current adds to the
    still-water model of eq. (2), as a body-frame force. The motion in a current is exactly
    eq. (3) with tau_d + tau_c in place of tau_d."""
    rx, ry, rn = planar_force(u - uc, v - vc, r, p)
    hx, hy, hn = planar_force(u, v, r, p)
    a1, a2, _, _, _, _ = p.added_mass
    return rx + a1 * ucd - hx, ry + a2 * vcd - hy, rn - hn


def body_acceleration(
    u: float,
    v: float,
    r: float,
    tau_u: float,
    tau_r: float,
    tau_d: tuple[float, float, float],
    p: VehicleParams,
) -> tuple[float, float, float]:
    """(u_dot, v_dot, r_dot) of eq. (3): f + M^-1 (tau + tau_d); sway is unactuated."""
    fu, fv, fr = f_uvr(u, v, r, p)
    return (
        fu + (tau_u + tau_d[0]) / p.m11,
        fv + tau_d[1] / p.m22,
        fr + (tau_r + tau_d[2]) / p.m33,
    )


def kinematics(psi: float, u: float, v: float, r: float) -> tuple[float, float, float]:
    """(x_dot, y_dot, psi_dot) of eq. (1)."""
    c, s = math.cos(psi), math.sin(psi)
    return u * c - v * s, u * s + v * c, r


def body_velocity(psi: float, x_dot: float, y_dot: float) -> tuple[float, float]:
    """(u, v): the earth-frame velocity (x_dot, y_dot) in body axes, eq. (1) inverted."""
    c, s = math.cos(psi), math.sin(psi)
    return c * x_dot + s * y_dot, -s * x_dot + c * y_dot


def derivative(
    state,
    tau_u: float,
    tau_r: float,
    tau_d: tuple[float, float, float],
    p: VehicleParams,
    current=None,
    t: float = 0.0,
) -> np.ndarray:
    """Time derivative of ``(x, y, psi, u, v, r)``: eqs. (1) and (3).

    ``current``: an :class:`auv_mj.currents.CurrentField` (None: still water), sampled at
    time ``t`` and the state's position."""
    x, y, psi, u, v, r = (float(s) for s in state)
    if current is None:
        return np.array(
            kinematics(psi, u, v, r) + body_acceleration(u, v, r, tau_u, tau_r, tau_d, p)
        )
    from auv_mj.currents import body_current

    xd, yd, rd = kinematics(psi, u, v, r)
    c, s = math.cos(psi), math.sin(psi)
    uc, vc, ucd, vcd = body_current(current.sample(t, x, y), c, s, xd, yd, r)
    fu, fv, fr = f_uvr_current(u, v, r, uc, vc, ucd, vcd, p)
    return np.array(
        (
            xd,
            yd,
            rd,
            fu + (tau_u + tau_d[0]) / p.m11,
            fv + tau_d[1] / p.m22,
            fr + (tau_r + tau_d[2]) / p.m33,
        )
    )


def kinetic_energy(u: float, v: float, r: float, p: VehicleParams) -> float:
    """1/2 nu^T M nu with M = diag(m11, m22, m33), rigid plus added mass (J)."""
    return 0.5 * (p.m11 * u * u + p.m22 * v * v + p.m33 * r * r)
