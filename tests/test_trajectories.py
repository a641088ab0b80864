"""Desired trajectories: derivatives, the trajectory-2 joint, psi_d, the registry."""

from __future__ import annotations

import math

import pytest

from auv_mj import trajectories as tj
from auv_mj.trajectories import (
    TRAJECTORIES,
    FunctionTrajectory,
    LineThenCircle,
    Reference,
    Sinusoid,
    get_trajectory,
    register_trajectory,
)

H = 1e-3  # s, central-difference step (the trajectories vary on a 1/0.02 = 50 s scale)


def _times(traj: tj.Trajectory) -> list[float]:
    times = [0.0, 3.7, 41.2, 99.0, 101.0, 157.3, 250.0, 333.3, 500.0, 620.0]
    t_switch = getattr(traj, "t_switch", None)
    if t_switch is not None:  # central differences straddling the joint are meaningless
        times = [t for t in times if abs(t - t_switch) > 10 * H]
    return times


def _fd(f, t: float) -> float:
    return (f(t + H) - f(t - H)) / (2 * H)


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_derivatives_match_central_differences(name: str) -> None:
    traj = TRAJECTORIES[name]
    pairs = [
        ("x", "x_dot"),
        ("y", "y_dot"),
        ("x_dot", "x_ddot"),
        ("y_dot", "y_ddot"),
        ("x_ddot", "x_dddot"),
        ("y_ddot", "y_dddot"),
    ]
    for t in _times(traj):
        ref = traj.sample(t)
        for value, deriv in pairs:
            fd = _fd(lambda s, value=value: getattr(traj.sample(s), value), t)
            analytic = getattr(ref, deriv)
            # central-difference error ~ H^2/6 |f'''|; the signals' scale is 20 m * 0.02^k
            assert analytic == pytest.approx(fd, rel=1e-6, abs=1e-9), (name, t, deriv)


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_psi_d_is_atan2_and_r_d_its_derivative(name: str) -> None:
    traj = TRAJECTORIES[name]
    for t in _times(traj):
        ref = traj.sample(t)
        assert ref.psi_d == math.atan2(ref.y_dot, ref.x_dot)
        dpsi = math.remainder(traj.sample(t + H).psi_d - traj.sample(t - H).psi_d, 2 * math.pi)
        assert ref.r_d == pytest.approx(dpsi / (2 * H), rel=1e-6, abs=1e-9)
        assert ref.speed == pytest.approx(math.hypot(ref.x_dot, ref.y_dot))


def test_trajectory1_formula() -> None:
    traj = TRAJECTORIES["trajectory1"]
    for t in (0.0, 12.0, 300.0):
        ref = traj.sample(t)
        assert ref.x == pytest.approx(0.5 * t)
        assert ref.y == pytest.approx(20.0 * math.cos(0.02 * t))
    assert traj.duration == pytest.approx(200.0 * math.pi)


def test_trajectory2_formula_and_joint() -> None:
    traj = TRAJECTORIES["trajectory2"]
    assert traj.duration == pytest.approx(100.0 * math.pi + 100.0)
    ref = traj.sample(50.0)
    assert (ref.x, ref.y) == pytest.approx((20.0, 20.0))
    th = 0.02 * 200.0 + 1.5 * math.pi - 2.0
    ref = traj.sample(200.0)
    assert (ref.x, ref.y) == pytest.approx((40 + 20 * math.cos(th), 40 + 20 * math.sin(th)))

    before, after = traj.sample(100.0 - 1e-12), traj.sample(100.0)
    # C0 and C1 at t = 100 s: position (40, 20) and velocity (0.4, 0) on both sides
    assert (before.x, before.y) == pytest.approx((after.x, after.y), abs=1e-9)
    assert (after.x, after.y) == pytest.approx((40.0, 20.0), abs=1e-12)
    assert (before.x_dot, before.y_dot) == pytest.approx((after.x_dot, after.y_dot), abs=1e-12)
    assert after.psi_d == pytest.approx(before.psi_d, abs=1e-12)
    # not C2: the acceleration jumps to the centripetal radius * omega^2 = 0.008 m/s^2
    assert (before.x_ddot, before.y_ddot) == (0.0, 0.0)
    assert after.x_ddot == pytest.approx(0.0, abs=1e-15)
    assert after.y_ddot == pytest.approx(20.0 * 0.02**2)


def test_trajectory2_misprinted_phase_is_discontinuous() -> None:
    """The printed ``1.5 pi / - 2`` would jump by metres at t = 100 s: it is a misprint."""
    bad = LineThenCircle(phase=1.5 * math.pi / -2.0)
    before, after = bad.sample(100.0 - 1e-12), bad.sample(100.0)
    assert math.hypot(after.x - before.x, after.y - before.y) > 10.0


def test_trajectory2_circle_is_one_lap_counterclockwise() -> None:
    traj = TRAJECTORIES["trajectory2"]
    end = traj.sample(traj.duration)
    assert (end.x, end.y) == pytest.approx((40.0, 20.0), abs=1e-9)
    assert traj.sample(150.0).r_d == pytest.approx(0.02)


def test_registry_add_function_and_subclass() -> None:
    def line(t: float) -> Reference:
        return Reference(0.3 * t, 5.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0)

    try:
        added = register_trajectory("_test_line", line, duration=10.0)
        assert isinstance(added, FunctionTrajectory)
        assert get_trajectory("_test_line").sample(2.0).x == pytest.approx(0.6)
        assert added.duration == 10.0
        with pytest.raises(ValueError, match="already registered"):
            register_trajectory("_test_line", line)
        register_trajectory("_test_line", Sinusoid(vx=1.0), replace=True)
        assert get_trajectory("_test_line").sample(2.0).x == pytest.approx(2.0)
        # a function returning 8 plain numbers works too
        tup = register_trajectory("_test_tuple", lambda t: (t, 0, 1, 0, 0, 0, 0, 0))
        ref = tup.sample(3.0)
        assert isinstance(ref, Reference) and ref.x == 3.0 and isinstance(ref.x_dot, float)
    finally:
        TRAJECTORIES.pop("_test_line", None)
        TRAJECTORIES.pop("_test_tuple", None)
    with pytest.raises(ValueError, match="trajectory1"):
        get_trajectory("nope")
    with pytest.raises(TypeError):
        register_trajectory("_test_bad", 3.0)  # type: ignore[arg-type]
    assert "_test_bad" not in TRAJECTORIES


def test_reference_and_parameters_are_immutable() -> None:
    ref = TRAJECTORIES["trajectory1"].sample(1.0)
    with pytest.raises(AttributeError):
        ref.x = 1.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        Sinusoid().vx = 2.0  # type: ignore[misc]
    assert all(isinstance(v, float) for v in ref)
    assert Reference(0, 0, 0, 0, 0, 0, 0, 0).r_d == 0.0
