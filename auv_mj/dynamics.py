"""The analytic 3-DOF model of the seed paper, eqs. (1)-(3): one pure function of state.

State order everywhere: ``(x, y, psi, u, v, r)``: earth-frame position (m) and heading (rad),
body-frame surge and sway velocity (m/s) and yaw rate (rad/s). Inputs: surge force tau_u (N)
and yaw moment tau_r (N m). Disturbance: the body-frame total disturbance
``(tau_d1, tau_d2, tau_d3)`` of eq. (2).

The controllers use :func:`f_uvr` (f_u, f_v, f_r of eq. (3)); the tests integrate
:func:`derivative` with SciPy as the reference for the MuJoCo plant.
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


def derivative(
    state,
    tau_u: float,
    tau_r: float,
    tau_d: tuple[float, float, float],
    p: VehicleParams,
) -> np.ndarray:
    """Time derivative of ``(x, y, psi, u, v, r)``: eqs. (1) and (3)."""
    _, _, psi, u, v, r = (float(s) for s in state)
    return np.array(kinematics(psi, u, v, r) + body_acceleration(u, v, r, tau_u, tau_r, tau_d, p))


def kinetic_energy(u: float, v: float, r: float, p: VehicleParams) -> float:
    """1/2 nu^T M nu with M = diag(m11, m22, m33), rigid plus added mass (J)."""
    return 0.5 * (p.m11 * u * u + p.m22 * v * v + p.m33 * r * r)
