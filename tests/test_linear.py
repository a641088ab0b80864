"""python-control models (auv_mj.linear): the linearisation against the MuJoCo plant itself.

The analytic model of :mod:`auv_mj.dynamics` is the model's one source; these tests hold its
python-control linearisation equal to finite differences of one step of the MuJoCo plant
(:class:`auv_mj.plant.Plant`, exact added mass), and show the finless hull's directional
instability in the sway-yaw block.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from auv_mj import linear  # noqa: E402
from auv_mj.params import REMUS100  # noqa: E402
from auv_mj.plant import Plant  # noqa: E402

H = 0.01  # s, RK4 step of the plant whose one-step map is differentiated


def test_system_has_named_signals_and_the_scenario_coefficients() -> None:
    sys = linear.vehicle_system("case1", tau_d=(0.0, 0.0, 0.0))
    assert isinstance(sys, control.NonlinearIOSystem)
    assert sys.state_labels == list(linear.STATES)
    assert sys.input_labels == ["tau_u", "tau_r"]
    assert sys.output_labels == list(linear.STATES)
    assert sys.params["vehicle"] == REMUS100
    # a scenario override reaches the model's coefficients
    from helpers import builtin

    heavy = linear.vehicle_system(builtin("case1", ("vehicle.m", 40.0)))
    assert heavy.params["vehicle"].m == 40.0
    # the update is dynamics.derivative itself
    from auv_mj import dynamics

    x = np.array([1.0, 2.0, 0.3, 1.2, 0.1, 0.05])
    u = np.array([5.0, 1.0])
    assert np.array_equal(
        sys._rhs(0.0, x, u), dynamics.derivative(x, 5.0, 1.0, (0.0, 0.0, 0.0), REMUS100)
    )


def test_trim_holds_the_speed_with_the_drag_force() -> None:
    sys = linear.vehicle_system()
    xeq, ueq = linear.trim(sys, 1.5)
    p = REMUS100
    assert xeq[3] == pytest.approx(1.5)
    assert np.allclose(xeq[[0, 1, 2, 4, 5]], 0.0, atol=1e-12)
    assert ueq[0] == pytest.approx(-(p.X_u * 1.5 + p.X_uu * 1.5 * 1.5), rel=1e-10)  # 23.9 N
    assert ueq[1] == 0.0
    rates = sys._rhs(0.0, xeq, ueq)
    assert np.allclose(rates[3:], 0.0, atol=1e-10)


def _plant_step(plant: Plant, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    plant.reset(tuple(x[:3]), tuple(x[3:]))
    plant.set_input(float(u[0]), float(u[1]))
    plant.step(1)
    return np.array(plant.state)


def _plant_jacobians(x0: np.ndarray, u0: np.ndarray, h: float = H, delta: float = 1e-7):
    """(A_d, B_d): central differences of the MuJoCo plant's one-step map (RK4, step h)."""
    plant = Plant.load(timestep=h, integrator="rk4")
    plant.set_disturbance(None)
    a_d, b_d = np.empty((6, 6)), np.empty((6, 2))
    for i in range(6):
        dx = np.zeros(6)
        dx[i] = delta
        a_d[:, i] = (_plant_step(plant, x0 + dx, u0) - _plant_step(plant, x0 - dx, u0)) / (
            2 * delta
        )
    for j in range(2):
        du = np.zeros(2)
        du[j] = delta
        b_d[:, j] = (_plant_step(plant, x0, u0 + du) - _plant_step(plant, x0, u0 - du)) / (
            2 * delta
        )
    return a_d, b_d


