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
- :func:`general_passive`: any joint tree, through the body Jacobian J (nu = J qvel,
  nu_dot = J qacc + c): (M + J^T M_A J) qacc = F_o + J^T w - J^T M_A c, a full M_A allowed.
"""

from __future__ import annotations

import numpy as np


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


def body_jacobian(rot_t, jacp, jacr):
    """The body-frame Jacobian [R^T jacp; R^T jacr] (6 x nv) from MuJoCo's world-frame
    ``jacp``, ``jacr`` (3 x nv) and ``rot_t`` = R^T (world to body)."""
    return np.vstack((rot_t @ jacp, rot_t @ jacr))


def velocity_bias(rot_t, jacp_dot, jacr_dot, qvel, nu):
    """c of nu_dot = J qacc + c: the rate of the Jacobian along qvel, less omega x v_lin
    (the moving point in a rotating frame)."""
    lin, ang = nu[:3], nu[3:]
    return np.concatenate(
        (rot_t @ (jacp_dot @ qvel) - np.cross(ang, lin), rot_t @ (jacr_dot @ qvel))
    )


def general_passive(jac, c_bias, wrench, mass, forces, added):
    """The generalized force J^T (w - M_A nu_dot) to add to ``qfrc_passive``: ``wrench`` w
    is the body-frame hydrodynamic wrench, ``mass`` MuJoCo's joint-space M, ``forces``
    F_o = passive + applied + actuator - bias, ``added`` the 6 x 6 M_A."""
    jac_t_added = jac.T @ added
    qacc = np.linalg.solve(mass + jac_t_added @ jac, forces + jac.T @ wrench - jac_t_added @ c_bias)
    nu_dot = jac @ qacc + c_bias
    return jac.T @ (wrench - added @ nu_dot)
