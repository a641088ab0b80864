"""The exact added-mass solve: the hydrodynamic generalized force of one integrator stage.

MuJoCo cannot hold an added mass that depends on the body's orientation, so the plant's
control callback solves eq. (2) itself at every stage: with every other generalized force
F_o known (passive, applied, actuator; minus the bias), the body-frame acceleration nu_dot
follows from (M_RB + M_A) nu_dot = F_b + h(nu_r) + tau_d, and the callback adds the
hydrodynamic wrench h + tau_d - M_A nu_dot. MuJoCo then integrates with the rigid mass
alone and gets the acceleration of the full model (docs/plant.md derives it).

Both engines call these functions: the Python handlers of :mod:`auv_mj.plant` as they are,
the compiled ones of :mod:`auv_mj.native.hydro` compiled (:mod:`auv_mj.native.pure`).

- :func:`planar_f`, :func:`planar_passive`: the planar hull (slide x, slide y, hinge z at the
  body origin), in closed form: M is diagonal there, so nu_dot = f + M^-1 (F_b + tau_d),
  with f the f_u, f_v, f_r of eq. (3).
- :func:`body_kinematics`, :func:`general_passive`: any joint tree, through the body
  Jacobian J (nu = J qvel, nu_dot = J qacc + c): (M + J^T M_A J) qacc = F_o + J^T w -
  J^T M_A c, a full M_A allowed, solved by :func:`solve` (Gaussian elimination with
  partial pivoting). Written over flat sequences (Python lists, or arrays when compiled)
  in plain loops, so one source serves both engines.
"""

from __future__ import annotations

from typing import NamedTuple


def planar_f(h, u: float, v: float, r: float, m_lin: float, inv) -> tuple[float, float, float]:
    """f_u, f_v, f_r of eq. (3) from the hydrodynamic force ``h`` = (X, Y, N) at body
    velocity (u, v, r), the rigid mass ``m_lin`` (kg) and ``inv`` = 1 / (m11, m22, m33)
    (the plant's own rigid mass and inertia plus the added mass)."""
    hx, hy, hn = h
    inv_u, inv_v, inv_r = inv
    return (hx + m_lin * v * r) * inv_u, (hy - m_lin * u * r) * inv_v, hn * inv_r


def planar_passive(c: float, s: float, passive, applied, actuator, h, f, tau_d, a, inv):
    """The new ``qfrc_passive`` of the planar hull (x, y, psi) at heading cos/sin (c, s):
    the other generalized forces F_o = passive + applied + actuator in body axes, the
    accelerations nu_dot = f + M^-1 (F_b + tau_d), and the wrench h + tau_d - M_A nu_dot
    rotated back and added to ``passive``; ``a`` = (a1, a2, a6) the added mass diagonal."""
    p0, p1, p2 = passive
    q0, q1, q2 = applied
    t0, t1, t2 = actuator
    fx, fy, fn = p0 + q0 + t0, p1 + q1 + t1, p2 + q2 + t2
    fbu, fbv = c * fx + s * fy, -s * fx + c * fy
    hx, hy, hn = h
    f_u, f_v, f_r = f
    d1, d2, d3 = tau_d
    inv_u, inv_v, inv_r = inv
    a1, a2, a6 = a
    u_dot = f_u + (fbu + d1) * inv_u
    v_dot = f_v + (fbv + d2) * inv_v
    r_dot = f_r + (fn + d3) * inv_r
    bx = hx + d1 - a1 * u_dot
    by = hy + d2 - a2 * v_dot
    return p0 + c * bx - s * by, p1 + s * bx + c * by, p2 + hn + d3 - a6 * r_dot


class Workspace(NamedTuple):
    """The general solve's scratch (flat sequences, reused at every evaluation): the body
    Jacobian J (6 x nv), nu, c, J_dot qvel (world, linear then angular), J^T M_A (nv x 6),
    the right-hand side (then qacc), the matrix M + J^T M_A J, w - M_A nu_dot, nu_dot and
    the result (nv)."""

    jac: list
    nu: list
    c: list
    wpr: list
    jta: list
    rhs: list
    lhs: list
    w: list
    nu_dot: list
    out: list


def workspace_sizes(nv: int) -> tuple[int, ...]:
    """The length of each :class:`Workspace` field for ``nv`` degrees of freedom."""
    return (6 * nv, 6, 6, 6, 6 * nv, nv, nv * nv, 6, 6, nv)


def workspace(nv: int) -> Workspace:
    """A :class:`Workspace` of Python lists (the compiled handler carves one out of its
    context instead)."""
    return Workspace(*([0.0] * n for n in workspace_sizes(nv)))


