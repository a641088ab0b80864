"""Prestero's cross-flow drag from the hull geometry (auv_mj.crossflow) and the variant that
carries it (models/remus100_6dof_crossflow)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mj import crossflow, vehicles
from auv_mj.hull import REMUS100_HULL, HullProfile

C = crossflow.CrossflowConstants()


def test_a_cylinder_gives_the_closed_form_integrals():
    # A cylinder of radius a from x = -l/2 to l/2 (no nose, no tail, no fins): Y_vv =
    # -rho c_dc a l, N_rr = -rho c_dc a l^4 / 32, M_ww = 0, Y_rr = 0 (odd weights). The
    # flat ends are a jump of the radius, resolved to one sample (l / 200000) at each:
    # relative error up to 1 sample / l = 5e-6 for Y_vv, 4x that for N_rr (weight ~ x^3,
    # largest at the ends).
    a, length = 0.1, 1.2
    cylinder = HullProfile(a=1e-9, a_offset=0.0, b=length, c=1e-9, c_offset=0.0, d=2 * a)
    no_fins = crossflow.CrossflowConstants(S_fin=0.0)
    c = crossflow.coefficients(cylinder, no_fins, rho=1000.0, x_fin=-0.5)
    assert c["Y_vv"] == pytest.approx(-1000.0 * 1.1 * a * length, rel=1e-5)
    assert c["N_rr"] == pytest.approx(-1000.0 * 1.1 * a * length**4 / 32, rel=2.5e-5)
    assert abs(c["M_ww"]) < 1e-6 and abs(c["Y_rr"]) < 1e-6


def test_fins_add_their_own_drag_at_their_station():
    base = crossflow.coefficients(constants=crossflow.CrossflowConstants(S_fin=0.0))
    full = crossflow.coefficients()
    fins = 2 * 0.5 * 1030.0 * C.S_fin * C.c_df
    x = vehicles.get("remus100_6dof").hydrodynamics.x_fin
    assert full["Y_vv"] - base["Y_vv"] == pytest.approx(-fins)
    assert full["N_rr"] - base["N_rr"] == pytest.approx(-fins * abs(x) ** 3)
    assert full["M_ww"] - base["M_ww"] == pytest.approx(fins * x)


def test_the_remus_hull_gives_about_a_tenth_of_the_transcribed_values():
    c = crossflow.coefficients()
    six = vehicles.get("remus100_6dof").hydrodynamics
    assert c["Y_vv"] == pytest.approx(-132.14, abs=0.01)  # Hall & Anstee: -1310
    assert c["N_rr"] == pytest.approx(-8.47, abs=0.01)  # Hall & Anstee: -94 (M_qq -188)
    assert c["Y_vv"] / six.Y_vv == pytest.approx(0.1, abs=0.002)
    assert c["M_qq"] == c["N_rr"] and c["Z_ww"] == c["Y_vv"]
    assert crossflow.printed_n_rr() > 0  # the x^3 weight as transcribed drives the turn


def test_the_integrals_have_converged():
    x, radius = crossflow.stations()
    assert x[0] > 0 > x[-1] and x[0] - x[-1] == pytest.approx(REMUS100_HULL.length)
    assert radius.max() == pytest.approx(REMUS100_HULL.d / 2)
    coarse = np.trapezoid(2 * radius[::10], x[::10])
    assert coarse == pytest.approx(np.trapezoid(2 * radius, x), rel=1e-7)


def test_the_crossflow_variant_carries_these_numbers():
    v = vehicles.get("remus100_6dof_crossflow").hydrodynamics
    c = crossflow.coefficients()
    for key in ("Y_vv", "Z_ww", "N_rr", "M_qq"):
        assert math.isclose(getattr(v, key), c[key], rel_tol=1e-12), key
    base = vehicles.get("remus100_6dof").hydrodynamics
    for key in ("Y_rr", "Z_qq", "M_ww", "N_vv"):
        assert getattr(v, key) == getattr(base, key)
