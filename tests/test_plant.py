"""The MuJoCo plant against the analytic model of eqs. (1)-(3), and its physics sanity.

Every comparison is like for like: inputs are piecewise constant with switches on step
boundaries (the plant holds ``ctrl`` over a step), disturbances are smooth functions of time
evaluated at every integrator stage on both sides.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from helpers import FREE_HULL

from auv_mj import callbacks
from auv_mj.dynamics import kinetic_energy
from auv_mj.hydro import planar_force
from auv_mj.params import REMUS100, VehicleParams
from auv_mj.plant import GeneralPlant, Plant, model_path
from auv_mj.reference import open_loop

T_END = 100.0
X0 = (0.0, -2.0, 0.3, 0.5, 0.1, 0.05)  # (x, y, psi, u, v, r)


def zigzag_disturbance(t, nu):
    return (-3 + 2 * math.sin(0.2 * t), 5 + 0.2 * math.sin(0.2 * t), 2 + math.sin(0.1 * t))


HISTORIES = {
    # name: (schedule [(t_start, tau_u, tau_r)], disturbance, initial state)
    # Straight ahead along psi = 0: the hull is directionally unstable (the Munk moment beats
    # the yaw damping), so any other heading seeds round-off into v, r that grows by 1e14.
    "constant_thrust": ([(0.0, 20.0, 0.0)], None, (0.0, -2.0, 0.0, 0.2, 0.0, 0.0)),
    "turn": ([(0.0, 15.0, 0.0), (20.0, 15.0, 4.0)], None, (0.0, -2.0, 0.3, 0.5, -0.1, 0.05)),
    "zigzag": (
        [(10.0 * k, 18.0, 6.0 if k % 2 == 0 else -6.0) for k in range(10)],
        zigzag_disturbance,
        X0,
    ),
}


def run_plant(plant: Plant, schedule, disturbance, dt: float, t_end=T_END, x0=X0):
    """Step ``plant`` through ``schedule``; returns (t, states) at every step."""
    plant.model.opt.timestep = dt
    plant.reset(x0[:3], x0[3:])
    plant.set_disturbance(disturbance)
    n = round(t_end / dt)
    switch = {round(t0 / dt): (tu, tr) for t0, tu, tr in schedule}
    states = np.empty((n + 1, 6))
    states[0] = plant.state
    with plant:
        for k in range(n):
            if k in switch:
                plant.set_input(*switch[k])
            plant.step()
            states[k + 1] = plant.state
    return np.arange(n + 1) * dt, states


def position_error(plant: Plant, name: str, dt: float, params: VehicleParams = REMUS100):
    schedule, dist, x0 = HISTORIES[name]
    t, mj = run_plant(plant, schedule, dist, dt, x0=x0)
    _, ref = open_loop(params, x0, schedule, T_END, dist, t_eval=t)
    return float(np.max(np.hypot(mj[:, 0] - ref[:, 0], mj[:, 1] - ref[:, 1])))


@pytest.fixture(scope="module")
def rk4_plant():
    return Plant.load(integrator="rk4", input_limits=None)


@pytest.fixture(scope="module")
def euler_plant():
    return Plant.load(integrator="euler", input_limits=None)


@pytest.mark.parametrize("name", sorted(HISTORIES))
def test_default_timestep_matches_analytic_model_below_1mm(rk4_plant, name):
    dt = rk4_plant.model.opt.timestep
    assert position_error(rk4_plant, name, dt) < 1e-3


@pytest.mark.parametrize("name", ["constant_thrust", "turn"])
def test_rk4_converges_at_fourth_order(rk4_plant, name):
    errors = [position_error(rk4_plant, name, dt) for dt in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.8)), (errors, orders)


@pytest.mark.slow  # a convergence study: 100 s at five step sizes
def test_rk4_converges_at_fourth_order_through_zero_crossings(rk4_plant):
    # In the zig-zag v and r cross zero ~20 times. |v| v has a jump in its second derivative
    # there, so a step straddling a crossing has a local error of order dt^4 with a constant
    # that depends on where in the step the crossing falls: halving ratios scatter (measured
    # 3.3, 6.4, 1.2, 4.1) while the global error still falls as dt^4 (fitted slope 3.8).
    dts = np.array([0.1, 0.05, 0.025, 0.0125, 0.00625])
    errors = np.array([position_error(rk4_plant, "zigzag", dt) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert 3.4 < slope < 4.6, (errors, slope)


@pytest.mark.slow  # a convergence study: 100 s at 4, 2 and 1 ms
@pytest.mark.parametrize("name", sorted(HISTORIES))
def test_euler_converges_at_first_order(euler_plant, name):
    errors = [position_error(euler_plant, name, dt) for dt in (0.004, 0.002, 0.001)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.85) & (orders < 1.15)), (errors, orders)


def test_default_model_is_rk4_with_a_timestep_of_10ms():
    # The values the README and docs/plant.md quote; the convergence tests above justify them.
    plant = Plant.load()
    assert plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert plant.model.opt.timestep == 0.01


# --- stability where lagged added mass fails --------------------------------------------------

HEAVY_SWAY = REMUS100.replace(Y_vdot=-3.0 * REMUS100.m)  # sway added mass = 3x rigid mass


def lagged_added_mass_run(params: VehicleParams, dt: float, t_end: float) -> float:
    """What Gazebo-style plugins do: -M_A times the previous step's acceleration. Returns the
    largest sway speed seen (m/s), inf when it blew up."""
    plant = Plant.load(params, integrator="euler", timestep=dt, input_limits=None)
    model, data = plant.model, plant.data
    plant.reset((0.0, 0.0, 0.0), (0.5, 0.2, 0.1))
    a1, a2, _, _, _, a6 = params.added_mass
    prev = np.zeros(3)  # previous body-frame acceleration

    def lagged(m, d):
        psi = d.qpos[2]
        c, s = math.cos(psi), math.sin(psi)
        xd, yd, r = d.qvel
        u, v = c * xd + s * yd, -s * xd + c * yd
        hx, hy, hn = planar_force(u, v, r, params)
        bx, by, bn = hx - a1 * prev[0], hy - a2 * prev[1], hn - a6 * prev[2]
        d.qfrc_passive[:] += (c * bx - s * by, s * bx + c * by, bn)

    worst = 0.0
    mujoco.set_mjcb_control(lagged)
    try:
        for _ in range(round(t_end / dt)):
            mujoco.mj_step(model, data)
            psi = data.qpos[2]
            c, s = math.cos(psi), math.sin(psi)
            ax, ay, ar = data.qacc
            xd, yd, r = data.qvel
            u, v = c * xd + s * yd, -s * xd + c * yd
            prev[:] = (c * ax + s * ay + r * v, -s * ax + c * ay - r * u, ar)
            worst = max(worst, abs(v))
            if not math.isfinite(worst) or worst > 1e3:
                return math.inf
    finally:
        mujoco.set_mjcb_control(None)
    return worst


def test_lagged_added_mass_is_unstable_in_this_regime():
    # The contrast that makes the next test meaningful: with sway added mass above the rigid
    # mass the lagged scheme's step-to-step gain a2/m exceeds 1 and it diverges.
    assert lagged_added_mass_run(HEAVY_SWAY, dt=0.01, t_end=5.0) == math.inf
    assert lagged_added_mass_run(REMUS100, dt=0.01, t_end=5.0) == math.inf  # 35.5 > 30.58


def test_exact_added_mass_is_stable_and_exact_at_3x_rigid_mass():
    plant = Plant.load(HEAVY_SWAY, integrator="rk4", input_limits=None)
    schedule, dist, _ = HISTORIES["zigzag"]
    t, mj = run_plant(plant, schedule, dist, 0.01)
    _, ref = open_loop(HEAVY_SWAY, X0, schedule, T_END, dist, t_eval=t)
    assert np.all(np.isfinite(mj)) and np.max(np.abs(mj[:, 3:])) < 5.0
    err = np.max(np.hypot(mj[:, 0] - ref[:, 0], mj[:, 1] - ref[:, 1]))
    assert err < 1e-3, err


def test_exact_added_mass_with_euler_converges_at_3x_rigid_mass():
    plant = Plant.load(HEAVY_SWAY, integrator="euler", input_limits=None)
    errors = [position_error(plant, "zigzag", dt, HEAVY_SWAY) for dt in (0.01, 0.005, 0.0025)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.85) & (orders < 1.15)), (errors, orders)


# --- physics sanity -----------------------------------------------------------------------------

INVISCID = REMUS100.replace(X_u=0.0, Y_v=0.0, N_r=0.0, X_uu=0.0, Y_vv=0.0, N_rr=0.0)


def energy_drift(dt: float) -> float:
    plant = Plant.load(INVISCID, integrator="rk4", timestep=dt, input_limits=None)
    plant.reset((0.0, 0.0, 0.0), (1.0, 0.4, 0.3))
    e0 = kinetic_energy(1.0, 0.4, 0.3, INVISCID)
    worst = 0.0
    with plant:
        for _ in range(round(T_END / dt)):
            plant.step()
            s = plant.state
            worst = max(worst, abs(kinetic_energy(s.u, s.v, s.r, INVISCID) - e0) / e0)
    return worst


def test_munk_terms_do_no_work_energy_conserved_to_integrator_accuracy():
    # The Munk moment is destabilising, so the motion is far from trivial: psi tumbles.
    coarse, fine = energy_drift(0.04), energy_drift(0.02)
    assert fine < 1e-6, fine
    assert coarse / fine > 8.0, (coarse, fine)  # the drift is truncation error, order ~4


def test_energy_is_not_conserved_without_the_acceleration_dependent_part():
    # Guard against a conserving-by-accident test: drop the velocity part of -M_A nu_dot
    # (apply only the Munk/Coriolis terms on top of an added-mass-free body) and energy moves.
    params = INVISCID.replace(X_udot=0.0, Y_vdot=0.0, N_rdot=0.0)
    plant = Plant.load(params, integrator="rk4", input_limits=None)
    plant.reset((0.0, 0.0, 0.0), (1.0, 0.4, 0.3))
    a1, a2 = -INVISCID.X_udot, -INVISCID.Y_vdot

    def munk(t, nu):
        u, v, r = nu
        return (a2 * v * r, -a1 * u * r, (a1 - a2) * u * v)

    plant.set_disturbance(munk)
    with plant:
        plant.step(2000)
    s = plant.state
    e_full = kinetic_energy(s.u, s.v, s.r, INVISCID)
    assert abs(e_full - kinetic_energy(1.0, 0.4, 0.3, INVISCID)) > 1e-2


# --- callbacks: per-model dispatch, exceptions, compile while installed --------------------------


def test_two_plants_stepped_alternately_each_match_their_own_model():
    other = REMUS100.replace(Y_vdot=-60.0, X_u=-30.0, N_rr=-50.0)
    plants = [Plant.load(REMUS100, input_limits=None), Plant.load(other, input_limits=None)]
    dist = zigzag_disturbance
    dt, n = 0.01, 5000
    for p in plants:
        p.reset(X0[:3], X0[3:])
        p.set_input(18.0, 3.0)
        p.set_disturbance(dist)
    with plants[0], plants[1]:
        for _ in range(n):
            plants[0].step()
            plants[1].step()
    for p, params in zip(plants, (REMUS100, other), strict=True):
        _, ref = open_loop(params, X0, [(0.0, 18.0, 3.0)], n * dt, dist)
        assert np.max(np.abs(np.array(p.state) - ref[-1])) < 1e-6
    assert not np.allclose(plants[0].state, plants[1].state, atol=1e-2)
    assert not callbacks.installed()


def test_exception_in_a_step_leaves_no_callback_installed_and_names_callback_and_time():
    plant = Plant.load(input_limits=None)
    plant.reset()

    def broken(t, nu):
        if t > 0.5:
            raise ZeroDivisionError("boom")
        return (0.0, 0.0, 0.0)

    plant.set_disturbance(broken)
    with pytest.raises(callbacks.CallbackError, match=r"mjcb_control.*t = 0\.5"), plant:
        plant.step(1000)
    assert not callbacks.installed()
    # a second simulation in the same process runs normally afterwards
    fresh = Plant.load(input_limits=None)
    fresh.reset(velocity=(1.0, 0.0, 0.0))
    fresh.step(100)
    assert 0.0 < fresh.state.u < 1.0
    assert not callbacks.installed()


def test_step_outside_a_with_block_installs_only_for_the_call():
    plant = Plant.load()
    plant.reset(velocity=(1.0, 0.0, 0.0))
    plant.step(10)
    assert not callbacks.installed()
    assert plant.state.u < 1.0  # damping acted


def test_compiling_while_a_plant_is_running_works():
    first = Plant.load()
    with first:
        assert callbacks.installed()
        second = Plant.load()  # would fail with "Python exception raised" if not suspended
        assert callbacks.installed()
        first.step(5)
        second.step(5)
    assert not callbacks.installed()


def test_foreign_control_callback_is_not_clobbered():
    def foreign(m, d):
        pass

    mujoco.set_mjcb_control(foreign)
    try:
        plant = Plant.load()  # compiles with the foreign callback suspended
        assert mujoco.get_mjcb_control() is foreign
        with pytest.raises(callbacks.CallbackError, match="another mjcb_control"):
            plant.step()
        assert mujoco.get_mjcb_control() is foreign
    finally:
        mujoco.set_mjcb_control(None)


# --- the general (Jacobian) formulation ----------------------------------------------------------


def test_planar_and_general_formulations_agree():
    rng = np.random.default_rng(7)
    plant = Plant.load(input_limits=None)
    assert plant.hydro.planar
    plant.set_disturbance(zigzag_disturbance)
    for k in range(20):
        x = rng.normal(size=6) * (5, 5, 3, 1, 0.5, 0.5)
        plant.reset(x[:3], x[3:], time=float(rng.uniform(0, 100)))
        # still water for half of them, a body-frame current (u_c, v_c, r_c) for the rest
        plant.set_current(None if k % 2 == 0 else rng.normal(size=3) * (0.5, 0.3, 0.1))
        plant.set_input(*rng.normal(size=2) * 20)
        plant.data.qfrc_applied[:] = rng.normal(size=3)
        out = []
        for handler in (plant.hydro.handler, plant.hydro.general):
            mujoco.mj_forward(plant.model, plant.data)  # fresh qfrc_passive, bias, ...
            handler(plant.model, plant.data)
            out.append(plant.data.qfrc_passive.copy())
        np.testing.assert_allclose(out[0], out[1], rtol=1e-10, atol=1e-10)


def test_free_joint_hull_uses_the_general_path_and_matches_the_planar_model(tmp_path):
    # A 6-DOF free body, started in the plane: the Munk terms keep it there (heave, roll and
    # pitch added mass are zero), so it must follow eqs. (1)-(3) exactly.
    x, y, psi, u, v, r = X0
    path = tmp_path / "free.xml"
    path.write_text(FREE_HULL.format(x=x, y=y, psi=psi))
    plant = Plant.load(path=path)
    assert not plant.hydro.planar and isinstance(plant, GeneralPlant)
    assert plant.hydro.nu_index == (0, 1, 2, 3, 4, 5)
    plant.reset(velocity=(u, v, 0.0, 0.0, 0.0, r))  # pose: the MJCF's qpos0
    c, s = math.cos(psi), math.sin(psi)
    np.testing.assert_allclose(
        plant.data.qvel, (c * u - s * v, s * u + c * v, 0.0, 0.0, 0.0, r), atol=1e-12
    )
    np.testing.assert_allclose(plant.state.nu, (u, v, 0.0, 0.0, 0.0, r), atol=1e-12)

    def zigzag6(t, nu):  # the 6-DOF model's disturbance: nu and tau_d have six entries
        d1, d2, d3 = zigzag_disturbance(t, (nu[0], nu[1], nu[5]))
        return (d1, d2, 0.0, 0.0, 0.0, d3)

    plant.set_disturbance(zigzag6)
    plant.set_input(18.0, 4.0)
    with plant:
        plant.step(2000)
    _, ref = open_loop(REMUS100, X0, [(0.0, 18.0, 4.0)], 20.0, zigzag_disturbance)
    qpos = plant.data.qpos
    yaw = 2.0 * math.atan2(qpos[6], qpos[3])
    np.testing.assert_allclose([qpos[0], qpos[1]], ref[-1, :2], atol=1e-6)
    assert abs(math.remainder(yaw - ref[-1, 2], 2 * math.pi)) < 1e-6
    assert abs(qpos[2]) < 1e-9


# --- the water's velocity: hydrodynamics on nu_r = nu - nu_c ------------------------------------


@pytest.mark.parametrize("general", [False, True])
def test_a_hull_drifting_with_the_water_feels_no_hydrodynamic_force(general):
    # nu = nu_c (r_c = 0): nu_r = 0, so no damping and no Munk/Coriolis term; with no input
    # the hull keeps drifting at exactly the water's speed. Without the current it slows.
    plant = Plant.load(input_limits=None)
    if general:
        plant.hydro.handler = plant.hydro.general
    assert plant.current == (0.0, 0.0, 0.0)
    plant.set_current((0.4, -0.2, 0.0))
    assert plant.current == (0.4, -0.2, 0.0)
    plant.reset((1.0, 2.0, 0.7), (0.4, -0.2, 0.0))
    plant.step(200)
    np.testing.assert_allclose(plant.state[3:], (0.4, -0.2, 0.0), atol=1e-12)
    plant.set_current(None)
    plant.step(200)
    assert plant.state.u < 0.39


def test_water_at_rest_relative_to_a_moving_current_pushes_the_hull_along():
    plant = Plant.load(input_limits=None)
    plant.set_current((0.5, 0.0, 0.0))
    plant.reset()
    plant.step(10)
    assert plant.state.u > 0.0  # the water drags the hull with it


@pytest.mark.parametrize("bad", [(1.0, 0.0), (0.0, 0.0, math.nan), (1.0, 2.0, 3.0, 4.0)])
def test_a_bad_current_is_refused(bad):
    with pytest.raises(ValueError, match=r"current must be 3 finite numbers \(u_c, v_c, r_c\)"):
        Plant.load().set_current(bad)


def test_a_constant_disturbance_has_one_entry_per_velocity_component():
    plant = Plant.load(input_limits=None)
    plant.reset()
    plant.set_disturbance((3.0, 0.0, 0.0))
    plant.step(10)
    assert plant.state.u > 0.0
    with pytest.raises(ValueError, match="disturbance must be 3 numbers"):
        plant.set_disturbance((1.0, 2.0))


# --- the model file ------------------------------------------------------------------------------


def test_mjcf_numbers_match_the_single_source_of_truth():
    with callbacks.suspended():
        raw = mujoco.MjModel.from_xml_path(str(model_path()))
    body = raw.body("hull").id
    assert raw.body_mass[body] == pytest.approx(REMUS100.m)
    assert raw.body_inertia[body, 2] == pytest.approx(REMUS100.Iz)
    assert [raw.joint(i).name for i in range(raw.njnt)] == ["x", "y", "yaw"]
    assert [raw.actuator(i).name for i in range(raw.nu)] == ["surge", "yaw"]


def test_scene_compiles():
    scene = model_path().with_name("scene.xml")
    with callbacks.suspended():
        m = mujoco.MjModel.from_xml_path(str(scene))
    assert m.body("hull").id > 0


def test_input_limits_clamp_when_on_and_not_when_off():
    for limits, expected in (((30.0, 25.0), (30.0, -25.0)), (None, (80.0, -70.0))):
        plant = Plant.load(input_limits=limits)
        plant.reset()
        plant.set_input(80.0, -70.0)
        plant.step()
        assert tuple(plant.data.actuator_force) == pytest.approx(expected)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"timestep": 0.0}, "timestep"),
        ({"timestep": float("nan")}, "timestep"),
        ({"integrator": "rk45"}, "integrator must be one of"),
        ({"input_limits": (30.0, -1.0)}, "input limit for yaw"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Plant.load(**kwargs)


def test_params_reject_non_physical_values():
    with pytest.raises(ValueError, match=r"vehicle\.m"):
        VehicleParams(m=-1.0)
    with pytest.raises(ValueError, match="m22"):
        VehicleParams(Y_vdot=40.0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1e13])
def test_inputs_mujoco_cannot_handle_are_refused(bad):
    # MuJoCo 4.0 hangs in mj_fwdActuation on such a control; the plant refuses it first.
    plant = Plant.load()
    with pytest.raises(ValueError, match="plant input must be finite"):
        plant.set_input(bad, 0.0)
    with pytest.raises(ValueError, match="plant input must be finite"):
        plant.set_input(0.0, bad)