def _zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with the input held over the step (as the plant holds ctrl)."""
    from scipy.linalg import expm

    m = np.zeros((8, 8))
    m[:6, :6], m[:6, 6:] = a, b
    e = expm(m * h)
    return e[:6, :6], e[:6, 6:]


@pytest.mark.parametrize(("speed", "psi"), [(1.5, 0.4), (0.8, -2.0)])
def test_linearisation_at_trim_equals_finite_differences_of_the_mujoco_step(speed, psi) -> None:
    """At a trim the linearisation is constant along the motion, so one plant step's Jacobian
    is exactly its held-input discretisation, expm([[A, B], [0, 0]] h), to RK4's h^5 error."""
    sys = linear.vehicle_system()
    x0, u0 = linear.trim(sys, speed, psi=psi)
    lin = linear.linearize(sys, x0, u0)
    assert lin.state_labels == list(linear.STATES) and lin.input_labels == ["tau_u", "tau_r"]
    a_lin, b_lin = _zoh(np.asarray(lin.A), np.asarray(lin.B), H)
    a_mj, b_mj = _plant_jacobians(x0, u0)
    # residue: python-control's forward difference (eps = 1e-7) across the |r| r kink at r = 0
    # (eps N_rr / m33 = 2e-6 in A), times h; the plant step's central differences' round-off
    # ~1e-9
    assert np.max(np.abs(a_lin - a_mj)) < 1e-7, a_lin - a_mj
    assert np.max(np.abs(b_lin - b_mj)) < 1e-8, b_lin - b_mj


def test_linearisation_off_trim_equals_the_mujoco_step_as_h_goes_to_0() -> None:
    """Anywhere (turning, sideslipping): A = d(step)/dx - I over h, in the limit h -> 0,
    taken by Richardson extrapolation of the plant's one-step Jacobians at h and h / 2."""
    sys = linear.vehicle_system()
    x0, u0 = np.array([1.0, 2.0, 0.3, 1.2, 0.1, 0.05]), np.array([5.0, 1.0])
    lin = linear.linearize(sys, x0, u0)
    h = 1e-3
    (a1, b1), (a2, b2) = _plant_jacobians(x0, u0, h), _plant_jacobians(x0, u0, h / 2)
    eye = np.eye(6)
    a_mj = 2 * (a2 - eye) / (h / 2) - (a1 - eye) / h
    b_mj = 2 * b2 / (h / 2) - b1 / h
    # left: O(h^2) of the extrapolation (~3e-5 on entries of size 5) and round-off (~2e-6)
    assert np.allclose(a_mj, np.asarray(lin.A), rtol=0, atol=6e-5), a_mj - np.asarray(lin.A)
    assert np.allclose(b_mj, np.asarray(lin.B), rtol=0, atol=2e-5), b_mj - np.asarray(lin.B)


def test_yaw_sway_dynamics_at_cruise_speed_are_directionally_unstable() -> None:
    """The finless REMUS 100: the Munk moment outgrows the yaw damping (docs/envs.md)."""
    ys = linear.yaw_sway(linear.vehicle_system("case1"), 1.5)
    p = REMUS100
    # the Munk entry of the block: dr_dot/dv = ((X_udot - Y_vdot) u) / m33 (N_v = 0)
    assert ys.A[1, 0] == pytest.approx(-((p.X_udot - p.Y_vdot) * 1.5) / p.m33, rel=1e-5)
    eig = np.sort(ys.eigenvalues.real)
    assert np.all(np.abs(ys.eigenvalues.imag) < 1e-12)
    assert eig[0] == pytest.approx(-3.0284, abs=1e-3)
    assert eig[1] == pytest.approx(1.1958, abs=1e-3)  # > 0: directionally unstable
    assert ys.unstable == eig[1]
    assert ys.doubling_time == pytest.approx(math.log(2) / 1.1958, rel=1e-3)  # 0.58 s
    # slower is less unstable; below 0.648 m/s the hull is stable (docs/envs.md)
    assert linear.yaw_sway(linear.vehicle_system(), 1.0).unstable < ys.unstable
    assert linear.yaw_sway(linear.vehicle_system(), 0.5).unstable < 0


