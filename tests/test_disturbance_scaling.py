"""Eq. (40) scaled to a 6-DOF vehicle's actuators (auv_mj.disturbance_scaling), and the LOS-PID
example flying the fins under it (examples/los_pid_6dof.toml)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from auv_mj import disturbance_scaling as ds
from auv_mj import hydro6, vehicles
from auv_mj.cli import main
from auv_mj.disturbances import DisturbanceParams
from auv_mj.scenario import load
from auv_mj.trajectories import get_trajectory

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "los_pid_6dof.toml"
SIX = vehicles.get("remus100_6dof").hydrodynamics


def test_the_lowest_speeds_of_the_trajectories():
    assert ds.lowest_speed(get_trajectory("trajectory1"), 200 * math.pi) == pytest.approx(0.5)
    assert ds.lowest_speed(get_trajectory("trajectory2"), 414.16) == pytest.approx(0.4)


def test_each_channel_keeps_the_papers_fraction_of_the_actuators_authority():
    d = ds.for_scenario(load("case1_6dof"))
    printed = DisturbanceParams()
    thrust = hydro6.propeller(SIX.rpm_max, SIX)[0]
    rudder = hydro6.yaw_authority(0.5, SIX)  # at trajectory 1's slowest
    assert thrust == pytest.approx(3.99, abs=0.005) and rudder == pytest.approx(0.537, abs=1e-3)
    for name in ds.SCALED:
        got, was = getattr(d, name), getattr(printed, name)
        assert got[0] / thrust == pytest.approx(was[0] / 30.0)  # surge: of 30 N in Case 1
        assert got[2] / rudder == pytest.approx(was[2] / 30.0)  # yaw: of 30 N m
        assert got[1] / was[1] == pytest.approx(got[2] / was[2])  # sway: the yaw factor
    for name in ("frequency", "noise", "noise_power", "noise_sample_time", "seed"):
        assert getattr(d, name) == getattr(printed, name)


def test_trajectory_2_and_case_3s_limits_give_their_own_factors():
    sc = load("case3_y18", [("vehicle.model", "remus100_6dof")])
    d = ds.for_scenario(sc)
    assert d.constant[2] == pytest.approx(2.0 * hydro6.yaw_authority(0.4, SIX) / 25.0)


def test_the_rule_is_idempotent_and_the_example_carries_it():
    example = load(EXAMPLE)
    rule = ds.for_scenario(example)
    assert rule == example.disturbance  # the file's [disturbance] is the rule's output
    again = load(EXAMPLE, [(f"disturbance.{k}", list(getattr(rule, k))) for k in ds.SCALED])
    assert ds.for_scenario(again) == rule


def test_scaled_multiplies_per_channel():
    d = ds.scaled(DisturbanceParams(), (2.0, 0.5, 0.0))
    assert d.constant == (-6.0, 2.5, 0.0) and d.noise_gain == (4.0, 2.5, 0.0)
    assert dataclasses.replace(d, constant=(0, 0, 0)).frequency == DisturbanceParams().frequency


def test_the_command_line_prints_set_arguments_or_one_error_line(capsys):
    assert ds.main(["case1_6dof"]) == 0
    words = capsys.readouterr().out.split()
    assert words[0::2] == ["--set"] * 4 and words[1].startswith("disturbance.uncertainty=[")
    assert ds.main(["case1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not on a 6-DOF vehicle" in err


@pytest.mark.slow
def test_los_pid_flies_trajectory_1_on_the_fins_under_the_scaled_disturbance(tmp_path):
    # measured (docs/6dof.md): eta_e1 mean 0.188 m over the last 100 s; held with 2x margin
    out = tmp_path / "lp"
    assert main(["run", str(EXAMPLE), "--out", str(out), "--quiet", "--no-record"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and m["tracking"] == "tracking"
    assert m["eta_e1"]["mean"] < 0.4
    assert m["six_dof"]["max_abs_delta_r"] <= SIX.fin_max + 1e-12
