"""The analytic model against the paper's equations as printed, and the hydro reductions."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from auv_mj.dynamics import body_acceleration, derivative, f_uvr, kinetic_energy
from auv_mj.hydro import body_force, planar_force
from auv_mj.params import REMUS100

speeds = st.floats(-3.0, 3.0, allow_nan=False)


@given(speeds, speeds, speeds)
def test_f_uvr_is_eq_3_as_printed(u, v, r):
    p = REMUS100
    # eq. (3), transcribed literally from the paper (with X_|u|u written X_uu and so on)
    f_u = (p.m22 * v * r + p.X_u * u + p.X_uu * abs(u) * u) / p.m11
    f_v = (-p.m11 * u * r + p.Y_v * v + p.Y_vv * abs(v) * v) / p.m22
    f_r = ((p.m11 - p.m22) * u * v + p.N_r * r + p.N_rr * abs(r) * r) / p.m33
    np.testing.assert_allclose(f_uvr(u, v, r, p), (f_u, f_v, f_r), rtol=1e-12, atol=1e-12)


@given(speeds, speeds, speeds)
def test_planar_force_is_the_6dof_body_force_in_the_plane(u, v, r):
    full = body_force((u, v, 0.0, 0.0, 0.0, r), REMUS100)
    assert full[2] == full[3] == full[4] == 0.0  # the plane is invariant
    np.testing.assert_allclose(
        planar_force(u, v, r, REMUS100), (full[0], full[1], full[5]), rtol=1e-12, atol=1e-12
    )


def test_eq_2_balances_with_the_derivative():
    p = REMUS100
    state = (1.0, 2.0, 0.4, 0.8, -0.1, 0.2)
    tau_u, tau_r, tau_d = 12.0, -3.0, (1.0, 2.0, -0.5)
    _, _, _, ud, vd, rd = derivative(state, tau_u, tau_r, tau_d, p)
    u, v, r = state[3:]
    # eq. (2): left-hand sides minus right-hand sides vanish
    assert (
        abs(p.m11 * ud - p.m22 * v * r - p.X_u * u - p.X_uu * abs(u) * u - tau_u - tau_d[0]) < 1e-12
    )
    assert abs(p.m22 * vd + p.m11 * u * r - p.Y_v * v - p.Y_vv * abs(v) * v - tau_d[1]) < 1e-12
    assert (
        abs(
            p.m33 * rd
            + (p.m22 - p.m11) * u * v
            - p.N_r * r
            - p.N_rr * abs(r) * r
            - tau_r
            - tau_d[2]
        )
        < 1e-12
    )
    assert body_acceleration(u, v, r, tau_u, tau_r, tau_d, p) == (ud, vd, rd)


def test_kinematics_rotate_body_velocity_to_earth():
    d = derivative((0.0, 0.0, np.pi / 2, 1.0, 0.5, 0.1), 0.0, 0.0, (0.0, 0.0, 0.0), REMUS100)
    np.testing.assert_allclose(d[:3], (-0.5, 1.0, 0.1), atol=1e-15)  # eq. (1)


@given(speeds, speeds, speeds)
def test_munk_and_coriolis_terms_do_no_work(u, v, r):
    # Without damping, d/dt of 1/2 nu^T M nu is zero: the Coriolis/Munk terms are power-free.
    p = REMUS100.replace(X_u=0.0, Y_v=0.0, N_r=0.0, X_uu=0.0, Y_vv=0.0, N_rr=0.0)
    ud, vd, rd = body_acceleration(u, v, r, 0.0, 0.0, (0.0, 0.0, 0.0), p)
    power = p.m11 * u * ud + p.m22 * v * vd + p.m33 * r * rd
    assert abs(power) < 1e-9 * (1.0 + kinetic_energy(u, v, r, p))
