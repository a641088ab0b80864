"""Compiled twins of the per-step functions: the hydrodynamics of eq. (2), eq. (3)'s f,
eq. (40), the paper's two trajectories, the CT + DO and SMC laws.

Each kernel is its Python counterpart rewritten over plain floats and float64 parameter
arrays (numba cannot take the frozen dataclasses), expression for expression in the same
order, so the two round identically. ``tests/test_native.py`` holds every kernel equal to its
counterpart on thousands of random states (Hypothesis) and whole runs of every built-in
scenario equal to the Python engine; the counterpart is named in each docstring. The
parameter layouts are built by the ``pack_*`` functions beside them, from the same objects
the Python path reads, so a coefficient has one source.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.native.compile import jit
from auv_mj.params import VehicleParams

# --- the vehicle: eq. (2)'s hydrodynamics and eq. (3)'s f -------------------------------------

VEHICLE_SIZE = 13
"""pack_vehicle layout: a1, a2, a6, l1, l2, l6, d1, d2, d6, m, m11, m22, m33."""


def pack_vehicle(p: VehicleParams) -> np.ndarray:
    """The coefficients :func:`planar_force` and :func:`f_uvr` read, from ``p``."""
    a1, a2, _, _, _, a6 = p.added_mass
    l1, l2, _, _, _, l6 = p.linear_damping
    d1, d2, _, _, _, d6 = p.quadratic_damping
    return np.array([a1, a2, a6, l1, l2, l6, d1, d2, d6, p.m, p.m11, p.m22, p.m33])


@jit
def planar_force(u, v, r, vp):
    """:func:`auv_mj.hydro.planar_force`."""
    a1, a2 = vp[0], vp[1]
    l1, l2, l6 = vp[3], vp[4], vp[5]
    d1, d2, d6 = vp[6], vp[7], vp[8]
    return (
        a2 * v * r - (l1 + d1 * abs(u)) * u,
        -a1 * u * r - (l2 + d2 * abs(v)) * v,
        (a1 - a2) * u * v - (l6 + d6 * abs(r)) * r,
    )


@jit
def f_uvr(u, v, r, vp):
    """:func:`auv_mj.dynamics.f_uvr`: f_u, f_v, f_r of eq. (3)."""
    hx, hy, hn = planar_force(u, v, r, vp)
    m = vp[9]
    return (m * v * r + hx) / vp[10], (-m * u * r + hy) / vp[11], hn / vp[12]


BODY_SIZE = 18
"""pack_body layout: added mass (6), linear damping (6), quadratic damping (6), 6-DOF order."""


def pack_body(p: VehicleParams) -> np.ndarray:
    """The coefficients :func:`body_force` reads, from ``p``."""
    return np.array([*p.added_mass, *p.linear_damping, *p.quadratic_damping], dtype=float)


@jit
def body_force(u, v, w, pr, q, r, bp):
    """:func:`auv_mj.hydro.body_force` (the 6-DOF Kirchhoff terms and damping)."""
    a1, a2, a3, a4, a5, a6 = bp[0], bp[1], bp[2], bp[3], bp[4], bp[5]
    l1, l2, l3, l4, l5, l6 = bp[6], bp[7], bp[8], bp[9], bp[10], bp[11]
    d1, d2, d3, d4, d5, d6 = bp[12], bp[13], bp[14], bp[15], bp[16], bp[17]
    pu, pv, pw, pp, pq, pr_ = a1 * u, a2 * v, a3 * w, a4 * pr, a5 * q, a6 * r
    fx = -(q * pw - r * pv)
    fy = -(r * pu - pr * pw)
    fz = -(pr * pv - q * pu)
    mx = -((v * pw - w * pv) + (q * pr_ - r * pq))
    my = -((w * pu - u * pw) + (r * pp - pr * pr_))
    mz = -((u * pv - v * pu) + (pr * pq - q * pp))
    return (
        fx - (l1 + d1 * abs(u)) * u,
        fy - (l2 + d2 * abs(v)) * v,
        fz - (l3 + d3 * abs(w)) * w,
        mx - (l4 + d4 * abs(pr)) * pr,
        my - (l5 + d5 * abs(q)) * q,
        mz - (l6 + d6 * abs(r)) * r,
    )


@jit
def solve(a, b, n):
    """x with A x = b for the n x n row-major ``a`` (overwritten) and ``b`` (overwritten with
    x): Gaussian elimination with partial pivoting (numpy's LAPACK solve in the Python handler;
    the two agree to rounding)."""
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(a[row * n + col]) > abs(a[pivot * n + col]):
                pivot = row
        if pivot != col:
            for j in range(n):
                a[col * n + j], a[pivot * n + j] = a[pivot * n + j], a[col * n + j]
            b[col], b[pivot] = b[pivot], b[col]
        inv = 1.0 / a[col * n + col]
        for row in range(col + 1, n):
            f = a[row * n + col] * inv
            if f != 0.0:
                for j in range(col, n):
                    a[row * n + j] -= f * a[col * n + j]
                b[row] -= f * b[col]
    for row in range(n - 1, -1, -1):
        acc = b[row]
        for j in range(row + 1, n):
            acc -= a[row * n + j] * b[j]
        b[row] = acc / a[row * n + row]


# --- eq. (40) -------------------------------------------------------------------------------

DISTURBANCE_SIZE = 12
"""pack_disturbance layout: uncertainty (3), constant (3), amplitude (3), frequency (3)."""


def pack_disturbance(params) -> np.ndarray:
    """eq. (40)'s coefficients from :class:`auv_mj.disturbances.DisturbanceParams`."""
    return np.array(
        [
            *params.uncertainty,
            *params.constant,
            *params.amplitude,
            *params.frequency,
        ],
        dtype=float,
    )


