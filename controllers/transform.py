"""Coordinate transformation of Section 3.2, eqs. (6)-(14): the reference point ahead of the hull.

The reference point (x_r, y_r) = (x, y) + l (cos psi, sin psi), eq. (6), is fully actuated
through (tau_u, tau_r): eta_2' = Phi(z) + Delta + g(psi) tau, eq. (13). Everything here is a
pure function of plain floats; the vehicle model enters only through
:func:`auv_mj.dynamics.f_uvr` (f_u, f_v, f_r of eq. (3)) and the masses of
:class:`auv_mj.params.VehicleParams`.

Units: positions and ``ell`` (the paper's l, renamed for ruff's E741) in m, psi in rad,
(u, v) in m/s, r in rad/s, eta_2 in m/s, Phi and Delta in m/s^2, tau_u in N, tau_r in N m,
g in 1/kg (column 1) and 1/(kg m) (column 2).
The measured state ``meas`` is ``(x, y, psi, u, v, r)`` as in :mod:`auv_mj.dynamics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from auv_mj.dynamics import f_uvr
from auv_mj.params import VehicleParams

Vec2 = tuple[float, float]


def reference_point(x: float, y: float, psi: float, ell: float) -> Vec2:
    """eta_1 = (x_r, y_r) of eq. (6), m."""
    return x + ell * math.cos(psi), y + ell * math.sin(psi)


def eta2(psi: float, u: float, v: float, r: float, ell: float) -> Vec2:
    """eta_2 = (x_r', y_r') of eq. (7), m/s."""
    c, s = math.cos(psi), math.sin(psi)
    return u * c - v * s - ell * r * s, u * s + v * c + ell * r * c


def f_xy(psi: float, u: float, v: float, r: float, ell: float) -> Vec2:
    """f_x(z), f_y(z) of eq. (9), m/s^2 (the velocity-product terms of eq. (8))."""
    c, s = math.cos(psi), math.sin(psi)
    w = v * r + ell * r * r
    return u * r * s + w * c, u * r * c - w * s


def F_xy(psi: float, u: float, v: float, r: float, ell: float, p: VehicleParams) -> Vec2:
    """F_x(z), F_y(z) of eqs. (11)-(12), m/s^2: f_u, f_v + l f_r of eq. (3) rotated to earth."""
    fu, fv, fr = f_uvr(u, v, r, p)
    c, s = math.cos(psi), math.sin(psi)
    w = fv + ell * fr
    return fu * c - w * s, fu * s + w * c


def phi(psi: float, u: float, v: float, r: float, ell: float, p: VehicleParams) -> Vec2:
    """Phi(z) = (F_x - f_x, F_y + f_y) of eq. (13), m/s^2.

    Composed from :func:`F_xy` and :func:`f_xy`; :func:`transform` computes the same in one
    fused pass for the per-step path (the tests hold the two against each other).
    """
    fx, fy = f_xy(psi, u, v, r, ell)
    big_fx, big_fy = F_xy(psi, u, v, r, ell, p)
    return big_fx - fx, big_fy + fy


def g_matrix(psi: float, ell: float, p: VehicleParams) -> tuple[Vec2, Vec2]:
    """g(psi) of eq. (14) as rows ((g11, g12), (g21, g22)).

    g = R(psi) diag(1/m11, l/m33), R the planar rotation: its columns are orthogonal, so
    g^T g = diag(1/m11^2, l^2/m33^2) for every psi and g is invertible for l > 0.
    """
    c, s = math.cos(psi), math.sin(psi)
    a, b = 1.0 / p.m11, ell / p.m33
    return (a * c, -b * s), (a * s, b * c)


def g_apply(psi: float, ell: float, p: VehicleParams, tau_u: float, tau_r: float) -> Vec2:
    """g(psi) (tau_u, tau_r), eq. (13)-(14), m/s^2."""
    c, s = math.cos(psi), math.sin(psi)
    a, b = tau_u / p.m11, ell * tau_r / p.m33
    return a * c - b * s, a * s + b * c


def g_transpose_apply(psi: float, ell: float, p: VehicleParams, wx: float, wy: float) -> Vec2:
    """g(psi)^T (wx, wy), used by eqs. (21)/(26)."""
    c, s = math.cos(psi), math.sin(psi)
    return (wx * c + wy * s) / p.m11, ell * (-wx * s + wy * c) / p.m33


def g_inverse_apply(psi: float, ell: float, p: VehicleParams, wx: float, wy: float) -> Vec2:
    """g(psi)^-1 (wx, wy) = diag(m11, m33/l) R(psi)^T (wx, wy), used by eq. (23)."""
    c, s = math.cos(psi), math.sin(psi)
    return p.m11 * (wx * c + wy * s), p.m33 * (-wx * s + wy * c) / ell


def delta_from_body(
    psi: float,
    tau_d: Sequence[float],
    ell: float,
    p: VehicleParams,
) -> Vec2:
    """Delta = (Delta_x, Delta_y) of eqs. (11)-(12), m/s^2, from the body-frame total
    disturbance (tau_d1 N, tau_d2 N, tau_d3 N m) of eq. (2)."""
    c, s = math.cos(psi), math.sin(psi)
    a = tau_d[0] / p.m11
    w = tau_d[1] / p.m22 + ell * tau_d[2] / p.m33
    return a * c - w * s, a * s + w * c


def eta2_dot(
    meas: Sequence[float],
    tau_u: float,
    tau_r: float,
    tau_d: Sequence[float],
    ell: float,
    p: VehicleParams,
) -> Vec2:
    """eta_2' = Phi(z) + Delta + g(psi) tau of eq. (13), m/s^2 (tau the applied input)."""
    _, _, psi, u, v, r = meas
    px, py = phi(psi, u, v, r, ell, p)
    dx, dy = delta_from_body(psi, tau_d, ell, p)
    gx, gy = g_apply(psi, ell, p, tau_u, tau_r)
    return px + dx + gx, py + dy + gy


class Transformed(NamedTuple):
    """The transformed state of one measurement: eta_1 (m), eta_2 (m/s), Phi (m/s^2),
    and cos/sin psi for reuse by g."""

    x_r: float
    y_r: float
    xr_dot: float
    yr_dot: float
    phi_x: float
    phi_y: float
    cos_psi: float
    sin_psi: float


def transform(meas: Sequence[float], ell: float, p: VehicleParams) -> Transformed:
    """eqs. (6), (7), (9), (11)-(13) for ``meas = (x, y, psi, u, v, r)`` in one pass."""
    x, y, psi, u, v, r = meas
    c, s = math.cos(psi), math.sin(psi)
    fu, fv, fr = f_uvr(u, v, r, p)
    w = fv + ell * fr  # eqs. (11)-(12)
    q = v * r + ell * r * r  # eq. (9)
    return Transformed(
        x + ell * c,  # eq. (6)
        y + ell * s,
        u * c - v * s - ell * r * s,  # eq. (7)
        u * s + v * c + ell * r * c,
        (fu * c - w * s) - (u * r * s + q * c),  # eq. (13): F_x - f_x
        (fu * s + w * c) + (u * r * c - q * s),  # F_y + f_y
        c,
        s,
    )
