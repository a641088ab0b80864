"""Body-frame forces of the 6-DOF vehicle (Prestero 2001), apart from -M_A nu_dot and weight.

One function per physical effect, each the single place its coefficients (:mod:`auv_mj.params6`)
enter an equation; :func:`body_wrench` sums the hydrodynamic ones. The MuJoCo plant applies
them through its exact added-mass callback (:mod:`auv_mj.plant`, weight by MuJoCo's gravity at
the centre of gravity); the analytic model (:mod:`auv_mj.dynamics6`) uses the same terms but
writes the rigid body, the added-mass Coriolis matrix and the hydrostatics its own way
(Fossen's matrix form), so the cross-check tests those independently. Plain floats: this runs
at every integrator stage.

Frames: body x forward, y starboard, z down; all velocities relative to the water (nu_r).
docs/6dof.md derives every term and lists Prestero's combined coefficients they reproduce.
"""

from __future__ import annotations

import math

from auv_mj.params6 import SixDofParams

Wrench = tuple[float, float, float, float, float, float]


def _momentum(row, nu: Wrench) -> float:
    """(M_A nu)_i for M_A's row i: its non-zero entries times nu, summed left to right."""
    acc = 0.0
    for j in range(6):
        if row[j] != 0.0:
            acc += row[j] * nu[j]
    return acc


def added_mass_wrench(nu: Wrench, rows) -> Wrench:
    """The ideal-fluid (Kirchhoff) force of a symmetric added mass M_A on a body moving at
    nu = (v_lin, omega), apart from -M_A nu_dot; ``rows`` is M_A by rows
    (:attr:`auv_mj.params6.SixDofParams.added_mass_rows`). With p = M_A nu,
    F = -omega x p_lin and M = -(v_lin x p_lin + omega x p_ang) (Fossen 2021, eq. (6.43)
    as -C_A(nu) nu). Workless (nu . wrench = 0); with Prestero's M_A it is his added-mass
    cross terms X_wq = Z_wdot, Y_ura = X_udot, N_uva = -(X_udot - Y_vdot), ... (docs/6dof.md)."""
    u, v, w, p, q, r = nu
    pu, pv, pw = _momentum(rows[0], nu), _momentum(rows[1], nu), _momentum(rows[2], nu)
    pp, pq, pr = _momentum(rows[3], nu), _momentum(rows[4], nu), _momentum(rows[5], nu)
    return (
        -(q * pw - r * pv),
        -(r * pu - p * pw),
        -(p * pv - q * pu),
        -((v * pw - w * pv) + (q * pr - r * pq)),
        -((w * pu - u * pw) + (r * pp - p * pr)),
        -((u * pv - v * pu) + (p * pq - q * pp)),
    )


def damping_wrench(nu: Wrench, c: SixDofParams) -> Wrench:
    """Linear damping and its cross terms, axial and cross-flow drag and body lift (Prestero
    2001, Sec. 4: X_uu, the cross-flow integrals Y_vv, Y_rr, ..., the body lift Y_uv_l |u| v
    and its moment N_uv_l u v; the linear cross terms Y_r r, Z_q q, M_w w, N_v v, which
    Prestero's set has not and Fodrea's revised one has, last). For u >= 0 this is
    Prestero's; the |u| of the lift force (ours) keeps it opposing the cross flow when the
    hull backs up, where its centre of pressure, and so the moment's sign, moves to the
    other end."""
    u, v, w, p, q, r = nu
    au, av, aw, ap, aq, ar = abs(u), abs(v), abs(w), abs(p), abs(q), abs(r)
    return (
        (c.X_u + c.X_uu * au) * u,
        (c.Y_v + c.Y_vv * av) * v + c.Y_rr * ar * r + c.Y_uv_l * au * v + c.Y_r * r,
        (c.Z_w + c.Z_ww * aw) * w + c.Z_qq * aq * q + c.Z_uw_l * au * w + c.Z_q * q,
        (c.K_p + c.K_pp * ap) * p,
        (c.M_q + c.M_qq * aq) * q + c.M_ww * aw * w + c.M_uw_l * u * w + c.M_w * w,
        (c.N_r + c.N_rr * ar) * r + c.N_vv * av * v + c.N_uv_l * u * v + c.N_v * v,
    )