@jit
def eq40(t, f_u, f_v, f_r, dp, n1, n2, n3):
    """:meth:`auv_mj.disturbances.Disturbance.of_f` with the held noise (n1, n2, n3)."""
    return (
        dp[0] * f_u + dp[3] + dp[6] * math.sin(dp[9] * t) + n1,
        dp[1] * f_v + dp[4] + dp[7] * math.sin(dp[10] * t) + n2,
        dp[2] * f_r + dp[5] + dp[8] * math.sin(dp[11] * t) + n3,
    )


# --- the 6-DOF vehicle: auv_mj.hydro6 ---------------------------------------------------------

SIX_DOF_FIELDS = (
    "X_u", "X_uu", "Y_v", "Y_vv", "Y_rr", "Y_uv_l", "Z_w", "Z_ww", "Z_qq", "Z_uw_l",
    "K_p", "K_pp", "M_q", "M_qq", "M_ww", "M_uw_l", "N_r", "N_rr", "N_vv", "N_uv_l",
    "rudder_lift", "stern_lift", "x_fin", "k_thrust", "k_torque",
    "B", "x_b", "y_b", "z_b", "fin_max", "fin_rate", "fin_tau", "rpm_max",
)  # fmt: skip
"""pack_six_dof layout after M_A: these :class:`auv_mj.params6.SixDofParams` fields, in order."""
(
    S_X_U, S_X_UU, S_Y_V, S_Y_VV, S_Y_RR, S_Y_UV_L, S_Z_W, S_Z_WW, S_Z_QQ, S_Z_UW_L,
    S_K_P, S_K_PP, S_M_Q, S_M_QQ, S_M_WW, S_M_UW_L, S_N_R, S_N_RR, S_N_VV, S_N_UV_L,
    S_RUDDER_LIFT, S_STERN_LIFT, S_X_FIN, S_K_THRUST, S_K_TORQUE,
    S_B, S_X_B, S_Y_B, S_Z_B, S_FIN_MAX, S_FIN_RATE, S_FIN_TAU, S_RPM_MAX,
) = range(36, 36 + len(SIX_DOF_FIELDS))  # fmt: skip
SIX_DOF_SIZE = 36 + len(SIX_DOF_FIELDS)
"""pack_six_dof layout: M_A (36, row-major), then :data:`SIX_DOF_FIELDS`."""


def pack_six_dof(c) -> np.ndarray:
    """The coefficients the 6-DOF kernels read, from :class:`auv_mj.params6.SixDofParams`."""
    out = np.zeros(SIX_DOF_SIZE)
    out[:36] = np.asarray(c.added_mass, dtype=float).reshape(-1)
    out[36:] = [float(getattr(c, name)) for name in SIX_DOF_FIELDS]
    return out


@jit
def _momentum_row(sp, i, u, v, w, p, q, r):
    """(M_A nu)_i as :func:`auv_mj.hydro6.added_mass_wrench` sums it: left to right, the
    zero entries of M_A skipped."""
    acc = 0.0
    k = i * 6
    if sp[k] != 0.0:
        acc += sp[k] * u
    if sp[k + 1] != 0.0:
        acc += sp[k + 1] * v
    if sp[k + 2] != 0.0:
        acc += sp[k + 2] * w
    if sp[k + 3] != 0.0:
        acc += sp[k + 3] * p
    if sp[k + 4] != 0.0:
        acc += sp[k + 4] * q
    if sp[k + 5] != 0.0:
        acc += sp[k + 5] * r
    return acc


