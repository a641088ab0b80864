"""A vehicle as a MuJoCo body, with its hydrodynamics applied through a callback.

Usage::

    from auv_mj.plant import Plant
    plant = Plant.load()                       # the REMUS 100, paper coefficients, RK4
    plant.reset(pose=(0.0, -2.0, 0.0), velocity=(0.2, 0.0, 0.0))
    plant.set_input(10.0, 0.5)                 # surge force N, yaw moment N m (held per step)
    plant.set_disturbance(lambda t, nu: (1.0, 0.0, 0.0))   # tau_d(t, nu), nu = (u, v, r)
    with plant:                                # hydrodynamics callback installed
        plant.step(1000)
    plant.state                                # PlantState(x, y, psi, u, v, r)

The vehicle is data (:mod:`auv_mj.vehicles`): ``Plant.load(vehicle="remus100")`` compiles the
MJCF its ``vehicle.toml`` names and takes its body, joints, actuators and coefficients from
there.

Added mass is exact: at every evaluation (every RK4 stage) the callback solves the full
equations of motion, rigid plus added mass, for the current acceleration and applies
-M_A nu_dot with that acceleration; nothing is lagged or filtered. docs/plant.md derives it.

The package, by what each module holds: :mod:`~auv_mj.plant.model` (the compiled MJCF and what
is read from it), :mod:`~auv_mj.plant.hydrodynamics` (the callback's Python handlers),
:mod:`~auv_mj.plant.planar` (:class:`Plant`), :mod:`~auv_mj.plant.general` (any other joint
tree) and :mod:`~auv_mj.plant.six_dof` (the 6-DOF vehicle). Euler angles, quaternions and a
free body's velocity in plain floats are :mod:`auv_mj.attitude`'s (the compiled loop calls
them too).
"""

from auv_mj.attitude import euler_to_quat, free_body_velocity, rotation_to_euler
from auv_mj.plant.general import GeneralPlant, GeneralState
from auv_mj.plant.hydrodynamics import (
    NU_NAMES,
    PLANAR_NU,
    Disturbance,
    DisturbanceOfF,
    Hydrodynamics,
)
from auv_mj.plant.model import INTEGRATORS, model_path, planar_vehicle
from auv_mj.plant.planar import MAX_INPUT, Plant, PlantState
from auv_mj.plant.six_dof import SixDofPlant, SixDofState

__all__ = [
    "INTEGRATORS",
    "MAX_INPUT",
    "NU_NAMES",
    "PLANAR_NU",
    "Disturbance",
    "DisturbanceOfF",
    "GeneralPlant",
    "GeneralState",
    "Hydrodynamics",
    "Plant",
    "PlantState",
    "SixDofPlant",
    "SixDofState",
    "euler_to_quat",
    "free_body_velocity",
    "model_path",
    "planar_vehicle",
    "rotation_to_euler",
]
