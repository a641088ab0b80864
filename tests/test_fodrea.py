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


def test_the_variant_has_fodreas_derivatives_at_1_5_m_s_except_y_r():
    six = vehicles.get("remus100_6dof_fodrea").hydrodynamics
    want, got = fodrea.derivatives(six.Z_qdot), _derivatives(six)
    for key in ("Y_v", "N_v", "N_r", "Y_dr", "N_dr"):
        assert got[key] == pytest.approx(want[key], rel=1e-6), key
    assert got["Y_r"] == pytest.approx((six.X_udot - six.x_fin * six.rudder_lift) * U0)
    assert got["Y_r"] == pytest.approx(4.86, abs=0.005)  # Fodrea: 2.2 (docs/6dof.md)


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