@jit
def added_mass_wrench6(u, v, w, p, q, r, sp):
    """:func:`auv_mj.hydro6.added_mass_wrench` with the full M_A of ``sp``."""
    pu = _momentum_row(sp, 0, u, v, w, p, q, r)
    pv = _momentum_row(sp, 1, u, v, w, p, q, r)
    pw = _momentum_row(sp, 2, u, v, w, p, q, r)
    pp = _momentum_row(sp, 3, u, v, w, p, q, r)
    pq = _momentum_row(sp, 4, u, v, w, p, q, r)
    pr = _momentum_row(sp, 5, u, v, w, p, q, r)
    return (
        -(q * pw - r * pv),
        -(r * pu - p * pw),
        -(p * pv - q * pu),
        -((v * pw - w * pv) + (q * pr - r * pq)),
        -((w * pu - u * pw) + (r * pp - p * pr)),
        -((u * pv - v * pu) + (p * pq - q * pp)),
    )


@jit
def damping_wrench6(u, v, w, p, q, r, sp):
    """:func:`auv_mj.hydro6.damping_wrench`."""
    au, av, aw, ap, aq, ar = abs(u), abs(v), abs(w), abs(p), abs(q), abs(r)
    return (
        (sp[S_X_U] + sp[S_X_UU] * au) * u,
        (sp[S_Y_V] + sp[S_Y_VV] * av) * v + sp[S_Y_RR] * ar * r + sp[S_Y_UV_L] * au * v,
        (sp[S_Z_W] + sp[S_Z_WW] * aw) * w + sp[S_Z_QQ] * aq * q + sp[S_Z_UW_L] * au * w,
        (sp[S_K_P] + sp[S_K_PP] * ap) * p,
        (sp[S_M_Q] + sp[S_M_QQ] * aq) * q + sp[S_M_WW] * aw * w + sp[S_M_UW_L] * u * w,
        (sp[S_N_R] + sp[S_N_RR] * ar) * r + sp[S_N_VV] * av * v + sp[S_N_UV_L] * u * v,
    )


@jit
def fin_wrench6(u, v, w, q, r, delta_r, delta_s, sp):
    """:func:`auv_mj.hydro6.fin_wrench`."""
    x = sp[S_X_FIN]
    au = abs(u)
    side = sp[S_RUDDER_LIFT] * (u * au * delta_r - au * (v + x * r))
    heave = -sp[S_STERN_LIFT] * (u * au * delta_s + au * (w - x * q))
    return (0.0, side, heave, 0.0, -x * heave, x * side)


@jit
def propeller6(n, sp):
    """:func:`auv_mj.hydro6.propeller`: (thrust, roll torque) at ``n`` rpm."""
    n2 = n * abs(n)
    return sp[S_K_THRUST] * n2, sp[S_K_TORQUE] * n2


@jit
def body_wrench6(u, v, w, p, q, r, delta_r, delta_s, n, sp):
    """:func:`auv_mj.hydro6.body_wrench` at nu_r = (u, v, w, p, q, r)."""
    a = added_mass_wrench6(u, v, w, p, q, r, sp)
    d = damping_wrench6(u, v, w, p, q, r, sp)
    f = fin_wrench6(u, v, w, q, r, delta_r, delta_s, sp)
    thrust, torque = propeller6(n, sp)
    return (
        a[0] + d[0] + f[0] + thrust,
        a[1] + d[1] + f[1],
        a[2] + d[2] + f[2],
        a[3] + d[3] + f[3] + torque,
        a[4] + d[4] + f[4],
        a[5] + d[5] + f[5],
    )


@jit
def buoyancy_wrench6(r20, r21, r22, sp):
    """:func:`auv_mj.hydro6.buoyancy_wrench` from the body-to-NED rotation's third row."""
    fx, fy, fz = -sp[S_B] * r20, -sp[S_B] * r21, -sp[S_B] * r22
    xb, yb, zb = sp[S_X_B], sp[S_Y_B], sp[S_Z_B]
    return (fx, fy, fz, yb * fz - zb * fy, zb * fx - xb * fz, xb * fy - yb * fx)


@jit
def servo_rate6(command, angle, sp):
    """:func:`auv_mj.hydro6.servo_rate`."""
    target = min(max(command, -sp[S_FIN_MAX]), sp[S_FIN_MAX])
    rate = (target - angle) / sp[S_FIN_TAU]
    return min(max(rate, -sp[S_FIN_RATE]), sp[S_FIN_RATE])
