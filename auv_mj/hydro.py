"""Body-frame hydrodynamic force: added-mass Coriolis/Munk terms and damping.

One function, used by both the MuJoCo plant (which supplies the rigid-body part itself) and
the analytic model (which adds the rigid-body Coriolis terms to it). Plain floats: this runs
inside the MuJoCo callback at every integrator stage, where numpy's per-call cost dominates.

With diagonal added mass M_A and nu = (v_lin, omega), the Kirchhoff force of the fluid on the
body, apart from the acceleration term -M_A nu_dot, is

    F = -omega x p_lin,         M = -(v_lin x p_lin + omega x p_ang),
    p = (p_lin, p_ang) = M_A nu,

and the damping is -D_l nu - D_q |nu| nu (diagonal). In the horizontal plane this is exactly
the hydrodynamic part of the paper's eq. (2) (see docs/plant.md).
"""

from __future__ import annotations

from auv_mj.params import VehicleParams


def body_force(
    nu: tuple[float, float, float, float, float, float], p: VehicleParams
) -> tuple[float, float, float, float, float, float]:
    """Hydrodynamic body-frame wrench (N, N m) at body velocity nu = (u, v, w, p, q, r).

    Excludes the added-mass acceleration term -M_A nu_dot, which the caller handles exactly.
    """
    u, v, w, pr, q, r = nu
    a1, a2, a3, a4, a5, a6 = p.added_mass
    l1, l2, l3, l4, l5, l6 = p.linear_damping
    d1, d2, d3, d4, d5, d6 = p.quadratic_damping
    # momenta p = M_A nu
    pu, pv, pw, pp, pq, pr_ = a1 * u, a2 * v, a3 * w, a4 * pr, a5 * q, a6 * r
    # -omega x p_lin
    fx = -(q * pw - r * pv)
    fy = -(r * pu - pr * pw)
    fz = -(pr * pv - q * pu)
    # -(v_lin x p_lin + omega x p_ang)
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


def planar_force(u: float, v: float, r: float, p: VehicleParams) -> tuple[float, float, float]:
    """Surge force, sway force and yaw moment of :func:`body_force` with w = p = q = 0.

    Written out (a test holds it equal to :func:`body_force`) because it runs at every
    integrator stage of the planar plant: the hydrodynamic part of eq. (2),
    X = -Y_vdot v r + X_u u + X_|u|u |u| u, Y = X_udot u r + ..., N = (Y_vdot - X_udot) u v + ...
    """
    a1, a2, _, _, _, _ = p.added_mass
    l1, l2, _, _, _, l6 = p.linear_damping
    d1, d2, _, _, _, d6 = p.quadratic_damping
    return (
        a2 * v * r - (l1 + d1 * abs(u)) * u,
        -a1 * u * r - (l2 + d2 * abs(v)) * v,
        (a1 - a2) * u * v - (l6 + d6 * abs(r)) * r,
    )
