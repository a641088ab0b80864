"""The paper's horizontal closed loop on the 6-DOF vehicle (auv_mj.horizontal6) and the
depth autopilot and allocation it flies with (auv_mj.controllers.depth).

- the allocation inverts the vehicle's own propeller map and rudder moment (hydro6);
- the depth autopilot holds a depth step against the vehicle's positive buoyancy and the
  Munk moment, with its pitch command clamped and no steady error (integral action);
- the closed loop on a 6-DOF hull reduced to the paper's planar model, driven through the
  ``direct`` allocation, reproduces the planar Case 1 run to 1e-9 (the whole 6-DOF
  machinery: free joint, general exact added-mass solve, the view, the schema);
- scenarios: the 6-DOF keys exist only for a 6-DOF vehicle, bad values name the field, and
  ``case1_6dof`` / ``case2_6dof`` run through ``auv-mj run`` with the 6-DOF columns.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from auv_mj.controllers.depth import (
    ALLOCATIONS,
    DepthAutopilot,
    DepthParams,
    propeller_rpm,
    rudder_angle,
)

from auv_mj import hydro6, scenario, simulation, vehicles
from auv_mj.horizontal6 import HorizontalView
from auv_mj.params import REMUS100
from auv_mj.plant import Plant
from auv_mj.signals import SIX_DOF_SIGNALS as SIGNALS

SIX = vehicles.get("remus100_6dof").hydrodynamics


# --- allocation ---------------------------------------------------------------------------


@pytest.mark.parametrize("thrust", [-3.5, -0.2, 0.0, 0.01, 1.0, 3.86])
def test_propeller_rpm_inverts_the_thrust_map(thrust):
    n = propeller_rpm(thrust, SIX)
    assert hydro6.propeller(n, SIX)[0] == pytest.approx(thrust, rel=1e-12, abs=1e-15)


def test_propeller_rpm_is_clipped_to_its_limit():
    assert propeller_rpm(30.0, SIX) == SIX.rpm_max
    assert propeller_rpm(-30.0, SIX) == -SIX.rpm_max


@pytest.mark.parametrize("u", [1.5, 0.8, -0.9])
@pytest.mark.parametrize("tau_r", [-0.6, 0.05, 0.4])
def test_rudder_angle_gives_the_commanded_yaw_moment(u, tau_r):
    delta = rudder_angle(tau_r, u, SIX, u_min=0.3)
    assert abs(delta) < SIX.fin_max  # within reach at these speeds
    # the rudder's own yaw moment at (u, 0, 0, 0, 0, 0) with that angle
    n_fin = hydro6.fin_wrench((u, 0.0, 0.0, 0.0, 0.0, 0.0), delta, 0.0, SIX)[5]
    assert n_fin == pytest.approx(tau_r, rel=1e-12)


def test_rudder_angle_saturates_at_low_speed_and_the_authority_is_quadratic_in_speed():
    assert rudder_angle(30.0, 0.5, SIX, 0.3) == -SIX.fin_max  # x_fin < 0: sign flips
    assert rudder_angle(-30.0, 0.0, SIX, 0.3) == SIX.fin_max
    a1, a2 = hydro6.yaw_authority(0.5, SIX), hydro6.yaw_authority(1.0, SIX)
    assert a2 == pytest.approx(4 * a1) and a2 == pytest.approx(6.15 * SIX.fin_max, rel=1e-3)


def test_direct_allocation_passes_the_command_through():
    rpm, delta, ideal = ALLOCATIONS["direct"]().apply(12.0, -3.0, 1.0, SIX, 0.3)
    assert (rpm, delta, ideal) == (0.0, 0.0, (12.0, 0.0, 0.0, 0.0, 0.0, -3.0))


# --- depth autopilot ----------------------------------------------------------------------


def _depth_run(target: float, t_end: float, dt: float = 0.01):
    """Cruise at 1500 rpm, heading held by nothing (rudder centred), depth 10 m -> target."""
    plant = Plant.load(vehicle="remus100_6dof", timestep=dt, integrator="rk4")
    plant.reset6((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (1.3, 0, 0, 0, 0, 0))
    pilot = DepthAutopilot(DepthParams(depth=target))
    rows = []
    with plant:
        for _ in range(round(t_end / dt)):
            s = plant.state6
            plant.set_input(1500.0, 0.0, pilot.step(s.z, s.theta, s.q, dt))
            rows.append((s.z, s.theta, s.delta_s, pilot.theta_d))
            plant.step()
    return np.array(rows)


@pytest.mark.slow
def test_depth_step_settles_without_steady_error_and_within_the_pitch_clamp():
    rows = _depth_run(15.0, 150.0)
    z, _, delta_s, theta_d = rows.T
    p = DepthParams()
    assert np.all(np.abs(theta_d) <= p.theta_max + 1e-12)
    assert np.all(np.abs(delta_s) <= SIX.fin_max + 1e-12)
    assert z.max() < 15.0 + 0.5  # overshoot under 0.5 m on a 5 m step
    tail = z[-2000:]  # the last 20 s
    assert np.abs(tail - 15.0).max() < 0.05  # the integral removes the buoyancy offset
    assert np.argmax(z > 14.5) * 0.01 < 60.0  # within 0.5 m in under a minute


# --- the planar restriction: the closed loop on a 6-DOF hull reduced to the paper's -------


def _planar_hydrodynamics():
    """SixDofParams whose only non-zero terms are the paper's planar model's."""
    p = REMUS100
    zero = {f.name: 0.0 for f in dataclasses.fields(SIX)}
    keep = dict(m=p.m, Ixx=SIX.Ixx, Iyy=SIX.Iyy, Izz=p.Iz, g=SIX.g, rho=SIX.rho,
                fin_max=SIX.fin_max, fin_rate=SIX.fin_rate, fin_tau=SIX.fin_tau,
                rpm_max=SIX.rpm_max, X_udot=p.X_udot, Y_vdot=p.Y_vdot, N_rdot=p.N_rdot,
                X_u=p.X_u, Y_v=p.Y_v, N_r=p.N_r, X_uu=p.X_uu, Y_vv=p.Y_vv, N_rr=p.N_rr)  # fmt: skip
    values = {**zero, **keep}
    values["B"] = values["m"] * values["g"]
    return dataclasses.replace(SIX, **values)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_closed_loop_on_the_reduced_6dof_hull_reproduces_planar_case1(integrator):
    sets = [("t_end", 20.0), ("simulation.engine", "python"),
            ("simulation.integrator", integrator)]  # fmt: skip
    planar = simulation.run(scenario.load("case1", sets))
    sc6 = scenario.load(
        "case1",
        [*sets, ("vehicle.model", "remus100_6dof"), ("six_dof.allocation", "direct")],
    )
    plant = Plant.load(
        sc6.vehicle, vehicle="remus100_6dof", timestep=sc6.timestep,
        integrator=integrator, hydrodynamics=_planar_hydrodynamics(),
    )  # fmt: skip
    six = simulation.run(sc6, plant=plant)
    assert planar.status == six.status == "ok"
    a, b = planar.columns, six.columns
    for name in ("x", "y", "psi", "u", "v", "r", "tau_u", "tau_r", "eta_e1", "tau_d1"):
        assert np.max(np.abs(a[name] - b[name])) < 1e-9, name
    # heave, roll and pitch never move: what they show is the rounding of the exact
    # added-mass solve (Gaussian elimination, auv_mj.added_mass.solve) summed over the run's
    # 2000 steps, measured up to 1.03e-12 (p, RK4) against r ~ 0.1 rad/s
    for name in ("phi", "theta", "w", "p", "q"):
        assert np.max(np.abs(b[name])) < 1e-11, name
    assert np.max(np.abs(b["z"] - sc6.six_dof[0].depth)) < 1e-12


# --- scenarios ----------------------------------------------------------------------------


def test_six_dof_keys_belong_to_a_six_dof_vehicle_only():
    assert "six_dof" not in scenario.load("case1").table
    with pytest.raises(scenario.ScenarioError, match=r"unknown scenario key 'six_dof'"):
        scenario.load("case1", [("six_dof.depth", 5.0)])
    sc = scenario.load("case1_6dof")
    params, allocation = sc.six_dof
    assert allocation == "fins" and params == DepthParams(depth=10.0)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("six_dof.allocation", "jets", r"'six_dof.allocation' must be one of \['direct', 'fins'\]"),
        ("six_dof.k_z", -1.0, r"'six_dof.k_z' must be > 0"),
        ("six_dof.depth", -2.0, r"'six_dof.depth' must be >= 0"),
        ("six_dof.u_min", "fast", r"'six_dof.u_min' must be a number"),
    ],
)  # fmt: skip
def test_bad_six_dof_values_name_the_field(key, value, match):
    with pytest.raises(scenario.ScenarioError, match=match):
        scenario.load("case1_6dof", [(key, value)])


@pytest.mark.parametrize("name", ["case1_6dof", "case2_6dof"])
def test_six_dof_cases_run_and_log_the_vehicle(name):
    sc = scenario.load(name, [("t_end", 10.0)])
    result = simulation.run(sc)
    assert result.status == "ok" and result.engine == ("native", "native")
    cols = result.columns
    assert [s.name for s in SIGNALS] == list(simulation.schema_for(sc).names[-len(SIGNALS):])
    assert abs(cols["z"] - 10.0).max() < 1.0  # the autopilot holds the depth
    assert cols["rpm"].max() > 0 and np.abs(cols["delta_r"]).max() > 0
    assert np.all(np.abs(cols["delta_r"]) <= SIX.fin_max + 1e-12)
    # the view's psi is continuous, as the planar plant's hinge angle
    assert np.abs(np.diff(cols["psi"])).max() < 0.1


def test_view_unwraps_the_heading_across_pi():
    plant = Plant.load(vehicle="remus100_6dof", timestep=0.01, integrator="rk4")
    view = HorizontalView(plant, DepthParams(), "direct", 0.01)
    view.reset((0.0, 0.0, math.pi - 0.01), (0.0, 0.0, 0.5))
    with view:
        psi = []
        for _ in range(20):
            psi.append(view.state.psi)
            view.set_input(0.0, 0.0)
            plant.step()
    assert psi[-1] > math.pi and np.all(np.diff(psi) > 0)


def test_hydrodynamics_keys_override_the_6dof_plant_and_name_bad_fields():
    # the SMC of Case 2 diverges on Prestero's hull with ideal actuators (docs/6dof.md) and
    # runs once the hull's cross-flow drag is the paper's: the override reaches the plant
    sets = [("t_end", 6.0), ("six_dof.allocation", "direct")]
    prestero = simulation.run(scenario.load("case2_6dof", sets))
    paper = scenario.load(
        "case2_6dof", [*sets, ("hydrodynamics.Y_vv", -131.0), ("hydrodynamics.N_rr", -188.0)]
    )
    assert paper.hydrodynamics == SIX.replace(Y_vv=-131.0, N_rr=-188.0)
    assert prestero.status == "diverged" and simulation.run(paper).status == "ok"
    with pytest.raises(scenario.ScenarioError, match=r"hydrodynamics.B must be > 0"):
        scenario.load("case2_6dof", [("hydrodynamics.B", -1.0)])
    with pytest.raises(scenario.ScenarioError, match=r"Y_rdot = 2.0 and N_vdot = 1.93 must be"):
        scenario.load("case2_6dof", [("hydrodynamics.Y_rdot", 2.0)])
    with pytest.raises(scenario.ScenarioError, match=r"unknown scenario key 'hydrodynamics'"):
        scenario.load("case1", [("hydrodynamics.Y_vv", -131.0)])
