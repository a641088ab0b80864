"""Fodrea's revised linear sway-yaw coefficients (auv_mj.fodrea) and the variant that
carries them (models/remus100_6dof_fodrea): its linearised derivatives are Fodrea's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from auv_mj import fodrea, hydro6, vehicles

U0 = fodrea.U0


def _derivatives(six) -> dict[str, float]:
    """Central differences of hydro6.body_wrench at nu = (U0, 0, ...): the sway-yaw
    hydrodynamic derivatives (the rigid body's -m u r apart) and the rudder's. The cross-flow
    drag (|v| v, ...) has no linear part at v = r = 0 but would add Y_vv eps to a central
    difference: it is set to zero here."""
    eps = 1e-7
    six = six.replace(Y_vv=0.0, Y_rr=0.0, N_vv=0.0, N_rr=0.0)

    def wrench(v=0.0, r=0.0, delta=0.0):
        return np.array(hydro6.body_wrench((U0, v, 0, 0, 0, r), delta, 0.0, 0.0, six))

    dv = (wrench(v=eps) - wrench(v=-eps)) / (2 * eps)
    dr = (wrench(r=eps) - wrench(r=-eps)) / (2 * eps)
    dd = (wrench(delta=eps) - wrench(delta=-eps)) / (2 * eps)
    return {"Y_v": dv[1], "N_v": dv[5], "Y_r": dr[1], "N_r": dr[5], "Y_dr": dd[1], "N_dr": dd[5]}


def test_the_files_derivatives_at_1_5_m_s():
    d = fodrea.derivatives()
    assert d["Y_v"] == pytest.approx(-65.55, abs=0.005)
    assert d["N_r"] == pytest.approx(-6.74, abs=0.005)
    assert d["Y_dr"] / U0**2 == pytest.approx(9.64 * 0.633, rel=0.01)  # 37 % below Prestero


def test_the_variant_has_fodreas_derivatives_at_1_5_m_s():
    six = vehicles.get("remus100_6dof_fodrea").hydrodynamics
    want, got = fodrea.derivatives(six.Z_qdot), _derivatives(six)
    for key in ("Y_v", "N_v", "Y_r", "N_r", "Y_dr", "N_dr"):
        assert got[key] == pytest.approx(want[key], rel=1e-6), key
    assert got["Y_r"] == pytest.approx(2.2, rel=1e-6)


def test_without_its_linear_y_r_the_variant_keeps_the_added_mass_and_rudder_y_r():
    # what the linear cross term corrects: the model's own Y_r(U0), from M_A and the rudder
    six = vehicles.get("remus100_6dof_fodrea").hydrodynamics.replace(Y_r=0.0)
    got = _derivatives(six)["Y_r"]
    assert got == pytest.approx((six.X_udot - six.x_fin * six.rudder_lift) * U0)
    assert got == pytest.approx(4.86, abs=0.005)


def test_the_linear_cross_terms_enter_as_their_own_forces():
    # Y_r r, N_v v, Z_q q, M_w w: zero in today's vehicle (Prestero has none), each alone
    base = vehicles.get("remus100_6dof").hydrodynamics
    assert (base.Y_r, base.N_v, base.Z_q, base.M_w) == (0.0, 0.0, 0.0, 0.0)
    nu = (1.2, -0.3, 0.2, 0.05, -0.1, 0.4)
    ref = np.array(hydro6.damping_wrench(nu, base))
    for name, row, velocity in (("Y_r", 1, 5), ("N_v", 5, 1), ("Z_q", 2, 4), ("M_w", 4, 2)):
        got = np.array(hydro6.damping_wrench(nu, base.replace(**{name: 2.5})))
        want = ref.copy()
        want[row] += 2.5 * nu[velocity]
        assert got == pytest.approx(want, rel=1e-14, abs=1e-14), name


def test_todays_variant_is_prestero_s_combined_coefficients():
    got = _derivatives(vehicles.get("remus100_6dof").hydrodynamics)
    assert got["Y_v"] / U0 == pytest.approx(-28.6, abs=1e-3)
    assert got["N_v"] / U0 == pytest.approx(-24.0, abs=1e-3)
    assert got["Y_r"] / U0 == pytest.approx(5.22, abs=1e-3)


def test_the_variant_toml_is_what_fodrea_fields_computes():
    v = vehicles.get("remus100_6dof_fodrea").hydrodynamics
    base = vehicles.get("remus100_6dof").hydrodynamics
    fields = fodrea.fields(base)
    for key, value in fields.items():
        assert math.isclose(getattr(v, key), value, rel_tol=1e-12), key
    names = [f.name for f in dataclasses.fields(base)]
    changed = {k for k in names if getattr(v, k) != getattr(base, k)}
    assert changed == set(fields)
