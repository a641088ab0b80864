"""Eq. (40)'s disturbance scaled to what a 6-DOF vehicle's actuators can give (not the paper).

Eq. (40) is written for the paper's planar model with ideal actuators of 30 N and 30 N m
(Case 1; 30 N and 25 N m in Case 3): its constant yaw moment alone is 2 N m, plus 1 N m of
sinusoid and the noise, while the REMUS 100's rudder gives at most |x_fin| rudder_lift u^2
fin_max = 0.54 N m at trajectory 1's 0.5 m/s (:func:`auv_mj.hydro6.yaw_authority`), and its
propeller k_thrust rpm_max^2 = 4.0 N. On the fins eq. (40) as printed is a disturbance no
controller can reject; the paper's design question (track *despite* a disturbance that is a
fraction of the actuators' authority) needs it scaled. The rule:

- every term of a channel (the uncertainty gain, the constant, the sinusoid's amplitude and
  the noise gain; the frequencies and the noise's power and sample time are kept) is
  multiplied by that channel's factor, so that the disturbance keeps the same fraction of
  the actuators' authority as in the paper's case;
- surge: the propeller's largest thrust over the case's tau_u_max;
- yaw: the rudder's largest moment at the trajectory's lowest desired speed (where it is
  weakest) over the case's tau_r_max;
- sway has no actuator: it takes the yaw factor (the rudder, through the heading, is what
  counters a side force).

For ``case1_6dof`` (trajectory 1, 0.5 m/s, 30 N / 30 N m): 0.133 in surge, 0.0179 in sway and
yaw. ``python -m auv_mj.disturbance_scaling SCENARIO [--set KEY=VALUE ...]`` prints the
``--set`` arguments that apply it to a scenario (docs/reproduce_6dof.sh uses them); eq. (40) as
printed stays the scenarios' default, labelled as such in docs/6dof.md. """

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from auv_mj import hydro6
from auv_mj.disturbances import DisturbanceParams
from auv_mj.params6 import SixDofParams
from auv_mj.textio import split_assignment
from auv_mj.trajectories import get_trajectory

SCALED = ("uncertainty", "constant", "amplitude", "noise_gain")
"""The DisturbanceParams fields multiplied by the channel factors."""


def lowest_speed(trajectory, t_end: float, samples: int = 20_001) -> float:
    """The lowest desired speed |p_d'| (m/s) of ``trajectory`` over [0, t_end]."""
    lowest = math.inf
    for k in range(samples):
        ref = trajectory(t_end * k / (samples - 1))
        lowest = min(lowest, math.hypot(ref.x_dot, ref.y_dot))
    return lowest


def factors(six: SixDofParams, speed: float, tau_max: tuple[float, float]) -> tuple[float, ...]:
    """(surge, sway, yaw) factors of the rule (module docstring) for a vehicle with 6-DOF
    coefficients ``six`` at desired speed ``speed`` (m/s), against limits ``tau_max``
    (tau_u_max N, tau_r_max N m)."""
    thrust, _ = hydro6.propeller(six.rpm_max, six)
    yaw = hydro6.yaw_authority(speed, six) / tau_max[1]
    return thrust / tau_max[0], yaw, yaw


def scaled(params: DisturbanceParams, channel: tuple[float, ...]) -> DisturbanceParams:
    """``params`` with each :data:`SCALED` field multiplied by ``channel`` (per axis)."""
    changes = {
        name: tuple(x * k for x, k in zip(getattr(params, name), channel, strict=True))
        for name in SCALED
    }
    return dataclasses.replace(params, **changes)


def for_scenario(scenario) -> DisturbanceParams:
    """Eq. (40) as printed, scaled for a scenario on a 6-DOF vehicle (its trajectory, t_end,
    actuator limits and vehicle; ValueError for a planar one). The scenario's own noise
    switch, power, sample time, frequencies and seed are kept; its :data:`SCALED` fields are
    replaced, so the rule applied to an already scaled scenario gives the same numbers."""
    six = scenario.hydrodynamics
    if six is None:
        raise ValueError(f"scenario {scenario.name}: not on a 6-DOF vehicle")
    speed = lowest_speed(get_trajectory(scenario.table["trajectory"]), scenario.t_end)
    printed = DisturbanceParams()
    base = dataclasses.replace(
        scenario.disturbance, **{name: getattr(printed, name) for name in SCALED}
    )
    return scaled(base, factors(six, speed, scenario.tau_max))


def set_arguments(params: DisturbanceParams) -> list[str]:
    """``--set disturbance.KEY=[a, b, c]`` arguments for the :data:`SCALED` fields."""
    out = []
    for name in SCALED:
        values = ",".join(repr(float(x)) for x in getattr(params, name))  # one shell word
        out += ["--set", f"disturbance.{name}=[{values}]"]
    return out


def main(argv: list[str] | None = None) -> int:
    from auv_mj.scenario import ScenarioError, load  # scenarios only for the command line

    parser = argparse.ArgumentParser(
        prog="python -m auv_mj.disturbance_scaling", description=__doc__.split("\n")[0]
    )
    parser.add_argument("scenario", help="a built-in scenario's name or a TOML path")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="a scenario override, as auv-mj run's (e.g. vehicle.model=remus100_6dof)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    try:
        overrides = []
        for text in args.overrides:
            pair = split_assignment(text)
            if pair is None:
                raise ValueError(f"--set takes KEY=VALUE, got {text!r}")
            overrides.append(pair)
        params = for_scenario(load(args.scenario, overrides))
    except (ScenarioError, ValueError) as exc:
        print(f"python -m auv_mj.disturbance_scaling: {exc}", file=sys.stderr)
        return 2
    print(" ".join(set_arguments(params)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