def fin_wrench(nu: Wrench, delta_r: float, delta_s: float, c: SixDofParams) -> Wrench:
    """Lift of the rudder (angle ``delta_r``) and the stern planes (``delta_s``), rad, on the
    flow at the fins, linear in the effective angle of attack (no stall): the rudder's side
    force is rudder_lift (u|u| delta_r - |u| (v + x_fin r)) at x_fin, the stern planes' heave
    force -stern_lift (u|u| delta_s + |u| (w - x_fin q)). For u >= 0 these are Prestero's
    Y_uudr, Y_uvf, Y_urf, N_uudr, ... expanded (docs/6dof.md); the |u| (ours) keeps a fin's
    lift turning with the flow and its cross-flow term damping when the hull backs up."""
    u, v, w, _, q, r = nu
    x = c.x_fin
    au = abs(u)
    side = c.rudder_lift * (u * au * delta_r - au * (v + x * r))
    heave = -c.stern_lift * (u * au * delta_s + au * (w - x * q))
    return (0.0, side, heave, 0.0, -x * heave, x * side)


def propeller(n: float, c: SixDofParams) -> tuple[float, float]:
    """(thrust N along body x, roll torque N m) at ``n`` rpm: k_thrust n|n|, k_torque n|n|."""
    n2 = n * abs(n)
    return c.k_thrust * n2, c.k_torque * n2


def body_wrench(nu_r: Wrench, delta_r: float, delta_s: float, n: float, c: SixDofParams) -> Wrench:
    """Every hydrodynamic body-frame force at the water-relative velocity ``nu_r`` with fin
    angles ``delta_r``, ``delta_s`` (rad) and propeller speed ``n`` (rpm), apart from the
    added-mass acceleration term -M_A nu_dot and the hydrostatics."""
    a = added_mass_wrench(nu_r, c.added_mass_rows)
    d = damping_wrench(nu_r, c)
    f = fin_wrench(nu_r, delta_r, delta_s, c)
    thrust, torque = propeller(n, c)
    return (
        a[0] + d[0] + f[0] + thrust,
        a[1] + d[1] + f[1],
        a[2] + d[2] + f[2],
        a[3] + d[3] + f[3] + torque,
        a[4] + d[4] + f[4],
        a[5] + d[5] + f[5],
    )


def buoyancy_wrench(rot, c: SixDofParams) -> Wrench:
    """Buoyancy B, up (-z in NED), at the centre of buoyancy, in body axes; ``rot`` is the
    body-to-NED rotation (3 x 3, rows indexable). Weight is MuJoCo's gravity at the CG."""
    # body-frame buoyancy: R^T (0, 0, -B) = -B * (third row of R)
    fx, fy, fz = -c.B * rot[2][0], -c.B * rot[2][1], -c.B * rot[2][2]
    xb, yb, zb = c.x_b, c.y_b, c.z_b
    return (fx, fy, fz, yb * fz - zb * fy, zb * fx - xb * fz, xb * fy - yb * fx)


def servo_rate(command: float, angle: float, c: SixDofParams) -> float:
    """The fin servo, rad/s: first order toward ``command`` with time constant fin_tau,
    limited to +-fin_rate (the command itself clipped to +-fin_max)."""
    target = min(max(command, -c.fin_max), c.fin_max)
    rate = (target - angle) / c.fin_tau
    return min(max(rate, -c.fin_rate), c.fin_rate)


def yaw_authority(u_r: float, c: SixDofParams) -> float:
    """The largest yaw moment the rudder gives at surge speed ``u_r`` (N m):
    |x_fin| rudder_lift u_r^2 fin_max, apart from the fin's own sway and yaw-rate terms."""
    return abs(c.x_fin) * c.rudder_lift * u_r * u_r * c.fin_max


def speed(nu: Wrench) -> float:
    return math.sqrt(nu[0] * nu[0] + nu[1] * nu[1] + nu[2] * nu[2])
