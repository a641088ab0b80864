"""The manoeuvres (auv_mj.manoeuvres, auv_mj.manoeuvre_cli): the ITTC metrics on synthetic
paths whose answers are known exactly, then short real runs of the 6-DOF REMUS 100 that must
show the right physics (turn direction, diameter against rudder angle, port/starboard
symmetry up to the propeller torque, zigzag overshoot, the depth step's response), then the
command line.

The real runs use a coarser step than the defaults (20 ms RK4, inputs every 0.1 s, a 10 s
approach) so that each test stays within seconds on the Python handler.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest

from auv_mj import manoeuvres as man
from auv_mj.manoeuvre_cli import main

FAST = {"timestep": 0.02, "control_period": 0.1, "approach": 10.0}


# --- metrics on synthetic paths -----------------------------------------------------------


def test_fit_circle_is_exact_on_a_circle():
    angle = np.linspace(0.3, 5.0, 50)
    x, y = 3.0 + 7.5 * np.cos(angle), -2.0 + 7.5 * np.sin(angle)
    xc, yc, radius, rms = man.fit_circle(x, y)
    assert (xc, yc, radius) == pytest.approx((3.0, -2.0, 7.5), abs=1e-9)
    assert rms < 1e-9


def _circle_path(radius: float, rate: float, psi0: float, sign: float, t_end: float = 80.0):
    """A straight approach along psi0, then a perfect circle entered tangentially at t = 0
    (sign +1: to starboard, heading increasing)."""
    dt = 0.05
    t = np.arange(-10.0, t_end + dt / 2, dt)
    speed = radius * rate
    after = t >= 0
    along = np.where(after, radius * np.sin(rate * t), speed * t)
    across = np.where(after, radius * (1 - np.cos(rate * t)), 0.0) * sign
    c, s = math.cos(psi0), math.sin(psi0)
    x = 5.0 + along * c - across * s
    y = -3.0 + along * s + across * c
    psi = psi0 + sign * np.where(after, rate * t, 0.0)
    return t, x, y, np.remainder(psi + math.pi, 2 * math.pi) - math.pi, np.full_like(t, speed)


@pytest.mark.parametrize("psi0", [0.0, math.radians(30), math.radians(-170)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turning_metrics_of_a_perfect_circle(psi0, sign):
    radius, rate = 6.0, math.pi / 20  # 9 deg/s: 90 deg at t = 10 s, on a sample
    t, x, y, psi, speed = _circle_path(radius, rate, psi0, sign)
    m = man.turning_metrics(t, x, y, psi, speed=speed, steady_from_deg=360)
    assert m["direction"] == ("starboard" if sign > 0 else "port")
    assert m["advance"] == pytest.approx(radius, abs=1e-6)
    assert m["transfer"] == pytest.approx(radius, abs=1e-6)
    assert m["tactical_diameter"] == pytest.approx(2 * radius, abs=1e-6)
    assert m["steady_diameter"] == pytest.approx(2 * radius, abs=1e-9)
    assert m["circle_fit_rms"] < 1e-9
    assert m["time_to_90"] == pytest.approx(10.0, abs=1e-6)
    assert m["time_to_180"] == pytest.approx(20.0, abs=1e-6)
    assert m["steady_turn_rate_deg_s"] == pytest.approx(sign * 9.0, abs=1e-9)
    assert m["steady_speed"] == pytest.approx(radius * rate)
    assert m["approach_speed"] == pytest.approx(radius * rate)
    # the speed taken from the path itself (finite differences) is the same up to O(dt^2)
    own = man.turning_metrics(t, x, y, psi, steady_from_deg=360)
    assert own["steady_speed"] == pytest.approx(radius * rate, rel=1e-3)


def test_turning_metrics_of_a_short_run_are_none():
    t, x, y, psi, speed = _circle_path(6.0, math.pi / 20, 0.0, 1.0, t_end=15.0)  # 135 deg
    m = man.turning_metrics(t, x, y, psi, speed=speed)
    assert m["advance"] == pytest.approx(6.0, abs=1e-6)
    assert m["tactical_diameter"] is None and m["time_to_180"] is None
    assert m["steady_diameter"] is None and m["steady_turn_rate_deg_s"] is None


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_zigzag_metrics_of_a_sinusoidal_heading(sign):
    amplitude, check, omega = 30.0, 20.0, 2 * math.pi / 12.0  # period 12 s
    t = np.arange(-5.0, 40.0, 0.01)
    heading = sign * np.radians(amplitude) * np.sin(omega * np.clip(t, 0, None))
    psi = np.remainder(math.radians(170) + heading + math.pi, 2 * math.pi) - math.pi  # wraps
    m = man.zigzag_metrics(t, psi, check_deg=check)
    a = math.asin(check / amplitude)
    assert m["first_direction"] == ("starboard" if sign > 0 else "port")
    assert m["initial_turning_time"] == pytest.approx(a / omega, abs=1e-4)
    assert m["first_overshoot_deg"] == pytest.approx(amplitude - check, abs=1e-5)
    assert m["second_overshoot_deg"] == pytest.approx(amplitude - check, abs=1e-5)
    assert m["time_to_check_yaw"] == pytest.approx((math.pi / 2 - a) / omega, abs=1e-4)
    assert m["period"] == pytest.approx(12.0, abs=1e-4)
    assert m["reversal_times"][1] == pytest.approx((math.pi + a) / omega, abs=1e-4)


def test_zigzag_metrics_that_are_not_reached_are_none():
    t = np.arange(0.0, 10.0, 0.01)
    m = man.zigzag_metrics(t, np.radians(10.0) * np.sin(t), check_deg=20.0)  # never checks
    assert m["reversals"] == 0 and m["initial_turning_time"] is None
    assert m["first_overshoot_deg"] is None and m["period"] is None


# --- parameters ---------------------------------------------------------------------------


def test_parameters_resolve_and_refuse_bad_input():
    p = man.resolve("zigzag", ["rudder_deg=25", "heading_deg=10", "depth_hold=false"])
    assert (p.rudder_deg, p.heading_deg, p.depth_hold) == (25.0, 10.0, False)
    assert man.resolve("turning_circle").rudder_deg == 20.0
    with pytest.raises(man.ManoeuvreError, match=r"unknown manoeuvre 'zigzg'.*'zigzag'"):
        man.resolve("zigzg")
    with pytest.raises(man.ManoeuvreError, match=r"unknown key 'rudder'.*'rudder_deg'"):
        man.resolve("zigzag", ["rudder=5"])
    with pytest.raises(man.ManoeuvreError, match=r"zigzag\.rudder_deg must be a number"):
        man.resolve("zigzag", ["rudder_deg=abc"])
    with pytest.raises(man.ManoeuvreError, match=r"integrator must be one of euler, rk4"):
        man.resolve("zigzag", ["integrator=rk5"])
    with pytest.raises(man.ManoeuvreError, match=r"depth_hold must be true or false"):
        man.resolve("turning_circle", {"depth_hold": 1})
    with pytest.raises(man.ManoeuvreError, match=r"whole number of timesteps"):
        man.resolve("turning_circle", {"control_period": 0.015})
    p = man.resolve("turning_circle", ["rudder_deg=45"])
    with pytest.raises(man.ManoeuvreError, match=r"rudder_deg must be within \+-20 deg"):
        man.check_limits(p, *man.vehicle_limits(p.vehicle))


# --- real runs ----------------------------------------------------------------------------


@functools.cache
def _turn(rudder_deg: float, torque: bool = True) -> man.Result:
    p = man.resolve("turning_circle", {**FAST, "rudder_deg": rudder_deg, "duration": 40.0})
    if torque:
        return man.run("turning_circle", p)
    six = man.PlantVehicle(p).plant.hydrodynamics
    vehicle = man.PlantVehicle(p, hydrodynamics=six.replace(k_torque=0.0))
    return man.run("turning_circle", p, vehicle=vehicle)


def test_positive_rudder_turns_to_port():
    r = _turn(20.0)
    m = r.metrics
    assert r.info["status"] == "ok"
    assert m["direction"] == "port" and m["steady_turn_rate_deg_s"] < 0
    # heading north at the execute, the turn to port goes west (y decreasing)
    after = r.series["t"] >= 0
    heading = np.unwrap(r.series["psi"][after])
    i90 = int(np.argmax(heading - heading[0] <= -math.pi / 2))
    assert abs(heading[0]) < math.radians(2)
    assert r.series["y"][after][i90] < r.series["y"][after][0] - 1.0
    assert m["advance"] > 0 and m["transfer"] > 0
    assert m["tactical_diameter"] > 2 * m["transfer"] * 0.8
    assert m["steady_diameter"] == pytest.approx(m["tactical_diameter"], rel=0.2)
    assert m["circle_fit_rms"] < 0.05 * m["steady_diameter"]
    assert m["max_depth_error"] < 0.2  # the depth hold holds
    assert _turn(-20.0).metrics["direction"] == "starboard"


def test_tactical_diameter_decreases_as_the_rudder_angle_grows():
    diameters = [_turn(a).metrics["tactical_diameter"] for a in (5.0, 10.0, 20.0)]
    assert diameters[0] > diameters[1] > diameters[2] > 0
    steady = [_turn(a).metrics["steady_diameter"] for a in (5.0, 10.0, 20.0)]
    assert steady[0] > steady[1] > steady[2] > 0


def test_the_variants_turn_as_their_coefficients_say():
    # the quadratic cross-flow drag alone bounds the unstable hull's turn: ten times less of
    # it, a tighter circle; Fodrea's directionally stable hull and weaker rudder, a wider one
    def tactical(vehicle: str) -> float:
        p = man.resolve("turning_circle", {**FAST, "vehicle": vehicle, "duration": 40.0})
        r = man.run("turning_circle", p)
        assert r.info["vehicle"] == vehicle and r.info["status"] == "ok"
        return r.metrics["tactical_diameter"]

    today = tactical("remus100_6dof")
    assert tactical("remus100_6dof_crossflow") < 0.8 * today
    assert tactical("remus100_6dof_fodrea") > 1.5 * today


def test_port_and_starboard_differ_only_by_the_propeller_torque():
    keys = ("advance", "transfer", "tactical_diameter", "steady_diameter", "steady_speed")
    port, stbd = _turn(20.0).metrics, _turn(-20.0).metrics
    for key in keys:  # the torque's roll makes them differ, a little
        assert port[key] == pytest.approx(stbd[key], rel=0.05), key
    assert port["tactical_diameter"] != stbd["tactical_diameter"]
    port, stbd = _turn(20.0, torque=False).metrics, _turn(-20.0, torque=False).metrics
    for key in keys:  # without it the vehicle is symmetric: mirror-image turns
        assert port[key] == pytest.approx(stbd[key], rel=1e-6), key
    assert port["steady_turn_rate_deg_s"] == pytest.approx(-stbd["steady_turn_rate_deg_s"])


def test_zigzag_overshoots_and_crosses_the_check_headings():
    p = man.resolve("zigzag", {**FAST, "duration": 25.0})
    r = man.run("zigzag", p)
    m, s = r.metrics, r.series
    assert m["first_direction"] == "port"  # positive rudder first
    assert m["reversals"] >= 3
    assert m["first_overshoot_deg"] > 0 and m["second_overshoot_deg"] > 0
    assert 0 < m["initial_turning_time"] < 10 and m["period"] > 0
    after = s["t"] >= 0
    heading = np.degrees(np.unwrap(s["psi"][after]) - np.unwrap(s["psi"][after])[0])
    assert heading.min() < -20 and heading.max() > 20
    assert heading.min() == pytest.approx(-20 - m["first_overshoot_deg"], abs=0.1)
    # the rudder reverses at the first control sample past each check heading
    cmd = s["delta_r_cmd"][after]
    flips = np.nonzero(np.diff(np.sign(cmd)))[0] + 1
    assert len(flips) == m["reversals"]
    for i in flips:
        turning = math.copysign(1.0, heading[i])
        assert turning * heading[i - 1] < 20 <= turning * heading[i]


def test_fixed_stern_planes_report_the_depth_change():
    p = man.resolve("turning_circle", {**FAST, "approach": 5.0, "duration": 10.0,
                                       "depth_hold": False})  # fmt: skip
    r = man.run("turning_circle", p)
    assert np.all(r.series["delta_s_cmd"] == 0.0)
    assert abs(r.metrics["depth_change"]) > 0.05  # open loop in depth: it drifts


def test_native_engine_flies_the_same_manoeuvre():
    pytest.importorskip("numba")
    p = man.resolve("zigzag", {**FAST, "duration": 20.0})  # past the second overshoot
    python, native = man.run("zigzag", p, engine="python"), man.run("zigzag", p, engine="native")
    if native.info["engine"] != "native":
        pytest.skip("the compiled 6-DOF handler is not available")
    for key in ("initial_turning_time", "first_overshoot_deg", "second_overshoot_deg", "period"):
        assert python.metrics[key] is not None, key
        assert native.metrics[key] == pytest.approx(python.metrics[key], rel=1e-9, abs=1e-12)


def test_depth_step_metrics_of_a_first_order_response():
    t = np.linspace(-5.0, 60.0, 6501)
    tau = 4.0
    z = 10.0 + np.where(t >= 0, 5.0 * (1.0 - np.exp(-np.maximum(t, 0.0) / tau)), 0.0)
    m = man.depth_step_metrics(t, z, 10.0, 5.0, band=0.1)
    assert m["rise_time"] == pytest.approx(tau * math.log(9.0), rel=1e-3)  # 10 -> 90 %
    assert m["overshoot"] == 0.0 and m["overshoot_percent"] == 0.0
    assert m["settling_time"] == pytest.approx(tau * math.log(50.0), abs=0.02)  # 2 % of 5 m
    assert abs(m["steady_error"]) < 1e-5
    up = man.depth_step_metrics(t, 20.0 - (z - 10.0) * 1.2, 20.0, -5.0, band=0.1)
    assert up["overshoot"] == pytest.approx(1.0, abs=1e-5)  # 20 % beyond a 5 m rise
    assert up["settling_time"] is None  # it stays 1 m off


def test_depth_step_reaches_the_new_depth_and_holds_the_heading():
    p = man.resolve("depth_step", {**FAST, "duration": 60.0})
    r = man.run("depth_step", p)
    m = r.metrics
    assert r.info["status"] == "ok"
    assert m["rise_time"] is not None and m["rise_time"] < 20.0
    assert m["overshoot"] < 0.5 and m["settling_time"] is not None
    assert abs(m["steady_error"]) < 0.05  # the integral trims the buoyancy out
    assert m["max_abs_pitch_deg"] <= p.pitch_max_deg + 1.0  # the pitch command's clamp
    assert m["max_heading_error_deg"] < 5.0
    # going up is the same step reversed
    r_up = man.run("depth_step", man.resolve("depth_step", {**FAST, "duration": 60.0,
                                                            "step": -5.0}))  # fmt: skip
    assert r_up.series["z"][-1] == pytest.approx(5.0, abs=0.1)


def test_a_third_manoeuvre_plugs_in():
    from dataclasses import dataclass
    from typing import ClassVar

    @dataclass(frozen=True)
    class HoldParams(man.ManoeuvreParams):
        manoeuvre: ClassVar[str] = "test_hold"

    class Hold(man.Steering):
        def rudder(self, t, s, heading):
            return self.hold_heading(heading, s.r)

    def metrics(series, p):
        return {"final_heading_deg": float(np.degrees(series["psi"][-1]))}

    man.register(man.Manoeuvre("test_hold", "heading held", HoldParams, Hold, metrics))
    try:
        assert "test_hold" in man.names()
        r = man.run("test_hold", man.resolve("test_hold", {**FAST, "approach": 1.0,
                                                           "duration": 3.0}))  # fmt: skip
        assert abs(r.metrics["final_heading_deg"]) < 2.0
        assert set(r.series) == set(man.COLUMNS)
    finally:
        man.unregister("test_hold")


# --- the command line ---------------------------------------------------------------------


def test_cli_writes_its_files(tmp_path, capsys):
    out = tmp_path / "zz"
    sets = [f"{k}={v}" for k, v in {**FAST, "approach": 2.0, "duration": 8.0}.items()]
    argv = ["zigzag", "--out", str(out), *(a for s in sets for a in ("--set", s))]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "first overshoot" in text and str(out) in text
    assert {p.name for p in out.iterdir()} >= {"zigzag.csv", "zigzag.png", "metrics.json"}
    assert not list(out.glob("*.partial"))
    values = json.loads((out / "metrics.json").read_text())
    assert values["status"] == "ok" and values["manoeuvre"] == "zigzag"
    assert values["params"]["duration"] == 8.0
    assert values["metrics"]["first_overshoot_deg"] > 0
    header = (out / "zigzag.csv").read_text().splitlines()[0]
    assert header.split(",") == list(man.COLUMNS)
    assert (out / "zigzag.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (out / "notes.txt").write_text("mine")
    assert main(argv) == 0  # a rerun replaces the previous manoeuvre's outputs
    assert main([*argv, "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine" and (out / "zigzag.png").is_file()
    assert main([*argv, "--vehicle", "remus100_6dof_fodrea"]) == 0
    values = json.loads((out / "metrics.json").read_text())
    assert values["params"]["vehicle"] == "remus100_6dof_fodrea"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["zigzag", "--set", "rudder=5"], "unknown key 'rudder' (did you mean 'rudder_deg'?)"),
        (["zigzag", "--set", "rudder_deg=abc"], "zigzag.rudder_deg must be a number"),
        (["zigzag", "--set", "rudder_deg=40"], "within +-20 deg"),
        (["spiral"], "the manoeuvres: turning_circle, zigzag, depth_step"),
        (["depth_step", "--set", "step=-20"], "above the surface"),
        (["zigzag", "--engine", "fortran"], "invalid choice: 'fortran'"),
        (["zigzag", "--vehicle", "nope"], "unknown vehicle 'nope'"),
        (["zigzag", "--vehicle", "remus100"], "'remus100' is not a 6-DOF vehicle"),
        (["zigzag", "--vehicle", "remus100_6dof_fin136"], "within +-13.6 deg"),
    ],
)
def test_cli_refuses_bad_input_with_status_2(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    assert main([*argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # nothing written, not even the folder