def test_the_mujoco_plant_diverges_at_the_linear_rate() -> None:
    """A 1e-9 rad/s yaw-rate seed grows in the MuJoCo plant at exp(lambda t), lambda the
    unstable eigenvalue of the sway-yaw block."""
    sys = linear.vehicle_system()
    _, ueq = linear.trim(sys, 1.5)
    lam = linear.yaw_sway(sys, 1.5).unstable
    plant = Plant.load(timestep=H, integrator="rk4")
    plant.reset((0.0, 0.0, 0.0), (1.5, 0.0, 1e-9))
    plant.set_input(float(ueq[0]), 0.0)
    r = []
    with plant:
        for _ in range(1000):  # 10 s
            plant.step()
            r.append(plant.state.r)
    r = np.abs(np.array(r))
    t = H * np.arange(1, 1001)
    late = t > 4.0  # the stable mode (-3.03 1/s) has died out
    slope = np.polyfit(t[late], np.log(r[late]), 1)[0]
    assert slope == pytest.approx(lam, rel=1e-3)
    assert r[-1] < 1e-3  # still linear: the seed grew by exp(12) only


# --- the 6-DOF vehicle ----------------------------------------------------------------------


def test_six_dof_sway_yaw_eigenvalues_of_the_variants():
    today = linear.sway_yaw6("remus100_6dof", 1.5)
    assert np.sort(today.eigenvalues.real) == pytest.approx([-2.273, 0.9959], abs=5e-4)
    assert today.doubling_time == pytest.approx(math.log(2) / 0.9959, rel=1e-3)
    fodrea = linear.sway_yaw6("remus100_6dof_fodrea", 1.5)
    assert np.all(fodrea.eigenvalues.real < 0)  # directionally stable
    # with Fodrea's Y_r = 2.2 the audit's -1.72 and -0.26 (docs/6dof.md)
    assert np.sort(fodrea.eigenvalues.real) == pytest.approx([-1.721, -0.263], abs=5e-4)
    # the cross-flow drag is quadratic: it does not enter the straight-running linearisation
    cross = linear.sway_yaw6("remus100_6dof_crossflow", 1.5)
    assert cross.eigenvalues.real == pytest.approx(today.eigenvalues.real, abs=1e-5)


def test_six_dof_eigenvalues_scale_with_speed():
    # every linear term of the hull is proportional to u (Prestero's model has no linear
    # damping): the eigenvalues per metre travelled are the same at any speed
    a, b = linear.sway_yaw6("remus100_6dof", 1.0), linear.sway_yaw6("remus100_6dof", 2.0)
    assert np.sort(b.eigenvalues.real) == pytest.approx(2 * np.sort(a.eigenvalues.real), rel=1e-4)


def test_six_dof_linearisation_matches_the_plant_over_a_short_step():
    # The linear model predicts how the MuJoCo plant's response to a small sway and yaw-rate
    # perturbation differs from the unperturbed run, over 0.1 s (the analytic model and the
    # plant are independent writings of the vehicle; the propeller's roll torque acts on both
    # runs alike). The trim is made exact by a neutral hull (B = W).
    import dataclasses

    from auv_mj import vehicles

    six = vehicles.get("remus100_6dof").hydrodynamics
    six = dataclasses.replace(six, B=six.m * six.g)
    lin = linear.linearize6(six, 1.5)
    rpm = linear.trim_rpm6(six, 1.5)

    def run(dv: float, dr: float) -> np.ndarray:
        plant = Plant.load(vehicle="remus100_6dof", hydrodynamics=six)
        plant.reset6(position=(0, 0, 10), velocity=(1.5, dv, 0, 0, 0, dr))
        plant.set_input(rpm, 0.0, 0.0)
        with plant:
            plant.step(10)
        s = plant.state6
        return np.array([s[6], s[7], s[8], s[9], s[10], s[11], s[3], s[4]])

    dx = np.zeros(8)
    dx[1], dx[5] = 1e-3, 2e-3
    got = run(dx[1], dx[5]) - run(0.0, 0.0)
    predicted = _expm(np.asarray(lin.A) * 0.1) @ dx
    assert got[[1, 5]] == pytest.approx(predicted[[1, 5]], rel=0.02, abs=2e-6)


def _expm(a: np.ndarray) -> np.ndarray:
    from scipy.linalg import expm

    return expm(a)
