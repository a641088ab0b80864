"""The CT controller with saturation bounds from a finned vehicle's actuators
(controllers/ct_fins.py, not the paper)."""

from __future__ import annotations

import math
import random

import pytest
from auv_mj.controllers import ct, ct_fins

from auv_mj import controllers, hydro6, vehicles
from auv_mj.trajectories import get_trajectory

SIX = vehicles.get("remus100_6dof").hydrodynamics


def test_its_default_rudder_is_the_remus_100s():
    # the one source is vehicle.toml: the default must be what hydro6 computes from it
    assert ct_fins.CASE1_FINS.rudder_moment == pytest.approx(hydro6.yaw_authority(1.0, SIX))
    assert controllers.get("ct_fins").defaults == ct_fins.CASE1_FINS


def test_the_yaw_bound_is_the_rudders_moment_at_the_measured_speed():
    p = ct_fins.CASE1_FINS
    for u in (0.3, 0.5, 1.0, -0.8):
        assert ct_fins.yaw_bound(u, p) == pytest.approx(hydro6.yaw_authority(abs(u), SIX))
    assert ct_fins.yaw_bound(0.0, p) == ct_fins.yaw_bound(0.3, p)  # the allocation's floor


def test_its_step_is_cts_with_that_bound():
    rng = random.Random(3)
    traj = get_trajectory("trajectory1")
    p = ct_fins.CASE1_FINS
    for _ in range(200):
        meas = (rng.uniform(-5, 5), rng.uniform(-25, 25), rng.uniform(-math.pi, math.pi),
                rng.uniform(-0.5, 1.5), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5))  # fmt: skip
        state = ct.CTState(*(rng.uniform(-40, 40) for _ in range(4)))
        ref = traj(rng.uniform(0, 600))
        got = ct_fins.step(meas, ref, state, p, 0.01)
        want = ct.step(meas, ref, state, p.replace(tau_r_max=ct_fins.yaw_bound(meas[3], p)), 0.01)
        assert got == want
        tau_r = got[0][1]
        assert abs(tau_r) <= ct_fins.yaw_bound(meas[3], p)  # never beyond the rudder


def test_its_parameters_are_declared_and_validated():
    keys = controllers.get("ct_fins").keys()
    assert {"l", "K1", "K2", "K3", "mu", "rudder_moment", "u_floor"} <= set(keys)
    with pytest.raises(controllers.ParamError, match="rudder_moment"):
        ct_fins.CASE1_FINS.replace(rudder_moment=-1.0)
