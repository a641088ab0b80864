"""ct_aw (NOT THE PAPER: CT with an anti-windup band on tau_c, controllers/ct_aw.py): CT
itself, bit for bit, whenever tau_c stays inside the band; tau_c kept in the band otherwise."""

from __future__ import annotations

import numpy as np
import pytest
from auv_mj.controllers import ct, ct_aw
from auv_mj.controllers.base import ParamError

from auv_mj import controllers
from auv_mj.scenario import load
from auv_mj.simulation import run
from auv_mj.trajectories import get_trajectory

# the reference point starts on eta_d(0) = (0, 20) with the desired velocity: no saturation
ON_PATH = [("initial.pose", [-0.35, 20.0, 0.0]), ("initial.velocity", [0.5, 0.0, 0.0]),
           ("disturbance.noise", False), ("t_end", 40.0)]  # fmt: skip


def test_registered_with_cts_keys_and_the_band():
    cls = controllers.get("ct_aw")
    assert cls is ct_aw.CTAW and "ct_aw" in controllers.registry.builtin_kinds()
    keys = cls.keys()
    assert keys == {**controllers.get("ct").keys(), "aw_band": 2.0}
    with pytest.raises(ParamError, match=r"ct_aw\.aw_band"):
        ct_aw.CTAWParams(**{**keys, "aw_band": 0.0}, tau_u_max=30.0, tau_r_max=30.0)


def test_step_is_cts_inside_the_band_and_projects_outside():
    rng = np.random.default_rng(3)
    p = ct_aw.CASE1_AW
    traj = get_trajectory("trajectory1")
    for _ in range(200):
        meas = (rng.uniform(-5, 5), rng.uniform(15, 25), rng.uniform(-3, 3),
                rng.uniform(0, 1.5), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3))  # fmt: skip
        ref = traj.sample(rng.uniform(0, 600))
        state = ct.CTState(*rng.uniform(-1, 1, 2), *rng.uniform(-2.2, 2.2, 2) * 30.0)
        a = ct.step(meas, ref, state, p, 0.005)
        b = ct_aw.step(meas, ref, state, p, 0.005)
        assert a[0] == b[0] and a[2] == b[2]  # command and info: always CT's
        band = 2.0 * 30.0
        if abs(a[1].tau_cu) <= band and abs(a[1].tau_cr) <= band:
            assert a[1] == b[1]  # bit for bit
        else:
            assert abs(b[1].tau_cu) <= band and abs(b[1].tau_cr) <= band
            assert b[1].xi_x == a[1].xi_x and b[1].xi_y == a[1].xi_y  # the DO untouched
            assert b[1].tau_cu == min(max(a[1].tau_cu, -band), band)


def test_a_run_that_never_saturates_is_bitwise_cts():
    base = run(load("case1", ON_PATH), keep_columns=True).columns
    assert np.max(np.abs(base["tau_cu"])) < 2 * 30.0  # inside the band all along
    assert np.max(np.abs(base["tau_cr"])) < 2 * 30.0
    aw = run(load("case1", [*ON_PATH, ("controller.kind", "ct_aw")]), keep_columns=True).columns
    assert set(aw) == set(base)
    for name, values in base.items():
        assert np.array_equal(aw[name], values), name


def test_tau_c_stays_in_the_band_where_ct_winds_up():
    short = [("disturbance.noise", False), ("t_end", 20.0)]
    plain = run(load("case3", short), keep_columns=True).columns
    aw = run(load("case3", [*short, ("controller.kind", "ct_aw")]), keep_columns=True).columns
    assert np.max(np.abs(plain["tau_cr"])) > 20 * 25.0  # CT: wound up far beyond the limit
    assert np.max(np.abs(aw["tau_cr"])) <= 2 * 25.0  # projected every step
    assert np.max(np.abs(aw["tau_cu"])) <= 2 * 30.0
    assert np.max(np.abs(aw["tau_r"])) <= 25.0 * np.tanh(2.0) + 1e-9
