"""What a manoeuvre flies (:class:`Vehicle`), this project's plant behind it
(:class:`PlantVehicle`) and the vehicle's limits."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

from auv_mj.manoeuvres.params import ManoeuvreError, ManoeuvreParams


class Vehicle(Protocol):
    """What a manoeuvre flies: this project's plant (:class:`PlantVehicle`) or another
    simulator behind the same few methods (bench/pvs_manoeuvres.py: Fossen's remus100)."""

    name: str
    engine: str  # what steps it (recorded in the metrics)
    turn_sign: float  # sign of the yaw rate a positive rudder gives
    rudder_max: float  # rad: the fins' limit

    def reset(self, depth: float, speed: float) -> None: ...
    def advance(self, rpm: float, delta_r: float, delta_s: float, duration: float) -> None: ...
    def state(self) -> Sequence[float]: ...  # the 15 fields of STATE, in order
    def __enter__(self) -> Vehicle: ...
    def __exit__(self, *exc) -> None: ...


class PlantVehicle:
    """A :class:`~auv_mj.plant.SixDofPlant` as a :class:`Vehicle` (``hydrodynamics``: other
    coefficients than the vehicle's own, e.g. ``six.replace(k_torque=0.0)``)."""

    def __init__(self, p: ManoeuvreParams, engine: str = "python", hydrodynamics=None):
        # deferred: MuJoCo (the plant) and the compiled engine's probe load only to fly, not
        # to check a manoeuvre's parameters or list the manoeuvres
        from auv_mj import native
        from auv_mj.plant import Plant

        if engine == "native" and native.problem() is not None:
            engine = "python"  # no compiled code here (the engine in the metrics says so)
        self.name = p.vehicle
        self.plant = Plant.load(
            vehicle=p.vehicle,
            timestep=p.timestep,
            integrator=p.integrator,
            engine=engine,
            hydrodynamics=hydrodynamics,
        )
        six = self.plant.hydrodynamics
        if six is None:
            raise ManoeuvreError(f"vehicle {p.vehicle!r} is not a 6-DOF vehicle")
        # yaw moment of a positive rudder: x_fin * rudder_lift * u^2 * delta (hydro6.fin_wrench)
        self.turn_sign = math.copysign(1.0, six.x_fin * six.rudder_lift)
        self.rudder_max = six.fin_max
        self.timestep = p.timestep

    @property
    def engine(self) -> str:
        return self.plant.hydro_engine

    def reset(self, depth: float, speed: float) -> None:
        self.plant.reset6(position=(0.0, 0.0, depth), velocity=(speed, 0, 0, 0, 0, 0))

    def advance(self, rpm: float, delta_r: float, delta_s: float, duration: float) -> None:
        self.plant.set_input(rpm, delta_r, delta_s)
        self.plant.step(round(duration / self.timestep))

    def state(self) -> Sequence[float]:
        return self.plant.state6

    def __enter__(self) -> PlantVehicle:
        self.plant.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.plant.__exit__(*exc)


def vehicle_limits(name: str) -> tuple[float, float]:
    """(fin_max rad, rpm_max) of a registered 6-DOF vehicle, without loading MuJoCo."""
    from auv_mj import vehicles  # deferred: the vehicle registry reads every vehicle.toml

    try:
        six = vehicles.get(name).hydrodynamics
    except ValueError as exc:
        raise ManoeuvreError(f"vehicle: {exc}") from None
    if six is None:
        raise ManoeuvreError(
            f"vehicle {name!r} is not a 6-DOF vehicle; the 6-DOF ones: "
            + ", ".join(n for n in vehicles.names() if vehicles.get(n).six_dof)
        )
    return six.fin_max, six.rpm_max


def check_limits(p: ManoeuvreParams, fin_max: float, rpm_max: float) -> None:
    """The parameters against the vehicle's limits (a command beyond them would be clipped,
    silently changing the manoeuvre)."""
    name = p.manoeuvre
    limit = math.degrees(fin_max)
    for key in p._FINS:
        if abs(getattr(p, key)) > limit + 1e-9:
            raise ManoeuvreError(
                f"{name}.{key} must be within +-{limit:g} deg (vehicle {p.vehicle}'s fin "
                f"limit), got {getattr(p, key)!r}"
            )
    if p.rpm > rpm_max:
        raise ManoeuvreError(
            f"{name}.rpm must be <= {rpm_max:g} (vehicle {p.vehicle}'s rpm_max), got {p.rpm!r}"
        )