def body_kinematics(nv: int, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, ws: Workspace) -> None:
    """J, nu and c of a body into ``ws`` (``ws.jac``, ``ws.nu``, ``ws.c``) from MuJoCo's
    world-frame Jacobians ``jacp``, ``jacr`` and their rates (3 x ``nv``, row-major, flat),
    its body-to-world rotation ``rot`` (3 x 3, flat) and ``qvel``: the body-frame Jacobian
    J = [R^T jacp; R^T jacr] (6 x nv, flat), nu = J qvel, and c of nu_dot = J qacc + c (the
    Jacobian's rate along qvel, less omega x v_lin)."""
    jac, nu, c, wpr = ws.jac, ws.nu, ws.c, ws.wpr
    for i in range(6):
        wpr[i] = 0.0
        nu[i] = 0.0
        c[i] = 0.0
    for i in range(3):
        for j in range(nv):
            wpr[i] += jacp_dot[i * nv + j] * qvel[j]
            wpr[i + 3] += jacr_dot[i * nv + j] * qvel[j]
    for i in range(3):
        for j in range(nv):
            sp = 0.0
            sr = 0.0
            for k in range(3):
                sp += rot[k * 3 + i] * jacp[k * nv + j]
                sr += rot[k * 3 + i] * jacr[k * nv + j]
            jac[i * nv + j] = sp
            jac[(i + 3) * nv + j] = sr
    for i in range(6):
        for j in range(nv):
            nu[i] += jac[i * nv + j] * qvel[j]
    for i in range(3):
        for k in range(3):
            c[i] += rot[k * 3 + i] * wpr[k]
            c[i + 3] += rot[k * 3 + i] * wpr[k + 3]
    c[0] -= nu[4] * nu[2] - nu[5] * nu[1]
    c[1] -= nu[5] * nu[0] - nu[3] * nu[2]
    c[2] -= nu[3] * nu[1] - nu[4] * nu[0]


def solve(a, b, n: int) -> None:
    """x with A x = b for the n x n row-major ``a`` (overwritten) and ``b`` (overwritten with
    x): Gaussian elimination with partial pivoting."""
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


def general_passive(nv: int, wrench, mass, forces, added, ws: Workspace) -> None:
    """The generalized force J^T (w - M_A nu_dot) to add to ``qfrc_passive``, into
    ``ws.out`` (nv values): J and c from :func:`body_kinematics` in ``ws``, ``wrench`` w the
    body-frame hydrodynamic wrench (6), ``mass`` MuJoCo's joint-space M (nv x nv, flat),
    ``forces`` F_o = passive + applied + actuator - bias (nv), ``added`` M_A (6 x 6, flat;
    its zero entries skipped)."""
    jac, c, jta, rhs, lhs = ws.jac, ws.c, ws.jta, ws.rhs, ws.lhs
    w, nu_dot, out = ws.w, ws.nu_dot, ws.out
    for i in range(6 * nv):  # J^T M_A, nv x 6
        jta[i] = 0.0
    for i in range(6):
        for k in range(6):
            a_ik = added[i * 6 + k]
            if a_ik != 0.0:
                for j in range(nv):
                    jta[j * 6 + k] += jac[i * nv + j] * a_ik
    for j in range(nv):  # F_o + J^T w - J^T M_A c
        jw = 0.0
        jc = 0.0
        for i in range(6):
            jw += jac[i * nv + j] * wrench[i]
            jc += jta[j * 6 + i] * c[i]
        rhs[j] = (forces[j] + jw) - jc
    for a in range(nv):  # M + J^T M_A J
        for b in range(nv):
            acc = 0.0
            for k in range(6):
                acc += jta[a * 6 + k] * jac[k * nv + b]
            lhs[a * nv + b] = mass[a * nv + b] + acc
    solve(lhs, rhs, nv)  # rhs is qacc now
    for i in range(6):  # nu_dot = J qacc + c
        acc = 0.0
        for j in range(nv):
            acc += jac[i * nv + j] * rhs[j]
        nu_dot[i] = acc + c[i]
    for i in range(6):  # w - M_A nu_dot
        acc = 0.0
        for k in range(6):
            a_ik = added[i * 6 + k]
            if a_ik != 0.0:
                acc += a_ik * nu_dot[k]
        w[i] = wrench[i] - acc
    for j in range(nv):
        acc = 0.0
        for i in range(6):
            acc += jac[i * nv + j] * w[i]
        out[j] = acc
